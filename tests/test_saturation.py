"""Torque limits: the simulated plant receives the saturated torque, and every excess is shown.

The oracle shares no code with pdcodegen's simulation: Pinocchio's dynamics of the spec
(`pinocchio_models`), the PD+ law written from its definition with Pinocchio's M, C, G, the
desired trajectory differentiated by SymPy from the spec's text, `np.clip` at the limits, and
solve_ivp (continuous) or a plain RK4 with the torque held over each step (sampled).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from pinocchio_models import pinocchio_model
from scipy.integrate import solve_ivp
from spec_mutator import run_cli

from pdcodegen.control.laws import build_control_laws
from pdcodegen.model import build_model
from pdcodegen.simulate import plots
from pdcodegen.simulate.cache import Cache
from pdcodegen.simulate.closed_loop import simulate, summary_lines, torque_excesses
from pdcodegen.simulate.reproduction import render_report, robot_entry
from pdcodegen.spec import TIME, load_spec

ROOT = Path(__file__).resolve().parents[1]
SCARA = ROOT / "tests" / "specs" / "scara.yaml"


def quiet(*args, **kwargs):
    pass


class Oracle:
    """The spec's closed loop from Pinocchio and the law's definition, nothing of pdcodegen's."""

    def __init__(self, spec, controller: str):
        values = spec.numeric_parameters
        self.model = pinocchio_model(spec)
        self.data = self.model.createData()
        self.n = spec.ndof
        gains = spec.controllers[controller]

        def vec(v):
            return np.array([float(sp.sympify(x).xreplace(values)) for x in v])

        self.controller = controller
        self.kp, self.kv = vec(gains.kp), vec(gains.kv)
        if controller == "nonlinear":
            self.alpha, self.beta = vec(gains.alpha), vec(gains.beta)
        self.limits = vec(spec.torque_limits)
        q_d = [sp.sympify(x).xreplace(values) for x in spec.trajectory]
        derivatives = [q_d, [sp.diff(x, TIME) for x in q_d], [sp.diff(x, TIME, 2) for x in q_d]]
        self._desired = sp.lambdify(TIME, derivatives, "numpy")
        sim = spec.simulation
        self.x0 = np.array([float(v.xreplace(values)) for v in sim.q0 + sim.dq0])
        self.t_final = float(sim.t_final.xreplace(values))
        self.rate = float(sim.rate_hz.xreplace(values))

    def law(self, t, q, dq):
        qd, dqd, ddqd = (np.array(v, dtype=float) for v in self._desired(t))
        m, d = self.model, self.data
        mass = pin.crba(m, d, q)
        mass = np.triu(mass) + np.triu(mass, 1).T  # crba fills the upper triangle
        coriolis = pin.computeCoriolisMatrix(m, d, q, dq).copy()
        gravity = pin.computeGeneralizedGravity(m, d, q).copy()
        e, de = q - qd, dq - dqd
        if self.controller == "linear":
            feedback = -self.kp * e - self.kv * de
        else:  # eq. (29): Kp(e) = kp / (alpha + |e|), Kv(de) = kv / (beta + |de|)
            feedback = (
                -self.kp / (self.alpha + np.abs(e)) * e - self.kv / (self.beta + np.abs(de)) * de
            )
        return mass @ ddqd + coriolis @ dqd + gravity + feedback

    def accelerations(self, q, dq, tau):
        return pin.aba(self.model, self.data, q, dq, tau).copy()

    def plant_torque(self, t, q, dq, clip: bool):
        tau = self.law(t, q, dq)
        return np.clip(tau, -self.limits, self.limits) if clip else tau

    def continuous(self, t_grid, clip: bool):
        n = self.n

        def rhs(t, x):
            q, dq = x[:n], x[n:]
            return np.concatenate(
                (dq, self.accelerations(q, dq, self.plant_torque(t, q, dq, clip)))
            )

        sol = solve_ivp(
            rhs, (0.0, t_grid[-1]), self.x0, "DOP853", t_eval=t_grid, rtol=1e-10, atol=1e-12
        )
        assert sol.success, sol.message
        return sol.y[:n].T

    def sampled(self, steps: int, clip: bool):
        """RK4 at the spec's rate, the torque computed at each step's start and held over it."""
        n, h = self.n, 1.0 / self.rate
        x = self.x0.copy()
        out = [x[:n].copy()]

        def f(x, tau):
            return np.concatenate((x[n:], self.accelerations(x[:n], x[n:], tau)))

        for k in range(steps):
            tau = self.plant_torque(k * h, x[:n], x[n:], clip)
            k1 = f(x, tau)
            k2 = f(x + 0.5 * h * k1, tau)
            k3 = f(x + 0.5 * h * k2, tau)
            k4 = f(x + h * k3, tau)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            out.append(x[:n].copy())
        return np.array(out)


@pytest.fixture(scope="module")
def spec():
    return load_spec(SCARA)


@pytest.fixture(scope="module")
def runs(spec, tmp_path_factory):
    """linear saturated, linear unsaturated, nonlinear saturated; one cache for their code."""
    laws = build_control_laws(build_model(spec))
    cache = Cache(tmp_path_factory.mktemp("cache"), log=quiet)
    return {
        ("linear", True): simulate(laws, "linear", log=quiet, cache=cache),
        ("linear", False): simulate(laws, "linear", log=quiet, cache=cache, saturation=False),
        ("nonlinear", True): simulate(laws, "nonlinear", log=quiet, cache=cache),
        "laws": laws,
    }


def test_the_spec_is_a_scara_whose_law_exceeds_its_limits(spec, runs):
    assert [link.joint for link in spec.links] == ["revolute", "revolute", "prismatic", "revolute"]
    assert spec.kinematics == "dh" and float(spec.links[1].alpha) == pytest.approx(np.pi)
    joints = runs[("linear", True)].metrics["joints"]
    assert [j["torque_limit_exceeded"] for j in joints] == [True, True, False, True]


def test_continuous_plant_receives_the_saturated_torque(spec, runs):
    """The Python path against solve_ivp on Pinocchio's dynamics with np.clip on the law."""
    run = runs[("linear", True)].runs["python"]
    expected = Oracle(spec, "linear").continuous(run.t, clip=True)
    assert np.max(np.abs(run.q - expected)) < 1e-6


def test_without_saturation_the_plant_receives_the_law_torque(spec, runs):
    run = runs[("linear", False)].runs["python"]
    oracle = Oracle(spec, "linear")
    unclipped = oracle.continuous(run.t, clip=False)
    assert np.max(np.abs(run.q - unclipped)) < 1e-6
    # and saturation really changes the motion, far beyond the agreement above
    saturated = runs[("linear", True)].runs["python"].q
    assert np.max(np.abs(saturated - unclipped)) > 1e-2
    np.testing.assert_array_equal(run.tau_applied, run.tau)


@pytest.mark.parametrize("controller", ["linear", "nonlinear"])
def test_sampled_plant_receives_the_saturated_torque(spec, runs, controller):
    """The C path (RK4, zero-order hold) against the same loop written here, with np.clip."""
    run = runs[(controller, True)].runs["c"]
    expected = Oracle(spec, controller).sampled(len(run.t) - 1, clip=True)
    assert np.max(np.abs(run.q - expected)) < 1e-9
    limits = np.array(runs[(controller, True)].torque_limits)
    np.testing.assert_array_equal(run.tau_applied, np.clip(run.tau, -limits, limits))


def test_the_check_run_with_the_controller_at_every_stage_is_saturated_too(runs):
    result = runs[("linear", True)]
    assert result.metrics["python_c_continuous_max_difference"] < 1e-4


def test_applied_torque_stays_within_the_limits(runs):
    result = runs[("linear", True)]
    limits = np.array(result.torque_limits)
    for path in ("python", "c"):
        run = result.runs[path]
        assert np.all(np.abs(run.tau_applied) <= limits)
    for joint, limit in zip(result.metrics["joints"], limits, strict=True):
        if joint["torque_limit_exceeded"]:
            assert joint["peak_applied_torque"] == pytest.approx(limit)
            assert joint["peak_torque"] > limit
        else:
            assert joint["peak_applied_torque"] == joint["peak_torque"] < limit


def _intervals(t, magnitude, limit):
    """Intervals of samples over the limit, by a plain loop (the metrics use numpy edges)."""
    out, start = [], None
    for k, over in enumerate(magnitude > limit):
        if over and start is None:
            start = k
        if start is not None and (not over or k == len(t) - 1):
            stop = k if over else k - 1
            out.append((t[start], t[stop], magnitude[start : stop + 1].max()))
            start = None
    return out


@pytest.mark.parametrize("key", [("linear", True), ("nonlinear", True), ("linear", False)])
def test_every_excess_is_in_the_metrics(runs, key):
    result = runs[key]
    listed = result.metrics["torque_excesses"]
    expected = []
    for path in ("python", "c"):
        run = result.runs[path]
        for i, limit in enumerate(result.torque_limits):
            for start, end, peak in _intervals(run.t, np.abs(run.tau[:, i]), limit):
                expected.append((path, i + 1, start, end, peak))
    assert [(x["path"], x["joint"], x["start"], x["end"], x["peak"]) for x in listed] == expected
    assert expected  # the scenario does exceed its limits
    assert all(x["limit"] == result.torque_limits[x["joint"] - 1] for x in listed)
    assert not [x for x in listed if x["joint"] == 3]  # the quill stays within its limit


def test_excesses_of_a_single_sample_and_at_the_end():
    from pdcodegen.simulate.closed_loop import Run

    t = np.arange(6) / 10
    tau = np.array([[0.0], [2.0], [0.0], [0.0], [3.0], [4.0]])
    zeros = np.zeros_like(tau)
    run = Run("c", t, zeros, zeros, zeros, zeros, tau)
    found = torque_excesses(run, ("j",), (1.0,))
    assert [(x["start"], x["end"], x["peak"]) for x in found] == [(0.1, 0.1, 2.0), (0.4, 0.5, 4.0)]


def test_metrics_keep_their_keys_and_add_the_saturation(runs):
    result = runs[("linear", True)]
    m = result.metrics
    for joint in m["joints"]:
        for key in ("settling_time", "peak_torque", "torque_limit", "torque_limit_exceeded"):
            assert key in joint
    assert m["torque_limits"] == [30.0, 15.0, 30.0, 0.5]
    assert m["saturation_applied"] is True
    assert runs[("linear", False)].metrics["saturation_applied"] is False
    json.dumps(m, allow_nan=False)


def test_console_lists_every_excess(spec, runs):
    for key in (("linear", True), ("linear", False)):
        result = runs[key]
        lines = summary_lines(result, tuple(link.joint for link in spec.links))
        excess_lines = [line for line in lines if line.startswith("torque limit exceeded")]
        assert len(excess_lines) == len(result.metrics["torque_excesses"])
        for x, line in zip(result.metrics["torque_excesses"], excess_lines, strict=True):
            assert f"joint {x['joint']} ({x['name']})" in line
            assert f"{x['start']:.3f}-{x['end']:.3f} s" in line
            assert f"{x['peak']:.4g}" in line and f"limit {x['limit']:g}" in line
        applied = [line for line in lines if line.startswith("torque limits")]
        assert ("NOT applied" in applied[0]) == (not key[1])


def test_torque_plot_draws_the_limits(spec, runs, monkeypatch):
    captured = []
    monkeypatch.setattr(plots, "_to_png", lambda fig: captured.append(fig) or b"")
    result = runs[("linear", True)]
    plots.scenario_figures(result, tuple(link.joint for link in spec.links))
    torque = next(f for f in captured if "torques" in f._suptitle.get_text())
    assert "saturated" in torque._suptitle.get_text()
    axes = [ax for ax in torque.axes if ax.get_visible()]
    for ax, limit in zip(axes, result.torque_limits, strict=True):
        levels = {
            round(float(line.get_ydata()[0]), 12)
            for line in ax.get_lines()
            if len(set(np.ravel(line.get_ydata()))) == 1
        }
        assert {limit, -limit} <= levels
        assert any("limit" in text.get_text() for text in ax.get_legend().get_texts())
        assert any("applied" in text.get_text() for text in ax.get_legend().get_texts())


def test_report_lists_every_excess_and_is_about_this_robot(spec, runs):
    results = {"linear": runs[("linear", True)], "nonlinear": runs[("nonlinear", True)]}
    text = render_report([spec], [robot_entry(spec, runs["laws"], results)])
    assert "# Simulation report" in text
    assert "paper" not in text.lower()
    assert f"## scara ({spec.path})" in text
    for result in results.values():
        for x in result.metrics["torque_excesses"]:
            run = "continuous" if x["path"] == "python" else "sampled C"
            assert (
                f"| {run} | {x['joint']} ({x['name']}) | {x['start']:.3f} | {x['end']:.3f} |"
                in (text)
            )
    assert "Torque limits 30, 15, 30, 0.5" in text and "applied" in text


def test_cli_prints_excesses_and_writes_the_applied_torque(tmp_path, monkeypatch):
    # in this process (the console script's main); the second run takes the first's generated
    # code and compiled C from a cache of the test's own
    monkeypatch.setenv("PDCODEGEN_CACHE_DIR", str(tmp_path / "cache"))
    outputs = {}
    for flag in ((), ("--no-saturation",)):
        out = tmp_path / ("sat" if not flag else "nosat")
        status, err, _ = run_cli(
            ["simulate", str(SCARA), "--controller", "linear", "-o", str(out), *flag]
        )
        assert status == 0, err
        outputs[flag] = (err, out / "scara" / "linear")
    stderr, folder = outputs[()]
    metrics = json.loads((folder / "metrics.json").read_text())
    for x in metrics["torque_excesses"]:
        assert f"joint {x['joint']} ({x['name']})" in stderr
        assert f"{x['start']:.3f}-{x['end']:.3f} s" in stderr
    assert "applied: the plant receives the saturated torque" in stderr
    header = (folder / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[-4:] == [f"tau_applied_{n}" for n in ("shoulder", "elbow", "quill", "wrist")]
    stderr, folder = outputs[("--no-saturation",)]
    assert "NOT applied" in stderr
    assert json.loads((folder / "metrics.json").read_text())["saturation_applied"] is False
    header = (folder / "trajectory.csv").read_text().splitlines()[0]
    assert "tau_applied" not in header
