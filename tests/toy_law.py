"""A control law defined outside the tool, for the tests that the laws are an open set.

`toy_pd`: tau = -Kp e - Kv de + M(q) ddq_d + G(q), PD+ without the Coriolis feed-forward (on
the one-link arm, C = 0 and no friction: the linear PD+ law itself). Its simulation defaults
are the linear PD+ gains.
"""

from __future__ import annotations

import sympy as sp

from pdcodegen.control.gain_shapes import GAIN_SHAPES
from pdcodegen.control.law import ControlLaw, InverseDynamicsTerm, LawContext, LawTexts

TOY = "toy_pd"


def toy_law(ctx: LawContext, offset: int = 0) -> ControlLaw:
    """tau = -Kp e - Kv de + M(q) ddq_d + G(q) (+ `offset`, to make its own claim false)."""
    sym = ctx.symbols
    kp, kv = sp.diag(*sym.kp), sp.diag(*sym.kv)
    e, de = ctx.error, ctx.error_rate
    constant = GAIN_SHAPES["constant"]
    return ControlLaw(
        name=TOY,
        function=TOY,
        family="toy",
        texts=LawTexts(
            title="toy PD",
            equation="this test",
            doc="A test's law: tau = -Kp e - Kv de + M(q) ddq_d + G(q).",
            claim="the generated toy_pd computes -Kp e - Kv de + M(q) ddq_d + G(q)",
            claim_latex=r"$\tau = -K_p e - K_v\dot e + M\ddot q_d + G$",
            model_term="M(q) ddq_d + G(q)",
        ),
        arguments=("q", "dq", "q_d", "dq_d", "ddq_d", "kp", "kv"),
        gain_arguments=("kp", "kv"),
        feedback=-kp * e - kv * de + sp.Matrix([offset] * ctx.model.ndof),
        feedback_terms=(kp * e, kv * de),
        model_term=InverseDynamicsTerm(
            acceleration=sp.Matrix(sym.ddq_d), rate=None, friction_at=None
        ),
        kp_shape=constant,
        kv_shape=constant,
        kv_argument="de",
        kp_matrix=kp,
        kv_matrix=kv,
        gains=None,
        default_gains=lambda linear, mass_diagonal: dict(linear),
        default_gains_from="linear",
        default_gains_text="the linear PD+ gains",
    )
