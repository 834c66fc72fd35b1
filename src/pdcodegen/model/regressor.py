"""The dynamics as linear in the inertial parameters: the regressor Y and the base parameters.

    M(q) ddq_r + C(q, dq) dq_r + G(q) [+ diag(armature) ddq_r + F(dq_r)]
        = Y(q, dq, dq_r, ddq_r) theta

with C the Christoffel-consistent Coriolis matrix (`recursive.passivity_rnea`, dq_r the
reference velocity beside the velocity dq; dq_r = dq gives the ordinary inverse dynamics).

**Standard parameters theta.** Ten per body i, in the chain's moving frame of joint i, the frame
`chain.Body` is given in (planar: the link frame; standard DH: DH frame i-1 turned by, or slid
along z by, q_i, NOT DH link frame i where the spec gives the COM and inertia; modified DH:
Craig's frame i; URDF: the re-expressed frame of `chain._UrdfFrames`, origin the joint's, z its
axis, not the URDF link frame in general), in Pinocchio's order
(`pinocchio.Inertia.toDynamicParameters`):

    theta_i = (m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz)

with c the centre of mass and I = I_c + m (|c|^2 1 - c c^T) the rotational inertia about the
frame's ORIGIN (the joint frame's origin), not about the COM. Names: m1, mx1, my1, mz1, Ixx1,
Ixy1, Iyy1, Ixz1, Iyz1, Izz1, m2, ... After the 10 n body entries, optionally (`armature`,
`friction`; default: when the chain has any), per joint for ALL joints: the armature Ia1..Ian
(column ddq_r_i), then the viscous coefficients fv1..fvn (column dq_r_i) and the Coulomb levels
fc1..fcn (column tanh(dq_r_i / w_i), the chain's fixed widths w_i). Friction is evaluated at the
REFERENCE velocity: F(dq_r) is the plant's F(dq) when dq_r = dq and the feed-forward's F(dq_d)
when dq_r = dq_d, as the generated PD+ laws use it. The first 10 n entries are exactly
Pinocchio's `computeJointTorqueRegressor` parameters whenever its joint frames are ours (planar
chains; DH chains whose theta offsets are 0); otherwise the two differ by a rotation of each
body's frame (test_regressor checks both).

**The regressor** (`regressor_function`) is a CasADi Function built from the very recursion the
generated kernels use: `recursive.passivity_rnea` runs on an algebra in which every body's
inertial constants are SX symbols theta (a copy of the chain whose bodies have mass theta_m,
first moment theta_h and inertia about the origin theta_I, so that the recursion's reading of
a body, mass / first_moment / inertia_at_origin, returns exactly these symbols), and
Y = d tau / d theta. tau is linear in theta (every force is a spatial inertia times a motion), so
Y is exact and free of theta (checked: building the Function fails if any theta is left).

**Base parameters** (`base_parameters`): the columns of Y are linearly dependent (a body's mass
at its joint's axis moves as the previous body does, a planar arm never feels I_xx, ...). The
base parameters are theta_b = beta theta (r of them) with Y theta = Y[:, independent] theta_b for
every state. The independent columns are chosen greedily in the standard order: a column is
kept unless it is a combination of the columns kept before it, so a later body's parameters are
regrouped into earlier ones (as in Khalil and Gautier's regrouping rules: m_j, mz_j and Iyy_j of
a revolute joint go into body j-1 and into Ixx_j - Iyy_j).

- *Exact* (when the chain's kinematics are rational numbers and the exact regressor fits its
  term budget; `BaseParameters.exact`): the same recursion runs on exact trig polynomials
  (`trigpoly.TrigRing`, theta, dq, dq_r, ddq_r as generators). Every column of Y is then a
  unique reduced polynomial; their coefficients form a rational matrix A with Y theta = 0 for all
  states exactly when A theta = 0, so the reduced row echelon form of A (computed exactly, over
  the rationals, as that of A^T A) IS beta, its pivots the independent columns. Y theta =
  Y_base beta theta is then an identity of polynomials, proven, not sampled.
- *Numerical* (always, and the result when the exact route does not apply): Y at seeded random
  states is stacked into W, columns scaled to unit norm, and a QR factorisation without pivoting
  gives, per column, its distance from the span of the columns before it: below `RANK_TOLERANCE`
  it is dependent (this is the greedy choice above, and it must give the exact route's pivots,
  `BaseParameters.numeric_rank` says what it found); beta's dependent part is the least-squares
  solution W_K B = W_D. Each dependent column's coefficients are then cleaned up: an entry
  becomes 0 below 1e-12, else the first continued-fraction convergent within 1e-12 (relative)
  of denominator <= 1000 if there is one, else stays a float; the cleaned column is kept only
  when it reproduces W's column at fresh states to 1e-12 relative (else the column with only
  the zeros snapped, else the floats as solved). `BaseParameters.rational` says whether every
  entry became a rational; "exact" there means rational numbers that agree at fresh sampled
  states, not a proof. (A chain's own rationals of many digits, 0.4318^2 = 4661281/25000000,
  are out of this route's reach: a double cannot tell them; the exact route finds them.)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from fractions import Fraction

import casadi as ca
import numpy as np
import sympy as sp
from sympy.polys.domains import QQ
from sympy.polys.matrices import DomainMatrix

from . import recursive
from .algebras import RingAlgebra, SXAlgebra
from .chain import Body, Chain
from .kinematics import variables_of
from .trigpoly import SizeBudgetExceeded, TrigRing, term_budget, work_budget

BODY_PARAMETERS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
# (row, column) of the inertia tensor entries of theta, in Pinocchio's order
_TENSOR = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))

RANK_TOLERANCE = 1e-8  # a unit column closer than this to the span of the earlier ones: dependent
# a sampled column this small against the largest is zero (rounding of an identically zero one:
# the PUMA 560's mz2 column comes out at 1e-16 of the largest)
ZERO_COLUMN = 1e-11
# the rational clean-up of a sampled beta: an entry becomes the first continued-fraction
# convergent within RATIONAL_TOLERANCE (relative) whose denominator is at most MAX_DENOMINATOR
# (0 below ZERO_TOLERANCE). Earlier convergents of a rational a/b miss it by >= 1/(2 b^2), far
# above the least-squares error (~1e-14), so a rational of small denominator is found as itself;
# the small MAX_DENOMINATOR keeps a float from matching some convergent by chance (that needs a
# partial quotient >= 1e6 / b^2 among the first ones)
RATIONAL_TOLERANCE = 1e-12
MAX_DENOMINATOR = 1000
ZERO_TOLERANCE = 1e-12
CHECK_TOLERANCE = 1e-12  # relative: a rational column must reproduce the samples this well
# the exact route's budgets, counts so that the route taken (and the report) does not depend on
# the machine or its load: terms of one reduced polynomial (`trigpoly.term_budget`; the PUMA
# 560's largest has 8364, a 7-joint arm's 28399) and term operations in all
# (`trigpoly.work_budget`; the PUMA 560 needs 1.1e5, a 6-link planar arm 5.6e4, an 8-link one
# 4.3e5, a 12-link one would take many minutes)
EXACT_TERMS = 60000
EXACT_OPERATIONS = 1_000_000


# --- the parameter vector ---------------------------------------------------------------------


@dataclass(frozen=True)
class Layout:
    """Which entries theta has: 10 per body, then (all joints') armature, viscous, Coulomb."""

    ndof: int
    armature: bool
    friction: bool

    @property
    def size(self) -> int:
        return self.ndof * (10 + int(self.armature) + 2 * int(self.friction))

    @property
    def names(self) -> tuple[str, ...]:
        n = self.ndof
        out = [f"{p}{i + 1}" for i in range(n) for p in BODY_PARAMETERS]
        if self.armature:
            out += [f"Ia{i + 1}" for i in range(n)]
        if self.friction:
            out += [f"fv{i + 1}" for i in range(n)] + [f"fc{i + 1}" for i in range(n)]
        return tuple(out)

    def armature_index(self, i: int) -> int:
        return 10 * self.ndof + i

    def viscous_index(self, i: int) -> int:
        return 10 * self.ndof + (self.ndof if self.armature else 0) + i

    def coulomb_index(self, i: int) -> int:
        return self.viscous_index(i) + self.ndof


def layout(chain: Chain, armature: bool | None = None, friction: bool | None = None) -> Layout:
    """theta's layout for `chain`; `armature` / `friction` None: included when the chain has any
    (armature: a column per joint; friction: two per joint, viscous and Coulomb)."""
    return Layout(
        ndof=chain.ndof,
        armature=chain.has_armature if armature is None else bool(armature),
        friction=chain.has_friction if friction is None else bool(friction),
    )


def parameter_names(
    chain: Chain, armature: bool | None = None, friction: bool | None = None
) -> tuple[str, ...]:
    """theta's names: m1, mx1, my1, mz1, Ixx1, Ixy1, Iyy1, Ixz1, Iyz1, Izz1, m2, ..., Ia1, ...,
    fv1, ..., fc1, ..."""
    return layout(chain, armature, friction).names


def body_parameters(body: Body) -> list[sp.Expr]:
    """One body's 10 standard parameters, exact: (m, m c, I about the frame origin) in
    Pinocchio's order."""
    io = body.inertia_at_origin
    return [
        sp.sympify(body.total_mass),
        *(sp.expand(h) for h in body.first_moment),
        *(sp.expand(io[r, c]) for r, c in _TENSOR),
    ]


def standard_parameters_exact(
    chain: Chain, armature: bool | None = None, friction: bool | None = None
) -> list[sp.Expr]:
    """theta of the chain, exact (SymPy numbers; opaque sin/cos constants may remain)."""
    lay = layout(chain, armature, friction)
    out = [x for body in chain.bodies for x in body_parameters(body)]
    if lay.armature:
        out += [sp.sympify(j.armature) for j in chain.joints]
    if lay.friction:
        out += [sp.sympify(j.viscous) for j in chain.joints]
        out += [sp.sympify(j.coulomb) for j in chain.joints]
    return out


def standard_parameters(
    chain: Chain, armature: bool | None = None, friction: bool | None = None
) -> list[float]:
    """theta of the chain as doubles (`Chain.value`), in the order of `parameter_names`."""
    return [chain.value(x) for x in standard_parameters_exact(chain, armature, friction)]


# --- the chain with symbolic inertial constants -----------------------------------------------


def body_from_parameters(values) -> Body:
    """The body with standard parameters (m, m c, inertia about the origin), `body_parameters`'
    inverse: `Body` holds the COM and the centroidal tensor, theta_h / theta_m and
    theta_I - theta_m (|c|^2 1 - c c^T)."""
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = values
    c = sp.Matrix([hx, hy, hz]) / m
    about_origin = sp.Matrix([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    centroidal = about_origin - m * ((c.T * c)[0, 0] * sp.eye(3) - c * c.T)
    return Body(mass=m, com=tuple(c), inertia=centroidal)


def _parametric_chain(chain: Chain, lay: Layout, theta: list[sp.Symbol]) -> Chain:
    """`chain` with body i's mass theta_m, first moment theta_h and inertia about the origin
    theta_I (symbols), armature theta_Ia (or 0) and no friction; kinematics unchanged.

    `Body` holds the COM and the centroidal tensor, so they are theta_h / theta_m and
    theta_I - theta_m (|c|^2 1 - c c^T); `Body.first_moment` and `Body.inertia_at_origin`
    (expanded), which the recursions read, give back exactly the symbols (checked).
    """
    bodies = []
    for i in range(chain.ndof):
        body = body_from_parameters(theta[10 * i : 10 * i + 10])
        if body_parameters(body) != theta[10 * i : 10 * i + 10]:  # pragma: no cover - SymPy
            raise AssertionError("the symbolic body does not give back its parameters")
        bodies.append(body)
    joints = []
    for i, joint in enumerate(chain.joints):
        ia = theta[lay.armature_index(i)] if lay.armature else sp.Integer(0)
        joints.append(
            dataclasses.replace(joint, armature=ia, viscous=sp.Integer(0), coulomb=sp.Integer(0))
        )
    return dataclasses.replace(chain, joints=tuple(joints), bodies=tuple(bodies))


def _theta_symbols(lay: Layout) -> list[sp.Symbol]:
    # Dummy: never equal to a symbol of the chain's constants, whatever the spec calls things
    return [sp.Dummy(name) for name in lay.names]


def _check_numeric(chain: Chain) -> None:
    """The geometry must be numbers; the bodies and drives may hold run-time parameters (the
    regressor replaces them by theta; `Chain.value` gives their defaults)."""
    opaque = set(chain.constants.values)
    for joint, body in zip(chain.joints, chain.bodies, strict=True):
        geometry = [*joint.rotation, *joint.translation, *joint.axis]
        inertial = [x for p in body.parts for x in (p.mass, *p.com, *p.inertia)]
        inertial += [joint.armature, joint.viscous]
        inertial += [joint.coulomb, joint.coulomb_velocity]
        free = set().union(*(sp.sympify(e).free_symbols for e in geometry)) - opaque
        free |= set().union(*(sp.sympify(e).free_symbols for e in inertial)) - opaque - set(
            chain.runtime
        )
        if free:
            names = ", ".join(sorted(map(str, free)))
            raise ValueError(f"the chain keeps symbolic parameters ({names}): build it numeric")


# --- the regressor on CasADi SX ---------------------------------------------------------------


class _ParameterSXAlgebra(SXAlgebra):
    """The kernels' SX algebra with theta symbolic: a body constant that is a parameter symbol
    becomes its SX symbol; every other constant is a double, as in the kernels."""

    def __init__(self, chain: Chain, q: ca.SX, theta: dict[sp.Symbol, ca.SX]):
        super().__init__(chain, q)
        self.theta = theta

    def constant(self, expr):
        if expr in self.theta:
            return self.theta[expr]
        if expr.free_symbols & self.theta.keys():
            raise AssertionError(f"a parameter enters the recursion as {expr}, not as a symbol")
        return self.chain.value(expr)


def _sx(value) -> ca.SX:
    return ca.SX(value) if isinstance(value, int | float) else value


def regressor_function(
    chain: Chain,
    armature: bool | None = None,
    friction: bool | None = None,
    frames: recursive.Frames = recursive.Frames.BODY,
) -> ca.Function:
    """Y(q, dq, dq_r, ddq_r) as a CasADi Function `<name>_regressor` (inputs q, dq, dq_r,
    ddq_r, each n; output Y, n x p dense, p = `layout(...).size`) with
    M ddq_r + C(q, dq) dq_r + G [+ armature ddq_r + F(dq_r)] = Y theta.

    `frames`: the recursion in body or base coordinates (`recursive.passivity_rnea`); the
    same function either way."""
    _check_numeric(chain)
    lay = layout(chain, armature, friction)
    n, p = chain.ndof, lay.size
    symbols = _theta_symbols(lay)
    theta = ca.SX.sym("theta", p)
    q, dq, dq_r, ddq_r = (ca.SX.sym(name, n) for name in ("q", "dq", "dq_r", "ddq_r"))
    parametric = _parametric_chain(chain, lay, symbols)
    alg = _ParameterSXAlgebra(parametric, q, {s: theta[k] for k, s in enumerate(symbols)})
    column = {name: [x[i] for i in range(n)] for name, x in (("dq", dq), ("dq_r", dq_r))}
    tau = recursive.passivity_rnea(
        alg, column["dq"], column["dq_r"], [ddq_r[i] for i in range(n)], frames=frames
    )
    y = ca.jacobian(ca.vertcat(*[_sx(t) for t in tau]), theta)
    if lay.friction:
        for i, joint in enumerate(chain.joints):
            y[i, lay.viscous_index(i)] = dq_r[i]
            y[i, lay.coulomb_index(i)] = ca.tanh(dq_r[i] / chain.value(joint.coulomb_velocity))
    y = ca.densify(y)
    if ca.depends_on(y, theta):  # pragma: no cover - tau is linear in theta
        raise AssertionError("the regressor depends on the parameters")
    return ca.Function(
        f"{chain.name}_regressor",
        [q, dq, dq_r, ddq_r],
        [y],
        ["q", "dq", "dq_r", "ddq_r"],
        ["Y"],
        {"cse": True},
    )


def seeded_states(chain: Chain, count: int, seed: int) -> dict[str, np.ndarray]:
    """Random states (count, n): revolute q over a full turn, prismatic q over +-0.5 m, dq,
    dq_r uniform in [-2, 2], ddq_r in [-5, 5]."""
    rng = np.random.default_rng(seed)
    n = chain.ndof
    span = np.where(chain.revolute, np.pi, 0.5)
    return {
        "q": rng.uniform(-span, span, (count, n)),
        "dq": rng.uniform(-2.0, 2.0, (count, n)),
        "dq_r": rng.uniform(-2.0, 2.0, (count, n)),
        "ddq_r": rng.uniform(-5.0, 5.0, (count, n)),
    }


def evaluate(function: ca.Function, states: dict[str, np.ndarray]) -> np.ndarray:
    """Y at every state of `states` (arrays (count, n)), as an array (count, n, p)."""
    count = len(states["q"])
    n = function.size1_out(0)
    p = function.size2_out(0)
    mapped = function.map(count)
    out = mapped(*[np.asarray(states[k], dtype=float).T for k in ("q", "dq", "dq_r", "ddq_r")])
    # mapped output: n x (count p), the states' blocks side by side
    return np.asarray(out).reshape(n, count, p).transpose(1, 0, 2)


# --- the exact regressor ----------------------------------------------------------------------


@dataclass(frozen=True)
class ExactRegressor:
    """Y as a sparse rational matrix A over the reduced monomials: (Y theta)_i = sum over the
    rows (i, monomial) of monomial * (A theta)_row."""

    rows: dict[tuple[int, tuple], dict[int, Fraction]]  # (joint, monomial) -> column -> value
    size: int  # p
    # what a monomial's exponents are of: "s1", "c1" (sin, cos of a revolute q1), "q2"
    # (prismatic), "dq1", "dq_r1", "ddq_r1"; the friction rows have the monomials ("viscous",)
    # and ("coulomb",) instead (columns dq_r_i and tanh(dq_r_i / w_i))
    variables: tuple[str, ...]


def exact_regressor(
    chain: Chain,
    armature: bool | None = None,
    friction: bool | None = None,
    terms: int | None = EXACT_TERMS,
    operations: int | None = EXACT_OPERATIONS,
) -> ExactRegressor | None:
    """The exact coefficient matrix of Y, or None when it does not apply: the chain's
    kinematics are not all rational (an opaque angle, sqrt(3)), or the recursion outgrows
    `terms` (`trigpoly.term_budget`) or `operations` (`trigpoly.work_budget`)."""
    return _exact_regressor(chain, layout(chain, armature, friction), terms, operations)[0]


def _exact_regressor(
    chain: Chain, lay: Layout, terms: int | None, operations: int | None
) -> tuple[ExactRegressor | None, str | None]:
    """(the exact regressor, None) or (None, why not)."""
    _check_numeric(chain)
    n, p = chain.ndof, lay.size
    symbols = _theta_symbols(lay)
    parametric = _parametric_chain(chain, lay, symbols)
    tv = variables_of(chain)
    dq_r = [sp.Dummy(f"dq_r{i + 1}") for i in range(n)]
    ddq_r = [sp.Dummy(f"ddq_r{i + 1}") for i in range(n)]
    kinematics = list(chain.gravity)
    for joint in chain.joints:
        kinematics += [*joint.axis, *joint.rotation, *joint.translation]
    irrational = "the kinematics are not all rational numbers (an angle's sin/cos, sqrt(3))"
    if not all(sp.sympify(x).is_Rational for x in kinematics):
        return None, irrational
    tr = TrigRing(tv, [*kinematics, *symbols, *dq_r, *ddq_r])
    if tr.ring.domain != QQ:  # pragma: no cover - rational inputs
        return None, irrational
    alg = RingAlgebra(parametric, tr)
    try:
        with term_budget(terms), work_budget(operations):
            tau = recursive.passivity_rnea(
                alg,
                [tr.gen(v) for v in tv.dq],
                [tr.gen(v) for v in dq_r],
                [tr.gen(v) for v in ddq_r],
            )
            tau = [tr.reduce(tr.ring(t)) for t in tau]
    except SizeBudgetExceeded as exc:  # or its subclass WorkBudgetExceeded
        return None, f"the exact regressor outgrew its term budget ({exc})"
    index = {g: k for k, g in enumerate(tr.ring.symbols)}
    theta_at = {index[s]: k for k, s in enumerate(symbols)}
    variables = {index[s] for s in [*tv.dq, *dq_r, *ddq_r] if s in index}
    for i in range(n):
        for s in (tv.s(i), tv.c(i)) if tv.revolute[i] else (tv.q[i],):
            variables.add(index[s])
    rows: dict[tuple[int, tuple], dict[int, Fraction]] = {}
    names = {s: s.name for s in [*dq_r, *ddq_r]}  # the Dummies' names: dq_r1, ddq_r1, ...
    labels = tuple(names.get(g, str(g)) for g in tr.ring.symbols if index[g] not in theta_at)
    for i, t in enumerate(tau):
        for monom, coeff in t.iterterms():
            at = [g for g, e in enumerate(monom) if e]
            found = [g for g in at if g in theta_at]
            if len(found) != 1 or monom[found[0]] != 1:  # pragma: no cover - tau is linear
                raise AssertionError("the exact regressor is not linear in the parameters")
            if any(g not in variables and g not in theta_at for g in at):  # pragma: no cover
                return None, irrational  # a constant atom: not over the rationals
            key = (i, tuple(e for g, e in enumerate(monom) if g not in theta_at))
            value = Fraction(int(coeff.numerator), int(coeff.denominator))
            rows.setdefault(key, {})[theta_at[found[0]]] = value
    if lay.friction:  # the friction columns are their own monomials: dq_r_i, tanh(dq_r_i / w_i)
        for i in range(n):
            rows[(i, ("viscous",))] = {lay.viscous_index(i): Fraction(1)}
            rows[(i, ("coulomb",))] = {lay.coulomb_index(i): Fraction(1)}
    return ExactRegressor(rows=rows, size=p, variables=labels), None


def _exact_rref(reg: ExactRegressor) -> tuple[list[list[Fraction]], tuple[int, ...]]:
    """The nonzero rows of rref(A) and its pivot columns, exactly: rref(A) = rref(A^T A)
    (the same row space over the rationals), which is p x p however many monomials A has."""
    p = reg.size
    gram: dict[tuple[int, int], Fraction] = {}
    for row in reg.rows.values():
        items = sorted(row.items())
        for a, (j, x) in enumerate(items):
            for k, y in items[a:]:
                gram[j, k] = gram.get((j, k), 0) + x * y
    entries: dict[int, dict[int, object]] = {}
    for (j, k), value in gram.items():
        if value:
            entries.setdefault(j, {})[k] = QQ(value.numerator, value.denominator)
            entries.setdefault(k, {})[j] = QQ(value.numerator, value.denominator)
    matrix = DomainMatrix(entries, (p, p), QQ)
    reduced, pivots = matrix.rref()
    dense = reduced.to_Matrix()
    beta = [
        [Fraction(int(sp.numer(x)), int(sp.denom(x))) for x in dense.row(k)]
        for k in range(len(pivots))
    ]
    return beta, tuple(int(k) for k in pivots)


# --- base parameters --------------------------------------------------------------------------


def _number(x: Fraction | float) -> sp.Expr:
    return sp.Rational(x.numerator, x.denominator) if isinstance(x, Fraction) else sp.Float(x)


@dataclass(frozen=True)
class BaseParameters:
    """Y theta = Y[:, independent] (beta theta) at every state.

    `coefficients[k][j]`: beta's entry as an exact `Fraction` where known (every entry when
    `rational`), else a float; `beta` the same as floats. `exact`: the identity is proven
    (exact polynomials), not sampled. `numeric_rank` / `numeric_independent`: what the sampled
    QR found (equal to `rank` / `independent` whenever both ran). `margin`: the smallest
    distance of a kept unit column from the span of the earlier ones over the largest of a
    dropped one (sampled; large means a clear decision). `residual`: how well
    Y[:, independent] beta reproduces Y at fresh sampled states (relative, per column).
    """

    names: tuple[str, ...]  # the standard parameters, p
    independent: tuple[int, ...]  # their indices of the columns kept, r
    coefficients: tuple[tuple[Fraction | float, ...], ...]  # r x p
    exact: bool
    rational: bool
    numeric_rank: int
    numeric_independent: tuple[int, ...]
    margin: float
    residual: float  # max over columns of |W beta_k - W_k| / |W_k| at fresh sampled states
    note: str  # how beta was computed, and why not exactly when it was not

    @property
    def rank(self) -> int:
        return len(self.independent)

    @property
    def size(self) -> int:
        return len(self.names)

    @property
    def beta(self) -> np.ndarray:
        return np.array([[float(x) for x in row] for row in self.coefficients]).reshape(
            self.rank, self.size
        )

    @property
    def base_names(self) -> tuple[str, ...]:
        """Each base parameter named after its independent column, with R when others are
        regrouped into it (e.g. "Izz1R" for Izz1 + l1^2 m2 + ...; see `expressions`)."""
        return tuple(
            f"{self.names[k]}R" if self._regrouped(r) else self.names[k]
            for r, k in enumerate(self.independent)
        )

    def _regrouped(self, r: int) -> bool:
        return sum(1 for x in self.coefficients[r] if x != 0) > 1

    def expressions(self) -> list[sp.Expr]:
        """The base parameters in the standard parameters' names (SymPy; rationals exact)."""
        symbols = [sp.Symbol(name) for name in self.names]
        return [
            sp.Add(*(_number(x) * s for x, s in zip(row, symbols, strict=True) if x != 0))
            for row in self.coefficients
        ]

    def values(self, theta) -> np.ndarray:
        """theta_base = beta theta (theta: p numbers, or (..., p) arrays)."""
        return np.asarray(theta, dtype=float) @ self.beta.T

    def reduce(self, y: np.ndarray) -> np.ndarray:
        """Y_base: the independent columns of Y (..., n, p) -> (..., n, r)."""
        return np.asarray(y)[..., list(self.independent)]


def _greedy(w: np.ndarray) -> tuple[list[int], float]:
    """Columns of w independent of the columns before them (unit-scaled, QR without pivoting),
    and the margin of that decision."""
    norms = np.linalg.norm(w, axis=0)
    big = norms.max() if norms.size else 0.0
    nonzero = norms > ZERO_COLUMN * big
    scaled = np.where(nonzero, w / np.where(nonzero, norms, 1.0), 0.0)
    r = np.linalg.qr(scaled, mode="r")
    distance = np.abs(np.diag(r))
    kept = [k for k in range(w.shape[1]) if nonzero[k] and distance[k] > RANK_TOLERANCE]
    dropped = [distance[k] for k in range(w.shape[1]) if nonzero[k] and k not in kept]
    smallest = min((distance[k] for k in kept), default=1.0)
    largest = max(dropped, default=np.finfo(float).eps)
    return kept, float(smallest / max(largest, np.finfo(float).eps))


def _simplest_rational(x: float) -> Fraction | None:
    """The first continued-fraction convergent of x within `RATIONAL_TOLERANCE` (relative,
    absolute below 1) whose denominator is at most `MAX_DENOMINATOR`, else None."""
    if abs(x) <= ZERO_TOLERANCE:
        return Fraction(0)
    target = Fraction(x)
    bound = RATIONAL_TOLERANCE * max(1.0, abs(x))
    h0, h1, k0, k1 = 0, 1, 1, 0
    rest = target
    while k1 <= MAX_DENOMINATOR:
        a = math.floor(rest)
        h0, h1 = h1, a * h1 + h0
        k0, k1 = k1, a * k1 + k0
        if k1 > MAX_DENOMINATOR:
            return None
        candidate = Fraction(h1, k1)
        if abs(float(candidate - target)) <= bound:
            return candidate
        if rest == a:  # pragma: no cover - x itself, caught by the bound
            return candidate
        rest = 1 / (rest - a)
    return None


def _clean(floats: np.ndarray) -> list[Fraction | float]:
    """Each entry as its simple rational where it has one (0 for a rounding-level entry), else
    the float."""
    out: list[Fraction | float] = []
    for x in floats:
        fraction = _simplest_rational(float(x))
        out.append(float(x) if fraction is None else fraction)
    return out


def _stack(function: ca.Function, chain: Chain, count: int, seed: int) -> np.ndarray:
    y = evaluate(function, seeded_states(chain, count, seed))
    return y.reshape(-1, y.shape[-1])


def _residual(w: np.ndarray, independent, column: int, coefficients) -> float:
    """How far beta's column misses W's at sampled states, relative to that column (floor:
    1e-3 of all of W, for columns that are zero)."""
    values = np.array([float(x) for x in coefficients])
    miss = w[:, list(independent)] @ values - w[:, column] if len(values) else w[:, column]
    scale = max(np.linalg.norm(w[:, column]), 1e-3 * np.linalg.norm(w))
    return float(np.linalg.norm(miss) / scale)


def base_parameters(
    chain: Chain,
    seed: int = 0,
    armature: bool | None = None,
    friction: bool | None = None,
    exact: bool = True,
    samples: int | None = None,
    terms: int | None = EXACT_TERMS,
    operations: int | None = EXACT_OPERATIONS,
) -> BaseParameters:
    """The base parameters of `chain` (see the module doc): exact when `exact` and the chain
    allows it (within `terms` and `operations`; the PUMA 560 takes about 2 s, a 7-joint arm 9 s),
    else numerical with rational clean-up. `seed` seeds the sampled states (`samples` of them,
    default enough for 4 p rows; the checks use seed + 1)."""
    lay = layout(chain, armature, friction)
    p, n = lay.size, chain.ndof
    function = regressor_function(chain, lay.armature, lay.friction)
    count = samples or max(20, -(-4 * p // n))
    w = _stack(function, chain, count, seed)
    fresh = _stack(function, chain, count, seed + 1)
    numeric, margin = _greedy(w)
    reg, why = _exact_regressor(chain, lay, terms, operations) if exact else (None, "not asked")
    if reg is not None:
        note = "exact: rational row reduction of the exact regressor (an identity of polynomials)"
        rows, independent = _exact_rref(reg)
        coefficients = np.array(rows, dtype=object).reshape(len(independent), p)
        proven, rational = True, True
    else:
        note = f"sampled: QR of Y at {count} seeded states, then rational clean-up ({why})"
        independent, proven = tuple(numeric), False
        coefficients = np.zeros((len(numeric), p), dtype=object)
        for r, k in enumerate(numeric):
            coefficients[:, k] = [Fraction(int(a == r)) for a in range(len(numeric))]
        dependent = [k for k in range(p) if k not in numeric]
        if numeric and dependent:
            kept = w[:, numeric]
            scale = np.linalg.norm(kept, axis=0)
            solution = np.linalg.lstsq(kept / scale, w[:, dependent], rcond=None)[0]
            solution = solution / scale[:, None]
        rational = True
        for d, k in enumerate(dependent):
            floats = [float(x) for x in solution[:, d]] if numeric else []
            zeroed = [Fraction(0) if abs(x) <= ZERO_TOLERANCE else x for x in floats]
            # the cleanest of: simple rationals, rounding-level entries as 0, the floats as
            # solved, that reproduces the column at fresh states
            for candidate in (_clean(floats), zeroed, floats):
                if _residual(fresh, numeric, k, candidate) <= CHECK_TOLERANCE:
                    break
            coefficients[:, k] = candidate
            rational = rational and all(isinstance(x, Fraction) for x in candidate)
    residual = max(
        (_residual(fresh, independent, k, coefficients[:, k]) for k in range(p)), default=0.0
    )
    return BaseParameters(
        names=lay.names,
        independent=tuple(independent),
        coefficients=tuple(tuple(row) for row in coefficients),
        exact=proven,
        rational=rational,
        numeric_rank=len(numeric),
        numeric_independent=tuple(numeric),
        margin=margin,
        residual=residual,
        note=note,
    )


__all__ = [
    "BODY_PARAMETERS",
    "BaseParameters",
    "ExactRegressor",
    "Layout",
    "base_parameters",
    "body_parameters",
    "evaluate",
    "exact_regressor",
    "layout",
    "parameter_names",
    "regressor_function",
    "seeded_states",
    "standard_parameters",
    "standard_parameters_exact",
]
