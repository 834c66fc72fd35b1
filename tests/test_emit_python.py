"""The generated Python module: standalone (numpy only), exact to SymPy, usable with solve_ivp,
and on a batch of states exactly its single-state results."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from emit_helpers import (
    SIGNATURES,
    SPECS,
    emitted,
    import_module,
    laws_of,
    python_call,
    random_states,
    reference,
    relative_error,
    write_files,
)
from scipy.integrate import solve_ivp

from pdcodegen.control.laws import build_control_laws
from pdcodegen.emit import emit_code
from pdcodegen.emit.python_backend import python_function_body
from pdcodegen.kernels import Kernel, Port
from pdcodegen.model.closed_form import derive
from pdcodegen.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def module(derived, tmp_path_factory):
    """`module(name)`: the generated `<name>.py`, imported from a temporary folder, cached."""
    cache = {}

    def get(name: str):
        if name not in cache:
            folder = write_files(emitted(derived(name)), tmp_path_factory.mktemp(name))
            cache[name] = import_module(folder / f"{name}.py", f"generated_py_{name}")
        return cache[name]

    return get


@pytest.mark.parametrize("name", SPECS)
def test_imports_with_only_numpy(derived, tmp_path, name):
    folder = write_files(emitted(derived(name)), tmp_path)
    script = textwrap.dedent(f"""\
        import sys
        for blocked in ("casadi", "sympy", "scipy", "jinja2", "pdcodegen"):
            sys.modules[blocked] = None  # any import of these now raises ImportError
        sys.path.insert(0, {str(folder)!r})
        import {name} as m
        n = m.NDOF
        tau = m.pdplus_linear(*([0.1] * n for _ in range(7)))
        assert tau.shape == (n,) and m.mass_matrix([0.0] * n).shape == (n, n)
        """)
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


@pytest.mark.parametrize("name", SPECS)
def test_python_matches_sympy(derived, module, name):
    """Same error measure as the C test (see `emit_helpers.magnitude`), at 1000 seeded states."""
    laws = laws_of(derived(name))
    ref = reference(laws)
    m = module(name)
    functions = [f for f in SIGNATURES if f != "desired_trajectory" or laws.trajectory]
    worst = dict.fromkeys(functions, 0.0)
    for state in random_states(laws.model.ndof):
        for f in functions:
            error = relative_error(python_call(m, f, state), ref.value(f, state),
                                   ref.scale(f, state))
            worst[f] = max(worst[f], error)
    assert max(worst.values()) <= 1e-12, worst


def test_shapes_and_accepted_inputs(module):
    m = module("twolink")
    q = np.array([0.3, -0.2])
    assert m.NDOF == 2
    assert m.mass_matrix(q).shape == (2, 2)
    assert m.coriolis_matrix(q, [0.1, 0.2]).shape == (2, 2)
    assert m.gravity((0.3, -0.2)).shape == (2,)
    assert np.array_equal(m.gravity([0.3, -0.2]), m.gravity(q))
    q_d, dq_d, ddq_d = m.desired_trajectory(0.25)
    assert q_d.shape == dq_d.shape == ddq_d.shape == (2,)
    assert np.allclose(q_d, [np.cos(np.pi / 4), np.sin(np.pi / 4)], rtol=0, atol=1e-15)


def test_gains_come_from_the_spec(derived, module):
    m = module("twolink")
    assert m.LINEAR_GAINS == {"kp": (5.0, 15.0), "kv": (10.0, 25.0)}
    assert m.NONLINEAR_GAINS == {"kp": (30.0, 25.0), "kv": (20.0, 10.0), "alpha": (1.0, 1.0),
                                 "beta": (1.0, 1.0)}
    assert module("onelink").NONLINEAR_GAINS is None
    assert m.TORQUE_LIMITS is None


@pytest.mark.parametrize("name", SPECS)
def test_float_constants_round_trip(derived, name):
    text = emitted(derived(name))[f"{name}.py"]
    body = text.split('"""', 2)[2]  # after the docstring
    for literal in re.findall(r"(?<![\w.])\d+\.\d+(?:e[+-]?\d+)?", body):
        assert repr(float(literal)) == literal


@pytest.mark.parametrize("controller", ["linear", "nonlinear"])
def test_closed_loop_rhs_with_solve_ivp(module, controller):
    """rhs = [dq, forward_dynamics(q, dq, tau)] with the spec's law, gains and trajectory."""
    m = module("twolink")
    x = np.array([0.2, -0.1, 0.3, 0.4])
    t = 0.7
    q_d, dq_d, ddq_d = m.desired_trajectory(t)
    gains = m.LINEAR_GAINS if controller == "linear" else m.NONLINEAR_GAINS
    law = m.pdplus_linear if controller == "linear" else m.pdplus_nonlinear
    tau = law(x[:2], x[2:], q_d, dq_d, ddq_d, *gains.values())
    expected = np.concatenate((x[2:], m.forward_dynamics(x[:2], x[2:], tau)))
    assert np.array_equal(m.closed_loop_rhs(t, x, controller), expected)

    q0, dq0 = m.desired_trajectory(0.0)[:2]
    sol = solve_ivp(m.closed_loop_rhs, (0.0, 2.0), np.concatenate((q0 + 0.1, dq0)),
                    args=(controller,), rtol=1e-8, atol=1e-10)
    assert sol.success
    q_end = sol.y[:2, -1]
    assert np.linalg.norm(q_end - m.desired_trajectory(2.0)[0]) < 0.1


def test_closed_loop_rhs_needs_gains_when_the_spec_has_none(module):
    m = module("onelink")
    with pytest.raises(ValueError, match="no nonlinear gains"):
        m.closed_loop_rhs(0.0, [0.0, 0.0], "nonlinear")
    gains = {"kp": (2.5,), "kv": (6.25,), "alpha": (1.0,), "beta": (1.0,)}
    assert m.closed_loop_rhs(0.0, [0.0, 0.0], "nonlinear", gains).shape == (2,)


# Batches: every function also takes N states at once (arrays (N, n), time (N,)).

GAINS = ("kp", "kv", "alpha", "beta")


def _results(out) -> tuple:
    return out if isinstance(out, tuple) else (out,)


def _argument(rng, key: str, n: int, count: int | None):
    """A random argument: N states when `count` is given, else one (gains as a tuple)."""
    if key == "t":
        return rng.uniform(0.0, 20.0, count) if count else float(rng.uniform(0.0, 20.0))
    low, high = (0.1, 50.0) if key in GAINS else (-3.0, 3.0)
    values = rng.uniform(low, high, (count, n) if count else n)
    return values if count or key not in GAINS else tuple(values.tolist())


def _assert_same(batch: np.ndarray, single: np.ndarray):
    """Equal, or within 1e-15 of the largest entry: numpy's sin or exp may round a last bit
    differently from math's on some platforms (on x86-64 Linux they agree, so all are equal)."""
    assert batch.shape == single.shape
    if not np.array_equal(batch, single):
        scale = float(np.max(np.abs(single)))
        assert float(np.max(np.abs(batch - single))) <= 1e-15 * scale, (batch, single)


@pytest.mark.parametrize("count", [1, 257])
@pytest.mark.parametrize("name", SPECS)
def test_batches_equal_single_states(module, name, count):
    """Each function on N states at once gives, state by state, the single-state call's result
    and shape (N, n) or (N, n, n); arguments (N, n) mix with (n,) ones, shared by all states."""
    m = module(name)
    n = m.NDOF
    rng = np.random.default_rng(count)
    for function, (keys, kinds) in SIGNATURES.items():
        if not hasattr(m, function):
            continue
        # which arguments hold N states: all of them, every other one, the others
        for batched in dict.fromkeys(p for p in (keys, keys[::2], keys[1::2]) if p):
            args = {k: _argument(rng, k, n, count if k in batched else None) for k in keys}
            out = _results(getattr(m, function)(*args.values()))
            shapes = [(count, n, n) if kind == "m" else (count, n) for kind in kinds]
            assert [r.shape for r in out] == shapes, (function, batched)
            for i in range(count):
                state = [v[i] if k in batched else v for k, v in args.items()]
                single = _results(getattr(m, function)(*state))
                for result, expected in zip(out, single, strict=True):
                    _assert_same(result[i], expected)


def test_batch_shapes_and_accepted_inputs(module):
    m = module("twolink")
    q = [[0.3, -0.2], [0.1, 0.4]]  # nested lists are batches too
    assert m.mass_matrix(q).shape == (2, 2, 2)
    assert np.array_equal(m.mass_matrix(q)[1], m.mass_matrix(q[1]))
    assert m.gravity(np.zeros((0, 2))).shape == (0, 2)  # no states, no results
    assert m.gravity(np.zeros((1, 2))).shape == (1, 2)  # a batch of one stays a batch
    q_d, dq_d, ddq_d = m.desired_trajectory([0.25, 0.5, 0.75])
    assert q_d.shape == dq_d.shape == ddq_d.shape == (3, 2)
    assert np.array_equal(q_d[0], m.desired_trajectory(0.25)[0])
    assert m.desired_trajectory(np.float64(0.25))[0].shape == (2,)  # a numpy number: one state
    tau = m.pdplus_linear(np.zeros((3, 2)), [0.0, 0.0], [0.1, 0.0], [0.0, 0.0], [0.0, 0.0],
                          *m.LINEAR_GAINS.values())
    assert tau.shape == (3, 2) and tau.flags.c_contiguous
    states = np.random.default_rng(3).uniform(-3.0, 3.0, (2, 5000, 2))  # several chunks
    before = states.copy()
    m.forward_dynamics(states[0], states[1], [1.0, 2.0])
    assert np.array_equal(states, before)  # updates in place touch only the module's arrays


@pytest.mark.parametrize("name", SPECS)
def test_wrong_shapes_raise_a_clear_value_error(module, name):
    m = module(name)
    n = m.NDOF
    expected = (rf"mass_matrix: q must have shape \({n},\) \(one state\) or \(N, {n}\) "
                rf"\(N states\), got shape \(4, {n + 1}\)")
    with pytest.raises(ValueError, match=expected):
        m.mass_matrix(np.zeros((4, n + 1)))
    with pytest.raises(ValueError, match=rf"gravity: q must .* got shape \({n + 1},\)"):
        m.gravity(np.zeros(n + 1))
    with pytest.raises(ValueError, match=rf"gravity: q must .* got shape \(2, 3, {n}\)"):
        m.gravity(np.zeros((2, 3, n)))
    with pytest.raises(ValueError, match="coriolis_matrix: dq holds 5 states but q holds 4"):
        m.coriolis_matrix(np.zeros((4, n)), np.zeros((5, n)))
    with pytest.raises(ValueError, match=r"t must be a number \(one state\) or have shape \(N,\)"):
        m.desired_trajectory(np.zeros((3, 1)))


def test_every_operation_prints_alike_for_one_state_and_a_batch():
    """Each CasADi operation the back end prints (CasADi's own instruction list), on floats and
    on arrays, with shared subexpressions and in-place updates: the same values as CasADi."""
    x = ca.SX.sym("x", 3)
    a, b, c = x[0], x[1], x[2]
    s = ca.sin(a) * ca.cos(b)
    entries = [s + s * c - 3.5 * s / (1 + c * c), a + a, 1 / b, -c, ca.fabs(a) ** 2.5,
               ca.sqrt(ca.fabs(b)) + ca.exp(c) * ca.tanh(a) - ca.atan(b) * ca.tan(c),
               ca.fabs(a) ** b, ca.SX(4.0), a, ((a - b) - c) / (a * b - 2)]
    function = ca.Function("f", [x], [ca.vertcat(*entries)], {"cse": True})
    kernel = Kernel("f", "", (Port("x", 3, 3, 1, "x"),),
                    (Port("y", len(entries), len(entries), 1, "y"),), function)
    body = python_function_body(kernel)
    source = (
        "def single(x1, x2, x3):\n" + "".join(f"    {line}\n" for line in body.lines)
        + f"    return ({', '.join(body.results[0])})\n"
        + "def batch(x1, x2, x3):\n" + "".join(f"    {line}\n" for line in body.batch_lines)
        + f"    return ({', '.join(body.batch_results)})\n"
    )
    scope = {"_np": np, **{f"_{name}": getattr(math, name) for name in body.calls}}
    exec(source, scope)
    states = np.random.default_rng(5).uniform(-2.0, 2.0, (3, 300))
    before = states.copy()
    batch = np.array([np.broadcast_to(e, 300) for e in scope["batch"](*states)])
    assert np.array_equal(states, before)
    for i in range(300):
        single = np.array(scope["single"](*states[:, i].tolist()))
        expected = np.array(function(states[:, i])).ravel()
        assert np.allclose(single, expected, rtol=1e-14, atol=0), (single, expected)
        # numpy's exp, tanh, atan and tan may differ from math's in the last bit
        assert np.allclose(batch[:, i], single, rtol=1e-14, atol=0), (batch[:, i], single)


def test_saturate_takes_batches(tmp_path):
    spec = tmp_path / "twolink.yaml"
    spec.write_text((ROOT / "derive" / "twolink.yaml").read_text().replace(
        "controller:", "torque_limits: [3.5, 2.0]\ncontroller:", 1))
    folder = write_files(emit_code(build_control_laws(derive(load_spec(spec)))), tmp_path / "out")
    m = import_module(folder / "twolink.py", "limited_twolink")
    tau = np.array([[10.0, -10.0], [-1.0, 1.5], [-4.0, 2.5]])
    out = m.saturate(tau)
    assert out.tolist() == [[3.5, -2.0], [-1.0, 1.5], [-3.5, 2.0]]
    for i in range(len(tau)):
        assert np.array_equal(out[i], m.saturate(tau[i]))
    assert m.saturate([10.0, -1.0]).tolist() == [3.5, -1.0]
    with pytest.raises(ValueError, match=r"saturate: tau must have shape \(2,\) .*\(3, 3\)"):
        m.saturate(np.zeros((3, 3)))
