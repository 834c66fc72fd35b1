"""What the stability argument needs of a gain shape k(x) = K factor(x, a): Lemma 1, eq. (9)-(11).

Every result holds for all K > 0, a > 0 (generic positive symbols). The real line is split at 0
and each half is written with a positive variable u, so |x| becomes u or -u exactly:
F_+(u) = int_0^u s k(s) ds is the integral of eq. (14) at x = u, and F_-(u) = int_0^u s k(-s) ds
the one at x = -u. Counterexamples are searched on a fixed grid of u at K = a = 1, so they are
exact numbers a reader can check.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import sympy as sp

from ..control.gain_shapes import GainShape
from ..control.shape_integral import GAIN, PARAM, ShapeIntegral, U, generic_gain
from ..control.shape_integral import integral as closed_form_integral
from .budget import call_budget

_GRID = tuple(sp.Rational(2) ** k for k in range(-6, 11)) + (sp.Rational(3, 2), sp.Rational(3))


def gain(shape: GainShape, x: sp.Expr) -> sp.Expr:
    return generic_gain(shape, x)


@call_budget("the integral of a gain shape")
def integral(shape: GainShape) -> ShapeIntegral:
    """The control stage's closed form (`control.shape_integral.integral`), checked: its derivative
    is x k(x) on both half-lines, exactly."""
    closed = closed_form_integral(shape)
    plus, minus = closed.positive_branch, closed.negative_branch
    checked = (
        sp.simplify(sp.diff(plus, U) - U * gain(shape, U)) == 0
        and sp.simplify(sp.diff(minus, U) - U * gain(shape, -U)) == 0
    )
    return replace(closed, derivative_checked=checked)


def _negative_at(expr: sp.Expr) -> sp.Expr | None:
    """The first grid point u where expr (K = a = 1) is <= 0, else None."""
    at_one = expr.xreplace({GAIN: 1, PARAM: 1})
    for u in _GRID:
        value = sp.N(at_one.xreplace({U: u}), 30)
        if value.is_real and value <= 0:
            return u
    return None


@dataclass(frozen=True)
class Verdict:
    status: str  # proven | refuted | not proven (for the claim as asked)
    reason: str


@call_budget("Lemma 1 for a gain shape")
def lemma1(shape: GainShape, result: ShapeIntegral) -> Verdict:
    """(10) F(x) > 0 for x != 0 and (11) F(x) -> oo as |x| -> oo, on both half-lines."""
    reasons, refuted, unknown = [], False, False
    for side, branch, k in (
        ("x > 0", result.positive_branch, gain(shape, U)),
        ("x < 0", result.negative_branch, gain(shape, -U)),
    ):
        sign = "" if side == "x > 0" else "-"
        if (U * k).is_positive:
            reasons.append(f"{side}: F(0) = 0 and dF/du = u k({sign}u) > 0, so F > 0")
        else:
            bad = _negative_at(branch)
            if bad is not None:
                value = sp.nsimplify(branch.xreplace({GAIN: 1, PARAM: 1, U: bad}))
                reasons.append(
                    f"(10) fails: at x = {sign}{bad}, K = a = 1 the integral is "
                    f"{sp.sstr(value)} = {sp.N(value, 6)} <= 0"
                )
                refuted = True
            else:
                reasons.append(f"{side}: sign of k not decided and no counterexample on the grid")
                unknown = True
        limit = sp.limit(branch, U, sp.oo)
        if limit == sp.oo:
            reasons.append(f"{side}: F -> oo as |x| -> oo")
        elif limit.is_finite or limit == -sp.oo:
            reasons.append(f"(11) fails: as x -> {sign}oo the integral tends to {sp.sstr(limit)}")
            refuted = True
        else:
            reasons.append(f"{side}: limit at infinity not decided ({sp.sstr(limit)})")
            unknown = True
    status = "refuted" if refuted else ("not proven" if unknown else "proven")
    return Verdict(status, "; ".join(reasons))


@call_budget("the positivity of a gain shape")
def positive(shape: GainShape) -> Verdict:
    """k(x) > 0 for every real x (so a diagonal gain matrix of it is positive definite)."""
    parts = [gain(shape, U), gain(shape, -U), gain(shape, sp.Integer(0))]
    if all(p.is_positive for p in parts):
        return Verdict(
            "proven",
            f"k(x) = {sp.sstr(gain(shape, sp.Symbol('x', real=True)))} > 0 "
            "for x > 0, x < 0 and x = 0 (every K > 0, a > 0)",
        )
    for sign in (1, -1):
        bad = _negative_at(gain(shape, sign * U))
        if bad is not None:
            return Verdict("refuted", f"k({sign * bad}) <= 0 at K = a = 1")
    return Verdict("not proven", "sign of k(x) not decided")


@dataclass(frozen=True)
class Supremum:
    """sup over x of |x k(x)| / K: the feedback one gain can produce, in units of its gain K."""

    bounded: bool | None  # None: not decided
    value: sp.Expr | None  # the supremum when bounded
    attained: bool
    reason: str


def _times_gain(value: sp.Expr) -> str:
    """`value` K as one unambiguous expression: `K/100`, not `1/100 K`."""
    return sp.sstr(value * sp.Symbol("K", positive=True))


@call_budget("the supremum of a gain shape's feedback")
def feedback_supremum(shape: GainShape) -> Supremum:
    """h(u) = u k(+-u)/K for u > 0: increasing with a finite limit gives the (unattained) sup."""
    limits, increasing = [], True
    for sign in (1, -1):
        h = U * gain(shape, sign * U).xreplace({GAIN: 1})
        limits.append(sp.limit(h, U, sp.oo))
        slope = sp.factor(sp.together(sp.diff(h, U)))
        increasing = increasing and bool(slope.is_positive)
    if any(lim in (sp.oo, -sp.oo) for lim in limits):
        return Supremum(False, None, False, f"|x k(x)| -> oo as |x| -> oo (limits {limits})")
    if increasing and all(lim.is_finite for lim in limits):
        value = sp.Max(*limits)
        return Supremum(
            True,
            value,
            False,
            f"|x k(x)| is strictly increasing in |x| with limit {_times_gain(value)}: "
            "a supremum, not attained",
        )
    return Supremum(None, None, False, f"not decided (limits {limits})")


@dataclass(frozen=True)
class LowerBound:
    """inf over x of k(x): whether the gain is bounded away from zero."""

    bounded_away: bool | None
    infimum: sp.Expr | None
    reason: str


@call_budget("the lower bound of a gain shape")
def lower_bound(shape: GainShape) -> LowerBound:
    x = sp.Symbol("x", real=True)
    k = gain(shape, x)
    if not k.has(x):
        return LowerBound(True, k, f"k(x) = {sp.sstr(k)} is constant")
    limits = [sp.limit(gain(shape, sign * U), U, sp.oo) for sign in (1, -1)]
    if any(lim == 0 for lim in limits):
        return LowerBound(
            False,
            sp.Integer(0),
            f"k(x) -> 0 as |x| -> oo (limits {limits}): inf k = 0, not attained",
        )
    if all(lim.is_positive for lim in limits) and positive(shape).status == "proven":
        return LowerBound(
            True,
            None,
            f"k is continuous and positive with positive limits at +-oo ({limits}), so inf k > 0",
        )
    return LowerBound(None, None, f"not decided (limits {limits})")
