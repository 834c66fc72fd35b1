"""The recursions of `model/recursive.py` in process, in the manner of Pinocchio's
unittest/crba.cpp: each algorithm checked against another one and against the identities of
eq. (1)-(3), on seeded random serial chains built here, so a failure names this module and not
the pipeline.

The chains: 1 to 7 joints of general geometry built directly as a `Chain` (exact rational
rotations, unit axes along and off the coordinate axes, revolute and prismatic joints, full
centroidal tensors, gravity in no particular direction), chains whose axes are all parallel
(the world-frame recursion's cheap case, revolute axes +z and -z), and chains read from random
DH and planar specs (`random_arms`, opaque sin/cos constants); each with armature and friction
on some joints. The recursions run on CasADi SX (`SXAlgebra`, what the kernels are built from)
evaluated at seeded states, and on plain floats (`FloatAlgebra`) with exact integer unit vectors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from fractions import Fraction
from functools import cache

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from random_arms import random_dh_arm, random_planar_arm

from pdcodegen.model import build_chain, recursive
from pdcodegen.model.algebras import RingAlgebra, SXAlgebra
from pdcodegen.model.chain import Body, Chain, ConstantTable, Joint
from pdcodegen.model.kinematics import chain_inputs, variables_of
from pdcodegen.model.recursive import FloatAlgebra
from pdcodegen.model.trigpoly import TrigRing
from pdcodegen.spec import parse_spec

STATES = 4  # seeded states per chain
TOLERANCE = 1e-11  # relative to the largest entry compared; double rounding is ~1e-15
FRAMES = ("body", "world")
# unit axes with rational coordinates: the coordinate axes (4 products a rotation) and others
# (Rodrigues' formula), signs and order shuffled per joint
AXES = ((0, 0, 1), (0, 1, 0), (1, 0, 0), (2, 3, 6), (1, 4, 8), (2, 6, 9))
# (family, joints, seed): general geometry from 1 to 7 joints, and the other three families
CHAINS = [("general", n, 10 + n) for n in (1, 2, 3, 5, 7)] + [
    ("parallel", 1, 21), ("parallel", 4, 22), ("parallel", 6, 23),
    ("dh", 2, 31), ("dh", 4, 32),
    ("planar", 3, 41), ("planar", 6, 42),
]  # fmt: skip
IDS = [f"{family}{n}-{seed}" for family, n, seed in CHAINS]


def _rational(rng: np.random.Generator, low: float, high: float, den: int = 64) -> sp.Rational:
    return sp.Rational(int(round(rng.uniform(low, high) * den)), den)


def _rotation(rng: np.random.Generator) -> sp.Matrix:
    """An exact rational rotation: the Cayley transform (1 - A)^-1 (1 + A) of a skew A."""
    a, b, c = (_rational(rng, -1.5, 1.5, 8) for _ in range(3))
    skew = sp.Matrix([[0, -c, b], [c, 0, -a], [-b, a, 0]])
    return (sp.eye(3) - skew).inv() * (sp.eye(3) + skew)


def _axis(rng: np.random.Generator, coordinate: bool = False) -> tuple:
    base = AXES[rng.integers(3 if coordinate else len(AXES))]
    order = rng.permutation(3)
    signs = rng.choice((-1, 1), 3)
    norm = sp.sqrt(sum(x * x for x in base))  # an integer for every entry of AXES
    return tuple(sp.Integer(int(signs[k] * base[order[k]])) / norm for k in range(3))


def _body(rng: np.random.Generator) -> Body:
    """Mass, COM and a centroidal tensor R diag(I1, I2, I3) R^T of a real solid (the principal
    moments from positive second moments: the triangle inequality holds strictly)."""
    mass = _rational(rng, 0.3, 4.0)
    second = [mass * _rational(rng, 0.001, 0.02, 1024) for _ in range(3)]
    principal = sp.diag(second[1] + second[2], second[0] + second[2], second[0] + second[1])
    rotation = _rotation(rng)
    com = tuple(_rational(rng, -0.1, 0.1) for _ in range(3))
    return Body(mass=mass, com=com, inertia=(rotation * principal * rotation.T).expand())


def _gravity(rng: np.random.Generator, planar: bool = False) -> tuple:
    direction = rng.standard_normal(3)
    if planar:
        direction[2] = 0.0
    direction *= 9.81 / np.linalg.norm(direction)
    return tuple(sp.Rational(int(round(g * 100)), 100) for g in direction)


def _drives(chain: Chain, rng: np.random.Generator) -> Chain:
    """The chain with armature on about half of its joints (one at least) and friction on
    about half (one at least)."""
    n = chain.ndof
    armed = rng.random(n) < 0.5
    rubbing = rng.random(n) < 0.5
    armed[rng.integers(n)] = rubbing[rng.integers(n)] = True
    joints = []
    for joint, armature, friction in zip(chain.joints, armed, rubbing, strict=True):
        drive = {"armature": _rational(rng, 0.05, 0.5) if armature else sp.Integer(0)}
        if friction:
            drive.update(viscous=_rational(rng, 0.1, 2.0), coulomb=_rational(rng, 0.1, 1.0))
        joints.append(replace(joint, **drive))
    return replace(chain, joints=tuple(joints))


def general_chain(n: int, seed: int) -> Chain:
    """n joints, each a rational rotation and translation from the previous frame, then a turn
    about or a slide along a unit axis (a coordinate axis or not); 1 in 4 prismatic."""
    rng = np.random.default_rng(seed)
    joints, bodies = [], []
    for i in range(n):
        joints.append(
            Joint(
                name=f"j{i + 1}",
                revolute=bool(rng.random() >= 0.25),
                axis=_axis(rng),
                rotation=_rotation(rng),
                translation=tuple(_rational(rng, -0.4, 0.4) for _ in range(3)),
            )
        )
        bodies.append(_body(rng))
    chain = Chain(f"general{n}", tuple(joints), tuple(bodies), _gravity(rng), ConstantTable())
    return _drives(chain, rng)


def parallel_chain(n: int, seed: int) -> Chain:
    """Every frame turned about the base z axis only (`recursive.parallel_axes`): placements
    Rz(phi) with opaque sin/cos of phi, revolute joints about +z or -z, prismatic ones along
    any axis."""
    rng = np.random.default_rng(seed)
    table = ConstantTable()
    joints, bodies = [], []
    for i in range(n):
        revolute = i == 0 or bool(rng.random() >= 0.3)
        phi = _rational(rng, -3.0, 3.0, 16)
        c, s = table.cos_sin(phi)
        sign = int(rng.choice((-1, 1)))
        joints.append(
            Joint(
                name=f"j{i + 1}",
                revolute=revolute,
                axis=(sp.Integer(0), sp.Integer(0), sp.Integer(sign)) if revolute else _axis(rng),
                rotation=sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
                translation=tuple(_rational(rng, -0.4, 0.4) for _ in range(3)),
                z_angle=phi,
            )
        )
        bodies.append(_body(rng))
    chain = Chain(f"parallel{n}", tuple(joints), tuple(bodies), _gravity(rng), table)
    return _drives(chain, rng)


def spec_chain(family: str, n: int, seed: int) -> Chain:
    """A random DH or planar spec read by the spec reader and built by `build_chain`."""
    text = (random_dh_arm if family == "dh" else random_planar_arm)(seed, n)
    chain = build_chain(parse_spec(text, f"{family}{n}.yaml"))
    return _drives(chain, np.random.default_rng(seed))


@cache
def chain_of(family: str, n: int, seed: int) -> Chain:
    if family == "general":
        return general_chain(n, seed)
    if family == "parallel":
        return parallel_chain(n, seed)
    return spec_chain(family, n, seed)


@dataclass
class Recursions:
    """One chain's recursions in both frames, built on SX once and evaluated at states."""

    chain: Chain
    function: ca.Function
    names: list[str]

    def __call__(self, q, dq, v, a) -> dict[str, np.ndarray]:
        values = self.function(q, dq, v, a)
        return {
            name: np.array(value).ravel() for name, value in zip(self.names, values, strict=True)
        }


def _flat(rows: list[list]) -> ca.SX:
    return ca.vertcat(*[e for row in rows for e in row])


def sx_recursions(chain: Chain, frames=FRAMES) -> Recursions:
    """crba, passivity_rnea (the factorised pass, dq_r apart from dq), the ordinary RNEA
    (dq_r is dq), the bias pass (no acceleration), gravity, per frame; the Coriolis matrix, and
    the q-Jacobians of M and G."""
    n = chain.ndof
    q, dq, v, a = (ca.SX.sym(name, n) for name in ("q", "dq", "v", "a"))
    alg = SXAlgebra(chain, q)
    dq_, v_, a_ = ([x[i] for i in range(n)] for x in (dq, v, a))
    outputs = {}
    for f in frames:
        outputs[f"M/{f}"] = _flat(recursive.crba(alg, f))
        outputs[f"rnea/{f}"] = ca.vertcat(*recursive.passivity_rnea(alg, dq_, v_, a_, frames=f))
        outputs[f"ordinary/{f}"] = ca.vertcat(
            *recursive.passivity_rnea(alg, dq_, dq_, a_, frames=f)
        )
        outputs[f"bias/{f}"] = ca.vertcat(*recursive.passivity_rnea(alg, dq_, dq_, frames=f))
        outputs[f"G/{f}"] = ca.vertcat(*recursive.gravity(alg, f))
    outputs["C"] = _flat(recursive.coriolis_matrix(alg, dq_))
    outputs["dM"] = ca.jacobian(outputs[f"M/{frames[0]}"], q)  # (n*n, n): column k = dM/dq_k
    outputs["dG"] = ca.jacobian(outputs[f"G/{frames[0]}"], q)
    names = list(outputs)
    function = ca.Function(chain.name, [q, dq, v, a], [ca.densify(outputs[k]) for k in names])
    return Recursions(chain, function, names)


@cache
def recursions_of(family: str, n: int, seed: int) -> Recursions:
    return sx_recursions(chain_of(family, n, seed))


def states(n: int, seed: int, count: int = STATES):
    """(q, dq, v, a) at seeded states: q over a full turn (prismatic: +-3.1 m), rates and
    accelerations of order 1."""
    rng = np.random.default_rng(1000 + seed)
    for _ in range(count):
        yield (rng.uniform(-np.pi, np.pi, n), *(rng.uniform(-2.0, 2.0, (3, n))))


def close(actual, expected, tolerance: float = TOLERANCE) -> bool:
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    scale = max(1.0, float(np.max(np.abs(expected))))
    return bool(np.max(np.abs(actual - expected), initial=0.0) <= tolerance * scale)


def _matrix(values: np.ndarray, n: int) -> np.ndarray:
    return values.reshape(n, n)


@pytest.fixture(params=CHAINS, ids=IDS)
def case(request):
    family, n, seed = request.param
    return family, n, seed, recursions_of(family, n, seed)


def test_the_chains_cover_what_the_recursions_branch_on():
    """Revolute and prismatic joints, coordinate and general axes, parallel and general chains,
    armature and friction: every branch of `recursive` the tests below rely on is exercised."""
    chains = [chain_of(*key) for key in CHAINS]
    joints = [j for chain in chains for j in chain.joints]
    assert {j.revolute for j in joints} == {True, False}
    assert any(sum(a != 0 for a in j.axis) > 1 for j in joints)  # Rodrigues' formula
    assert any(tuple(j.axis) == (0, 0, -1) and j.revolute for j in joints)  # -z about z
    assert any(j.armature != 0 for j in joints) and any(j.armature == 0 for j in joints)
    assert any(j.has_friction for j in joints)
    for (family, _, _), chain in zip(CHAINS, chains, strict=True):
        assert recursive.parallel_axes(chain) == (family in ("parallel", "planar")), family


def test_crba_is_rnea_on_unit_accelerations(case):
    """Column j of M(q) is rnea(q, 0, e_j) - rnea(q, 0, 0), and also with the joints moving:
    rnea(q, dq, e_j) - rnea(q, dq, 0) (the velocity and gravity terms cancel)."""
    _, n, seed, rec = case
    zero = np.zeros(n)
    for q, dq, _, _ in states(n, seed):
        for f in FRAMES:
            mass = _matrix(rec(q, zero, zero, zero)[f"M/{f}"], n)
            at_rest = rec(q, zero, zero, zero)[f"ordinary/{f}"]
            moving = rec(q, dq, dq, zero)[f"ordinary/{f}"]
            for j in range(n):
                unit = np.eye(n)[j]
                assert close(rec(q, zero, zero, unit)[f"ordinary/{f}"] - at_rest, mass[:, j])
                assert close(rec(q, dq, dq, unit)[f"ordinary/{f}"] - moving, mass[:, j])


def test_crba_is_rnea_on_unit_accelerations_in_floats(case):
    """The same on plain floats with exact integer unit vectors (the structural zeros that cost
    no operation) and no velocities or gravity, and the float and SX algebras agree."""
    family, n, seed, rec = case
    chain = chain_of(family, n, seed)
    q, _, _, _ = next(states(n, seed, 1))
    alg = FloatAlgebra(chain, q)
    mass = np.array(recursive.crba(alg), dtype=float)
    zero = np.zeros(n)
    assert close(mass.ravel(), rec(q, zero, zero, zero)["M/body"])
    # in base coordinates the frames of parallel axes come from `FloatAlgebra.turn`
    world = np.array(recursive.crba(alg, "world"), dtype=float)
    assert close(world.ravel(), rec(q, zero, zero, zero)["M/world"])
    for j in range(n):
        unit = [1 if k == j else 0 for k in range(n)]
        column = recursive.passivity_rnea(alg, None, None, unit, gravity=False)
        assert close(column, mass[:, j])


def test_mass_matrix_is_symmetric_positive_definite(case):
    _, n, seed, rec = case
    zero = np.zeros(n)
    for q, _, _, _ in states(n, seed):
        for f in FRAMES:
            mass = _matrix(rec(q, zero, zero, zero)[f"M/{f}"], n)
            assert np.array_equal(mass, mass.T)  # one object per pair (i, j): exactly
            eigenvalues = np.linalg.eigvalsh(mass)
            assert eigenvalues[0] > 1e-9 * eigenvalues[-1], eigenvalues
            np.linalg.cholesky(mass)


def test_bias_is_coriolis_times_dq_plus_gravity(case):
    """C(q, dq) dq + G(q) = the bias pass = the ordinary RNEA at zero acceleration = the
    factorised pass with dq_r equal to dq (another object: the other branch)."""
    _, n, seed, rec = case
    zero = np.zeros(n)
    for q, dq, _, _ in states(n, seed):
        out = rec(q, dq, dq, zero)
        coriolis = _matrix(out["C"], n)
        for f in FRAMES:
            expected = coriolis @ dq + out[f"G/{f}"]
            assert close(out[f"bias/{f}"], expected)
            assert close(out[f"ordinary/{f}"], expected)
            assert close(out[f"rnea/{f}"], expected)


def test_passivity_rnea_is_m_a_plus_c_v_plus_g(case):
    """passivity_rnea(q, dq, v, a) = M(q) a + C(q, dq) v + G(q) with the Christoffel C: the
    property the PD+ feed-forward (v = dq_d, a = ddq_d) rests on."""
    _, n, seed, rec = case
    for q, dq, v, a in states(n, seed):
        out = rec(q, dq, v, a)
        coriolis = _matrix(out["C"], n)
        for f in FRAMES:
            mass = _matrix(out[f"M/{f}"], n)
            assert close(out[f"rnea/{f}"], mass @ a + coriolis @ v + out[f"G/{f}"])


def test_coriolis_matrix_is_the_christoffel_form(case):
    """C_kj = sum_i c_ijk dq_i with c_ijk = 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k), eq. (2)-(3),
    from the q-Jacobian of the CRBA's M; hence dM/dt - 2 C is skew-symmetric."""
    _, n, seed, rec = case
    zero = np.zeros(n)
    for q, dq, _, _ in states(n, seed):
        out = rec(q, dq, zero, zero)
        dm = out["dM"].reshape(n, n, n)  # dm[r, c, k] = dM_rc/dq_k
        christoffel = 0.5 * (
            np.einsum("kji->ijk", dm) + np.einsum("kij->ijk", dm) - np.einsum("ijk->ijk", dm)
        )
        expected = np.einsum("ijk,i->kj", christoffel, dq)
        coriolis = _matrix(out["C"], n)
        assert close(coriolis, expected)
        mdot = dm @ dq
        skew = mdot - 2 * coriolis
        assert close(skew + skew.T, np.zeros((n, n)))


def test_gravity_is_the_rest_pass_and_a_gradient(case):
    """G(q) is the RNEA at rest, and the gradient of a potential: its q-Jacobian is symmetric."""
    _, n, seed, rec = case
    zero = np.zeros(n)
    for q, _, _, _ in states(n, seed):
        out = rec(q, zero, zero, zero)
        for f in FRAMES:
            assert close(out[f"ordinary/{f}"], out[f"G/{f}"])
        hessian = out["dG"].reshape(n, n)
        assert close(hessian, hessian.T)


def test_body_and_world_frames_agree(case):
    """Every pass gives the same function in body and in base coordinates."""
    _, n, seed, rec = case
    for q, dq, v, a in states(n, seed):
        out = rec(q, dq, v, a)
        for name in ("M", "rnea", "ordinary", "bias", "G"):
            assert close(out[f"{name}/world"], out[f"{name}/body"]), name


@pytest.mark.parametrize("key", [("general", 3, 13), ("parallel", 2, 24)], ids=str)
def test_the_identities_hold_exactly_on_ring_elements(key):
    """On exact trig polynomials (`RingAlgebra`, the proofs' algebra; for parallel axes its
    frames come from the angle-sum formulas of `Algebra.turn`), with symbolic v and a: CRBA =
    RNEA on unit accelerations, passivity_rnea = M a + C v + G and body = world, to the last
    term."""
    chain = chain_of(*key)
    n = chain.ndof
    tv = variables_of(chain)
    v, a = sp.symbols(f"v1:{n + 1}"), sp.symbols(f"a1:{n + 1}")
    tr = TrigRing(tv, [*chain_inputs(chain), *v, *a])
    alg = RingAlgebra(chain, tr)
    dq = [tr.gen(x) for x in tv.dq]
    v, a = [tr.element(x) for x in v], [tr.element(x) for x in a]
    coriolis = recursive.coriolis_matrix(alg, dq)
    passes = {}
    for f in FRAMES:
        mass = recursive.crba(alg, f)
        for j in range(n):
            unit = [1 if k == j else 0 for k in range(n)]
            column = recursive.passivity_rnea(alg, None, None, unit, gravity=False, frames=f)
            assert all(tr.reduce(column[i] - mass[i][j]) == 0 for i in range(n)), (f, j)
        gravity = recursive.gravity(alg, f)
        passes[f] = recursive.passivity_rnea(alg, dq, v, a, frames=f)
        for i in range(n):
            expected = sum((mass[i][k] * a[k] + coriolis[i][k] * v[k] for k in range(n)), tr.zero)
            assert tr.reduce(passes[f][i] - expected - gravity[i]) == 0, (f, i)
    assert all(tr.reduce(x - y) == 0 for x, y in zip(*passes.values(), strict=True))


def test_gravity_on_a_first_prismatic_joint_is_the_total_weight():
    """A first joint sliding along the base direction u carries the whole chain's weight:
    G_1 = -(sum of masses) g . u, whatever the joints beyond it do."""
    for n, seed in ((1, 51), (4, 52), (7, 53)):
        chain = general_chain(n, seed)
        first = replace(chain.joints[0], revolute=False)
        chain = replace(chain, joints=(first, *chain.joints[1:]))
        direction = np.array((first.rotation * sp.Matrix(first.axis)).evalf(30), dtype=float)
        weight = float(sum(b.mass for b in chain.bodies)) * np.array(chain.gravity, dtype=float)
        for q, _, _, _ in states(n, seed, 2):
            for f in FRAMES:
                g = recursive.gravity(FloatAlgebra(chain, q), f)
                assert close(g[0], -weight @ direction.ravel()), f


def _without(chain: Chain, **zeros) -> Chain:
    return replace(chain, joints=tuple(replace(j, **zeros) for j in chain.joints))


@pytest.mark.parametrize("key", [("general", 2, 12), ("general", 3, 13), ("parallel", 4, 22)])
def test_armature_adds_its_diagonal_and_friction_nothing(key):
    """The recursions with the chain's armature: M + diag(armature) and M a + diag(armature) a
    in the passes, C and G unchanged. Friction (the plant's F(dq), added by the kernels) changes
    none of the recursions."""
    chain = chain_of(*key)
    n = chain.ndof
    armature = np.array(chain.armature, dtype=float)
    assert armature.any()
    with_drives = recursions_of(*key)
    bare = sx_recursions(_without(chain, armature=sp.Integer(0)), frames=("body",))
    unrubbed = sx_recursions(
        _without(chain, viscous=sp.Integer(0), coulomb=sp.Integer(0)), frames=("body",)
    )
    assert chain.has_friction
    for q, dq, v, a in states(n, key[2]):
        ours, theirs, same = with_drives(q, dq, v, a), bare(q, dq, v, a), unrubbed(q, dq, v, a)
        assert close(_matrix(ours["M/body"] - theirs["M/body"], n), np.diag(armature))
        assert close(ours["rnea/body"] - theirs["rnea/body"], armature * a)
        assert close(ours["ordinary/body"] - theirs["ordinary/body"], armature * a)
        for name in ("bias/body", "G/body", "C", "dG"):
            assert np.array_equal(ours[name], theirs[name]), name
        for name, value in same.items():
            assert np.array_equal(value, ours[name]), name


def _spd(rng: np.random.Generator, n: int) -> list[list[Fraction]]:
    a = [[Fraction(int(rng.integers(-9, 10)), int(rng.integers(1, 5))) for _ in range(n)]
         for _ in range(n)]  # fmt: skip
    return [
        [sum((a[i][k] * a[j][k] for k in range(n)), Fraction(i == j)) for j in range(n)]
        for i in range(n)
    ]


@pytest.mark.parametrize("n", range(1, 8))
def test_ldl_solve_is_exact_and_reads_the_lower_triangle(n):
    """On exact fractions m x = b holds exactly; the upper triangle is never read; the last n
    divisions are by the pivots D_jj of m = L D L^T, whose product is det m."""
    rng = np.random.default_rng(60 + n)
    m = _spd(rng, n)
    b = [Fraction(int(rng.integers(-20, 21)), int(rng.integers(1, 7))) for _ in range(n)]
    divisions = []

    def divide(x, d):
        divisions.append(d)
        return x / d

    x = recursive.ldl_solve(m, b, divide)
    assert all(isinstance(v, Fraction) for v in x)
    assert [sum((m[i][k] * x[k] for k in range(n)), Fraction(0)) for i in range(n)] == b
    det = math.prod(divisions[-n:])
    assert sp.Rational(det.numerator, det.denominator) == sp.Matrix(m).det()
    scrambled = [[m[i][j] if j <= i else Fraction(10**6 + i * n + j) for j in range(n)]
                 for i in range(n)]  # fmt: skip
    assert recursive.ldl_solve(scrambled, b) == x


def test_ldl_solve_on_the_crba_matrix_matches_numpy(case):
    _, n, seed, rec = case
    zero = np.zeros(n)
    for q, _, _, a in states(n, seed, 2):
        mass = _matrix(rec(q, zero, zero, zero)["M/body"], n)
        x = recursive.ldl_solve(mass.tolist(), list(a))
        assert close(mass @ np.array(x), a, 1e-9)
        assert close(x, np.linalg.solve(mass, a), 1e-8)


def test_ldl_solve_keeps_structural_zeros():
    """A block-diagonal matrix with exact zeros: no division for a zero below the diagonal, so
    an algebra's structural zeros stay Python ints (and cost no operation)."""
    m = [[4, 0, 0], [0, 9, 3], [0, 3, 5]]
    calls = []

    def divide(x, d):
        calls.append((x, d))
        return Fraction(x) / d

    x = recursive.ldl_solve(m, [8, 3, 1], divide)
    assert x == [2, Fraction(1, 3), 0]
    assert all(a != 0 for a, _ in calls[:-3])  # only the (2, 1) entry is divided, then 3 pivots
    assert len(calls) == 1 + 3


@pytest.mark.parametrize("seed", range(5))
def test_friction_is_odd_and_non_decreasing(seed):
    """F(v) = viscous v + coulomb tanh(v / w): F(-v) = -F(v) exactly, F(0) = 0, F' >= 0, and
    F(v) -> viscous v +- coulomb away from the width w; no friction is exactly 0."""
    rng = np.random.default_rng(70 + seed)
    viscous, coulomb = _rational(rng, 0.0, 3.0), _rational(rng, 0.0, 2.0)
    width = _rational(rng, 0.001, 0.2, 1000)
    axis = (sp.Integer(0), sp.Integer(0), sp.Integer(1))
    joint = Joint("j", bool(seed % 2), axis, sp.eye(3), (0, 0, 0), viscous=viscous,
                  coulomb=coulomb, coulomb_velocity=width)  # fmt: skip
    rate = sp.Symbol("rate", real=True)
    friction = sp.sympify(joint.friction(rate))
    assert sp.expand(friction + friction.subs(rate, -rate)) == 0
    assert friction.subs(rate, 0) == 0
    f = sp.lambdify(rate, friction, "numpy")
    slope = sp.lambdify(rate, sp.diff(friction, rate), "numpy")
    grid = np.concatenate([np.linspace(-10 * float(width), 10 * float(width), 401),
                           np.linspace(-5.0, 5.0, 401)])  # fmt: skip
    assert np.all(slope(grid) >= 0)
    ordered = np.sort(grid)
    assert np.all(np.diff(f(ordered)) >= 0)
    far = 50 * float(width)
    assert f(far) == pytest.approx(float(viscous) * far + float(coulomb), rel=1e-12)
    assert joint.friction(rate) != 0 or viscous == coulomb == 0
    assert replace(joint, viscous=sp.Integer(0), coulomb=sp.Integer(0)).friction(rate) == 0


def test_friction_takes_no_casadi_rate():
    """SymPy turns a CasADi symbol into NaN: the friction formula refuses one (the kernels
    translate the SymPy expression instead) rather than return NaN."""
    joint = Joint("j", True, (0, 0, 1), sp.eye(3), (0, 0, 0), viscous=sp.Integer(1),
                  coulomb=sp.Integer(1))  # fmt: skip
    with pytest.raises(TypeError, match="SymPy"):
        joint.friction(ca.SX.sym("rate"))
