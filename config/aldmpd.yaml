# aldmpd configuration (docs/daemon.md). Every key is optional; shown are the defaults unless
# marked "example". Unknown keys are errors. Command-line --lcm-url and --primitive win.

rate: 1000            # ticks per second [Hz]; one setpoint per tick (a Drake driver: its
                      # rate unless given, iiwa 200, panda 1000)
status_rate: 10       # lcmt_status per second, at most 1000 (also soon after acknowledgements,
                      # at most every 5 ms, each status carrying the acks made since the last)
lcm_url: ""           # "" = LCM's default: env LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0

# The robot driver beside aldmpd (--driver; docs/daemon.md "With a KUKA iiwa / Franka Panda
# driver"): aldmp (lcmt_robot_state in, lcmt_setpoint out), iiwa (drake-iiwa-driver:
# lcmt_iiwa_status in, lcmt_iiwa_command out) or panda (drake-franka-driver: lcmt_panda_status
# in, lcmt_panda_command in position mode out, 7 joints). A Drake driver turns the robot loop on;
# lcmt_setpoint still goes out on channels.setpoint (for lcm-spy and plots).
driver: aldmp
driver_clock: driver  # a Drake driver: one tick per status (driver) | aldmpd's own rate (own)

channels:
  setpoint: ALDMP_SETPOINT   # lcmt_setpoint, every tick
  status: ALDMP_STATUS       # lcmt_status
  target: ALDMP_TARGET       # lcmt_target_command (start, goal)
  phase: ALDMP_PHASE         # lcmt_phase_command (pause, resume, stop, speed, seek, heartbeat)
  robot_state: ALDMP_ROBOT_STATE  # lcmt_robot_state from the robot's driver (robot loop on)
  pose_setpoint: ALDMP_POSE_SETPOINT  # lcmt_pose_setpoint, every tick (pose mode)
  pose_target: ALDMP_POSE_TARGET      # lcmt_pose_target (pose mode: start, goal pose)
  # driver_status: IIWA_STATUS        # a Drake driver's status and command; defaults IIWA_STATUS,
  # driver_command: IIWA_COMMAND      # IIWA_COMMAND (iiwa), PANDA_STATUS, PANDA_COMMAND (panda)
channel_prefix: ""           # put in front of every channel above (--channel-prefix), e.g. LEFT_;
                             # each name with it at most 63 bytes (LCM's limit: else exit 2)
robot_id: ""                 # carried by setpoints and statuses (--robot-id); robot states
                             # naming another robot are refused
# Pose mode (pose primitives, docs/daemon.md "Pose mode"): the frames of lcmt_pose_setpoint
# and limits on the norms (0 or left out: derived from the primitives like `limits`).
frame_id: world              # the parent frame
child_frame_id: tool         # the commanded frame
pose_limits:
  linear_velocity: 0         # |v| [m/s]
  linear_acceleration: 0     # |a| [m/s^2]
  angular_velocity: 0        # |omega| [rad/s]
  angular_acceleration: 0    # |omega_dot| [rad/s^2]
  linear_jerk: 0             # |jerk| [m/s^3]
  angular_jerk: 0            # |omega_ddot| [rad/s^3]
# joint_names: [x, y]        # example: one per DOF, carried by setpoints and statuses;
                             # default dof0, dof1, ...

# Primitive files (aldmp fit ... -o FILE.yaml) or folders of them (every *.yaml, in name
# order), relative to this file. All must have the same degrees of freedom and distinct names.
primitives:
  - ../examples/primitives   # example: curve2d.yaml (aldmp fit data/curve2d.csv -o ...)

# A library of primitives with their task parameters (aldmp library; docs/generalization.md):
# 'aldmp send start NAME --query Q' (NAME = the file's stem) generalizes it at Q on the LCM
# thread and runs the new primitive (examples; by default there is none).
# library: viapoints/library.yaml
# library_speed_from: 0          # AL-DMP: the speed profile of this entry (default: generalized)

# initial_position: [0.6, 0.0]   # example: held until the first start; default: the first
                                 # primitive's start

integrator: erk       # erk (ARKODE ERKStep, one step per tick) | cvode (Adams, adaptive)
stepper:
  erk_order: 4
  cvode_relative_tolerance: 1.0e-8
  cvode_absolute_tolerance: 1.0e-10
  acceleration: chain_rule   # chain_rule | fitted_profile (sddot of Eq. 38)
  start_ramp_time: 0.01      # [s] speed-scale ramp when a motion starts from rest
  speed_ramp_time: 0.2       # [s] ramp of pause, resume, stop and speed changes
  goal_time_constant: 0.05   # [s] first-order filter of goal changes
  finish_tolerance: 1.0e-6   # fraction of L: "finished" when |y - g| and T|ydot| are below it

realtime:
  scheduling: fifo    # fifo (SCHED_FIFO) | other; refused -> runs with SCHED_OTHER, says so
  priority: 80        # 1..99
  cpu: -1             # pin the tick thread to this CPU; -1 = anywhere
  lock_memory: true   # mlockall(MCL_CURRENT | MCL_FUTURE)
  enforce: false      # true: exit with an error instead of falling back

# Limits. Each per-DOF kind not given here is derived from the loaded primitives' own
# rollouts at speed scale 1 (docs/daemon.md, "Limits"): velocity = derived_factor x
# max_speed_scale x their peak |v|, acceleration = derived_factor x max_speed_scale^2 x their
# peak |a|, jerk = derived_factor x max_speed_scale^3 x their peak |jerk|, the position range =
# their range widened by (derived_factor - 1) x its extent on each side. The status says which
# limits are in force and where they came from. Goals and starts outside the position range
# are refused; velocity and acceleration are kept by slowing along the path (a cap on the speed
# scale), goal changes and approach moves are shaped within them, and the safety supervisor
# bounds whatever is left (the jerk: the published acceleration's change per tick).
limits:
  max_speed_scale: 2.0        # SPEED commands above this are refused
  derived_factor: 1.5         # margin of the derived limits over the primitives' peaks
  margin: 0.98                # fraction of the velocity/acceleration limits the cap aims at
#   position_min: [-1.0, -1.0]   # examples: configured limits replace the derived ones
#   position_max: [ 1.5,  1.5]
#   velocity: [2.0, 2.0]         # [/s]
#   acceleration: [20.0, 20.0]   # [/s^2]
#   jerk: [800.0, 800.0]         # [/s^3]

max_catch_up_ticks: 50   # a wake-up later than this integrates only this many periods
timing_window: 1000      # ticks of the p50/p99/max in the status

# The robot in the loop (docs/daemon.md, "Robot in the loop"), off by default (--robot-state).
# On: no setpoint until a valid lcmt_robot_state arrives, then a hold exactly there; starts
# begin where the robot is. The tracking error is max_j |measured_j - setpoint_j| in the DOFs'
# units (m or rad). Phase stopping multiplies the speed scale by a factor that falls smoothly
# from 1 at slow_from to 0 at halt_at; beyond pause_beyond the motion pauses (RESUME continues
# once the error is below it); beyond stop_beyond it brakes, moves to where the robot was
# measured and holds there (START again).
robot:
  state: false
  state_timeout: 0        # [s] older states are stale: stop within the limits, hold; 0 = 5 ticks
  error_filter_time: 0.01 # [s] low-pass of the tracking error
  commander_timeout: 0    # [s] no command message (HEARTBEAT included) for this long while
                          # moving: pause; 0 = not watched
  start_guard: 0          # [s] no setpoint until the first state is this old (driver iiwa: 0.3,
                          # drake-iiwa-driver aborts on a command within 0.25 s of its first status)
  # torque: {slow_from: 5, halt_at: 15}  # example [N m], a Drake driver: phase stopping on its
  #                         # joint_torque_external too (max over the joints, low-passed); off
  tracking:
    slow_from: 0.02
    halt_at: 0.05
    pause_beyond: 0.1
    stop_beyond: 0.2

# Authenticated commands (docs/daemon.md, "Authenticated commands"). Without a key (the
# default) commands are not authenticated: anything that reaches the LCM group can command.
auth:
  # key_file: aldmp.key       # example: aldmp keygen -o FILE (mode 0600, relative to this file;
                              # --auth-key wins): START, SET_GOAL, RESUME, SPEED, SEEK, pose
                              # targets and HEARTBEAT need a MAC with one of its keys
  require_for_halts: false    # true: STOP and PAUSE need a MAC too (default: they never do)
