"""Do the generated kernels compute the model of eq. (1)? Two checks per kernel.

1. Exact, where the closed form fits its term budget: the very recursion the kernel is printed
   from (`model.recursive`) is run on exact trig polynomials (`RingAlgebra`) and compared, in
   normal form, with the closed form built from the energies (M from the kinetic energy, C from
   the Christoffel symbols of M, G from the potential energy). This proves the algorithm with
   the chain's exact constants; the emitted floating-point code rounds those constants, which
   check 2 measures.
2. Numeric, always: the CasADi Function the C and Python are printed from, at seeded states,
   against an independent floating-point evaluation of the energy-based model (`EnergyModel`:
   forward kinematics, COM Jacobians, automatic differentiation for the Christoffel symbols and
   the gradient of the potential energy; no CRBA, no Newton-Euler). When check 1 does not fit
   its budget this is the evidence, and the report says "sampled", never "proven".
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import sympy as sp
from sympy.polys.rings import PolyElement

from ..control.laws import ControlLaws
from ..model import SizeBudgetExceeded, recursive
from ..model.algebras import RingAlgebra
from ..model.chain import Chain
from ..model.trigpoly import TrigRing

STATES = 1000  # seeded states for the numeric check
SEED = 9
TOLERANCE = 1e-9  # relative, norm-wise; double rounding of the kernels is ~1e-15
FLOOR = 1e-6  # where a reference is (near) zero, compare absolutely at this scale


@dataclass(frozen=True)
class ExactCheck:
    """Per kernel: True (identical), a residual text (differs), or why it was not done."""

    results: dict[str, bool | str]
    skipped: str | None = None  # the reason no exact check was made


def exact_checks(laws: ControlLaws, algorithms: dict | None = None) -> ExactCheck:
    """Run each part the way its kernel computes it (`algorithms`: part -> "body", "world" or
    "closed", as `casadi_kernels` chose) on exact polynomials and compare it with the closed
    form. "closed" parts are the factored closed form (`emit.factored`), evaluated the same way
    as in the kernel: this checks the factoring."""
    algorithms = algorithms or {}
    model = laws.model
    try:
        dyn = model.closed_form()
    except SizeBudgetExceeded as exc:
        return ExactCheck({}, skipped=f"the closed form outgrew its term budget ({exc})")
    sym = laws.symbols
    tv = dyn.variables
    extra = [*sym.dq_d, *sym.ddq_d]
    closed = [
        *dyn.mass_matrix,
        *dyn.coriolis_matrix,
        *dyn.gravity_vector,
    ]
    from ..model.kinematics import chain_inputs

    tr = TrigRing(tv, [*chain_inputs(model.chain), *extra, *closed])
    alg = RingAlgebra(model.chain, tr)
    dq = [tr.gen(v) for v in tv.dq]
    dq_d = [tr.element(v) for v in sym.dq_d]
    ddq_d = [tr.element(v) for v in sym.ddq_d]
    n = model.ndof

    def ring(expr):
        return tr.reduce(tr.element(expr))

    def difference(a, b):
        d = tr.reduce(_ring(a, tr) - b)
        if d == 0:
            return d
        # algebraic atoms are independent ring generators: let SymPy apply sqrt(3)**2 = 3
        # (the factored form divides by such coefficients) and reduce once more
        return tr.reduce(tr.element(tr.expr(d)))

    def compare(ours, theirs) -> bool | str:
        off = []
        for k, (a, b) in enumerate(zip(ours, theirs, strict=True)):
            d = difference(a, b)
            if d != 0:
                off.append((k, tr.expr(d)))
        if not off:
            return True
        k, residual = off[0]
        return f"entry {k + 1} differs by {sp.sstr(dyn.in_q(residual))[:400]}"

    from ..emit.factored import FactoredKernels, factored_model

    factored = FactoredKernels(factored_model(dyn), ring)

    def part(name: str, recursion, closed):
        return (
            closed()
            if algorithms.get(name) == "closed"
            else recursion(algorithms.get(name, "body"))
        )

    results: dict[str, bool | str] = {}
    try:
        mass = part("mass_matrix", lambda f: recursive.crba(alg, f), factored.mass_matrix)
        results["mass_matrix"] = compare(
            [mass[i][j] for i in range(n) for j in range(n)], [ring(e) for e in dyn.mass_matrix]
        )
        coriolis = part(
            "coriolis_matrix",
            lambda f: recursive.coriolis_matrix(alg, dq),
            lambda: factored.coriolis_matrix(dq),
        )
        results["coriolis_matrix"] = compare(
            [coriolis[i][j] for i in range(n) for j in range(n)],
            [ring(e) for e in dyn.coriolis_matrix],
        )
        gravity = part("gravity", lambda f: recursive.gravity(alg, f), factored.gravity)
        results["gravity"] = compare(gravity, [ring(e) for e in dyn.gravity_vector])
        bias = part(
            "bias",
            lambda f: recursive.passivity_rnea(alg, dq, dq, None, frames=f),
            lambda: factored.feedforward(dq, dq, None),
        )
        closed_bias = [
            ring(e) for e in (dyn.coriolis_matrix * sp.Matrix(tv.dq) + dyn.gravity_vector)
        ]
        results["bias"] = compare(bias, closed_bias)
        feedforward = part(
            "feedforward",
            lambda f: recursive.passivity_rnea(alg, dq, dq_d, ddq_d, frames=f),
            lambda: factored.feedforward(dq, dq_d, ddq_d),
        )
        results["feedforward"] = compare(feedforward, [ring(e) for e in laws.feedforward()])
    except SizeBudgetExceeded as exc:
        return ExactCheck(results, skipped=f"the exact recursion outgrew its term budget ({exc})")
    return ExactCheck(results)


def _ring(value, tr: TrigRing):
    return value if isinstance(value, PolyElement) else tr.ring(value)


class EnergyModel:
    """M, Christoffel C and G of eq. (1)-(3) from the energies, in CasADi, independent of the
    recursions: M = sum_i m_i Jv_i^T Jv_i + Jw_i^T I_i Jw_i, C from dM/dq, G = dP/dq."""

    def __init__(self, chain: Chain):
        n = chain.ndof
        q, dq = ca.SX.sym("q", n), ca.SX.sym("dq", n)
        frame = ca.SX.eye(4)
        axes, mass = [], ca.SX.zeros(n, n)
        potential = ca.SX(0)
        gravity = ca.DM([chain.value(g) for g in chain.gravity])
        for i, (joint, body) in enumerate(zip(chain.joints, chain.bodies, strict=True)):
            placement = ca.SX.eye(4)
            for r in range(3):
                for c in range(3):
                    placement[r, c] = chain.value(joint.rotation[r, c])
                placement[r, 3] = chain.value(joint.translation[r])
            frame_joint = frame @ placement
            axis = ca.DM([chain.value(a) for a in joint.axis])
            motion = ca.SX.eye(4)
            if joint.revolute:
                k = ca.SX(_skew(axis))
                motion[:3, :3] = ca.SX.eye(3) + ca.sin(q[i]) * k + (1 - ca.cos(q[i])) * (k @ k)
            else:
                motion[:3, 3] = axis * q[i]
            frame = frame_joint @ motion
            axes.append(frame_joint[:3, :3] @ axis if joint.revolute else None)
            jw = ca.SX.zeros(3, n)
            for j in range(i + 1):
                if axes[j] is not None:
                    jw[:, j] = axes[j]
            rotation = frame[:3, :3]
            for part in body.parts:
                com = rotation @ ca.DM([chain.value(x) for x in part.com]) + frame[:3, 3]
                jv = ca.jacobian(com, q)
                inertia = ca.DM(
                    [[chain.value(part.inertia[r, c]) for c in range(3)] for r in range(3)]
                )
                m = chain.value(part.mass)
                mass += m * (jv.T @ jv) + jw.T @ (rotation @ inertia @ rotation.T) @ jw
                potential -= m * ca.dot(gravity, com)
        # the rotors' reflected inertia: constant, on the diagonal (no Christoffel symbol)
        mass += ca.diag(ca.DM([chain.value(a) for a in chain.armature]))
        dm = [ca.jacobian(mass[:, j], q) for j in range(n)]  # dm[j][i, k] = d m_ij / d q_k
        coriolis = ca.SX.zeros(n, n)
        for k in range(n):
            for j in range(n):
                coriolis[k, j] = sum(
                    0.5 * (dm[j][k, i] + dm[i][k, j] - dm[j][i, k]) * dq[i] for i in range(n)
                )
        # matrices leave row-major, as the kernels' do (CasADi's own order is column-major)
        self.mass = ca.Function("M", [q], [ca.vec(mass.T)])
        self.coriolis = ca.Function("C", [q, dq], [ca.vec(coriolis.T)])
        self.gravity = ca.Function("G", [q], [ca.gradient(potential, q)])
        self._friction = [
            (chain.value(j.viscous), chain.value(j.coulomb), chain.value(j.coulomb_velocity))
            for j in chain.joints
        ]

    def friction(self, rate: np.ndarray) -> np.ndarray:
        """F(rate) per joint, in numpy, from the chain's numbers (rows: states)."""
        out = np.zeros_like(rate)
        for i, (viscous, coulomb, width) in enumerate(self._friction):
            out[:, i] = viscous * rate[:, i] + coulomb * np.tanh(rate[:, i] / width)
        return out


def _skew(a) -> np.ndarray:
    a = np.asarray(a, dtype=float).ravel()
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def seeded_states(chain: Chain, count: int = STATES, seed: int = SEED) -> dict[str, np.ndarray]:
    """Random states: revolute q over a full turn, prismatic q over +-0.5 m, rates of order 1."""
    rng = np.random.default_rng(seed)
    n = chain.ndof
    span = np.where(chain.revolute, np.pi, 0.5)
    return {
        "q": rng.uniform(-span, span, (count, n)),
        "dq": rng.uniform(-2.0, 2.0, (count, n)),
        "dq_d": rng.uniform(-2.0, 2.0, (count, n)),
        "ddq_d": rng.uniform(-5.0, 5.0, (count, n)),
        "tau": rng.uniform(-10.0, 10.0, (count, n)),
        "q_d": rng.uniform(-span, span, (count, n)),
        "kp": rng.uniform(0.5, 50.0, (count, n)),
        "kv": rng.uniform(0.5, 20.0, (count, n)),
        "alpha": rng.uniform(0.2, 3.0, (count, n)),
        "beta": rng.uniform(0.2, 3.0, (count, n)),
        # run-time parameters at the spec's values, which the energy model has too
        **({"p": np.tile([chain.value(s) for s in chain.runtime], (count, 1))}
           if chain.runtime else {}),  # fmt: skip
    }


def relative_residual(ours: np.ndarray, theirs: np.ndarray) -> float:
    """Largest norm-wise relative difference over the states (rows), `FLOOR` where the
    reference is (near) zero."""
    ours, theirs = ours.reshape(len(ours), -1), theirs.reshape(len(theirs), -1)
    scale = np.maximum(np.linalg.norm(theirs, axis=1), FLOOR)
    return float(np.max(np.linalg.norm(ours - theirs, axis=1) / scale))


def evaluate_kernel(kernel, x: dict[str, np.ndarray], *keys: str) -> list[np.ndarray]:
    """Every output of a generated kernel at every state of x, each (count, size); the
    run-time parameters (x["p"]) go first when the kernel takes them."""
    if kernel.inputs and kernel.inputs[0].runtime:
        keys = ("p", *keys)
    count = len(x["q"])
    out = kernel.function.map(count)(*[x[key].T for key in keys])
    return [np.asarray(o).T.reshape(count, -1) for o in (out if isinstance(out, tuple | list)
                                                          else [out])]  # fmt: skip


def _batch(function: ca.Function, args: list[np.ndarray]) -> np.ndarray:
    """Evaluate `function` at every row of the arguments (CasADi's map), as (count, size)."""
    count = args[0].shape[0]
    mapped = function.map(count)
    out = mapped(*[a.T for a in args])
    return np.asarray(out if not isinstance(out, tuple | list) else out[0]).T.reshape(count, -1)


@dataclass(frozen=True)
class NumericCheck:
    """Largest relative residual of each kernel against the energy model, and where."""

    states: int
    residuals: dict[str, float]


def numeric_checks(laws: ControlLaws, kernels) -> NumericCheck:
    """Each kernel's CasADi Function vs the energy model at `STATES` seeded states."""
    chain = laws.model.chain
    n = chain.ndof
    energy = EnergyModel(chain)
    x = seeded_states(chain)
    m = _batch(energy.mass, [x["q"]]).reshape(-1, n, n)
    c = _batch(energy.coriolis, [x["q"], x["dq"]]).reshape(-1, n, n)
    g = _batch(energy.gravity, [x["q"]])
    by_name = {k.name: k for k in kernels}

    def kernel(name, *keys):
        return evaluate_kernel(by_name[name], x, *keys)[0]

    def row_major(a):
        return a.reshape(-1, n, n)

    residual = relative_residual

    out = {
        "mass_matrix": residual(row_major(kernel("mass_matrix", "q")), m),
        "coriolis_matrix": residual(row_major(kernel("coriolis_matrix", "q", "dq")), c),
        "gravity": residual(kernel("gravity", "q"), g),
    }
    friction = energy.friction(x["dq"])
    bias = np.einsum("kij,kj->ki", c, x["dq"]) + g + friction
    # forward dynamics exists only where M is invertible; a degenerate robot (M singular at
    # every sampled state) gets a NaN residual, which refutes the kernel
    invertible = np.linalg.cond(m) < 1e12
    ddq = np.full_like(x["tau"], np.nan)
    if invertible.any():
        rhs = (x["tau"] - bias)[invertible][..., None]
        ddq[invertible] = np.linalg.solve(m[invertible], rhs)[..., 0]
    fd = kernel("forward_dynamics", "q", "dq", "tau")
    out["forward_dynamics"] = (
        residual(fd[invertible], ddq[invertible]) if invertible.any() else float("nan")
    )
    if chain.has_friction:
        out["friction"] = residual(kernel("friction", "dq"), friction)
    feedforward = np.einsum("kij,kj->ki", m, x["ddq_d"]) + np.einsum("kij,kj->ki", c, x["dq_d"]) + g
    if laws.friction_feedforward:
        feedforward = feedforward + energy.friction(x["dq_d"])
    for law in laws.laws:
        feedback = _feedback(laws, law, x)
        ours = kernel(f"pdplus_{law.name}", *law.arguments)
        out[f"pdplus_{law.name}"] = residual(ours, feedback + feedforward)
    return NumericCheck(states=len(x["q"]), residuals=out)


def _feedback(laws: ControlLaws, law, x: dict[str, np.ndarray]) -> np.ndarray:
    """-Kp(e) e - Kv(.) de of the law, evaluated with numpy from its SymPy form."""
    sym = laws.symbols
    n = laws.model.ndof
    args = [*laws.model.q, *laws.model.dq]
    values = [x["q"][:, i] for i in range(n)] + [x["dq"][:, i] for i in range(n)]
    for name in ("q_d", "dq_d", "kp", "kv", "alpha", "beta"):
        args += list(getattr(sym, name))
        values += [x[name][:, i] for i in range(n)]
    fn = sp.lambdify(args, list(law.feedback), modules="numpy")
    columns = fn(*values)
    return np.stack(
        [np.broadcast_to(np.asarray(v, dtype=float), (len(x["q"]),)) for v in columns], 1
    )
