"""Helpers of the emit tests: emitted files, compiled C loaded with ctypes, SymPy references.

Each robot is emitted once per session and precision (`emitted`), on top of the session-wide
derivation of `conftest.derived`.
"""

from __future__ import annotations

import ctypes
import importlib.util
import subprocess
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import sympy as sp

from pdcodegen.control.laws import ControlLaws, build_control_laws
from pdcodegen.emit import emit_code
from pdcodegen.model.closed_form import Dynamics
from pdcodegen.spec import TIME

SPECS = ("onelink", "twolink", "puma560")
STATES = 1000  # random states per function and robot
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-fPIC"]
# not asked for, but cheap to keep: no silent double arithmetic in the float variant
STRICT_FLOAT = ["-Wdouble-promotion", "-Wfloat-conversion"]
ALLOCATORS = ("malloc", "calloc", "realloc", "free", "aligned_alloc", "posix_memalign")

# The API of the issue, independent of the code under test: inputs, and outputs as
# "v" (n-vector) or "m" (n x n, row-major).
SIGNATURES = {
    "mass_matrix": (("q",), "m"),
    "coriolis_matrix": (("q", "dq"), "m"),
    "gravity": (("q",), "v"),
    "forward_dynamics": (("q", "dq", "tau"), "v"),
    "pdplus_linear": (("q", "dq", "q_d", "dq_d", "ddq_d", "kp", "kv"), "v"),
    "pdplus_nonlinear": (("q", "dq", "q_d", "dq_d", "ddq_d", "kp", "kv", "alpha", "beta"), "v"),
    "computed_torque": (("q", "dq", "q_d", "dq_d", "ddq_d", "kp", "kv"), "v"),
    "pd_gravity": (("q", "dq", "q_d", "kp", "kv"), "v"),
    "desired_trajectory": (("t",), "vvv"),
}

_laws: dict[str, ControlLaws] = {}


def laws_of(dyn: Dynamics) -> ControlLaws:
    if dyn.name not in _laws:
        _laws[dyn.name] = build_control_laws(dyn)
    return _laws[dyn.name]


@cache
def _emitted(name: str, precision: str) -> tuple[tuple[str, str], ...]:
    return tuple(sorted(emit_code(_laws[name], precision=precision).items()))


def emitted(dyn: Dynamics, precision: str = "double") -> dict[str, str]:
    laws_of(dyn)
    return dict(_emitted(dyn.name, precision))


def write_files(files: dict[str, str], folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for filename, text in files.items():
        (folder / filename).write_text(text, encoding="utf-8")
    return folder


def compile_object(folder: Path, name: str, extra: list[str] = ()) -> Path:
    obj = folder / f"{name}.o"
    run = subprocess.run(["gcc", *CFLAGS, *extra, "-c", str(folder / f"{name}.c"), "-o", str(obj)],
                         capture_output=True, text=True)
    assert run.returncode == 0, f"gcc failed on {name}.c:\n{run.stderr}"
    return obj


def undefined_symbols(obj: Path) -> set[str]:
    run = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, check=True)
    return {line.split()[-1] for line in run.stdout.splitlines() if line.strip()}


def shared_library(obj: Path) -> ctypes.CDLL:
    lib = obj.with_suffix(".so")
    run = subprocess.run(["gcc", "-shared", str(obj), "-o", str(lib), "-lm"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return ctypes.CDLL(str(lib))


def import_module(path: Path, module_name: str):
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@dataclass(frozen=True)
class CFunctions:
    """The generated C API, called with numpy arrays (float64 in, float64 out)."""

    lib: ctypes.CDLL
    prefix: str
    ndof: int
    precision: str

    @property
    def dtype(self):
        return np.float64 if self.precision == "double" else np.float32

    @property
    def ctype(self):
        return ctypes.c_double if self.precision == "double" else ctypes.c_float

    def __call__(self, function: str, state: dict) -> np.ndarray:
        """`<prefix>_<function>` at `state`, all results concatenated (as in SympyReference)."""
        keys, results = SIGNATURES[function]
        sizes = [self.ndof * self.ndof if r == "m" else self.ndof for r in results]
        return np.concatenate(self.call(function, [state[k] for k in keys], sizes))

    def call(self, function: str, inputs: list, outputs: list[int]) -> list[np.ndarray]:
        """Call `<prefix>_<function>`: inputs are arrays (or a float for time), outputs sizes."""
        pointer = ctypes.POINTER(self.ctype)
        args, results = [], []
        for x in inputs:
            if np.ndim(x) == 0:
                args.append(self.ctype(float(x)))
            else:
                a = np.ascontiguousarray(x, dtype=self.dtype)
                results.append(a)  # keeps the buffer alive during the call
                args.append(a.ctypes.data_as(pointer))
        outs = [np.zeros(size, dtype=self.dtype) for size in outputs]
        c_function = getattr(self.lib, f"{self.prefix}_{function}")
        c_function(*args, *(o.ctypes.data_as(pointer) for o in outs))
        return [o.astype(np.float64) for o in outs]


def random_states(n: int, count: int = STATES, seed: int = 20240614) -> list[dict]:
    """Seeded joint states, desired motions and positive gains (radians, rad/s, SI torques)."""
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(count):
        states.append({
            "q": rng.uniform(-np.pi, np.pi, n),
            "dq": rng.uniform(-3.0, 3.0, n),
            "tau": rng.uniform(-50.0, 50.0, n),
            "q_d": rng.uniform(-np.pi, np.pi, n),
            "dq_d": rng.uniform(-3.0, 3.0, n),
            "ddq_d": rng.uniform(-10.0, 10.0, n),
            "kp": rng.uniform(0.5, 100.0, n),
            "kv": rng.uniform(0.5, 50.0, n),
            "alpha": rng.uniform(0.1, 5.0, n),
            "beta": rng.uniform(0.1, 5.0, n),
            "t": float(rng.uniform(0.0, 20.0)),
        })
    return states


_references: dict[str, SympyReference] = {}


def reference(laws: ControlLaws) -> SympyReference:
    """The SymPy reference of a robot, built once per session (lambdify of PUMA takes seconds)."""
    name = laws.model.name
    if name not in _references:
        _references[name] = SympyReference(laws)
    return _references[name]


def magnitude(expr: sp.Expr) -> sp.Expr:
    """The expression with every term of every sum made non-negative: sum |term|.

    Rounding errors of a sum are proportional to the sum of its terms' magnitudes, not to its
    value (Higham, Accuracy and Stability of
    Numerical Algorithms, ch. 4), so this is the scale
    an error is measured against where terms cancel. It is never smaller than |expr|, and equal
    to it where nothing cancels. Denominators and function values keep their value: their
    rounding errors are relative.
    """
    if expr.is_Add or expr.is_Mul:
        return expr.func(*(magnitude(a) for a in expr.args))
    if expr.is_Pow and expr.exp.is_Integer and expr.exp > 0:
        return magnitude(expr.base) ** expr.exp
    return sp.Abs(expr)


class SympyReference:
    """Each emitted function evaluated straight from the SymPy expressions (lambdify).

    `value(name, state)` is the reference; `scale(name, state)` the size an error is relative to.
    """

    def __init__(self, laws: ControlLaws):
        dyn = laws.dynamics
        sym = laws.symbols
        q, dq = list(dyn.q), list(dyn.dq)
        self.n = dyn.ndof
        symbols = {"q": q, "dq": dq, **{k: list(getattr(sym, k)) for k in sym.names}}
        inputs = {
            "mass_matrix": ([q], ["q"], list(dyn.mass_matrix)),
            "coriolis_matrix": ([q, dq], ["q", "dq"], list(dyn.coriolis_matrix)),
            "gravity": ([q], ["q"], list(dyn.gravity_vector)),
        }
        for law in laws.laws:  # every law: its torque in closed form, over its own arguments
            inputs[law.function] = ([symbols[a] for a in law.arguments], list(law.arguments),
                                    list(laws.torque(law)))
        if laws.trajectory is not None:
            traj = laws.trajectory
            inputs["desired_trajectory"] = ([TIME], ["t"],
                                            [*traj.q_d, *traj.dq_d, *traj.ddq_d])
        self._functions = {}
        for name, (args, keys, exprs) in inputs.items():
            exprs = [dyn.in_q(e) for e in exprs]
            self._functions[name] = (
                keys,
                sp.lambdify(args, exprs, "numpy", cse=True),
                sp.lambdify(args, [magnitude(e) for e in exprs], "numpy", cse=True),
            )

    def _call(self, name: str, which: int, state: dict) -> np.ndarray:
        keys, *functions = self._functions[name]
        return np.array([float(v) for v in functions[which](*(state[k] for k in keys))])

    def value(self, name: str, state: dict) -> np.ndarray:
        if name == "forward_dynamics":
            n = self.n
            m = self.value("mass_matrix", state).reshape(n, n)
            c = self.value("coriolis_matrix", state).reshape(n, n)
            rhs = state["tau"] - c @ state["dq"] - self.value("gravity", state)
            return np.linalg.solve(m, rhs)
        return self._call(name, 0, state)

    def scale(self, name: str, state: dict) -> float:
        if name == "forward_dynamics":
            # a linear solve is judged by its result: LDL^T of an SPD matrix is backward stable
            return float(np.linalg.norm(self.value(name, state)))
        return float(np.linalg.norm(self._call(name, 1, state)))


def python_call(module, function: str, state: dict) -> np.ndarray:
    """The generated Python function at `state`, all results flattened and concatenated."""
    keys, _ = SIGNATURES[function]
    out = getattr(module, function)(*(state[k] for k in keys))
    return np.concatenate([np.ravel(x) for x in (out if isinstance(out, tuple) else (out,))])


def as_single(state: dict) -> dict:
    """The state rounded to float32: the float variant's reference is computed at its inputs."""
    return {k: np.float32(v).astype(np.float64) if np.ndim(v) else float(np.float32(v))
            for k, v in state.items()}


def relative_error(x: np.ndarray, ref: np.ndarray, scale: float) -> float:
    """Norm-wise error relative to `scale` (see `magnitude`); exact zeros compare as zero."""
    error = float(np.linalg.norm(np.asarray(x) - ref))
    return error / scale if scale > 0 else error
