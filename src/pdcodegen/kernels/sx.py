"""SymPy expressions into CasADi SX: the one translation both back ends print from."""

from __future__ import annotations

import casadi as ca
import sympy as sp

_UNARY = {
    sp.sin: ca.sin,
    sp.cos: ca.cos,
    sp.tan: ca.tan,
    sp.exp: ca.exp,
    sp.tanh: ca.tanh,
    sp.atan: ca.atan,
    sp.Abs: ca.fabs,
}


class SympyToSX:
    """Translate expressions in q, s_i, c_i, dq and the laws' symbols into CasADi SX."""

    def __init__(self, symbols: dict[sp.Symbol, ca.SX]):
        self.symbols = symbols
        self._memo: dict[sp.Expr, ca.SX] = {}

    def __call__(self, expr: sp.Expr) -> ca.SX:
        expr = sp.sympify(expr)
        if expr not in self._memo:
            self._memo[expr] = self._translate(expr)
        return self._memo[expr]

    def matrix(self, m: sp.Matrix) -> list[list[ca.SX]]:
        return [[self(m[i, j]) for j in range(m.cols)] for i in range(m.rows)]

    def _translate(self, expr: sp.Expr) -> ca.SX:
        if expr.is_number:
            # one rounding from the exact value, whatever mix of rationals, roots and pi it is
            return ca.SX(float(sp.N(expr, 40)))
        if expr.is_Symbol:
            if expr not in self.symbols:
                raise ValueError(f"symbol {expr} has no run-time input in the generated code")
            return self.symbols[expr]
        if expr.is_Add:
            number, terms = expr.as_coeff_Add()
            total = self(number) if number != 0 else None
            for term in sp.Add.make_args(terms):
                total = self(term) if total is None else total + self(term)
            return total
        if expr.is_Mul:
            numbers = [a for a in expr.args if a.is_number]
            factors = [a for a in expr.args if not a.is_number]
            product = self(factors[0])
            for f in factors[1:]:
                product = product * self(f)
            coefficient = sp.Mul(*numbers)
            if coefficient == 1:
                return product
            if coefficient == -1:
                return -product
            return self(coefficient) * product
        if expr.is_Pow:
            base, exponent = expr.args
            if exponent.is_Integer:
                return self(base) ** int(exponent)
            if exponent == sp.Rational(1, 2):
                return ca.sqrt(self(base))
            if exponent == sp.Rational(-1, 2):
                return 1 / ca.sqrt(self(base))
            raise ValueError(f"cannot generate code for the power {expr}")
        if expr.func in _UNARY:
            return _UNARY[expr.func](self(expr.args[0]))
        raise ValueError(f"cannot generate code for {expr.func.__name__} in {expr}")


def dense(elements: list) -> ca.SX:
    return ca.densify(ca.vertcat(*[sx(e) for e in elements]))


def row_major(m: list[list[ca.SX]]) -> ca.SX:
    return dense([e for row in m for e in row])


def function(name: str, inputs: list[tuple], outputs: list[tuple]) -> ca.Function:
    """A CSE-d Function of (Port, SX) pairs, named by the ports."""
    return ca.Function(
        name,
        [x for _, x in inputs],
        [y for _, y in outputs],
        [p.name for p, _ in inputs],
        [p.name for p, _ in outputs],
        {"cse": True},
    )


def pivot_divide(a, pivot):
    """a / pivot, NaN when the pivot is a structural zero.

    CasADi folds x / 0 into the constant +inf whatever x is (also for x < 0 and x = 0), so a
    robot whose M is singular for every q (a massless link, coincident axes) would get
    accelerations of +inf, wrong in sign and where 0/0 is meant. The accelerations are undefined
    there: NaN, the IEEE value for that, which propagates through the back-substitution."""
    if (
        isinstance(pivot, int | float)
        and pivot == 0
        or isinstance(pivot, ca.SX)
        and pivot.is_zero()
    ):
        return ca.SX(float("nan"))
    return sx(a) / pivot


def sx(value) -> ca.SX:
    return ca.SX(value) if isinstance(value, int | float) else value


