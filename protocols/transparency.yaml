# Transparency of the PHANTOM model of 001_4e2ed895d99ab215.txt with and without cancellation of
# its dynamics: 001's test, a 4 N force chirp (0-100 Hz over 30 s) against 50 N/m virtual springs,
# the stylus held by a passive hand. Conditions: no compensation (gravity only), the model-based
# compensation of the friction study (004 Eq. 4, inertia and viscous friction) and 001's adaptive
# cancellation (least squares online, Eq. 7-13). `study report` writes bandwidth.csv, the table
# beside 001's 7 -> 35 Hz and the Bode figure; `study lab transparency RUN` prints each trial's.
study: transparency
description: Compensation (none / model-based / adaptive) on the PHANTOM model, 001's chirp test
seed: 20261220

participants:
  count: 4
  model: passive_grip               # grip stiffness and damping per participant (estimates)

device:
  model: phantom_premium            # device_models/phantom_premium.yaml
  # 001's Eq. 6 adds joint stiffness K and damping B to the PHANTOM's Lagrangian and identifies
  # them online; it publishes no values. Estimates, large enough to be felt at the handle
  # (0.3 N m/rad ~ 7 N/m, 0.01 N m s/rad ~ 0.2 N s/m at 0.2 m) and unknown to the a priori model:
  stiffness: [0.3, 0.3, 0.3]        # N m/rad
  damping: [0.01, 0.01, 0.005]      # N m s/rad (on top of the sidecar's viscous friction)

controller:
  rate_hz: 1000.0                   # PHANTOM servo loop
  velocity_filter_hz: 300.0         # estimate: inertia compensation needs a short lag
  chain:
    - {stage: gravity_compensation} # set by the factor below

environment:
  type: virtual_springs
  stiffness: 50.0                   # N/m (001)

task:
  type: transparency_chirp
  amplitude_n: 4.0                  # N (001)
  start_hz: 0.0                     # Hz (001)
  end_hz: 100.0                     # Hz (001)
  duration_s: 30.0                  # s (001)

factors:
  compensation:
    path: controller.chain
    levels:
      none:
        - {stage: gravity_compensation}
      model_based:                  # 004 Eq. 4: the device's viscous friction (sidecar) in
        - {stage: gravity_compensation}   # joint space, 70 % of M qdd_hat + C qd
        - {stage: model_based_compensation, space: joint, mu: [0.0331, 0.0331, 0.01945],
           inertia_gain: 0.7, acceleration_filter_hz: 300.0}
      adaptive:                     # 001: gravity, springs and dynamics estimated online
        - {stage: adaptive_cancellation, gain: 0.7, acceleration_filter_hz: 300.0}

conditions: full_factorial
repetitions: 1

order:
  within_participant: shuffle_all

trial:
  questions: {}

analysis:
  dvs: [bandwidth_hz]
  within: [compensation]
  aggregate: mean
