# The paper's two-link arm (derive/twolink.yaml) with its payload (me, lce, Ie) as run-time
# parameters and the adaptive PD+ law of Slotine and Li: the simulation's controllers believe
# half the payload's mass and inertia (simulation.controller_parameters), the plant has the
# values below. `pdcodegen report` compares linear PD+ with that wrong model and adaptive PD+.
name: twolink_adaptive
description: Two-link planar arm of the paper, payload unknown to the controller, adaptive PD+
kinematics: planar
runtime: [me, lce, Ie]       # the payload changes with the task: inputs of the generated code
gravity: [0, -g, 0]
parameters:
  m1: 1            # kg, link 1
  l1: 1            # m, length of link 1
  lc1: 0.5         # m, joint 1 to centre of gravity of link 1
  I1: 0.12         # kg m^2, centroidal inertia of link 1
  me: 2            # kg, link 2 and payload
  lce: 0.6         # m, joint 2 to centre of gravity of link 2 and payload
  Ie: 0.25         # kg m^2, centroidal inertia of link 2 and payload
  delta_e: 30 deg  # angle of the payload with respect to link 2
  g: 9.8           # m/s^2
links:
  - name: link1
    joint: revolute
    length: l1
    mass: m1
    com: {distance: lc1, angle: 0}
    inertia: I1
  - name: link2
    joint: revolute
    length: 0        # the paper gives no L2: nothing beyond joint 2 enters the dynamics
    mass: me
    com: {distance: lce, angle: -delta_e}
    inertia: Ie
controller:
  linear:          # section 4.1
    kp: [5, 15]
    kv: [10, 25]
  nonlinear:       # section 4.2, eq. (30)-(31), gain shapes of eq. (29)
    kp: [30, 25]
    kv: [20, 10]
    alpha: [1, 1]
    beta: [1, 1]
    kp_shape: inverse_abs
    kv_shape: inverse_abs
    kv_argument: de          # eq. (29) B_v(de); eq. (28) prints B_v(e)
  adaptive:
    lambda: [2, 2]
    kd: [10, 5]
    gamma: 0.5
trajectory:
  q_d: ["cos(pi*t)", "sin(pi*t)"]
simulation:
  t_final: 20
  q0: [0, 0]
  dq0: [0, 0]
  rate_hz: 1000
  controller_parameters: {me: 1, Ie: 0.125}   # the controller believes half the payload
