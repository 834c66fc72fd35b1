"""Computed torque's obligations: the closed loop is e'' + Kv e' + Kp e = 0, which is Hurwitz.

Registered for the family `control.computed_torque.NAME`. The closed loop is a general lemma
over the generic model of `lemmas` (any symmetric M, any C and G, the plant's friction f): the
law's M a + C dq + G (+ F(dq)) cancels the plant's, leaving M (e'' + Kv e' + Kp e) = 0 (or
-F(dq) when friction is not fed forward), and M > 0 (M-positive-definite) divides it out.
Each joint then obeys e_i'' + kv_i e_i' + kp_i e_i = 0, whose roots have negative real parts for
every kv_i, kp_i > 0: exponential convergence.
"""

from __future__ import annotations

import sympy as sp

from ..control import computed_torque
from ..control.law import ControlLaw
from . import lemmas
from .laws import GENERIC, LawProofs, _generic_identity, register
from .records import LEMMA, NOT_PROVEN, PROVEN, REFUTED, Obligation


def closed_loop_residual(p: LawProofs, law: ControlLaw) -> sp.Matrix:
    """(tau - C dq - G - f) - M (ddq_d - Kv de - Kp e) - (the right side), generic M, C, G.

    M ddq from the plant M ddq + C dq + G + f = tau, tau the law's; minus M a, a = ddq_d - Kv de
    - Kp e, that is M (e'' + Kv de + Kp e); the right side is 0 with friction fed forward (the
    law adds the plant's own F(dq)), -f without."""
    laws, model = p.laws, p.generic
    n = model.n
    c = sp.Matrix(n, n, lambda i, j: sp.Symbol(f"c_{i + 1}_{j + 1}", real=True))
    m, g = model.mass, model.gravity
    dq = sp.Matrix(model.dq)
    a = law.model_term.acceleration
    has_friction = laws.model.chain.has_friction
    f = sp.Matrix(lemmas.friction_symbols(n, False)[0]) if has_friction else sp.zeros(n, 1)
    fed = f if law.model_term.friction_at is not None and has_friction else sp.zeros(n, 1)
    tau = m * a + c * dq + g + fed
    right = fed - f  # M (e'' + Kv e' + Kp e) = -f + what the law feeds forward
    return (tau - c * dq - g - f - m * a - right).applyfunc(sp.expand)


def closed_loop(p: LawProofs, law: ControlLaw) -> Obligation:
    friction = p.laws.model.chain.has_friction
    compensated = law.model_term.friction_at is not None
    tail = "" if not friction or compensated else " = -M^-1 F(dq)"
    return _generic_identity(
        closed_loop_residual(p, law),
        p.names,
        id=f"closed-loop-{law.name}",
        claim=f"{law.name} law: closed loop e'' + Kv e' + Kp e = 0{tail} for every robot",
        claim_latex=r"$\ddot e + K_v\dot e + K_p e = 0$"
        if not tail
        else r"$\ddot e + K_v\dot e + K_p e = -M^{-1}F(\dot q)$",
        equation=law.equation,
        detail="M ddq from (1) with tau of the law, minus M a (a = ddq_d - Kv de - Kp e), "
        "against the right side; e = q - q_d, de = dq - dq_d; for every M, C, G (free symbols "
        "m_ij, c_ij, g_i), so for this robot's through kernel-computed_torque. M is "
        "invertible (M-positive-definite), so M (e'' + Kv e' + Kp e) = 0 gives the claim."
        + (
            " The plant's friction F(dq) (f_i) is fed forward at the same velocity, so it "
            "cancels."
            if friction and compensated
            else ""
        )
        + (
            " Friction is not fed forward (controller.friction_feedforward: false): it stays "
            "as a disturbance."
            if tail
            else ""
        )
        + " "
        + GENERIC.format(n=p.generic.n).split(": SymPy")[0]
        + ".",
    )


def exponential(p: LawProofs, law: ControlLaw) -> Obligation:
    """s^2 + kv s + kp has both roots in the open left half-plane for kv, kp > 0."""
    s = sp.Symbol("s")
    kp, kv = sp.Symbol("kp", positive=True), sp.Symbol("kv", positive=True)
    roots = list(sp.roots(s**2 + kv * s + kp, s, multiple=True))
    # Vieta: sum -kv < 0 and product kp > 0; real roots are then both negative, complex ones
    # have real part -kv / 2 < 0
    vieta = sp.simplify(sum(roots) + kv) == 0 and sp.simplify(sp.prod(roots) - kp) == 0
    signs = (-kv).is_negative and kp.is_positive
    fields = dict(
        id=f"exponential-{law.name}",
        claim=f"{law.name} law: e -> 0 exponentially for every kp_i, kv_i > 0",
        claim_latex=r"$s^2 + k_{v,i}s + k_{p,i}$ Hurwitz: $|e(t)| \le c\,e^{-\lambda t}$",
        equation=law.equation,
        method=LEMMA,
    )
    detail = (
        "With diagonal Kp, Kv the closed loop of closed-loop-" + law.name + " decouples into "
        "e_i'' + kv_i e_i' + kp_i e_i = 0. Its characteristic roots "
        + ", ".join(sp.sstr(r) for r in roots)
        + " have sum -kv_i < 0 and product kp_i > 0 (checked symbolically): real roots are "
        "then both negative and complex ones have real part -kv_i / 2 < 0 (Routh-Hurwitz for "
        "degree 2). So every joint's error decays like exp(-lambda_i t), lambda_i = kv_i / 2 "
        "when kv_i^2 <= 4 kp_i, else (kv_i - sqrt(kv_i^2 - 4 kp_i)) / 2. This needs the model "
        "the law cancels to be the plant's: with a wrong model the loop is not this linear one "
        "(the simulation's mismatch scenario shows it)."
    )
    if p.laws.model.chain.has_friction and law.model_term.friction_at is None:
        return Obligation(
            status=NOT_PROVEN,
            detail=detail + " Not proven for this spec: friction is not fed forward, so the "
            "closed loop has the disturbance -M^-1 F(dq) (closed-loop-" + law.name + ").",
            **fields,
        )
    if not (vieta and signs):
        return Obligation(status=REFUTED, residual="Vieta's relations failed", detail=detail,
                          **fields)  # fmt: skip
    return Obligation(status=PROVEN, detail=detail, **fields)


def _first(p: LawProofs, law: ControlLaw) -> list:
    return [(f"closed-loop-{law.name}", lambda: closed_loop(p, law))]


def _second(p: LawProofs, law: ControlLaw) -> list:
    return [(f"exponential-{law.name}", lambda: exponential(p, law))]


register(computed_torque.NAME, _first, _second)
