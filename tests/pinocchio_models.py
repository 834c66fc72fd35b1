"""A Pinocchio model of a `RobotSpec`, written from the spec format's conventions alone.

The independent oracle of the tests (and of `bench/`): it shares no code with pdcodegen's own
kinematics, only the documented conventions (docs/spec-format.md).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import sympy as sp

from pdcodegen.spec import RobotSpec


def _number(expr, values) -> float:
    return float(sp.sympify(expr).xreplace(values))


def _se3_tx(x: float) -> pin.SE3:
    return pin.SE3(np.eye(3), np.array([x, 0.0, 0.0]))


def _se3_tz(z: float) -> pin.SE3:
    return pin.SE3(np.eye(3), np.array([0.0, 0.0, z]))


def _se3_rz(angle: float) -> pin.SE3:
    return pin.SE3(pin.utils.rotate("z", angle), np.zeros(3))


def _se3_rx(angle: float) -> pin.SE3:
    return pin.SE3(pin.utils.rotate("x", angle), np.zeros(3))


def pinocchio_model(spec: RobotSpec) -> pin.Model:
    """The spec's chain as a Pinocchio model, written from the spec format's conventions.

    planar: link frame = previous . Tx(previous length) . Rz(offset) . (Rz(q) | Tx(q)); the COM at
      (d cos delta, d sin delta, 0), inertia diag(0, 0, Izz) about it. A planar link's out-of-plane
      inertia is not given and does not act: every angular velocity is along z.
    dh: link frame = previous . Rz(theta + q) . Tz(d) . Tx(a) . Rx(alpha) (prismatic: Tz(d + q));
      the joint frame is previous . Rz(theta), the rest is the link's fixed part, which also
      carries the COM and the centroidal inertia given in the link frame.
    """
    values = spec.numeric_parameters
    model = pin.Model()
    model.gravity.linear = np.array([_number(g, values) for g in spec.gravity])
    parent, before = 0, pin.SE3.Identity()  # `before`: parent joint frame -> this joint's frame
    for link in spec.links:
        mass = _number(link.mass, values)
        if spec.kinematics == "planar":
            placement = before * _se3_rz(_number(link.offset, values))
            joint = pin.JointModelRZ() if link.joint == "revolute" else pin.JointModelPX()
            distance, angle = _number(link.com_distance, values), _number(link.com_angle, values)
            com = np.array([distance * np.cos(angle), distance * np.sin(angle), 0.0])
            inertia = pin.Inertia(mass, com, np.diag([0.0, 0.0, _number(link.inertia_zz, values)]))
            fixed = _se3_tx(_number(link.length, values))
        else:
            placement = before * _se3_rz(_number(link.theta, values))
            joint = pin.JointModelRZ() if link.joint == "revolute" else pin.JointModelPZ()
            fixed = (
                _se3_tz(_number(link.d, values))
                * _se3_tx(_number(link.a, values))
                * _se3_rx(_number(link.alpha, values))
            )
            tensor = np.array(link.inertia.xreplace(values).evalf(), dtype=float)
            com = np.array([_number(c, values) for c in link.com])
            inertia = fixed.act(pin.Inertia(mass, com, tensor))
        parent = model.addJoint(parent, joint, placement, link.name)
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        before = fixed
    if spec.payload is not None:  # in the last link's frame: planar the joint's, DH after `fixed`
        tip = pin.SE3.Identity() if spec.kinematics == "planar" else before
        append_payload(model, parent, spec.payload, values, tip)
    return model


def append_payload(model: pin.Model, joint: int, payload, values, placement: pin.SE3) -> None:
    """The spec's payload (mass, COM, inertia about the COM, in the frame at `placement` of
    `joint`) as one more body of that joint."""
    tensor = np.array(payload.inertia.xreplace(values).evalf(), dtype=float)
    com = np.array([_number(c, values) for c in payload.com])
    inertia = pin.Inertia(_number(payload.mass, values), com, tensor)
    model.appendBodyToJoint(joint, inertia, placement)


def pinocchio_model_from_urdf(
    text: str, joints: list[str] | None = None, gravity=None
) -> pin.Model:
    """Pinocchio's own model of a URDF (its URDF loader, nothing of pdcodegen's).

    The loader merges fixed joints into the parent body (mass, COM and inertia combined, the
    fixed links becoming frames), normalises every joint axis, makes a continuous joint a
    RevoluteUnbounded one (nq = 2: cos, sin; nv = 1) and numbers the joints depth-first from the
    root link, which for a serial chain is chain order. `joints`: the moving joints' names in
    the chain order the test expects (checked); `gravity`: instead of Pinocchio's (and URDF's
    usual) default [0, 0, -9.81].
    """
    model = pin.buildModelFromXML(text)
    if joints is not None:
        assert list(model.names)[1:] == list(joints), (list(model.names), joints)
        assert model.nv == len(joints), (model.nv, joints)
    if gravity is not None:
        model.gravity.linear = np.asarray(gravity, dtype=float)
    return model


def pinocchio_configuration(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """Joint positions q (nv,), one angle or length per joint, as Pinocchio's configuration
    vector (nq,): a continuous (RevoluteUnbounded) joint's angle becomes (cos q, sin q)."""
    q = np.asarray(q, dtype=float)
    out = np.empty(model.nq)
    for joint in model.joints[1:]:
        value = q[joint.idx_v]
        if joint.nq == 2:  # RevoluteUnbounded: (cos, sin)
            out[joint.idx_q : joint.idx_q + 2] = np.cos(value), np.sin(value)
        else:
            out[joint.idx_q] = value
    return out


def pinocchio_reference(
    model: pin.Model, x: dict[str, np.ndarray], configuration=None, viscous=None
) -> dict[str, np.ndarray]:
    """Pinocchio's M, C, G, forward dynamics and the PD+ torques (linear; nonlinear when x has
    alpha and beta) at every state of x: crba, computeCoriolisMatrix, computeGeneralizedGravity,
    aba (or a solve with M when `viscous` friction b dq joins the plant) and the laws written out.
    `configuration(q)`: Pinocchio's configuration vector of q (continuous joints), default q."""
    data = model.createData()
    nonlinear = "alpha" in x and "beta" in x
    keys = ["mass_matrix", "coriolis_matrix", "gravity", "forward_dynamics", "pdplus_linear",
            "computed_torque", "pd_gravity"]
    out = {k: [] for k in keys + ["pdplus_nonlinear"] * nonlinear}
    b = np.zeros(x["q"].shape[1]) if viscous is None else np.asarray(viscous, dtype=float)
    for k in range(len(x["q"])):
        q, dq = x["q"][k], x["dq"][k]
        config = q if configuration is None else configuration(q)
        m = pin.crba(model, data, config).copy()
        m = np.triu(m) + np.triu(m, 1).T  # crba fills the upper triangle
        c = pin.computeCoriolisMatrix(model, data, config, dq).copy()
        g = pin.computeGeneralizedGravity(model, data, config).copy()
        out["mass_matrix"].append(m)
        out["coriolis_matrix"].append(c)
        out["gravity"].append(g)
        if viscous is None:
            out["forward_dynamics"].append(pin.aba(model, data, config, dq, x["tau"][k]).copy())
        else:
            out["forward_dynamics"].append(np.linalg.solve(m, x["tau"][k] - c @ dq - g - b * dq))
        feedforward = m @ x["ddq_d"][k] + c @ x["dq_d"][k] + g + b * x["dq_d"][k]
        e, de = q - x["q_d"][k], dq - x["dq_d"][k]
        kp, kv = x["kp"][k], x["kv"][k]
        out["pdplus_linear"].append(feedforward - kp * e - kv * de)
        # computed torque is Pinocchio's inverse dynamics at a = ddq_d - Kv de - Kp e (plus the
        # plant's friction, which the law feeds forward); PD + gravity its gravity plus PD
        a = x["ddq_d"][k] - kv * de - kp * e
        out["computed_torque"].append(pin.rnea(model, data, config, dq, a).copy() + b * dq)
        out["pd_gravity"].append(g - kp * e - kv * dq)
        if nonlinear:
            alpha, beta = x["alpha"][k], x["beta"][k]
            shaped = -kp / (alpha + np.abs(e)) * e - kv / (beta + np.abs(de)) * de
            out["pdplus_nonlinear"].append(feedforward + shaped)
    return {k: np.array(v) for k, v in out.items()}


# the generated kernels compared with the reference, and the arguments they take, in order
KERNEL_ARGUMENTS = {
    "mass_matrix": ("q",),
    "coriolis_matrix": ("q", "dq"),
    "gravity": ("q",),
    "forward_dynamics": ("q", "dq", "tau"),
    "pdplus_linear": ("q", "dq", "q_d", "dq_d", "ddq_d", "kp", "kv"),
    "pdplus_nonlinear": ("q", "dq", "q_d", "dq_d", "ddq_d", "kp", "kv", "alpha", "beta"),
    "computed_torque": ("q", "dq", "q_d", "dq_d", "ddq_d", "kp", "kv"),
    "pd_gravity": ("q", "dq", "q_d", "kp", "kv"),
}


def relative_residual(ours, theirs, floor: float = 1e-6) -> float:
    """Largest norm-wise relative difference over the states (rows of the leading axis), with
    `floor` as the scale where the reference is (near) zero."""
    ours = np.asarray(ours).reshape(len(ours), -1)
    theirs = np.asarray(theirs).reshape(len(theirs), -1)
    scale = np.maximum(np.linalg.norm(theirs, axis=1), floor)
    return float(np.max(np.linalg.norm(ours - theirs, axis=1) / scale))


def worst_residuals(module, c_functions, x: dict[str, np.ndarray], theirs: dict) -> dict:
    """Per kernel of KERNEL_ARGUMENTS: (the generated Python's batch, the compiled C one state
    at a time) largest relative residual against `theirs` (`pinocchio_reference`)."""
    n, count = x["q"].shape[1], len(x["q"])
    worst = {}
    for function, keys in KERNEL_ARGUMENTS.items():
        batch = np.asarray(getattr(module, function)(*[x[k] for k in keys]))
        sizes = [n * n] if function.endswith("_matrix") else [n]
        compiled = np.array(
            [c_functions.call(function, [x[k][s] for k in keys], sizes)[0] for s in range(count)]
        )
        worst[function] = (
            relative_residual(batch, theirs[function]),
            relative_residual(compiled, theirs[function]),
        )
    return worst
