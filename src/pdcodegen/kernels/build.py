"""The numeric kernels as CasADi Functions with CSE, built from the recursive algorithms.

Every generated function (C and Python) is one `casadi.Function` built here, once:

- M(q) by the composite-rigid-body algorithm, C(q, dq) column by column and G(q) by
  Christoffel-consistent Newton-Euler passes, forward dynamics by an LDL^T solve of the CRBA
  matrix against tau minus one RNEA pass (`model.recursive`, run on CasADi SX);
- each PD+ law as its feedback -Kp(e) e - Kv(.) de (SymPy, translated into SX) plus ONE
  Newton-Euler pass for M(q) ddq_d + C(q, dq) dq_d + G(q) with dq_d as the reference velocity:
  code that grows linearly with the number of joints, where the expanded closed form grows
  exponentially.

sin(q_i), cos(q_i) are one node each, so every kernel computes them once; the chain's exact
constants become the nearest double (integers stay exact, so structural zeros cost nothing).
Matrices leave as dense vectors in row-major order, which is what the C API promises, so no
back end ever reorders CasADi's column-major output. The proof stage checks every kernel
against the closed-form model (exactly where affordable, otherwise at many seeded states).

Forward dynamics solves M ddq = tau - C dq - G with an LDL^T factorisation written out in SX:
M is symmetric positive definite, LDL^T is backward stable without pivoting for such matrices, and
it costs n^3/6 multiplications where a symbolic inverse would not fit in any firmware.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import sympy as sp

from ..control.laws import ControlLaw, ControlLaws
from ..model import recursive
from ..model.algebras import SXAlgebra
from ..model.chain import Chain
from ..spec import TIME
from ..spec import names as reserved

_UNARY = {
    sp.sin: ca.sin,
    sp.cos: ca.cos,
    sp.tan: ca.tan,
    sp.exp: ca.exp,
    sp.tanh: ca.tanh,
    sp.atan: ca.atan,
    sp.Abs: ca.fabs,
}


@dataclass(frozen=True)
class Port:
    """One argument or result of a kernel: a dense vector of `size` numbers."""

    name: str
    size: int
    rows: int  # matrices: rows x cols, stored row-major; vectors: size x 1
    cols: int
    doc: str
    scalar: bool = False  # a plain number (time), not an array
    matrix: bool = False  # rows x cols, even when n = 1
    runtime: bool = False  # the run-time parameters: a struct in C, keyword arguments in Python
    size_macro: str | None = None  # C: the size's macro suffix when it is not n (NTHETA)


@dataclass(frozen=True)
class Step:
    """One call of a composed kernel: `kernel` on named arrays (ports or scratch buffers)."""

    kernel: Kernel
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]


@dataclass(frozen=True)
class Kernel:
    """One generated function: its CasADi Function and the names the back ends give it.

    `steps`, when given, say how the C API computes it from other kernels (sharing their code
    in flash: both PD+ laws call one feed-forward kernel, forward dynamics calls the mass
    matrix); `function` is always the whole computation in one graph, which the Python module
    prints and the proof stage checks, together with the composition.
    """

    name: str  # e.g. "mass_matrix"; C adds the robot prefix
    doc: str
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    function: ca.Function
    steps: tuple[Step, ...] = ()
    buffers: tuple[Port, ...] = ()  # scratch arrays between steps
    # how each part was computed: "body" or "world" (the recursions, in body or base
    # coordinates) or "closed" (the factored closed form); the proof checks the same
    algorithms: dict = dataclasses.field(default_factory=dict)


class SympyToSX:
    """Translate expressions in q, s_i, c_i, dq and the laws' symbols into CasADi SX."""

    def __init__(self, symbols: dict[sp.Symbol, ca.SX]):
        self.symbols = symbols
        self._memo: dict[sp.Expr, ca.SX] = {}

    def __call__(self, expr: sp.Expr) -> ca.SX:
        expr = sp.sympify(expr)
        if expr not in self._memo:
            self._memo[expr] = self._translate(expr)
        return self._memo[expr]

    def matrix(self, m: sp.Matrix) -> list[list[ca.SX]]:
        return [[self(m[i, j]) for j in range(m.cols)] for i in range(m.rows)]

    def _translate(self, expr: sp.Expr) -> ca.SX:
        if expr.is_number:
            # one rounding from the exact value, whatever mix of rationals, roots and pi it is
            return ca.SX(float(sp.N(expr, 40)))
        if expr.is_Symbol:
            if expr not in self.symbols:
                raise ValueError(f"symbol {expr} has no run-time input in the generated code")
            return self.symbols[expr]
        if expr.is_Add:
            number, terms = expr.as_coeff_Add()
            total = self(number) if number != 0 else None
            for term in sp.Add.make_args(terms):
                total = self(term) if total is None else total + self(term)
            return total
        if expr.is_Mul:
            numbers = [a for a in expr.args if a.is_number]
            factors = [a for a in expr.args if not a.is_number]
            product = self(factors[0])
            for f in factors[1:]:
                product = product * self(f)
            coefficient = sp.Mul(*numbers)
            if coefficient == 1:
                return product
            if coefficient == -1:
                return -product
            return self(coefficient) * product
        if expr.is_Pow:
            base, exponent = expr.args
            if exponent.is_Integer:
                return self(base) ** int(exponent)
            if exponent == sp.Rational(1, 2):
                return ca.sqrt(self(base))
            if exponent == sp.Rational(-1, 2):
                return 1 / ca.sqrt(self(base))
            raise ValueError(f"cannot generate code for the power {expr}")
        if expr.func in _UNARY:
            return _UNARY[expr.func](self(expr.args[0]))
        raise ValueError(f"cannot generate code for {expr.func.__name__} in {expr}")


def _dense(elements: list) -> ca.SX:
    return ca.densify(ca.vertcat(*[_sx(e) for e in elements]))


def _row_major(m: list[list[ca.SX]]) -> ca.SX:
    return _dense([e for row in m for e in row])


def _vector_port(name: str, n: int, doc: str) -> Port:
    return Port(name=name, size=n, rows=n, cols=1, doc=doc)


def _matrix_port(name: str, n: int, doc: str) -> Port:
    return Port(name=name, size=n * n, rows=n, cols=n, doc=doc, matrix=True)


SHAPE_PARAMETER_FLOOR = 1e-9  # alpha, beta below this (0, negative, NaN) are taken as it

_ARGUMENT_DOCS = {
    "q": "joint positions",
    "dq": "joint velocities",
    "q_d": "desired joint positions",
    "dq_d": "desired joint velocities",
    "ddq_d": "desired joint accelerations",
    "kp": "proportional gains (diagonal of K_p)",
    "kv": "derivative gains (diagonal of K_v)",
    "alpha": "shape parameters of the position gains, > 0 (below 1e-9, NaN included, 1e-9 is used)",
    "beta": "shape parameters of the velocity gains, > 0 (below 1e-9, NaN included, 1e-9 is used)",
    "tau": "joint torques",
}


def _function(name: str, inputs: list[tuple[Port, ca.SX]], outputs: list[tuple[Port, ca.SX]]):
    return ca.Function(
        name,
        [x for _, x in inputs],
        [y for _, y in outputs],
        [p.name for p, _ in inputs],
        [p.name for p, _ in outputs],
        {"cse": True},
    )


def plant_friction(model) -> list:
    """F_i(dq_i) of every joint as SymPy (0 for joints without friction): the kernels print
    this expression itself, as they print the laws' feedback."""
    return [j.friction(v) for j, v in zip(model.chain.joints, model.dq, strict=True)]


def _pivot_divide(a, pivot):
    """a / pivot, NaN when the pivot is a structural zero.

    CasADi folds x / 0 into the constant +inf whatever x is (also for x < 0 and x = 0), so a
    robot whose M is singular for every q (a massless link, coincident axes) would get
    accelerations of +inf, wrong in sign and where 0/0 is meant. The accelerations are undefined
    there: NaN, the IEEE value for that, which propagates through the back-substitution."""
    if (
        isinstance(pivot, int | float)
        and pivot == 0
        or isinstance(pivot, ca.SX)
        and pivot.is_zero()
    ):
        return ca.SX(float("nan"))
    return _sx(a) / pivot


def _sx(value) -> ca.SX:
    return ca.SX(value) if isinstance(value, int | float) else value


def build_kernels(laws: ControlLaws) -> tuple[Kernel, ...]:
    """The kernels of the C API and the Python module, in the order they are emitted."""
    model = laws.model
    n = model.ndof
    sym = laws.symbols
    x = {name: ca.SX.sym(name, n) for name in ("q", "dq", "tau", *sym.__dataclass_fields__)}
    t = ca.SX.sym("t")
    column = {name: [x[name][i] for i in range(n)] for name in x}
    runtime = model.chain.runtime
    p_sx = ca.SX.sym("p", len(runtime))
    # every public function of a robot with run-time parameters takes them first, as p
    params = [(runtime_port(laws), p_sx)] if runtime else []

    mapping: dict[sp.Symbol, ca.SX] = {TIME: t}
    for j, symbol in enumerate(runtime):
        mapping[symbol] = p_sx[j]
    if runtime:
        column["p"] = [p_sx[j] for j in range(len(runtime))]
    for i in range(n):
        mapping[model.q[i]] = x["q"][i]
        mapping[model.dq[i]] = x["dq"][i]
        for name in sym.__dataclass_fields__:
            mapping[getattr(sym, name)[i]] = x[name][i]
        # the shape parameters are proven for every positive value; a zero, negative or NaN one
        # (firmware passes them at run time) is taken as the floor, so 0/0 cannot happen
        for name in ("alpha", "beta"):
            mapping[getattr(sym, name)[i]] = ca.fmax(SHAPE_PARAMETER_FLOOR, x[name][i])
    to_sx = SympyToSX(mapping)
    alg = SXAlgebra(model.chain, x["q"], to_sx if runtime else None)

    def _kernel(name, doc, ins, outs, steps=(), buffers=()):
        return _make_kernel(name, doc, [*params, *ins], outs, steps, buffers, bool(params))

    def port(name: str) -> tuple[Port, ca.SX]:
        return _vector_port(name, n, _ARGUMENT_DOCS[name]), x[name]

    frames = cheapest_frames(model.chain, alg, column)
    recursions = {
        "mass_matrix": lambda: recursive.crba(alg, frames),
        "coriolis_matrix": lambda: recursive.coriolis_matrix(alg, column["dq"]),
        "gravity": lambda: recursive.gravity(alg, frames),
        "bias": lambda: recursive.passivity_rnea(
            alg, column["dq"], column["dq"], None, frames=frames
        ),
        "feedforward": lambda: recursive.passivity_rnea(
            alg, column["dq"], column["dq_d"], column["ddq_d"], frames=frames
        ),
    }
    computed, algorithms = _cheapest(laws, recursions, frames, mapping, column)
    mass, coriolis, gravity = (computed[k] for k in ("mass_matrix", "coriolis_matrix", "gravity"))
    bias, feedforward = computed["bias"], computed["feedforward"]
    # friction: its own formula, added to the Newton-Euler results (the plant's F(dq) in the
    # forward dynamics; F(dq_d) in the laws' feed-forward when the spec asks for it)
    chain = model.chain
    friction = [to_sx(sp.sympify(f)) for f in plant_friction(model)]
    if chain.has_friction:
        bias = [_sx(b) + f for b, f in zip(bias, friction, strict=True)]
        if laws.friction_feedforward:
            reference = [to_sx(f) for f in laws.reference_friction()]
            feedforward = [_sx(b) + f for b, f in zip(feedforward, reference, strict=True)]
    ff_doc = "M(q) ddq_d + C(q, dq) dq_d + G(q)" + (
        " + F(dq_d)" if chain.has_friction and laws.friction_feedforward else ""
    )
    b_doc = "C(q, dq) dq + G(q)" + (" + F(dq)" if chain.has_friction else "")
    m_port = _matrix_port("M", n, "M(q), row-major")
    m_sx = _row_major(mass)
    b_port = _vector_port("b", n, b_doc)
    ff_port = _vector_port("ff", n, ff_doc)
    tau_port = port("tau")
    ddq_port = _vector_port("ddq", n, "joint accelerations")
    m_in = ca.SX.sym("M", n * n)
    b_in, ff_in = ca.SX.sym("b", n), ca.SX.sym("ff", n)
    solved = recursive.ldl_solve(
        [[m_in[i * n + j] for j in range(n)] for i in range(n)],
        [x["tau"][i] - b_in[i] for i in range(n)],
    )
    ddq = recursive.ldl_solve(
        mass, [x["tau"][i] - _sx(bias[i]) for i in range(n)], divide=_pivot_divide
    )

    mass_kernel = _kernel(
        "mass_matrix",
        "Mass (inertia) matrix M(q) of eq. (1), row-major.",
        [port("q")],
        [(m_port, m_sx)],
    )
    bias_kernel = _kernel(
        "bias",
        f"{b_doc}: one Newton-Euler pass"
        + (", plus the friction" if chain.has_friction else "")
        + ".",
        [port("q"), port("dq")],
        [(b_port, _dense(bias))],
    )
    solve_kernel = _kernel(
        "solve",
        "ddq with M ddq = tau - b, by LDL^T (M symmetric positive definite).",
        [(m_port, m_in), tau_port, (b_port, b_in)],
        [(ddq_port, _dense(solved))],
    )
    feedforward_kernel = _kernel(
        "feedforward",
        f"{ff_doc}: one Newton-Euler pass, reference velocity dq_d.",
        [port("q"), port("dq"), port("dq_d"), port("ddq_d")],
        [(ff_port, _dense(feedforward))],
    )
    kernels = [
        mass_kernel,
        _kernel(
            "coriolis_matrix",
            "Coriolis and centrifugal matrix C(q, dq) of eq. (2)-(3), row-major.",
            [port("q"), port("dq")],
            [(_matrix_port("C", n, "C(q, dq), row-major"), _row_major(coriolis))],
        ),
        _kernel(
            "gravity",
            "Gravity vector G(q) of eq. (1).",
            [port("q")],
            [(_vector_port("G", n, "G(q)"), _dense(gravity))],
        ),
        _kernel(
            "forward_dynamics",
            "Joint accelerations ddq = M(q)^-1 (tau - C(q, dq) dq - G(q)"
            + (" - F(dq)" if chain.has_friction else "")
            + ")"
            + (", M with the joints' armature" if chain.has_armature else "")
            + ".",
            [port("q"), port("dq"), tau_port],
            [(ddq_port, _dense(ddq))],
            steps=(
                Step(mass_kernel, ("q",), ("M",)),
                Step(bias_kernel, ("q", "dq"), ("b",)),
                Step(solve_kernel, ("M", "tau", "b"), ("ddq",)),
            ),
            buffers=(m_port, b_port),
        ),
    ]
    if chain.has_friction:
        kernels.append(
            _kernel(
                "friction",
                "Joint friction F(dq): viscous dq + coulomb tanh(dq / coulomb_velocity), "
                "per joint.",
                [port("dq")],
                [(_vector_port("F", n, "F(dq)"), _dense(friction))],
            )
        )
    for law in laws.laws:
        feedback = [to_sx(e) for e in law.feedback]
        name, doc, ins, outs = _law_kernel(
            law,
            [feedback[i] + _sx(feedforward[i]) for i in range(n)],
            port,
            n,
            friction=chain.has_friction and laws.friction_feedforward,
        )
        inputs = [(p, sx) for p, sx in ins if p.name not in ("ddq_d",)] + [(ff_port, ff_in)]
        tail = _kernel(
            f"{name}_feedback",
            f"The {law.name} law's feedback, added to the feed-forward ff.",
            inputs,
            [(outs[0][0], _dense([feedback[i] + ff_in[i] for i in range(n)]))],
        )
        kernels.append(
            _kernel(
                name,
                doc,
                ins,
                outs,
                steps=(
                    Step(feedforward_kernel, ("q", "dq", "dq_d", "ddq_d"), ("ff",)),
                    Step(tail, tuple(p.name for p, _ in inputs), ("tau",)),
                ),
                buffers=(ff_port,),
            )
        )
    if laws.spec.regressor:  # implied by the adaptive law
        kernels += _regressor_kernels(laws, x, to_sx, _kernel, port)
    if laws.trajectory is not None:
        traj = laws.trajectory
        kernels.append(
            _kernel(
                "desired_trajectory",
                "The spec's desired motion q_d(t) and its first two derivatives.",
                [(Port("t", 1, 1, 1, "time in seconds", scalar=True), t)],
                [
                    (_vector_port(name, n, _ARGUMENT_DOCS[name]), _dense([to_sx(e) for e in m]))
                    for name, m in (("q_d", traj.q_d), ("dq_d", traj.dq_d), ("ddq_d", traj.ddq_d))
                ],
            )
        )
    return tuple(dataclasses.replace(k, algorithms=algorithms) for k in kernels)


def _cheapest(laws: ControlLaws, recursions: dict, frames: str, mapping: dict, column: dict):
    """Each part (M, C, G, C dq + G, the feed-forward) from the recursions or, where the closed
    form fits its budget, from the factored closed form (`factored`), whichever is printed with
    fewer operations. Deterministic: counts, not times."""
    computed = {name: build() for name, build in recursions.items()}
    algorithms = dict.fromkeys(recursions, frames)
    model = laws.model
    # the factoring divides by common factors, which with run-time parameters are symbols:
    # such a robot's kernels are the recursions (polynomial in the parameters) only
    if not model.has_closed_form() or model.chain.runtime:
        return computed, algorithms
    from .factored import FactoredKernels, factored_model

    dyn = model.closed_form()
    trig = dict(mapping)
    for i, s, c in dyn.variables.trig_pairs:
        trig[s], trig[c] = ca.sin(mapping[model.q[i]]), ca.cos(mapping[model.q[i]])
    for symbol, value in model.chain.constants.values.items():
        trig[symbol] = ca.SX(float(value))
    closed = FactoredKernels(factored_model(dyn), SympyToSX(trig))
    candidates = {
        "mass_matrix": lambda: closed.mass_matrix(),
        "coriolis_matrix": lambda: closed.coriolis_matrix(column["dq"]),
        "gravity": lambda: closed.gravity(),
        "bias": lambda: closed.feedforward(column["dq"], column["dq"], None),
        "feedforward": lambda: closed.feedforward(column["dq"], column["dq_d"], column["ddq_d"]),
    }
    inputs = [ca.vertcat(*column[k]) for k in ("q", "dq", "dq_d", "ddq_d", "p") if k in column]

    def cost(values) -> int:
        flat = [e for row in values for e in row] if isinstance(values[0], list) else values
        return ca.Function("cost", inputs, [_dense(flat)], {"cse": True}).n_instructions()

    for name, build in candidates.items():
        other = build()
        if cost(other) < cost(computed[name]):
            computed[name], algorithms[name] = other, "closed"
    return computed, algorithms


def cheapest_frames(chain: Chain, alg: SXAlgebra, column: dict) -> str:
    """Body or base coordinates for the recursions: whichever gives the feed-forward pass and
    the CRBA fewer operations for this chain (base coordinates can only win when the axes are
    parallel, every frame then costing one cos/sin pair). Deterministic: a count, not a time."""
    if not recursive.parallel_axes(chain):
        return "body"

    def cost(frames: str) -> int:
        out = recursive.passivity_rnea(
            alg, column["dq"], column["dq_d"], column["ddq_d"], frames=frames
        ) + [e for row in recursive.crba(alg, frames) for e in row]
        inputs = [ca.vertcat(*column[k]) for k in ("q", "dq", "dq_d", "ddq_d", "p") if k in column]
        return ca.Function("cost", inputs, [_dense(out)], {"cse": True}).n_instructions()

    return "world" if cost("world") < cost("body") else "body"


def _regressor_kernels(laws: ControlLaws, x: dict, to_sx, kernel, port) -> list:
    """regressor(q, dq, dq_r, ddq_r) -> Y, parameters() -> theta and, when the spec asks for
    the adaptive law, pdplus_adaptive(...) -> tau, dtheta_hat."""
    from ..model import regressor as reg

    chain = laws.model.chain
    n = chain.ndof
    lay = reg.layout(chain)
    size = lay.size
    function = reg.regressor_function(chain)
    theta_doc = "standard inertial parameters theta (order: see the header)"
    theta_port = Port("theta", size, size, 1, theta_doc, size_macro="NTHETA")
    y_port = Port("Y", n * size, n, size, "regressor Y, n x NTHETA, row-major", matrix=True,
                  size_macro="NTHETA")  # fmt: skip
    dq_r, ddq_r = ca.SX.sym("dq_r", n), ca.SX.sym("ddq_r", n)
    y = function(x["q"], x["dq"], dq_r, ddq_r)
    out = [
        kernel(
            "regressor",
            "Regressor Y(q, dq, dq_r, ddq_r) with M(q) ddq_r + C(q, dq) dq_r + G(q)"
            + (" + F(dq_r)" if chain.has_friction else "")
            + " = Y theta (C Christoffel-consistent; dq_r = dq: the inverse dynamics).",
            [port("q"), port("dq"),
             (_vector_port("dq_r", n, "reference velocities"), dq_r),
             (_vector_port("ddq_r", n, "reference accelerations"), ddq_r)],
            [(y_port, ca.vec(y.T))],
        ),
        kernel(
            "parameters",
            "The standard inertial parameters theta of the spec's robot"
            + (" at the given run-time parameters" if chain.runtime else "")
            + ": 10 per body (m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz about "
            "the joint frame's origin)"
            + (", then armature and friction per joint" if size > 10 * n else "")
            + ".",
            [],
            [(theta_port, _dense([to_sx(sp.sympify(v)) for v in
                                  reg.standard_parameters_exact(chain)]))],  # fmt: skip
        ),
    ]  # fmt: skip
    if laws.adaptive is None:
        return out
    lam, kd = ca.SX.sym("lam", n), ca.SX.sym("kd", n)
    gamma = ca.SX.sym("gamma")
    theta_hat = ca.SX.sym("theta_hat", size)
    e, de = x["q"] - x["q_d"], x["dq"] - x["dq_d"]
    s = de + lam * e
    y_a = function(x["q"], x["dq"], x["dq_d"] - lam * e, x["ddq_d"] - lam * de)
    tau = ca.mtimes(y_a, theta_hat) - kd * s
    rate = -gamma * ca.mtimes(y_a.T, s)
    out.append(
        kernel(
            "pdplus_adaptive",
            "Adaptive PD+ (Slotine-Li): dq_r = dq_d - Lambda e, s = de + Lambda e, "
            "tau = Y(q, dq, dq_r, ddq_r) theta_hat - K_D s, dtheta_hat = -gamma Y^T s; the "
            "caller integrates theta_hat. lam, kd, gamma > 0.",
            [port("q"), port("dq"), port("q_d"), port("dq_d"), port("ddq_d"),
             (Port("theta_hat", size, size, 1, "the estimate of theta (the caller's state)",
                   size_macro="NTHETA"), theta_hat),
             (_vector_port("lam", n, "diagonal of Lambda, > 0: dq_r = dq_d - Lambda e"), lam),
             (_vector_port("kd", n, "K_D, > 0"), kd),
             (Port("gamma", 1, 1, 1, "adaptation gain, > 0 (Gamma = gamma I)", scalar=True),
              gamma)],
            [(_vector_port("tau", n, "joint torques"), _dense([tau[i] for i in range(n)])),
             (Port("dtheta_hat", size, size, 1, "the estimate's rate", size_macro="NTHETA"),
              _dense([rate[k] for k in range(size)]))],
        )
    )  # fmt: skip
    return out


def runtime_port(laws: ControlLaws) -> Port:
    """The run-time parameters' port: p, one entry per parameter in the spec's order."""
    names = ", ".join(s.name for s in laws.model.chain.runtime)
    k = len(laws.model.chain.runtime)
    return Port("p", k, k, 1, f"run-time parameters ({names})", runtime=True)


def _make_kernel(name, doc, ins, outs, steps=(), buffers=(), params=False) -> Kernel:
    # the spec's names are checked against this table: a name it lacks could clash unseen
    unlisted = sorted({p.name for p, _ in (*ins, *outs)} - reserved.GENERATED_ARGUMENTS)
    if unlisted:
        raise AssertionError(f"{name}: arguments missing from spec.names: {unlisted}")
    if params:  # each call of a composed kernel passes the parameters on
        steps = [Step(s.kernel, ("p", *s.inputs), s.outputs) for s in steps]
    return Kernel(
        name=name,
        doc=doc,
        inputs=tuple(p for p, _ in ins),
        outputs=tuple(p for p, _ in outs),
        function=_function(name, ins, outs),
        steps=tuple(steps),
        buffers=tuple(buffers),
    )


def _law_kernel(law: ControlLaw, torque: list[ca.SX], port, n: int, friction: bool = False):
    ff = "M ddq_d + C dq_d + G" + (" + F(dq_d)" if friction else "")
    if law.name == "linear":
        doc = (
            f"Linear PD+ law, eq. (5), (27): tau = -Kp e - Kv de + {ff}, "
            "e = q - q_d, de = dq - dq_d."
        )
    else:
        shapes = {law.kp_shape.description, law.kv_shape.description}
        doc = (
            f"Nonlinear PD+ law, eq. (6), (28)-(29): tau = -Kp(e) e - Kv({law.kv_argument}) de "
            f"+ {ff}, gains {'; '.join(sorted(shapes))}."
        )
    return (
        f"pdplus_{law.name}",
        doc,
        [port(a) for a in law.arguments],
        [(_vector_port("tau", n, "joint torques"), _dense(torque))],
    )
