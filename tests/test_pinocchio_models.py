"""The Pinocchio oracle of tests/pinocchio_models.py itself: modified DH (Craig) chains, checked
against Craig's transforms written out here and against pdcodegen's recursions in floats, and a
URDF spec refused by name rather than crashing (the bench crashed on the UR5e)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from pinocchio_models import pinocchio_model
from random_arms import random_dh_arm

from pdcodegen.model import build_model, recursive
from pdcodegen.spec import parse_spec


def _mdh_spec(seed: int, n: int, payload: bool = False):
    """A random modified-DH arm: random_dh_arm's fields (arbitrary angles, prismatic joints,
    full inertia tensors) read in Craig's convention."""
    text = random_dh_arm(seed, n).replace("kinematics: dh", "kinematics: mdh")
    assert "kinematics: mdh" in text
    if payload:
        text += (
            "payload: {mass: 0.7, com: [0.02, -0.01, 0.05], "
            "inertia: {xx: 0.003, yy: 0.002, zz: 0.001, xy: 0.0002, xz: 0, yz: -0.0001}}\n"
        )
    return parse_spec(text, f"mdh_{seed}_{n}.yaml")


def _craig(a, alpha, d, theta) -> np.ndarray:
    """Rx(alpha) Tx(a) Rz(theta) Tz(d) as a 4x4 matrix (Craig, eq. 3.6)."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st, 0, a],
            [st * ca, ct * ca, -sa, -sa * d],
            [st * sa, ct * sa, ca, ca * d],
            [0, 0, 0, 1],
        ]
    )


@pytest.mark.parametrize("seed", [3, 8, 21])
def test_mdh_frames_follow_craig(seed):
    spec = _mdh_spec(seed, 6)
    model = pinocchio_model(spec)
    data = model.createData()
    values = spec.numeric_parameters
    q = np.random.default_rng(seed).uniform(-2, 2, spec.ndof)
    pin.forwardKinematics(model, data, q)
    pose = np.eye(4)
    for i, link in enumerate(spec.links):
        a, alpha, d, theta = (
            float(getattr(link, k).xreplace(values)) for k in ("a", "alpha", "d", "theta")
        )
        if link.joint == "revolute":
            theta += q[i]
        else:
            d += q[i]
        pose = pose @ _craig(a, alpha, d, theta)
        assert np.allclose(data.oMi[i + 1].homogeneous, pose, atol=1e-12), (seed, i)


@pytest.mark.parametrize(("seed", "payload"), [(5, False), (13, True), (34, True)])
def test_mdh_dynamics_match_the_recursions(seed, payload):
    spec = _mdh_spec(seed, 7, payload)
    model = pinocchio_model(spec)
    data = model.createData()
    chain = build_model(spec).chain
    rng = np.random.default_rng(seed)
    for _ in range(5):
        q, dq = rng.uniform(-3, 3, (2, spec.ndof))
        alg = recursive.FloatAlgebra(chain, q)
        ours_m = np.array(recursive.crba(alg), dtype=float)
        theirs_m = pin.crba(model, data, q)
        theirs_m = np.triu(theirs_m) + np.triu(theirs_m, 1).T
        assert np.allclose(ours_m, theirs_m, rtol=1e-10, atol=1e-10)
        ours_g = np.array(recursive.gravity(alg), dtype=float)
        assert np.allclose(ours_g, pin.computeGeneralizedGravity(model, data, q), atol=1e-10)
        ours_c = np.array(recursive.coriolis_matrix(alg, list(dq)), dtype=float)
        theirs_c = pin.computeCoriolisMatrix(model, data, q, dq)
        assert np.allclose(ours_c, theirs_c, rtol=1e-10, atol=1e-10)


def test_mdh_is_not_read_as_dh():
    """The same fields in the two conventions are different robots (the old oracle read every
    non-planar spec as standard DH: the Panda's "FAIL 4.3e-1")."""
    mdh = _mdh_spec(9, 5)
    dh = parse_spec(random_dh_arm(9, 5), "dh.yaml")
    q = np.linspace(-1, 1, 5)
    m_mdh = pin.crba(pinocchio_model(mdh), pinocchio_model(mdh).createData(), q)
    m_dh = pin.crba(pinocchio_model(dh), pinocchio_model(dh).createData(), q)
    assert not np.allclose(m_mdh, m_dh, atol=1e-3)


def test_urdf_spec_is_refused_by_name(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(
        """<robot name="arm">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
</robot>
"""
    )
    from pdcodegen.spec import load_spec

    spec = load_spec(urdf)
    with pytest.raises(ValueError, match="pinocchio_model_from_urdf"):
        pinocchio_model(spec)
