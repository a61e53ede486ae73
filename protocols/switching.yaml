# Switching between the two virtual environments of 002_d3fe6f2089448373.txt (its Sect. 3: A and
# B, each passive alone) on the 1-DOF device, with synthetic participants reaching into them.
# Factors: the guard (switch when asked, or only when 002's hybrid-passivity condition, Eq. 10,
# holds) x the switch requests (002's state-dependent rule "A when x2 x3 >= 0, else B", or the
# user asking for the other environment every 40 ms or every 100 ms). 002 shows the naive
# state-dependent switching diverging and requests every 0.04 s missing switches under the guard.
# Each trial records the active environment per sample; trials.csv counts switches, missed
# switches and the longest wait (study/environments/switched.py).
study: switching
description: Guard (none / hybrid passivity) x switch requests (state rule / 40 ms / 100 ms), 1-DOF
seed: 20261221

participants:
  count: 8
  model: synthetic                 # hand impedance and Weber-law judgement (synthetic.py)

device:
  model: one_dof                   # device_models/one_dof.yaml

controller:
  rate_hz: 1000.0                  # Hz (002: T = 1 ms)
  velocity_filter_hz: 100.0        # Hz

environment:
  type: switched_environment       # A and B with 002's parameters (switched_config.py)
  position: 0.0                    # m: the handle engages the environment here
  coupling_damping: 12.0           # N s/m, 002's b*
  guard: none                      # set by the factor below
  policy: skip                     # 002's (b): a pending request is dropped by a newer one
  request_period_s: null           # set by the factor below

task:
  type: wall_reach
  start: -0.05                     # m
  target: 0.01                     # m, 1 cm into the environment
  hold_s: 2.0                      # s: long enough for 20 requests every 100 ms
  time_limit_s: 4.0

factors:
  guard:
    path: environment.guard
    levels: {naive: none, guarded: passive_hybrid}
  requests:
    path: environment.request_period_s
    levels: {state_rule: null, every_40ms: 0.04, every_100ms: 0.1}

conditions: full_factorial
repetitions: 2

order:
  within_participant: shuffle_all

trial:
  questions:
    stiffness:
      text: How stiff did the object feel? (1 very soft, 7 very hard)
      scale: [1, 7]
      feature: felt_stiffness
    smoothness:
      text: How free of vibration was the contact? (1 strong vibration, 7 none)
      scale: [1, 7]
      feature: smoothness

analysis:
  dvs: [smoothness, vibration_rms_n, missed_switches]   # the object is soft: every
                                   # stiffness answer is 1 (about 16 N/m felt)
  within: [guard, requests]
  aggregate: mean
