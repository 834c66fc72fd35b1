"""What a kernel is: its ports, the calls a composed kernel makes, its claim; the set of them."""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass

import casadi as ca

from ..model.recursive import Frames


class Algorithm(enum.Enum):
    """How a part of the kernels (M, C, G, C dq + G, the feed-forward) is computed."""

    BODY = "body"  # the recursions in body coordinates
    WORLD = "world"  # the recursions in base coordinates (parallel axes: cheaper)
    CLOSED = "closed"  # the factored closed form (`model.factored`)

    @property
    def frames(self) -> Frames:
        """The recursions' coordinates (CLOSED has none: it is not a recursion)."""
        return Frames(self.value)


@dataclass(frozen=True)
class Port:
    """One argument or result of a kernel: a dense vector of `size` numbers."""

    name: str
    size: int
    rows: int  # matrices: rows x cols, stored row-major; vectors: size x 1
    cols: int
    doc: str
    scalar: bool = False  # a plain number (time), not an array
    matrix: bool = False  # rows x cols, even when n = 1
    runtime: bool = False  # the run-time parameters: a struct in C, keyword arguments in Python
    size_macro: str | None = None  # C: the size's macro suffix when it is not n (NTHETA)
    # a matrix's rows or columns when they are a fixed number, not n (T: 4 x 4, J: 6 x n)
    fixed_rows: int | None = None
    fixed_cols: int | None = None


@dataclass(frozen=True)
class Step:
    """One call of a composed kernel: `kernel` on named arrays (ports or scratch buffers)."""

    kernel: Kernel
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]


@dataclass(frozen=True)
class KernelClaim:
    """What the proof stage proves of a kernel, in the report's words, and from what.

    `parts`: the catalogue parts (`catalogue.PARTS`) whose exact check proves the kernel's
    computation; `solve`: it also solves M x = y by LDL^T (a lemma of its own); `law`: the
    control law whose torque it computes (the numeric reference is then the law's feedback plus
    its inverse-dynamics term)."""

    id: str
    claim: str
    claim_latex: str
    equation: str
    how: str  # how the exact check proves it
    measure: str  # what its backward error divides by
    reference: str  # what the floating-point values are compared with at seeded states
    parts: tuple[str, ...] = ()
    solve: bool = False
    exact_by_construction: bool = False  # printed from a SymPy expression itself (friction)
    law: object = None  # control.law.ControlLaw


@dataclass(frozen=True)
class Kernel:
    """One generated function: its CasADi Function and the names the back ends give it.

    `steps`, when given, say how the C API computes it from other kernels (sharing their code
    in flash: both PD+ laws call one feed-forward kernel, forward dynamics calls the mass
    matrix); `function` is always the whole computation in one graph, which the Python module
    prints and the proof stage checks, together with the composition.
    """

    name: str  # e.g. "mass_matrix"; C adds the robot prefix
    doc: str
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    function: ca.Function
    steps: tuple[Step, ...] = ()
    buffers: tuple[Port, ...] = ()  # scratch arrays between steps
    claim: KernelClaim | None = None  # None: checked elsewhere (regressor) or not a model claim


@dataclass(frozen=True)
class KernelSet:
    """The kernel stage's result: the kernels in the order they are emitted, and how each part
    was computed (`algorithms`: part name -> `Algorithm`), which the proofs check the same way."""

    kernels: tuple[Kernel, ...]
    algorithms: dict[str, Algorithm] = dataclasses.field(default_factory=dict)

    def __iter__(self):
        return iter(self.kernels)

    def __len__(self) -> int:
        return len(self.kernels)

    def __getitem__(self, index):
        return self.kernels[index]

    def by_name(self, name: str) -> Kernel:
        for k in self.kernels:
            if k.name == name:
                return k
        raise KeyError(name)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(k.name for k in self.kernels)


ARGUMENT_DOCS = {
    "q": "joint positions",
    "dq": "joint velocities",
    "q_d": "desired joint positions",
    "dq_d": "desired joint velocities",
    "ddq_d": "desired joint accelerations",
    "kp": "proportional gains (diagonal of K_p)",
    "kv": "derivative gains (diagonal of K_v)",
    "alpha": "shape parameters of the position gains, > 0 (below 1e-9, NaN included, 1e-9 is used)",
    "beta": "shape parameters of the velocity gains, > 0 (below 1e-9, NaN included, 1e-9 is used)",
    "tau": "joint torques",
}


def vector_port(name: str, n: int, doc: str) -> Port:
    return Port(name=name, size=n, rows=n, cols=1, doc=doc)


def matrix_port(name: str, n: int, doc: str) -> Port:
    return Port(name=name, size=n * n, rows=n, cols=n, doc=doc, matrix=True)
