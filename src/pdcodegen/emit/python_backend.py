"""Python back end: the CasADi kernels as straight-line Python, rendered into `<name>.py`.

The module is printed by walking each CasADi Function's instruction list rather than by a second
SymPy `cse` + printer: the instructions are the very computation CasADi turned into the C kernels
(same common subexpressions, same operation order, same constants), so C and Python can only
differ by the compiler's and the interpreter's rounding of identical IEEE operations, and there is
one translation from SymPy, not two. Constants are printed with `repr`, which round-trips.

Each kernel is printed twice from one schedule of its instructions:

- for one state, in the public function: Python floats and `math` (arithmetic on numpy scalars
  is several times slower). Intermediates used once are folded into their consumer (fully
  parenthesised, so no operation is reordered) because every Python assignment costs about as
  much as the arithmetic; folding stops at a bounded depth (the parser's nesting limit).
- for a batch of states, in `_<name>`: one numpy array per entry (or a float, for arguments
  shared by all states), one statement per operation, updating in place (`t += x`) the array an
  operation of the same expression has just created: in place, a sum of k terms makes one array,
  not k, and writes to memory that is in cache (the PUMA 560's PD+ law: 1.2x faster than a
  fresh array per operation).

One printing for both would cost one of them: statements make the single-state path about 20 %
slower, nested expressions make a batch create a fresh array per operation.

Both printings apply the same operations to the same operands in the same order (only + and *
may swap their operands, which IEEE arithmetic does not notice), so a batch gives, state by
state, exactly the single-state results (up to the last bit of a math function where numpy's
differs from `math`'s). Named intermediates reuse the names of dead ones, so a batch frees each
array as soon as nothing will read it.
"""

from __future__ import annotations

import heapq
import re
from dataclasses import dataclass, field

import casadi as ca

from ..control.laws import ControlLaws
from ..kernels import Kernel, Port
from ..safe_text import Code
from ..templating import preamble, render
from .printing import BINARY, MATH_CALLS, nonfinite, strip_parentheses

_MAX_DEPTH = 24  # nesting of folded expressions; CPython's parser refuses about 200

_BINARY = BINARY
_COMMUTATIVE = {ca.OP_ADD, ca.OP_MUL}  # a op b == b op a, bit for bit, in IEEE arithmetic
_CALLS = {**MATH_CALLS, ca.OP_FABS: "abs", ca.OP_FMAX: "max"}
_BUILTINS = {"abs", "max"}
# The function each printing calls: `math`'s (imported as _sin, ...) for one state, numpy's for
# batches. `abs` is the builtin, which serves floats and arrays alike, so nothing is imported.
# `max` is the builtin too: the kernels only take fmax(floor, x) with the constant floor first,
# and max(floor, nan) is the floor, as C's fmax and numpy's fmax give.
_SINGLE = {name: f"_{name}" for name in _CALLS.values()} | {"abs": "abs", "max": "max"}
_BATCH = {name: f"_np.{name}" for name in _CALLS.values()} | {
    "atan": "_np.arctan",
    "pow": "_np.power",
    "abs": "abs",
    "max": "_np.fmax",
}
_SIMPLE = {
    ca.OP_NEG: "(-{0})",
    ca.OP_SQ: "({0} * {0})",
    ca.OP_TWICE: "(2.0 * {0})",
    ca.OP_INV: "(1.0 / {0})",
    ca.OP_ASSIGN: "{0}",
}


@dataclass
class _Node:
    op: int
    operands: tuple[int, ...] = ()
    text: str = ""  # of an input or a constant
    uses: int = 0
    name: str | None = None  # of an assigned intermediate; "" until it is chosen
    depth: int = 0  # nesting of the folded expression
    reads: set[int] = field(default_factory=set)  # assigned nodes its folded expression reads
    calls: frozenset[str] = frozenset()  # what it takes from `math`: functions, nan, inf

    @property
    def atomic(self) -> bool:
        return self.op in (ca.OP_INPUT, ca.OP_CONST)


def _input_name(port: Port, nz: int) -> str:
    return port.name if port.scalar else f"{port.name}{nz + 1}"


def _nodes(kernel: Kernel):
    """SSA nodes of the instruction list (CasADi reuses work slots); the node of each output."""
    f = kernel.function
    nodes: list[_Node] = []
    slot: dict[int, int] = {}
    outputs: dict[tuple[int, int], int] = {}
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        ins, outs = f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_OUTPUT:
            outputs[(outs[0], outs[1])] = slot[ins[0]]
            nodes[slot[ins[0]]].uses += 1
            continue
        if op == ca.OP_INPUT:
            node = _Node(op, text=_input_name(kernel.inputs[ins[0]], ins[1]))
        elif op == ca.OP_CONST:
            value = float(f.instruction_constant(k))
            special = nonfinite(value)
            if special is not None:  # math.nan / math.inf, imported as _nan / _inf
                name = special.lstrip("-")
                text = f"_{name}" if special[0] != "-" else f"(-_{name})"
                node = _Node(op, text=text, calls=frozenset({name}))
            else:
                text = repr(value)
                node = _Node(op, text=text if value >= 0 else f"({text})")
        else:
            if not (op in _BINARY or op in _CALLS or op in _SIMPLE):
                raise ValueError(f"no Python printing for CasADi operation {op}")
            operands = tuple(slot[i] for i in ins)
            called = {_CALLS[op]} - _BUILTINS if op in _CALLS else set()
            node = _Node(op, operands, calls=frozenset(called))
            # x*x reads its operand twice, so a square's operand must be a name or a literal
            for i in operands * (2 if op == ca.OP_SQ else 1):
                nodes[i].uses += 1
        slot[outs[0]] = len(nodes)
        nodes.append(node)
    return nodes, outputs


def _template(op: int, functions: dict[str, str]) -> str:
    """The operation as a format string over its operands, calling `functions`."""
    if op in _BINARY:
        return "({0} " + _BINARY[op] + " {1})"
    if op in _CALLS:
        binary = _CALLS[op] in ("pow", "max")
        return functions[_CALLS[op]] + ("({0}, {1})" if binary else "({0})")
    return _SIMPLE[op]


@dataclass
class PythonBody:
    """A kernel printed as Python, for one state and for a batch; the math functions called."""

    lines: list[str]  # one state: assignments of the named intermediates
    results: list[list[str]]  # one state: per output port, its entries (row-major)
    batch_lines: list[str]  # a batch: statements
    batch_results: list[str]  # a batch: every output entry, in order
    calls: list[str]  # the `math` functions the single-state printing calls, sorted


def python_function_body(kernel: Kernel) -> PythonBody:
    """The kernel's instructions, scheduled and named once, printed for one state and a batch.

    Nodes used more than once (or nested too deep) get an assignment, in the instruction list's
    order; the others are folded into their consumer. Each assignment takes the lowest-numbered
    name whose value is dead by then, so a batch keeps only the arrays it will still read.
    """
    nodes, outputs = _nodes(kernel)
    reads: dict[int, list[int]] = {}  # each assigned node: the assigned nodes its expression reads
    for index, node in enumerate(nodes):
        if node.atomic:
            continue
        node.depth = 1 + max(nodes[i].depth for i in node.operands)
        node.reads = set().union(*(nodes[i].reads for i in node.operands))
        node.calls = node.calls.union(*(nodes[i].calls for i in node.operands))
        if node.uses > 1 or node.depth >= _MAX_DEPTH:
            reads[index] = sorted(node.reads)
            node.reads, node.depth, node.name = {index}, 0, ""
    entries = [outputs[(o, nz)] for o, port in enumerate(kernel.outputs) for nz in range(port.size)]
    kept = set().union(*(nodes[i].reads for i in entries))  # read by the return
    last_read = {i: step for step, target in enumerate(reads) for i in reads[target]}
    free: list[int] = []  # numbers of the names whose value is dead
    count = 0
    lines: list[str] = []
    batch = _BatchPrinter(nodes)
    for step, target in enumerate(reads):
        for i in reads[target]:  # read here for the last time: the name is free for the target
            if last_read[i] == step and i not in kept:
                heapq.heappush(free, int(nodes[i].name[1:]))
        if free:
            number = heapq.heappop(free)
        else:
            number, count = count, count + 1
        # printed before the target takes its name, which may be that of a value read here
        lines.append(f"w{number} = {strip_parentheses(_nested(nodes, target, _SINGLE, root=True))}")
        batch.assign(f"w{number}", target)
        nodes[target].name = f"w{number}"
        if target not in last_read and target not in kept:
            heapq.heappush(free, number)  # never read
    results, offset = [], 0
    for port in kernel.outputs:
        part = entries[offset : offset + port.size]
        results.append([strip_parentheses(_nested(nodes, i, _SINGLE)) for i in part])
        offset += port.size
    batch_results = [batch.result(i) for i in entries]
    called = set().union(*(nodes[i].calls for i in [*reads, *entries]))
    return PythonBody(lines, results, batch.lines, batch_results, sorted(called))


def _nested(nodes: list[_Node], i: int, functions: dict[str, str], root: bool = False) -> str:
    """The folded expression of node i, over names and literals (its own name unless root)."""
    node = nodes[i]
    if node.atomic:
        return node.text
    if node.name and not root:
        return node.name
    return _template(node.op, functions).format(
        *(_nested(nodes, k, functions) for k in node.operands)
    )


class _BatchPrinter:
    """Statements computing folded expressions on arrays, one operation per statement.

    A temporary `t<k>` holds the array an operation of the expression being printed has just
    created, which nothing else refers to, so the next operation may update it in place: its
    left operand, or either operand of + and *. Everything else (inputs, named intermediates,
    an operand on the right of - or /) is only read. For a shared argument the values are
    floats, which `+=` simply replaces.
    """

    def __init__(self, nodes: list[_Node]):
        self.nodes = nodes
        self.lines: list[str] = []
        self._free: list[int] = []  # numbers of the temporaries free for a new value
        self._count = 0
        self._fresh: set[str] = set()  # temporaries this expression's operations created

    def assign(self, name: str, i: int) -> None:
        """`name = <node i's expression>`."""
        start = len(self.lines)
        value = self._value(i, root=True)
        if value in self._fresh and len(self.lines) == start + 1:
            # one operation: it assigns the name itself
            self.lines[-1] = name + self.lines[-1][len(value) :]
        else:
            self.lines.append(f"{name} = {value}")
        self._release(value)

    def result(self, i: int) -> str:
        """Node i's value as a name or literal that stays valid until the return."""
        value = self._value(i)
        self._fresh.discard(value)  # kept to the return: never updated or given out again
        return value

    def _value(self, i: int, root: bool = False) -> str:
        node = self.nodes[i]
        if node.atomic:
            return node.text
        if node.name and not root:
            return node.name
        if node.op == ca.OP_ASSIGN:
            return self._value(node.operands[0])
        operands = [self._value(k) for k in node.operands]
        if node.op in _BINARY or node.op == ca.OP_TWICE:
            a, b = operands if node.op != ca.OP_TWICE else (operands[0], "2.0")
            symbol = _BINARY.get(node.op, "*")
            if a in self._fresh:
                self.lines.append(f"{a} {symbol}= {b}")
                self._release(b)
                return a
            if b in self._fresh and (node.op in _COMMUTATIVE or node.op == ca.OP_TWICE):
                self.lines.append(f"{b} {symbol}= {a}")
                return b
        for value in operands:
            self._release(value)
        if self._free:
            number = heapq.heappop(self._free)
        else:
            number, self._count = self._count, self._count + 1
        temporary = f"t{number}"
        value = strip_parentheses(_template(node.op, _BATCH).format(*operands))
        self.lines.append(f"{temporary} = {value}")
        self._fresh.add(temporary)
        return temporary

    def _release(self, value: str) -> None:
        if value in self._fresh:
            self._fresh.discard(value)
            heapq.heappush(self._free, int(value[1:]))


def _return_value(port: Port, entries: list[str]) -> str:
    if not port.matrix:
        return f"_np.array([{', '.join(entries)}])"
    rows = [
        f"[{', '.join(entries[r * port.cols : (r + 1) * port.cols])}]" for r in range(port.rows)
    ]
    return f"_np.array([{', '.join(rows)}])"


def _unpack(port: Port) -> str:
    if port.scalar:
        # a float is by far the most common time: spare it the call
        return f"{port.name} = {port.name} if type({port.name}) is float else _scalar({port.name})"
    names = ", ".join(_input_name(port, nz) for nz in range(port.size))
    if port.size == 1:
        names += ","
    return f"{names} = _floats({port.name})"


def _shape(port: Port) -> str:
    """The shape of one state's value of `port`, as Python source."""
    if port.scalar:
        return "()"
    return f"({port.rows}, {port.cols})" if port.matrix else f"({port.rows},)"


def _tuple(items: list[str]) -> str:
    """A tuple display of the expressions `items`."""
    return f"({items[0]},)" if len(items) == 1 else f"({', '.join(items)})"


_GENERATED_NAME = re.compile(r"[wt]\d+")  # the names of intermediates and temporaries


def _function_data(kernel: Kernel, runtime: tuple = ()) -> dict:
    inputs = [_input_name(p, nz) for p in kernel.inputs for nz in range(p.size)]
    clash = sorted(name for name in inputs if _GENERATED_NAME.fullmatch(name))
    if clash:
        raise ValueError(f"{kernel.name}: inputs named like generated variables: {clash}")
    body = python_function_body(kernel)
    returns = [_return_value(p, r) for p, r in zip(kernel.outputs, body.results, strict=True)]
    private = f"_{kernel.name}"
    args = _tuple([f'({p.name}, "{p.name}", {_shape(p)})' for p in kernel.inputs])
    shapes = _tuple([_shape(p) for p in kernel.outputs])
    takes_params = bool(kernel.inputs) and kernel.inputs[0].runtime
    signature = [p.name for p in kernel.inputs if not p.runtime]
    if takes_params:  # keyword-only, named as in the spec, defaulting to the spec's values
        signature += ["*", *(f"{name}={value!r}" for name, value in runtime)]
    return {
        "name": kernel.name,
        "doc": kernel.doc,
        "args": [Code(a) for a in signature],
        "params": [{"name": p.name, "doc": p.doc} for p in kernel.inputs if not p.runtime]
        + [
            {"name": name, "doc": f"run-time parameter (default {value!r}, the spec's value)"}
            for name, value in (runtime if takes_params else ())
        ],
        "pack": Code(f"p = _params({', '.join(n for n, _ in runtime)})") if takes_params else None,
        "results": [{"name": p.name, "doc": p.doc, "shape": _shape(p)} for p in kernel.outputs],
        "scalar_inputs": any(p.scalar for p in kernel.inputs),
        "unpack": [Code(_unpack(p)) for p in kernel.inputs],
        "batch": Code(f"_batch({private}, {args}, {shapes})"),
        "body": [Code(line) for line in body.lines],
        "returns": Code(", ".join(returns)),
        "private": Code(private),
        "entries": Code(", ".join(inputs)),
        "batch_body": [Code(line) for line in body.batch_lines],
        "batch_returns": Code(_tuple(body.batch_results)),
        "calls": body.calls,
    }


def _floats(values) -> str:
    return repr(tuple(float(v) for v in values))


def _gains(law) -> str | None:
    if law.gains is None:
        return None
    items = (f'"{f}": {_floats(getattr(law.gains, f))}' for f in law.gain_arguments)
    return Code("{" + ", ".join(items) + "}")


def emit_python(laws: ControlLaws, kernels: tuple[Kernel, ...]) -> dict[str, str]:
    """`<name>.py`: importable with only numpy; same functions as the C API, snake_case."""
    spec = laws.spec
    limits = spec.torque_limits
    runtime = tuple((s.name, float(v)) for s, v in spec.runtime_defaults.items())
    functions = [_function_data(k, runtime) for k in kernels]
    # import only the math functions the bodies call: the module is a product, lint-clean
    used = sorted(
        {name for f in functions for name in f["calls"]} | ({"isfinite"} if runtime else set())
    )
    data = {
        "name": spec.name,
        "description": spec.description,
        "ndof": laws.model.ndof,
        "math_imports": used,
        "scalar_inputs": any(f["scalar_inputs"] for f in functions),
        "functions": functions,
        "has_trajectory": laws.trajectory is not None,
        "runtime": bool(runtime),
        "parameter_names": Code(repr(tuple(n for n, _ in runtime))),
        "default_parameters": Code(repr(dict(runtime))),
        "admissible": Code(
            _tuple(
                [
                    repr((s.name, s in spec.runtime_nonnegative, words))
                    for s, _, words in spec.runtime_ranges
                ]
            )
            if runtime
            else "()"
        ),  # fmt: skip
        "laws": [
            {
                "name": Code(repr(law.name)),
                "function": law.function,
                "arguments": Code(repr(law.arguments)),
                "constant": f"{law.name.upper()}_GAINS",
                "gains": _gains(law),
            }
            for law in laws.laws
        ],
        "law_names": ", ".join(f'"{law.name}"' for law in laws.laws),
        "gain_constants": " / ".join(f"{law.name.upper()}_GAINS" for law in laws.laws),
        "torque_limits": None if limits is None else Code(_floats(limits)),
    }
    filename = f"{spec.name}.py"
    text = preamble(spec, "python") + render("python/robot.py.jinja", **data)
    try:  # a product that does not parse must never be written (0.1 s for a 7-joint arm)
        compile(text, filename, "exec")
    except SyntaxError as exc:  # a defect of the templates or the printer, not of the spec
        raise AssertionError(f"the generated {filename} does not parse: {exc}") from None
    return {filename: text}
