"""xacro input: expand a `.xacro` robot description into URDF without running its author's code.

xacro evaluates every `${...}` as Python (`eval` with the builtins removed and names starting
with `__` refused) and every `$(...)` as a ROS substitution (`$(eval ...)` is Python again,
`$(find ...)`, `$(env ...)` read the machine). That is not a sandbox: `python.vars`,
`python.type` and string keys reach every dunder without writing one (`vars(type)['__sub' +
'classes__']`), so a description a user was sent could run code. pdcodegen therefore checks the
whole document, and every file it includes, before xacro sees it, and expands only what passes:

- `${...}`: a Python expression of numbers, strings without `$`, `{` or `}`, names (properties,
  macro parameters, `pi` and the math functions; nothing starting with `_`, none of xacro's
  `python`, `xacro`, `type`, `vars`, ... helpers), arithmetic, comparisons, `and`/`or`/`not`,
  `a if c else b`, and calls of the math functions only; `**` only with a constant exponent of at
  most 16 in magnitude (no towers);
- `$(...)`: only `$(arg NAME)`, whose value (`--xacro-arg NAME:=VALUE`, or the `<xacro:arg>`
  default) must itself be a number or a plain word;
- `<xacro:include filename>`: a literal relative path inside the description's folder, of a
  regular file, checked the same way (at most `MAX_FILES` files).

Anything else is refused with one line naming the file, the element and the expression, and the
command a user runs where they trust the file (`xacro FILE > robot.urdf`). The expansion itself
runs in a child process with bounded memory, CPU time and output, so what is left (a string
repeated a billion times) cannot take the machine down either.
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

from ..errors import SpecError
from ..safe_text import visible
from . import urdf

XACRO_NS = "http://www.ros.org/wiki/xacro"
MAX_FILES = 50
MAX_EXPRESSION_CHARS = 500
MAX_EXPONENT = 16
CHILD_SECONDS = 30
CHILD_BYTES = 2 * 1024**3
MATH_FUNCTIONS = frozenset(
    "sin cos tan asin acos atan atan2 sinh cosh tanh sqrt exp log log10 radians degrees fabs "
    "floor ceil fmod hypot copysign abs min max float int round pow".split()
)
# xacro's own helpers and the builtins it exposes: any of them reaches Python's object model
HELPERS = frozenset(
    "python xacro list dict map len str bool type vars sorted range load_yaml abs_filename "
    "dotify arg tokenize fatal message warning error print_location eval exec open getattr "
    "setattr globals locals compile input".split()
)
_ARG_VALUE = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?|[A-Za-z][A-Za-z0-9_.-]{0,63}")
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,63}")
# xacro's lexer (xacro/__init__.py LEXER): $$ escapes, ${expr} without }, $(ext) without )
_TOKEN = re.compile(r"\$\$+[{(]|\$\{[^}]*\}|\$\([^)]*\)")
_REFUSED = "refused: it could run code or read other files ({why}); expand it where you trust it: "


def _fail(path: str, where: str, why: str) -> SpecError:
    shown = visible(Path(path).name)
    return SpecError(path, where, _REFUSED.format(why=why) + f"`xacro {shown} > robot.urdf`")


class _Checker:
    """Walks a description and the files it includes; raises on the first thing not allowed."""

    def __init__(self, root: Path, args: dict[str, str]):
        self.root = root.resolve()
        self.args = dict(args)
        self.files = 0

    def file(self, path: Path) -> None:
        self.files += 1
        if self.files > MAX_FILES:
            raise _fail(str(path), "<xacro:include>", f"more than {MAX_FILES} files")
        data = _read(path)
        tree = urdf._xml_root(str(path), urdf._checked_text(str(path), data))
        for element in tree.iter():
            if not isinstance(element.tag, str):
                continue
            where = _element(element)
            for key, value in element.attrib.items():
                self.text(str(path), f"{where} {_local(key)}=", value)
            for text in (element.text, element.tail):
                if text and "$" in text:
                    self.text(str(path), f"{where} text", text)
            if _is_xacro(element):
                self.xacro_element(path, element, where)

    def xacro_element(self, path: Path, element, where: str) -> None:
        tag = _local(element.tag)
        if tag == "arg":
            name = element.get("name", "")
            if name not in self.args and element.get("default") is not None:
                self.args[name] = element.get("default")
                self.arg_value(str(path), where, name, self.args[name])
        if tag == "include":
            filename = element.get("filename", "")
            written = Path(filename)
            if not filename or "$" in filename or written.is_absolute() or ".." in written.parts:
                raise _fail(
                    str(path), where, "an include must name a relative file inside the folder"
                )
            target = (path.parent / written).resolve()
            if not target.is_relative_to(self.root):
                raise _fail(str(path), where, "the include leads outside the description's folder")
            self.file(target)

    def arg_value(self, path: str, where: str, name: str, value: str) -> None:
        if not _ARG_VALUE.fullmatch(value or ""):
            raise _fail(
                path, where, f"the value of arg {visible(name)[:40]!r} is not a number or word"
            )

    def text(self, path: str, where: str, text: str) -> None:
        for match in _TOKEN.finditer(text):
            token = match.group(0)
            if token.startswith("$$"):
                continue
            if token.startswith("$("):
                self.extension(path, where, token[2:-1])
            else:
                self.expression(path, where, token[2:-1])
        rest = _TOKEN.sub("", text)
        if "${" in rest or "$(" in rest:
            raise _fail(path, where, f"an unterminated substitution in {visible(text)[:60]!r}")

    def extension(self, path: str, where: str, body: str) -> str:
        words = body.split()
        if len(words) != 2 or words[0] != "arg" or not _NAME.fullmatch(words[1]):
            shown = visible(body)[:40]
            raise _fail(path, where, f"$({shown}): only $(arg NAME) is expanded")
        return words[1]

    def expression(self, path: str, where: str, body: str) -> None:
        if len(body) > MAX_EXPRESSION_CHARS:
            raise _fail(path, where, f"an expression of over {MAX_EXPRESSION_CHARS} characters")
        # an $(arg) inside ${} is expanded first, then evaluated: check the value in its place
        for match in re.finditer(r"\$\(([^)]*)\)", body):
            name = self.extension(path, where, match.group(1))
            if name in self.args:
                self.arg_value(path, where, name, self.args[name])
        body = re.sub(r"\$\(([^)]*)\)", "0", body)
        if "$" in body:
            raise _fail(path, where, f"'$' inside ${{{visible(body)[:40]}}}")
        try:
            tree = ast.parse(body.strip(), mode="eval")
        except SyntaxError:
            raise _fail(path, where, f"${{{visible(body)[:40]}}} is not an expression") from None
        problem = _expression_problem(tree)
        if problem:
            raise _fail(path, where, f"${{{visible(body)[:40]}}}: {problem}")


_OPERATORS = (
    ast.Add, ast.Sub, ast.Mult, ast.Div, ast.FloorDiv, ast.Mod, ast.Pow, ast.UAdd, ast.USub,
    ast.Not, ast.And, ast.Or, ast.Eq, ast.NotEq, ast.Lt, ast.LtE, ast.Gt, ast.GtE,
)  # fmt: skip
_NODES = (
    ast.Expression, ast.BinOp, ast.UnaryOp, ast.BoolOp, ast.Compare, ast.IfExp, ast.Constant,
    ast.Name, ast.Load, ast.Call, ast.Attribute, *_OPERATORS,
)  # fmt: skip


def _expression_problem(tree: ast.AST) -> str | None:
    """Why `tree` is not arithmetic on names and numbers (see the module docstring), or None."""
    for node in ast.walk(tree):
        if not isinstance(node, _NODES):
            return f"{type(node).__name__} is not allowed"
        if isinstance(node, ast.Name) and (
            not _NAME.fullmatch(node.id) or node.id in HELPERS - MATH_FUNCTIONS
        ):
            return f"the name {node.id!r} is not allowed"
        if isinstance(node, ast.Constant):
            value = node.value
            if isinstance(value, str) and (set(value) & set("${}") or len(value) > 200):
                return "a string with '$', '{' or '}' (or over 200 characters)"
            if not isinstance(value, (int, float, str, bool)) or isinstance(value, complex):
                return f"the constant {value!r} is not allowed"
        if isinstance(node, ast.Attribute):
            if not (
                isinstance(node.value, ast.Name)
                and node.value.id == "math"
                and node.attr in MATH_FUNCTIONS | {"pi", "e"}
            ):
                return "only math.<function> may be looked up"
        if isinstance(node, ast.Call):
            func = node.func
            name = func.id if isinstance(func, ast.Name) else getattr(func, "attr", None)
            if name not in MATH_FUNCTIONS or node.keywords:
                return "only the math functions may be called"
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            exponent = node.right
            if isinstance(exponent, ast.UnaryOp) and isinstance(exponent.op, (ast.USub, ast.UAdd)):
                exponent = exponent.operand
            if not (
                isinstance(exponent, ast.Constant)
                and isinstance(exponent.value, (int, float))
                and abs(exponent.value) <= MAX_EXPONENT
            ):
                return f"** needs a constant exponent of at most {MAX_EXPONENT}"
    return None


def _is_xacro(element) -> bool:
    # xacro itself goes by the prefix, lxml by the namespace: either makes it a xacro element
    return element.prefix == "xacro" or element.tag.startswith(f"{{{XACRO_NS}}}")


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _element(element) -> str:
    name = element.get("name")
    tag = ("xacro:" if _is_xacro(element) else "") + _local(element.tag)
    line = element.sourceline
    named = f" name='{visible(name)[:40]}'" if name else ""
    return f"<{tag}{named}> (line {line})" if line else f"<{tag}{named}>"


def _read(path: Path) -> bytes:
    try:
        with path.open("rb") as handle:
            return handle.read(urdf.MAX_URDF_BYTES + 1)
    except OSError as exc:
        raise SpecError(str(path), "", f"cannot read the file ({exc.strerror})") from None


def _limits() -> None:  # in the child, before xacro runs
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (CHILD_BYTES, CHILD_BYTES))
    resource.setrlimit(resource.RLIMIT_CPU, (CHILD_SECONDS, CHILD_SECONDS))


_CHILD = """
import sys, xacro
path, mappings = sys.argv[1], dict(a.split(":=", 1) for a in sys.argv[2:])
doc = xacro.process_file(path, mappings=mappings)
sys.stdout.write(doc.toprettyxml(indent="  "))
"""


def expand(path: str | Path, args: dict[str, str] | None = None) -> bytes:
    """The URDF that `xacro path NAME:=VALUE ...` writes, after the checks above."""
    path = Path(path)
    args = dict(args or {})
    checker = _Checker(path.parent, args)
    for name, value in args.items():
        if not _NAME.fullmatch(name):
            raise SpecError(str(path), "--xacro-arg", f"{visible(name)[:40]!r} is not an arg name")
        checker.arg_value(str(path), "--xacro-arg", name, value)
    checker.file(path)
    command = [sys.executable, "-c", _CHILD, str(path.resolve())]
    command += [f"{k}:={v}" for k, v in args.items()]
    env = {"PATH": os.environ.get("PATH", ""), "PYTHONPATH": os.pathsep.join(sys.path)}
    try:
        done = subprocess.run(
            command, capture_output=True, timeout=CHILD_SECONDS * 2, cwd=path.parent, env=env,
            preexec_fn=_limits, stdin=subprocess.DEVNULL,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        raise SpecError(str(path), "", f"xacro took over {CHILD_SECONDS * 2} s") from None
    if done.returncode != 0:
        last = (done.stderr.decode("utf-8", "replace").strip().splitlines() or ["failed"])[-1]
        raise SpecError(str(path), "", f"xacro could not expand it: {visible(last)[:200]}")
    if len(done.stdout) > urdf.MAX_URDF_BYTES:
        raise SpecError(str(path), "", f"its expansion is over {urdf.MAX_URDF_BYTES} bytes")
    return done.stdout
