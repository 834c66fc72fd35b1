"""The PD+ laws' obligations (section 2.3 and 3): closed loop (12), V' along it, the gains.

Registered for the family `control.pdplus.FAMILY`: per law the closed-loop error equation and
the structure of Kp (group one), then the integral term of V, V' = -de^T Kv de, Kv positive
definite and bounded away from zero, and the bound of the feedback (group two).
"""

from __future__ import annotations

import sympy as sp

from ..control import pdplus
from ..control.law import ControlLaw
from ..control.laws import ControlLaws
from . import lemmas, shapes
from .laws import GENERIC, LawProofs, _friction, _friction_text, _generic_identity, register
from .records import BOUND, EXACT, NOT_PROVEN, PROVEN, REFUTED, Obligation, printed


def closed_loop(laws: ControlLaws, law: ControlLaw, generic, names) -> Obligation:
    """Model (1) with tau of the law gives M de' = -Kp(e) e - Kv de - C de, eq. (12)."""
    residual = lemmas.closed_loop_residual(
        generic,
        law.kp_matrix,
        law.kv_matrix,
        laws.error,
        laws.error_rate,
        sp.Matrix(laws.symbols.ddq_d),
        friction=_friction(laws),
    )
    claim, latex, detail = _friction_text(laws)
    return _generic_identity(
        residual,
        names,
        id=f"closed-loop-{law.name}",
        claim=f"{law.name} law: closed loop M de'' = -Kp(e) e - Kv de' - C(q, dq) de'{claim}",
        claim_latex=r"$M\ddot e = -K_p(e)e - K_v\dot e - C(q,\dot q)\dot e" + latex + "$",
        equation=f"eq. (12) with {law.equation}",
        detail="M ddq from (1) with tau of the law, minus M ddq_d, against the right side of "
        "(12); e = q - q_d, de = dq - dq_d; for every M, C, G (undefined functions), so for this "
        "robot's through kernel-pdplus_" + law.name + "." + detail + " " + _law_fields(law),
    )


def lyapunov(
    laws: ControlLaws, law: ControlLaw, result: shapes.ShapeIntegral, generic, names
) -> Obligation:
    """V = 1/2 de^T M de + sum int_0^{e_i} s k_p,i(s) ds has V' = -de^T Kv de along the loop."""
    friction = _friction(laws)
    residual = lemmas.lyapunov_residual(
        generic, law.kp_matrix, law.kv_matrix, laws.error, laws.error_rate, friction=friction
    )
    claim, latex, detail = _friction_text(laws)
    extra = f" - de^T ({claim[4:-1]})" if claim.startswith(" - (") else (
        " - de^T F(dq)" if claim else ""
    )  # fmt: skip
    extra_latex = (
        r" - \dot e^\top(" + latex[4:-1] + ")"
        if latex.startswith(" - (")
        else (r" - \dot e^\top F(\dot q)" if latex else "")
    )
    fields = dict(
        id=f"lyapunov-{law.name}",
        claim=f"{law.name} law: V' = -de^T Kv de{extra} along the closed loop, "
        "V = 1/2 de^T M de + int_0^e s^T Kp(s) ds",
        claim_latex=r"$V = \tfrac12\dot e^\top M\dot e + \int_0^{e}\delta^\top K_p(\delta)\,"
        r"d\delta,\quad \dot V = -\dot e^\top K_v\,\dot e" + extra_latex + "$",
        equation="eq. (13)-(18), tracking form (e, de in place of q~, dq)",
    )
    base = (
        "V' by the chain rule along the closed loop (12), for every q, dq, q_d, dq_d, ddq_d "
        f"and every positive gain, with the law's own Kp(e) and Kv; residual V' + de^T Kv de"
        f"{extra.replace(' - ', ' + ', 1)}. "
        + GENERIC.format(n=generic.n)
        + detail
        + (" The sign of the friction term: friction-dissipative." if friction else "")
        + " "
    )
    if residual != 0:
        shown = printed(residual, names)
        return Obligation(
            method=EXACT,
            status=REFUTED,
            residual=shown.text,
            residual_latex=shown.latex,
            detail=base + _law_fields(law),
            **fields,
        )
    if not result.derivative_checked:
        return Obligation(
            method=EXACT,
            status=NOT_PROVEN,
            **fields,
            detail=base + "The identity holds given d/de_i of the integral term, "
            "which was not confirmed (see integral-term).",
        )
    return Obligation(method=EXACT, status=PROVEN, detail=base + _law_fields(law), **fields)


def _law_fields(law: ControlLaw) -> str:
    if law.gains is None:
        return "The spec gives no gains for this law; every positive gain is covered."
    g = law.gains

    def listed(values):
        return "(" + ", ".join(map(sp.sstr, values)) + ")"

    text = f"Spec values: kp = {listed(g.kp)}, kv = {listed(g.kv)}"
    if law.name == pdplus.NONLINEAR:
        text += f", alpha = {listed(g.alpha)}, beta = {listed(g.beta)}"
    return text + "; proven for every positive value."


def kp_structure(laws: ControlLaws, law: ControlLaw) -> Obligation:
    """Kp(e) = diag(k_p,i(e_i)), eq. (7): diagonal, entry i a positive function of e_i alone."""
    sym = laws.symbols
    kp = law.kp_matrix
    n = kp.rows
    problems = [
        f"({i + 1},{j + 1}) = {kp[i, j]}"
        for i in range(n)
        for j in range(n)
        if i != j and kp[i, j] != 0
    ]
    x = sp.Symbol("x", real=True)
    for i in range(n):
        entry = kp[i, i].xreplace({laws.model.q[i]: x + sym.q_d[i]})
        others = (
            {laws.model.q[j] for j in range(n)} | set(sym.q_d) | set(laws.model.dq) | set(sym.dq_d)
        )
        if entry.free_symbols & others:
            problems.append(f"k_p,{i + 1} depends on more than e_{i + 1}")
    verdict = shapes.positive(law.kp_shape)
    status = REFUTED if problems or verdict.status == REFUTED else verdict.status
    return Obligation(
        id=f"Kp-structure-{law.name}",
        claim=f"{law.name} law: Kp(e) = diag(k_p,i(e_i)) with every k_p,i > 0",
        claim_latex=r"$K_p(e) = \mathrm{diag}(k_{p,i}(e_i)),\ k_{p,i} > 0$",
        equation="eq. (7)",
        method=BOUND,
        status=status,
        residual="; ".join(problems + ([verdict.reason] if verdict.status == REFUTED else []))
        or None,
        detail=f"Shape '{law.kp_shape.name}': {verdict.reason}.",
    )


def _integral_terms(
    laws: ControlLaws, law: ControlLaw, result: shapes.ShapeIntegral
) -> list[sp.Expr]:
    sym = laws.symbols
    return [result.at(laws.error[i], sym.kp[i], sym.alpha[i]) for i in range(laws.model.ndof)]


def integral_term(
    laws: ControlLaws, law: ControlLaw, result: shapes.ShapeIntegral, names
) -> Obligation:
    """The integral of eq. (14) in closed form, and that its e_i-derivative is e_i k_p,i(e_i)."""
    terms = _integral_terms(laws, law, result)
    shown = printed(sp.Add(*terms), names)
    status = PROVEN if result.derivative_checked else NOT_PROVEN
    return Obligation(
        id=f"integral-term-{law.name}",
        claim=f"{law.name} law: int_0^e s^T Kp(s) ds in closed form, with d/de_i = e_i k_p,i(e_i)",
        claim_latex=r"$\frac{\partial}{\partial e_i}\int_0^{e}\delta^\top K_p(\delta)\,d\delta"
        r" = e_i k_{p,i}(e_i)$",
        equation="eq. (13)-(14)",
        method=EXACT,
        status=status,
        detail=f"Sum over joints: {shown.text}. Derivative checked exactly on each "
        "half-line (e_i > 0 and e_i < 0; the integral is C^1 at 0).",
        residual=None if result.derivative_checked else "derivative does not simplify to e k(e)",
    )


def kv_positive_definite(law: ControlLaw) -> Obligation:
    kv = law.kv_matrix
    n = kv.rows
    off = [f"({i + 1},{j + 1})" for i in range(n) for j in range(n) if i != j and kv[i, j] != 0]
    verdict = shapes.positive(law.kv_shape)
    if off:
        status, residual = REFUTED, "Kv is not diagonal: " + ", ".join(off)
    else:
        status = verdict.status
        residual = verdict.reason if status == REFUTED else None
    argument = "de" if law.kv_argument == "de" else "e"
    return Obligation(
        id=f"Kv-positive-definite-{law.name}",
        claim=f"{law.name} law: Kv({argument}) is symmetric positive definite",
        claim_latex=r"$K_v(\cdot) = K_v(\cdot)^\top \succ 0$",
        equation="eq. (8)",
        method=BOUND,
        status=status,
        residual=residual,
        detail=f"Kv = diag(k_v,i), shape '{law.kv_shape.name}' of {argument}_i: "
        f"{verdict.reason}. A diagonal matrix with positive entries is symmetric "
        "positive definite.",
    )


def kv_lower_bound(law: ControlLaw) -> Obligation:
    bound = shapes.lower_bound(law.kv_shape)
    argument = "de_i" if law.kv_argument == "de" else "e_i"
    fields = dict(
        id=f"Kv-lower-bound-{law.name}",
        equation="eq. (8), (29)",
        method=BOUND,
        status=PROVEN if bound.bounded_away is not None else NOT_PROVEN,
    )
    if bound.bounded_away:
        return Obligation(
            claim=f"{law.name} law: Kv is bounded away from zero (Kv >= min_i inf k_v,i I > 0)",
            claim_latex=r"$K_v(\cdot) \succeq \underline{k}_v I \succ 0$",
            **fields,
            detail=f"{bound.reason}. V' = -de^T Kv de <= -min_i inf k_v,i |de|^2: a "
            "uniform dissipation bound.",
        )
    if bound.bounded_away is False:
        return Obligation(
            claim=f"{law.name} law: Kv is not bounded away from zero: "
            f"k_v,i -> 0 as |{argument}| -> oo",
            claim_latex=r"$\inf K_v(\cdot) = 0$: not bounded away from zero",
            **fields,
            detail=f"{bound.reason}. V' = -de^T Kv de is still negative definite in de "
            "(every k_v,i > 0), but there is no uniform bound V' <= -c |de|^2: "
            "dissipation weakens at large errors, so arguments that need a uniform "
            "bound (exponential rates, Matrosov-type conditions) do not follow from "
            "this report.",
        )
    return Obligation(
        claim=f"{law.name} law: whether Kv is bounded away from zero",
        claim_latex=r"$\inf K_v(\cdot) > 0$?",
        **fields,
        detail=bound.reason,
    )


def feedback_bound(laws: ControlLaws, law: ControlLaw) -> Obligation:
    """sup |-Kp(e) e - Kv de| per joint: the paper's saturation claim (abstract, section 2.3)."""
    p = shapes.feedback_supremum(law.kp_shape)
    if law.kv_argument == "de":
        v = shapes.feedback_supremum(law.kv_shape)
    else:
        v = shapes.Supremum(
            False, None, False, "B_v depends on e (eq. 28), so |k_v(e) de| -> oo as |de| -> oo"
        )
    fields = dict(
        id=f"feedback-bound-{law.name}", equation="abstract, section 2.3, eq. (29)", method=BOUND
    )
    reasons = f"Proportional term: {p.reason}. Derivative term: {v.reason}."
    if p.bounded is False or v.bounded is False:
        return Obligation(
            claim=f"{law.name} feedback torque is unbounded: no saturation guarantee",
            claim_latex=r"$\sup |{-K_p(e)e - K_v\dot e}| = \infty$",
            status=PROVEN,
            detail=f"Proven by exhibiting growth. {reasons}",
            **fields,
        )
    if p.bounded and v.bounded:
        sym = laws.symbols
        per_joint = [sym.kp[i] * p.value + sym.kv[i] * v.value for i in range(laws.model.ndof)]
        text = ", ".join(sp.sstr(b) for b in per_joint)
        numbers = ""
        if law.gains is not None:
            values = {
                **dict(zip(sym.kp, law.gains.kp, strict=True)),
                **dict(zip(sym.kv, law.gains.kv, strict=True)),
            }
            numbers = (
                " With the spec's gains: "
                + ", ".join(
                    f"joint {i + 1}: {sp.sstr(b.xreplace(values))}" for i, b in enumerate(per_joint)
                )
                + "."
            )
        return Obligation(
            claim=f"{law.name} feedback torque is bounded: |tau_fb,i| < {text} "
            "(supremum, not attained)",
            claim_latex=r"$|(-K_p(e)e - K_v\dot e)_i| < k_{p,i} + k_{v,i}$"
            if all(x == 1 for x in (p.value, v.value))
            else r"$|(-K_p(e)e - K_v\dot e)_i|$ bounded",
            status=PROVEN,
            detail=f"{reasons} e and de are independent, so the per-joint supremum is "
            f"the sum.{numbers} This bounds the feedback only: the feedforward "
            "M ddq_d + C(q, dq) dq_d + G is not bounded by it"
            + (" (see finding paper-saturation)." if laws.spec.paper_findings else "."),
            **fields,
        )
    return Obligation(
        claim=f"{law.name} feedback torque: whether it is bounded",
        status=NOT_PROVEN,
        claim_latex=r"$\sup |{-K_p(e)e - K_v\dot e}| < \infty$?",
        detail=reasons,
        **fields,
    )


def _first(p: LawProofs, law: ControlLaw) -> list:
    return [
        (f"closed-loop-{law.name}", lambda: closed_loop(p.laws, law, p.generic, p.names)),
        (f"Kp-structure-{law.name}", lambda: kp_structure(p.laws, law)),
    ]


def _second(p: LawProofs, law: ControlLaw) -> list:
    return [
        (
            f"integral-term-{law.name}",
            lambda: integral_term(p.laws, law, p.integral(law.kp_shape), p.names),
        ),
        (
            f"lyapunov-{law.name}",
            lambda: lyapunov(p.laws, law, p.integral(law.kp_shape), p.generic, p.names),
        ),
        (f"Kv-positive-definite-{law.name}", lambda: kv_positive_definite(law)),
        (f"Kv-lower-bound-{law.name}", lambda: kv_lower_bound(law)),
        (f"feedback-bound-{law.name}", lambda: feedback_bound(p.laws, law)),
    ]


register(pdplus.FAMILY, _first, _second)
