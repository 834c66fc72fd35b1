"""The paper's own statements, checked as printed (sections 3.1-4.2): findings, not obligations.

Where the paper's argument is written for regulation (constant q_d) but used for tracking, or a
formula has a typo, the report says so next to what does hold. None of these changes the exit
status: the obligations in `proofs` are the claims the generated controller relies on.
"""

from __future__ import annotations

from collections.abc import Callable

import sympy as sp

from ..control.gain_shapes import GAIN_SHAPES
from ..control.laws import ControlLaws
from . import shapes
from .records import (
    BOUND,
    CITED,
    DOES_NOT_HOLD,
    EXACT,
    HOLDS,
    READING,
    Finding,
    printed,
    printed_entries,
)


def paper_findings(laws: ControlLaws, mdot: sp.Matrix, names) -> list[Callable[[], Finding]]:
    """The checks, in the paper's order; each returns one finding."""
    return [
        lambda: eq16(laws, names),
        lambda: eq17(laws, names),
        lambda: eq15_18_algebra(laws, mdot, names),
        lambda: eq18(laws, names, regulation=False),
        lambda: eq18(laws, names, regulation=True),
        lemma1_as_printed,
        gamma_section_4_2,
        lambda: kv_argument(laws),
        eq29_beta,
        section_3_1_gains,
        lasalle,
        lambda: saturation(laws),
        property_3,
    ]


def _vector_finding(laws, names, residual: sp.Matrix, **fields) -> Finding:
    dyn = laws.dynamics
    residual = dyn.variables.normal_form(residual)
    nonzero = [
        (f"({i + 1})", dyn.in_q(residual[i])) for i in range(residual.rows) if residual[i] != 0
    ]
    if not nonzero:
        return Finding(method=EXACT, status=HOLDS, **fields)
    shown = printed_entries(nonzero, names)
    return Finding(
        method=EXACT,
        status=DOES_NOT_HOLD,
        residual=shown.text,
        residual_latex=shown.latex,
        **fields,
    )


def eq16(laws: ControlLaws, names) -> Finding:
    return _vector_finding(
        laws,
        names,
        laws.error_rate - sp.Matrix(laws.dynamics.dq),
        id="paper-eq16",
        claim="q~' = dq (the time derivative of the error is the joint velocity)",
        claim_latex=r"$\dot{\tilde q} = \dot q$",
        equation="eq. (16)",
        detail="q~' - dq = -dq_d: true only when q_d is constant (regulation). For tracking, the "
        "paper's substitution of (16) in (15) is not valid.",
    )


def eq17(laws: ControlLaws, names) -> Finding:
    dyn = laws.dynamics
    law = laws.nonlinear
    dq = sp.Matrix(dyn.dq)
    c, g = dyn.coriolis_matrix, dyn.gravity_vector
    along_model = laws.torque(law) - c * dq - g  # M ddq from (1) with tau of (6)
    as_printed = -law.kp_matrix * laws.error - law.kv_matrix * laws.error_rate - c * dq
    return _vector_finding(
        laws,
        names,
        along_model - as_printed,
        id="paper-eq17",
        claim="M ddq = -Kp(q~) q~ - Kv q~' - C(q, dq) dq along the closed loop with law (6)",
        claim_latex=r"$M\ddot q = -K_p(\tilde q)\tilde q - K_v\dot{\tilde q} - C(q,\dot q)\dot q$",
        equation="eq. (17)",
        detail="The difference is the feedforward M ddq_d + C(q, dq) dq_d, which vanishes only "
        "for regulation (dq_d = ddq_d = 0).",
    )


def eq15_18_algebra(laws: ControlLaws, mdot: sp.Matrix, names) -> Finding:
    """Given (16) and (17) as printed, (15) does reduce to (18): the algebra itself is right."""
    dyn = laws.dynamics
    law = laws.nonlinear
    dq = sp.Matrix(dyn.dq)
    c = dyn.coriolis_matrix
    e = laws.error
    # (17) with (16) put in: q~' -> dq where it multiplies Kv (its argument is left as it is)
    m_ddq = -law.kp_matrix * e - law.kv_matrix * dq - c * dq
    rate = (
        (dq.T * m_ddq)[0, 0]
        + sp.Rational(1, 2) * (dq.T * mdot * dq)[0, 0]
        + (e.T * law.kp_matrix * dq)[0, 0]
    )
    target = -(dq.T * law.kv_matrix * dq)[0, 0]
    residual = dyn.variables.normal_form(rate - target)
    fields = dict(
        id="paper-eq15-18-algebra",
        claim="Substituting (16) and (17) in (15) gives (18), using dM/dt - 2C skew",
        claim_latex=r"$(15)\,\&\,(16),(17) \Rightarrow \dot V = -\dot q^\top K_v\dot q$",
        equation="eq. (15)-(18)",
        method=EXACT,
    )
    if residual == 0:
        return Finding(
            status=HOLDS,
            **fields,
            detail="The algebra from (15) to (18) is right once (16) and (17) are "
            "granted; what fails for tracking are (16) and (17) themselves.",
        )
    shown = printed(dyn.in_q(residual), names)
    return Finding(status=DOES_NOT_HOLD, residual=shown.text, residual_latex=shown.latex, **fields)


def eq18(laws: ControlLaws, names, regulation: bool) -> Finding:
    """V(q~, dq) of eq. (13), in the paper's own variables, along the true closed loop."""
    dyn = laws.dynamics
    tv = dyn.variables
    sym = laws.symbols
    law = laws.nonlinear
    c, g = dyn.coriolis_matrix, dyn.gravity_vector
    dq = sp.Matrix(dyn.dq)
    e, de = laws.error, laws.error_rate
    kinetic = dyn.kinetic_energy  # 1/2 dq^T M dq: eq. (13) writes dq, not q~'
    rate = sum((tv.diff(kinetic, i) * dyn.dq[i] for i in range(dyn.ndof)), sp.Integer(0))
    rate += (dq.T * (laws.torque(law) - c * dq - g))[0, 0]  # dq^T M ddq along (1)
    rate += sum(((law.kp_matrix * e)[i] * de[i] for i in range(dyn.ndof)), sp.Integer(0))
    target = -(dq.T * law.kv_matrix * dq)[0, 0]
    difference = rate - target
    if regulation:
        difference = difference.xreplace({**{v: 0 for v in sym.dq_d}, **{v: 0 for v in sym.ddq_d}})
    residual = tv.normal_form(difference)
    which = "regulation (dq_d = ddq_d = 0)" if regulation else "tracking (moving q_d)"
    fields = dict(
        id="paper-eq18-regulation" if regulation else "paper-eq18-tracking",
        claim=f"V(q~, dq) of eq. (13) has V' = -dq^T Kv dq along the closed loop, {which}",
        claim_latex=(
            r"$V = \tfrac12\dot q^\top M\dot q + \int_0^{\tilde q}\delta^\top "
            r"K_p(\delta)d\delta,\ \dot V = -\dot q^\top K_v\dot q$ "
            + ("($\\dot q_d = \\ddot q_d = 0$)" if regulation else "(tracking)")
        ),
        equation="eq. (13)-(18) as printed",
        method=EXACT,
    )
    if residual == 0:
        return Finding(
            status=HOLDS,
            **fields,
            detail="With constant q_d the printed argument is right as it stands.",
        )
    shown = printed(dyn.in_q(residual), names)
    return Finding(
        status=DOES_NOT_HOLD,
        residual=shown.text,
        residual_latex=shown.latex,
        **fields,
        detail="V' of the printed V, by the chain rule along (1) with law (6), minus "
        "(18). The residual vanishes at dq_d = ddq_d = 0 (see paper-eq18-regulation); "
        "for tracking, the function that works is V with de in place of dq "
        "(obligations lyapunov-*).",
    )


def lemma1_as_printed() -> Finding:
    x = sp.Symbol("x", real=True)
    s = sp.Symbol("s", real=True)
    value = sp.integrate(sp.Abs(s), (s, 0, -1))
    return Finding(
        id="paper-lemma1",
        claim="f(x) >= gamma(|x|) for all x (gamma of class K) implies int_0^x f > 0 for x != 0",
        equation="Lemma 1, eq. (9)-(10)",
        claim_latex=r"$f(x) \ge \gamma(|x|)\ \forall x \Rightarrow \int_0^x f(\sigma)d\sigma > 0$",
        method=EXACT,
        status=DOES_NOT_HOLD if value <= 0 else HOLDS,
        residual=f"counterexample f(x) = {sp.Abs(x)} = gamma(|x|) with gamma(r) = r: "
        f"int_0^-1 f = {value}",
        detail="As printed the hypothesis makes f positive everywhere, so the integral is negative "
        "for x < 0. What the proof of eq. (13)-(14) needs, and what the obligations lemma1-* check "
        "directly for f(s) = s k_p(s), is the sign-corrected hypothesis "
        "sign(x) f(x) >= gamma(|x|).",
    )


def gamma_section_4_2() -> Finding:
    """gamma_i(|q~|) = eps q~/(alpha + |q~|) is odd in q~: not a function of |q~|, not class K."""
    x = sp.Symbol("x", real=True)
    eps, alpha, margin = (sp.Symbol(n, positive=True) for n in ("epsilon", "alpha", "d"))
    printed_gamma = eps * x / (alpha + sp.Abs(x))
    plus, minus = printed_gamma.xreplace({x: 1}), printed_gamma.xreplace({x: -1})
    # the reading that works: sign(x) x k_p(x) >= gamma(|x|), gamma(r) = eps r/(alpha + r)
    u = shapes.U
    k = GAIN_SHAPES["inverse_abs"].gain(u, eps + margin, alpha)
    gamma = eps * u / (alpha + u)
    gap = sp.factor(u * k - gamma)
    slope = sp.factor(sp.diff(gamma, u))
    works = bool(gap.is_positive and slope.is_positive and gamma.xreplace({u: 0}) == 0)
    return Finding(
        id="paper-gamma",
        claim="gamma_i(|q~_i|) = epsilon_i q~_i / (alpha_i + |q~_i|) "
        "is a class-K function of |q~_i|",
        claim_latex=r"$\gamma_i(|\tilde q_i|) = \varepsilon_i\tilde q_i/(\alpha_i + |\tilde q_i|)$"
        r" is class $\mathcal K$",
        equation="section 4.2",
        method=EXACT,
        status=DOES_NOT_HOLD,
        residual=f"at q~ = 1: {sp.sstr(plus)}; at q~ = -1: {sp.sstr(minus)} "
        "(same |q~|, different values)",
        detail="The printed expression is odd in q~, negative for q~ < 0. "
        + (
            "What holds (checked exactly, u = |q~| > 0, K_p1i = epsilon + d, d > 0): "
            f"|q~| k_p(q~) - gamma(|q~|) = {sp.sstr(gap)} > 0 with "
            "gamma(r) = epsilon r/(alpha + r), "
            f"gamma(0) = 0, gamma'(r) = {sp.sstr(slope)} > 0: class K, as the sign-corrected "
            "Lemma 1 "
            "needs."
            if works
            else "The sign-corrected reading was not confirmed."
        ),
    )


def kv_argument(laws: ControlLaws) -> Finding:
    used = laws.nonlinear.kv_argument
    which = (
        "eq. (29): B_v(q~'), the default (kv_argument: de)"
        if used == "de"
        else "eq. (28): B_v(q~) (kv_argument: e)"
    )
    return Finding(
        id="paper-kv-argument",
        claim="eq. (28) and eq. (29) give B_v the same argument",
        claim_latex=r"$B_v(\tilde q)$ in (28) $= B_v(\dot{\tilde q})$ in (29)",
        equation="eq. (28)-(29)",
        method=READING,
        status=DOES_NOT_HOLD,
        residual="eq. (28) prints K_v1 B_v(q~); eq. (29) defines B_v(q~')",
        detail=f"This report and the generated code use {which}.",
    )


def eq29_beta() -> Finding:
    return Finding(
        id="paper-eq29-beta",
        claim="eq. (29): entry n of B_v is 1/(beta_n + |q~'_n|)",
        claim_latex=r"$B_v = \mathrm{diag}(\ldots, 1/(\beta_n + |\dot{\tilde q}_n|))$",
        equation="eq. (29)",
        method=READING,
        status=DOES_NOT_HOLD,
        residual="the last entry is printed 1/(beta_1 + |q~'_n|)",
        detail="A typo: the text says beta_i, i = 1..n, are per-joint constants. The "
        "tool uses beta_n; with the paper's beta_1 = beta_2 = 1 (eq. 31) it makes no "
        "difference to its simulations.",
    )


def section_3_1_gains() -> Finding:
    return Finding(
        id="paper-section3.1-gains",
        claim="the gain condition of section 3.1 ('symmetric asymptotically stable matrices') "
        "is the one the PD+ result needs",
        claim_latex=r"$K_p, K_v$ 'symmetric asymptotically stable'",
        equation="section 3.1",
        method=READING,
        status=DOES_NOT_HOLD,
        residual="an asymptotically stable (Hurwitz) matrix has eigenvalues with negative "
        "real part; the PD+ result needs Kp, Kv symmetric positive definite",
        detail="Read as 'symmetric positive definite', which is what eq. (5) with "
        "positive diagonal gains gives (obligations Kp-structure-linear, "
        "Kv-positive-definite-linear).",
    )


def lasalle() -> Finding:
    return Finding(
        id="paper-lasalle",
        claim="LaSalle's invariance principle gives asymptotic stability of the closed loop (12)",
        claim_latex=r"LaSalle on (12), $\Omega$ of (19)",
        equation="section 3.2, eq. (19)",
        method=CITED,
        status=DOES_NOT_HOLD,
        residual="for tracking, (12) depends on t through q_d(t): the system is "
        "non-autonomous and LaSalle's theorem (autonomous systems) does not apply",
        detail="It applies to regulation (constant q_d: (12) is autonomous). For "
        "tracking, asymptotic convergence needs a result for time-varying systems: "
        "Matrosov's theorem [Paden and Panja, 1988] for the linear law, [Kelly and "
        "Carelli, 1996] for the nonlinear one. See 'Scope' in this report.",
    )


def saturation(laws: ControlLaws) -> Finding:
    """Bounded nonlinear gains bound the feedback, not the torque: the feedforward grows with dq."""
    dyn = laws.dynamics
    tv = dyn.variables
    law = laws.nonlinear
    sym = laws.symbols
    grows = not tv.is_zero(dyn.coriolis_matrix * sp.Matrix(sym.dq_d))
    bounded_terms = (
        "M and G are bounded (trig polynomials: every joint is revolute)"
        if all(tv.revolute)
        else "M and G may grow with a prismatic joint's q"
    )
    p = shapes.feedback_supremum(law.kp_shape)
    v = shapes.feedback_supremum(law.kv_shape) if law.kv_argument == "de" else None
    if p.bounded and v is not None and v.bounded:
        bound = p.value * sp.Symbol("kp_i") + v.value * sp.Symbol("kv_i")
        fb = f"The feedback is bounded: |tau_fb,i| < {sp.sstr(bound)}."
    else:
        fb = "The feedback itself is not shown bounded (see feedback-bound-nonlinear)."
    limits = ""
    if (
        dyn.spec.torque_limits is not None
        and law.gains is not None
        and p.bounded
        and v
        and v.bounded
    ):
        over = [
            i + 1
            for i in range(dyn.ndof)
            if law.gains.kp[i] * p.value + law.gains.kv[i] * v.value
            > dyn.spec.resolved.torque_limits[i]
        ]
        limits = (
            f" The feedback bound exceeds the spec's torque limit at joints {over}."
            if over
            else " The feedback bound is within the spec's torque limits."
        )
    fields = dict(
        id="paper-saturation",
        claim="the nonlinear PD+ law (6) with gains (29) keeps the total torque bounded "
        "(prevents saturation)",
        claim_latex=r"$\tau$ of (6) bounded",
        equation="abstract, section 2.3",
        method=BOUND,
    )
    if grows:
        return Finding(
            status=DOES_NOT_HOLD,
            **fields,
            residual="C(q, dq) dq_d is linear in dq and not identically zero: "
            "|tau| -> oo as |dq| -> oo",
            detail=f"{fb} Both laws add the same feedforward M(q) ddq_d + C(q, dq) dq_d + G(q) "
            f"on top: {bounded_terms}, but "
            "C(q, dq) dq_d grows with dq for a moving q_d, so no torque bound follows for "
            f"either law; a bound on the feedback is all the gains (29) give.{limits}",
        )
    return Finding(
        status=HOLDS if p.bounded and v is not None and v.bounded else DOES_NOT_HOLD,
        **fields,
        detail=f"{fb} C(q, dq) dq_d vanishes identically here, so the total torque is "
        "bounded by the feedback bound plus sup |M(q) ddq_d + G(q)| for a bounded ddq_d."
        f"{limits}",
    )


def property_3() -> Finding:
    return Finding(
        id="paper-property3",
        claim="'Property 3' (used for C in section 4.1) is stated in section 2.2",
        claim_latex="Property 3 exists",
        equation="section 4.1, eq. (23)",
        method=READING,
        status=DOES_NOT_HOLD,
        residual="section 2.2 states Properties 1 and 2 only",
        detail="Presumably Property 2 (Christoffel form, eq. 2-3) is meant; eq. (23)-(24) "
        "agree with it (see the reference comparison).",
    )
