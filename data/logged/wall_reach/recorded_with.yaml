# The protocol that recorded the sample logged sessions in data/logged/wall_reach/ (see
# data/logged/README.md): the virtual-wall study with two synthetic participants, each
# condition once. Not a log itself (only .mcap and .csv files are read as logs).
study: virtual-wall-sample
description: The sample logged sessions, two synthetic participants, each condition once
seed: 20261220

participants:
  count: 2
  model: synthetic
  population:                      # literature defaults are in study/participants/synthetic.py
    hand_stiffness: {mean: 400.0, sd: 120.0, min: 200.0, max: 1000.0}   # N/m

device:
  model: one_dof                   # device_models/one_dof.yaml; override any parameter here

controller:
  rate_hz: 1000.0                  # Hz
  velocity_filter_hz: 100.0        # Hz

environment:
  type: virtual_wall
  position: 0.0                    # m
  stiffness: 1000.0                # N/m (set by the factor below)
  damping: 1.0                     # N s/m
  coupling: null                   # set by the factor below

task:
  type: wall_reach
  start: -0.05                     # m
  target: 0.01                     # m, 1 cm beyond the wall surface
  hold_s: 1.0
  time_limit_s: 3.0

factors:
  wall:
    path: environment.stiffness
    levels: {soft: 500.0, medium: 1000.0, hard: 2000.0}
  coupling:
    path: environment.coupling
    levels:
      direct: null
      coupled: {stiffness: 1500.0, damping: 5.0}

conditions: full_factorial
repetitions: 1

blocks:
  by: coupling

order:
  within_participant: shuffle_within_repetition
  counterbalance: williams

trial:
  questions:
    stiffness:
      text: How stiff did the wall feel? (1 very soft, 7 very hard)
      scale: [1, 7]
      feature: felt_stiffness
    smoothness:
      text: How free of vibration was the contact? (1 strong vibration, 7 none)
      scale: [1, 7]
      feature: smoothness

analysis:
  dvs: [stiffness, smoothness, felt_stiffness_n_per_m]
  within: [wall, coupling]
  aggregate: mean
