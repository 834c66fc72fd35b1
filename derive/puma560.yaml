# Unimation PUMA 560, 6 revolute joints, standard Denavit-Hartenberg convention.
# Kinematic and inertial data as compiled in P. Corke and B. Armstrong-Helouvry, "A search for
# consensus among model parameters reported for the PUMA 560 robot", Proc. IEEE ICRA 1994,
# pp. 1608-1613 (the values of Peter Corke's Robotics Toolbox, mdl_puma560, "params of 8/95").
# Rigid-body part only: motor armature inertia, gear ratios and friction are not modelled.
# Link 1 has no reported mass (m = 0); its inertia about the joint-1 axis is kept.
# Inertia tensors are about the link's centre of mass, in the link frame.
name: puma560
description: Unimation PUMA 560 (standard DH, Corke and Armstrong-Helouvry 1994)
kinematics: dh
gravity: [0, 0, -9.81]
links:
  - {name: waist, joint: revolute, a: 0, alpha: 90 deg, d: 0, mass: 0,
     com: [0, 0, 0], inertia: {xx: 0, yy: 0.35, zz: 0}}
  - {name: shoulder, joint: revolute, a: 0.4318, alpha: 0, d: 0, mass: 17.4,
     com: [-0.3638, 0.006, 0.2275], inertia: {xx: 0.13, yy: 0.524, zz: 0.539}}
  - {name: elbow, joint: revolute, a: 0.0203, alpha: -90 deg, d: 0.15005, mass: 4.8,
     com: [-0.0203, -0.0141, 0.070], inertia: {xx: 0.066, yy: 0.086, zz: 0.0125}}
  - {name: wrist_roll, joint: revolute, a: 0, alpha: 90 deg, d: 0.4318, mass: 0.82,
     com: [0, 0.019, 0], inertia: {xx: 1.8e-3, yy: 1.3e-3, zz: 1.8e-3}}
  - {name: wrist_pitch, joint: revolute, a: 0, alpha: -90 deg, d: 0, mass: 0.34,
     com: [0, 0, 0], inertia: {xx: 0.3e-3, yy: 0.4e-3, zz: 0.3e-3}}
  - {name: wrist_yaw, joint: revolute, a: 0, alpha: 0, d: 0, mass: 0.09,
     com: [0, 0, 0.032], inertia: {xx: 0.15e-3, yy: 0.15e-3, zz: 0.04e-3}}
controller:
  # Not from the paper. Rigid-body inertia only (no motor armature), so the wrist joints are very
  # light (M66 = 4e-5 kg m^2): gains are set per joint from the largest diagonal inertia M_ii over
  # the workspace for a critically damped omega = 8 rad/s (kp = omega^2 M_ii, kv = 2 omega M_ii),
  # which keeps kv_i h / M_ii far below 1 at the 1 kHz step (the paper's gains would be unstable
  # there for the wrist).
  linear:
    kp: [250, 180, 25, 0.12, 0.04, 0.0025]
    kv: [60, 45, 6, 0.03, 0.01, 0.0006]
  nonlinear:
    kp: [250, 180, 25, 0.12, 0.04, 0.0025]
    kv: [60, 45, 6, 0.03, 0.01, 0.0006]
    alpha: [1, 1, 1, 1, 1, 1]
    beta: [1, 1, 1, 1, 1, 1]
trajectory:
  q_d: ["0.5*sin(pi*t/2)", "0.4*cos(pi*t/2)", "-0.3*sin(pi*t/2)",
        "0.5*sin(pi*t)", "0.3*cos(pi*t)", "0.5*sin(pi*t)"]
simulation:
  t_final: 10
  rate_hz: 1000
