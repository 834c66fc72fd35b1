"""Gain shapes k(x) = K * shape(x, a) for the nonlinear PD+ law, eq. (28)-(29).

A shape is pluggable: register a new `GainShape` in `GAIN_SHAPES` and the proof stage checks
it with the same obligations (Lemma 1, positivity, boundedness) as the built-in ones.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp


@dataclass(frozen=True)
class GainShape:
    """A per-joint gain k(x) = gain * factor(x, a), with `a` the shape's parameter (alpha/beta)."""

    name: str
    description: str
    factor: Callable[[sp.Expr, sp.Expr], sp.Expr]
    uses_parameter: bool

    def gain(self, x: sp.Expr, gain: sp.Expr, a: sp.Expr) -> sp.Expr:
        return gain * self.factor(x, a)


GAIN_SHAPES: dict[str, GainShape] = {
    "constant": GainShape(
        name="constant",
        description="k(x) = K (linear PD+, eq. 5)",
        factor=lambda x, a: sp.Integer(1),
        uses_parameter=False,
    ),
    "inverse_abs": GainShape(
        name="inverse_abs",
        description="k(x) = K / (a + |x|) (the paper's B_p, B_v of eq. 29)",
        factor=lambda x, a: 1 / (a + sp.Abs(x)),
        uses_parameter=True,
    ),
}
