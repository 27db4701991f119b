primitives: [curve2d.yaml]
rate: 500
status_rate: 5
channels: {setpoint: S, status: T, target: U, phase: V}
library: lib.yaml
limits:
  position_min: [-1, -1]
  position_max: [1, 1]
  velocity: [2, 2]
  acceleration: [10, 10]
  max_speed_scale: 1.5
initial_position: [0.5, 0]
realtime: {scheduling: other, priority: 1, cpu: 0, lock_memory: false, enforce: false}
