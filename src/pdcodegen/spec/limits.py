"""How large a robot spec may be: every input limit of the spec reader, in one place.

A spec is untrusted input, and the reader must answer every file quickly and in little memory:
with a value, or with one `SpecError` naming the field. The limits below sit far above what a
real robot needs (the shipped specs use a small fraction of each) and far below what makes the
reader, the derivation or the generated code misbehave. Each says why it is what it is; they are
documented for users in docs/spec-format.md ("Limits").

Besides the numbers, this module holds the one check that needs more than a comparison:
`expression_problem`, which looks at an expression's syntax tree *before* SymPy sees it. SymPy
evaluates while it parses (`9**9**9**9` never returns, `2**2**64` takes gigabytes), so sizes,
exponents and magnitudes must be bounded first, on the text.
"""

from __future__ import annotations

import ast
import cmath
import math
import re
from collections.abc import Callable, Mapping
from decimal import Decimal, InvalidOperation
from fractions import Fraction

# --- the file and its YAML structure -------------------------------------------------------------

# The shipped specs are under 6 KB. Pure-Python YAML parsing costs about 25 us per node, so the
# node budget below, not the byte size, bounds the parsing time; the byte size bounds memory and
# the scanner's time on long strings and comments.
MAX_SPEC_BYTES = 1_000_000
# Collections inside collections. A spec's deepest field (references[i].coriolis_matrix[r][c]) is
# 6 levels deep; PyYAML composes recursively and ends in RecursionError near 900.
MAX_YAML_DEPTH = 20
# YAML nodes (mappings, lists, scalars) with every alias counted each time it is used: an alias
# bomb (`a: &a [1, 1]`, `b: &b [*a, *a]`, ...) is small as text and a billion nodes when walked.
MAX_YAML_NODES = 20_000
MAX_YAML_ALIASES = 100  # `*name` references; the shipped specs use none

# --- sizes of the robot --------------------------------------------------------------------------

# Joints. Derivation time and memory grow quickly with the number of joints (a 100-link planar
# chain took more than 8 GB); the 6-joint puma560 derives in seconds.
MAX_LINKS = 20
MAX_PARAMETERS = 200
MAX_GAIN_SHAPES = 16  # each one adds its own proof obligations
MAX_CLAIMS = 100
MAX_REFERENCES = 10

# --- URDF files ------------------------------------------------------------------------------

# Links (and joints) of one URDF. Real descriptions have tens (the UR5e 11, a PR2 about 90, a
# humanoid with hands about 100); every link is read, checked and, on the chain, merged into a
# body, in time linear in the count but at SymPy's speed (a body of 250 fixed links takes 10 to
# 30 s on a loaded machine). Checked on the element counts, before anything else reads the file.
MAX_URDF_LINKS = 250
# Elements of any kind (visuals, collisions, materials, transmissions, gazebo tags), which the
# format's own parser reads: a 5 MB file could otherwise hold a million empty elements.
MAX_URDF_ELEMENTS = 50_000
# A URDF number of smaller magnitude is 0: CAD exporters write zero as the round-off of their
# own arithmetic (`rpy="3.1416 2.7629E-18 -4.9305E-36"`, products of inertia of 1e-20), which is
# below any length, angle, mass or inertia of a robot (a 1 mg part 0.1 mm across has an inertia
# of 1e-14 kg m^2) and, below 1e-30, beyond the magnitude limit. Each number taken as 0 is
# listed in the proof report's notes and on the console. (A YAML spec keeps its own rule: a
# number a person wrote below 1e-30 is refused, not guessed.)
URDF_ZERO_BELOW = Decimal("1e-15")

# The torque limit of a URDF joint without <limit effort> when other joints have one: none in
# effect (finite, so the generated code carries no infinity), and a warning names the joint.
UNLIMITED_TORQUE = 10**30
# Warnings (not errors) for values that are possible but usually a mistake: a link heavier than
# this (kg) is more likely grams or a typo than an arm's link (a 1,000 kg payload robot's
# heaviest link is a few hundred kg).
SUSPICIOUS_LINK_MASS = 1000

# --- expressions ---------------------------------------------------------------------------------

# Characters in one expression (or in any string where a number is expected). The longest in the
# shipped specs has about 170; a check on the length comes before any other work on the text.
MAX_EXPRESSION_CHARS = 2_000
# All expressions of one spec together, counting each distinct text once (an alias used many
# times is parsed once). SymPy parses at up to ~90 us per character (`m+m+...+m`), so this bounds
# loading to about 4 s whatever the file holds; the shipped specs have 35 to 860 characters.
MAX_TOTAL_EXPRESSION_CHARS = 50_000
# Parentheses and function calls inside each other: `sin(cos((l1 + l2)**2))` is 3 deep.
MAX_EXPRESSION_DEPTH = 20
# `x**n`: n must be a constant of at most this magnitude (numbers and parameters with values, no
# `**` of its own: no towers). Real specs use 2, 3, 1/2, -1; a larger power of a sum of sines
# expands into a very large expression in the derivation.
MAX_EXPONENT = 16
# Characters of one number literal: 30 significant digits are more than a double can hold.
MAX_NUMBER_CHARS = 40

# --- magnitudes ----------------------------------------------------------------------------------

# Every number, and every constant part of an expression, must be 0 or between 10**-30 and 10**30
# in magnitude. The generated code multiplies spec values together (m * l**2 * g, M(q) * ddq_d,
# ...): with values up to 1e30 a product of ten stays a finite, normal double (< 1e308, > 1e-308),
# while `mass: 1.0e308` or `10**400` became `inf` constants that do not compile, and denormal
# values (5e-324) made the proof stage 50 times slower.
MAX_MAGNITUDE_EXPONENT = 30
MAX_MAGNITUDE = 10**MAX_MAGNITUDE_EXPONENT
_MAX_FRACTION = Fraction(MAX_MAGNITUDE)
_MIN_FRACTION = Fraction(1, MAX_MAGNITUDE)

# --- simulation ----------------------------------------------------------------------------------

# Steps of the fixed-rate C path, t_final * rate_hz. Each step keeps a few rows of ndof doubles
# per run (t_final: 1000000 took more than 8 GB); the shipped specs use 20,000.
MAX_SIMULATION_STEPS = 200_000
MAX_RATE_HZ = 1_000_000.0  # a step rate for firmware: 1 MHz is far beyond any control loop


def _too_large() -> str:
    return f"expected a magnitude of at most 1e{MAX_MAGNITUDE_EXPONENT} (the limit)"


def _too_small() -> str:
    return f"expected 0 or a magnitude of at least 1e-{MAX_MAGNITUDE_EXPONENT} (the limit)"


def magnitude_problem(value: int | float | Fraction) -> str | None:
    """Why an exact number (int, float, Fraction) is outside what generated code can carry."""
    if isinstance(value, float) and not math.isfinite(value):
        return "expected a finite number"
    magnitude = abs(Fraction(value))
    if magnitude > _MAX_FRACTION:
        return _too_large()
    if magnitude and magnitude < _MIN_FRACTION:
        return _too_small()
    return None


def simulation_steps_problem(t_final: float, rate_hz: float) -> str | None:
    """Why `t_final` seconds at `rate_hz` are too many steps to simulate, or None."""
    if not (math.isfinite(rate_hz) and 0 < rate_hz <= MAX_RATE_HZ):
        return f"expected a step rate above 0 and at most {MAX_RATE_HZ:g} Hz, got {rate_hz:g}"
    steps = t_final * rate_hz
    if not math.isfinite(steps) or steps > MAX_SIMULATION_STEPS:
        return (
            f"t_final * rate_hz = {steps:.3g} steps; at most {MAX_SIMULATION_STEPS} are "
            "simulated (lower t_final or rate_hz)"
        )
    return None


def literal_problem(text: str) -> str | None:
    """Why a number literal written in an expression is not acceptable, or None."""
    if len(text) > MAX_NUMBER_CHARS:
        return f"a number of {len(text)} characters (at most {MAX_NUMBER_CHARS})"
    if not _DECIMAL_RE.fullmatch(text):
        return f"expected a decimal number, got {text!r}"
    try:
        number = Decimal(text)  # exact, and cheap at any exponent: nothing is expanded
    except InvalidOperation:  # an exponent beyond Decimal's own range (about 10**18)
        return f"a number whose exponent is out of range, got {text[:20]!r}..."
    if number.is_zero():
        return None
    # adjusted() is the exponent of the leading digit: `1e999999999` must not become a Fraction
    if number.adjusted() > MAX_MAGNITUDE_EXPONENT:
        return _too_large()
    if number.adjusted() < -MAX_MAGNITUDE_EXPONENT - 1:
        return _too_small()
    return magnitude_problem(Fraction(number))


_DECIMAL_RE = re.compile(r"(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")

# how each allowed function is evaluated on constants (complex, so that a negative base with a
# fractional exponent has a value rather than an error, as it has in SymPy)
_EVALUATE: dict[str, Callable[[complex], complex]] = {
    "sin": cmath.sin,
    "cos": cmath.cos,
    "tan": cmath.tan,
    "exp": cmath.exp,
    "sqrt": cmath.sqrt,
    "tanh": cmath.tanh,
    "atan": cmath.atan,
    "Abs": lambda z: complex(abs(z)),
    "abs": lambda z: complex(abs(z)),
}
_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}


class _Rejected(Exception):
    pass


def expression_problem(text: str, constants: Mapping[str, complex]) -> str | None:
    """Why `text` is too large or too deep to hand to SymPy, or None.

    `text` has passed the reader's token whitelist (numbers, names, + - * / ** ( ) ,).
    `constants` gives the value of every name that has one (parameters with values, pi); other
    names are unknowns (coordinates, t, symbolic parameters). Checked, in this order: length,
    nesting depth and, bottom-up over the syntax tree, every exponent (a constant, no tower, at
    most MAX_EXPONENT) and every constant sub-expression (finite, at most
    10**MAX_MAGNITUDE_EXPONENT in magnitude), evaluated in complex floating point, which is
    bounded in time where SymPy's exact arithmetic is not. (Number literals are checked on the
    tokens, by `literal_problem`.)
    """
    if len(text) > MAX_EXPRESSION_CHARS:
        return f"an expression of {len(text)} characters (at most {MAX_EXPRESSION_CHARS})"
    depth = deepest = 0
    for ch in text:  # parentheses nest calls and groups alike; the text is bounded, so is this
        if ch == "(":
            depth += 1
            deepest = max(deepest, depth)
        elif ch == ")":
            depth -= 1
    if deepest > MAX_EXPRESSION_DEPTH:
        return f"parentheses nested {deepest} deep (at most {MAX_EXPRESSION_DEPTH})"
    try:
        tree = ast.parse(text, mode="eval")
    except (SyntaxError, ValueError):
        return None  # not an expression: the reader reports it as unparsable, as before
    except (RecursionError, MemoryError):
        return "an expression nested too deeply to parse"
    try:
        _evaluate(tree.body, constants)
    except _Rejected as exc:
        return str(exc)
    return None


_UNKNOWN = object()  # the value of a sub-expression with a name that has no value


def _evaluate(root: ast.AST, constants: Mapping[str, complex]):
    """Post-order, iterative (a 1,000-term sum is a 1,000-deep tree): the root's value."""
    values: dict[int, object] = {}
    stack: list[tuple[ast.AST, bool]] = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        children = _children(node)
        if not children_done and children:
            stack.append((node, True))
            stack.extend((child, False) for child in children)
            continue
        values[id(node)] = _value(node, [values[id(c)] for c in children], constants)
    return values[id(root)]


def _children(node: ast.AST) -> list[ast.AST]:
    if isinstance(node, ast.BinOp):
        return [node.left, node.right]
    if isinstance(node, ast.UnaryOp):
        return [node.operand]
    if isinstance(node, ast.Call):
        return list(node.args)
    if isinstance(node, ast.Tuple):
        return list(node.elts)
    return []


def _value(node: ast.AST, args: list, constants: Mapping[str, complex]):
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, int | float):
            raise _Rejected(f"expected a real number, got {node.value!r}")
        return complex(node.value)
    if isinstance(node, ast.Name):
        return constants.get(node.id, _UNKNOWN)
    if isinstance(node, ast.Tuple):
        return _UNKNOWN  # SymPy's own check rejects a list where one value belongs
    if isinstance(node, ast.UnaryOp):
        (operand,) = args
        if operand is _UNKNOWN:
            return _UNKNOWN
        return _bounded(node, -operand if isinstance(node.op, ast.USub) else operand)
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name) or node.func.id not in _EVALUATE:
            raise _Rejected("only the functions sin cos tan exp sqrt Abs tanh atan may be called")
        if len(args) != 1 or node.keywords:
            raise _Rejected(f"{node.func.id}() takes exactly one argument")
        if args[0] is _UNKNOWN:
            return _UNKNOWN
        return _bounded(node, _apply(node, _EVALUATE[node.func.id], args[0]))
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        left, right = args
        if isinstance(node.op, ast.Pow):
            _check_exponent(node, left, right)
        if left is _UNKNOWN or right is _UNKNOWN:
            return _UNKNOWN
        return _bounded(node, _apply(node, _BINARY[type(node.op)], left, right))
    raise _Rejected(f"unexpected {type(node).__name__} in an expression")


def _check_exponent(node: ast.BinOp, base, exponent) -> None:
    if any(isinstance(n, ast.BinOp) and isinstance(n.op, ast.Pow) for n in ast.walk(node.right)):
        raise _Rejected("a power of a power in the exponent (a**b**c): write the exponent's value")
    if exponent is _UNKNOWN:
        raise _Rejected("an exponent must be a number (or parameters with values), not an unknown")
    if abs(exponent.imag) > 0 or abs(exponent.real) > MAX_EXPONENT:
        raise _Rejected(f"an exponent of magnitude above {MAX_EXPONENT} (the limit)")


def _apply(node: ast.AST, function: Callable, *args: complex) -> complex:
    try:
        return complex(function(*args))
    except ZeroDivisionError:
        raise _Rejected(f"{_source(node)} divides by zero") from None
    except (OverflowError, ValueError):  # ValueError: math domain (atan(1j), ...)
        raise _Rejected(_beyond(node)) from None


def _bounded(node: ast.AST, value: complex) -> complex:
    if not (cmath.isfinite(value) and abs(value) <= MAX_MAGNITUDE):
        raise _Rejected(_beyond(node))
    return value


def _beyond(node: ast.AST) -> str:
    return (
        f"the constant {_source(node)} is beyond 1e{MAX_MAGNITUDE_EXPONENT} in magnitude "
        "(the limit for every constant part) or has no finite value"
    )


def _source(node: ast.AST) -> str:
    try:
        text = ast.unparse(node)
    except RecursionError:  # unparse recurses; a 1,000-term sum is 1,000 deep
        return "part of the expression"
    return repr(text if len(text) <= 40 else text[:37] + "...")
