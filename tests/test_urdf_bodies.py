"""What a URDF's bodies are made of (spec/urdf.py, model/chain.py): locked joints, grippers past
the tip, branches off the chain, a payload on the last body, <dynamics>, and the stiffness check
of the simulation that <dynamics> friction can trip (simulate/stiffness.py).

The references are Pinocchio's own: its URDF loader, `buildReducedModel` with the same joints
locked (a mimic joint at multiplier * leader + offset), the payload appended as a fixed body.
"""

from __future__ import annotations

import ctypes
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from emit_helpers import compile_object, import_module, shared_library
from pinocchio_models import (
    append_payload,
    pinocchio_model,
    pinocchio_reference,
    relative_residual,
)
from spec_mutator import load_only, run_cli

from pdcodegen.pipeline import derive_controller
from pdcodegen.simulate import stiffness
from pdcodegen.spec import load_spec

TOLERANCE = 1e-9  # relative, norm-wise per state
STATES = 60
SECONDS = 5.0
AXES = ["0 0 1", "0 1 0", "0 1 0", "0 0 1", "0 1 0", "0 0 1"]


def _inertial(rng, mass: float) -> str:
    a = rng.uniform(-0.2, 0.2, (3, 3))
    t = a @ a.T + 0.01 * np.eye(3)
    xyz = " ".join(f"{v:.4f}" for v in rng.uniform(-0.05, 0.05, 3))
    rpy = " ".join(f"{v:.4f}" for v in rng.uniform(-1, 1, 3))
    return (
        f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass}"/>'
        f'<inertia ixx="{t[0, 0]:.6f}" ixy="{t[0, 1]:.6f}" ixz="{t[0, 2]:.6f}" '
        f'iyy="{t[1, 1]:.6f}" iyz="{t[1, 2]:.6f}" izz="{t[2, 2]:.6f}"/></inertial>'
    )


def vendor_arm(
    seed: int = 5, joints: int = 6, finger: str = "prismatic", gripper: bool = True,
    branch: bool = True, dynamics: str = 'damping="0.5" friction="1.2"',
) -> str:  # fmt: skip
    """A Gen3-lite-like arm: `joints` revolute joints with Gazebo-style <dynamics>, a camera
    fixed off link 3 (or the last), a head on a revolute joint off link 1 (a branch), and past
    the last joint a gripper: a fixed base, two fingers (prismatic or revolute), the second a
    mimic of the first (multiplier -1, offset 0.01), a fixed fingertip, a massless tool frame."""
    rng = np.random.default_rng(seed)
    out = ['<?xml version="1.0"?>', '<robot name="gen3like">',
           f'<link name="base_link">{_inertial(rng, 1.7)}</link>']  # fmt: skip
    parent = "base_link"
    for i in range(joints):
        rpy = " ".join(f"{v:.4f}" for v in rng.uniform(-0.5, 0.5, 3))
        xyz = " ".join(f"{v:.4f}" for v in rng.uniform(-0.2, 0.2, 3))
        out.append(
            f'<joint name="joint_{i + 1}" type="revolute"><parent link="{parent}"/>'
            f'<child link="link_{i + 1}"/><origin xyz="{xyz}" rpy="{rpy}"/>'
            f'<axis xyz="{AXES[i]}"/><limit lower="-3" upper="3" effort="50" velocity="1"/>'
            f"<dynamics {dynamics}/></joint>"
        )
        out.append(
            f'<link name="link_{i + 1}">{_inertial(rng, round(rng.uniform(0.5, 2), 3))}</link>'
        )
        parent = f"link_{i + 1}"
    out.append(
        f'<joint name="camera_joint" type="fixed"><parent link="link_{min(3, joints)}"/>'
        '<child link="camera"/><origin xyz="0.05 0 0.1" rpy="0 0.3 0"/></joint>'
        f'<link name="camera">{_inertial(rng, 0.3)}</link>'
    )
    if branch:
        out.append(
            '<joint name="head_pan" type="revolute"><parent link="link_1"/><child link="head"/>'
            '<origin xyz="0 0.1 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/>'
            '<limit lower="-1" upper="1" effort="5" velocity="1"/></joint>'
            f'<link name="head">{_inertial(rng, 0.8)}</link>'
        )
    last = f"link_{joints}"
    out.append(
        f'<joint name="tool_joint" type="fixed"><parent link="{last}"/><child link="tool_frame"/>'
        '<origin xyz="0 0 0.12" rpy="0 0 1.5707963267948966"/></joint><link name="tool_frame"/>'
    )
    if gripper:
        limit = 'lower="0" upper="0.04"' if finger == "prismatic" else 'lower="-0.1" upper="0.9"'
        out.append(
            f'<joint name="gripper_base_joint" type="fixed"><parent link="{last}"/>'
            '<child link="gripper_base"/><origin xyz="0 0 0.06" rpy="0 0 0"/></joint>'
            f'<link name="gripper_base">{_inertial(rng, 0.4)}</link>'
            f'<joint name="left_finger_joint" type="{finger}"><parent link="gripper_base"/>'
            '<child link="left_finger"/><origin xyz="0 0.02 0.04" rpy="0 0 0"/>'
            f'<axis xyz="0 1 0"/><limit {limit} effort="20" velocity="0.2"/></joint>'
            f'<link name="left_finger">{_inertial(rng, 0.05)}</link>'
            '<joint name="left_tip_joint" type="fixed"><parent link="left_finger"/>'
            '<child link="left_tip"/><origin xyz="0 0 0.03" rpy="0.1 0 0"/></joint>'
            f'<link name="left_tip">{_inertial(rng, 0.02)}</link>'
            f'<joint name="right_finger_joint" type="{finger}"><parent link="gripper_base"/>'
            '<child link="right_finger"/><origin xyz="0 -0.02 0.04" rpy="0 0 3.14159"/>'
            f'<axis xyz="0 1 0"/><limit {limit} effort="20" velocity="0.2"/>'
            '<mimic joint="left_finger_joint" multiplier="-1.0" offset="0.01"/></joint>'
            f'<link name="right_finger">{_inertial(rng, 0.05)}</link>'
        )
    out.append("</robot>")
    return "\n".join(out) + "\n"


def reduced_model(text: str, locked: dict[str, float]) -> pin.Model:
    """Pinocchio's model of the URDF with `locked` joints held (a mimic joint at its value)."""
    model = pin.buildModelFromXML(text)
    q = pin.neutral(model)
    ids = []
    for name, value in locked.items():
        joint = model.getJointId(name)
        ids.append(joint)
        q[model.joints[joint].idx_q] = value
    return pin.buildReducedModel(model, sorted(ids), q)


def _states(n: int, seed: int = 11) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    shape = (STATES, n)
    return {
        "q": rng.uniform(-3, 3, shape), "dq": rng.uniform(-2, 2, shape),
        "tau": rng.uniform(-20, 20, shape), "q_d": rng.uniform(-3, 3, shape),
        "dq_d": rng.uniform(-2, 2, shape), "ddq_d": rng.uniform(-5, 5, shape),
        "kp": rng.uniform(1, 50, shape), "kv": rng.uniform(1, 20, shape),
    }  # fmt: skip


KERNELS = {
    "mass_matrix": ("q",),
    "coriolis_matrix": ("q", "dq"),
    "gravity": ("q",),
    "forward_dynamics": ("q", "dq", "tau"),
}


def _worst(module, x, theirs, **params) -> dict[str, float]:
    return {
        f: relative_residual(np.asarray(getattr(module, f)(*[x[k] for k in keys], **params)),
                             theirs[f])
        for f, keys in KERNELS.items()
    }  # fmt: skip


# id -> (finger kind, urdf.lock of the spec, what every locked joint is then held at)
LOCKED = {
    "prismatic-fingers-given": (
        "prismatic", {"head_pan": 0.3, "left_finger_joint": 0.02},
        {"head_pan": 0.3, "left_finger_joint": 0.02, "right_finger_joint": -0.01},
    ),
    "revolute-fingers-default-and-a-chain-joint": (
        "revolute", {"head_pan": -0.4, "joint_4": 0.7},  # the fingers: zero, the mimic 0.01
        {"head_pan": -0.4, "joint_4": 0.7, "left_finger_joint": 0.0, "right_finger_joint": 0.01},
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", list(LOCKED))
def test_locked_gripper_branch_and_chain_joints_agree_with_pinocchio(tmp_path, case):
    finger, lock, held = LOCKED[case]
    text = vendor_arm(finger=finger)
    (tmp_path / "arm.urdf").write_text(text)
    spec = tmp_path / "arm.yaml"
    spec.write_text(f"name: arm\nurdf: {{file: arm.urdf, tip: link_6, lock: {lock}}}\n")
    lines: list[str] = []
    result = derive_controller(spec, tmp_path / "out", log=lambda line: lines.append(line))
    module = import_module(result.directory / "arm.py", f"bodies_{finger}")
    n = result.laws.spec.ndof
    assert n == 6 - ("joint_4" in lock)
    reference = reduced_model(text, held)
    assert reference.nv == n
    x = _states(n)
    worst = _worst(module, x, pinocchio_reference(reference, x))
    assert max(worst.values()) <= TOLERANCE, worst
    # the merged mass matters: without the gripper and the head Pinocchio's M is far off
    bare = reduced_model(vendor_arm(finger=finger, gripper=False, branch=False),
                         {k: v for k, v in held.items() if k == "joint_4"})  # fmt: skip
    assert relative_residual(pinocchio_reference(bare, x)["mass_matrix"],
                             pinocchio_reference(reference, x)["mass_matrix"]) > 1e-2  # fmt: skip
    # the console: one line per merged sub-tree with its links and mass, the locks, <dynamics>
    merged = [line for line in lines if "merged into the body" in line]
    assert len(merged) == 3, lines  # head, camera, gripper
    gripper = next(line for line in merged if "gripper_base_joint" in line)
    for name in ("gripper_base", "left_finger", "left_tip", "right_finger", "kg"):
        assert name in gripper, gripper
    assert f"right_finger_joint = {held['right_finger_joint']:g}" in gripper, gripper
    assert any("head_pan" in line and "0.8 kg" in line for line in merged), merged
    assert ("(default)" in gripper) == ("left_finger_joint" not in lock), gripper
    assert any("<dynamics> not used" in line for line in lines), lines
    assert "merged into the body" in (result.directory / "proof.md").read_text()


def _one_line(status: int, err: str, *expected: str) -> None:
    assert status == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for want in expected:
        assert want in err, (want, err)


def test_a_branch_is_refused_naming_the_lock_option(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(vendor_arm())
    spec = tmp_path / "arm.yaml"
    spec.write_text("name: arm\nurdf: {file: arm.urdf, tip: link_6}\n")
    with load_only():
        status, err, seconds = run_cli(["derive", str(spec), "-o", str(tmp_path / "o")])
    _one_line(status, err, "head_pan", "link_1", "urdf.lock", "--lock head_pan=0", str(urdf))
    assert seconds < SECONDS and not (tmp_path / "o").exists()
    # the fingers part ways: a URDF alone is ambiguous until they are locked
    with load_only():
        status, err, _ = run_cli(["derive", str(urdf), "-o", str(tmp_path / "o"), "--quiet"])
    _one_line(status, err, "ambiguous", "lock")
    with load_only():
        locks = ["--lock", "head_pan", "--lock", "left_finger_joint=0"]  # head_pan: at 0
        status, err, _ = run_cli(["derive", str(urdf), "-o", str(tmp_path / "o"), *locks])
    assert status == 0, err
    chain = load_spec(urdf, lock={"head_pan": "0", "left_finger_joint": "0.01"})
    assert [link.name for link in chain.links] == [f"joint_{i}" for i in range(1, 7)]
    other = load_spec(urdf, lock={"head_pan": "0", "left_finger_joint": "0"})
    assert chain.overrides and chain.fingerprint != other.fingerprint  # a cache tells them apart


# id -> (spec text beside arm.urdf, or CLI --lock arguments; what the one line names)
BAD_LOCKS = {
    "unknown-joint": ("lock: {head_pan: 0, nowhere: 1}", ["urdf.lock.nowhere", "head_pan"]),
    "outside-the-limits": ("lock: {head_pan: 2}", ["urdf.lock.head_pan", "limits"]),
    "a-mimic-joint": ("lock: {head_pan: 0, right_finger_joint: 0}",
                      ["right_finger_joint", "left_finger_joint"]),
    "not-a-mapping": ("lock: 5", ["urdf.lock"]),
    "a-fixed-joint": ("lock: [head_pan, camera_joint]", ["urdf.lock.camera_joint"]),
    "lock-of-a-joint-above-the-base": ("base: link_2, lock: {head_pan: 0}",
                                       ["urdf.lock.head_pan", "changes nothing"]),
    "bad-dynamics-choice": ("lock: {head_pan: 0}, dynamics: gazebo", ["urdf.dynamics"]),
}  # fmt: skip


@pytest.mark.parametrize("case", list(BAD_LOCKS))
def test_bad_locks_are_refused(tmp_path, case):
    extra, expected = BAD_LOCKS[case]
    (tmp_path / "arm.urdf").write_text(vendor_arm())
    spec = tmp_path / "arm.yaml"
    spec.write_text(f"name: arm\nurdf: {{file: arm.urdf, tip: link_6, {extra}}}\n")
    with load_only():
        status, err, _ = run_cli(["derive", str(spec), "-o", str(tmp_path / "o"), "--quiet"])
    _one_line(status, err, str(spec), *expected)


def test_lock_on_the_command_line_needs_a_urdf_robot(tmp_path):
    spec = Path(__file__).resolve().parents[1] / "derive" / "twolink.yaml"
    with load_only():
        status, err, _ = run_cli(["derive", str(spec), "-o", str(tmp_path / "o"), "--lock", "a=1"])
    _one_line(status, err, "--lock", "urdf")
    status, err, _ = run_cli(["derive", str(spec), "-o", str(tmp_path / "o"), "--lock", "=1"])
    _one_line(status, err, "JOINT=VALUE")


# --- payload ---------------------------------------------------------------------------------

PAYLOAD = """
runtime: [m_p, cx, izz]
parameters: {m_p: 0.7, cx: 0.01, izz: 0.0015}
payload: {mass: m_p, com: [cx, -0.02, 0.05], inertia: {xx: 0.001, yy: 0.002, zz: izz, xy: 0.0001},
          link: tool_frame}
"""


def _params_struct(spec):
    return type("Params", (ctypes.Structure,), {"_fields_": [(s.name, ctypes.c_double)
                                                             for s in spec.runtime]})  # fmt: skip


def test_a_runtime_payload_on_a_urdf_robot_agrees_with_pinocchio_in_python_and_c(tmp_path):
    text = vendor_arm(seed=8, joints=3, branch=False)
    (tmp_path / "arm.urdf").write_text(text)
    spec = tmp_path / "arm.yaml"
    spec.write_text("name: arm3p\nurdf: {file: arm.urdf, tip: link_3}\n" + PAYLOAD)
    result = derive_controller(spec, tmp_path / "out", log=lambda *_: None)
    assert not result.report.refuted
    module = import_module(result.directory / "arm3p.py", "bodies_payload")
    library = shared_library(compile_object(result.directory, "arm3p"))  # -Werror
    x = _states(3)

    def pinocchio_with(values):
        model = reduced_model(text, {"left_finger_joint": 0.0, "right_finger_joint": 0.01})
        frame = model.frames[model.getFrameId("tool_frame")]
        payload = result.laws.spec.payload
        symbols = {sp.Symbol(k, real=True): sp.nsimplify(v) for k, v in values.items()}
        append_payload(model, frame.parentJoint, payload, symbols, frame.placement)
        return pinocchio_reference(model, x)

    changed = {"m_p": 2.4, "cx": -0.06, "izz": 0.02}
    theirs = pinocchio_with(changed)
    worst = _worst(module, x, theirs, **changed)
    assert max(worst.values()) <= TOLERANCE, worst
    defaults = _worst(module, x, pinocchio_with({"m_p": 0.7, "cx": 0.01, "izz": 0.0015}))
    assert max(defaults.values()) <= TOLERANCE, defaults
    # the payload matters: the defaults' dynamics is far from the changed one's
    assert relative_residual(theirs["mass_matrix"], pinocchio_with({"m_p": 0.7, "cx": 0.01,
                             "izz": 0.0015})["mass_matrix"]) > 1e-3  # fmt: skip
    params = _params_struct(result.laws.spec)(**changed)
    pointer = ctypes.POINTER(ctypes.c_double)
    for s in range(0, STATES, 7):
        q = np.ascontiguousarray(x["q"][s])
        out = np.zeros(9)
        library.arm3p_mass_matrix(ctypes.byref(params), q.ctypes.data_as(pointer),
                                  out.ctypes.data_as(pointer))  # fmt: skip
        reference = theirs["mass_matrix"][s].reshape(-1)
        assert np.abs(out - reference).max() <= TOLERANCE * np.abs(reference).max()


def test_a_payload_on_a_dh_chain_agrees_with_pinocchio(tmp_path):
    spec_path = tmp_path / "dh.yaml"
    spec_path.write_text("""
name: dh_payload
kinematics: dh
gravity: [0, 0, -9.81]
payload:
  mass: 1.5
  com: [0.02, 0.01, 0.08]
  inertia: [[0.01, 0.001, 0], [0.001, 0.02, 0], [0, 0, 0.005]]
links:
  - {joint: revolute, a: 0.1, alpha: 90 deg, d: 0.3, mass: 4, com: [0.01, -0.1, 0.02],
     inertia: {xx: 0.05, yy: 0.04, zz: 0.03}}
  - {joint: revolute, a: 0.4, alpha: 0, d: 0.05, mass: 3, com: [-0.2, 0.01, 0.0],
     inertia: {xx: 0.01, yy: 0.06, zz: 0.06}}
  - {joint: revolute, a: 0.05, alpha: -90 deg, d: 0, mass: 1, com: [0, 0, 0.02],
     inertia: {xx: 0.002, yy: 0.002, zz: 0.001}}
""")
    result = derive_controller(spec_path, tmp_path / "out", log=lambda *_: None)
    module = import_module(result.directory / "dh_payload.py", "bodies_dh_payload")
    x = _states(3)
    spec = result.laws.spec
    worst = _worst(module, x, pinocchio_reference(pinocchio_model(spec), x))
    assert max(worst.values()) <= TOLERANCE, worst
    import dataclasses

    without = pinocchio_reference(pinocchio_model(dataclasses.replace(spec, payload=None)), x)
    assert relative_residual(without["mass_matrix"], np.asarray(module.mass_matrix(x["q"]))) > 1e-2


# id -> (spec text; the parameter the line names)
UNUSED_RUNTIME = {
    "urdf-robot-without-payload": (
        "name: arm\nurdf: {file: arm.urdf, tip: link_3}\nruntime: [m_payload]\n"
        "parameters: {m_payload: 1.2}\n", "m_payload"),
    "planar-length-past-the-last-joint": (
        "name: arm\nkinematics: planar\ngravity: [0, -9.8, 0]\nruntime: [l2]\n"
        "parameters: {l2: 0.5}\nlinks:\n"
        "  - {joint: revolute, length: 1, mass: 1, com: {distance: 0.5}, inertia: 0.1}\n"
        "  - {joint: revolute, length: l2, mass: 1, com: {distance: 0.2}, inertia: 0.1}\n",
        "l2"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(UNUSED_RUNTIME))
def test_a_runtime_parameter_that_reaches_no_kernel_is_refused(tmp_path, case):
    text, name = UNUSED_RUNTIME[case]
    (tmp_path / "arm.urdf").write_text(vendor_arm(joints=3, branch=False))
    spec = tmp_path / "arm.yaml"
    spec.write_text(text)
    out = tmp_path / "o"
    status, err, _ = run_cli(["derive", str(spec), "-o", str(out), "--quiet"])
    _one_line(status, err, str(spec), "runtime[0]", repr(name), "reaches no kernel")
    assert not out.exists()


# --- <dynamics> and the stiffness it can bring -----------------------------------------------


@pytest.mark.parametrize("choice", [None, "ignore", "damping", "all"])
def test_dynamics_is_taken_only_when_asked_and_said(tmp_path, choice):
    (tmp_path / "arm.urdf").write_text(vendor_arm(joints=3, branch=False))
    spec = tmp_path / "arm.yaml"
    option = f", dynamics: {choice}" if choice else ""
    spec.write_text(f"name: arm\nurdf: {{file: arm.urdf, tip: link_3{option}}}\n")
    loaded = load_spec(spec)
    take_damping = choice in ("damping", "all")
    assert [link.viscous for link in loaded.links] == [sp.Rational(1, 2) if take_damping else 0] * 3
    assert [link.coulomb for link in loaded.links] == [
        sp.Rational(6, 5) if choice == "all" else 0
    ] * 3
    notes = " ".join(loaded.notes)
    assert ("not used" in notes) == (choice != "all"), notes
    assert ("taken from <dynamics>" in notes) == take_damping, notes
    status, err, _ = run_cli(["prove", str(spec), "-o", str(tmp_path / "o")])
    assert status == 0, err
    console = [line for line in err.splitlines() if "<dynamics>" in line]
    assert len(console) == 1 + (choice == "damping"), err  # damping: taken, and friction not
    assert "damping" in console[0] and "1.2" in err
    assert "urdf.dynamics: " in (tmp_path / "o" / "arm" / "proof" / "proof.md").read_text()


class _Module:
    """A diagonal robot for the estimate: M = diag(m), law tau = -kp e - kv de, q_d = 0."""

    def __init__(self, m):
        self.m = np.asarray(m, float)

    def mass_matrix(self, q):
        return np.diag(self.m).reshape(-1)

    def desired_trajectory(self, t):
        return np.zeros(len(self.m)), np.zeros(len(self.m)), np.zeros(len(self.m))


def test_the_stiffness_estimate_names_the_term_and_the_joint():
    module = _Module([2.0, 1e-4])
    kp, kv = np.array([100.0, 0.01]), np.array([20.0, 0.002])

    def torque(q, dq, t):
        return -kp * q - kv * dq

    drives = [(0.0, 0.0, 0.01, 0.0), (0.5, 1.0, 0.01, 0.0)]  # joint 2: Gazebo-style values
    start = time.perf_counter()
    found = stiffness.estimate(module, torque, drives, np.zeros(4), 10.0, lambda i: "kg m^2")
    assert time.perf_counter() - start < 0.5
    assert found.fastest.term == "Coulomb friction" and found.fastest.joint == 1
    assert found.fastest.rate == pytest.approx(1.0 / 0.01 / 1e-4, rel=1e-6)
    rates = {m.term: m.rate for m in found.modes}
    assert rates["viscous friction"] == pytest.approx(0.5 / 1e-4, rel=1e-6)
    assert rates["the gains (kv)"] == pytest.approx(20.0, rel=1e-5)
    assert rates["the gains (kp)"] == pytest.approx(np.sqrt(100.0), rel=1e-5)
    problem = stiffness.sampled_problem(found, 1000.0, ("j1", "j2"))
    for word in ("Coulomb friction", "j2", "coulomb_velocity", "armature", "rate_hz"):
        assert word in problem, problem
    assert stiffness.sampled_problem(found, 1e7, ("j1", "j2")) is None
    calm = stiffness.estimate(module, torque, [(0, 0, 0.01, 0)] * 2, np.zeros(4), 10.0,
                              lambda i: "kg m^2")  # fmt: skip
    assert stiffness.sampled_problem(calm, 1000.0, ("j1", "j2")) is None


def test_a_stiff_urdf_loop_is_refused_before_integrating(tmp_path):
    """Gazebo-style <dynamics> taken on purpose (dynamics: all) on a light wrist: refused
    before the first step, naming the friction, the joint and the armature."""
    (tmp_path / "arm.urdf").write_text(
        vendor_arm(
            joints=2, branch=False, gripper=False, dynamics='damping="0" friction="2"'
        ).replace('<mass value="0.3"/>', '<mass value="0.001"/>')  # a light camera
    )
    spec = tmp_path / "arm.yaml"
    spec.write_text(
        "name: stiff\nurdf: {file: arm.urdf, tip: link_2, dynamics: all}\n"
        "controller: {linear: {kp: [10, 10], kv: [2, 2]}}\n"
        "trajectory: {q_d: ['0.2*sin(t)', '0.1*cos(t)']}\n"
        "simulation: {t_final: 60, rate_hz: 500}\n"
    )
    status, err, _ = run_cli(["simulate", str(spec), "--controller", "linear", "-o",
                              str(tmp_path / "o"), "--no-cache"])  # fmt: skip
    assert status == 2, err
    last = err.strip().splitlines()[-1]
    for word in ("Coulomb friction", "joint_", "armature", str(spec)):
        assert word in last, last
    assert "python  t =" not in err  # nothing was integrated
    assert not (tmp_path / "o").exists()


def test_progress_says_the_time_left(monkeypatch):
    from pdcodegen.simulate import closed_loop

    now = [0.0]
    lines: list[str] = []
    progress = closed_loop._Progress(lines.append, 100.0)
    progress.clock = lambda: now[0]
    progress.start = progress.last = 0.0
    for t, clock in ((1.0, 2.0), (2.0, 6.0), (3.0, 6.5), (30.0, 60.0)):
        now[0] = clock
        progress(t)
    assert len(lines) == 2, lines  # at 6 s (5 s passed), at 60 s (a quarter), not at 6.5 s
    assert "about 294 s left" in lines[0] and "about 140 s left" in lines[1], lines


def test_a_finger_whose_limits_exclude_zero_is_locked_at_the_nearest_limit(tmp_path):
    text = vendor_arm(finger="revolute", branch=False).replace(
        'lower="-0.1" upper="0.9"', 'lower="0.25" upper="0.9"'
    )
    (tmp_path / "arm.urdf").write_text(text)
    spec = tmp_path / "arm.yaml"
    spec.write_text("name: arm\nurdf: {file: arm.urdf, tip: link_6}\n")
    notes = " ".join(load_spec(spec).notes)
    assert "left_finger_joint = 0.25 (default)" in notes, notes
    assert "right_finger_joint = -0.24 (mimic of left_finger_joint)" in notes, notes
