"""The generated C: strict C99 compile, no allocator, and the same numbers as SymPy and Python."""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from emit_helpers import (
    ALLOCATORS,
    SIGNATURES,
    SPECS,
    STRICT_FLOAT,
    CFunctions,
    as_single,
    compile_object,
    emitted,
    import_module,
    laws_of,
    python_call,
    random_states,
    reference,
    relative_error,
    shared_library,
    write_files,
)

from pdcodegen.control.laws import build_control_laws
from pdcodegen.emit import emit_code
from pdcodegen.model.closed_form import derive
from pdcodegen.spec import load_spec
from pdcodegen.templating import preamble

ROOT = Path(__file__).resolve().parents[1]
TOLERANCE = {"double": 1e-12, "float": 1e-5}
# what only <math.h> may leave undefined (sincos: GCC merges sin and cos of one angle)
_MATH = ("sin", "cos", "sincos", "tan", "exp", "tanh", "atan", "sqrt", "fabs", "fmax", "pow")
LIBM = {f + suffix for f in _MATH for suffix in ("", "f")}
CASES = [(name, precision) for name in SPECS for precision in ("double", "float")]


@pytest.fixture(scope="module")
def built(derived, tmp_path_factory):
    """`built(name, precision)`: (object file, CFunctions, generated Python module), cached."""
    cache = {}

    def get(name: str, precision: str):
        if (name, precision) not in cache:
            dyn = derived(name)
            folder = write_files(emitted(dyn, precision), tmp_path_factory.mktemp(
                f"{name}_{precision}"))
            obj = compile_object(folder, name, STRICT_FLOAT)
            module = import_module(folder / f"{name}.py", f"generated_{name}_{precision}")
            cache[name, precision] = (obj, CFunctions(shared_library(obj), name, dyn.ndof,
                                                      precision), module)
        return cache[name, precision]

    return get


@pytest.mark.parametrize(("name", "precision"), CASES)
def test_object_needs_only_libm(built, name, precision):
    obj, _, _ = built(name, precision)
    undefined = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True,
                               check=True).stdout.split()
    symbols = {s for s in undefined if s != "U"}
    assert not symbols & set(ALLOCATORS), f"allocator referenced: {symbols & set(ALLOCATORS)}"
    assert symbols <= LIBM, f"symbols beyond <math.h>: {sorted(symbols - LIBM)}"


@pytest.mark.parametrize(("name", "precision"), CASES)
def test_c_matches_sympy_and_python(derived, built, name, precision):
    """>= 1000 seeded states per function; errors are norm-wise, relative to the size of the
    terms summed (`emit_helpers.magnitude`), because the expanded polynomials cancel: near a zero
    of tau the plain relative error measures the cancellation, not the code."""
    laws = laws_of(derived(name))
    ref = reference(laws)
    _, c, module = built(name, precision)
    tol = TOLERANCE[precision]
    functions = [f for f in SIGNATURES if f != "desired_trajectory" or laws.trajectory]
    worst = {}
    for state in random_states(laws.model.ndof):
        if precision == "float":
            state = as_single(state)
            # float time: ulp(t) grows with t and sin(2 pi t) inherits it; keep t within 2 s
            state["t"] = float(np.float32(state["t"] / 10))
        for f in functions:
            r, scale = ref.value(f, state), ref.scale(f, state)
            errors = (relative_error(c(f, state), r, scale),
                      relative_error(c(f, state), python_call(module, f, state), scale))
            worst[f] = max(worst.get(f, 0.0), *errors)
    too_large = {f: e for f, e in worst.items() if not e <= tol}
    assert not too_large, f"{name} ({precision}): errors above {tol}: {too_large}"


def test_float_variant_is_single_precision_throughout(derived):
    files = emitted(derived("twolink"), "float")
    for text in (files["twolink.h"], files["twolink.c"]):
        code = re.sub(r"/\*.*?\*/", "", text, flags=re.DOTALL)
        assert "double" not in code
        assert not re.search(r"\b(sin|cos|fabs)\(", code)
        unsuffixed = re.search(r"(?<![\w.])\d+\.\d*(e[+-]?\d+)?(?![\w.f])", code)
        assert not unsuffixed, f"double literal in the float variant: {unsuffixed[0]}"
    assert "sinf(" in files["twolink.c"] and "cosf(" in files["twolink.c"]


def test_header_has_the_contract_signatures(derived, tmp_path):
    """Assigning each function to a pointer of the issue's type fails to compile on any drift."""
    dyn = derived("twolink")
    write_files(emitted(dyn), tmp_path)
    n = "TWOLINK_NDOF"
    (tmp_path / "api.c").write_text(textwrap.dedent(f"""\
        #include "twolink.h"
        typedef void (*one)(const double[{n}], double[{n} * {n}]);
        typedef void (*two)(const double[{n}], const double[{n}], double[{n} * {n}]);
        typedef void (*grav)(const double[{n}], double[{n}]);
        typedef void (*fd)(const double[{n}], const double[{n}], const double[{n}], double[{n}]);
        typedef void (*lin)(const double[{n}], const double[{n}], const double[{n}],
                            const double[{n}], const double[{n}], const double[{n}],
                            const double[{n}], double[{n}]);
        typedef void (*nonlin)(const double[{n}], const double[{n}], const double[{n}],
                               const double[{n}], const double[{n}], const double[{n}],
                               const double[{n}], const double[{n}], const double[{n}],
                               double[{n}]);
        typedef void (*traj)(double, double[{n}], double[{n}], double[{n}]);
        int main(void)
        {{
            one m = twolink_mass_matrix;
            two c = twolink_coriolis_matrix;
            grav g = twolink_gravity;
            fd f = twolink_forward_dynamics;
            lin pl = twolink_pdplus_linear;
            nonlin pn = twolink_pdplus_nonlinear;
            traj t = twolink_desired_trajectory;
            double tau[{n}];
            pl(twolink_linear_kp, twolink_linear_kp, twolink_linear_kp, twolink_linear_kp,
               twolink_linear_kp, twolink_linear_kp, twolink_linear_kv, tau);
            (void)m; (void)c; (void)g; (void)f; (void)pn; (void)t;
            return {n} == 2 && TWOLINK_HAS_TRAJECTORY && !TWOLINK_HAS_TORQUE_LIMITS ? 0 : 1;
        }}
        """))
    run = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic",
                          f"-I{tmp_path}", str(tmp_path / "api.c"), str(tmp_path / "twolink.c"),
                          "-o", str(tmp_path / "api"), "-lm"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert subprocess.run([str(tmp_path / "api")]).returncode == 0


def test_default_gains_are_the_specs(derived, built):
    _, c, _ = built("twolink", "double")
    gains = derived("twolink").spec.controllers
    for law, field in (("linear", "kp"), ("linear", "kv"), ("nonlinear", "kp"),
                       ("nonlinear", "alpha")):
        values = (c.ctype * 2).in_dll(c.lib, f"twolink_{law}_{field}")
        assert list(values) == [float(v) for v in getattr(gains[law], field)]


@pytest.mark.parametrize("precision", ["double", "float"])
def test_torque_limits_saturate(tmp_path, precision):
    """A spec with torque limits gets `<name>_saturate` and the limits as const data."""
    text = (ROOT / "derive" / "onelink.yaml").read_text().replace(
        "controller:", "torque_limits: [3.5]\ncontroller:", 1)
    spec_path = tmp_path / "onelink.yaml"
    spec_path.write_text(text)
    files = emit_code(build_control_laws(derive(load_spec(spec_path))), precision)
    assert "#define ONELINK_HAS_TORQUE_LIMITS 1" in files["onelink.h"]
    folder = write_files(files, tmp_path / "out")
    c = CFunctions(shared_library(compile_object(folder, "onelink", STRICT_FLOAT)), "onelink", 1,
                   precision)
    for tau, expected in ((10.0, 3.5), (-10.0, -3.5), (1.25, 1.25)):
        buffer = (c.ctype * 1)(tau)
        c.lib.onelink_saturate(buffer)
        assert buffer[0] == expected
    module = import_module(folder / "onelink.py", f"limited_onelink_{precision}")
    assert module.TORQUE_LIMITS == (3.5,)
    assert module.saturate([10.0]).tolist() == [3.5]


@pytest.mark.parametrize("name", SPECS)
def test_preamble_on_every_file(derived, name):
    dyn = derived(name)
    files = emitted(dyn)
    assert sorted(files) == sorted([f"{name}.h", f"{name}.c", f"{name}.py"])
    for filename, text in files.items():
        comment = "python" if filename.endswith(".py") else "c"
        assert text.startswith(preamble(dyn.spec, comment))
        assert text.count("DO NOT EDIT") == 1


def test_emit_is_deterministic(derived):
    """Twice in one process, and in a fresh process with another hash seed: the same bytes."""
    laws = laws_of(derived("twolink"))
    first = emit_code(laws, "float")
    assert emit_code(laws, "float") == first
    script = textwrap.dedent("""\
        import hashlib, json, sys
        from pdcodegen.control.laws import build_control_laws
        from pdcodegen.model.closed_form import derive
        from pdcodegen.emit import emit_code
        from pdcodegen.spec import load_spec
        files = emit_code(build_control_laws(derive(load_spec(sys.argv[1]))), "float")
        print(json.dumps({k: hashlib.sha256(v.encode()).hexdigest() for k, v in files.items()}))
        """)
    run = subprocess.run([sys.executable, "-c", script, str(ROOT / "derive" / "twolink.yaml")],
                         capture_output=True, text=True,
                         env={**os.environ, "PYTHONHASHSEED": "12345"})
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout) == {k: hashlib.sha256(v.encode()).hexdigest()
                                      for k, v in first.items()}


@pytest.mark.parametrize("precision", ["double", "float"])
def test_shape_parameters_below_the_floor_are_defined(built, precision):
    """alpha = beta = 0 at zero error was 0/0 (NaN torques); a negative alpha flipped the gain's
    sign. Firmware passes them at run time: below 1e-9 (NaN included) the floor 1e-9 is used,
    as the header says, in C and Python alike."""
    _, c, module = built("twolink", precision)
    n = 2
    q = np.array([0.3, -0.2])
    dq = np.array([0.1, 0.4])
    state = {"q": q, "dq": dq, "q_d": q, "dq_d": dq, "ddq_d": np.array([1.0, -2.0]),
             "kp": np.array([30.0, 25.0]), "kv": np.array([20.0, 10.0])}  # fmt: skip
    feedforward = c("pdplus_linear", state)  # zero error: the torque is the feed-forward alone
    floor = np.full(n, 1e-9)
    for bad in (np.zeros(n), np.array([-1.0, -5.0]), np.full(n, np.nan)):
        for x in (c("pdplus_nonlinear", {**state, "alpha": bad, "beta": bad}),
                  module.pdplus_nonlinear(*state.values(), bad, bad)):  # fmt: skip
            assert np.all(np.isfinite(x))
            np.testing.assert_allclose(x, feedforward, rtol=1e-6 if precision == "float" else 0)
    # away from zero error a negative alpha acts as the floor, not as a sign flip
    moved = {**state, "q": q + np.array([0.01, -0.02]), "dq": dq - 0.05}
    with_floor = c("pdplus_nonlinear", {**moved, "alpha": floor, "beta": floor})
    negative = c("pdplus_nonlinear", {**moved, "alpha": -floor * 1e6, "beta": -floor})
    np.testing.assert_array_equal(negative, with_floor)
    header = (Path(c.lib._name).parent / "twolink.h").read_text()
    assert "below 1e-9, NaN included, 1e-9 is used" in header
