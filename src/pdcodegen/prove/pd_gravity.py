"""PD + gravity's obligations (Takegaki-Arimoto): V' = -dq^T Kv dq, then LaSalle, for constant q_d.

Registered for the family `control.pd_gravity.NAME`. Both are general lemmas over the generic
model of `lemmas` (any symmetric M with its Christoffel C, any G, the plant's friction f):

- along the closed loop with q_d constant, V = 1/2 dq^T M dq + 1/2 e^T Kp e has
  V' = -dq^T Kv dq - dq^T f (the skew-symmetry of dM/dt - 2C removes the rest);
- LaSalle: where V' = 0, dq = 0, so C dq = 0 and f = F(0) = 0; an invariant set there has
  ddq = 0 too, and the loop leaves M ddq = -Kp e, so e = 0: the equilibrium q = q_d, dq = 0 is
  the only one, and asymptotically stable.

What this does not give: tracking. The law has no feed-forward of the desired motion; for a
moving q_d, V' has terms in dq_d of either sign. The simulation of the spec's trajectory shows it.
"""

from __future__ import annotations

import sympy as sp

from ..control import pd_gravity
from ..control.law import ControlLaw
from . import lemmas
from .laws import GENERIC, LawProofs, register
from .records import EXACT, LEMMA, PROVEN, REFUTED, Obligation, printed


def _friction(p: LawProofs) -> sp.Matrix:
    n = p.generic.n
    if not p.laws.model.chain.has_friction:
        return sp.zeros(n, 1)
    return sp.Matrix(lemmas.friction_symbols(n, False)[0])


def lyapunov_residual(p: LawProofs, law: ControlLaw) -> sp.Expr:
    """V' + dq^T Kv dq + dq^T f along the loop, V = 1/2 dq^T M dq + 1/2 e^T Kp e, q_d const."""
    model = p.generic
    n = model.n
    dq = model.dq
    e = p.laws.error
    f = _friction(p)
    kp, kv = law.kp_matrix, law.kv_matrix
    tau = law.feedback + model.gravity  # the law: its feedback plus G(q)
    terms = []
    for i in range(n):
        # dq^T M ddq with M ddq = tau - C dq - G - f
        terms += [dq[i] * tau[i], -dq[i] * model.gravity[i], -dq[i] * f[i]]
        for j in range(n):
            terms += [-dq[i] * dq[j] * t for t in model.coriolis_terms(i, j)]
            terms += [dq[i] * dq[j] * t for t in model.mdot_terms(i, j, sp.Rational(1, 2))]
        terms += [(kp * e)[i] * dq[i]]  # d/dt 1/2 e^T Kp e, de/dt = dq for constant q_d
        terms += [dq[i] * (kv * sp.Matrix(dq))[i], dq[i] * f[i]]  # + dq^T Kv dq + dq^T f
    return sp.Add(*(sp.expand(t) for t in terms))


def lyapunov(p: LawProofs, law: ControlLaw) -> Obligation:
    friction = p.laws.model.chain.has_friction
    extra = " - dq^T F(dq)" if friction else ""
    residual = lyapunov_residual(p, law)
    fields = dict(
        id=f"lyapunov-{law.name}",
        claim=f"{law.name} law, constant q_d: V' = -dq^T Kv dq{extra} along the closed loop, "
        "V = 1/2 dq^T M dq + 1/2 e^T Kp e",
        claim_latex=r"$V = \tfrac12\dot q^\top M\dot q + \tfrac12 e^\top K_p e,\quad "
        r"\dot V = -\dot q^\top K_v\dot q" + (r" - \dot q^\top F(\dot q)" if friction else "")
        + "$",
        equation=law.equation,
        method=EXACT,
    )
    detail = (
        "V' by the chain rule along the closed loop M ddq + C dq + G"
        + (" + F(dq)" if friction else "")
        + " = -Kp e - Kv dq + G with dq_d = 0, for every q, dq, q_d and every positive gain; "
        "residual V' + dq^T Kv dq"
        + (" + dq^T F(dq) (f_i = F_i(dq_i); its sign: friction-dissipative)" if friction else "")
        + ". "
        + GENERIC.format(n=p.generic.n)
        + " This is regulation: for a moving q_d the law has no feed-forward and nothing here "
        "claims that it tracks (the simulation shows the lag)."
    )
    if residual != 0:
        shown = printed(residual, p.names)
        return Obligation(status=REFUTED, residual=shown.text, residual_latex=shown.latex,
                          detail=detail, **fields)  # fmt: skip
    return Obligation(status=PROVEN, detail=detail, **fields)


def lasalle(p: LawProofs, law: ControlLaw) -> Obligation:
    """Where V' = 0 (dq = 0), the closed loop leaves M ddq = -Kp e: invariance forces e = 0."""
    model = p.generic
    n = model.n
    rest = {v: 0 for v in model.dq}
    chain = p.laws.model.chain
    x = sp.Symbol("x", real=True)
    # F_i(0) = 0 for every joint's friction model, so f vanishes with dq
    friction_zero = all(sp.sympify(j.friction(x)).subs(x, 0) == 0 for j in chain.joints)
    coriolis_at_rest = all(
        sp.Add(*model.coriolis_terms(i, j)).xreplace(rest) == 0 for i in range(n) for j in range(n)
    )
    # M ddq at dq = 0 is the law's torque minus G: what is left must vanish on an invariant set
    force = (law.feedback + model.gravity - model.gravity).xreplace(rest)
    e = sp.symbols(f"e_1:{n + 1}", real=True)
    force = force.xreplace(
        {p.laws.model.q[i]: e[i] + p.laws.symbols.q_d[i] for i in range(n)}
    ).applyfunc(sp.expand)
    solutions = sp.solve(list(force), e, dict=True)
    only_zero = solutions == [dict.fromkeys(e, 0)]
    fields = dict(
        id=f"lasalle-{law.name}",
        claim=f"{law.name} law, constant q_d: q -> q_d, dq -> 0 (LaSalle's invariance principle)",
        claim_latex=r"$\{\dot V = 0\}$ invariant $\Rightarrow e = 0,\ \dot q = 0$",
        equation=law.equation,
        method=LEMMA,
    )
    detail = (
        f"V' = 0 needs dq = 0 (lyapunov-{law.name}, Kv > 0; friction only adds -dq^T F(dq) "
        "<= 0). At dq = 0, C(q, dq) dq = 0 (checked: every Christoffel term carries a rate)"
        + (" and F(0) = 0 (checked for every joint's friction model)" if chain.has_friction
           else "")  # fmt: skip
        + "; a solution staying in that set has ddq = 0, and the closed loop leaves "
        "M ddq = -Kp e, whose only root is e = 0 (solved symbolically, Kp diagonal with "
        "kp_i > 0). So the largest invariant set in {V' = 0} is the equilibrium q = q_d, "
        "dq = 0, which is asymptotically stable (Barbashin-Krasovskii-LaSalle); globally, "
        "as V is radially unbounded, where M(q) >= mu I > 0 for all q (every arm of revolute "
        "joints: M is continuous and periodic in q). What LaSalle adds to V' <= 0: "
        "convergence of e, not only boundedness; it says nothing about the rate and nothing "
        "for a moving q_d."
    )
    if not (friction_zero and coriolis_at_rest and only_zero):
        return Obligation(status=REFUTED, residual="the invariant set is not the equilibrium",
                          detail=detail, **fields)  # fmt: skip
    return Obligation(status=PROVEN, detail=detail, **fields)


def _second(p: LawProofs, law: ControlLaw) -> list:
    return [
        (f"lyapunov-{law.name}", lambda: lyapunov(p, law)),
        (f"lasalle-{law.name}", lambda: lasalle(p, law)),
    ]


register(pd_gravity.NAME, lambda p, law: [], _second)
