"""The emit stage over every combination of features: each generated module imports and each
C file compiles warning-free.

Features: run-time parameters, the regressor (alone or with the adaptive law), drives (armature,
friction, both), the source of the robot (a planar YAML arm, a 3-joint standard-DH arm, a URDF)
and torque limits. Every combination is derived (kernels and code, without the proofs, which
other tests cover) into a temporary folder; the Python module is imported and every public
function called once (one state and a batch of three); the C is compiled with
`-std=c99 -Wall -Wextra -Werror -pedantic` (-fsyntax-only: no linking is needed) in double and
float precision. Run-time parameters need a place in the model: a payload mass for the YAML
arms, a joint's drive for a URDF (which has no payload field), so URDF robots with run-time
parameters need drives.

Also the arms the printers must survive: a singular M (a massless link, coincident axes: the
derivation refutes M > 0 and still writes code that imports) and a URDF with `1.5708` angles
(constants below float's range in the float C).
"""

from __future__ import annotations

import importlib.util
import inspect
import io
import itertools
import math
import subprocess
import sys
import textwrap
import tokenize
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import yaml

from pdcodegen.control.laws import build_control_laws
from pdcodegen.emit import emit_code
from pdcodegen.kernels import build_kernels
from pdcodegen.model import build_model
from pdcodegen.spec import load_spec

CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fsyntax-only"]
RUNTIME = (False, True)
ESTIMATION = ("none", "regressor", "adaptive")
DRIVES = ("none", "armature", "friction", "both")
SOURCES = ("planar", "dh", "urdf")
LIMITS = (False, True)


def _drive(drives: str, runtime_name: str | None) -> dict:
    """A joint's drive fields; with a run-time name, it sets the first drive field."""
    out = {}
    if drives in ("armature", "both"):
        out["armature"] = runtime_name or 0.01
    if drives in ("friction", "both"):
        viscous = runtime_name if runtime_name and "armature" not in out else 0.2
        out.update(viscous=viscous, coulomb=0.1, coulomb_velocity=0.05)
    return out


_URDF = """<?xml version="1.0"?>
<robot name="matrix_urdf">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.1 0.01 0" rpy="0 0 0"/><mass value="1.5"/>
    <inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.05 0 0.02" rpy="0.1 0 0"/><mass value="0.8"/>
    <inertia ixx="0.004" ixy="0" ixz="0.0005" iyy="0.006" iyz="0" izz="0.005"/></inertial></link>
  <joint name="j1" type="{kind}"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>{limit1}</joint>
  <joint name="j2" type="{kind}"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>{limit2}</joint>
</robot>
"""


def _spec_text(runtime: bool, estimation: str, drives: str, source: str, limits: bool) -> str:
    """The YAML spec of one combination (a URDF's spec names `robot.urdf` beside it)."""
    tree: dict = {"name": f"m_{source}", "description": "feature matrix"}
    payload = "mp" if runtime else None
    if source == "urdf":
        assert not (runtime and drives == "none"), "a URDF's run-time parameter sets a drive"
        tree["urdf"] = {"file": "robot.urdf"}
        joints = {"j1": _drive(drives, payload), "j2": _drive(drives, None)}
        tree["joints"] = {k: v for k, v in joints.items() if v}
        if not tree["joints"]:
            del tree["joints"]
        n = 2  # torque limits: the URDF's <limit effort>, when `limits`
    else:
        n = 1 if source == "planar" else 3
        mass = "mp" if runtime else 1.5
        if source == "planar":
            tree.update(kinematics="planar", gravity=[0, -9.81, 0])
            tree["links"] = [
                {"name": "link1", "joint": "revolute", "length": 0.3, "mass": mass,
                 "com": {"distance": 0.2}, "inertia": 0.02, **_drive(drives, None)}
            ]  # fmt: skip
        else:
            tree.update(kinematics="dh", gravity=[0, 0, -9.81])
            tree["links"] = [
                {"name": "base", "joint": "revolute", "a": 0, "alpha": "90 deg", "d": 0.3,
                 "mass": 2, "com": [0, -0.05, 0], "inertia": {"xx": 0.02, "yy": 0.01, "zz": 0.02},
                 **_drive(drives, None)},
                {"name": "upper", "joint": "revolute", "a": 0.4, "alpha": 0, "d": 0,
                 "mass": 1.2, "com": [-0.2, 0, 0.01],
                 "inertia": {"xx": 0.001, "yy": 0.02, "zz": 0.02, "xy": 0.0005},
                 **_drive(drives, None)},
                {"name": "fore", "joint": "prismatic", "a": 0, "alpha": 0, "d": 0.1,
                 "mass": mass, "com": [0, 0, -0.05], "inertia": {"xx": 0.003, "yy": 0.003,
                 "zz": 0.0004}, **_drive(drives, None)},
            ]  # fmt: skip
        if limits:
            tree["torque_limits"] = [25.0, 15.0, 40.0][:n]
    if runtime:
        tree["parameters"] = {"mp": 0.7}
        tree["runtime"] = ["mp"]
    if estimation != "none":
        tree["regressor"] = True
    controller: dict = {
        "linear": {"kp": [20.0] * n, "kv": [5.0] * n},
        "nonlinear": {"kp": [20.0] * n, "kv": [5.0] * n, "alpha": [1.0] * n, "beta": [1.0] * n},
    }
    if estimation == "adaptive":
        controller["adaptive"] = {"lambda": [2.0] * n, "kd": [5.0] * n, "gamma": 0.5}
    tree["controller"] = controller
    tree["trajectory"] = {"q_d": [f"0.1*sin({k + 1}*t)" for k in range(n)]}
    tree["simulation"] = {"t_final": 1, "q0": [0] * n, "dq0": [0] * n, "rate_hz": 500}
    return yaml.safe_dump(tree, sort_keys=False)


def _combinations():
    product = itertools.product(RUNTIME, ESTIMATION, DRIVES, SOURCES)
    for index, combo in enumerate(product):
        runtime, _, drives, source = combo
        if source == "urdf" and runtime and drives == "none":
            continue  # nowhere for a URDF's run-time parameter to go
        # torque limits alternate, so each other feature is seen with and without them
        yield (*combo, index % 2 == 0)


COMBINATIONS = list(_combinations())


def _torque_limits_of(combo) -> bool:
    return combo[4]


_ROOT: list[Path] = []


def _root(tmp_path_factory) -> Path:
    if not _ROOT:
        _ROOT.append(tmp_path_factory.mktemp("matrix"))
    return _ROOT[0]


@cache
def _derived(folder: Path, combo: tuple) -> Path:
    """Kernels once, code in both precisions: `folder/<combo>/{double,float}/`."""
    here = folder / "_".join(str(c) for c in combo)
    here.mkdir(parents=True, exist_ok=True)
    if combo[3] == "urdf":
        limited = combo[4]  # torque limits from <limit effort>; continuous joints have none
        (here / "robot.urdf").write_text(_URDF.format(
            kind="revolute" if limited else "continuous",
            limit1='<limit lower="-3" upper="3" effort="40" velocity="2"/>' if limited else "",
            limit2='<limit lower="-3" upper="3" effort="20" velocity="2"/>' if limited else "",
        ))  # fmt: skip
    spec_path = here / "spec.yaml"
    spec_path.write_text(_spec_text(*combo))
    laws = build_control_laws(build_model(load_spec(spec_path)))
    kernels = build_kernels(laws)
    for precision in ("double", "float"):
        out = here / precision
        out.mkdir(exist_ok=True)
        for name, text in emit_code(laws, precision, kernels=kernels).items():
            (out / name).write_text(text)
    return here


def _import(path: Path, unique: str):
    spec = importlib.util.spec_from_file_location(unique, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _arguments(module, function, batch: int | None):
    """Seeded arguments for each parameter of `function`, one state or `batch` states."""
    rng = np.random.default_rng(7)
    n = module.NDOF
    args = []
    for name, parameter in inspect.signature(function).parameters.items():
        if parameter.kind is parameter.KEYWORD_ONLY:
            continue  # run-time parameters: their defaults
        if name == "t" or name == "gamma":
            value = 0.3 if batch is None else rng.uniform(0.1, 1, batch)
        elif name == "theta_hat":
            size = len(module.parameters())
            value = rng.uniform(0, 1, size if batch is None else (batch, size))
        elif name == "tau" and function.__name__ == "saturate":
            value = rng.uniform(-50, 50, n if batch is None else (batch, n))
        else:
            value = rng.uniform(0.1, 1, n if batch is None else (batch, n))
        args.append(value)
    return args


def _call_every_function(module) -> list[str]:
    called = []
    for name, function in inspect.getmembers(module, inspect.isfunction):
        if name.startswith("_") or function.__module__ != module.__name__:
            continue
        if name == "closed_loop_rhs":
            x = np.full(2 * module.NDOF, 0.1)
            for controller in ("linear", "nonlinear"):
                assert np.all(np.isfinite(function(0.2, x, controller)))
            called.append(name)
            continue
        one = function(*_arguments(module, function, None))
        for result in one if isinstance(one, tuple) else (one,):
            assert np.all(np.isfinite(result)), name
        kinds = [p.kind for p in inspect.signature(function).parameters.values()]
        keywords = {}
        if (
            inspect.Parameter.KEYWORD_ONLY in kinds
            and inspect.Parameter.POSITIONAL_OR_KEYWORD not in kinds
        ):
            keywords = {"mp": np.array([0.5, 0.7, 0.9])}  # a batch of run-time parameters
        if kinds:  # a batch of three states
            many = function(*_arguments(module, function, 3), **keywords)
            first = many[0] if isinstance(many, tuple) else many
            assert np.shape(first)[0] == 3, name
        called.append(name)
    return called


def _compile(source: Path, extra: tuple = ()) -> None:
    run = subprocess.run(["gcc", *CFLAGS, *extra, str(source)], capture_output=True, text=True)
    assert run.returncode == 0, f"{source}:\n{run.stderr[:3000]}"


@pytest.mark.parametrize("combo", COMBINATIONS, ids=["-".join(map(str, c)) for c in COMBINATIONS])
def test_every_feature_combination_imports_and_compiles(combo, tmp_path_factory):
    here = _derived(_root(tmp_path_factory), combo)
    name = f"m_{combo[3]}"
    runtime, estimation, drives = combo[0], combo[1], combo[2]
    module = _import(here / "double" / f"{name}.py", f"matrix_{here.name}")
    called = _call_every_function(module)
    expected = {"mass_matrix", "coriolis_matrix", "gravity", "forward_dynamics",
                "forward_kinematics", "jacobian", "inverse_dynamics", "pdplus_linear",
                "pdplus_nonlinear", "computed_torque", "pd_gravity", "desired_trajectory",
                "closed_loop_rhs"}  # fmt: skip
    expected |= {"regressor", "parameters"} if estimation != "none" else set()
    expected |= {"pdplus_adaptive"} if estimation == "adaptive" else set()
    expected |= {"friction"} if drives in ("friction", "both") else set()
    expected |= {"saturate"} if _torque_limits_of(combo) else set()
    assert set(called) == expected
    if runtime:  # the keyword reaches the kernels
        state = [np.full(module.NDOF, v) for v in (0.2, 0.5, 1.0)]
        ddq = module.forward_dynamics(*state)
        assert not np.allclose(module.forward_dynamics(*state, mp=3.0), ddq)
    for precision in ("double", "float"):
        folder = here / precision
        _compile(folder / f"{name}.c", ("-I", str(folder)))
        header = folder / "use.c"
        header.write_text(f'#include "{name}.h"\nint main(void) {{ return 0; }}\n')
        _compile(header, ("-I", str(folder)))


def test_the_matrix_covers_each_feature_with_and_without_torque_limits():
    """The alternation of torque limits leaves no feature value seen with only one of them."""
    for position in range(4):
        for value in {c[position] for c in COMBINATIONS}:
            seen = {_torque_limits_of(c) for c in COMBINATIONS if c[position] == value}
            assert seen == {False, True}, (position, value)


# --- arms the printers must survive -------------------------------------------------------


SINGULAR = {
    "massless": """
        name: massless
        description: two-link planar arm whose second link has no mass
        kinematics: planar
        gravity: [0, -9.81, 0]
        links:
          - {name: a, joint: revolute, length: 0.3, mass: 1, com: {distance: 0.2}, inertia: 0.01}
          - {name: b, joint: revolute, length: 0.2, mass: 0, com: {distance: 0.1}, inertia: 0}
        controller: {linear: {kp: [10, 10], kv: [2, 2]}}
    """,
    "coincident": """
        name: coincident
        description: two joints on one axis, the first body massless
        kinematics: dh
        gravity: [0, 0, -9.81]
        links:
          - {name: a, joint: revolute, a: 0, alpha: 0, d: 0, mass: 0, com: [0, 0, 0],
             inertia: {xx: 0, yy: 0, zz: 0}}
          - {name: b, joint: revolute, a: 0.3, alpha: 0, d: 0.1, mass: 1, com: [-0.1, 0, 0],
             inertia: {xx: 0.01, yy: 0.02, zz: 0.02}}
        controller: {linear: {kp: [10, 10], kv: [2, 2]}}
    """,
}


@pytest.mark.parametrize("arm", sorted(SINGULAR))
def test_a_singular_mass_matrix_still_gives_code_that_imports_and_compiles(arm, tmp_path):
    from pdcodegen.cli import main

    spec = tmp_path / f"{arm}.yaml"
    spec.write_text(textwrap.dedent(SINGULAR[arm]))
    out = tmp_path / "out"
    status = main(["derive", str(spec), "-o", str(out), "--quiet"])
    assert status == 1  # M > 0 is refuted, and the code is written all the same
    folder = out / arm
    tokens = list(
        tokenize.generate_tokens(io.StringIO((folder / f"{arm}.py").read_text()).readline)
    )
    bare = [
        tok.start
        for before, tok in zip(tokens, tokens[1:], strict=False)
        if tok.type == tokenize.NAME and tok.string in ("inf", "nan") and before.string != "import"
    ]
    assert not bare, f"non-finite literals at {bare}"
    module = _import(folder / f"{arm}.py", f"singular_{arm}")
    ddq = module.forward_dynamics([0.1, 0.2], [0.3, 0.4], [1.0, 2.0])
    # the singular joint's acceleration is undefined: NaN, never CasADi's folded +inf
    assert not np.any(np.isinf(ddq)) and np.any(np.isnan(ddq))
    batch = module.forward_dynamics(np.zeros((3, 2)), np.zeros((3, 2)), np.ones((3, 2)))
    assert batch.shape == (3, 2) and not np.any(np.isinf(batch))
    assert np.all(np.isfinite(module.mass_matrix([0.1, 0.2])))
    for precision in ("double", "float"):
        prec = tmp_path / precision
        assert main(["derive", str(spec), "-o", str(prec), "--precision", precision,
                     "--quiet"]) == 1  # fmt: skip
        _compile(prec / arm / f"{arm}.c")


def test_non_finite_constants_are_printed_by_name():
    """The printers' one spelling of NaN and the infinities, in both languages."""
    from pdcodegen.emit.c_printer import c_literal

    assert c_literal(math.nan, "double") == "((double)NAN)"
    assert c_literal(-math.inf, "double") == "((double)(-INFINITY))"
    assert c_literal(math.inf, "float") == "INFINITY"
    assert c_literal(1e39, "float") == "INFINITY"  # beyond FLT_MAX: what float makes of it
    assert c_literal(1e39, "double") == "1e+39"


def test_float_constants_never_leave_float_range():
    from pdcodegen.emit.c_printer import c_literal

    assert c_literal(2.2745180978679637e-47, "float") == "0.0f"
    assert c_literal(-3.7e-46, "float") == "-0.0f"
    assert c_literal(1e-40, "float") == float.hex(float(np.float32(1e-40))) + "f"
    assert c_literal(1.2e-38, "float") == "1.2e-38f"  # a normal float: as written
    assert c_literal(2.2745180978679637e-47, "double") == "2.2745180978679637e-47"


def _xarm_like_urdf(angle: str) -> str:
    """An xArm6-like arm: six revolute joints, frames turned by +-`angle` (meant as pi/2)."""
    joints = [("0 0 0.267", "0"), ("0 0 0", f"-{angle}"), ("0.0535 -0.2845 0", "0"),
              ("0.0775 0.3425 0", f"-{angle}"), ("0 0 0", angle),
              ("0.076 0.097 0", f"-{angle}")]  # fmt: skip
    bodies = [(2.38, "0.00015 0.0275 -0.01"), (2.27, "0.0367 -0.22 0.03"),
              (1.88, "0.0686 0.0317 0.0001"), (1.32, "-0.0001 0.0206 -0.024"),
              (1.34, "0.0388 0.0243 0.0011"), (0.17, "0 -0.00677 -0.01098")]  # fmt: skip
    out = ['<robot name="xarm_like">', '<link name="link_base"/>']
    for i, ((xyz, roll), (mass, com)) in enumerate(zip(joints, bodies, strict=True), 1):
        out.append(
            f'<link name="link{i}"><inertial><origin xyz="{com}"/><mass value="{mass}"/>'
            '<inertia ixx="0.005" ixy="0.0002" ixz="-0.0001" iyy="0.004" iyz="0.0003" '
            'izz="0.003"/></inertial></link>'
        )
        out.append(
            f'<joint name="joint{i}" type="revolute"><parent link="'
            f'{"link_base" if i == 1 else f"link{i - 1}"}"/><child link="link{i}"/>'
            f'<origin xyz="{xyz}" rpy="{roll} 0 0"/><axis xyz="0 0 1"/>'
            '<limit lower="-6" upper="6" effort="50" velocity="3"/></joint>'
        )
    return "\n".join([*out, "</robot>"]) + "\n"


def test_approximate_right_angles_compile_in_float_and_are_noted(tmp_path):
    """`1.5708` for pi/2 (xArm6-style): the float C compiles with -Werror and proof.md says the
    angle is approximate and what it costs."""
    from pdcodegen.cli import main

    urdf = tmp_path / "xarm_like.urdf"
    urdf.write_text(_xarm_like_urdf("1.5708"))
    out = tmp_path / "out"
    assert main(["derive", str(urdf), "-o", str(out), "--precision", "float", "--quiet"]) == 0
    source = out / "xarm_like" / "xarm_like.c"
    text = source.read_text()
    _compile(source, ("-Wdouble-promotion", "-Wfloat-conversion"))
    for literal in __import__("re").findall(r"[0-9.]+e-?[0-9]+f", text):
        value = float(literal[:-1])
        assert value == 0 or abs(value) >= 2.0**-126, literal
    report = (out / "xarm_like" / "proof.md").read_text()
    assert report.count("kept as written") == 4  # joints 2, 4, 5 and 6
    assert "-pi/2" in report and "more operations and code" in report


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))


def test_a_python_module_that_does_not_parse_is_never_returned(tmp_path, monkeypatch):
    """A template or printer defect (an empty `try:` once) is an internal error, not a file."""
    from pdcodegen.emit import python_backend

    spec = tmp_path / "spec.yaml"
    spec.write_text(_spec_text(False, "regressor", "none", "planar", False))
    laws = build_control_laws(build_model(load_spec(spec)))
    kernels = build_kernels(laws)
    assert compile(python_backend.emit_python(laws, kernels)["m_planar.py"], "m", "exec")
    monkeypatch.setattr(python_backend, "render", lambda *a, **k: "def parameters():\n    try:\n")
    with pytest.raises(AssertionError, match="does not parse"):
        python_backend.emit_python(laws, kernels)


def test_adaptive_simulation_without_run_time_parameters(tmp_path):
    """Issue 21: `simulate --controller adaptive` of such a spec was an internal error."""
    from pdcodegen.cli import main

    spec = tmp_path / "adaptive.yaml"
    spec.write_text(_spec_text(False, "adaptive", "none", "planar", False))
    out = tmp_path / "out"
    argv = ["simulate", str(spec), "--controller", "adaptive", "-o", str(out), "--path", "python",
            "--no-cache", "--quiet"]  # fmt: skip
    assert main(argv) == 0
    assert (out / "m_planar" / "adaptive" / "metrics.json").is_file()
