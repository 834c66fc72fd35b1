"""The generated Python module: standalone (numpy only), exact to SymPy, usable with solve_ivp."""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap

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
    for state in random_states(laws.dynamics.ndof):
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
