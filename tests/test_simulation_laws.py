"""Every law of the control stage in simulation (simulate/closed_loop.py, law_table.py,
lyapunov.py, adaptive.py): computed torque and PD + gravity next to PD+, through the C and
Python paths, with their gains' origin recorded; `--controller` takes the spec's laws; a law
appended to `control.laws.LAW_BUILDERS` by this module is simulated with no change elsewhere.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from toy_law import TOY, toy_law

from pdcodegen.control import laws as control_laws
from pdcodegen.control.laws import build_control_laws
from pdcodegen.errors import SpecError
from pdcodegen.model import build_model
from pdcodegen.simulate import law_table
from pdcodegen.simulate.adaptive import RUNS, error_figure, run_mismatch
from pdcodegen.simulate.closed_loop import (
    GainSource,
    check_controller,
    controller_choices,
    kernel_cache_key,
    load_generated,
    simulate,
)
from pdcodegen.simulate.plots import figure_names
from pdcodegen.simulate.reproduction import comparison
from pdcodegen.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
TWOLINK = ROOT / "derive" / "twolink.yaml"
ONELINK = ROOT / "derive" / "onelink.yaml"
LAWS = ("linear", "nonlinear", "computed_torque", "pd_gravity")


def quiet(*args, **kwargs):
    pass


@pytest.fixture(autouse=True)
def _private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("PDCODEGEN_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "cache"))


@pytest.fixture(scope="module")
def twolink():
    return build_control_laws(build_model(load_spec(TWOLINK)))


@pytest.fixture(scope="module")
def results(twolink):
    return {name: simulate(twolink, name, log=quiet) for name in twolink.names}


def test_every_law_of_the_control_stage_is_simulated(twolink, results):
    assert set(LAWS) <= set(twolink.names)
    assert set(results) == set(twolink.names)
    for name, result in results.items():
        assert result.metrics["controller"] == name
        assert result.metrics["law"] == twolink.law(name).title


@pytest.mark.parametrize("name", LAWS)
def test_c_path_equals_python_path_per_law(results, name):
    """The C driver's law table calls the same function as the Python path: with the controller
    at every RK4 stage both integrate one continuous loop, to integration accuracy."""
    assert results[name].metrics["python_c_continuous_max_difference"] < 1e-6
    assert results[name].metrics["python_c_max_difference"] > 1e-6  # the hold is really there


def test_computed_torque_tracks_with_small_error(twolink, results):
    m = results["computed_torque"].metrics
    for joint in m["joints"]:
        assert joint["settled"], joint
        assert joint["final_error"] < 1e-5
    run = results["computed_torque"].runs["python"]
    late = run.t >= 12.0
    assert np.max(np.abs(run.e[late])) < 1e-4


def test_computed_torque_default_gains_are_linear_over_the_mass_at_q0(twolink, results):
    """No controller.computed_torque in the spec: kp_i / M_ii(q0), kv_i / M_ii(q0) from the
    linear PD+ gains, M from the model's closed form (not the generated code that simulate
    evaluates), to 3 significant digits; recorded as defaults in metrics.json."""
    m = results["computed_torque"].metrics
    assert m["gains_source"] == GainSource.DEFAULT.value
    assert "M_ii" in m["gains_default_rule"]
    spec = twolink.spec
    assert [float(v) for v in spec.simulation.q0] == [0.0, 0.0]
    closed = twolink.dynamics.mass_matrix  # in c_i = cos q_i, s_i = sin q_i: 1 and 0 at q0 = 0
    at_q0 = {x: (1 if x.name.startswith("c") else 0) for x in closed.free_symbols}
    mass = closed.xreplace(at_q0)
    linear = spec.controllers["linear"]
    for key in ("kp", "kv"):
        expected = [float(g) / float(mass[i, i]) for i, g in enumerate(getattr(linear, key))]
        assert m["gains"][key] == pytest.approx(expected, rel=5e-3)
    assert results["linear"].metrics["gains_source"] == GainSource.SPEC.value
    assert results["linear"].metrics["gains"] == {"kp": [5.0, 15.0], "kv": [10.0, 25.0]}
    json.dumps(m, allow_nan=False)


def test_pd_gravity_lags_a_moving_q_d(results):
    """Same gains as linear PD+ (its defaults), same trajectory: without the feed-forward the
    error does not go to zero and is far larger than PD+'s."""
    pdg, lin = results["pd_gravity"].metrics, results["linear"].metrics
    assert pdg["gains"] == lin["gains"]
    assert max(pdg["rms_error"]) > 1.5 * max(lin["rms_error"])
    assert max(j["final_error"] for j in pdg["joints"]) > 100 * max(
        j["final_error"] for j in lin["joints"]
    )
    # its V holds for a constant q_d only: none recorded here, no V figure
    assert pdg["lyapunov_function"] is None and pdg["lyapunov_verdict"] is None
    assert "lyapunov" not in figure_names(results["pd_gravity"])
    assert "lyapunov" in figure_names(results["linear"])


def test_computed_torque_records_no_lyapunov_function(results):
    m = results["computed_torque"].metrics
    assert m["lyapunov_function"] is None and m["lyapunov_initial"] is None
    assert results["linear"].metrics["lyapunov_function"].startswith("V = 1/2 de^T M(q) de")


def test_report_comparison_states_the_lag_beside_linear_pdplus(twolink, results):
    view = comparison(twolink, results)
    assert [r["controller"] for r in view["rows"]] == list(results)
    (lag,) = view["lags"]  # PD + gravity is the only regulator of the built-in laws
    assert lag["title"] == "PD + gravity" and view["reference"] == "linear PD+"
    assert float(lag["ratio"]) > 1.5


def test_pd_gravity_regulates_to_a_constant_q_d(tmp_path):
    """A constant q_d (a spec built here): the law converges, and V = 1/2 dq^T M dq +
    1/2 e^T Kp e is recorded and never increases along the continuous run."""
    text = TWOLINK.read_text().replace('q_d: ["cos(pi*t)", "sin(pi*t)"]', 'q_d: ["0.5", "-0.3"]')
    assert 'q_d: ["0.5", "-0.3"]' in text
    path = tmp_path / "constant.yaml"
    path.write_text(text)
    laws = build_control_laws(build_model(load_spec(path)))
    result = simulate(laws, "pd_gravity", paths=("python",), log=quiet)
    m = result.metrics
    assert max(j["final_error"] for j in m["joints"]) < 1e-3
    assert m["lyapunov_function"].startswith("V = 1/2 dq^T M(q) dq")
    assert m["lyapunov_verdict"] != "rises"
    v = result.runs["python"].lyapunov
    assert v[-1] < 1e-3 * v[0]
    e0 = np.array([0.5, -0.3])  # q0 = 0: V(0) = 1/2 e^T Kp e, dq0 = 0
    assert v[0] == pytest.approx(0.5 * e0 @ (np.array([5.0, 15.0]) * e0), rel=1e-12)


def test_unknown_controller_exits_2_listing_the_choices(tmp_path, capsys):
    from pdcodegen.cli import main as cli_main

    status = cli_main(["simulate", str(ONELINK), "--controller", "bogus", "-o", str(tmp_path)])
    err = capsys.readouterr().err
    assert status == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "onelink.yaml" in err and "bogus" in err
    for name in LAWS:
        assert name in err
    assert "adaptive" not in err  # the spec has no controller.adaptive
    assert not list(tmp_path.iterdir())


def test_controller_choices_add_adaptive_only_with_its_section():
    spec = SimpleNamespace(path="x.yaml")
    with_it = SimpleNamespace(names=("a", "b"), adaptive=object(), spec=spec)
    without = SimpleNamespace(names=("a", "b"), adaptive=None, spec=spec)
    assert controller_choices(with_it) == ("a", "b", "adaptive")
    assert controller_choices(without) == ("a", "b")
    check_controller(with_it, "adaptive")
    with pytest.raises(SpecError, match=r"controller.adaptive: missing.*choices are a, b\)$"):
        check_controller(without, "adaptive")
    with pytest.raises(SpecError, match="has no law 'c'.*the choices are a, b$"):
        check_controller(without, "c")


def test_mismatch_scenario_has_the_computed_torque_run():
    """twolink_adaptive: computed torque with the believed model beside linear PD+ and the
    adaptive law. It cancels the wrong model at the actual state: a steady error far above the
    adaptive law's."""
    laws = build_control_laws(build_model(load_spec(ROOT / "derive" / "twolink_adaptive.yaml")))
    with tempfile.TemporaryDirectory() as folder:
        code, _ = load_generated(laws, Path(folder), with_c=False)
        result = run_mismatch(laws, code.module, log=quiet)
    m = result.metrics
    assert set(result.error) == {run.key for run in RUNS}
    ct, ada = m["computed_torque_mismatched"], m["adaptive"]
    assert max(ct["steady_max_error"]) > 10 * max(ada["steady_max_error"])
    assert m["computed_torque_gains_source"] == GainSource.DEFAULT.value
    assert set(m["computed_torque_gains"]) == {"kp", "kv"}
    for key in ("linear_mismatched", "adaptive", "theta_relative_error_final"):
        assert key in m  # the existing keys stay
    assert error_figure(result)[:4] == b"\x89PNG"


def test_a_law_appended_in_a_test_is_simulated_by_both_paths(monkeypatch):
    base = build_control_laws(build_model(load_spec(ONELINK)))
    monkeypatch.setattr(control_laws, "LAW_BUILDERS", [*control_laws.LAW_BUILDERS, toy_law])
    laws = build_control_laws(build_model(load_spec(ONELINK)))
    assert laws.names[-1] == TOY
    header = law_table.c_law_header(laws.laws)
    assert f"case {len(laws.laws) - 1}: /* {TOY} */" in header
    # the compiled code's cache key covers the law table
    assert kernel_cache_key(laws, True)["laws_header_sha256"] != kernel_cache_key(base, True)[
        "laws_header_sha256"
    ]
    toy = simulate(laws, TOY, log=quiet)
    linear = simulate(laws, "linear", log=quiet)
    m = toy.metrics
    assert m["python_c_continuous_max_difference"] < 1e-6
    assert m["gains_source"] == GainSource.DEFAULT.value and m["lyapunov_function"] is None
    for path in ("python", "c"):
        assert np.max(np.abs(toy.runs[path].q - linear.runs[path].q)) < 1e-9
        np.testing.assert_allclose(toy.runs[path].feedback, linear.runs[path].feedback, atol=1e-9)
    assert "toy PD" in toy.metrics["law"]


def test_a_law_argument_that_is_neither_state_nor_gain_is_refused(monkeypatch):
    laws = build_control_laws(build_model(load_spec(ONELINK)))
    law = laws.law("linear")
    bad = SimpleNamespace(**{**law.__dict__, "arguments": (*law.arguments, "gamma")})
    with pytest.raises(law_table.LawTableError, match="gamma"):
        law_table.c_law_header((bad,))


def test_report_puts_the_laws_side_by_side(twolink, results):
    from pdcodegen.simulate.reproduction import render_report, robot_entry

    spec = twolink.spec
    text = render_report([spec], [robot_entry(spec, twolink, results)])
    assert "### twolink: the laws side by side" in text
    for title in ("linear PD+", "nonlinear PD+", "computed torque", "PD + gravity"):
        assert f"### twolink, {title}\n" in text
    assert "PD + gravity is a regulator" in text and "visibly lags this moving q_d" in text
    rms = results["pd_gravity"].metrics["rms_error"]
    assert f"{rms[0]:.3f}".rstrip("0") in text  # its measured error, beside linear PD+'s
    assert "V(t): none recorded: computed torque" in text
    assert "the spec gives no `controller.computed\\_torque`, so the law's defaults" in text
    # the paper's claims stay about the PD+ laws only
    claims = [c for c in robot_entry(spec, twolink, results)["claims"] if c["controller"]]
    assert all("computed" not in c["measured"] for c in claims)


def test_cli_simulate_a_law_without_a_lyapunov_function(tmp_path, capsys):
    from pdcodegen.cli import main as cli_main

    argv = ["simulate", str(ONELINK), "--controller", "computed_torque", "-o", str(tmp_path),
            "--no-render", "--no-cache"]  # fmt: skip
    assert cli_main(argv) == 0
    err = capsys.readouterr().err
    assert "its default gains: kp = [20]; kv = [50]" in err  # 2.5 / (m l^2 = 0.125), 6.25 / 0.125
    folder = tmp_path / "onelink" / "computed_torque"
    names = {p.name for p in folder.iterdir()}
    assert {"metrics.json", "trajectory.csv", "trajectory_c.csv", "error.png"} <= names
    assert "lyapunov.png" not in names
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics["gains"] == {"kp": [20.0], "kv": [50.0]}
    assert metrics["lyapunov_initial"] is None and metrics["settling_time"][0] < 20.0


def test_the_spec_gains_of_a_law_are_used_and_recorded(tmp_path):
    text = TWOLINK.read_text().replace(
        "controller:\n", "controller:\n  computed_torque: {kp: [4, 9], kv: [4, 6]}\n", 1
    )
    assert "computed_torque: {kp: [4, 9]" in text
    path = tmp_path / "ct.yaml"
    path.write_text(text)
    laws = build_control_laws(build_model(load_spec(path)))
    m = simulate(laws, "computed_torque", paths=("python",), log=quiet).metrics
    assert m["gains"] == {"kp": [4.0, 9.0], "kv": [4.0, 6.0]}
    assert m["gains_source"] == GainSource.SPEC.value and "gains_default_rule" not in m
    # the closed loop is e'' + Kv e' + Kp e = 0: critically damped joints (kv^2 = 4 kp) settle
    assert all(j["final_error"] < 1e-6 for j in m["joints"])


def test_a_shape_integral_over_its_call_budget_records_no_lyapunov_function(monkeypatch):
    """The simulation integrates the law's gain shape under the same call budget as the proofs
    (a spec's own shape SymPy cannot integrate must not hang a run): over it, no V is recorded
    rather than one that was not derived."""
    from pdcodegen import call_budget
    from pdcodegen.control.shape_integral import integral
    from pdcodegen.simulate.lyapunov import lyapunov_of

    laws = build_control_laws(build_model(load_spec(ONELINK)))
    law = laws.law("nonlinear")
    gains = {"kp": (1.0,), "kv": (1.0,), "alpha": (1.0,), "beta": (1.0,)}
    assert lyapunov_of(laws, law, gains) is not None
    monkeypatch.setattr(call_budget, "SHAPE_CALLS", 1_000)
    with pytest.raises(call_budget.CallBudgetExceeded):
        integral(law.kp_shape)
    assert lyapunov_of(laws, law, gains) is None
