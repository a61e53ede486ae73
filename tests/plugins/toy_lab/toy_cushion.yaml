study: toy-cushion
description: the platform's own wall-reach task against the lab's cushion (an environment plug-in)
seed: 12
participants:
  count: 2
  model: synthetic
device:
  model: one_dof
controller:
  rate_hz: 1000.0
  velocity_filter_hz: 100.0
environment:
  type: toy_cushion
  position: 0.0
  stiffness: 500.0
  damping: 2.0
task:
  type: wall_reach
  start: -0.05
  target: 0.01
  hold_s: 0.5
  time_limit_s: 3.0
factors:
  cushion:
    path: environment.stiffness
    levels: {soft: 300.0, hard: 1500.0}
repetitions: 1
trial:
  questions:
    stiffness:
      text: How stiff did the cushion feel? (1 very soft, 7 very hard)
      scale: [1, 7]
      feature: felt_stiffness
analysis:
  dvs: [stiffness]
  within: [cushion]
