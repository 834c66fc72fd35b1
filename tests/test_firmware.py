"""The generated float controller on an emulated Cortex-M4F (QEMU mps2-an386), issue 6.

Builds examples/firmware (which generates the code with `pdcodegen derive --precision float`),
runs the paper's two-link scenario on QEMU with a time limit and compares it with the desktop
double-precision loop of `pdcodegen.simulate.closed_loop` at every printed sample; then the
same for other robots (`make run SPEC=...`): one without nonlinear gains, one with six joints
and torque limits written by `pdcodegen init`.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdcodegen.control.laws import build_control_laws
from pdcodegen.model.closed_form import derive
from pdcodegen.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "examples" / "firmware" / "run_on_target.py"


def _load_script():
    spec = importlib.util.spec_from_file_location("pdcodegen_run_on_target", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up while being built
    spec.loader.exec_module(module)
    return module


target = _load_script()
MISSING = target.missing_tools()
needs_target = pytest.mark.skipif(
    bool(MISSING),
    reason=f"needs {', '.join(MISSING)} (apt-get install gcc-arm-none-eabi "
    "libnewlib-arm-none-eabi qemu-system-arm; .ci/run installs them)",
)


@pytest.fixture(scope="module")
def laws():
    return build_control_laws(derive(load_spec(ROOT / "derive" / "twolink.yaml")))


@pytest.fixture(scope="module")
def output(tmp_path_factory):
    build = tmp_path_factory.mktemp("firmware-build")
    return target.parse_output(target.build_and_run(build, timeout=60))


def _init_spec(folder: Path) -> Path:
    """A robot the firmware was never written for: a UR5e-like arm as `pdcodegen init` gives it
    (six joints, torque limits, q0 off the trajectory), shortened to keep QEMU's run short."""
    import shutil

    import yaml

    shutil.copy(ROOT / "derive" / "ur5e.urdf", folder / "arm.urdf")
    done = subprocess.run(
        [sys.executable, "-m", "pdcodegen", "init", "arm.urdf", "--quiet"],
        capture_output=True, text=True, cwd=folder, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    tree = yaml.safe_load(done.stdout)
    tree["simulation"]["t_final"] = 2
    (folder / "arm.yaml").write_text(yaml.safe_dump(tree, sort_keys=False))
    return folder / "arm.yaml"


@pytest.fixture(scope="module", params=["onelink", "init"])
def other_robot(request, tmp_path_factory):
    """(laws, target output, comparisons) for a robot other than the two-link arm."""
    if MISSING:
        pytest.skip(f"needs {', '.join(MISSING)}")
    folder = tmp_path_factory.mktemp(f"firmware-{request.param}")
    if request.param == "init":
        spec = _init_spec(folder)
    else:
        spec = ROOT / "derive" / f"{request.param}.yaml"
    laws = target.spec_laws(spec)
    out = target.parse_output(target.build_and_run(folder / "build", timeout=120, spec=spec))
    return laws, out, {c.law: c for c in target.compare(out, target.desktop_runs(laws))}


@pytest.fixture(scope="module")
def comparisons(output, laws):
    return {c.law: c for c in target.compare(output, target.desktop_runs(laws))}


@needs_target
def test_firmware_runs_the_specs_scenario(output, laws):
    target.check_scenario(output.scenario, laws)  # raises on a mismatch
    assert output.scenario["rate_hz"] == "1000" and float(output.scenario["t_final"]) == 20


@needs_target
@pytest.mark.parametrize("law", target.LAWS)
def test_every_step_ran_and_every_10_ms_was_printed(output, law):
    run = output.runs[law]
    assert run.cost["periods"] == 20001 and run.cost["plant_calls"] == 4 * 20000
    assert np.array_equal(run.step, np.arange(0, 20001, 10))


@needs_target
@pytest.mark.parametrize("law", target.LAWS)
def test_on_target_final_error_below_1e_3_rad(comparisons, law):
    final = comparisons[law].target.final_error
    assert final.shape == (2,)
    assert np.all(final < 1e-3), final


@needs_target
@pytest.mark.parametrize("law", target.LAWS)
def test_on_target_run_stays_within_1e_3_rad_of_the_desktop_run(comparisons, law):
    c = comparisons[law]
    assert c.samples == 2001
    assert np.all(c.max_deviation < 1e-3), c.max_deviation
    # float against double on the same loop: the deviation is rounding, far below the bound
    assert np.all(c.max_deviation < 1e-4), c.max_deviation


@needs_target
@pytest.mark.parametrize("law", target.LAWS)
def test_on_target_errors_match_the_desktop_errors(comparisons, law):
    c = comparisons[law]
    assert np.allclose(c.target.final_error, c.desktop_final_error, atol=1e-5)
    assert np.allclose(c.target.peak_error, c.desktop_peak_error, atol=1e-4)
    # the printed errors are the errors of the printed positions
    assert np.all(c.target.peak_error >= np.max(np.abs(c.target.e), axis=0))


def test_parse_output_rejects_an_unfinished_run():
    with pytest.raises(target.FirmwareError, match="did not finish"):
        target.parse_output("scenario rate_hz=1000\nbegin linear\ns 0 0 0 -1 0\n")


@needs_target
def test_any_spec_runs_on_the_target(other_robot):
    laws, out, comparisons = other_robot
    target.check_scenario(out.scenario, laws)  # the spec's robot, rate, duration and start
    assert out.scenario["robot"] == laws.spec.name
    assert sorted(out.runs) == sorted(target.laws_of(laws))  # onelink: linear gains only
    sim = laws.spec.simulation
    steps = round(float(sim.t_final) * float(sim.rate_hz))
    for law, c in comparisons.items():
        run = out.runs[law]
        assert run.cost["periods"] == steps + 1 and run.cost["plant_calls"] == 4 * steps
        assert run.q.shape == (len(run.step), laws.spec.ndof)
        # float on the target against double on the desktop, the same loop (saturated alike)
        assert np.all(c.max_deviation < 1e-4), (law, c.max_deviation)
        assert np.allclose(c.target.final_error, c.desktop_final_error, atol=1e-5)
        assert np.allclose(c.target.peak_error, c.desktop_peak_error, atol=1e-4)


@needs_target
def test_the_firmware_uses_the_projects_python_not_the_systems(tmp_path):
    # PYTHON given: used for the name, the scenario and the derive (a python3 first on PATH
    # that cannot import pdcodegen would fail the build)
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "python3").write_text("#!/bin/sh\necho 'not the project python' >&2\nexit 9\n")
    (fake / "python3").chmod(0o755)
    env = {**os.environ, "PATH": f"{fake}:{os.environ['PATH']}"}
    done = subprocess.run(
        ["make", "-C", str(SCRIPT.parent), f"BUILD={tmp_path / 'b'}", f"PYTHON={sys.executable}",
         f"SPEC={ROOT / 'derive' / 'onelink.yaml'}", "build"],
        capture_output=True, text=True, env=env, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "not the project python" not in done.stderr
    assert (tmp_path / "b" / "gen" / "onelink" / "onelink.c").exists()
    # without PYTHON and without a .venv at the root: a clear error, not the system python3
    if not (ROOT / ".venv" / "bin" / "python").exists():
        done = subprocess.run(
            ["make", "-C", str(SCRIPT.parent), f"BUILD={tmp_path / 'c'}", "build"],
            capture_output=True, text=True, env=env, timeout=120,
        )  # fmt: skip
        assert done.returncode != 0
        assert ".venv/bin/python" in done.stderr and "PYTHON=" in done.stderr
        assert "not the project python" not in done.stderr
