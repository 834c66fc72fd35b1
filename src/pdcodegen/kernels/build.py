"""The numeric kernels as CasADi Functions with CSE, built from the catalogue's parts.

Every generated function (C and Python) is one `casadi.Function` built here, once:

- M(q) by the composite-rigid-body algorithm, C(q, dq) column by column and G(q) by
  Christoffel-consistent Newton-Euler passes, forward dynamics by an LDL^T solve of the CRBA
  matrix against tau minus one RNEA pass (`model.recursive`, run on CasADi SX), or, where it is
  cheaper, the factored closed form (`model.factored`): `catalogue.PARTS`;
- each control law as its feedback (SymPy, translated into SX) plus ONE Newton-Euler pass for
  its inverse-dynamics term M(q) a + C(q, dq) w + G(q) (`control.law.InverseDynamicsTerm`):
  code that grows linearly with the number of joints, where the expanded closed form grows
  exponentially. A law whose term is a kernel of its own (PD+: the feed-forward; PD + gravity:
  G) calls that kernel in C, so the laws share its code in flash.

sin(q_i), cos(q_i) are one node each, so every kernel computes them once; the chain's exact
constants become the nearest double (integers stay exact, so structural zeros cost nothing).
Matrices leave as dense vectors in row-major order, which is what the C API promises, so no
back end ever reorders CasADi's column-major output. The proof stage checks every kernel's
claim (`ports.KernelClaim`) against the closed-form model (exactly where affordable, otherwise
at many seeded states).

Forward dynamics solves M ddq = tau - C dq - G with an LDL^T factorisation written out in SX:
M is symmetric positive definite, LDL^T is backward stable without pivoting for such matrices, and
it costs n^3/6 multiplications where a symbolic inverse would not fit in any firmware.
"""

from __future__ import annotations

import casadi as ca
import sympy as sp

from ..control.law import ControlLaw, InverseDynamicsTerm
from ..control.laws import ControlLaws
from ..identifiers import GENERATED_ARGUMENTS
from ..model import recursive
from ..model.algebras import SXAlgebra
from ..model.chain import Chain
from ..model.recursive import Frames
from ..spec import TIME
from . import catalogue, kinematics
from .ports import (
    ARGUMENT_DOCS,
    Algorithm,
    Kernel,
    KernelSet,
    Port,
    Step,
    matrix_port,
    vector_port,
)
from .sx import SympyToSX, dense, function, pivot_divide, row_major, sx

SHAPE_PARAMETER_FLOOR = 1e-9  # alpha, beta below this (0, negative, NaN) are taken as it


class _Builder:
    """The SX inputs of one robot's kernels and the factory of its kernels."""

    def __init__(self, laws: ControlLaws):
        model = laws.model
        self.laws, self.n = laws, model.ndof
        n = self.n
        sym = laws.symbols
        x = {name: ca.SX.sym(name, n) for name in ("q", "dq", "tau", *sym.names)}
        self.t = ca.SX.sym("t")
        column = {name: [x[name][i] for i in range(n)] for name in x}
        runtime = model.chain.runtime
        p_sx = ca.SX.sym("p", len(runtime))
        # every public function of a robot with run-time parameters takes them first, as p
        self.params = [(runtime_port(laws), p_sx)] if runtime else []
        mapping: dict[sp.Symbol, ca.SX] = {TIME: self.t}
        for j, symbol in enumerate(runtime):
            mapping[symbol] = p_sx[j]
        if runtime:
            column["p"] = [p_sx[j] for j in range(len(runtime))]
        for i in range(n):
            mapping[model.q[i]] = x["q"][i]
            mapping[model.dq[i]] = x["dq"][i]
            for name in sym.names:
                mapping[getattr(sym, name)[i]] = x[name][i]
            # the shape parameters are proven for every positive value; a zero, negative or NaN
            # one (firmware passes them at run time) is taken as the floor, so 0/0 cannot happen
            for name in ("alpha", "beta"):
                mapping[getattr(sym, name)[i]] = ca.fmax(SHAPE_PARAMETER_FLOOR, x[name][i])
        self.x, self.column, self.mapping = x, column, mapping
        self.to_sx = SympyToSX(mapping)
        self.alg = SXAlgebra(model.chain, x["q"], self.to_sx if runtime else None)

    def kernel(self, name, doc, ins, outs, steps=(), buffers=(), claim=None) -> Kernel:
        return _make_kernel(
            name, doc, [*self.params, *ins], outs, steps, buffers, bool(self.params), claim
        )

    def port(self, name: str) -> tuple[Port, ca.SX]:
        return vector_port(name, self.n, ARGUMENT_DOCS[name]), self.x[name]

    def symbols_of(self, argument: str) -> set:
        """The SymPy symbols of one per-joint argument (q, dq, q_d, kp, ...)."""
        model, sym = self.laws.model, self.laws.symbols
        if argument in ("q", "dq"):
            return set(getattr(model, argument))
        return set(getattr(sym, argument))

    def vector(self, exprs) -> list:
        """A SymPy vector (None: zeros) as SX entries."""
        if exprs is None:
            return [ca.SX(0)] * self.n
        return [self.to_sx(sp.sympify(e)) for e in exprs]


def build_kernels(laws: ControlLaws) -> KernelSet:
    """The kernels of the C API and the Python module, in the order they are emitted."""
    b = _Builder(laws)
    model, n, x, column = laws.model, b.n, b.x, b.column
    chain = model.chain
    frames = cheapest_frames(chain, b.alg, column)
    rates = {"dq": column["dq"], "dq_d": column["dq_d"], "ddq_d": column["ddq_d"]}
    parts = {p.name: p for p in catalogue.PARTS}
    computed = {name: p.recursion(b.alg, frames.frames, rates) for name, p in parts.items()}
    algorithms = dict.fromkeys(parts, frames)
    closed = _closed_form(laws, b.mapping)
    if closed is not None:
        _cheapest(computed, algorithms, parts, closed, rates, column)

    def part(name: str, v: dict) -> list:
        """A part at other rates (a law's), computed the way the kernels compute it."""
        if algorithms[name] is Algorithm.CLOSED:
            return parts[name].closed(closed, v)
        return parts[name].recursion(b.alg, algorithms[name].frames, v)

    mass, coriolis, gravity = (computed[k] for k in ("mass_matrix", "coriolis_matrix", "gravity"))
    bias, feedforward = computed["bias"], computed["feedforward"]
    # friction: its own formula, added to the Newton-Euler results (the plant's F(dq) in the
    # forward dynamics; a law's F at its reference velocity when the spec asks for it)
    # the plant's F(dq), printed from the friction model's expression itself (as the feedback)
    friction = [b.to_sx(sp.sympify(f)) for f in laws.friction_at(sp.Matrix(model.dq))]
    if chain.has_friction:
        bias = [sx(v) + f for v, f in zip(bias, friction, strict=True)]
        if laws.friction_feedforward:
            reference = [b.to_sx(f) for f in laws.reference_friction()]
            feedforward = [sx(v) + f for v, f in zip(feedforward, reference, strict=True)]
    claims = catalogue.model_claims(chain.has_friction)
    ff_doc = "M(q) ddq_d + C(q, dq) dq_d + G(q)" + (
        " + F(dq_d)" if chain.has_friction and laws.friction_feedforward else ""
    )
    b_doc = "C(q, dq) dq + G(q)" + (" + F(dq)" if chain.has_friction else "")
    m_port = matrix_port("M", n, "M(q), row-major")
    b_port = vector_port("b", n, b_doc)
    ff_port = vector_port("ff", n, ff_doc)
    tau_port = b.port("tau")
    ddq_port = vector_port("ddq", n, "joint accelerations")
    m_in = ca.SX.sym("M", n * n)
    b_in = ca.SX.sym("b", n)
    solved = recursive.ldl_solve(
        [[m_in[i * n + j] for j in range(n)] for i in range(n)],
        [x["tau"][i] - b_in[i] for i in range(n)],
    )
    ddq = recursive.ldl_solve(
        mass, [x["tau"][i] - sx(bias[i]) for i in range(n)], divide=pivot_divide
    )
    port = b.port
    mass_kernel = b.kernel(
        "mass_matrix",
        "Mass (inertia) matrix M(q) of eq. (1), row-major.",
        [port("q")],
        [(m_port, row_major(mass))],
        claim=claims["mass_matrix"],
    )
    bias_kernel = b.kernel(
        "bias",
        f"{b_doc}: one Newton-Euler pass"
        + (", plus the friction" if chain.has_friction else "")
        + ".",
        [port("q"), port("dq")],
        [(b_port, dense(bias))],
    )
    solve_kernel = b.kernel(
        "solve",
        "ddq with M ddq = tau - b, by LDL^T (M symmetric positive definite).",
        [(m_port, m_in), tau_port, (b_port, b_in)],
        [(ddq_port, dense(solved))],
    )
    feedforward_kernel = b.kernel(
        "feedforward",
        f"{ff_doc}: one Newton-Euler pass, reference velocity dq_d.",
        [port("q"), port("dq"), port("dq_d"), port("ddq_d")],
        [(ff_port, dense(feedforward))],
    )
    gravity_kernel = b.kernel(
        "gravity",
        "Gravity vector G(q) of eq. (1).",
        [port("q")],
        [(vector_port("G", n, "G(q)"), dense(gravity))],
        claim=claims["gravity"],
    )
    kernels = [
        mass_kernel,
        b.kernel(
            "coriolis_matrix",
            "Coriolis and centrifugal matrix C(q, dq) of eq. (2)-(3), row-major.",
            [port("q"), port("dq")],
            [(matrix_port("C", n, "C(q, dq), row-major"), row_major(coriolis))],
            claim=claims["coriolis_matrix"],
        ),
        gravity_kernel,
        b.kernel(
            "forward_dynamics",
            "Joint accelerations ddq = M(q)^-1 (tau - C(q, dq) dq - G(q)"
            + (" - F(dq)" if chain.has_friction else "")
            + ")"
            + (", M with the joints' armature" if chain.has_armature else "")
            + ".",
            [port("q"), port("dq"), tau_port],
            [(ddq_port, dense(ddq))],
            steps=(
                Step(mass_kernel, ("q",), ("M",)),
                Step(bias_kernel, ("q", "dq"), ("b",)),
                Step(solve_kernel, ("M", "tau", "b"), ("ddq",)),
            ),
            buffers=(m_port, b_port),
            claim=claims["forward_dynamics"],
        ),
    ]
    if chain.has_friction:
        kernels.append(
            b.kernel(
                "friction",
                "Joint friction F(dq): viscous dq + coulomb tanh(dq / coulomb_velocity), "
                "per joint.",
                [port("dq")],
                [(vector_port("F", n, "F(dq)"), dense(friction))],
                claim=claims["friction"],
            )
        )
    kernels += _kinematics_kernels(b, part, feedforward_kernel, friction, claims)
    # the laws' shared terms: a law whose inverse-dynamics term is exactly one of these calls
    # that kernel in C and adds its feedback in a tail kernel
    shared = {
        _term_key(laws, _pdplus_term(laws)): (feedforward_kernel, ("q", "dq", "dq_d", "ddq_d"),
                                              feedforward),
        _term_key(laws, None): (gravity_kernel, ("q",), gravity),
    }  # fmt: skip
    for law in laws.laws:
        kernels.append(_law_kernel(b, law, shared, part, ff_port))
    if laws.spec.regressor:  # implied by the adaptive law
        kernels += _regressor_kernels(laws, x, b.to_sx, b.kernel, port)
    if laws.trajectory is not None:
        traj = laws.trajectory
        kernels.append(
            b.kernel(
                "desired_trajectory",
                "The spec's desired motion q_d(t) and its first two derivatives.",
                [(Port("t", 1, 1, 1, "time in seconds", scalar=True), b.t)],
                [
                    (vector_port(name, n, ARGUMENT_DOCS[name]), dense(b.vector(m)))
                    for name, m in (("q_d", traj.q_d), ("dq_d", traj.dq_d), ("ddq_d", traj.ddq_d))
                ],
            )
        )
    return KernelSet(tuple(kernels), algorithms)


def _kinematics_kernels(b: _Builder, part, feedforward_kernel: Kernel, friction, claims) -> list:
    """forward_kinematics(q) -> T, jacobian(q) -> J (`kinematics`: the tip frame, base
    coordinates) and inverse_dynamics(q, dq, ddq) -> tau = M ddq + C dq + G (+ F(dq)): the
    feed-forward pass at dq_d = dq, ddq_d = ddq, which in C calls the feed-forward kernel where
    that computes the same sum (no friction, or friction fed forward)."""
    laws, n = b.laws, b.n
    chain = laws.model.chain
    rotation, origin, columns = kinematics.tip_pose(b.alg)
    t_port = Port("T", 16, 4, 4, "the tip frame's pose in the base frame, 4 x 4 homogeneous "
                  "[R p; 0 0 0 1], row-major", matrix=True, fixed_rows=4, fixed_cols=4)
    j_port = Port("J", 6 * n, 6, n, "geometric Jacobian, 6 x n, row-major: rows 0-2 the tip "
                  "origin's linear velocity, rows 3-5 the angular velocity, base frame",
                  matrix=True, fixed_rows=6)  # fmt: skip
    ddq = ca.SX.sym("ddq", n)
    ddq_port = vector_port("ddq", n, "joint accelerations")
    column = b.column["dq"]
    tau = part("feedforward", {"dq": column, "dq_d": column, "ddq_d": [ddq[i] for i in range(n)]})
    if chain.has_friction:
        tau = [sx(v) + f for v, f in zip(tau, friction, strict=True)]
    shared = not chain.has_friction or laws.friction_feedforward
    tau_port = b.port("tau")
    return [
        b.kernel(
            "forward_kinematics",
            "Forward kinematics: the tip frame's pose T in the base frame.",
            [b.port("q")],
            [(t_port, dense(kinematics.homogeneous(rotation, origin)))],
            claim=claims["forward_kinematics"],
        ),
        b.kernel(
            "jacobian",
            "Geometric Jacobian J(q) of the tip frame in the base frame: (v; w) = J dq, v the "
            "velocity of the tip frame's origin, w its angular velocity.",
            [b.port("q")],
            [(j_port, dense(kinematics.jacobian_rows(columns)))],
            claim=claims["jacobian"],
        ),
        b.kernel(
            "inverse_dynamics",
            "Inverse dynamics tau = M(q) ddq + C(q, dq) dq + G(q)"
            + (" + F(dq)" if chain.has_friction else "")
            + ": one Newton-Euler pass.",
            [b.port("q"), b.port("dq"), (ddq_port, ddq)],
            [(tau_port[0], dense(tau))],
            steps=(Step(feedforward_kernel, ("q", "dq", "dq", "ddq"), ("tau",)),) if shared
            else (),
            claim=claims["inverse_dynamics"],
        ),
    ]


def _pdplus_term(laws: ControlLaws):
    """The feed-forward kernel's term: M ddq_d + C(q, dq) dq_d + G (+ F(dq_d))."""
    sym = laws.symbols
    dq_d = sp.Matrix(sym.dq_d)
    return InverseDynamicsTerm(
        acceleration=sp.Matrix(sym.ddq_d),
        rate=dq_d,
        friction_at=dq_d if laws.friction_feedforward else None,
    )


def _term_key(laws: ControlLaws, term) -> tuple:
    """What makes two inverse-dynamics terms the same computation (None: G(q) alone)."""
    if term is None:
        return (None, None, None)

    def key(m):
        return None if m is None else tuple(m)

    friction = term.friction_at if laws.model.chain.has_friction else None
    return (key(term.acceleration), key(term.rate), key(friction))


def _law_kernel(b: _Builder, law: ControlLaw, shared: dict, part, ff_port: Port) -> Kernel:
    """tau = feedback + the law's inverse-dynamics term; composed in C where the term is a
    kernel of its own."""
    laws, n = b.laws, b.n
    term = law.model_term
    feedback = b.vector(law.feedback)
    ins = [b.port(a) for a in law.arguments]
    tau_port = vector_port("tau", n, "joint torques")
    claim = catalogue.law_claim(law, laws.model.chain.has_friction)
    key = _term_key(laws, term)
    if key in shared:
        kernel, step_inputs, values = shared[key]
    else:
        rates = {"dq": b.column["dq"], "dq_d": b.vector(term.rate),
                 "ddq_d": b.vector(term.acceleration)}  # fmt: skip
        values = part(catalogue.model_term_part(term), rates)
        if term.friction_at is not None and laws.model.chain.has_friction:
            f = b.vector(laws.friction_at(term.friction_at))
            values = [sx(v) + fi for v, fi in zip(values, f, strict=True)]
        kernel = None
    torque = [feedback[i] + sx(values[i]) for i in range(n)]
    if kernel is None:
        return b.kernel(law.function, law.texts.doc, ins, [(tau_port, dense(torque))],
                        claim=claim)  # fmt: skip
    # the tail reads every argument but those only the shared kernel reads (ddq_d of PD+)
    read = law.feedback.free_symbols
    tail_inputs = [
        (p, v) for p, v in ins
        if p.name in ("q", "dq") or p.name not in step_inputs or read & b.symbols_of(p.name)
    ] + [(ff_port, ca.SX.sym("ff", n))]  # fmt: skip
    ff_in = tail_inputs[-1][1]
    tail = b.kernel(
        f"{law.function}_feedback",
        f"The {law.name} law's feedback, added to the feed-forward ff.",
        tail_inputs,
        [(tau_port, dense([feedback[i] + ff_in[i] for i in range(n)]))],
    )
    return b.kernel(
        law.function,
        law.texts.doc,
        ins,
        [(tau_port, dense(torque))],
        steps=(
            Step(kernel, step_inputs, ("ff",)),
            Step(tail, tuple(p.name for p, _ in tail_inputs), ("tau",)),
        ),
        buffers=(ff_port,),
        claim=claim,
    )


def _closed_form(laws: ControlLaws, mapping: dict):
    """The factored closed form on SX, or None where it is not a candidate."""
    model = laws.model
    # the factoring divides by common factors, which with run-time parameters are symbols:
    # such a robot's kernels are the recursions (polynomial in the parameters) only
    if not model.has_closed_form() or model.chain.runtime:
        return None
    from ..model.factored import FactoredKernels, factored_model

    dyn = model.closed_form()
    trig = dict(mapping)
    for i, s, c in dyn.variables.trig_pairs:
        trig[s], trig[c] = ca.sin(mapping[model.q[i]]), ca.cos(mapping[model.q[i]])
    for symbol, value in model.chain.constants.values.items():
        trig[symbol] = ca.SX(float(value))
    return FactoredKernels(factored_model(dyn), SympyToSX(trig))


def _cost(values, column: dict) -> int:
    flat = [e for row in values for e in row] if isinstance(values[0], list) else values
    inputs = [ca.vertcat(*column[k]) for k in ("q", "dq", "dq_d", "ddq_d", "p") if k in column]
    return ca.Function("cost", inputs, [dense(flat)], {"cse": True}).n_instructions()


def _cheapest(computed: dict, algorithms: dict, parts: dict, closed, rates: dict, column: dict):
    """Each part from the recursions or, where the closed form fits its budget, from the
    factored closed form, whichever is printed with fewer operations. Deterministic: counts,
    not times."""
    for name, p in parts.items():
        other = p.closed(closed, rates)
        if _cost(other, column) < _cost(computed[name], column):
            computed[name], algorithms[name] = other, Algorithm.CLOSED


def cheapest_frames(chain: Chain, alg: SXAlgebra, column: dict) -> Algorithm:
    """Body or base coordinates for the recursions: whichever gives the feed-forward pass and
    the CRBA fewer operations for this chain (base coordinates can only win when the axes are
    parallel, every frame then costing one cos/sin pair). Deterministic: a count, not a time."""
    if not recursive.parallel_axes(chain):
        return Algorithm.BODY

    def cost(frames: Frames) -> int:
        out = recursive.passivity_rnea(
            alg, column["dq"], column["dq_d"], column["ddq_d"], frames=frames
        ) + [e for row in recursive.crba(alg, frames) for e in row]
        return _cost(out, column)

    world = cost(Frames.WORLD) < cost(Frames.BODY)
    return Algorithm.WORLD if world else Algorithm.BODY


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
             (vector_port("dq_r", n, "reference velocities"), dq_r),
             (vector_port("ddq_r", n, "reference accelerations"), ddq_r)],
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
            [(theta_port, dense([to_sx(sp.sympify(v)) for v in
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
             (vector_port("lam", n, "diagonal of Lambda, > 0: dq_r = dq_d - Lambda e"), lam),
             (vector_port("kd", n, "K_D, > 0"), kd),
             (Port("gamma", 1, 1, 1, "adaptation gain, > 0 (Gamma = gamma I)", scalar=True),
              gamma)],
            [(vector_port("tau", n, "joint torques"), dense([tau[i] for i in range(n)])),
             (Port("dtheta_hat", size, size, 1, "the estimate's rate", size_macro="NTHETA"),
              dense([rate[k] for k in range(size)]))],
        )
    )  # fmt: skip
    return out


def runtime_port(laws: ControlLaws) -> Port:
    """The run-time parameters' port: p, one entry per parameter in the spec's order."""
    names = ", ".join(s.name for s in laws.model.chain.runtime)
    k = len(laws.model.chain.runtime)
    return Port("p", k, k, 1, f"run-time parameters ({names})", runtime=True)


def _make_kernel(name, doc, ins, outs, steps=(), buffers=(), params=False, claim=None) -> Kernel:
    # the spec's names are checked against this table: a name it lacks could clash unseen
    unlisted = sorted({p.name for p, _ in (*ins, *outs)} - GENERATED_ARGUMENTS)
    if unlisted:
        raise AssertionError(f"{name}: arguments missing from GENERATED_ARGUMENTS: {unlisted}")
    if params:  # each call of a composed kernel passes the parameters on
        steps = [Step(s.kernel, ("p", *s.inputs), s.outputs) for s in steps]
    return Kernel(
        name=name,
        doc=doc,
        inputs=tuple(p for p, _ in ins),
        outputs=tuple(p for p, _ in outs),
        function=function(name, ins, outs),
        steps=tuple(steps),
        buffers=tuple(buffers),
        claim=claim,
    )
