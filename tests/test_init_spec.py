"""`pdcodegen init` (init_spec): from a URDF to a spec that simulates with no edit."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from random_urdf import random_urdf
from spec_mutator import run_cli

from pdcodegen.init_spec import MAX_H_KV, RATE_HZ, init_spec
from pdcodegen.model import build_model
from pdcodegen.model.recursive import FloatAlgebra, crba
from pdcodegen.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
TAIL_ERROR = 2e-3  # rad: the sampled loop trails by about |dq_d| h / 2 plus the decayed transient


def _run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pdcodegen", *args],
        capture_output=True,
        text=True,
        timeout=900,
        cwd=cwd,
    )


def _link(name: str, mass: float, length: float) -> str:
    i = mass * length * length / 12 + 1e-4
    return (
        f'  <link name="{name}"><inertial><origin xyz="0 0 {length / 2}"/>'
        f'<mass value="{mass}"/><inertia ixx="{i}" iyy="{i}" izz="1e-3" ixy="0" ixz="0" '
        'iyz="0"/></inertial></link>\n'
    )


def _joint(name, kind, parent, child, z, axis="0 0 1", limit="", dynamics="") -> str:
    return (
        f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 {z}" rpy="1.5707963267949 0 0"/><axis xyz="{axis}"/>{limit}'
        f"{dynamics}</joint>\n"
    )


def vendor_like_urdf(
    *, tip_name: str = "tool", joint_name: str = "j2", efforts: bool = True, dynamics: str = ""
) -> str:
    """A 4-joint arm as vendors write them: a continuous base joint, an offset lower limit
    range, a prismatic joint, a fixed flange to the tip; names chosen by the caller (hostile
    ones arrive XML-escaped)."""
    # urdfdom requires effort in every <limit>: a joint without one is a continuous joint
    # without <limit>
    base_limit = '<limit effort="80" velocity="2"/>' if efforts else ""
    return (
        '<?xml version="1.0"?>\n<robot name="Vendor Arm 4">\n'
        '  <link name="base_link"/>\n'
        + _link("l1", 3.0, 0.3)
        + _link("l2", 2.0, 0.4)
        + _link("l3", 1.0, 0.2)
        + _link("l4", 0.5, 0.1)
        + f'  <link name="{tip_name}"/>\n'
        + _joint("j1", "continuous", "base_link", "l1", 0.1, limit=base_limit)
        + _joint(
            joint_name,
            "revolute",
            "l1",
            "l2",
            0.3,
            limit='<limit lower="0.2" upper="2.2" effort="80" velocity="1.5"/>',
            dynamics=dynamics,
        )  # fmt: skip
        + _joint(
            "j3",
            "prismatic",
            "l2",
            "l3",
            0.4,
            axis="1 0 0",
            limit='<limit lower="-0.1" upper="0.3" effort="200" velocity="0.5"/>',
        )  # fmt: skip
        + _joint(
            "j4",
            "revolute",
            "l3",
            "l4",
            0.2,
            limit='<limit lower="-3" upper="3" effort="80" velocity="3"/>',
        )  # fmt: skip
        + f'  <joint name="flange" type="fixed"><parent link="l4"/><child link="{tip_name}"/>'
        '<origin xyz="0 0 0.1"/></joint>\n'
        "</robot>\n"
    )


def _q_d(spec_tree: dict, t: np.ndarray) -> np.ndarray:
    """The written trajectory evaluated independently of pdcodegen (numpy on the text)."""
    env = {"sin": np.sin, "cos": np.cos, "pi": math.pi, "t": t}
    return np.array(
        [np.broadcast_to(eval(e, {}, env), t.shape) for e in spec_tree["trajectory"]["q_d"]]
    )  # noqa: S307


@pytest.mark.parametrize(
    "source",
    ["ur5e", "random"],
)
def test_init_then_simulate_converges_with_no_edit(tmp_path, monkeypatch, source):
    # simulate runs in this process (the console script's main); the nonlinear run takes the
    # linear run's generated code and compiled C from a cache of this test's own
    monkeypatch.setenv("PDCODEGEN_CACHE_DIR", str(tmp_path / "cache"))
    folder = tmp_path / "robot"
    folder.mkdir()
    if source == "ur5e":
        shutil.copy(ROOT / "derive" / "ur5e.urdf", folder / "arm.urdf")
    else:
        (folder / "arm.urdf").write_text(random_urdf(5, 4))
    done = _run("init", str(folder / "arm.urdf"), "-o", str(folder / "arm.yaml"))
    assert done.returncode == 0, done.stderr
    tree = yaml.safe_load((folder / "arm.yaml").read_text())
    assert tree["urdf"]["file"] == "arm.urdf"  # relative to the spec's folder
    for controller in ("linear", "nonlinear"):
        status, err, _ = run_cli([
            "simulate", str(folder / "arm.yaml"), "--controller", controller,
            "-o", str(tmp_path / "out"), "--quiet",
        ])  # fmt: skip
        assert status == 0, err
        metrics = json.loads(
            (tmp_path / "out" / tree["name"] / controller / "metrics.json").read_text()
        )
        assert max(j["final_error"] for j in metrics["joints"]) < 1e-4  # continuous: converged
        assert max(j["c_final_error"] for j in metrics["joints"]) < TAIL_ERROR  # sampled, 1 kHz
        assert all(j["settled"] for j in metrics["joints"])
        for joint in metrics["joints"]:  # the law never asks beyond the file's effort limits
            assert joint["peak_torque"] <= joint["torque_limit"] * 1.001
        assert metrics["torque_excesses"] == []


def test_init_is_deterministic_and_stdout_matches_the_file(tmp_path):
    (tmp_path / "arm.urdf").write_text(vendor_like_urdf())
    first = _run("init", "arm.urdf", cwd=tmp_path)
    second = _run("init", "arm.urdf", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    assert first.stdout == second.stdout
    assert _run("init", "arm.urdf", "-o", "arm.yaml", "--quiet", cwd=tmp_path).returncode == 0
    assert (tmp_path / "arm.yaml").read_text() == first.stdout  # the same folder: the same text
    assert yaml.safe_load(first.stdout)["urdf"]["file"] == "arm.urdf"


def test_stdout_names_a_urdf_outside_the_current_folder_absolutely(tmp_path):
    (tmp_path / "vendor").mkdir()
    (tmp_path / "work").mkdir()
    urdf = tmp_path / "vendor" / "arm.urdf"
    urdf.write_text(vendor_like_urdf())
    done = _run("init", str(urdf), cwd=tmp_path / "work")
    assert done.returncode == 0, done.stderr
    assert yaml.safe_load(done.stdout)["urdf"]["file"] == str(urdf.resolve())
    (tmp_path / "work" / "arm.yaml").write_text(done.stdout)
    spec = load_spec(tmp_path / "work" / "arm.yaml")  # the reader takes the absolute path
    assert spec.ndof == 4
    # -o into another folder: relative when the URDF is inside it, else absolute
    done = _run("init", str(urdf), "-o", str(tmp_path / "vendor" / "arm.yaml"))
    assert yaml.safe_load((tmp_path / "vendor" / "arm.yaml").read_text())["urdf"]["file"] == (
        "arm.urdf"
    )


def test_trajectory_stays_inside_the_limits_and_gains_keep_the_sampled_loop_stable(tmp_path):
    (tmp_path / "arm.urdf").write_text(vendor_like_urdf())
    text = init_spec(tmp_path / "arm.urdf", spec_path=tmp_path / "arm.yaml").text
    tree = yaml.safe_load(text)
    t = np.linspace(0, 8, 801)
    q = _q_d(tree, t)
    dq = np.gradient(q, t, axis=1)
    limits = {1: (0.2, 2.2, 1.5), 2: (-0.1, 0.3, 0.5), 3: (-3, 3, 3)}  # j2, j3, j4
    for i, (lower, upper, velocity) in limits.items():
        assert lower < q[i].min() and q[i].max() < upper
        assert abs(q[i].mean() - (lower + upper) / 2) < 1e-2  # about the middle of the range
        assert np.abs(dq[i]).max() <= 0.5 * velocity * 1.01
    assert np.abs(dq[0]).max() <= 0.5 * 2 * 1.01  # continuous: the velocity limit only
    q0 = tree["simulation"]["q0"]
    assert all(lower <= q0[i] <= upper for i, (lower, upper, _) in limits.items())
    assert 0 < np.max(np.abs(np.array(q0) - q[:, 0])) <= 0.05 + 1e-9
    assert tree["simulation"]["rate_hz"] == RATE_HZ
    assert tree["torque_limits"] == [80, 80, 200, 80]
    # the frozen-configuration check, redone here from the model and the written gains
    chain = build_model(load_spec(tmp_path / "arm.urdf")).chain
    kv = np.diag(tree["controller"]["linear"]["kv"])
    kp = np.diag(tree["controller"]["linear"]["kp"])
    h = 1 / RATE_HZ
    n = 4
    for k in range(0, len(t), 20):
        m = np.array(crba(FloatAlgebra(chain, q[:, k])), dtype=float)
        mi = np.linalg.inv(m)
        assert h * max(abs(np.linalg.eigvals(mi @ kv))) <= MAX_H_KV * 1.05
        a_d = np.block([[np.eye(n), h * np.eye(n)], [np.zeros((n, n)), np.eye(n)]])
        b_d = np.vstack([h * h / 2 * mi, h * mi])
        assert max(abs(np.linalg.eigvals(a_d - b_d @ np.hstack([kp, kv])))) < 1


def test_hostile_names_round_trip(tmp_path):
    # a link name and a joint name that would end a YAML scalar and start a comment or a key
    (tmp_path / "arm.urdf").write_text(
        vendor_like_urdf(tip_name="a: b&#10;#", joint_name="x: {y}&#10;- z #c")
    )
    done = _run("init", "arm.urdf", "--tip", "a: b\n#", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    tree = yaml.safe_load(done.stdout)
    assert tree["urdf"]["tip"] == "a: b\n#"
    assert "x: {y}\n- z #c" in tree["joints"]
    (tmp_path / "arm.yaml").write_text(done.stdout)
    spec = load_spec(tmp_path / "arm.yaml")
    assert spec.ndof == 4
    for line in done.stdout.splitlines():  # every comment line is ours: no name reached one
        assert not line.startswith("#") or ("a: b" not in line and "{y}" not in line)


def test_missing_effort_and_stiff_friction_are_said(tmp_path):
    (tmp_path / "arm.urdf").write_text(
        vendor_like_urdf(efforts=False, dynamics='<dynamics damping="0.5" friction="40"/>')
    )
    done = _run("init", "arm.urdf", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    tree = yaml.safe_load(done.stdout)
    assert "torque_limits" not in tree
    assert "No torque_limits: joint(s) 1 of the file" in " ".join(done.stdout.split())
    assert tree["joints"]["j2"] == {"armature": 0, "viscous": 0, "coulomb": 0}
    assert "Joint 2: <dynamics> viscous 0.5, coulomb 40 left out" in " ".join(done.stdout.split())
    assert "friction left out" in done.stderr
    # mild friction is kept as the file gives it
    (tmp_path / "mild.urdf").write_text(
        vendor_like_urdf(dynamics='<dynamics damping="0.01" friction="0"/>')
    )
    tree = yaml.safe_load(_run("init", "mild.urdf", cwd=tmp_path).stdout)
    assert tree["joints"]["j2"] == {"armature": 0, "viscous": 0.01, "coulomb": 0}


def test_bad_input_exits_2_and_writes_nothing(tmp_path):
    (tmp_path / "arm.xml").write_text("<mujoco/>")
    done = _run("init", "arm.xml", "-o", "arm.yaml", cwd=tmp_path)
    assert done.returncode == 2
    assert "MJCF" in done.stderr and "not supported yet" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "arm.yaml").exists()
    (tmp_path / "arm.urdf").write_text(vendor_like_urdf())
    (tmp_path / "old.yaml").write_text("mine\n")
    done = _run("init", "arm.urdf", "-o", "old.yaml", cwd=tmp_path)
    assert done.returncode == 2 and "never replaces" in done.stderr
    assert (tmp_path / "old.yaml").read_text() == "mine\n"
    done = _run("init", "arm.urdf", "--tip", "nowhere", cwd=tmp_path)
    assert done.returncode == 2 and "nowhere" in done.stderr and done.stdout == ""
    before = sorted(os.listdir(tmp_path))
    done = _run("init", "arm.urdf", "-o", "no/such/folder.yaml", cwd=tmp_path)
    assert done.returncode == 2 and sorted(os.listdir(tmp_path)) == before


def test_base_and_tip_select_the_chain(tmp_path):
    (tmp_path / "arm.urdf").write_text(vendor_like_urdf())
    tree = yaml.safe_load(
        _run("init", "arm.urdf", "--base", "l1", "--tip", "l3", cwd=tmp_path).stdout
    )
    assert tree["urdf"] == {"file": "arm.urdf", "base": "l1", "tip": "l3"}
    assert list(tree["joints"]) == ["j2", "j3"]
    # the same options on prove and simulate for a .urdf given alone
    done = _run(
        "prove", "arm.urdf", "--base", "l1", "--tip", "l3", "-o", "out", "--quiet", cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    manifest = tmp_path / "out" / "vendor_arm_4" / "proof" / "manifest.json"
    assert json.loads(manifest.read_text())["ndof"] == 2
    assert load_spec(tmp_path / "arm.urdf", base="l1", tip="l3").ndof == 2
    assert load_spec(tmp_path / "arm.urdf").ndof == 4
    # a YAML spec names its ends itself
    (tmp_path / "arm.yaml").write_text(_run("init", "arm.urdf", cwd=tmp_path).stdout)
    done = _run("derive", "arm.yaml", "--tip", "l3", "-o", "gen", cwd=tmp_path)
    assert done.returncode == 2 and "--base/--tip" in done.stderr
    assert not (tmp_path / "gen").exists()
