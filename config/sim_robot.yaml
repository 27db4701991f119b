# aldmpd with the simulated robot in the loop (scripts/demo.sh; docs/daemon.md, "Robot in the
# loop"): aldmpd --config config/sim_robot.yaml --primitive FILE.yaml, next to aldmp_sim_robot.
# A stale state is one older than 0.1 s here (the default is 5 ticks): the demo runs on shared
# machines that stall processes for tens of ms now and then.
status_rate: 50
robot:
  state: true
  state_timeout: 0.1
  tracking:
    slow_from: 0.02
    halt_at: 0.05
    pause_beyond: 0.3
    stop_beyond: 0.6
