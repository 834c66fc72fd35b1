"""The closed form of eq. (14)'s integral int_0^x s k(s) ds of a gain shape, both half-lines.

The control stage owns it because two later stages use it: the proof stage checks it
(`prove.shapes.integral`: the derivative, under a call budget) and the simulation evaluates the
PD+ Lyapunov function with it (`simulate.lyapunov`), so the V plotted is the V proven
non-increasing. Moved here from prove/shapes.py, which imports it.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..call_budget import call_budget
from .gain_shapes import GainShape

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


@call_budget("the integral of a gain shape")
def integral(shape: GainShape) -> ShapeIntegral:
    """The closed form of int_0^x s k(s) ds on both half-lines (unchecked: see the docstring).

    SymPy's integrate has no bound of its own: the call is bounded by a count of Python calls
    (`call_budget`), for every stage that integrates a spec's shape."""
    plus = tidy(sp.integrate(_S * generic_gain(shape, _S), (_S, 0, U)))
    minus = tidy(sp.integrate(_S * generic_gain(shape, -_S), (_S, 0, U)))
    return ShapeIntegral(plus, minus, even=sp.simplify(plus - minus) == 0)
