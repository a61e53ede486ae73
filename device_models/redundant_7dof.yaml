# 7-DOF redundant haptic arm of 003_477622b73940a82c.txt (Baser and Konukseven 2014): PHANTOM-like
# with an extra shoulder joint (joint3, rotation about the upper arm). Kinematics and rigid-body
# inertia in redundant_7dof.urdf. Each value names its source; "estimate" marks a value no source
# gives. Per-joint lists follow `joints`.
type: arm
urdf: redundant_7dof.urdf
handle_frame: handle         # wrist centre, where 003's positional Jacobian is taken
joints: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]
gravity: [0.0, 0.0, -9.81]   # m/s^2, URDF world frame (z up, joint1 vertical); standard gravity
viscous_friction: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # N m s/rad; 003 measures the total
                             #   physical damping of each joint, given under damping
damping:                     # N m s/rad. 003 measured each joint's stiffness limit at 1 kHz and
                             #   read its damping from it with K < 2 b / T, which holds for an
                             #   ideal loop. The limit it measured is that of its real loop, with
                             #   the actuators below; so each value is the damping for which the
                             #   joint's loop at home (the others held), with those actuators,
                             #   is stable up to 003's measured limit (the exact limit of
                             #   study.stability.zwidth; tests/devices/test_arm_models.py checks it)
  - 0.06788    # 003: joint 1, limit 41 N m/rad (2 b / T would give b = 0.0205)
  - 0.04805    # 003: joint 2, limit 29 N m/rad (2 b / T: 0.0145)
  - 0.04805    # estimate: the redundant shoulder joint, taken equal to joint 2 (003 does not
               #   report it)
  - 0.0116     # 003: the elbow, its critical joint, limit 7 N m/rad (2 b / T: 0.0035). 003
               #   reports "joints 1, 2 and 3" of the positioning stage without the redundant
               #   joint: its elbow test (Fig. 4) goes unstable at 7 N m/rad, the third value
  - 5.0e-4     # estimate: wrist joints (Faulhaber mini-motors with gearheads)
  - 5.0e-4     # estimate
  - 5.0e-4     # estimate
stiffness: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # N m/rad; estimate: rigid joints (003's 41,
                             #   29, 7 N m/rad are virtual-stiffness stability limits, not springs)
rest_angle: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # rad; no spring
armature:                    # kg m^2, eta^2 J_m
  - 1.0e-4     # estimate: capstan 10 x 10 x rotor 1.0e-6 kg m^2 (Maxon brushless, 003)
  - 1.0e-4     # estimate: same
  - 1.0e-4     # estimate: same
  - 1.0e-4     # estimate: same
  - 1.28e-5    # estimate: gearhead 16 x 16 x rotor 5.0e-8 kg m^2 (Faulhaber mini-motor, 003)
  - 1.28e-5    # estimate: same
  - 1.28e-5    # estimate: same
torque_limit:                # N m at the joint
  - 1.5        # estimate: PHANTOM-class positioning stage
  - 1.5        # estimate
  - 1.5        # estimate
  - 1.5        # estimate
  - 0.05       # estimate: wrist mini-motors
  - 0.05       # estimate
  - 0.05       # estimate
encoder_resolution:          # rad per count at the joint
  - 1.5708e-4  # 2 pi / (4 x 1000 x 10): 1000 ppr encoders (003), quadrature and capstan 10
               #   (estimates)
  - 1.5708e-4  # same
  - 1.5708e-4  # same
  - 1.5708e-4  # same
  - 1.9175e-4  # 2 pi / (4 x 512 x 16): 512 ppr encoders (003), quadrature and gearhead 16
               #   (estimates)
  - 1.9175e-4  # same
  - 1.9175e-4  # same
home: [0.0, 1.5707963267948966, 0.0, 1.5707963267948966, 0.0, 0.0, 0.0]   # rad; 003's
                             #   6-DOF-PHANTOM-like posture: upper arm forward, forearm down,
                             #   redundant joint at home
substeps: 2                  # RK4 steps per controller period; the light wrist is the fastest
                             #   part. Undamped arm falling from joint speeds up to 2 rad/s: energy
                             #   error ~6e-7 of its initial kinetic energy over 3 s at 1 kHz
                             #   (1 sub-step: ~1e-5; semi-implicit Euler, 16 sub-steps: ~3e-2)
command_delay_samples: 1     # estimate: 003's loop (MATLAB Real-Time Windows Target, MF-624 I/O
                             #   card, 1 kHz) writes the torque computed from one sample's
                             #   encoder reading at the next; 003 names computation delay among
                             #   what makes a device active but gives no figure
amplifier_bandwidth_hz: 1000.0   # estimate: the current loops of 003's Maxon DES 50/5 and LSC
                             #   30/2 servoamplifiers, corner taken at the 1 kHz servo rate (no
                             #   figure of the maker's was at hand)
