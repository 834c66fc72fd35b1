# A SCARA-like arm for the saturation tests (not from the paper): shoulder and elbow turn about
# vertical axes, the quill slides vertically, the wrist turns the tool. Standard DH; the elbow's
# alpha of 180 deg points the quill's axis down. The initial state is off the desired motion, so
# the PD+ law asks for more than the actuators give at the start: the plant sees the limits.
name: scara
description: SCARA-like 4-joint arm with torque limits (tests of saturation)
kinematics: dh
gravity: [0, 0, -9.81]
links:
  - {name: shoulder, joint: revolute, a: 0.4, alpha: 0, d: 0.3, mass: 6,
     com: [-0.2, 0, 0], inertia: {xx: 0.02, yy: 0.09, zz: 0.09}}
  - {name: elbow, joint: revolute, a: 0.3, alpha: 180 deg, d: 0, mass: 4,
     com: [-0.15, 0, 0], inertia: {xx: 0.01, yy: 0.04, zz: 0.04}}
  - {name: quill, joint: prismatic, a: 0, alpha: 0, d: 0.1, mass: 1.5,
     com: [0, 0, -0.1], inertia: {xx: 0.006, yy: 0.006, zz: 0.0005}}
  - {name: wrist, joint: revolute, a: 0, alpha: 0, d: 0.05, mass: 0.5,
     com: [0, 0, 0.02], inertia: {xx: 0.004, yy: 0.004, zz: 0.005}}
torque_limits: [30, 15, 30, 0.5]   # N m, N m, N, N m
controller:
  linear:
    kp: [400, 250, 2000, 5]
    kv: [60, 40, 150, 0.5]
  nonlinear:
    kp: [400, 250, 2000, 5]
    kv: [60, 40, 150, 0.5]
    alpha: [1, 1, 1, 1]
    beta: [1, 1, 1, 1]
trajectory:
  q_d: ["0.6*sin(pi*t/2)", "0.8*cos(pi*t/2)", "0.05*sin(pi*t)", "sin(pi*t)"]
simulation:
  t_final: 1.5
  q0: [0, 0, 0, 0]
  dq0: [0, 0, 0, 0]
  rate_hz: 1000
