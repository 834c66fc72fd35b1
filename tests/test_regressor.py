"""The dynamics regressor and the base parameters (`pdcodegen.model.regressor`), issue 12.

Against independent references:
- Pinocchio (models written from the spec conventions, `pinocchio_models`, or its own URDF
  loader): Y(q, dq, dq, ddq) theta against `rnea` and `computeJointTorqueRegressor` theta_pin
  at 200 seeded states; Y's entries against Pinocchio's regressor after the change of each
  body's frame (our chain frames against Pinocchio's joint frames, measured by both forward
  kinematics), which is the identity for the planar and the DH arms with theta = 0;
- with a reference velocity dq_r != dq: Pinocchio's M ddq_r + C(q, dq) dq_r + G
  (crba, computeCoriolisMatrix, computeGeneralizedGravity) and the energy-based closed form;
- the drives: Pinocchio with armature plus the friction written out here, at dq_r;
- the base-parameter counts: the exact rank (rational row reduction of the exact regressor),
  the sampled QR of our regressor, and the SVD rank of Pinocchio's regressor stacked at other
  states; the two-link count also by hand (below), the PUMA 560's by Khalil's rule.
"""

from __future__ import annotations

from fractions import Fraction
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from pinocchio_models import (
    pinocchio_configuration,
    pinocchio_model,
    pinocchio_model_from_urdf,
    relative_residual,
)
from random_arms import random_dh_arm
from random_urdf import chain_joints, random_urdf

from pdcodegen.model import build_chain
from pdcodegen.model import regressor as rg
from pdcodegen.model.chain import Body
from pdcodegen.spec import load_spec, parse_spec

ROOT = Path(__file__).resolve().parents[1]
STATES = 200
TOLERANCE = 1e-9  # relative, norm-wise per state

# A standard-DH arm with drives: armature, viscous and smooth Coulomb friction (two widths),
# theta offsets (so Pinocchio's joint frames are not the chain's), a prismatic joint.
DRIVES = """
name: dh_drives
kinematics: dh
gravity: [0.3, -1.2, -9.7]
links:
  - {joint: revolute, a: 0.1, alpha: 90 deg, d: 0.4, theta: 0.2 rad, mass: 3,
     com: [0, -0.1, 0.02], inertia: {xx: 0.05, yy: 0.04, zz: 0.03, xy: 0.002},
     armature: 0.3, viscous: 0.8, coulomb: 0.5}
  - {joint: prismatic, a: 0.05, alpha: -90 deg, d: 0.2, theta: 90 deg, mass: 1.5,
     com: [0.01, 0.02, -0.15], inertia: {xx: 0.02, yy: 0.02, zz: 0.004, xz: 0.001},
     armature: 0.05, viscous: 2.0, coulomb: 1.5, coulomb_velocity: 0.05}
  - {joint: revolute, a: 0.2, alpha: 30 deg, d: 0.05, theta: 15 deg, mass: 0.8,
     com: [0.1, 0, 0.01], inertia: {xx: 0.003, yy: 0.004, zz: 0.002, xy: 0.0001},
     armature: 0.1, viscous: 0.4}
"""


class Case:
    """One robot: our chain and regressor, Pinocchio's model of the same robot."""

    def __init__(self, spec, model: pin.Model):
        self.spec = spec
        self.chain = build_chain(spec)
        self.n = self.chain.ndof
        self.model = model
        self.data = model.createData()
        self.function = rg.regressor_function(self.chain)
        self.theta = np.array(rg.standard_parameters(self.chain))

    @cached_property
    def base(self) -> rg.BaseParameters:
        return rg.base_parameters(self.chain)

    @cached_property
    def exact(self) -> rg.ExactRegressor | None:
        return rg.exact_regressor(self.chain)

    def states(self, seed: int, count: int = STATES) -> dict[str, np.ndarray]:
        rng = np.random.default_rng(seed)
        span = np.where(self.chain.revolute, np.pi, 0.5)
        shape = (count, self.n)
        return {
            "q": rng.uniform(-span, span, shape),
            "dq": rng.uniform(-2, 2, shape),
            "dq_r": rng.uniform(-2, 2, shape),
            "ddq_r": rng.uniform(-5, 5, shape),
        }

    def ours(self, x: dict[str, np.ndarray]) -> np.ndarray:
        return rg.evaluate(self.function, x)

    def config(self, q) -> np.ndarray:
        return pinocchio_configuration(self.model, q)

    def pin_regressor(self, q, v, a) -> np.ndarray:
        return pin.computeJointTorqueRegressor(self.model, self.data, self.config(q), v, a).copy()

    def pin_theta(self) -> np.ndarray:
        inertias = self.model.inertias
        return np.concatenate([inertias[i].toDynamicParameters() for i in range(1, self.n + 1)])

    def pin_dynamics(self, q, dq):
        config = self.config(q)
        mass = pin.crba(self.model, self.data, config).copy()
        mass = np.triu(mass) + np.triu(mass, 1).T
        coriolis = pin.computeCoriolisMatrix(self.model, self.data, config, dq).copy()
        gravity = pin.computeGeneralizedGravity(self.model, self.data, config).copy()
        return mass, coriolis, gravity


def _spec(text: str, name: str):
    return parse_spec(text, f"{name}.yaml")


def _urdf_case(path: Path, text: str) -> Case:
    spec = load_spec(path)
    gravity = [float(sp.sympify(g)) for g in build_chain(spec).gravity]
    joints = [link.name for link in spec.links]
    assert joints == [j["name"] for j in chain_joints(text)]
    return Case(spec, pinocchio_model_from_urdf(text, joints, gravity))


def _build(name: str, folder: Path) -> Case:
    if name == "ur5e":
        path = ROOT / "derive" / "ur5e.urdf"
        return _urdf_case(path, path.read_text())
    if name == "random_urdf":  # axes in no particular direction, fixed joints, continuous joints
        path = folder / "random.urdf"
        path.write_text(random_urdf(344, 4))
        return _urdf_case(path, path.read_text())
    if name == "random_dh":
        spec = _spec(random_dh_arm(12, 5), "random_dh")
    elif name == "dh_drives":
        spec = _spec(DRIVES, "dh_drives")
    else:
        spec = load_spec(ROOT / "derive" / f"{name}.yaml")
    model = pinocchio_model(spec)
    model.armature = np.array([float(sp.sympify(link.armature)) for link in spec.links])
    return Case(spec, model)


ROBOTS = ["twolink", "puma560", "ur5e", "random_urdf", "random_dh", "dh_drives"]
RIGID = ["twolink", "puma560", "ur5e", "random_urdf", "random_dh"]  # theta: Pinocchio's size


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    cache: dict[str, Case] = {}

    def get(name: str) -> Case:
        if name not in cache:
            cache[name] = _build(name, tmp_path_factory.mktemp(name))
        return cache[name]

    return get




# --- the parameter vector -----------------------------------------------------------------


def test_body_parameters_are_pinocchios_dynamic_parameters_in_its_order():
    rng = np.random.default_rng(3)
    for _ in range(5):
        mass = rng.uniform(0.5, 5)
        com = rng.uniform(-0.3, 0.3, 3)
        a = rng.standard_normal((3, 3))
        tensor = a @ a.T + 0.1 * np.eye(3)
        body = Body(
            mass=sp.Float(mass, 30),
            com=tuple(sp.Float(c, 30) for c in com),
            inertia=sp.Matrix(3, 3, [sp.Float(x, 30) for x in tensor.ravel()]),
        )
        ours = np.array([float(x) for x in rg.body_parameters(body)])
        theirs = pin.Inertia(mass, com, tensor).toDynamicParameters()
        assert np.allclose(ours, theirs, rtol=1e-13, atol=1e-14)
    assert rg.BODY_PARAMETERS == ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def test_names_and_layout_with_drives(cases):
    chain = cases("dh_drives").chain
    names = rg.parameter_names(chain)
    assert names[:10] == ("m1", "mx1", "my1", "mz1", "Ixx1", "Ixy1", "Iyy1", "Ixz1", "Iyz1", "Izz1")
    assert names[30:] == ("Ia1", "Ia2", "Ia3", "fv1", "fv2", "fv3", "fc1", "fc2", "fc3")
    theta = rg.standard_parameters(chain)
    assert theta[30:] == [0.3, 0.05, 0.1, 0.8, 2.0, 0.4, 0.5, 1.5, 0.0]
    assert len(rg.parameter_names(chain, armature=False, friction=False)) == 30
    assert len(rg.parameter_names(cases("twolink").chain)) == 20  # no drives: none by default
    assert len(rg.parameter_names(cases("twolink").chain, armature=True, friction=True)) == 26


@pytest.mark.parametrize("name", ["twolink", "puma560"])
def test_standard_parameters_are_pinocchios_where_the_frames_coincide(cases, name):
    case = cases(name)
    assert np.allclose(case.theta, case.pin_theta(), rtol=1e-14, atol=1e-15)


# --- the regressor against Pinocchio --------------------------------------------------------


@pytest.mark.parametrize("name", ROBOTS)
def test_regressor_times_theta_is_pinocchios_inverse_dynamics(cases, name):
    """Y(q, dq, dq, ddq) theta = rnea(q, dq, ddq) [+ F(dq)] = Y_pin theta_pin [+ ...]."""
    case = cases(name)
    x = case.states(seed=21)
    x["dq_r"] = x["dq"]
    y = case.ours(x)
    ours = y @ case.theta
    rnea, regressor = [], []
    for q, v, a in zip(x["q"], x["dq"], x["ddq_r"], strict=True):
        rnea.append(pin.rnea(case.model, case.data, case.config(q), v, a).copy())
        regressor.append(case.pin_regressor(q, v, a) @ case.pin_theta() + case.model.armature * a)
    friction = _friction(case.chain, x["dq"])
    assert relative_residual(ours, np.array(rnea) + friction) <= TOLERANCE
    assert relative_residual(ours, np.array(regressor) + friction) <= TOLERANCE
    assert np.max(np.abs(ours)) > 1.0  # not trivially zero


def _friction(chain, rate: np.ndarray) -> np.ndarray:
    out = np.zeros_like(rate)
    for i, joint in enumerate(chain.joints):
        b, c, w = (chain.value(x) for x in (joint.viscous, joint.coulomb, joint.coulomb_velocity))
        out[:, i] = b * rate[:, i] + c * np.tanh(rate[:, i] / w)
    return out


def _our_frames(chain, q) -> list[tuple[np.ndarray, np.ndarray]]:
    """(rotation, origin) of each joint's moving frame in the base, from the chain's numbers
    (placement, then the motion about or along the axis)."""
    rotation, origin = np.eye(3), np.zeros(3)
    out = []
    for joint, x in zip(chain.joints, q, strict=True):
        placement = np.array(
            [[chain.value(joint.rotation[r, c]) for c in range(3)] for r in range(3)]
        )
        origin = origin + rotation @ np.array([chain.value(t) for t in joint.translation])
        rotation = rotation @ placement
        axis = np.array([chain.value(a) for a in joint.axis])
        if joint.revolute:
            k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            rotation = rotation @ (np.eye(3) + np.sin(x) * k + (1 - np.cos(x)) * k @ k)
        else:
            origin = origin + rotation @ axis * x
        out.append((rotation, origin))
    return out


def _parameter_map(rotation: np.ndarray) -> np.ndarray:
    """10 x 10: a body's (m, h, I_o) in Pinocchio's order, expressed in a frame turned by
    `rotation` (coordinates x' = rotation x, same origin): m' = m, h' = R h, I' = R I R^T."""
    out = np.zeros((10, 10))
    order = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))
    for k in range(10):
        e = np.zeros(10)
        e[k] = 1.0
        tensor = np.zeros((3, 3))
        for v, (r, c) in zip(e[4:], order, strict=True):
            tensor[r, c] = tensor[c, r] = v
        h = rotation @ e[1:4]
        turned = rotation @ tensor @ rotation.T
        out[:, k] = [e[0], *h, *(turned[r, c] for r, c in order)]
    return out


@pytest.mark.parametrize("name", RIGID)
def test_regressor_entries_are_pinocchios_after_the_change_of_frames(cases, name):
    """Y = Y_pin T, T = diag(T_i) mapping our body parameters into Pinocchio's joint frames
    (the frames share their origins; the turn between them is constant); T is the identity for
    twolink and the PUMA 560. (pdcodegen reads the UR5e's rpy 1.570796327 as pi/2, the URDF
    reader's `snap_angles`: its frames are Pinocchio's to ~3e-10, hence 1e-9.)"""
    case = cases(name)
    x = case.states(seed=22, count=40)
    x["dq_r"] = x["dq"]
    y = case.ours(x)
    blocks = None
    for k, (q, v, a) in enumerate(zip(x["q"], x["dq"], x["ddq_r"], strict=True)):
        pin.forwardKinematics(case.model, case.data, case.config(q))
        turns = []
        for i, (rotation, origin) in enumerate(_our_frames(case.chain, q)):
            placement = case.data.oMi[i + 1]
            assert np.allclose(placement.translation, origin, rtol=0, atol=1e-9)
            turns.append(placement.rotation.T @ rotation)  # our coordinates -> Pinocchio's
        if blocks is None:
            blocks = turns
        assert np.allclose(np.array(turns), np.array(blocks), rtol=0, atol=1e-9)  # constant
        t = np.zeros((10 * case.n, 10 * case.n))
        for i, turn in enumerate(turns):
            t[10 * i : 10 * i + 10, 10 * i : 10 * i + 10] = _parameter_map(turn)
        theirs = case.pin_regressor(q, v, a) @ t
        assert np.abs(y[k] - theirs).max() <= TOLERANCE * max(1.0, np.abs(theirs).max())
    identity = all(np.allclose(b, np.eye(3), rtol=0, atol=1e-14) for b in blocks)
    assert identity == (name in ("twolink", "puma560"))


@pytest.mark.parametrize("name", ROBOTS)
def test_a_reference_velocity_gives_m_ddq_r_plus_c_dq_r_plus_g(cases, name):
    """Y(q, dq, dq_r, ddq_r) theta = M ddq_r + C(q, dq) dq_r + G [+ armature ddq_r + F(dq_r)],
    C Pinocchio's (Christoffel) Coriolis matrix; dq_r != dq."""
    case = cases(name)
    x = case.states(seed=23)
    ours = case.ours(x) @ case.theta
    theirs = []
    for q, dq, dq_r, ddq_r in zip(x["q"], x["dq"], x["dq_r"], x["ddq_r"], strict=True):
        mass, coriolis, gravity = case.pin_dynamics(q, dq)
        theirs.append(mass @ ddq_r + coriolis @ dq_r + gravity)
    theirs = np.array(theirs) + _friction(case.chain, x["dq_r"])
    assert relative_residual(ours, theirs) <= TOLERANCE
    x_same = dict(x, dq_r=x["dq"])  # and it is not the velocity product at dq
    assert relative_residual(case.ours(x_same) @ case.theta, theirs) > 1e-3


@pytest.mark.parametrize("name", ["twolink", "puma560"])
def test_a_reference_velocity_agrees_with_the_closed_form(cases, derived, name):
    """The same against the energy-based closed form (M from the kinetic energy, C from the
    Christoffel symbols, G from the potential energy)."""
    case = cases(name)
    dyn = derived(name)
    args = (dyn.q, dyn.dq)
    mass, coriolis, gravity = (
        sp.lambdify(args, dyn.in_q(m), "numpy", cse=True)
        for m in (dyn.mass_matrix, dyn.coriolis_matrix, dyn.gravity_vector)
    )
    x = case.states(seed=24, count=50)
    ours = case.ours(x) @ case.theta
    theirs = [
        np.array(mass(q, dq), dtype=float) @ a
        + np.array(coriolis(q, dq), dtype=float) @ r
        + np.array(gravity(q, dq), dtype=float).ravel()
        for q, dq, r, a in zip(x["q"], x["dq"], x["dq_r"], x["ddq_r"], strict=True)
    ]
    assert relative_residual(ours, np.array(theirs)) <= TOLERANCE


def test_body_and_base_coordinates_give_the_same_regressor(cases):
    case = cases("twolink")  # parallel axes: the kernels may use either
    world = rg.regressor_function(case.chain, frames="world")
    x = case.states(seed=25, count=50)
    assert np.allclose(rg.evaluate(world, x), case.ours(x), rtol=0, atol=1e-12)


# --- base parameters ------------------------------------------------------------------------


def _numerical_rank(w: np.ndarray) -> tuple[int, np.ndarray]:
    """SVD rank of stacked regressors with unit columns (a column below 1e-10 of the largest is
    an identically zero one, rounded: it stays 0), and the singular values over the largest."""
    norms = np.linalg.norm(w, axis=0)
    w = np.where(norms > 1e-10 * norms.max(), w / np.maximum(norms, 1e-300), 0.0)
    sigma = np.linalg.svd(w, compute_uv=False)
    sigma = sigma / sigma[0]
    return int(np.sum(sigma > 1e-8)), sigma


def _pinocchio_rank(case: Case, seed: int, count: int = 60, drives: bool = False):
    """The rank of Pinocchio's regressor stacked at `count` states of its own (dq_r = dq); with
    `drives`, beside it the columns of the armature (ddq_i) and friction (dq_i, tanh(dq_i/w_i))
    of every joint."""
    x = case.states(seed=seed, count=count)
    rows = []
    for q, v, a in zip(x["q"], x["dq"], x["ddq_r"], strict=True):
        block = [case.pin_regressor(q, v, a)]
        if drives:
            widths = [case.chain.value(j.coulomb_velocity) for j in case.chain.joints]
            block += [np.diag(a), np.diag(v), np.diag(np.tanh(v / np.array(widths)))]
        rows.append(np.hstack(block))
    return _numerical_rank(np.vstack(rows))


def _pinocchio_beta(case: Case, base: rg.BaseParameters, seed: int, count: int = 60):
    """beta from Pinocchio's regressor: W_pin[:, independent] b = W_pin[:, k] for every column k
    (least squares; the independent columns as ours)."""
    x = case.states(seed=seed, count=count)
    states = zip(x["q"], x["dq"], x["ddq_r"], strict=True)
    w = np.vstack([case.pin_regressor(q, v, a) for q, v, a in states])
    kept = w[:, list(base.independent)]
    scale = np.linalg.norm(kept, axis=0)
    return (np.linalg.lstsq(kept / scale, w, rcond=None)[0] / scale[:, None]).reshape(base.rank, -1)


def _check_base(case: Case, base: rg.BaseParameters, seed: int) -> None:
    """Y_base theta_base = Y theta at fresh states, for the spec's theta and a random one."""
    x = case.states(seed=seed)
    y = case.ours(x)
    reduced = base.reduce(y)
    rng = np.random.default_rng(seed)
    for theta in (case.theta, rng.uniform(-1, 1, len(case.theta))):
        assert relative_residual(reduced @ base.values(theta), y @ theta) <= TOLERANCE


# Two-link planar arm, both axes along z, gravity in the plane, link 1 of length l1 = 1: every
# angular velocity is along z, so only m, mx, my and Izz of each body act (20 - 12 = 8 left);
# body 1's mass sits on joint 1's axis (gone: 7 left), and body 2's mass acts only through
# l1 m2 in the gravity and the Coriolis terms and l1^2 m2 in M11, exactly as mx1 and Izz1 do:
# 6 base parameters, mx1 + l1 m2, my1, Izz1 + l1^2 m2, mx2, my2, Izz2.
TWOLINK_BASE = ["mx1 + m2", "my1", "Izz1 + m2", "mx2", "my2", "Izz2"]  # l1 = 1
# PUMA 560: Khalil's rule for revolute chains whose first axis is along gravity: ZZ1R from body
# 1, and 7 (XXR, XY, XZ, YZ, ZZR, MXR, MY) from each further body: 1 + 7 * 5 = 36.
PUMA_BASE = 36


def test_twolink_base_parameters(cases):
    case = cases("twolink")
    base = case.base
    assert base.exact and base.rational
    assert base.rank == 6 == base.numeric_rank
    assert base.independent == base.numeric_independent
    rank, sigma = _pinocchio_rank(case, seed=1001)
    assert rank == 6 and sigma[5] > 1e-3 and sigma[6] < 1e-12
    assert base.expressions() == [sp.sympify(e) for e in TWOLINK_BASE]
    assert np.allclose(_pinocchio_beta(case, base, seed=1003), base.beta, rtol=0, atol=1e-9)
    assert base.base_names == ("mx1R", "my1", "Izz1R", "mx2", "my2", "Izz2")
    _check_base(case, base, seed=1002)
    # the sampled route alone finds the same rational beta
    sampled = rg.base_parameters(case.chain, exact=False, seed=5)
    assert not sampled.exact and sampled.rational
    assert sampled.coefficients == base.coefficients


def test_puma560_base_parameters(cases):
    case = cases("puma560")
    base = case.base
    assert base.exact and base.rational
    assert base.rank == PUMA_BASE == base.numeric_rank
    assert base.independent == base.numeric_independent
    assert base.margin > 1e6 and base.residual < 1e-12
    rank, sigma = _pinocchio_rank(case, seed=2001)
    assert rank == PUMA_BASE and sigma[PUMA_BASE - 1] > 1e-6 and sigma[PUMA_BASE] < 1e-12
    # one per body by Khalil's count: body 1 keeps Izz1 only, every other body 7
    bodies = [sum(1 for k in base.independent if k // 10 == i) for i in range(6)]
    assert bodies == [1, 7, 7, 7, 7, 7]
    # beta by least squares on Pinocchio's regressor (other states, dq_r = dq): the same
    assert np.allclose(_pinocchio_beta(case, base, seed=2003), base.beta, rtol=0, atol=1e-9)
    first = base.expressions()[0]  # ZZ1R, written out (the least squares above agree)
    a2, a3, d3 = (sp.Rational(x) for x in ("0.4318", "0.0203", "0.15005"))
    m3, m4, m5, m6 = sp.symbols("m3 m4 m5 m6")
    expected = sp.Symbol("Izz1") + sp.Symbol("Iyy2") + sp.Symbol("Iyy3") + a2**2 * m3
    expected += (a2**2 + a3**2 + d3**2) * (m4 + m5 + m6)
    assert sp.expand(first - expected) == 0
    _check_base(case, base, seed=2002)
    # the sampled route: the same columns, beta to rounding
    sampled = rg.base_parameters(case.chain, exact=False, seed=6)
    assert sampled.independent == base.independent
    assert np.allclose(sampled.beta, base.beta, rtol=0, atol=1e-10)


def test_the_exact_beta_is_an_identity_of_the_exact_regressor(cases):
    """Every row of the exact coefficient matrix A satisfies A = A[:, independent] beta, in
    rationals: Y theta = Y_base beta theta as polynomials (not only at samples)."""
    for name in ("twolink", "puma560"):
        exact, base = cases(name).exact, cases(name).base
        for row in exact.rows.values():
            back = {}
            for r, k in enumerate(base.independent):
                if k in row:
                    for j, b in enumerate(base.coefficients[r]):
                        if b:
                            back[j] = back.get(j, 0) + row[k] * b
            assert {j: v for j, v in back.items() if v} == row


def test_the_exact_regressor_is_the_numeric_one(cases):
    """The exact coefficient matrix evaluated at a state is the CasADi regressor there."""
    for name in ("twolink", "puma560"):
        case = cases(name)
        exact = case.exact
        x = case.states(seed=26, count=3)
        y = case.ours(x)
        for k in range(3):
            values = {}
            for i in range(case.n):
                values[f"s{i + 1}"] = np.sin(x["q"][k, i])
                values[f"c{i + 1}"] = np.cos(x["q"][k, i])
                for key in ("dq", "dq_r", "ddq_r"):
                    values[f"{key}{i + 1}"] = x[key][k, i]
            point = np.array([values[v] for v in exact.variables])
            mine = np.zeros_like(y[k])
            for (i, monom), row in exact.rows.items():
                weight = np.prod(point ** np.array(monom))
                for j, value in row.items():
                    mine[i, j] += weight * float(value)
            assert np.abs(mine - y[k]).max() <= 1e-12 * np.abs(y[k]).max()


def test_base_parameters_of_an_arm_without_rational_kinematics(cases):
    """Opaque DH angles: no exact route; the sampled one agrees with Pinocchio's rank and
    reproduces Y theta; simple coefficients come out rational."""
    case = cases("random_dh")
    assert case.exact is None
    base = case.base
    assert not base.exact and "not all rational" in base.note
    rank, sigma = _pinocchio_rank(case, seed=3001)
    assert base.rank == rank and sigma[rank - 1] > 1e-6 and sigma[rank] < 1e-12
    assert base.margin > 1e6 and base.residual < 1e-12
    _check_base(case, base, seed=3002)
    flat = [x for row in base.coefficients for x in row]
    assert any(isinstance(x, float) for x in flat)  # lengths of 8 digits stay floats
    assert sum(isinstance(x, Fraction) and x != 0 for x in flat) >= base.rank  # the identity


def test_base_parameters_with_drives(cases):
    """Armature and friction columns. Joint 1's axis is fixed in the base, so its armature acts
    as Izz1 does; joint 3's axis stays perpendicular to joint 1's (alpha = 90, -90 deg and a
    prismatic joint between them: body 2 turns about joint 1's axis only), so body 3's Izz3
    acts only on joint 3, as its armature does: Ia1 and Ia3 regroup, Ia2 (prismatic) stays,
    and every friction column is independent (the Coulomb column of joint 3 too: its parameter
    is 0, its column tanh(dq_r3 / w3) is not)."""
    case = cases("dh_drives")
    base = case.base
    names = base.names
    assert not base.exact  # 30 and 15 degrees, 0.2 rad: not rational kinematics
    for armature, inertia in (("Ia1", "Izz1"), ("Ia3", "Izz3")):
        assert names.index(armature) not in base.independent
        row = base.independent.index(names.index(inertia))
        assert base.coefficients[row][names.index(armature)] == 1  # IzzR = Izz + Ia + ...
    for k in ("Ia2", "fv1", "fv2", "fv3", "fc1", "fc2", "fc3"):
        assert names.index(k) in base.independent
    rank, sigma = _pinocchio_rank(case, seed=4001, drives=True)
    assert base.rank == rank and sigma[rank - 1] > 1e-6 and sigma[rank] < 1e-12
    _check_base(case, base, seed=4002)


def test_the_exact_route_is_bounded_by_a_count_not_by_seconds(cases, crawling_clock):
    """Over its term-operation budget the exact route gives way to the sampled one, at the same
    count on any machine: a clock 1000 s later at every reading changes nothing."""
    from pdcodegen.model.trigpoly import WorkBudgetExceeded

    case = cases("twolink")
    assert rg.exact_regressor(case.chain) is not None
    crawling_clock()
    assert rg.exact_regressor(case.chain) is not None  # the clock is no budget
    assert rg.exact_regressor(case.chain, operations=50) is None
    notes = {rg.base_parameters(case.chain, operations=50).note for _ in range(2)}
    assert len(notes) == 1
    (note,) = notes
    assert note.startswith("sampled") and "term operations (budget 50)" in note
    assert issubclass(WorkBudgetExceeded, rg.SizeBudgetExceeded)
