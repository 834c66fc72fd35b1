"""The C of one kernel, printed from its CasADi Function's instruction list.

CasADi builds each kernel's expression graph and eliminates its common subexpressions; this
module prints that graph as C99, in CasADi's instruction order, so the C evaluates the same
operations on the same operands as the Python module (printed from the same list). Printing it
here rather than with CasADi's CodeGenerator gives firmware-ready code directly: no CasADi
runtime, introspection functions or null-pointer tests to strip, one kernel signature, `float`
variants with `f` literals and functions, and compact code: an intermediate read once is folded
into its reader (fully parenthesised, so nothing is reordered), and only shared ones get a
`const` local. A 7-joint arm's kernels are a few thousand lines, not tens of thousands.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import casadi as ca

from ..kernels import Kernel
from .printing import BINARY, MATH_CALLS, nonfinite, strip_parentheses

_MAX_DEPTH = 6  # nesting of a folded expression; deeper ones get a name (readable lines)
_MAX_TEXT = 90  # characters of a folded expression before it gets a name

_BINARY = BINARY
_CALLS = {**MATH_CALLS, ca.OP_FABS: "fabs", ca.OP_FMAX: "fmax"}


_NONFINITE = {"nan": "NAN", "inf": "INFINITY", "-inf": "(-INFINITY)"}  # <math.h>, float


_FLT_MIN = 2.0**-126  # the smallest normal float


def _nearest_float(value: float) -> float:
    """The single-precision number nearest to `value` (round to nearest even), as a double."""
    try:
        return struct.unpack("f", struct.pack("f", value))[0]
    except OverflowError:  # beyond FLT_MAX: the float literal would be infinite
        return math.copysign(math.inf, value)


def c_literal(value: float, real: str) -> str:
    """A number as a C literal that round-trips (repr), suffixed `f` in single precision; a
    non-finite value as <math.h>'s NAN or INFINITY (cast to double in double precision).

    In single precision a constant outside float's normal range is printed as the float it
    rounds to, exactly: 0.0f below 2^-150 (the value a compiler gives the literal, with the
    warning "floating constant truncated to zero", so the float program does not change by one
    bit; in the double kernels such a term is below 2^-150 times the operand it scales), a
    subnormal as its exact hexadecimal literal, INFINITY beyond FLT_MAX. Such constants come
    from products of nearly-vanishing cosines: an rpy of 1.5708 instead of pi/2 gives
    cos = -3.7e-6, and eight frames multiply it into 1e-44."""
    value = float(value)
    if real == "float" and math.isfinite(value):
        single = _nearest_float(value)
        if single == 0:
            return "-0.0f" if math.copysign(1.0, value) < 0 else "0.0f"
        if abs(single) < _FLT_MIN:
            return float.hex(single) + "f"
        value = single if math.isinf(single) else value
    special = nonfinite(value)
    if special is not None:
        text = _NONFINITE[special]
        return text if real == "float" else f"((double){text})"
    text = repr(value)
    if "e" not in text and "." not in text:
        text += ".0"
    if real == "float":
        text += "f"
    return text


@dataclass
class _Node:
    op: int
    operands: tuple[int, ...] = ()
    text: str = ""  # inputs and constants: their C text
    uses: int = 0
    depth: int = 0
    name: str | None = None

    @property
    def atomic(self) -> bool:
        return self.op in (ca.OP_INPUT, ca.OP_CONST)


def _nodes(kernel: Kernel, real: str):
    function = kernel.function
    nodes: list[_Node] = []
    slot: dict[int, int] = {}
    outputs: list[tuple[int, int, int]] = []  # (output, nonzero, node)
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        ins, outs = function.instruction_input(k), function.instruction_output(k)
        if op == ca.OP_OUTPUT:
            node = slot[ins[0]]
            outputs.append((outs[0], outs[1], node))
            nodes[node].uses += 1
            continue
        if op == ca.OP_INPUT:
            port = kernel.inputs[ins[0]]
            new = _Node(op, text=port.name if port.scalar else f"{port.name}[{ins[1]}]")
        elif op == ca.OP_CONST:
            value = float(function.instruction_constant(k))
            literal = c_literal(value, real)
            atomic = value >= 0 or literal.startswith("(")
            new = _Node(op, text=literal if atomic else f"({literal})")
        else:
            if not (op in _BINARY or op in _CALLS or op in _UNARY):
                raise ValueError(f"no C printing for CasADi operation {op}")
            operands = tuple(slot[i] for i in ins)
            new = _Node(op, operands)
            for i in operands * (2 if op == ca.OP_SQ else 1):  # x*x reads x twice
                nodes[i].uses += 1
        slot[outs[0]] = len(nodes)
        nodes.append(new)
    return nodes, outputs


_UNARY = {
    ca.OP_NEG: "(-{0})",
    ca.OP_SQ: "({0} * {0})",
    ca.OP_TWICE: "({two} * {0})",
    ca.OP_INV: "({one} / {0})",
    ca.OP_ASSIGN: "{0}",
}


def _template(op: int, real: str) -> str:
    if op in _BINARY:
        return "({0} " + _BINARY[op] + " {1})"
    if op in _CALLS:
        name = _CALLS[op] + ("f" if real == "float" else "")
        return name + ("({0}, {1})" if op in (ca.OP_POW, ca.OP_CONSTPOW, ca.OP_FMAX) else "({0})")
    return _UNARY[op].replace("{two}", c_literal(2.0, real)).replace("{one}", c_literal(1.0, real))


def kernel_body(kernel: Kernel, real: str) -> list[str]:
    """The statements of the kernel's C function, indented, in evaluation order."""
    nodes, outputs = _nodes(kernel, real)
    lines: list[str] = []
    counter = 0
    for node in nodes:
        if node.atomic:
            continue
        parts = [nodes[i].name or nodes[i].text for i in node.operands]
        node.text = _template(node.op, real).format(*parts)
        node.depth = 1 + max((nodes[i].depth for i in node.operands), default=0)
        if node.uses > 1 or node.depth >= _MAX_DEPTH or len(node.text) > _MAX_TEXT:
            node.name = f"w{counter}"
            counter += 1
            lines.append(f"  const {real} {node.name} = {strip_parentheses(node.text)};")
            node.depth = 0
    read = set()
    for node in nodes:
        if node.op == ca.OP_INPUT and node.uses:
            read.add(node.text.split("[")[0])
    for output, nonzero, index in outputs:
        node = nodes[index]
        value = node.name or node.text
        lines.append(f"  {kernel.outputs[output].name}[{nonzero}] = {strip_parentheses(value)};")
    unused = [p.name for p in kernel.inputs if p.name not in read]
    # an input the result does not depend on (a one-link arm's M reads no q) is said to be so
    return [f"  (void){name};" for name in unused] + lines


def kernel_function(kernel: Kernel, prefix: str, real: str) -> str:
    """The kernel as a complete static C function `<prefix>_<name>_kernel(inputs, outputs)`:
    arrays as pointers named after the ports, a scalar input (time) by value."""
    params = [f"{real} {p.name}" if p.scalar else f"const {real} *{p.name}" for p in kernel.inputs]
    params += [f"{real} *{p.name}" for p in kernel.outputs]
    body = "\n".join(kernel_body(kernel, real))
    return f"static void {prefix}_{kernel.name}_kernel({', '.join(params)})\n{{\n{body}\n}}"
