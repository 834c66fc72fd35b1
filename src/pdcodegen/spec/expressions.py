"""The safe reader of a spec's values: one field at a time, with its dotted path for messages.

A value is a number, a parameter's name or an expression of parameters; angles may carry a unit
(`30 deg`, `0.5 rad`). The text of an expression is checked token by token (numbers, known
names, + - * / ** and a few functions) and against the size limits before SymPy's parser sees
it, since `parse_expr` evaluates its input; names are aliased so that none can reach the
parser's own helpers. Every number is kept exact (`0.12` is 3/25).
"""

from __future__ import annotations

import io
import math
import re
import reprlib
import tokenize
from contextlib import contextmanager
from contextvars import ContextVar
from fractions import Fraction
from typing import Any

import sympy as sp
from sympy.parsing.sympy_parser import parse_expr, standard_transformations

from ..errors import SpecError
from ..safe_text import check_free_text
from . import limits
from .model import TIME
from .names import MAX_NAME

# a unit follows a space, a digit or ')': so a parameter named `grad` or `theta_deg` stays a name
_UNIT_RE = re.compile(r"^(?P<value>.+?)(?:(?<=[0-9.)])\s*|\s+)(?P<unit>deg|rad)$")
# a unit on a number literal inside an angle expression (`30 deg * sin(t)`)
_INNER_UNIT_RE = re.compile(
    r"(?<![\w.])(?P<number>(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)\s*"
    r"(?P<unit>deg|rad)\b",
    re.ASCII,
)
RESERVED_NAMES = {"t", "pi", "E", "I", "S", "N", "O", "Q"}
# what an expression may contain; anything else (attribute access, indexing, strings, lambdas)
# never belongs in a spec and must not reach `parse_expr`, which evaluates its input
_OPERATORS = {"+", "-", "*", "/", "**", "(", ")", ","}
FUNCTIONS = {
    "sin": sp.sin,
    "cos": sp.cos,
    "tan": sp.tan,
    "exp": sp.exp,
    "sqrt": sp.sqrt,
    "pi": sp.pi,
    "Abs": sp.Abs,
    "abs": sp.Abs,
    "tanh": sp.tanh,
    "atan": sp.atan,
}


def _aliased(text: str, names: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """`text` with every name replaced by an alias `_n<k>`, and the aliases' values.

    parse_expr's transformations write calls of Integer, Float, Rational, Symbol, ... into the
    text and look them up where the spec's names are: a parameter called `Integer` would be
    called. A name with a leading underscore is no spec name and no name SymPy writes, so every
    spec name is safe whatever SymPy calls its helpers. The text passed `_check_tokens`: only
    names, numbers and arithmetic."""
    out, alias, values = [], {}, {}
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type == tokenize.NAME:
            name = alias.setdefault(tok.string, f"_n{len(alias)}")
            values[name] = names[tok.string]
            out.append((tokenize.NAME, name))
        else:
            out.append((tok.type, tok.string))
    return tokenize.untokenize(out), values


# Error messages show what the user wrote, but never all of it: a YAML alias bomb is small as
# text and gigabytes as a repr, and a 1 MB string is no message. reprlib truncates, and stops at
# a depth.
_SHOW = reprlib.Repr()
_SHOW.maxlevel, _SHOW.maxstring, _SHOW.maxother, _SHOW.maxlong = 2, 60, 60, 40
_SHOW.maxlist = _SHOW.maxdict = _SHOW.maxtuple = _SHOW.maxset = 4


def _non_ascii(token: str, text: str) -> str:
    """What a non-ASCII character in an expression is, escaped, and what to write instead."""
    import unicodedata

    ch = next(c for c in token if not c.isascii())
    name = unicodedata.name(ch, "")
    digit = unicodedata.digit(ch, None)
    hint = (
        f"write the ASCII digit {digit}" if digit is not None
        else "write numbers with the ASCII digits 0-9 and names in ASCII letters"
    )  # fmt: skip
    shown = ascii(text[:40])
    return f"expected ASCII, found U+{ord(ch):04X}{f' {name}' if name else ''} in {shown}: {hint}"


def _has_unit(node: Any) -> bool:
    return isinstance(node, str) and _UNIT_RE.match(node.strip()) is not None


def show(value: Any) -> str:
    return _SHOW.repr(value)


def clip(text: str, most: int = 200) -> str:
    return text if len(text) <= most else text[:most] + "..."


# expression characters left to parse in the spec being read (limits.MAX_TOTAL_EXPRESSION_CHARS)
_EXPRESSION_BUDGET: ContextVar[list[int]] = ContextVar("expression_budget")


@contextmanager
def expression_budget():
    """Within it, the expressions read share `limits.MAX_TOTAL_EXPRESSION_CHARS` (one spec)."""
    token = _EXPRESSION_BUDGET.set([limits.MAX_TOTAL_EXPRESSION_CHARS])
    try:
        yield
    finally:
        _EXPRESSION_BUDGET.reset(token)


class Reader:
    """Walks the YAML tree, keeping the dotted field path for error messages."""

    def __init__(
        self,
        path: str,
        symbols: dict[str, sp.Symbol],
        values: dict[sp.Symbol, sp.Expr] | None = None,
        parameter_names: frozenset[str] = frozenset(),
    ):
        self.path = path
        self.symbols = symbols
        # numeric parameter values: range checks (mass >= 0, gains > 0, ...) see through names
        self.values = values or {}
        self.parameter_names = parameter_names  # known, but not usable here (parameter values)
        self._parsed: dict[tuple, sp.Expr] = {}  # text -> value: an alias repeated is read once
        self._constants: dict[str, complex] | None = None

    def fail(self, where: str, problem: str) -> SpecError:
        return SpecError(self.path, where, problem)

    def mapping(self, node: Any, where: str, required: set[str], optional: set[str]) -> dict:
        if not isinstance(node, dict):
            raise self.fail(where or "(top level)", f"expected a mapping, got {kind_of(node)}")
        for key in node:
            if not isinstance(key, str):
                raise self.fail(where, f"keys must be strings, got {show(key)}")
        unknown = sorted(set(node) - required - optional)
        if unknown:
            allowed = ", ".join(sorted(required | optional))
            raise self.fail(join(where, unknown[0]), f"unknown key (allowed here: {allowed})")
        missing = sorted(required - set(node))
        if missing:
            raise self.fail(join(where, missing[0]), "missing required field")
        return node

    def choice(self, node: Any, where: str, options: tuple[str, ...]) -> str:
        if not isinstance(node, str) or node not in options:
            raise self.fail(where, f"expected one of {', '.join(options)}, got {show(node)}")
        return node

    def text(self, node: Any, where: str) -> str:
        if not isinstance(node, str):
            raise self.fail(where, f"expected a string, got {kind_of(node)}")
        return node

    def free_text(self, node: Any, where: str) -> str:
        """Text that reaches generated files and reports: one printable line (`safe_text`)."""
        text = self.text(node, where)
        problem = check_free_text(text)
        if problem:
            raise self.fail(where, problem)
        return text

    def identifier(self, node: Any, where: str, pattern: re.Pattern, expected: str) -> str:
        text = self.text(node, where)
        if len(text) > MAX_NAME or not pattern.fullmatch(text):
            raise self.fail(
                where, f"expected {expected} of at most {MAX_NAME} characters, got {show(text)}"
            )
        return text

    def scalar(
        self,
        node: Any,
        where: str,
        *,
        angle: bool = False,
        allow_time: bool = False,
        nonnegative: bool = False,
        positive: bool = False,
        allow_q: tuple[sp.Symbol, ...] = (),
        turn_check: bool = False,
    ) -> sp.Expr:
        """A number, a parameter name or an expression of parameters; angles may carry units.

        `turn_check` (angle fields of the robot): a value beyond a full turn, +-2 pi, written
        without a unit is an error, since it is almost always degrees taken as radians."""
        if isinstance(node, bool) or node is None:
            raise self.fail(where, f"expected a number or expression, got {kind_of(node)}")
        if isinstance(node, int | float):
            problem = limits.magnitude_problem(node)
            if problem:
                raise self.fail(where, f"{problem}, got {show(node)}")
            value: sp.Expr = sp.Integer(node) if isinstance(node, int) else sp.Rational(repr(node))
        elif isinstance(node, str):
            if len(node) > limits.MAX_EXPRESSION_CHARS:  # before any regex or parse sees it
                raise self.fail(
                    where,
                    f"expected an expression of at most {limits.MAX_EXPRESSION_CHARS} "
                    f"characters, got {len(node)}",
                )
            value = self._parse_text(node.strip(), where, angle, allow_time, allow_q)
        else:
            raise self.fail(where, f"expected a number or expression, got {kind_of(node)}")
        if value.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
            raise self.fail(where, f"expected a finite value, got {show(node)}")
        number = self.resolve(value)
        self._check_constants(number, where, node)
        if number.is_number:
            shown = show(node) if number == value else f"{show(node)} (= {show(number)})"
            if number.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
                raise self.fail(where, f"expected a finite value, got {shown}")
            if not number.is_real:
                raise self.fail(where, f"expected a real value, got {shown}")
            if positive and not number > 0:
                raise self.fail(where, f"expected a positive value, got {shown}")
            if nonnegative and number < 0:
                raise self.fail(where, f"expected a non-negative value, got {shown}")
            if turn_check and abs(number) > 2 * sp.pi and not _has_unit(node):
                written = show(node).strip("'")
                raise self.fail(
                    where,
                    f"an angle of {written} without a unit means {written} rad, more than a "
                    f"full turn; angles without a unit are radians: write '{written} deg' if "
                    f"degrees are meant (or '{written} rad' to keep it)",
                )
        return value

    def _parse_text(
        self,
        text: str,
        where: str,
        angle: bool,
        allow_time: bool,
        allow_q: tuple[sp.Symbol, ...],
    ) -> sp.Expr:
        scale: sp.Expr = sp.Integer(1)
        unit = _UNIT_RE.match(text)
        if unit and (unit["value"] and not unit["value"].endswith(("*", "+", "-", "/", "("))):
            if not angle:
                raise self.fail(where, f"a unit ({unit['unit']}) is only allowed on angles")
            text = unit["value"]
            scale = sp.pi / 180 if unit["unit"] == "deg" else sp.Integer(1)
        if angle and "deg" not in self.symbols and "rad" not in self.symbols:
            # a unit inside an expression, on a number: `30 deg * sin(t)` is (30*pi/180)*sin(t)
            text = _INNER_UNIT_RE.sub(
                lambda m: f"({m['number']}*pi/180)" if m["unit"] == "deg" else f"({m['number']})",
                text,
            )
        key = (text, scale, allow_time, allow_q)
        if key in self._parsed:
            return self._parsed[key]
        budget = _EXPRESSION_BUDGET.get(None)
        if budget is not None:
            budget[0] -= len(text)
            if budget[0] < 0:
                raise self.fail(
                    where,
                    f"the spec's expressions exceed {limits.MAX_TOTAL_EXPRESSION_CHARS} "
                    "characters in all (the limit for one spec)",
                )
        local = dict(FUNCTIONS)
        local.update(self.symbols)
        if allow_time:
            local["t"] = TIME
        for s in allow_q:
            local[s.name] = s
        self._check_tokens(text, where, local)
        # sizes, exponents and magnitudes, on the text: parse_expr evaluates (9**9**9**9 hangs)
        problem = limits.expression_problem(text, self._constant_values())
        if problem:
            raise self.fail(
                where, f"{problem}, in {show(text)} (see Limits in docs/spec-format.md)"
            )
        parsed_text, aliases = _aliased(text, local)
        try:
            value = parse_expr(
                parsed_text,
                local_dict=aliases,
                global_dict={
                    "Integer": sp.Integer,
                    "Float": sp.Float,
                    "Rational": sp.Rational,
                    "Symbol": sp.Symbol,
                },
                transformations=standard_transformations,
                evaluate=True,
            )
        except Exception as exc:  # noqa: BLE001 - any parse failure is the user's input
            what = (
                "an angle (number, expression, or '<value> deg|rad')"
                if angle
                else ("a number or expression")
            )
            raise self.fail(
                where,
                f"expected {what}, could not parse {show(text)} ({exc.__class__.__name__})",
            ) from None
        if not isinstance(value, sp.Expr):
            raise self.fail(where, f"expected a number or expression, got {show(text)}")
        value = sp.nsimplify(value, rational=True) if value.has(sp.Float) else value
        allowed = set(self.symbols.values()) | set(allow_q) | ({TIME} if allow_time else set())
        unknown = sorted(str(s) for s in value.free_symbols - allowed)
        if unknown:
            raise self.fail(where, f"unknown name {show(unknown[0])} (not in 'parameters')")
        self._parsed[key] = value * scale
        return self._parsed[key]

    def _constant_values(self) -> dict[str, complex]:
        """Names with a numeric value, for `limits.expression_problem`: pi, parameter values."""
        if self._constants is None:
            self._constants = {"pi": complex(math.pi)}
            for symbol, value in self.values.items():
                # bounded: each value passed the same limits when its parameter was read
                self._constants[symbol.name] = complex(sp.N(value))
        return self._constants

    def _check_constants(self, value: sp.Expr, where: str, node: Any) -> None:
        """Every exact number in a value must be 0 or within the magnitude limits."""
        for atom in value.atoms(sp.Number):
            if isinstance(atom, sp.Rational):
                exact: int | float | Fraction = Fraction(int(atom.p), int(atom.q))
            else:
                exact = float(atom)
            problem = limits.magnitude_problem(exact)
            if problem:
                raise self.fail(where, f"{problem}, in {show(node)}")

    def _check_tokens(self, text: str, where: str, names: dict[str, Any]) -> None:
        """Only numbers, known names and arithmetic: nothing else is handed to `parse_expr`."""
        try:
            tokens = list(tokenize.generate_tokens(io.StringIO(text).readline))
        except (tokenize.TokenError, SyntaxError, IndentationError):
            raise self.fail(
                where, f"expected a number or expression, could not parse {show(text)}"
            ) from None
        for tok in tokens:
            if tok.type == tokenize.NUMBER:
                problem = limits.literal_problem(tok.string)
                if problem:
                    raise self.fail(where, f"{problem}, in {show(text)}")
                continue
            if tok.type in (tokenize.NEWLINE, tokenize.NL, tokenize.ENDMARKER):
                continue
            if tok.type == tokenize.NAME:
                if tok.string in ("deg", "rad") and tok.string not in names:
                    raise self.fail(
                        where,
                        f"misplaced unit {tok.string!r} in {show(text)} (a unit follows a "
                        f"number, '30 {tok.string} * sin(t)', or ends an angle: "
                        f"'(90/3) {tok.string}'; units only in angle fields)",
                    )
                if not tok.string.isascii():
                    raise self.fail(where, _non_ascii(tok.string, text))
                if tok.string not in names and tok.string in self.parameter_names:
                    raise self.fail(
                        where,
                        f"a parameter's value is a number or an expression of "
                        f"numbers; it may not refer to parameter {tok.string!r}",
                    )
                if tok.string not in names:
                    raise self.fail(where, f"unknown name {show(tok.string)} (not in 'parameters')")
                continue
            if tok.type == tokenize.OP and tok.string in _OPERATORS:
                continue
            if not tok.string.isascii():
                raise self.fail(where, _non_ascii(tok.string, text))
            raise self.fail(
                where,
                f"expected a number or expression of + - * / ** and parameters, "
                f"got {show(tok.string)} in {show(text)}",
            )

    def resolve(self, value: sp.Expr | sp.MatrixBase) -> sp.Expr:
        """`value` with every parameter that has a value replaced by it: what the range checks
        of the fields being read see (the spec's `resolved` gives the same to later stages)."""
        return value.xreplace(self.values) if self.values else value

    def number(self, node: Any, where: str, **kw) -> sp.Expr:
        """A number about the paper (a tolerance, a stated time), not about the model: parameter
        names are resolved to their values here, and a symbolic one cannot stand in for it."""
        value = self.resolve(self.scalar(node, where, **kw))
        if not value.is_number:
            raise self.fail(
                where, f"expected a number, got {show(node)} (a parameter without a value)"
            )
        return value

    def flag(self, tree: dict, key: str, default: bool = False, where: str = "") -> bool:
        value = tree.get(key, default)
        if not isinstance(value, bool):
            raise self.fail(join(where, key), f"expected true or false, got {kind_of(value)}")
        return value

    def check_count(self, node: dict | list, where: str, most: int) -> None:
        if len(node) > most:
            raise self.fail(
                where, f"{len(node)} entries; at most {most} (see Limits in docs/spec-format.md)"
            )

    def vector(self, node: Any, where: str, length: int | None, **kw) -> tuple[sp.Expr, ...]:
        if not isinstance(node, list):
            raise self.fail(where, f"expected a list, got {kind_of(node)}")
        if length is not None and len(node) != length:
            raise self.fail(where, f"expected {length} entries, got {len(node)}")
        return tuple(self.scalar(v, f"{where}[{i}]", **kw) for i, v in enumerate(node))

    def matrix(self, node: Any, where: str, rows: int, cols: int, **kw) -> sp.Matrix:
        if not isinstance(node, list) or len(node) != rows:
            raise self.fail(where, f"expected a list of {rows} rows")
        return sp.Matrix([self.vector(r, f"{where}[{i}]", cols, **kw) for i, r in enumerate(node)])


def kind_of(node: Any) -> str:
    if node is None:
        return "nothing (null)"
    return {
        dict: "a mapping",
        list: "a list",
        str: "a string",
        bool: "a boolean",
        int: "an integer",
        float: "a number",
    }.get(type(node), type(node).__name__)


def join(where: str, key: Any) -> str:
    key = key if isinstance(key, str) and len(key) <= MAX_NAME else show(key)
    return f"{where}.{key}" if where else key
