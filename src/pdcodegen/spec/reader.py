"""Load and validate a robot spec (YAML) into plain, exact SymPy data.

Every number is kept exact (a YAML ``0.12`` becomes ``3/25``) so that the proof stage works with
exact identities; angles may carry a unit (``30 deg``, ``0.5 rad``) and are radians otherwise.
A field may also name a parameter from the ``parameters`` section (or be an expression of them),
which keeps the same derivation usable in numeric and in symbolic-parameter form.
The format is documented in ``docs/spec-format.md``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import keyword
import math
import re
import reprlib
import tokenize
from contextvars import ContextVar
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import sympy as sp
import yaml
from sympy.parsing.sympy_parser import parse_expr, standard_transformations

from ..errors import SpecError
from ..files import InputFileError, read_input
from ..safe_text import check_free_text, visible
from . import limits, urdf
from . import names as reserved
from .gain_shapes import GAIN_SHAPES, GainShape
from .urdf import Segment

KINEMATICS = ("planar", "dh", "mdh")  # and "urdf", from a `urdf:` section or a .urdf file
JOINT_TYPES = ("revolute", "prismatic")
KV_ARGUMENTS = ("de", "e")  # eq. (29) uses de; eq. (28) prints B_v(e)
CLAIM_KINDS = ("settling", "convergence", "saturation")

TIME = sp.Symbol("t", real=True)
# the variables of a gain shape written in a spec: k(x) = K * factor(x, a), a = alpha or beta
SHAPE_X = sp.Symbol("x", real=True)
SHAPE_A = sp.Symbol("a", positive=True)

# names become C and Python identifiers and file names: matched whole (re.fullmatch, so a
# trailing newline is no match), and short enough for any file system
MAX_NAME = 64
_NAME_RE = re.compile(r"[a-z][a-z0-9_]*")
_PARAM_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
# a unit follows a space, a digit or ')': so a parameter named `grad` or `theta_deg` stays a name
_UNIT_RE = re.compile(r"^(?P<value>.+?)(?:(?<=[0-9.)])\s*|\s+)(?P<unit>deg|rad)$")
# a unit on a number literal inside an angle expression (`30 deg * sin(t)`)
_INNER_UNIT_RE = re.compile(
    r"(?<![\w.])(?P<number>(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)\s*"
    r"(?P<unit>deg|rad)\b",
    re.ASCII,
)
_RESERVED = {"t", "pi", "E", "I", "S", "N", "O", "Q"}
# what an expression may contain; anything else (attribute access, indexing, strings, lambdas)
# never belongs in a spec and must not reach `parse_expr`, which evaluates its input
_OPERATORS = {"+", "-", "*", "/", "**", "(", ")", ","}
_FUNCTIONS = {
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


def _show(value: Any) -> str:
    return _SHOW.repr(value)


def _clip(text: str, most: int = 200) -> str:
    return text if len(text) <= most else text[:most] + "..."


# expression characters left to parse in the spec being read (limits.MAX_TOTAL_EXPRESSION_CHARS)
_EXPRESSION_BUDGET: ContextVar[list[int]] = ContextVar("expression_budget")


@dataclass(frozen=True)
class LinkSpec:
    """One joint and the link it moves, base to tip. Planar or DH fields, never both."""

    name: str
    joint: str  # revolute | prismatic
    mass: sp.Expr
    # planar: link frame = previous frame . Tx(previous length) . Rz(offset) . (Rz(q) | Tx(q))
    length: sp.Expr | None = None
    offset: sp.Expr | None = None
    com_distance: sp.Expr | None = None
    com_angle: sp.Expr | None = None
    inertia_zz: sp.Expr | None = None
    # standard DH: T = Rz(theta + q?) . Tz(d + q?) . Tx(a) . Rx(alpha)
    a: sp.Expr | None = None
    alpha: sp.Expr | None = None
    d: sp.Expr | None = None
    theta: sp.Expr | None = None
    com: tuple[sp.Expr, sp.Expr, sp.Expr] | None = None
    inertia: sp.Matrix | None = None  # centroidal, in the link frame
    # modified DH (Craig) reads the same four fields: T = Rx(alpha) Tx(a) Rz(theta + q?) Tz(d + q?)
    # URDF: the joint's fixed origins, axis and the links it moves (`urdf.Segment`)
    segment: Segment | None = None
    # the drive, per joint: reflected rotor inertia (adds to M_ii) and friction
    # F_i(dq_i) = viscous dq_i + coulomb tanh(dq_i / coulomb_velocity)
    armature: sp.Expr = sp.Integer(0)
    viscous: sp.Expr = sp.Integer(0)
    coulomb: sp.Expr = sp.Integer(0)
    coulomb_velocity: sp.Expr = sp.Rational(1, 100)

    @property
    def has_friction(self) -> bool:
        return self.viscous != 0 or self.coulomb != 0


@dataclass(frozen=True)
class PayloadSpec:
    """A rigid payload or tool fixed to the last body (`payload:`): its mass, its COM in the
    tip frame and its inertia about the COM in that frame; values may hold parameters."""

    mass: sp.Expr
    com: tuple[sp.Expr, sp.Expr, sp.Expr]
    inertia: sp.Matrix
    link: str | None = None  # URDF: the link whose frame com and inertia are given in


@dataclass(frozen=True)
class GainSpec:
    """Per-joint gains of one control law; shapes name entries of `GAIN_SHAPES`."""

    kp: tuple[sp.Expr, ...]
    kv: tuple[sp.Expr, ...]
    kp_shape: str = "constant"
    kv_shape: str = "constant"
    alpha: tuple[sp.Expr, ...] | None = None
    beta: tuple[sp.Expr, ...] | None = None
    kv_argument: str = "de"


@dataclass(frozen=True)
class ReferenceSpec:
    """A printed reference model to compare the derivation with (matrices of expressions)."""

    source: str
    tolerance: sp.Expr
    mass_matrix: sp.Matrix | None
    coriolis_matrix: sp.Matrix | None
    gravity_vector: sp.Matrix | None
    symbolic: bool  # True when it is written in the spec's parameter symbols (e.g. eq. 22-24)


@dataclass(frozen=True)
class ClaimSpec:
    """A printed claim about the closed loop, checked against simulation by `pdcodegen report`."""

    controller: str
    source: str
    text: str
    kind: str  # settling (needs settling_time) | convergence | saturation
    joint: int | None = None  # 1-based
    settling_time: sp.Expr | None = None  # seconds, as stated ("about ...")


@dataclass(frozen=True)
class SimulationSpec:
    t_final: sp.Expr
    q0: tuple[sp.Expr, ...]
    dq0: tuple[sp.Expr, ...]
    rate_hz: sp.Expr
    claims: tuple[ClaimSpec, ...] = ()


@dataclass(frozen=True)
class AdaptiveSpec:
    """Default gains of the Slotine-Li adaptive law: dq_r = dq_d - Lambda e, s = dq - dq_r,
    tau = Y theta^ - K_D s, theta^' = -Gamma Y^T s (Lambda, K_D per joint, Gamma = gamma I)."""

    lam: tuple[sp.Expr, ...]
    kd: tuple[sp.Expr, ...]
    gamma: sp.Expr


@dataclass(frozen=True)
class RobotSpec:
    """A validated robot spec: the one input object of the derivation stage."""

    path: str
    source_text: str
    name: str
    description: str
    kinematics: str
    gravity: tuple[sp.Expr, sp.Expr, sp.Expr]
    parameters: dict[sp.Symbol, sp.Expr | None]
    links: tuple[LinkSpec, ...]
    controllers: dict[str, GainSpec] = field(default_factory=dict)
    trajectory: tuple[sp.Expr, ...] | None = None  # q_d(t), one per joint
    simulation: SimulationSpec | None = None
    torque_limits: tuple[sp.Expr, ...] | None = None
    references: tuple[ReferenceSpec, ...] = ()
    gain_shapes: dict[str, GainShape] = field(default_factory=dict)  # defined in the spec
    # check the paper's printed statements (eq. 16-18, Lemma 1 as printed, ...): for its arms
    paper_findings: bool = False
    # the PD+ laws add the friction at the desired velocity, F(dq_d), to their feed-forward
    friction_feedforward: bool = True
    # other files the robot was read from (a URDF): (file name, sha256 of its bytes)
    inputs: tuple[tuple[str, str], ...] = ()
    # the URDF or MJCF file the chain was read from (an outside simulator builds its plant from it)
    description_file: str | None = None
    # how the input was interpreted where a reader should know (URDF angles taken as exact ...)
    notes: tuple[str, ...] = ()
    # values that are allowed but usually a mistake (gravity pointing up, a 3,000 kg link): the
    # CLI prints them on stderr (not with --quiet)
    warnings: tuple[str, ...] = ()
    # parameters the generated code takes at run time (`runtime:`), in the spec's order, and
    # those of them the admissible set keeps >= 0 (they set a mass, an inertia or a drive)
    runtime: tuple[sp.Symbol, ...] = ()
    runtime_nonnegative: frozenset = frozenset()
    # the adaptive law's default gains (controller.adaptive), when the spec asks for that law
    adaptive: AdaptiveSpec | None = None
    # generate <name>_regressor and <name>_parameters (`regressor: true`; implied by adaptive)
    regressor: bool = False
    # what the controllers believe the run-time parameters are in simulations (a payload the
    # controller does not know): {symbol: value}; the plant keeps the spec's values
    believed: dict = field(default_factory=dict)
    # a payload or tool fixed to the last body (`payload:`)
    payload: PayloadSpec | None = None
    # what changed the robot besides the files (`--lock` on the command line): in the
    # fingerprint, so a cache never mistakes one for another
    overrides: tuple[str, ...] = ()

    def gain_shape(self, name: str) -> GainShape:
        """A shape defined in the spec's `gain_shapes`, else a registered one."""
        return self.gain_shapes.get(name) or GAIN_SHAPES[name]

    @property
    def ndof(self) -> int:
        return len(self.links)

    @property
    def sha256(self) -> str:
        """Of the spec's own text (what `sha256sum spec.yaml` prints)."""
        return hashlib.sha256(self.source_text.encode()).hexdigest()

    @property
    def fingerprint(self) -> str:
        """Of everything the robot was read from: the spec's text and its URDF, if any (what
        a cache must key on: an edited URDF is a different robot)."""
        if not self.inputs and not self.overrides:
            return self.sha256
        text = self.sha256 + "".join(f"\0{name}\0{digest}" for name, digest in self.inputs)
        text += "".join(f"\1{override}" for override in self.overrides)
        return hashlib.sha256(text.encode()).hexdigest()

    @property
    def has_friction(self) -> bool:
        return any(link.has_friction for link in self.links)

    @property
    def has_armature(self) -> bool:
        return any(link.armature != 0 for link in self.links)

    @property
    def numeric_parameters(self) -> dict[sp.Symbol, sp.Expr]:
        return {s: v for s, v in self.parameters.items() if v is not None}

    @property
    def model_parameters(self) -> dict[sp.Symbol, sp.Expr]:
        """The values put into the model: every numeric parameter but the run-time ones,
        which stay symbols (inputs of the generated code)."""
        return {s: v for s, v in self.numeric_parameters.items() if s not in self.runtime}

    @property
    def runtime_ranges(self) -> list[tuple[sp.Symbol, sp.Expr, str]]:
        """(symbol, the spec's value, valid range in words) of each run-time parameter: what
        the generated header documents and the proofs cover."""
        nonnegative = ">= 0 (it sets a mass, a principal inertia or a drive)"
        ranges = {True: nonnegative, False: "any finite value"}
        chosen = self.runtime_nonnegative
        return [(s, self.parameters[s], ranges[s in chosen]) for s in self.runtime]

    @property
    def runtime_defaults(self) -> dict[sp.Symbol, sp.Expr]:
        """The spec's values of the run-time parameters (the generated code's defaults)."""
        return {s: self.parameters[s] for s in self.runtime}

    @property
    def free_parameters(self) -> tuple[sp.Symbol, ...]:
        return tuple(s for s, v in self.parameters.items() if v is None)

    def require_simulation(self, controller: str) -> None:
        """Raise one SpecError listing every field `simulate --controller CONTROLLER` needs
        and the spec lacks (not one per run)."""
        needed = {
            "simulation": "t_final",
            "trajectory": "q_d",
            f"controller.{controller}": "its gains",
        }
        missing = [
            f"{key} ({what})"
            for key, what in needed.items()
            if (key == "simulation" and self.simulation is None)
            or (key == "trajectory" and self.trajectory is None)
            or (key.startswith("controller.") and not self._has_controller(controller))
        ]
        if missing:
            fields = ", ".join(k.split(" ")[0] for k in missing)
            raise SpecError(
                self.path,
                fields,
                f"missing: `simulate --controller {controller}` needs {', '.join(missing)} "
                "(see docs/spec-format.md)",
            )

    def _has_controller(self, controller: str) -> bool:
        if controller == "adaptive":
            return self.adaptive is not None
        return controller in self.controllers

    def require_values(self, purpose: str) -> None:
        """Raise a SpecError naming the first parameter left symbolic (null): `purpose` needs it."""
        for symbol in self.free_parameters:
            raise SpecError(
                self.path,
                f"parameters.{symbol.name}",
                f"has no value (null), but {purpose} needs a number "
                "(`pdcodegen prove` works with symbolic parameters)",
            )


class _Reader:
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
            raise self.fail(where or "(top level)", f"expected a mapping, got {_kind(node)}")
        for key in node:
            if not isinstance(key, str):
                raise self.fail(where, f"keys must be strings, got {_show(key)}")
        unknown = sorted(set(node) - required - optional)
        if unknown:
            allowed = ", ".join(sorted(required | optional))
            raise self.fail(_join(where, unknown[0]), f"unknown key (allowed here: {allowed})")
        missing = sorted(required - set(node))
        if missing:
            raise self.fail(_join(where, missing[0]), "missing required field")
        return node

    def choice(self, node: Any, where: str, options: tuple[str, ...]) -> str:
        if not isinstance(node, str) or node not in options:
            raise self.fail(where, f"expected one of {', '.join(options)}, got {_show(node)}")
        return node

    def text(self, node: Any, where: str) -> str:
        if not isinstance(node, str):
            raise self.fail(where, f"expected a string, got {_kind(node)}")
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
                where, f"expected {expected} of at most {MAX_NAME} characters, got {_show(text)}"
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
            raise self.fail(where, f"expected a number or expression, got {_kind(node)}")
        if isinstance(node, int | float):
            problem = limits.magnitude_problem(node)
            if problem:
                raise self.fail(where, f"{problem}, got {_show(node)}")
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
            raise self.fail(where, f"expected a number or expression, got {_kind(node)}")
        if value.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
            raise self.fail(where, f"expected a finite value, got {_show(node)}")
        number = value.xreplace(self.values) if self.values else value
        self._check_constants(number, where, node)
        if number.is_number:
            shown = _show(node) if number == value else f"{_show(node)} (= {_show(number)})"
            if number.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
                raise self.fail(where, f"expected a finite value, got {shown}")
            if not number.is_real:
                raise self.fail(where, f"expected a real value, got {shown}")
            if positive and not number > 0:
                raise self.fail(where, f"expected a positive value, got {shown}")
            if nonnegative and number < 0:
                raise self.fail(where, f"expected a non-negative value, got {shown}")
            if turn_check and abs(number) > 2 * sp.pi and not _has_unit(node):
                written = _show(node).strip("'")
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
        local = dict(_FUNCTIONS)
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
                where, f"{problem}, in {_show(text)} (see Limits in docs/spec-format.md)"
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
                f"expected {what}, could not parse {_show(text)} ({exc.__class__.__name__})",
            ) from None
        if not isinstance(value, sp.Expr):
            raise self.fail(where, f"expected a number or expression, got {_show(text)}")
        value = sp.nsimplify(value, rational=True) if value.has(sp.Float) else value
        allowed = set(self.symbols.values()) | set(allow_q) | ({TIME} if allow_time else set())
        unknown = sorted(str(s) for s in value.free_symbols - allowed)
        if unknown:
            raise self.fail(where, f"unknown name {_show(unknown[0])} (not in 'parameters')")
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
                raise self.fail(where, f"{problem}, in {_show(node)}")

    def _check_tokens(self, text: str, where: str, names: dict[str, Any]) -> None:
        """Only numbers, known names and arithmetic: nothing else is handed to `parse_expr`."""
        try:
            tokens = list(tokenize.generate_tokens(io.StringIO(text).readline))
        except (tokenize.TokenError, SyntaxError, IndentationError):
            raise self.fail(
                where, f"expected a number or expression, could not parse {_show(text)}"
            ) from None
        for tok in tokens:
            if tok.type == tokenize.NUMBER:
                problem = limits.literal_problem(tok.string)
                if problem:
                    raise self.fail(where, f"{problem}, in {_show(text)}")
                continue
            if tok.type in (tokenize.NEWLINE, tokenize.NL, tokenize.ENDMARKER):
                continue
            if tok.type == tokenize.NAME:
                if tok.string in ("deg", "rad") and tok.string not in names:
                    raise self.fail(
                        where,
                        f"misplaced unit {tok.string!r} in {_show(text)} (a unit follows a "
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
                    raise self.fail(
                        where, f"unknown name {_show(tok.string)} (not in 'parameters')"
                    )
                continue
            if tok.type == tokenize.OP and tok.string in _OPERATORS:
                continue
            if not tok.string.isascii():
                raise self.fail(where, _non_ascii(tok.string, text))
            raise self.fail(
                where,
                f"expected a number or expression of + - * / ** and parameters, "
                f"got {_show(tok.string)} in {_show(text)}",
            )

    def vector(self, node: Any, where: str, length: int | None, **kw) -> tuple[sp.Expr, ...]:
        if not isinstance(node, list):
            raise self.fail(where, f"expected a list, got {_kind(node)}")
        if length is not None and len(node) != length:
            raise self.fail(where, f"expected {length} entries, got {len(node)}")
        return tuple(self.scalar(v, f"{where}[{i}]", **kw) for i, v in enumerate(node))

    def matrix(self, node: Any, where: str, rows: int, cols: int, **kw) -> sp.Matrix:
        if not isinstance(node, list) or len(node) != rows:
            raise self.fail(where, f"expected a list of {rows} rows")
        return sp.Matrix([self.vector(r, f"{where}[{i}]", cols, **kw) for i, r in enumerate(node)])


class _LimitError(yaml.MarkedYAMLError):
    """A YAML document beyond the limits of `limits` (depth, nodes, aliases)."""


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, except that a key given twice in one mapping is an error, keys are
    scalars, and the document is bounded in depth, nodes and aliases (`limits`) while it is
    composed, before anything walks it."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = self._nodes = self._aliases = 0

    def compose_node(self, parent, index):
        mark = self.peek_event().start_mark
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > limits.MAX_YAML_ALIASES:
                raise _LimitError(
                    None, None, f"more than {limits.MAX_YAML_ALIASES} aliases (*name)", mark
                )
        self._nodes += 1
        if self._nodes > limits.MAX_YAML_NODES:
            raise _LimitError(None, None, f"more than {limits.MAX_YAML_NODES} YAML nodes", mark)
        self._depth += 1
        if self._depth > limits.MAX_YAML_DEPTH:  # PyYAML recurses: RecursionError near 900
            raise _LimitError(
                None, None, f"collections nested more than {limits.MAX_YAML_DEPTH} deep", mark
            )
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            if not isinstance(key_node, yaml.ScalarNode):  # a list key: unhashable
                kind = "list" if isinstance(key_node, yaml.SequenceNode) else "mapping"
                raise yaml.constructor.ConstructorError(
                    None, None, f"a mapping key must be a name, found a {kind}", key_node.start_mark
                )
            key = self.construct_object(key_node, deep=deep)
            if isinstance(key, str | int | float | bool) and key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {_show(key)}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node):
        # Python refuses to convert more than 4300 digits (ValueError); far fewer are a number
        text = self.construct_scalar(node)
        if len(text) > limits.MAX_NUMBER_CHARS:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"an integer of {len(text)} characters (at most {limits.MAX_NUMBER_CHARS})",
                node.start_mark,
            )
        return super().construct_yaml_int(node)

    def construct_object(self, node, deep=False):
        # a constructor's own ValueError (a date like 2001-02-30) gets the node's position
        try:
            return super().construct_object(node, deep=deep)
        except (ValueError, OverflowError) as exc:
            raise yaml.constructor.ConstructorError(
                None, None, f"a value cannot be read ({_clip(str(exc), 80)})", node.start_mark
            ) from None


_UniqueKeyLoader.add_constructor("tag:yaml.org,2002:int", _UniqueKeyLoader.construct_yaml_int)


def _reader_position(text: str, position: int) -> str:
    """`line L, column C` of a character offset (PyYAML's reader reports only the offset)."""
    before = text[:position]
    line = before.count("\n") + 1
    return f"line {line}, column {position - (before.rfind(chr(10)) + 1) + 1}"


def _check_expanded_size(root: yaml.Node) -> None:
    """The node count with every alias expanded, without expanding: aliases share nodes, so
    this counts each shared node once per use, bottom-up and iteratively; a cycle (`&a [*a]`) is
    an error."""
    size: dict[int, int] = {}
    entered: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        if isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        elif isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        else:
            children = []
        if children_done:
            size[id(node)] = total = 1 + sum(size[id(c)] for c in children)
            if total > limits.MAX_YAML_NODES:
                raise _LimitError(
                    None,
                    None,
                    f"more than {limits.MAX_YAML_NODES} YAML nodes with aliases expanded",
                    node.start_mark,
                )
            continue
        if id(node) in size:
            continue
        if id(node) in entered:  # entered and not finished: an ancestor of itself
            raise _LimitError(
                None, None, "a recursive alias (a node inside itself)", node.start_mark
            )
        entered.add(id(node))
        stack.append((node, True))
        stack.extend((c, False) for c in children if id(c) not in size)


def _load_yaml(text: str):
    loader = _UniqueKeyLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_expanded_size(node)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _kind(node: Any) -> str:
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


def _join(where: str, key: Any) -> str:
    key = key if isinstance(key, str) and len(key) <= MAX_NAME else _show(key)
    return f"{where}.{key}" if where else key


def load_spec(
    path: str | Path,
    *,
    base: str | None = None,
    tip: str | None = None,
    lock: dict[str, str] | None = None,
    xacro_args: dict[str, str] | None = None,
) -> RobotSpec:
    """Read and validate a spec file (YAML, URDF, xacro or MJCF); raises `SpecError` naming the
    file and the field.

    `base`, `tip`: the chain's ends in a `.urdf` or `.xacro` given alone (a YAML spec names them
    in its `urdf:` section, so there they are an error). `lock`: {URDF joint name: position as
    written} (`--lock JOINT=VALUE`), over the spec's own `urdf.lock`; only for a robot read from
    a URDF. `xacro_args`: the `NAME:=VALUE` arguments of a `.xacro` file."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".urdf":
        return urdf_spec(str(path), _read_urdf_file(str(path), "", path), base, tip, lock)
    if suffix == ".xacro":
        from .xacro_input import expand

        # the plant of an outside simulator is built from a URDF, not from the xacro source
        spec = urdf_spec(str(path), expand(path, xacro_args), base, tip, lock)
        return dataclasses.replace(spec, description_file=None)
    if suffix == ".xml":
        return mjcf_spec(str(path), _read_urdf_file(str(path), "", path), base, tip)
    if base is not None or tip is not None:
        raise SpecError(
            str(path), "--base/--tip",
            "apply to a .urdf, .xacro or MJCF .xml file given alone; a YAML spec names them in "
            "urdf: {file, base, tip}",
        )  # fmt: skip
    try:
        data = read_input(path, limits.MAX_SPEC_BYTES, "a spec")
    except InputFileError as exc:
        problem = _too_large_file() if exc.too_large else f"cannot read file ({exc})"
        raise SpecError(str(path), "", problem) from None
    try:  # the same text as Path.read_text: UTF-8 and universal newlines (the sha256 is of it)
        text = io.TextIOWrapper(io.BytesIO(data), encoding="utf-8").read()
    except UnicodeDecodeError as exc:
        raise SpecError(
            str(path),
            "",
            f"expected UTF-8 text, found the byte 0x{data[exc.start]:02x} at offset {exc.start}",
        ) from None
    return parse_spec(text, str(path), lock)


ROS_GRAVITY = (0, 0, -9.81)  # m/s^2: ROS's z-up base frame (REP 103)


def _read_urdf_file(path: str, where: str, file: Path) -> bytes:
    """The URDF's bytes; the size limit is checked (and reported) by `urdf.read_urdf`."""
    try:
        return read_input(file, urdf.MAX_URDF_BYTES, "a URDF")
    except InputFileError as exc:
        if exc.too_large:
            problem = f"a URDF is at most {urdf.MAX_URDF_BYTES} bytes"
            raise SpecError(str(file), "", problem) from None
        shown = "it" if str(file) == path else visible(str(file))
        raise SpecError(path, where, f"cannot read {shown} ({exc})") from None


def _read_locks(r: _Reader, node: Any, command_line: dict[str, str] | None) -> dict:
    """`urdf.lock: {joint: position}` and `--lock JOINT=VALUE` (which wins): positions in rad
    (an angle may carry a unit) or m, numbers or expressions of the parameters."""
    out = {}
    if isinstance(node, list) and node:  # joint names alone: each held at 0
        node = {name: 0 for name in node}
    if node is not None:
        if not isinstance(node, dict) or not node:
            raise r.fail("urdf.lock", f"expected a mapping of URDF joint name: position (or a "
                         f"list of names, each at 0), got {_kind(node)}")  # fmt: skip
        _check_count(r, node, "urdf.lock", limits.MAX_LINKS * 4)
        for key, value in node.items():
            where = _join("urdf.lock", key)
            if not isinstance(key, str):
                raise r.fail(where, "expected a URDF joint name")
            out[key] = _resolved(r, value, where, angle=True)
    for key, text in (command_line or {}).items():
        out[key] = _resolved(r, text, f"--lock {_show(key)}", angle=True)
    return out


def lock_option(text: str) -> tuple[str, str]:
    """`JOINT=VALUE` (or `JOINT`, at 0) of `--lock`, split; raises ValueError saying what was
    expected."""
    joint, equals, value = text.partition("=")
    if not joint.strip() or (equals and not value.strip()):
        raise ValueError(f"expected JOINT=VALUE (e.g. finger_joint=0), got {text[:60]!r}")
    return joint.strip(), value.strip() if equals else "0"


def _read_urdf_section(
    r: _Reader, node: Any, command_line: dict[str, str] | None = None
) -> tuple[urdf.UrdfChain, bytes]:
    """`urdf: {file, base, tip, lock, dynamics, snap_angles}`: the file is absolute, or relative
    to the spec and inside its folder (a relative path is the spec's own: it may not lead out by
    `..` or a link)."""
    node = r.mapping(node, "urdf", {"file"}, {"base", "tip", "snap_angles", "lock", "dynamics"})
    snap = _read_flag(r, node, "snap_angles", default=True, where="urdf")
    lock = _read_locks(r, node.get("lock"), command_line)
    dynamics = urdf.Dynamics(
        r.choice(node.get("dynamics", "ignore"), "urdf.dynamics",
                 tuple(d.value for d in urdf.Dynamics))
    )  # fmt: skip
    text = r.text(node["file"], "urdf.file")
    written = Path(text)
    # only a .urdf is ever read, and only as a URDF (a regular file: `files.read_input`)
    if not text or written.suffix.lower() != ".urdf" or check_free_text(text):
        raise r.fail(
            "urdf.file",
            f"expected the path of a .urdf file (absolute, or relative to the spec's folder), "
            f"got {_show(text)}",
        )
    folder = Path(r.path).parent if r.path != "<spec>" else Path.cwd()
    file = written if written.is_absolute() else folder / written
    data = _read_urdf_file(r.path, "urdf.file", file)
    base = r.text(node["base"], "urdf.base") if "base" in node else None
    tip = r.text(node["tip"], "urdf.tip") if "tip" in node else None
    chain = urdf.read_urdf(
        str(file), data, base, tip, snap, lock=lock, lock_where=(r.path, "urdf.lock"),
        dynamics=dynamics,
    )  # fmt: skip
    return chain, data


def _urdf_links(
    r: _Reader, chain: urdf.UrdfChain, overlay: Any, where: str
) -> tuple[tuple[LinkSpec, ...], tuple[sp.Expr, ...] | None]:
    """One LinkSpec per moving joint of the chain; the spec's `joints:` may add each joint's
    armature and friction (by the URDF's joint name) over the URDF's <dynamics> (the number of
    moving joints is bounded by `urdf.read_urdf`, before it reads them)."""
    by_joint = {segment.joint: segment for segment in chain.segments}
    overlay = {} if overlay is None else overlay
    if not isinstance(overlay, dict):
        raise r.fail(
            where, f"expected a mapping of URDF joint name: {{armature, ...}}, got {_kind(overlay)}"
        )
    for key in overlay:
        if key not in by_joint:
            known = ", ".join(visible(j) for j in list(by_joint)[:8])
            raise r.fail(
                _join(where, _show(key)), f"no moving joint of that name in the chain ({known})"
            )
    links, names = [], set()
    for segment in chain.segments:
        name = urdf.c_identifier(segment.joint) or "joint"
        while name in names:
            name += "_"
        names.add(name)
        defaults = {}
        if segment.damping:
            defaults["viscous"] = segment.damping
        if segment.friction:
            defaults["coulomb"] = segment.friction
        if segment.armature:
            defaults["armature"] = segment.armature
        entry = overlay.get(segment.joint, {}) or {}
        spot = _join(where, segment.joint)
        entry = r.mapping(entry, spot, set(), set(DRIVE_FIELDS) | set(BODY_FIELDS))
        segment = _body_override(r, segment, entry, spot)
        links.append(
            LinkSpec(
                name=name,
                joint=segment.kind,
                mass=sum((p.inertial.mass for p in segment.parts if p.inertial), sp.Integer(0)),
                segment=segment,
                **_read_drive(r, entry, spot, defaults),
            )
        )
    efforts = [segment.effort for segment in chain.segments]
    limits_ = None
    if any(e is not None for e in efforts):  # a joint without one is not limited, said so
        unlimited = sp.Integer(limits.UNLIMITED_TORQUE)
        limits_ = tuple(unlimited if e is None else e for e in efforts)
    return tuple(links), limits_


BODY_FIELDS = ("mass", "com", "inertia")  # a URDF joint's body, replaced (`joints:`)


def _body_override(r: _Reader, segment: Segment, entry: dict, where: str) -> Segment:
    """`segment` with its body replaced by `entry`'s mass, com and inertia, when given (all
    three): the whole body the joint moves (its child link and every link fixed to it), with
    the centre of mass in the child link's URDF frame and the inertia about the centre of mass
    in that frame's axes, as a URDF <inertial> with rpy 0 (what `identify --write-spec` writes).
    Numbers only: the URDF's bodies take no parameters."""
    given = [key for key in BODY_FIELDS if key in entry]
    if not given:
        return segment
    if len(given) != len(BODY_FIELDS):
        absent = next(key for key in BODY_FIELDS if key not in entry)
        raise r.fail(
            _join(where, absent), "missing: a joint's body is replaced as a whole (mass, com "
            "and inertia together, in the child link's frame)"
        )  # fmt: skip

    def number(value: sp.Expr, spot: str, node: Any) -> sp.Expr:
        if value.free_symbols:
            raise r.fail(spot, f"expected a number, got {_show(node)} (a URDF body takes no "
                         "parameters)")  # fmt: skip
        return value

    mass = number(r.scalar(entry["mass"], f"{where}.mass", positive=True), f"{where}.mass",
                  entry["mass"])  # fmt: skip
    com = r.vector(entry["com"], f"{where}.com", 3)
    com = tuple(number(x, f"{where}.com[{k}]", x) for k, x in enumerate(com))
    inertia = _read_inertia_tensor(r, entry["inertia"], f"{where}.inertia")
    for x in inertia:
        number(x, f"{where}.inertia", x)
    zero = (sp.Integer(0),) * 3
    body = urdf.Part(
        link=segment.parts[0].link if segment.parts else segment.joint,
        path=(),
        inertial=urdf.Inertial(mass=mass, origin=urdf.Origin(com, zero), inertia=inertia),
    )
    return dataclasses.replace(segment, parts=(body,))


def _urdf_effort_warnings(chain: urdf.UrdfChain) -> list[str]:
    missing = [s.joint for s in chain.segments if s.effort is None]
    if not missing or len(missing) == len(chain.segments):
        return []
    shown = ", ".join(f"'{visible(j)[:40]}'" for j in missing[:4])
    return [
        f"{visible(chain.file)}: joint{'s' if len(missing) > 1 else ''} {shown} "
        f"{'have' if len(missing) > 1 else 'has'} no <limit effort>: not torque-limited (limit "
        f"{limits.UNLIMITED_TORQUE:.0e}); the other joints keep their limits (torque_limits: "
        "in a spec sets them all)"
    ]


def _model_warnings(path: str, kinematics: str, gravity, links, values: dict) -> list[str]:
    """Allowed values that are usually a mistake (printed as warnings, not errors)."""
    out = []
    g = [sp.sympify(x).xreplace(values) for x in gravity]
    if kinematics != "planar" and all(x.is_number for x in g):
        gx, gy, gz = (float(x) for x in g)
        if gz > 0 and gz >= max(abs(gx), abs(gy)):
            out.append(
                f"{visible(path)}: gravity [{gx:g}, {gy:g}, {gz:g}] points up (+z): gravity is "
                "the acceleration of free fall, [0, 0, -9.81] in a z-up base frame"
            )
    for i, link in enumerate(links):
        mass = sp.sympify(link.mass).xreplace(values)
        if mass.is_number and float(mass) > limits.SUSPICIOUS_LINK_MASS:
            where = (
                f"the body of joint '{visible(link.segment.joint)[:40]}'"
                if link.segment is not None
                else f"links[{i}].mass"
            )
            out.append(
                f"{visible(path)}: {where}: {float(mass):g} kg is heavier than an arm's link "
                f"(above {limits.SUSPICIOUS_LINK_MASS} kg): masses are in kg"
            )
    return out


def urdf_spec(
    path: str,
    data: bytes,
    base: str | None = None,
    tip: str | None = None,
    lock: dict[str, str] | None = None,
) -> RobotSpec:
    """The spec a URDF alone gives: its chain from `base` (default the root) to `tip` (default
    the single leaf), ROS gravity, the robot's name made a C identifier; no controller gains,
    trajectory or simulation. `lock`: `--lock` {joint: position as written}."""
    positions = _read_locks(_Reader(path, {}), None, lock)
    chain = urdf.read_urdf(path, data, base, tip, lock=positions, lock_where=(path, "--lock"))
    gravity = tuple(sp.Rational(repr(g)) for g in ROS_GRAVITY)
    spec = _file_spec(path, data, chain, gravity, "URDF", _overrides(lock, base, tip))
    return dataclasses.replace(spec, warnings=(*_urdf_effort_warnings(chain), *spec.warnings))


def mjcf_spec(path: str, data: bytes, base: str | None = None, tip: str | None = None) -> RobotSpec:
    """The spec an MJCF file alone gives: its chain from `base` (default the world) to `tip`
    (default the single arm's last moving body), the model's gravity, armature, damping and
    frictionloss, actuator force limits, the model's name made a C identifier; no gains,
    trajectory or simulation."""
    from . import mjcf

    chain, gravity = mjcf.read_mjcf(path, data, base, tip)
    exact = tuple(sp.Rational(repr(g)) if g else sp.Integer(0) for g in gravity)
    return _file_spec(path, data, chain, exact, "MJCF", _overrides(None, base, tip))


# how each robot description names its robot, and the section of a spec that reads the file
_ROBOT_NAME = {"URDF": ("<robot name>", "urdf"), "MJCF": ("<mujoco model>", "mjcf")}


def _file_spec(path: str, data: bytes, chain, gravity, kind: str, overrides) -> RobotSpec:
    """The spec of a robot description file given alone (`urdf_spec`, `mjcf_spec`): the
    chain's links, the file's torque limits, the robot's name made a C identifier and checked
    like any robot name; no gains, trajectory or simulation."""
    where, section = _ROBOT_NAME[kind]
    # a URDF's <robot name> is required; an MJCF model's name is optional: then the file's
    name = urdf.c_identifier(chain.robot or (Path(path).stem if kind == "MJCF" else ""))
    problem = None
    if not name or len(name) > MAX_NAME:
        problem = f"the robot's name {_show(chain.robot)} gives no C identifier"
    elif reserved.robot_clash(name):
        problem = f"the robot's name {name!r} is {reserved.robot_clash(name)}"
    if problem:
        raise SpecError(
            path, where, f"{problem}; write a spec with another name: and {section}: {{file: ...}}"
        )
    links, efforts = _urdf_links(_Reader(path, {}), chain, None, "joints")
    description = f"from the {kind} {Path(path).name}, {chain.base} to {chain.tip}"
    if check_free_text(description):
        description = f"from a {kind} file"
    return RobotSpec(
        path=path,
        source_text=data.decode("utf-8"),
        name=name,
        description=description,
        kinematics="urdf",
        gravity=gravity,  # type: ignore[arg-type]
        parameters={},
        links=links,
        torque_limits=efforts,
        notes=chain.notes,
        description_file=path,
        overrides=overrides,
        warnings=tuple(_model_warnings(path, "urdf", gravity, links, {})),
    )


def _overrides(
    lock: dict[str, str] | None, base: str | None = None, tip: str | None = None
) -> tuple[str, ...]:
    """The command-line options that change the robot read from a file, as the fingerprint
    (and so the cache) keys on them."""
    ends = [f"--{end} {value}" for end, value in (("base", base), ("tip", tip)) if value]
    locks = [f"--lock {joint}={value}" for joint, value in sorted((lock or {}).items())]
    return (*ends, *locks)


def _too_large_file() -> str:
    return f"a spec is at most {limits.MAX_SPEC_BYTES} bytes (see Limits in docs/spec-format.md)"


def parse_spec(text: str, path: str = "<spec>", lock: dict[str, str] | None = None) -> RobotSpec:
    if len(text) > limits.MAX_SPEC_BYTES or len(text.encode("utf-8", "replace")) > (
        limits.MAX_SPEC_BYTES
    ):
        raise SpecError(path, "", _too_large_file())
    budget = _EXPRESSION_BUDGET.set([limits.MAX_TOTAL_EXPRESSION_CHARS])
    try:
        return _parse_spec(text, path, lock)
    finally:
        _EXPRESSION_BUDGET.reset(budget)


def _parse_spec(text: str, path: str, lock: dict[str, str] | None = None) -> RobotSpec:
    try:
        tree = _load_yaml(text)  # safe: a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        if isinstance(exc, yaml.reader.ReaderError):  # a character YAML does not allow
            where = _reader_position(text, exc.position)
            problem = (
                f"the character U+{exc.character:04X} is not allowed in YAML (control "
                "characters other than tab and newline); remove it"
                if isinstance(exc.character, int)
                else "invalid text"
            )
        if isinstance(exc, _LimitError):
            kind, problem = "YAML too large", f"{problem} (see Limits in docs/spec-format.md)"
        elif isinstance(exc, yaml.constructor.ConstructorError):
            kind = "YAML error"
        else:
            kind = "YAML syntax error"
        raise SpecError(path, where, f"{kind}: {_clip(problem)}") from None
    except (ValueError, OverflowError) as exc:  # a constructor's own: a date like 2001-02-30
        raise SpecError(
            path,
            "",
            f"YAML error: a value cannot be read ({type(exc).__name__}: {_clip(str(exc))})",
        ) from None

    common_optional = {
        "description",
        "parameters",
        "controller",
        "trajectory",
        "simulation",
        "torque_limits",
        "reference",
        "references",
        "gain_shapes",
        "paper_findings",
        "runtime",
        "regressor",
        "payload",
    }
    bootstrap = _Reader(path, {})
    from_urdf = isinstance(tree, dict) and "urdf" in tree
    if from_urdf:  # the robot from a URDF file; the spec adds what a URDF lacks
        for key in ("kinematics", "links"):
            if key in tree:
                raise bootstrap.fail(
                    key,
                    f"a spec with urdf: takes its kinematics and links from the URDF; remove "
                    f"{key}: (or urdf:, to describe the robot in the spec)",
                )
        bootstrap.mapping(tree, "", {"name", "urdf"}, common_optional | {"gravity", "joints"})
    else:
        bootstrap.mapping(tree, "", {"name", "kinematics", "gravity", "links"}, common_optional)

    name = bootstrap.identifier(
        tree["name"], "name", _NAME_RE, "a lower-case C identifier ([a-z][a-z0-9_]*)"
    )
    clash = reserved.robot_clash(name)
    if clash:
        raise bootstrap.fail("name", f"{name!r} is {clash}; choose another name")
    description = bootstrap.free_text(tree.get("description", ""), "description")

    parameters, symbols = _read_parameters(tree.get("parameters", {}) or {}, path)
    r = _Reader(path, symbols, {s: v for s, v in parameters.items() if v is not None})

    inputs: tuple[tuple[str, str], ...] = ()
    notes: tuple[str, ...] = ()
    urdf_limits = None
    description_file = None
    if from_urdf:
        kinematics = "urdf"
        chain, data = _read_urdf_section(r, tree["urdf"], lock)
        links, urdf_limits = _urdf_links(r, chain, tree.get("joints"), "joints")
        inputs = ((Path(chain.file).name, hashlib.sha256(data).hexdigest()),)
        description_file = chain.file
        notes = chain.notes
        gravity = r.vector(tree.get("gravity", list(ROS_GRAVITY)), "gravity", 3)
    else:
        if lock:
            raise r.fail("--lock", "locks joints of a URDF; this spec has no urdf: section")
        kinematics = bootstrap.choice(tree["kinematics"], "kinematics", KINEMATICS)
        gravity = r.vector(tree["gravity"], "gravity", 3)
        if not isinstance(tree["links"], list) or not tree["links"]:
            raise r.fail("links", "expected a non-empty list of links, base to tip")
        if len(tree["links"]) > limits.MAX_LINKS:
            raise r.fail(
                "links",
                f"{len(tree['links'])} links; at most {limits.MAX_LINKS} joints are supported "
                "(derivation time and memory grow fast with the number of joints)",
            )
        links = tuple(
            _read_link(r, node, f"links[{i}]", kinematics, i)
            for i, node in enumerate(tree["links"])
        )
    names = [link.name for link in links]
    if len(set(names)) != len(names):
        raise r.fail("links", f"link names must be unique, got {names}")
    n = len(links)

    gain_shapes = _read_gain_shapes(path, tree.get("gain_shapes", {}))
    shape_names = tuple(sorted(set(GAIN_SHAPES) | set(gain_shapes)))
    controllers, friction_feedforward = (
        _read_controller(r, tree.get("controller"), n, shape_names)
        if "controller" in tree
        else ({}, True)
    )
    revolute = tuple(link.joint == "revolute" for link in links)
    trajectory = None
    if "trajectory" in tree:
        traj = r.mapping(tree["trajectory"], "trajectory", {"q_d"}, set())
        trajectory = _read_trajectory(r, traj["q_d"], revolute)
    simulation = _read_simulation(r, tree["simulation"], revolute) if "simulation" in tree else None
    torque_limits = urdf_limits  # a URDF's <limit effort>, unless the spec gives its own
    if "torque_limits" in tree:
        torque_limits = r.vector(tree["torque_limits"], "torque_limits", n, positive=True)
    references = _read_references(r, tree, n)
    adaptive = _read_adaptive(r, (tree.get("controller") or {}).get("adaptive"), n)
    regressor = _read_flag(bootstrap, tree, "regressor") or adaptive is not None
    payload = _read_payload(r, tree.get("payload"), chain if from_urdf else None)
    runtime, nonnegative = _read_runtime(
        r, tree.get("runtime"), parameters, links, gravity, regressor, payload
    )
    believed = _read_believed(r, tree.get("simulation"), runtime, nonnegative)
    warnings = _model_warnings(path, kinematics, gravity, links, r.values)
    if from_urdf and "torque_limits" not in tree:
        warnings = _urdf_effort_warnings(chain) + warnings

    return RobotSpec(
        path=path,
        source_text=text,
        name=name,
        description=description,
        kinematics=kinematics,
        gravity=gravity,  # type: ignore[arg-type]
        parameters=parameters,
        links=links,
        controllers=controllers,
        trajectory=trajectory,
        simulation=simulation,
        torque_limits=torque_limits,
        references=references,
        gain_shapes=gain_shapes,
        paper_findings=_read_flag(bootstrap, tree, "paper_findings"),
        friction_feedforward=friction_feedforward,
        inputs=inputs,
        description_file=description_file,
        notes=notes,
        runtime=runtime,
        runtime_nonnegative=nonnegative,
        adaptive=adaptive,
        believed=believed,
        regressor=regressor,
        warnings=tuple(warnings),
        payload=payload,
        overrides=_overrides(lock),
    )


def _read_payload(r: _Reader, node: Any, chain: urdf.UrdfChain | None) -> PayloadSpec | None:
    """`payload: {mass, com, inertia, link}`: a rigid payload or tool on the last body."""
    if node is None:
        return None
    optional = {"com", "inertia"} | ({"link"} if chain is not None else set())
    node = r.mapping(node, "payload", {"mass"}, optional)
    link = None
    if chain is not None:
        link = r.text(node["link"], "payload.link") if "link" in node else chain.tip
        rigid = [part.link for part in chain.segments[-1].parts]
        if link not in rigid:
            shown = ", ".join(visible(name) for name in rigid[:8])
            raise r.fail("payload.link", f"{_show(link)} is not a link of the last body ({shown})")
    return PayloadSpec(
        mass=r.scalar(node["mass"], "payload.mass", nonnegative=True),
        com=r.vector(node.get("com", [0, 0, 0]), "payload.com", 3),  # type: ignore[arg-type]
        inertia=_read_inertia_tensor(
            r, node.get("inertia", {"xx": 0, "yy": 0, "zz": 0}), "payload.inertia"
        ),  # fmt: skip
        link=link,
    )


def _read_adaptive(r: _Reader, node, n: int) -> AdaptiveSpec | None:
    """controller.adaptive: {lambda: [n > 0], kd: [n > 0], gamma: > 0}."""
    if node is None:
        return None
    where = "controller.adaptive"
    node = r.mapping(node, where, {"lambda", "kd", "gamma"}, set())
    return AdaptiveSpec(
        lam=r.vector(node["lambda"], f"{where}.lambda", n, positive=True),
        kd=r.vector(node["kd"], f"{where}.kd", n, positive=True),
        gamma=r.scalar(node["gamma"], f"{where}.gamma", positive=True),
    )


def _read_believed(r: _Reader, simulation, runtime, nonnegative) -> dict:
    """simulation.controller_parameters: {run-time parameter: value the controllers use}."""
    if not isinstance(simulation, dict) or "controller_parameters" not in simulation:
        return {}
    where = "simulation.controller_parameters"
    node = simulation["controller_parameters"]
    if not isinstance(node, dict) or not node:
        raise r.fail(where, f"expected a mapping of run-time parameter: value, got {_kind(node)}")
    by_name = {s.name: s for s in runtime}
    out = {}
    for key, raw in node.items():
        if key not in by_name:
            known = ", ".join(by_name) or "none: the spec has no runtime list"
            raise r.fail(f"{where}.{_show(key)}", f"expected a run-time parameter ({known})")
        symbol = by_name[key]
        out[symbol] = _resolved(r, raw, f"{where}.{key}", nonnegative=symbol in nonnegative)
    return out


def _runtime_roles(links, gravity, payload: PayloadSpec | None = None) -> tuple[dict, dict, dict]:
    """Where each parameter symbol enters the model: {symbol: [field, ...]} of the fields whose
    value must stay >= 0 (masses, principal inertias, drives), of the angle fields and of the
    other geometry (lengths, gravity), which the regressor needs as numbers."""
    nonnegative: dict = {}
    angles: dict = {}
    geometry: dict = {}

    def note(target: dict, expr, where: str):
        if expr is None:
            return
        for s in sp.sympify(expr).free_symbols:
            target.setdefault(s, []).append(where)

    for i, link in enumerate(links):
        where = f"links[{i}]"
        note(nonnegative, link.mass, f"{where}.mass")
        note(nonnegative, link.inertia_zz, f"{where}.inertia")
        if link.inertia is not None:
            for k, (r_, c_) in (("xx", (0, 0)), ("yy", (1, 1)), ("zz", (2, 2))):
                note(nonnegative, link.inertia[r_, c_], f"{where}.inertia.{k}")
        for key in ("armature", "viscous", "coulomb", "coulomb_velocity"):
            note(nonnegative, getattr(link, key), f"{where}.{key}")
        for key, label in (("offset", "offset"), ("com_angle", "com.angle"), ("alpha", "alpha"),
                           ("theta", "theta")):  # fmt: skip
            note(angles, getattr(link, key), f"{where}.{label}")
        for key in ("length", "a", "d"):
            note(geometry, getattr(link, key), f"{where}.{key}")
    for i, g in enumerate(gravity):
        note(geometry, g, f"gravity[{i}]")
    if payload is not None:
        note(nonnegative, payload.mass, "payload.mass")
        for k, (r_, c_) in (("xx", (0, 0)), ("yy", (1, 1)), ("zz", (2, 2))):
            note(nonnegative, payload.inertia[r_, c_], f"payload.inertia.{k}")
    return nonnegative, angles, geometry


def _read_runtime(
    r: _Reader, node, parameters: dict, links, gravity, regressor: bool, payload=None
):
    """`runtime: [name, ...]`: parameters the generated code takes as inputs."""
    if node is None:
        return (), frozenset()
    if not isinstance(node, list) or not node:
        raise r.fail("runtime", f"expected a non-empty list of parameter names, got {_kind(node)}")
    _check_count(r, node, "runtime", limits.MAX_PARAMETERS)
    by_name = {s.name: s for s in parameters}
    nonnegative, angles, geometry = _runtime_roles(links, gravity, payload)
    out: list[sp.Symbol] = []
    for i, name in enumerate(node):
        where = f"runtime[{i}]"
        if not isinstance(name, str) or name not in by_name:
            known = ", ".join(sorted(by_name)[:8]) or "none"
            raise r.fail(where, f"expected the name of a parameter (parameters: {known})")
        symbol = by_name[name]
        if parameters[symbol] is None:
            raise r.fail(where, f"parameter {name!r} has no value: a run-time parameter needs "
                         "one, the generated code's default")  # fmt: skip
        # a C struct field and a Python keyword argument of every generated function
        clash = reserved.runtime_clash(name)
        if clash:
            raise r.fail(where, f"{name!r} is {clash}; rename the parameter")
        if symbol in out:
            raise r.fail(where, f"{name!r} is listed twice")
        if symbol in angles:
            raise r.fail(where, f"{name!r} sets an angle ({angles[symbol][0]}); a run-time "
                         "parameter may set masses, lengths, centres of mass, inertias, gravity "
                         "and drives, not a constant angle of the geometry")  # fmt: skip
        if regressor and symbol in geometry:
            raise r.fail(where, f"{name!r} sets {geometry[symbol][0]}; with the regressor (or "
                         "the adaptive law) a run-time parameter may set masses, centres of "
                         "mass, inertias and drives only: Y is built for one geometry")  # fmt: skip
        if symbol in nonnegative and sp.sympify(parameters[symbol]) < 0:
            raise r.fail(where, f"{name!r} sets {nonnegative[symbol][0]}, so it must be >= 0, "
                         f"but its value is {parameters[symbol]}")  # fmt: skip
        out.append(symbol)
    chosen = frozenset(s for s in out if s in nonnegative)
    _check_denominators(r, links, gravity, parameters, out, chosen)
    return tuple(out), chosen


def _check_denominators(r: _Reader, links, gravity, parameters: dict, runtime, nonnegative):
    """A run-time parameter may enter a denominator (a payload's mass in a combined centre of
    mass, m3 c / (m3 + mp)) only where the denominator cannot vanish for any admissible value
    (>= 0 for a mass, an inertia or a drive, any real otherwise): the generated code divides
    by it at run time and the proofs hold where it is nonzero."""
    admissible = {s: sp.Dummy(s.name, nonnegative=True) if s in nonnegative else
                  sp.Dummy(s.name, real=True) for s in runtime}  # fmt: skip
    values = {s: v for s, v in parameters.items() if s not in admissible and v is not None}
    fields = [(f"gravity[{i}]", g) for i, g in enumerate(gravity)]
    for i, link in enumerate(links):
        for key in ("mass", "length", "com_distance", "inertia_zz", "a", "d", "armature",
                    "viscous", "coulomb", "coulomb_velocity"):  # fmt: skip
            fields.append((f"links[{i}].{key.replace('_distance', '.distance')}",
                           getattr(link, key)))  # fmt: skip
        fields += [(f"links[{i}].com[{k}]", c) for k, c in enumerate(link.com or ())]
        if link.inertia is not None:
            fields += [(f"links[{i}].inertia", e) for e in link.inertia]
    for where, expr in fields:
        if expr is None or not (sp.sympify(expr).free_symbols & set(admissible)):
            continue
        for power in sp.sympify(expr).atoms(sp.Pow):
            base = power.base
            if not (power.exp.is_negative and base.free_symbols & set(admissible)):
                continue
            at = sp.sympify(base).xreplace(values).xreplace(admissible)
            if not (at.is_positive or at.is_negative):
                names = ", ".join(sorted(s.name for s in base.free_symbols & set(admissible)))
                raise r.fail(where, f"the denominator {sp.sstr(base)} may be 0 for an "
                             f"admissible value of the run-time parameter(s) {names} (masses, "
                             "inertias and drives >= 0, others any real); write the expression "
                             "so that it cannot (m3 + mp with m3 > 0)")  # fmt: skip


def _read_flag(r: _Reader, tree: dict, key: str, default: bool = False, where: str = "") -> bool:
    value = tree.get(key, default)
    if not isinstance(value, bool):
        raise r.fail(_join(where, key), f"expected true or false, got {_kind(value)}")
    return value


def _read_parameters(
    node: Any, path: str
) -> tuple[dict[sp.Symbol, sp.Expr | None], dict[str, sp.Symbol]]:
    r = _Reader(path, {})
    if not isinstance(node, dict):
        raise r.fail("parameters", f"expected a mapping of name: value, got {_kind(node)}")
    _check_count(r, node, "parameters", limits.MAX_PARAMETERS)
    symbols: dict[str, sp.Symbol] = {}
    values: dict[sp.Symbol, sp.Expr | None] = {}
    for key in node:
        where = f"parameters.{key}"
        if (
            not isinstance(key, str)
            or len(key) > MAX_NAME
            or not _PARAM_RE.fullmatch(key)
            or key in _RESERVED
            or key in _FUNCTIONS
            or keyword.iskeyword(key)
            or reserved.JOINT_SYMBOL.fullmatch(key)  # q1, c1, q_d1, kp1: the derivation's
        ):
            raise r.fail(
                where,
                "expected a parameter name (letters, digits, _; not a reserved name: "
                "t, pi, E, I, S, N, O, Q, a function, a Python keyword, q1, dq1, s1, c1, "
                "q_d1, kp1, ...)",
            )
        symbols[key] = sp.Symbol(key, real=True)
    for key, raw in node.items():
        sym = symbols[key]
        if raw is None:
            values[sym] = None  # stays symbolic: derivation works, code generation asks for a value
            continue
        # a parameter's value may itself carry an angle unit; it may not refer to other parameters
        reader = _Reader(path, {}, parameter_names=frozenset(symbols))
        values[sym] = reader.scalar(raw, f"parameters.{key}", angle=True)
    return values, symbols


DRIVE_FIELDS = ("armature", "viscous", "coulomb", "coulomb_velocity")


def _read_drive(r: _Reader, node: dict, where: str, defaults: dict | None = None) -> dict:
    """The optional drive fields of one joint: armature, viscous, coulomb, coulomb_velocity."""
    out = dict(defaults or {})
    for key in ("armature", "viscous", "coulomb"):
        if key in node:
            out[key] = r.scalar(node[key], f"{where}.{key}", nonnegative=True)
    if "coulomb_velocity" in node:
        out["coulomb_velocity"] = r.scalar(
            node["coulomb_velocity"], f"{where}.coulomb_velocity", positive=True
        )
    return out


def _read_link(r: _Reader, node: Any, where: str, kinematics: str, index: int) -> LinkSpec:
    common_required = {"joint", "mass", "com", "inertia"}
    optional = {"name", *DRIVE_FIELDS}
    if kinematics == "planar":
        node = r.mapping(node, where, common_required | {"length"}, optional | {"offset"})
    else:
        node = r.mapping(node, where, common_required | {"a", "alpha", "d"}, optional | {"theta"})
    name = r.identifier(
        node.get("name", f"link{index + 1}"), f"{where}.name", _PARAM_RE, "an identifier"
    )
    joint = r.choice(node["joint"], f"{where}.joint", JOINT_TYPES)
    mass = r.scalar(node["mass"], f"{where}.mass", nonnegative=True)
    drive = _read_drive(r, node, where)

    if kinematics == "planar":
        com = r.mapping(node["com"], f"{where}.com", {"distance"}, {"angle"})
        inertia_zz = r.scalar(node["inertia"], f"{where}.inertia", nonnegative=True)
        return LinkSpec(
            name=name,
            joint=joint,
            mass=mass,
            length=r.scalar(node["length"], f"{where}.length"),
            offset=r.scalar(node.get("offset", 0), f"{where}.offset", angle=True, turn_check=True),
            com_distance=r.scalar(com["distance"], f"{where}.com.distance"),
            com_angle=r.scalar(
                com.get("angle", 0), f"{where}.com.angle", angle=True, turn_check=True
            ),
            inertia_zz=inertia_zz,
            **drive,
        )

    com3 = r.vector(node["com"], f"{where}.com", 3)
    inertia = _read_inertia_tensor(r, node["inertia"], f"{where}.inertia")
    return LinkSpec(
        name=name,
        joint=joint,
        mass=mass,
        a=r.scalar(node["a"], f"{where}.a"),
        alpha=r.scalar(node["alpha"], f"{where}.alpha", angle=True, turn_check=True),
        d=r.scalar(node["d"], f"{where}.d"),
        theta=r.scalar(node.get("theta", 0), f"{where}.theta", angle=True, turn_check=True),
        com=com3,  # type: ignore[arg-type]
        inertia=inertia,
        **drive,
    )


def _read_inertia_tensor(r: _Reader, node: Any, where: str) -> sp.Matrix:
    """A centroidal inertia tensor: a 3x3 list or {xx, yy, zz, xy, xz, yz}; symmetric and PSD."""
    if isinstance(node, dict):
        node = r.mapping(node, where, {"xx", "yy", "zz"}, {"xy", "xz", "yz"})
        get = {
            k: r.scalar(node.get(k, 0), f"{where}.{k}")
            for k in ("xx", "yy", "zz", "xy", "xz", "yz")
        }
        tensor = sp.Matrix(
            [
                [get["xx"], get["xy"], get["xz"]],
                [get["xy"], get["yy"], get["yz"]],
                [get["xz"], get["yz"], get["zz"]],
            ]
        )
    else:
        tensor = r.matrix(node, where, 3, 3)
        for i in range(3):
            for j in range(i + 1, 3):
                if sp.simplify(tensor[i, j] - tensor[j, i]) != 0:
                    raise r.fail(
                        f"{where}[{i}][{j}]",
                        f"inertia tensor must be symmetric: [{i}][{j}] = {tensor[i, j]} but "
                        f"[{j}][{i}] = {tensor[j, i]}",
                    )
    tensor_values = tensor.xreplace(r.values) if r.values else tensor
    if all(v.is_number for v in tensor_values):
        # Sylvester's criterion for semi-definiteness needs all principal minors, not leading ones
        for rows in ((0,), (1,), (2,), (0, 1), (0, 2), (1, 2), (0, 1, 2)):
            minor = tensor_values.extract(list(rows), list(rows)).det()
            if minor < 0:
                raise r.fail(
                    where,
                    "inertia tensor must be positive semi-definite "
                    f"(principal minor over axes {rows} is {sp.N(minor, 6)})",
                )
    return tensor


def _read_gain_shapes(path: str, node: Any) -> dict[str, GainShape]:
    """Shapes k(x) = K * factor(x, a) written in the spec; the proof stage checks them all."""
    r = _Reader(path, {"x": SHAPE_X, "a": SHAPE_A})
    if not isinstance(node, dict):
        raise r.fail("gain_shapes", f"expected a mapping of name: shape, got {_kind(node)}")
    _check_count(r, node, "gain_shapes", limits.MAX_GAIN_SHAPES)
    shapes = {}
    for name, body in node.items():
        where = f"gain_shapes.{name}"
        if (
            not isinstance(name, str)
            or len(name) > MAX_NAME
            or not _PARAM_RE.fullmatch(name)
            or name in GAIN_SHAPES
        ):
            raise r.fail(
                where,
                "expected a new shape name (an identifier, not a built-in shape: "
                f"{', '.join(sorted(GAIN_SHAPES))})",
            )
        body = r.mapping(body, where, {"factor"}, {"description"})
        if not isinstance(body["factor"], str):
            raise r.fail(
                f"{where}.factor", "expected an expression of x and a, e.g. '1/(a + x**2)'"
            )
        factor = r.scalar(body["factor"], f"{where}.factor")
        description = r.free_text(
            body.get("description", f"k(x) = K * ({factor})"), f"{where}.description"
        )
        shapes[name] = GainShape(
            name=name,
            description=description,
            factor=lambda x, a, f=factor: f.xreplace({SHAPE_X: x, SHAPE_A: a}),
            uses_parameter=factor.has(SHAPE_A),
        )
    return shapes


def _read_gains(
    r: _Reader, node: Any, where: str, n: int, nonlinear: bool, shapes: tuple[str, ...]
) -> GainSpec:
    if nonlinear:
        node = r.mapping(
            node, where, {"kp", "kv", "alpha", "beta"}, {"kp_shape", "kv_shape", "kv_argument"}
        )
    else:
        node = r.mapping(node, where, {"kp", "kv"}, set())
    kp = r.vector(node["kp"], f"{where}.kp", n, positive=True)
    kv = r.vector(node["kv"], f"{where}.kv", n, positive=True)
    if not nonlinear:
        return GainSpec(kp=kp, kv=kv)
    return GainSpec(
        kp=kp,
        kv=kv,
        kp_shape=r.choice(node.get("kp_shape", "inverse_abs"), f"{where}.kp_shape", shapes),
        kv_shape=r.choice(node.get("kv_shape", "inverse_abs"), f"{where}.kv_shape", shapes),
        alpha=r.vector(node["alpha"], f"{where}.alpha", n, positive=True),
        beta=r.vector(node["beta"], f"{where}.beta", n, positive=True),
        kv_argument=r.choice(node.get("kv_argument", "de"), f"{where}.kv_argument", KV_ARGUMENTS),
    )


# the laws whose gains a spec may give: section -> whether it has shapes and alpha, beta
GAIN_SECTIONS = {"linear": False, "nonlinear": True, "computed_torque": False, "pd_gravity": False}


def _read_controller(
    r: _Reader, node: Any, n: int, shapes: tuple[str, ...]
) -> tuple[dict[str, GainSpec], bool]:
    """The gains of each law, and whether the laws feed friction forward (default: yes)."""
    node = r.mapping(
        node, "controller", set(), {*GAIN_SECTIONS, "friction_feedforward", "adaptive"}
    )
    friction_feedforward = _read_flag(
        r, node, "friction_feedforward", default=True, where="controller"
    )
    out: dict[str, GainSpec] = {}
    for section, shaped in GAIN_SECTIONS.items():
        if section in node:
            out[section] = _read_gains(r, node[section], f"controller.{section}", n, shaped, shapes)
    return out, friction_feedforward


def _read_simulation(r: _Reader, node: Any, revolute: tuple[bool, ...]) -> SimulationSpec:
    n = len(revolute)
    node = r.mapping(
        node, "simulation", {"t_final"}, {"q0", "dq0", "rate_hz", "claims", "controller_parameters"}
    )
    zeros = [0] * n
    claims_node = node.get("claims", [])
    if not isinstance(claims_node, list):
        raise r.fail("simulation.claims", f"expected a list, got {_kind(claims_node)}")
    _check_count(r, claims_node, "simulation.claims", limits.MAX_CLAIMS)
    claims = []
    for i, c in enumerate(claims_node):
        where = f"simulation.claims[{i}]"
        c = r.mapping(
            c, where, {"controller", "source", "text", "kind"}, {"joint", "settling_time"}
        )
        kind = r.choice(c["kind"], f"{where}.kind", CLAIM_KINDS)
        if kind == "settling" and ("settling_time" not in c or "joint" not in c):
            raise r.fail(where, "a settling claim needs 'joint' and 'settling_time'")
        joint = c.get("joint")
        if joint is not None and (
            isinstance(joint, bool) or not isinstance(joint, int) or not 1 <= joint <= n
        ):
            raise r.fail(
                f"{where}.joint", f"expected a joint number from 1 to {n}, got {_show(joint)}"
            )
        claims.append(
            ClaimSpec(
                controller=r.choice(
                    c["controller"], f"{where}.controller", ("linear", "nonlinear")
                ),
                source=r.free_text(c["source"], f"{where}.source"),
                text=r.free_text(c["text"], f"{where}.text"),
                kind=kind,
                joint=joint,
                settling_time=(
                    _resolved(r, c["settling_time"], f"{where}.settling_time", positive=True)
                    if "settling_time" in c
                    else None
                ),
            )
        )
    t_final = r.scalar(node["t_final"], "simulation.t_final", positive=True)
    rate_hz = r.scalar(node.get("rate_hz", 1000), "simulation.rate_hz", positive=True)
    _check_simulation_steps(r, t_final, rate_hz)
    return SimulationSpec(
        t_final=t_final,
        q0=_read_positions(r, node.get("q0", zeros), "simulation.q0", revolute),
        dq0=r.vector(node.get("dq0", zeros), "simulation.dq0", n),
        rate_hz=rate_hz,
        claims=tuple(claims),
    )


def _read_trajectory(r: _Reader, node: Any, revolute: tuple[bool, ...]) -> tuple:
    """q_d(t), one expression of t per joint; angles (units allowed) for revolute joints."""
    return _per_joint(r, node, "trajectory.q_d", revolute, allow_time=True)


def _read_positions(r: _Reader, node: Any, where: str, revolute: tuple[bool, ...]) -> tuple:
    """Joint positions: angles (units allowed, a full turn at most without one) or lengths."""
    return _per_joint(r, node, where, revolute, turn_check=True)


def _per_joint(
    r: _Reader,
    node: Any,
    where: str,
    revolute: tuple[bool, ...],
    *,
    allow_time: bool = False,
    turn_check: bool = False,
) -> tuple:
    """One scalar per joint, an angle where the joint is revolute (`turn_check`: at most a full
    turn without a unit, for revolute joints)."""
    if not isinstance(node, list):
        raise r.fail(where, f"expected a list, got {_kind(node)}")
    if len(node) != len(revolute):
        raise r.fail(where, f"expected {len(revolute)} entries, got {len(node)}")
    return tuple(
        r.scalar(
            v, f"{where}[{i}]", angle=rot, allow_time=allow_time, turn_check=turn_check and rot
        )
        for i, (v, rot) in enumerate(zip(node, revolute, strict=True))
    )


def _check_simulation_steps(r: _Reader, t_final: sp.Expr, rate_hz: sp.Expr) -> None:
    """Memory and time of `simulate` grow with t_final * rate_hz (limits.MAX_SIMULATION_STEPS)."""
    t_value, rate_value = t_final.xreplace(r.values), rate_hz.xreplace(r.values)
    if not (t_value.is_number and rate_value.is_number):
        return  # a symbolic parameter: `simulate` asks for its value
    if float(rate_value) > limits.MAX_RATE_HZ:
        raise r.fail(
            "simulation.rate_hz", f"expected at most {limits.MAX_RATE_HZ:g} Hz, got {rate_value}"
        )
    problem = limits.simulation_steps_problem(float(t_value), float(rate_value))
    if problem:
        raise r.fail("simulation.t_final", problem)


def _resolved(r: _Reader, node: Any, where: str, **kw) -> sp.Expr:
    """A number about the paper (a tolerance, a stated time), not about the model: parameter
    names are resolved to their values here, and a symbolic one cannot stand in for it."""
    value = r.scalar(node, where, **kw).xreplace(r.values)
    if not value.is_number:
        raise r.fail(where, f"expected a number, got {_show(node)} (a parameter without a value)")
    return value


def _check_count(r: _Reader, node: dict | list, where: str, most: int) -> None:
    if len(node) > most:
        raise r.fail(
            where, f"{len(node)} entries; at most {most} (see Limits in docs/spec-format.md)"
        )


def _read_references(r: _Reader, tree: dict, n: int) -> tuple[ReferenceSpec, ...]:
    if "reference" in tree and "references" in tree:
        raise r.fail("references", "give either 'reference' or 'references', not both")
    if "reference" in tree:
        nodes = [("reference", tree["reference"])]
    elif "references" in tree:
        if not isinstance(tree["references"], list):
            raise r.fail("references", f"expected a list, got {_kind(tree['references'])}")
        _check_count(r, tree["references"], "references", limits.MAX_REFERENCES)
        nodes = [(f"references[{i}]", v) for i, v in enumerate(tree["references"])]
    else:
        return ()
    q = tuple(sp.Symbol(f"q{i + 1}", real=True) for i in range(n))
    dq = tuple(sp.Symbol(f"dq{i + 1}", real=True) for i in range(n))
    out = []
    for where, node in nodes:
        node = r.mapping(
            node,
            where,
            {"source"},
            {"tolerance", "mass_matrix", "coriolis_matrix", "gravity_vector", "symbolic"},
        )
        symbolic = node.get("symbolic", False)
        if not isinstance(symbolic, bool):
            raise r.fail(f"{where}.symbolic", f"expected true or false, got {_kind(symbolic)}")
        mats: dict[str, sp.Matrix | None] = {}
        for key, is_vector, variables in (
            ("mass_matrix", False, q),
            ("coriolis_matrix", False, q + dq),
            ("gravity_vector", True, q),
        ):
            if key not in node:
                mats[key] = None
            elif is_vector:
                mats[key] = sp.Matrix(r.vector(node[key], f"{where}.{key}", n, allow_q=variables))
            else:
                mats[key] = r.matrix(node[key], f"{where}.{key}", n, n, allow_q=variables)
        out.append(
            ReferenceSpec(
                source=r.free_text(node["source"], f"{where}.source"),
                tolerance=_resolved(
                    r, node.get("tolerance", 0), f"{where}.tolerance", nonnegative=True
                ),
                symbolic=symbolic,
                **mats,
            )
        )
    return tuple(out)
