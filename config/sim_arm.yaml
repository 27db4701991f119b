# aldmpd beside the physics-simulated iiwa (scripts/demo.sh; docs/daemon.md, "With a KUKA iiwa /
# Franka Panda driver"; docs/sim_arm.md): aldmpd --config config/sim_arm.yaml --primitive
# FILE.yaml, next to tools/sim_arm/aldmp_sim_arm.py. On drake-iiwa-driver's protocol and clock
# (200 Hz). The simulated arm's joint controller lags its command by about 0.04 s times the
# speed (docs/sim_arm.md), so phase stopping starts at 0.05 rad; a push beyond 5 N m slows the
# motion, one of 15 N m holds it. A stale state is one older than 0.1 s (shared machines stall
# processes for tens of ms now and then).
driver: iiwa
status_rate: 50
robot:
  state_timeout: 0.1
  torque: {slow_from: 5, halt_at: 15}
  tracking:
    slow_from: 0.05
    halt_at: 0.1
    pause_beyond: 0.3
    stop_beyond: 0.6
