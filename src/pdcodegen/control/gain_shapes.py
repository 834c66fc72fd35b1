"""Gain shapes k(x) = K * shape(x, a) for the nonlinear PD+ law, eq. (28)-(29), and their integrals.

A shape is pluggable: register a new `GainShape` in `GAIN_SHAPES` and the proof stage checks
it with the same obligations (Lemma 1, positivity, boundedness) as the built-in ones. The closed
form of eq. (14)'s integral int_0^x s k(s) ds lives here (`integral`): the proof stage checks it
(`prove.shapes.integral`: derivative, under a call budget) and the simulation evaluates the PD+
Lyapunov function with it, so the V plotted is the V proven non-increasing.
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


# the generic symbols of a shape's integral: every result holds for all K > 0, a > 0, and each
# half-line is written with a positive u, so |x| becomes u or -u exactly
U = sp.Symbol("u", positive=True)
GAIN = sp.Symbol("K", positive=True)
PARAM = sp.Symbol("a", positive=True)
_S = sp.Symbol("s", positive=True)


@dataclass(frozen=True)
class ShapeIntegral:
    """Closed form of eq. (14)'s integral on both half-lines, whether they agree (an even
    integral) and whether d/dx gives x k(x) (`prove.shapes.integral` checks it)."""

    positive_branch: sp.Expr  # F_+(u) = int_0^u s k(s) ds
    negative_branch: sp.Expr  # F_-(u) = int_0^u s k(-s) ds
    even: bool  # F_+ = F_-
    derivative_checked: bool = False  # F_+'(u) = u k(u) and F_-'(u) = u k(-u), exactly

    def at(self, x: sp.Expr, gain: sp.Expr, parameter: sp.Expr) -> sp.Expr:
        """int_0^x s k(s) ds for a real x, with the shape's K and a replaced."""
        values = {GAIN: gain, PARAM: parameter}
        plus = self.positive_branch.xreplace(values)
        minus = self.negative_branch.xreplace(values)
        if self.even:
            return plus.xreplace({U: sp.Abs(x)})
        return sp.Piecewise((plus.xreplace({U: x}), x >= 0), (minus.xreplace({U: -x}), True))


def generic_gain(shape: GainShape, x: sp.Expr) -> sp.Expr:
    """k(x) with the generic positive K and a."""
    return shape.gain(x, GAIN, PARAM)


def tidy(expr: sp.Expr) -> sp.Expr:
    """Split logarithms and take out common factors: K(u + a log(a) - a log(a + u))."""
    return sp.factor_terms(sp.expand(sp.expand_log(expr, force=True)))


def integral(shape: GainShape) -> ShapeIntegral:
    """The closed form of int_0^x s k(s) ds on both half-lines (unchecked: see the docstring).

    SymPy's integrate has no bound of its own: a caller that takes shapes from a spec bounds the
    call (`prove.budget.call_budget`)."""
    plus = tidy(sp.integrate(_S * generic_gain(shape, _S), (_S, 0, U)))
    minus = tidy(sp.integrate(_S * generic_gain(shape, -_S), (_S, 0, U)))
    return ShapeIntegral(plus, minus, even=sp.simplify(plus - minus) == 0)
