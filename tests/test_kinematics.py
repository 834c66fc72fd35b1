"""The generated forward_kinematics, jacobian and inverse_dynamics (`kernels.kinematics`,
`kernels.build`): against Pinocchio (framesForwardKinematics, computeFrameJacobian in
LOCAL_WORLD_ALIGNED, rnea) <= 1e-9 for the paper's two-link arm, the PUMA 560, the UR5e, the
Panda and random 7-joint DH, MDH and URDF arms; the C equal to the Python; their obligations in
the proof report, proven, and a wrong Jacobian refuted."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from emit_helpers import CFunctions, compile_object, import_module, shared_library, write_files
from pinocchio_models import (
    append_payload,
    pinocchio_configuration,
    pinocchio_model,
    pinocchio_model_from_urdf,
)
from random_arms import random_dh_arm
from random_urdf import random_urdf

from pdcodegen.control.laws import build_control_laws
from pdcodegen.emit import emit_code
from pdcodegen.kernels import build as kernel_build
from pdcodegen.kernels import build_kernels
from pdcodegen.model import build_model
from pdcodegen.prove.obligations import prove
from pdcodegen.spec import load_spec

TOLERANCE = 1e-9
STATES = 40
DERIVE = ("twolink", "puma560", "ur5e", "panda")


def _se3(rotation, translation) -> pin.SE3:
    return pin.SE3(np.asarray(rotation, dtype=float), np.asarray(translation, dtype=float))


def _rx(angle: float) -> np.ndarray:
    return pin.utils.rotate("x", angle)


def _rz(angle: float) -> np.ndarray:
    return pin.utils.rotate("z", angle)


def _number(expr, values) -> float:
    return float(sp.sympify(expr).xreplace(values))


def _mdh_model(spec) -> pin.Model:
    """A Pinocchio model of a modified-DH (Craig) spec, from the convention alone: joint i's
    frame = frame i-1 . Rx(alpha) Tx(a) Rz(theta) Tz(d) . (Rz(q) | Tz(q)); COM and centroidal
    inertia given in frame i; the payload in frame n."""
    values = spec.numeric_parameters
    model = pin.Model()
    model.gravity.linear = np.array([_number(g, values) for g in spec.gravity])
    parent = 0
    for link in spec.links:
        alpha, a = _number(link.alpha, values), _number(link.a, values)
        theta, d = _number(link.theta, values), _number(link.d, values)
        placement = (_se3(_rx(alpha), [0, 0, 0]) * _se3(np.eye(3), [a, 0, 0])
                     * _se3(_rz(theta), [0, 0, 0]) * _se3(np.eye(3), [0, 0, d]))  # fmt: skip
        joint = pin.JointModelRZ() if link.joint == "revolute" else pin.JointModelPZ()
        parent = model.addJoint(parent, joint, placement, link.name)
        tensor = np.array(link.inertia.xreplace(values).evalf(), dtype=float)
        com = np.array([_number(c, values) for c in link.com])
        model.appendBodyToJoint(parent, pin.Inertia(_number(link.mass, values), com, tensor),
                                pin.SE3.Identity())  # fmt: skip
    if spec.payload is not None:
        append_payload(model, parent, spec.payload, values, pin.SE3.Identity())
    return model


def _tip_placement(spec) -> pin.SE3:
    """The tip frame in the last joint's moving frame, by the spec format's convention."""
    values, link = spec.numeric_parameters, spec.links[-1]
    if spec.kinematics == "planar":
        return _se3(np.eye(3), [_number(link.length, values), 0, 0])
    if spec.kinematics == "dh":  # Rz(theta) sits before the joint in pinocchio_model
        return (_se3(np.eye(3), [0, 0, _number(link.d, values)])
                * _se3(np.eye(3), [_number(link.a, values), 0, 0])
                * _se3(_rx(_number(link.alpha, values)), [0, 0, 0]))  # fmt: skip
    return pin.SE3.Identity()  # mdh: frame n


class Oracle:
    """Pinocchio's tip pose, frame Jacobian and inverse dynamics of one spec."""

    def __init__(self, spec, urdf_text: str | None = None, tip: str | None = None):
        if urdf_text is not None:
            self.model = pinocchio_model_from_urdf(urdf_text)
            self.frame = self.model.getFrameId(tip)
        else:
            build = _mdh_model if spec.kinematics == "mdh" else pinocchio_model
            self.model = build(spec)
            last = self.model.njoints - 1
            self.frame = self.model.addFrame(
                pin.Frame("tip", last, 0, _tip_placement(spec), pin.FrameType.OP_FRAME)
            )
        self.data = self.model.createData()

    def __call__(self, q, dq, ddq):
        config = pinocchio_configuration(self.model, q)
        pin.framesForwardKinematics(self.model, self.data, config)
        pose = self.data.oMf[self.frame].homogeneous.copy()
        jacobian = pin.computeFrameJacobian(
            self.model, self.data, config, self.frame, pin.LOCAL_WORLD_ALIGNED
        ).copy()
        tau = pin.rnea(self.model, self.data, config, dq, ddq).copy()
        return pose, jacobian, tau


def _drives(chain, dq, ddq) -> np.ndarray:
    """What the joints' drives add to the rigid-body torques: armature ddq + F(dq), from the
    chain's numbers (Pinocchio's rnea has neither)."""
    out = np.array([chain.value(j.armature) for j in chain.joints]) * ddq
    for i, j in enumerate(chain.joints):
        out[i] += chain.value(j.viscous) * dq[i]
        if j.coulomb != 0:
            out[i] += chain.value(j.coulomb) * np.tanh(dq[i] / chain.value(j.coulomb_velocity))
    return out


def _compare(spec, oracle: Oracle, tmp_path, check_c: bool = True) -> dict[str, float]:
    """Largest errors of the generated Python (batch) and C (one state at a time) against
    Pinocchio: T and J absolute (metres, dimensionless), tau relative to its norm."""
    laws = build_control_laws(build_model(spec))
    kernels = build_kernels(laws)
    name, n = spec.name, spec.ndof
    folder = write_files(emit_code(laws, kernels=kernels), tmp_path / name)
    module = import_module(folder / f"{name}.py", f"kinematics_{name}")
    rng = np.random.default_rng(7)
    span = np.where(laws.model.chain.revolute, np.pi, 0.3)
    q = rng.uniform(-span, span, (STATES, n))
    dq, ddq = rng.uniform(-2, 2, (STATES, n)), rng.uniform(-5, 5, (STATES, n))
    states = [oracle(q[k], dq[k], ddq[k]) for k in range(STATES)]
    poses, jacobians, taus = (np.array([s[i] for s in states]) for i in range(3))
    taus = taus + np.array([_drives(laws.model.chain, dq[k], ddq[k]) for k in range(STATES)])
    ours = {
        "T": np.asarray(module.forward_kinematics(q)),
        "J": np.asarray(module.jacobian(q)),
        "tau": np.asarray(module.inverse_dynamics(q, dq, ddq)),
    }
    errors = {
        "T": float(np.max(np.abs(ours["T"] - poses))),
        "J": float(np.max(np.abs(ours["J"] - jacobians))),
        "tau": float(np.max(np.linalg.norm(ours["tau"] - taus, axis=1)
                            / np.maximum(np.linalg.norm(taus, axis=1), 1.0))),
    }  # fmt: skip
    if check_c:
        c = CFunctions(shared_library(compile_object(folder, name)), name, n, "double")
        for k in range(0, STATES, 4):
            c_pose = c.call("forward_kinematics", [q[k]], [16])[0]
            c_jacobian = c.call("jacobian", [q[k]], [6 * n])[0]
            c_tau = c.call("inverse_dynamics", [q[k], dq[k], ddq[k]], [n])[0]
            # the C and the Python are printed from one CasADi Function: equal to rounding
            assert np.allclose(c_pose, ours["T"][k].ravel(), rtol=0, atol=1e-13)
            assert np.allclose(c_jacobian, ours["J"][k].ravel(), rtol=0, atol=1e-13)
            assert np.allclose(c_tau, ours["tau"][k], rtol=1e-13, atol=1e-12)
    return errors


@pytest.mark.parametrize("name", DERIVE)
def test_derive_specs_match_pinocchio(name, tmp_path):
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "derive"
    spec = load_spec(root / f"{name}.yaml")
    if spec.kinematics == "urdf":
        text = (root / "ur5e.urdf").read_text()
        oracle = Oracle(spec, text, "tool0")
    else:
        oracle = Oracle(spec)
    errors = _compare(spec, oracle, tmp_path)
    assert max(errors.values()) <= TOLERANCE, errors


@pytest.mark.parametrize(("kinematics", "seed"), [("dh", 3), ("mdh", 4)])
def test_random_seven_joint_dh_and_mdh_arms_match_pinocchio(kinematics, seed, tmp_path):
    text = random_dh_arm(seed, 7).replace("kinematics: dh", f"kinematics: {kinematics}")
    path = tmp_path / f"arm_{kinematics}.yaml"
    path.write_text(text)
    spec = load_spec(path)
    assert spec.kinematics == kinematics and spec.ndof == 7
    # the last link's fixed part (DH a, alpha, d, theta) must reach the tip frame
    assert any(float(sp.sympify(x)) != 0 for x in (spec.links[-1].a, spec.links[-1].alpha))
    errors = _compare(spec, Oracle(spec), tmp_path, check_c=kinematics == "dh")
    assert max(errors.values()) <= TOLERANCE, errors


@pytest.mark.parametrize("tip", ["tool0", "link7"])
def test_random_seven_joint_urdf_matches_pinocchio_at_the_chosen_tip(tip, tmp_path):
    """The tip link chosen (`--tip`): the leaf tool0, past a fixed payload link, or the last
    moving link itself; each is the frame the generated kinematics report."""
    text = random_urdf(11, 7)
    path = tmp_path / "robot.urdf"
    path.write_text(text)
    spec = load_spec(path, tip=tip)
    assert spec.ndof == 7 and spec.links[-1].segment.tip == tip
    errors = _compare(spec, Oracle(spec, text, tip), tmp_path, check_c=tip == "tool0")
    assert max(errors.values()) <= TOLERANCE, errors


KINEMATIC = ("kernel-forward_kinematics", "kernel-jacobian", "kernel-inverse_dynamics")


def _kinematic_obligations(spec) -> dict:
    laws = build_control_laws(build_model(spec))
    report = prove(laws, build_kernels(laws), log=lambda *_: None)
    ids = (*KINEMATIC, "kernel-pdplus_linear")
    return {o.id: o for o in report.obligations if o.id in ids}


def test_obligations_are_proven_exactly():
    from pathlib import Path

    spec = load_spec(Path(__file__).resolve().parents[1] / "derive" / "twolink.yaml")
    found = _kinematic_obligations(spec)
    for key in KINEMATIC:
        assert found[key].status == "proven", (key, found[key].status)
        assert found[key].method == "exact symbolic identity", key


def test_kinematics_are_proven_where_the_dynamics_outgrow_their_budget(tmp_path):
    """The kinematics' exact check needs no closed form of the dynamics: a random spatial arm
    whose closed form is over budget still has FK and Jacobian proven; its inverse dynamics
    shares the verdict of the feed-forward part (as PD+ does), sampled, never refuted."""
    path = tmp_path / "arm.yaml"
    path.write_text(random_dh_arm(5, 3))
    found = _kinematic_obligations(load_spec(path))
    for key in KINEMATIC[:2]:
        assert found[key].status == "proven", (key, found[key].status)
    inverse, pdplus = found["kernel-inverse_dynamics"], found["kernel-pdplus_linear"]
    assert inverse.status == pdplus.status != "refuted"
    assert inverse.method == pdplus.method


def test_a_wrong_jacobian_is_refuted(tmp_path, monkeypatch):
    """A Jacobian whose last angular column has the wrong sign: the exact check and the
    sampled one both see it, and the report refutes kernel-jacobian (nothing else)."""
    path = tmp_path / "arm.yaml"
    path.write_text(random_dh_arm(6, 3))
    real = kernel_build.kinematics.tip_pose

    def wrong(alg):
        rotation, origin, columns = real(alg)
        linear, angular = columns[-1]
        return rotation, origin, [*columns[:-1], (linear, [-a for a in angular])]

    monkeypatch.setattr(kernel_build.kinematics, "tip_pose", wrong)
    found = _kinematic_obligations(load_spec(path))
    assert found["kernel-jacobian"].status == "refuted"
    assert found["kernel-forward_kinematics"].status == "proven"
    assert found["kernel-inverse_dynamics"].status != "refuted"


def test_random_mjcf_arm_matches_mujoco_at_its_tip_body(tmp_path):
    """An MJCF chain's tip frame is its tip body's frame: MuJoCo's xpos/xmat and mj_jacBody."""
    import mujoco
    from random_mjcf import random_mjcf

    from pdcodegen.spec import mjcf

    xml = random_mjcf(8, 5)
    path = tmp_path / "arm.xml"
    path.write_text(xml)
    spec = load_spec(path)
    tip = spec.links[-1].segment.tip
    laws = build_control_laws(build_model(spec))
    kernels = build_kernels(laws)
    folder = write_files(emit_code(laws, kernels=kernels), tmp_path / spec.name)
    module = import_module(folder / f"{spec.name}.py", f"kinematics_mjcf_{spec.name}")
    model, _ = mjcf.compile_model("arm.xml", xml.encode())
    data = mujoco.MjData(model)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tip)
    assert body >= 0 and model.nv == spec.ndof
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(STATES):
        q = rng.uniform(-2, 2, model.nv)
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jacBody(model, data, jacp, jacr, body)
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = data.xmat[body].reshape(3, 3), data.xpos[body]
        jacobian = np.vstack([jacp, jacr])
        worst = max(worst, float(np.max(np.abs(module.forward_kinematics(q) - pose))),
                    float(np.max(np.abs(module.jacobian(q) - jacobian))))  # fmt: skip
    assert worst <= TOLERANCE, worst


def test_a_jacobian_of_rounded_urdf_frames_is_sampled_not_refuted(tmp_path):
    """A URDF's rpy angles that are no multiple of 30 degrees become 40-digit rational
    rotations, orthonormal to ~1e-38 only: the derivative identity is then not exact, so the
    Jacobian is sampled (not proven, never refuted) while the forward kinematics stay proven."""
    path = tmp_path / "robot.urdf"
    path.write_text(random_urdf(2, 2))
    found = _kinematic_obligations(load_spec(path))
    assert found["kernel-forward_kinematics"].status == "proven"
    jacobian = found["kernel-jacobian"]
    assert jacobian.status == "not proven" and "orthonormal only" in jacobian.detail
