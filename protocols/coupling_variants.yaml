# The task of the friction study (004_c3ba82d0c61c859a.txt) with its compensation on all three
# axes (mu = 3 kg/s) and the virtual coupling varied: the paper's mass-normalised PD coupling and
# two spring-damper couplings with absolute gains, each with the passivity controller on and off.
study: coupling-variants
description: Virtual coupling (3 levels) x passivity controller (on/off), friction task, 10 participants
seed: 2024

participants:
  count: 10
  model: synthetic                 # population defaults: study/participants/carrier.py

device:
  model: virtuose_6d_positioning   # device_models/virtuose_6d_positioning.{urdf,yaml}

controller:
  rate_hz: 1000.0
  velocity_filter_hz: 50.0         # estimate (004 gives none): the inertia compensation
                                   # differentiates the encoder twice; 100 Hz makes it chatter
  chain:                           # 004 Sect. 3.1 (Figs. 3, 5, 6)
    - {stage: gravity_compensation}
    - {stage: model_based_compensation, mu: [3.0, 3.0, 3.0], space: joint_at_handle,
       acceleration_filter_hz: 10.0}
    - {stage: pd_coupling, natural_frequency_hz: 10.0, damping_ratio: 0.7}
    - {stage: passivity_controller}  # on the device's port (004 Fig. 6); `observe: coupling`
                                     # watches the coupling's two-port instead (for stiff,
                                     # lightly damped couplings, see study/control/passivity.py)
    - {stage: low_pass, cutoff_hz: 100.0}

environment:
  type: pick_and_place             # 0.47 kg object, 8 cm cylinder (study/environments/pick_place.py)

task:
  type: pick_and_place

factors:
  coupling:
    path: "controller.chain[2]"
    levels:
      pd_10hz: {stage: pd_coupling, natural_frequency_hz: 10.0, damping_ratio: 0.7}
      stiff: {stage: spring_damper_coupling, stiffness: 2000.0, damping: 20.0}
      soft: {stage: spring_damper_coupling, stiffness: 400.0, damping: 8.0}
  passivity:
    path: "controller.chain[3].enabled"
    levels: {"on": true, "off": false}

conditions: full_factorial
repetitions: 2

order:
  within_participant: shuffle_all

trial:
  reference: real
  questions:
    realism:
      text: Did you find the task close to the real one? (1 not at all, 7 absolutely)
      scale: [1, 7]
      feature: realism
    perceived_load:
      text: Effort in virtual compared with real (1 much less, 4 same, 7 much more)
      scale: [1, 7]
      feature: perceived_load

analysis:
  dvs: [realism, perceived_load, effort_n]
  within: [coupling, passivity]
  aggregate: mean
