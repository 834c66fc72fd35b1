# Universal Robots UR5e, 6 revolute joints, from a URDF.
#
# Source: ur5e.urdf beside this file, a plain URDF expanded with xacro 2.1.1 from Universal Robots'
# ROS 2 description, github.com/UniversalRobots/Universal_Robots_ROS2_Description, commit
# 2221ec0f720fb1af99339eb891639b499b62f1da (tag 2.4.5, 2024-10-14), urdf/ur_macro.xacro with
# config/ur5e/{default_kinematics,physical_parameters,joint_limits}.yaml (BSD-3-Clause). The
# URDF's header says how it was made and what it contains.
#
# Chain base_link -> tool0: base_link is the REP-103 base frame (z up along joint 1, x forward;
# UR's own "Base" frame is base_link turned by pi about z), joints shoulder_pan, shoulder_lift,
# elbow, wrist_1, wrist_2, wrist_3 in that order, q = 0 is the vendor's zero (arm stretched out
# horizontally along +x of base_link; tool0 at (0.8172, 0.2329, 0.0628) m). Torque limits come
# from the URDF's effort limits (150, 150, 150, 28, 28, 28 N m, UR's published maximum joint
# torques). Inertial data as the vendor gives them: masses and centres of mass after UR's "DH
# parameters for calculations of kinematics and dynamics" article, tensors a cylinder
# approximation; rigid-body part only (no rotor inertia, no friction: the URDF's damping and
# friction are 0). The base link's 4 kg is fixed to the base and does not act.
name: ur5e
description: Universal Robots UR5e 6-DoF arm (URDF from Universal Robots' ROS 2 description, tag 2.4.5)
urdf: {file: ur5e.urdf, base: base_link, tip: tool0}
gravity: [0, 0, -9.81]
controller:
  # Not from a source. Rigid-body inertia only, so the wrist joints are very light
  # (M66 = 1.3e-4 kg m^2, constant): gains are set per joint from the largest diagonal inertia
  # M_ii over 20000 random q within the URDF joint limits (+-2 pi; elbow +-pi),
  # max M_ii = 4.32, 4.17, 0.843, 0.0252, 6.18e-3, 1.32e-4 kg m^2, for a critically damped
  # omega = 8 rad/s: kp = omega^2 M_ii, kv = 2 omega M_ii, rounded to 2 significant digits
  # (kv_i h / M_ii = 0.016 at the 1 kHz step).
  linear:
    kp: [280, 270, 54, 1.6, 0.4, 0.0085]
    kv: [69, 67, 13, 0.4, 0.099, 0.0021]
  nonlinear:
    kp: [280, 270, 54, 1.6, 0.4, 0.0085]
    kv: [69, 67, 13, 0.4, 0.099, 0.0021]
    alpha: [1, 1, 1, 1, 1, 1]
    beta: [1, 1, 1, 1, 1, 1]
trajectory:
  # small motions about the vendor's zero (the joint limits are +-2 pi, elbow +-pi)
  q_d: ["0.5*sin(pi*t/2)", "-0.3*sin(pi*t/2)", "0.4*sin(pi*t/2)", "0.4*cos(pi*t/2)",
        "0.3*cos(pi*t)", "0.5*sin(pi*t)"]
simulation:
  t_final: 4
  rate_hz: 1000
