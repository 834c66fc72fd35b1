"""M(q) > 0 for all q (Property 1), by the cheapest route that proves it.

1. The joint-axis lemma, for any number of joints: M = sum_i J_i^T I_i J_i (the kinetic
   energy), every spatial inertia I_i positive semi-definite (m_i >= 0, I_c,i >= 0, checked
   when the spec is read). If dq^T M dq = 0 then I_i J_i dq = 0 for every i; with
   dq_1 = ... = dq_{i-1} = 0 the twist of body i is S_i dq_i, so I_i S_i dq_i = 0, and
   S_i^T I_i S_i > 0 forces dq_i = 0. By induction dq = 0: M > 0 for all q as soon as every body
   has positive inertia about (revolute) or mass along (prismatic) its own joint's axis. Those
   are n constants of the chain: their signs are decided exactly (or by SymPy's
   error-controlled evaluation where an opaque constant enters), whatever the robot.
2. Otherwise, on the closed form (when it fits its budget): Sylvester's criterion with Sturm
   root counting where each leading minor depends on one coordinate, or a constant lower bound
   M >= K > 0 from the rotational part.
3. Otherwise sampled, and reported as not proven.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import sympy as sp

from ..model import Dynamics, RobotModel, SizeBudgetExceeded
from ..model.kinematics import part_masses
from .records import (
    BOUND,
    CITED,
    EXACT,
    LEMMA,
    NOT_PROVEN,
    PROVEN,
    REFUTED,
    ROOTS,
    Obligation,
    sampled,
)

SAMPLES = 2000  # configurations for the sampled route
SEED = 560
# the sampled route judges lambda_min / lambda_max (invariant to the robot's scale): at most
# SINGULAR is singular to working precision (a massless link, coincident axes), which refutes;
# above it, the report states the largest of RATIO_BOUNDS below the ratio found, never the
# eigenvalues' CPU-dependent digits
SINGULAR = 1e-12
RATIO_BOUNDS = (1e-1, 1e-2, 1e-3, 1e-4, 1e-6, 1e-9, SINGULAR)

FIELDS = dict(
    id="M-positive-definite",
    claim="M(q) > 0 (positive definite) for all q",
    claim_latex=r"$M(q) \succ 0\ \forall q$",
    equation="Property 1",
)


def m_positive_definite(model: RobotModel) -> Obligation:
    """The obligation M-positive-definite for the model, by the routes of the module doc."""
    chain = model.chain
    if chain.runtime:
        return _runtime_joint_axis_lemma(model)
    if _free_parameters(model):
        return Obligation(
            method=CITED,
            status=NOT_PROVEN,
            **FIELDS,
            detail="Parameters are symbolic: not proven for all parameter values; "
            "Property 1 is cited [Spong and Vidyasagar, 1989].",
        )
    axis, lemma_note = _joint_axis_lemma(model)
    if axis:
        return Obligation(method=LEMMA, status=PROVEN, **FIELDS, detail=lemma_note)
    try:
        dyn = model.proof_closed_form()
    except SizeBudgetExceeded as exc:
        return _positive_definite_sampled(
            chain.ndof,
            _energy_mass(model),
            model,
            [],
            f"{lemma_note} The closed form "
            f"outgrew its term budget ({exc}), so no symbolic route was tried.",
        )
    result = _sylvester(dyn, model, lemma_note)
    if lemma_note in result.detail:
        return result
    return replace(result, detail=f"{lemma_note} {result.detail}")


def _runtime_joint_axis_lemma(model: RobotModel) -> Obligation:
    """The joint-axis lemma for every admissible value of the run-time parameters.

    Body i's inertia about its own axis is a^T I_c a + m |a x c|^2 (+ armature): on the
    admissible set (every body's mass >= 0, centroidal tensor PSD, drives >= 0) each part is
    >= 0, so the quantity is > 0 for all admissible values when one part is a positive
    constant (SymPy's assumptions decide it, with the parts that depend on run-time parameters
    as nonnegative unknowns). Where it is not implied, the obligation is proven on the subset
    where that quantity is positive, and says so; at the spec's values it must hold."""
    chain = model.chain
    spec = model.spec
    runtime = set(chain.runtime)
    assumed = {
        s: sp.Symbol(f"{s.name}_", nonnegative=True)
        if s in spec.runtime_nonnegative
        else sp.Symbol(f"{s.name}_", real=True)
        for s in chain.runtime
    }
    values, conditions, failing = [], [], []
    for i, (what, parts) in enumerate(_axis_quantities(chain)):
        total, bound = sp.Integer(0), sp.Integer(0)
        for k, (factor, square) in enumerate(parts):
            total += factor * square
            depends = sp.sympify(factor).free_symbols & runtime
            unknown = sp.Symbol(f"u{i}_{k}", nonnegative=True) if depends else factor
            bound += unknown * sp.sympify(square).xreplace(assumed)
        total = sp.expand(total)
        at_defaults = certified_sign(total.xreplace(chain.runtime_defaults), chain.constants.exact)
        shown = f"{what} = {sp.sstr(sp.N(total.xreplace(chain.constants.values), 6))}"
        values.append(shown)
        if at_defaults != 1:
            failing.append(shown)
        elif not sp.sympify(bound.xreplace(chain.constants.values)).is_positive:
            conditions.append(f"{shown} > 0")
    if failing:
        return Obligation(
            method=LEMMA,
            status=NOT_PROVEN,
            **FIELDS,
            detail="The joint-axis lemma does not apply at the spec's values of the run-time "
            f"parameters: {'; '.join(failing)}.",
        )
    where = (
        "every admissible value of the run-time parameters"
        + (f" with {'; '.join(conditions)}" if conditions else "")
    )
    return Obligation(
        method=LEMMA,
        status=PROVEN,
        **FIELDS,
        detail="Joint-axis lemma: M = sum_i J_i^T I_i J_i (+ diag(armature)) with every spatial "
        "inertia I_i >= 0 on the admissible set (masses >= 0, centroidal tensors PSD, drives "
        ">= 0); if dq^T M dq = 0 then by induction over the chain each dq_i = 0 as soon as "
        "body i's inertia about (mass along) its own axis is positive. Those quantities, in the "
        f"run-time parameters: {'; '.join(values)}. Positive for {where} (the others follow "
        "from the admissible set alone, decided by SymPy's assumptions). So M(q) > 0 for every "
        f"q and {where}.",
    )


def _free_parameters(model: RobotModel) -> bool:
    own = set(model.chain.constants.values)
    for part in (p for body in model.chain.bodies for p in body.parts):
        for x in (part.mass, *part.com, *part.inertia):
            if sp.sympify(x).free_symbols - own:
                return True
    return False


def certified_sign(value: sp.Expr, exact: dict) -> int | None:
    """The sign of a constant of the chain: exact, or from an error-controlled evaluation
    (SymPy evalf with strict accuracy); None where it cannot be told from zero."""
    value = sp.sympify(value)
    if value.free_symbols - set(exact):
        return None  # a symbolic parameter: no sign for all its values here
    if value.is_Rational:
        return int(sp.sign(value))
    value = value.xreplace(exact)
    try:
        number = value.evalf(30, strict=True)
    except (sp.core.evalf.PrecisionExhausted, TypeError, ValueError):
        return None
    if not number.is_number or abs(number) < sp.Float("1e-25"):
        return None
    return 1 if number > 0 else -1


def _axis_quantities(chain) -> list[tuple[str, list[tuple]]]:
    """Per joint, what the joint-axis lemma needs positive and its parts, each a product
    (factor, square) of two nonnegative quantities for a physical body: body i's inertia about
    its own axis a, a^T I_c a (the tensor PSD) + m |a x c|^2 (revolute), or m |a|^2
    (prismatic), plus the joint's armature (the rotor's own kinetic energy)."""
    out = []
    one = sp.Integer(1)
    for i, (joint, body) in enumerate(zip(chain.joints, chain.bodies, strict=True)):
        a = sp.Matrix(joint.axis)
        parts = []
        for part in body.parts:  # each rigid part's share is >= 0 on its own
            if joint.revolute:
                lever = a.cross(sp.Matrix(part.com))
                parts += [(sp.expand((a.T * part.inertia * a)[0, 0]), one),
                          (part.mass, sp.expand((lever.T * lever)[0, 0]))]  # fmt: skip
            else:
                parts.append((part.mass, sp.expand((a.T * a)[0, 0])))
        what = f"I_{i + 1} about axis {i + 1}" if joint.revolute else f"m_{i + 1}"
        if joint.armature != 0:
            parts.append((joint.armature, one))
            what += f" + armature_{i + 1}"
        out.append((what, parts))
    return out


def _joint_axis_lemma(model: RobotModel) -> tuple[bool, str]:
    chain = model.chain
    values, failing = [], []
    for what, parts in _axis_quantities(chain):
        value = sp.expand(sp.Add(*(factor * square for factor, square in parts)))
        sign = certified_sign(value, chain.constants.exact)
        shown = f"{what} = {sp.sstr(sp.N(value.xreplace(chain.constants.values), 6))}"
        values.append(shown)
        if sign != 1:
            failing.append(shown)
    if not failing and not chain.has_armature:
        return True, (
            "Joint-axis lemma: M = sum_i J_i^T I_i J_i with every spatial inertia I_i >= 0; "
            "if dq^T M dq = 0 then I_i J_i dq = 0 for all i, and by induction over the chain "
            "(the twist of body i is S_i dq_i once dq_1..dq_{i-1} = 0) S_i^T I_i S_i dq_i^2 = 0 "
            "gives dq_i = 0. Every body's own inertia about (mass along) its joint axis is "
            f"positive: {'; '.join(values)}. So M(q) > 0 for every q."
        )
    if not failing:
        return True, (
            "Joint-axis lemma: M = sum_i J_i^T I_i J_i + diag(armature) with every spatial "
            "inertia I_i >= 0 and armature_i >= 0; if dq^T M dq = 0 then I_i J_i dq = 0 and "
            "armature_i dq_i = 0 for all i, and by induction over the chain (the twist of body i "
            "is S_i dq_i once dq_1..dq_{i-1} = 0) (S_i^T I_i S_i + armature_i) dq_i^2 = 0 gives "
            "dq_i = 0. Every body's own inertia about (mass along) its joint axis, with the "
            f"joint's armature, is positive: {'; '.join(values)}. So M(q) > 0 for every q."
        )
    return False, (
        "The joint-axis lemma does not apply (a body with no inertia about or mass along its "
        f"own joint axis: {'; '.join(failing)})."
    )


def _energy_mass(model: RobotModel):
    from .kernels import EnergyModel  # CasADi: only when this route is taken

    energy = EnergyModel(model.chain)
    n = model.ndof

    def mass_at(q: np.ndarray) -> np.ndarray:
        mapped = energy.mass.map(len(q))
        return np.asarray(mapped(q.T)).T.reshape(len(q), n, n)

    return mass_at


def _half_angle_polynomial(
    minor: sp.Expr, s: sp.Symbol, c: sp.Symbol, t: sp.Symbol
) -> tuple[sp.Poly, int]:
    """minor (1 + t^2)^d at s = 2t/(1+t^2), c = (1-t^2)/(1+t^2): same sign, a polynomial in t."""
    degree = sp.Poly(minor, s, c).total_degree()
    rational = minor.xreplace({s: 2 * t / (1 + t**2), c: (1 - t**2) / (1 + t**2)})
    return sp.Poly(sp.expand(sp.cancel(rational * (1 + t**2) ** degree)), t, extension=True), degree


def _real_root_count(poly: sp.Poly) -> tuple[int, str]:
    """Real roots of `poly`, with how they were counted.

    Over an algebraic field (sqrt(3) from delta_e = 30 deg) the count is made on the norm, the
    product of the conjugates, which has rational coefficients and every root of `poly` among
    its roots: no real root of the norm means none of `poly`, by Sturm over Q alone.
    """
    if poly.domain.is_AlgebraicField:
        norm = poly.norm()
        if norm.count_roots() == 0:
            return 0, f"Sturm count on its norm over QQ, degree {norm.degree()}: 0 real roots"
        return poly.count_roots(), f"Sturm count over {poly.domain}"
    return poly.count_roots(), f"Sturm count over {poly.domain}"


def _sylvester(dyn: Dynamics, model: RobotModel, lemma_note: str) -> Obligation:
    """Sylvester: all leading principal minors > 0 for all q (one angle each: Sturm count)."""
    tv = dyn.variables
    m = dyn.mass_matrix
    fields = FIELDS
    opaque = {x for pair in tv.constant_pairs for x in pair}
    t = sp.Symbol("t", real=True)
    notes, used_roots = [], False
    for k in range(1, dyn.ndof + 1):
        block = m[:k, :k]
        angles = [(i, s, c) for i, s, c in tv.trig_pairs if block.has(s) or block.has(c)]
        slides = [i for i in range(tv.n) if not tv.revolute[i] and block.has(tv.q[i])]
        if len(angles) + len(slides) > 1 or block.free_symbols & opaque:
            return _positive_definite_otherwise(dyn, model, fields, k, notes, lemma_note)
        minor = tv.normal_form(block.det(method="berkowitz"))
        label = f"Delta_{k} = {sp.sstr(dyn.in_q(minor))}"
        if slides and minor.has(tv.q[slides[0]]):
            # a polynomial in one prismatic coordinate: positive on all of R iff it has no real
            # root and is positive somewhere (q = 0)
            x = tv.q[slides[0]]
            try:
                roots, counted = _real_root_count(sp.Poly(minor, x, extension=True))
            except (sp.PolynomialError, NotImplementedError, sp.DomainError):
                return _positive_definite_otherwise(dyn, model, fields, k, notes, lemma_note)
            used_roots = True
            at_zero = minor.xreplace({x: 0})
            if roots or not at_zero > 0:
                return Obligation(
                    method=ROOTS,
                    status=REFUTED,
                    **fields,
                    residual=f"{label}: {roots} real zero(s) in {x}; value at {x} = 0: "
                    f"{sp.N(at_zero, 6)}",
                    detail="A leading minor vanishes or is negative for some q.",
                )
            notes.append(
                f"{label} is a polynomial in the prismatic {x} with {roots} real roots "
                f"({counted}) and Delta_{k}({x} = 0) = {sp.sstr(at_zero)} > 0, so Delta_{k} > 0 "
                f"for every real {x}"
            )
            continue
        if not angles or not (minor.has(angles[0][1]) or minor.has(angles[0][2])):
            if not minor > 0:
                return Obligation(
                    method=EXACT,
                    status=REFUTED,
                    residual=label,
                    **fields,
                    detail=f"Leading minor {k} is the constant {minor} <= 0.",
                )
            notes.append(f"{label} > 0 (constant)")
            continue
        i, s, c = angles[0]
        try:
            poly, degree = _half_angle_polynomial(minor, s, c, t)
            roots, counted = _real_root_count(poly)
        except (sp.PolynomialError, NotImplementedError, sp.DomainError):
            return _positive_definite_otherwise(dyn, model, fields, k, notes, lemma_note)
        used_roots = True
        at_zero, at_pi = minor.xreplace({s: 0, c: 1}), minor.xreplace({s: 0, c: -1})
        if roots or not (at_zero > 0 and at_pi > 0):
            return Obligation(
                method=ROOTS,
                status=REFUTED,
                **fields,
                residual=f"{label}: {roots} real zero(s) in t = tan(q{i + 1}/2); "
                f"value at q{i + 1} = 0: {sp.N(at_zero, 6)}, at pi: {sp.N(at_pi, 6)}",
                detail="A leading minor vanishes or is negative for some q.",
            )
        notes.append(
            f"{label}: with t = tan(q{i + 1}/2), (1 + t^2)^{degree} "
            f"Delta_{k} = {sp.sstr(poly.as_expr())} has {roots} real roots ({counted}); "
            f"Delta_{k}(q{i + 1} = 0) = {sp.sstr(at_zero)} > 0 and "
            f"Delta_{k}(q{i + 1} = pi) = {sp.sstr(at_pi)} > 0, so Delta_{k} > 0 for all q"
        )
    return Obligation(
        method=ROOTS if used_roots else EXACT,
        status=PROVEN,
        **fields,
        detail="Sylvester's criterion on the leading principal minors: " + "; ".join(notes) + ".",
    )


def _positive_definite_otherwise(
    dyn: Dynamics, model: RobotModel, fields: dict, k: int, notes: list[str], lemma_note: str
) -> Obligation:
    """When a minor depends on several coordinates: a constant lower bound, else sampling."""
    bound = _constant_lower_bound(dyn)
    if bound is not None:
        return Obligation(method=BOUND, status=PROVEN, **fields, detail=bound)
    varies = sorted(
        {f"q{i + 1}" for i, s, c in dyn.variables.trig_pairs if dyn.mass_matrix.has(s, c)}
        | {str(x) for x in dyn.q if dyn.mass_matrix.has(x)}
    )
    why = (
        f"{lemma_note} Leading minor {k} depends on several joint coordinates "
        f"({', '.join(varies)} appear in M) or on an opaque constant, so the one-variable Sturm "
        "argument does not apply, no constant lower bound K > 0 was found, and the multivariate "
        "problem is too costly symbolically."
    )
    return _positive_definite_sampled(dyn.ndof, _closed_form_mass(dyn), model, notes, why)


def _closed_form_mass(dyn: Dynamics):
    tv = dyn.variables
    symbols = [s for _, s, _ in tv.trig_pairs] + [c for _, _, c in tv.trig_pairs]
    prismatic = [tv.q[i] for i in range(tv.n) if not tv.revolute[i]]
    values_of = dyn.chain.constants.values
    entries = sp.lambdify(
        symbols + prismatic,
        [e.xreplace(values_of) for e in dyn.mass_matrix],
        modules="numpy",
        cse=True,
    )

    def mass_at(q: np.ndarray) -> np.ndarray:
        values = [np.sin(q[:, i]) for i, _, _ in tv.trig_pairs]
        values += [np.cos(q[:, i]) for i, _, _ in tv.trig_pairs]
        values += [q[:, i] for i in range(tv.n) if not tv.revolute[i]]
        stack = np.stack(
            [np.broadcast_to(np.asarray(e, dtype=float), (len(q),)) for e in entries(*values)],
            axis=1,
        )
        return stack.reshape(len(q), tv.n, tv.n)

    return mass_at


def _constant_lower_bound(dyn: Dynamics) -> str | None:
    """M = K + sum_i m_i Jv_i^T Jv_i with K = sum_i Jw_i^T I_i Jw_i (rotational part).

    The translational part is a sum of Gram matrices with m_i >= 0, so M >= K; if K does not
    depend on q and is positive definite (planar arms whose links all have inertia), M > 0 for
    every q. The decomposition itself is checked exactly, so this rests on nothing unproven.
    """
    tv = dyn.variables
    masses = part_masses(dyn.chain)
    if not all(m.is_number and m >= 0 for m in masses):
        return None
    n = dyn.ndof
    rotational, translational = sp.zeros(n, n), sp.zeros(n, n)
    for link, mass in zip(dyn.links, masses, strict=True):
        jw, jv = link.angular_jacobian, link.com_jacobian
        rotational += jw.T * link.inertia_world * jw
        translational += mass * (jv.T * jv)
    rotational = tv.normal_form(rotational)
    if rotational.free_symbols or not tv.is_zero(dyn.mass_matrix - rotational - translational):
        return None
    minors = [rotational[:k, :k].det() for k in range(1, n + 1)]
    if not all(m > 0 for m in minors):
        return None
    return (
        "M = K + sum_i m_i Jv_i^T Jv_i exactly, with K = sum_i Jw_i^T I_i Jw_i = "
        f"{sp.sstr(rotational.tolist())} independent of q; the second term is a sum of Gram "
        "matrices with masses m_i >= 0, so M >= K, and K > 0 by Sylvester's criterion (leading "
        f"minors {', '.join(sp.sstr(m) for m in minors)}): M > 0 for all q."
    )


def _positive_definite_sampled(
    n: int, mass_at, model: RobotModel, notes: list[str], why: str
) -> Obligation:
    """Minimum eigenvalue of M over seeded random configurations: evidence, not a proof."""
    rng = np.random.default_rng(SEED)
    span = np.where(model.chain.revolute, np.pi, 0.5)
    q = rng.uniform(-span, span, size=(SAMPLES, n))
    eigenvalues = np.linalg.eigvalsh(mass_at(q))
    largest = np.abs(eigenvalues[:, -1])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(largest > 0, eigenvalues[:, 0] / largest, -np.inf)
    worst = int(np.argmin(ratio))
    metres = "" if all(model.chain.revolute) else " (prismatic coordinates over +-0.5 m)"
    status = NOT_PROVEN if ratio[worst] > SINGULAR else REFUTED
    found = (
        f"smallest / largest eigenvalue of M at least {_ratio_bound(ratio[worst]):g} at every "
        "sample"
        if status == NOT_PROVEN
        else f"M is singular to working precision (smallest / largest eigenvalue at most "
        f"{SINGULAR:g}) at q = ({', '.join(f'{v:.4g}' for v in q[worst])})"
    )
    detail = (
        f"{why} Sampled instead: {SAMPLES} configurations q uniform in [-pi, pi)^n{metres} "
        f"(numpy seed {SEED}); {found}. M is "
        "positive semi-definite by construction (sum of m_i Jv_i^T Jv_i + Jw_i^T I_i Jw_i with "
        "m_i >= 0 and I_i >= 0, checked when the spec is read); strict definiteness for all q "
        "is not machine-checked."
    )
    if notes:
        detail = "Exact for the first minors: " + "; ".join(notes) + ". " + detail
    return Obligation(
        method=sampled(SAMPLES),
        status=status,
        detail=detail,
        **FIELDS,
        residual=found if status == REFUTED else None,
    )


def _ratio_bound(ratio: float) -> float:
    """The largest of `RATIO_BOUNDS` below `ratio` (> SINGULAR): what the report states."""
    return next(b for b in RATIO_BOUNDS if ratio > b)
