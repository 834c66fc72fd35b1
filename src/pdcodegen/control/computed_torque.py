"""Computed torque (inverse dynamics): tau = M(q)(ddq_d - Kv de - Kp e) + C(q, dq) dq + G(q).

The law every control engineer compares PD+ with: it cancels the model exactly, so the closed
loop is ddot e + Kv de + Kp e = 0 for every robot (obligation closed-loop-computed_torque) and
each joint's error decays exponentially for positive gains. It needs the whole model at the
actual state q, dq (PD+ needs it only along q_d): its sensitivity to a wrong model is what the
simulation's mismatch scenario shows. With friction fed forward it adds F(dq), the plant's
friction at the actual velocity. Gains in 1/s^2 and 1/s: `controller.computed_torque: {kp, kv}`;
without them the simulation uses the linear PD+ gains over M_ii at the start (`default_gains`).
"""

from __future__ import annotations

import sympy as sp

from . import pdplus
from .gain_shapes import GAIN_SHAPES
from .law import ControlLaw, InverseDynamicsTerm, LawContext, LawTexts

NAME = "computed_torque"
SIGNIFICANT = 3  # digits of the default gains: a number a user can read back and type in


def build(ctx: LawContext) -> ControlLaw:
    sym = ctx.symbols
    e, de = ctx.error, ctx.error_rate
    kp, kv = sp.diag(*sym.kp), sp.diag(*sym.kv)
    ddq_d = sp.Matrix(sym.ddq_d)
    acceleration = ddq_d - kv * de - kp * e
    friction = " + F(dq)" if ctx.friction_feedforward else ""
    constant = GAIN_SHAPES["constant"]
    texts = LawTexts(
        title="computed torque",
        equation="inverse dynamics (Spong, Hutchinson and Vidyasagar 2006, sec. 9.3)",
        doc="Computed torque (inverse dynamics): tau = M(q) a + C(q, dq) dq + G(q)"
        + friction
        + ", a = ddq_d - Kv de - Kp e, e = q - q_d, de = dq - dq_d; kp, kv > 0 (1/s^2, 1/s).",
        claim="the generated computed_torque computes M(q) a + C(q, dq) dq + G(q)"
        + friction
        + " with a = ddq_d - Kv de - Kp e",
        claim_latex=r"$\tau = M(q)(\ddot q_d - K_v\dot e - K_p e) + C(q,\dot q)\dot q + G(q)"
        + (r" + F(\dot q)" if friction else "")
        + "$",
        model_term="M(q) a + C(q, dq) dq + G(q)" + friction,
        gains_text="constant diagonal gains $K_p$ (1/s^2) and $K_v$ (1/s)",
        scope="Computed torque: the closed loop e'' + Kv e' + Kp e = 0 for every symmetric M, "
        "every C and G" + (" and the plant's friction, fed forward" if friction else "")
        + ", and each joint's exponential convergence for positive gains. Both need the model "
        "the law cancels to be the plant's; with a wrong model nothing here bounds the error.",
    )
    return ControlLaw(
        name=NAME,
        function=NAME,
        family=NAME,
        texts=texts,
        arguments=("q", "dq", "q_d", "dq_d", "ddq_d", "kp", "kv"),
        gain_arguments=("kp", "kv"),
        feedback=sp.zeros(ctx.model.ndof, 1),
        feedback_terms=(),
        model_term=InverseDynamicsTerm(
            acceleration=acceleration,
            rate=ctx.dq,
            friction_at=ctx.friction_ff(ctx.dq),
            acceleration_terms=(ddq_d, kv * de, kp * e),
        ),
        kp_shape=constant,
        kv_shape=constant,
        kv_argument="de",
        kp_matrix=kp,
        kv_matrix=kv,
        gains=ctx.spec.resolved.controllers.get(NAME),
        default_gains=default_gains,
        default_gains_from=pdplus.LINEAR,
        default_gains_text="the linear PD+ gains over M_ii at the start, kp_i / M_ii(q0), "
        f"kv_i / M_ii(q0), to {SIGNIFICANT} significant digits: the same stiffness and damping "
        "per joint at q0",
    )


def default_gains(linear: dict, mass_diagonal) -> dict:
    """kp_i / M_ii(q0), kv_i / M_ii(q0) from the linear PD+ gains: near q0 both loops then have
    the same natural frequency per joint (M_ii e'' + kv_i e' + kp_i e ~ 0)."""

    def scaled(values):
        return tuple(
            float(f"{v / m:.{SIGNIFICANT}g}") for v, m in zip(values, mass_diagonal, strict=True)
        )

    return {"kp": scaled(linear["kp"]), "kv": scaled(linear["kv"])}
