# Kinova Gen3 7-DoF (spherical wrist, no vision module), 7 revolute joints, standard
# Denavit-Hartenberg convention.
#
# Sources
# - Frames: Kinova, "KINOVA Gen3 Ultra lightweight robot - User Guide" (EN-UG-014), the
#   classical DH parameter table and frame drawing of the 7 DoF spherical-wrist robot (pp. 204-205
#   of the revision reproduced in github.com/mattking-smith/Denavit-Hartenberg-Kinematics; page
#   numbers differ between revisions; revision r9.1:
#   https://artifactory.kinovaapps.com/ui/api/v1/download?repoKey=generic-documentation-public&path=Documentation%252FGen3%252FTechnical%2520documentation%252FUser%2520Guide%252FEN-UG-014-Gen3-Ultra-lightweight-user-guide-r9.1.pdf).
#   The table there has a fixed base row (alpha = 180 deg, so its frame 0 points z down),
#   d1..d7 = -(156.4+128.4), -(5.4+6.4), -(210.4+210.4), -(6.4+6.4), -(208.4+105.9), 0,
#   -(105.9+61.5) mm, alpha1..6 = 90 deg, alpha7 = 180 deg, theta1 = q1, theta2..7 = q + 180 deg.
# - Numbers (lengths, masses, centres of mass, inertias): Kinova's robot description,
#   github.com/Kinovarobotics/ros2_kortex, kortex_description/arms/gen3/7dof/urdf/gen3_macro.xacro
#   (commit 6a9960eb8c672ef32f7f12a90e12dad4d797df06, 2025-11-19), macro load_arm with
#   vision:=false (the default of kortex_description/robots/gen3.xacro), use_external_cable:=false.
#   The same values are in Kinovarobotics/ros_kortex (ROS 1), same path, commit d8f9cc38.
#   Its joint offsets are the User Guide's millimetres unrounded (d1 = 0.15643 + 0.12838 m, ...).
#   One difference: in the URDF the axes 5/6 and 6/7 meet 2 x 0.17505 mm apart along axis 6,
#   where the User Guide table has d6 = 0; d6 = -0.0003501 m below keeps the URDF geometry.
#
# Frames: the base frame is the URDF base_link (z up, along the joint-1 axis). Frame i (i >= 1)
# is the User Guide's DH frame i; frame 7 is the tool-flange frame (URDF end_effector_link).
# Folding the table's 180 deg base row into link 1 gives d1 = +0.28481, alpha1 = -90 deg and
# reverses joint 1: with q_K the vendor's joint angles (Kortex API / URDF joint_1..joint_7, rad)
#   q1 = -q_K1,   q_i = q_K,i for i = 2..7,   so q = 0 is the vendor's zero (arm straight up)
# and tau1 = -tau_K1. The URDF writes its right angles as 1.5708 and 3.1416 rad; exact 90 and
# 180 deg are used here.
#
# Inertial data: each URDF link's COM and centroidal tensor, moved into DH frame i by the fixed
# transform X_i (frame i -> URDF link i, a signed axis permutation plus an offset along the link,
# computed at q = 0 and checked constant over q): com = R c + p, I = R I_urdf R^T.
# Rigid-body part only: actuator rotor inertia, friction and the (fixed) base link are not
# modelled.
name: kinova_gen3
description: Kinova Gen3 7-DoF arm, no vision module (standard DH, Kinova User Guide EN-UG-014 and ros2_kortex URDF)
kinematics: dh
gravity: [0, 0, -9.81]
links:
  - {name: shoulder, joint: revolute, a: 0, alpha: -90 deg, d: 0.28481, theta: 0, mass: 1.3773,
     com: [-2.3e-05, 0.05502, 0.010364],
     inertia: {xx: 0.00457, yy: 0.001409, zz: 0.004831, xy: 2e-06, xz: -1e-06, yz: -0.000448}}
  - {name: half_arm_1, joint: revolute, a: 0, alpha: 90 deg, d: -0.01175, theta: 180 deg,
     mass: 1.1636, com: [4.4e-05, -0.006903, -0.09958],
     inertia: {xx: 0.011088, yy: 0.011255, zz: 0.001072, xy: 0, xz: -5e-06, yz: -0.000691}}
  - {name: half_arm_2, joint: revolute, a: 0, alpha: 90 deg, d: -0.42076, theta: 180 deg,
     mass: 1.1636, com: [-4.4e-05, 0.092488, 0.006641],
     inertia: {xx: 0.010932, yy: 0.001043, zz: 0.011127, xy: -7e-06, xz: 0, yz: -0.000606}}
  - {name: forearm, joint: revolute, a: 0, alpha: 90 deg, d: -0.01275, theta: 180 deg,
     mass: 0.9302, com: [1.8e-05, -0.008631, -0.075478],
     inertia: {xx: 0.008147, yy: 0.008316, zz: 0.000631, xy: 0, xz: 1e-06, yz: -0.0005}}
  - {name: spherical_wrist_1, joint: revolute, a: 0, alpha: 90 deg, d: -0.31436, theta: 180 deg,
     mass: 0.6781, com: [1e-06, 0.042047, 0.009432],
     inertia: {xx: 0.001596, yy: 0.000399, zz: 0.001607, xy: 0, xz: 0, yz: -0.000256}}
  - {name: spherical_wrist_2, joint: revolute, a: 0, alpha: 90 deg, d: -0.0003501, theta: 180 deg,
     mass: 0.6781, com: [-1e-06, -0.00947495, -0.045483],
     inertia: {xx: 0.001641, yy: 0.001641, zz: 0.00041, xy: 0, xz: 0, yz: -0.000278}}
  - {name: bracelet, joint: revolute, a: 0, alpha: 180 deg, d: -0.167455, theta: 180 deg,
     mass: 0.364, com: [-9.3e-05, -0.000132, -0.03862],
     inertia: {xx: 0.000214, yy: 0.000223, zz: 0.00024, xy: 0, xz: -1e-06, yz: -2e-06}}
controller:
  # Not from a source. Rigid-body inertia only (no rotor inertia), so the joints are light:
  # gains are set per joint from the smallest effective inertia 1/(M^-1)_ii along the desired
  # motion (400 samples of q_d(t)): 2.9e-3, 0.25, 1.2e-3, 3.1e-2, 7.2e-4, 3.9e-3, 1.9e-4 kg m^2,
  # for a critically damped omega = 25 rad/s: kp = omega^2 I_i, kv = 2 omega I_i, rounded to
  # 2 significant digits. Near its upright zero this arm's M_11 is 0.008 kg m^2, not the 1.41 of
  # a stretched-out arm: gains sized from the latter made the 1 kHz zero-order-hold loop diverge
  # (h |eig(M^-1 Kv)| up to 9.5); these keep it at most 0.12 along the motion.
  linear:
    kp: [1.8, 160, 0.75, 19, 0.45, 2.5, 0.12]
    kv: [0.14, 13, 0.06, 1.6, 0.036, 0.2, 0.0094]
  nonlinear:
    kp: [1.8, 160, 0.75, 19, 0.45, 2.5, 0.12]
    kv: [0.14, 13, 0.06, 1.6, 0.036, 0.2, 0.0094]
    alpha: [1, 1, 1, 1, 1, 1, 1]
    beta: [1, 1, 1, 1, 1, 1, 1]
trajectory:
  # small motions about the vendor's zero, well inside the joint limits (q2 +-2.24, q4 +-2.57,
  # q6 +-2.09 rad)
  q_d: ["0.5*sin(pi*t/2)", "0.3*cos(pi*t/2)", "-0.4*sin(pi*t/2)", "0.4*cos(pi*t/2)",
        "0.5*sin(pi*t)", "0.3*cos(pi*t)", "0.5*sin(pi*t)"]
simulation:
  t_final: 4
  rate_hz: 1000
