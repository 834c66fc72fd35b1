"""Text helpers both back ends' printers share (`c_printer`, `python_backend`)."""

from __future__ import annotations

import math

import casadi as ca

BINARY = {ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_MUL: "*", ca.OP_DIV: "/"}
# the math functions both languages name alike; |x| and max(x, y) are each language's own
MATH_CALLS = {
    ca.OP_SIN: "sin",
    ca.OP_COS: "cos",
    ca.OP_TAN: "tan",
    ca.OP_EXP: "exp",
    ca.OP_TANH: "tanh",
    ca.OP_ATAN: "atan",
    ca.OP_SQRT: "sqrt",
    ca.OP_POW: "pow",
    ca.OP_CONSTPOW: "pow",
}


def strip_parentheses(expr: str) -> str:
    """Drop one pair of outer parentheses when they enclose the whole expression."""
    if not (expr.startswith("(") and expr.endswith(")")):
        return expr
    depth = 0
    for pos, ch in enumerate(expr):
        depth += ch == "("
        depth -= ch == ")"
        if depth == 0 and pos < len(expr) - 1:
            return expr
    return expr[1:-1]


def nonfinite(value: float) -> str | None:
    """The kind of a non-finite value ("nan", "inf" or "-inf"), else None.

    Neither language has a literal for these (Python's `repr` gives `inf`, an unknown name; C
    has none at all): each printer spells them with its named constants (C's NAN and INFINITY,
    Python's math.nan and math.inf), never as literal text."""
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return None
