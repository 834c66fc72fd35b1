# Franka Emika Panda, 7 revolute joints, modified Denavit-Hartenberg convention (Craig), no gripper.
#
# Sources
# - Kinematics: Franka Emika, "Robot and interface specifications / Control parameters",
#   https://frankaemika.github.io/docs/control_parameters.html, section "Denavit-Hartenberg
#   parameters" ("derived following Craig's convention"); source text github.com/frankaemika/docs,
#   source/control_parameters.rst at commit 321d1f13ddf37eb99943497d84905f0fc24afd5b (2023-02-23,
#   the last revision whose table is titled for the Panda; the current revision gives the same
#   table for the Franka Research 3). Table (a m, d m, alpha rad, theta rad):
#     joint 1: 0, 0.333, 0, q1          joint 5: -0.0825, 0.384, -pi/2, q5
#     joint 2: 0, 0, -pi/2, q2          joint 6: 0, 0, pi/2, q6
#     joint 3: 0, 0.316, pi/2, q3       joint 7: 0.088, 0, pi/2, q7
#     joint 4: 0.0825, 0, pi/2, q4      flange: 0, 0.107, 0, 0 (fixed; not modelled here)
#   Each row i holds Craig's a_{i-1}, alpha_{i-1}, d_i, theta_i, i.e. exactly the `a`, `alpha`,
#   `d`, `theta` of link entry i below. Frame 0 is the base (Franka link0, z up along joint 1);
#   frame i is Franka's frame i (the franka_description URDF links panda_link1 ... panda_link7 are
#   these frames), q = 0 is the vendor's zero. Torque limits: tau_max of the same page's Panda joint
#   table (source/control-parameters-joint-panda.csv, same commit).
# - Inertial parameters: C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca, "Dynamic
#   Identification of the Franka Emika Panda Robot With Retrieval of Feasible Parameters Using
#   Penalty-Based Optimization", IEEE Robotics and Automation Letters 4(4):4147-4154, 2019,
#   doi:10.1109/LRA.2019.2931248; the retrieved feasible parameters p-hat, Tables VIII (masses,
#   centres of mass) and IX (inertia tensors) of the paper's supplementary material (revised
#   version of October 15th, 2019), as distributed in the authors' repository
#   github.com/marcocognetti/FrankaEmikaPandaDynModel (commit
#   24d85ce4e648e2e894c832bfeee9b16711eb1a1a, 2022-09-19),
#   pdf/RA-L_2019_PandaDynIdent_SUPPLEMENTARY_MATERIAL.pdf; the same numbers are in that
#   repository's matlab/ConvertDynPars2VREP/DynPars2VREP.m and in franka_ros'
#   franka_description/robots/common/inertial.yaml. The repository's code is GPL-3.0; only the
#   published numbers are used here, none of its code.
#   Conventions checked: the authors' link frames are the Craig frames of the table above
#   (matlab/utils/Load_Franka_DH.m with FramesChainFromDH.m, 'modified'); c_i and the tensors are
#   in frame i; the tensors are about the centre of mass (barycentric), as `inertia` here wants,
#   so no conversion was needed: the repository's parameters_retrieval/main.m says its
#   coefficients use "the inertia tensors expressed w.r.t. link CoMs", DynPars2VREP.m moves them
#   to the link frame with Steiner's theorem, and the supplement's coefficients pi(p-hat)
#   (Table III, 4th column; the authors' get_Panda_coefficients_expanded.m) are reproduced from
#   the numbers below for 37 of its 41 printed entries with that reading (e.g. J7zz = I7zz +
#   m7 (c7x^2 + c7y^2) = 0.0049) against 13 of 41 with the tensors read as about the frame
#   origin. (The 4 others, rows 17, 21, 25, 39, disagree under either reading; row 39,
#   c5y m5 - c6z m6 = 0.0679 against 0.0824 printed, has no tensor in it: an inconsistency inside
#   the supplement, not a convention.)
#   c1z is "don't care" in Table VIII (it has no effect on the dynamics); 0 is used, as in
#   DynPars2VREP.m (franka_ros uses -0.04762).
#   Rigid-body part only: no separate rotor inertia or friction term. The authors' closed-form
#   M(q), g(q) (their cpp/ and matlab/dyn_model_panda/) are built on their least-squares dynamic
#   coefficients pi-hat_{R-E} (Table III, 2nd column), not on p-hat: they differ from this model
#   by 2 % (median, 5 % max) in M and 0.4 % (1.8 % max) in g over random q (e.g. M77 = 0.00127
#   there, 0.00491 here).
# - Joint friction, identified in the same paper (supplement Table I), NOT modelled here:
#     tau_f,j = phi1_j / (1 + exp(-phi2_j (dq_j + phi3_j))) - phi1_j / (1 + exp(-phi2_j phi3_j))
#     phi1 [N m]   = 5.4615e-01, 0.87224, 6.4068e-01, 1.2794e+00, 8.3904e-01, 3.0301e-01, 5.6489e-01
#     phi2 [s/rad] = 5.1181e+00, 9.0657e+00, 1.0136e+01, 5.5903e+00, 8.3469e+00, 1.7133e+01, 1.0336e+01
#     phi3 [rad/s] = 3.9533e-02, 2.5882e-02, -4.6070e-02, 3.6194e-02, 2.6226e-02, -2.1047e-02, 3.5526e-03
#   (the same numbers in the repository's matlab/dyn_model_panda/get_FrictionTorque.m and
#   cpp/panda_dyn_model_example/include/franka_model.h). The supplement's classical
#   identification with the linear model tau_f = fv dq + fc sign(dq) + fo (Table III, column
#   pi-hat_CLS; the reverse-engineered pi-hat_{R-E} has no friction) gives
#     fv [N m s/rad] = 0.0665, 0.1987, 0.0399, 0.2257, 0.1023, -0.0132, 0.0638
#     fc [N m]       = 0.2450, 0.1523, 0.1827, 0.3591, 0.2669, 0.1658, 0.2109
#     fo [N m]       = -0.1073, -0.1566, -0.0686, -0.2522, 0.0045, 0.0910, -0.0127
name: panda
description: Franka Emika Panda 7-DoF arm without gripper (modified DH, Franka docs; identified inertial parameters of Gaz et al., RA-L 2019)
kinematics: mdh
gravity: [0, 0, -9.81]
links:
  - {name: link1, joint: revolute, a: 0, alpha: 0, d: 0.333, mass: 4.970684,
     com: [3.875e-03, 2.081e-03, 0],
     inertia: {xx: 7.0337e-01, yy: 7.0661e-01, zz: 9.1170e-03, xy: -1.3900e-04, xz: 6.7720e-03, yz: 1.9169e-02}}
  - {name: link2, joint: revolute, a: 0, alpha: -90 deg, d: 0, mass: 0.646926,
     com: [-3.141e-03, -2.872e-02, 3.495e-03],
     inertia: {xx: 7.9620e-03, yy: 2.8110e-02, zz: 2.5995e-02, xy: -3.9250e-03, xz: 1.0254e-02, yz: 7.0400e-04}}
  - {name: link3, joint: revolute, a: 0, alpha: 90 deg, d: 0.316, mass: 3.228604,
     com: [2.7518e-02, 3.9252e-02, -6.6502e-02],
     inertia: {xx: 3.7242e-02, yy: 3.6155e-02, zz: 1.0830e-02, xy: -4.7610e-03, xz: -1.1396e-02, yz: -1.2805e-02}}
  - {name: link4, joint: revolute, a: 0.0825, alpha: 90 deg, d: 0, mass: 3.587895,
     com: [-5.317e-02, 1.04419e-01, 2.7454e-02],
     inertia: {xx: 2.5853e-02, yy: 1.9552e-02, zz: 2.8323e-02, xy: 7.7960e-03, xz: -1.3320e-03, yz: 8.6410e-03}}
  - {name: link5, joint: revolute, a: -0.0825, alpha: -90 deg, d: 0.384, mass: 1.225946,
     com: [-1.1953e-02, 4.1065e-02, -3.8437e-02],
     inertia: {xx: 3.5549e-02, yy: 2.9474e-02, zz: 8.6270e-03, xy: -2.1170e-03, xz: -4.0370e-03, yz: 2.2900e-04}}
  - {name: link6, joint: revolute, a: 0, alpha: 90 deg, d: 0, mass: 1.666555,
     com: [6.0149e-02, -1.4117e-02, -1.0517e-02],
     inertia: {xx: 1.9640e-03, yy: 4.3540e-03, zz: 5.4330e-03, xy: 1.0900e-04, xz: -1.1580e-03, yz: 3.4100e-04}}
  - {name: link7, joint: revolute, a: 0.088, alpha: 90 deg, d: 0, mass: 7.35522e-01,
     com: [1.0517e-02, -4.252e-03, 6.1597e-02],
     inertia: {xx: 1.2516e-02, yy: 1.0027e-02, zz: 4.8150e-03, xy: -4.2800e-04, xz: -1.1960e-03, yz: -7.4100e-04}}
torque_limits: [87, 87, 87, 87, 12, 12, 12]
controller:
  # Not from a source. Gains per joint from the largest diagonal inertia M_ii over 20000 random q
  # within the joint limits (Franka's Panda table: q1, q3, q5, q7 +-2.8973, q2 +-1.7628,
  # q4 -3.0718 ... -0.0698, q6 -0.0175 ... 3.7525 rad), max M_ii = 3.13, 3.15, 1.21, 0.822,
  # 0.0386, 0.0334, 0.00491 kg m^2, for a critically damped omega = 8 rad/s:
  # kp = omega^2 M_ii, kv = 2 omega M_ii, rounded to 2 significant digits.
  linear:
    kp: [200, 200, 78, 53, 2.5, 2.1, 0.31]
    kv: [50, 50, 19, 13, 0.62, 0.53, 0.079]
  nonlinear:
    kp: [200, 200, 78, 53, 2.5, 2.1, 0.31]
    kv: [50, 50, 19, 13, 0.62, 0.53, 0.079]
    alpha: [1, 1, 1, 1, 1, 1, 1]
    beta: [1, 1, 1, 1, 1, 1, 1]
trajectory:
  # small motions about Franka's start pose q = (0, -pi/4, 0, -3 pi/4, 0, pi/2, pi/4)
  # (franka_ros franka_control/config/start_pose.yaml), inside the joint limits (q = 0 is not:
  # joint 4 must stay below -0.0698 rad)
  q_d: ["0.4*sin(pi*t/2)", "-pi/4 + 0.3*sin(pi*t/2)", "0.3*sin(pi*t/2)", "-3*pi/4 + 0.3*cos(pi*t/2)",
        "0.4*sin(pi*t)", "pi/2 + 0.3*cos(pi*t)", "pi/4 + 0.5*sin(pi*t)"]
simulation:
  t_final: 4
  rate_hz: 1000
  q0: [0, -45 deg, 0, -135 deg, 0, 90 deg, 45 deg]
