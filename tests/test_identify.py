"""`pdcodegen identify`: base parameters from logged data, by least squares (issue 12).

Data are simulated from a spec: an exciting motion (a sum of sines per joint), the torque from
the generated Python module's M, C, G (`emit_code`, the code `derive` writes), Gaussian noise
on the torque. The estimate must recover the spec's base parameters within 3 reported standard
deviations, the standard deviations must be right (a Monte Carlo over noise draws), bad logs
must exit 2 with one line naming the problem and write nothing, and `--write-spec` must write a
spec whose M, C, G are those of the robot that made the data.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from pdcodegen import cli
from pdcodegen.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
TWOLINK = ROOT / "derive" / "twolink.yaml"
PUMA = ROOT / "derive" / "puma560.yaml"


# --- simulated logs -------------------------------------------------------------------------


def _module(spec_path: Path, folder: Path):
    """The generated Python module of a spec (what `pdcodegen derive` writes), imported."""
    import pdcodegen as pdc

    spec = pdc.load_spec(spec_path)
    files = pdc.emit_code(pdc.build_control_laws(pdc.build_model(spec)))
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{spec.name}.py"
    path.write_text(files[f"{spec.name}.py"])
    name = f"identify_test_{folder.name}_{spec.name}"
    loader = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(loader)
    sys.modules[name] = module
    loader.loader.exec_module(module)
    return module


def _motion(n: int, seconds: float, rate: float, seed: int, amplitude=0.8):
    """q, dq, ddq of a sum of five sines per joint (0.1 to 1.3 Hz, random amplitudes/phases)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(seconds * rate))) / rate
    omega = 2 * np.pi * np.array([0.1, 0.3, 0.55, 0.85, 1.3])
    amplitudes = np.broadcast_to(np.asarray(amplitude, float), (n,))[:, None]
    a = rng.uniform(0.3, 1.0, (n, omega.size)) * rng.choice([-1, 1], (n, omega.size))
    a = a * amplitudes / omega.size * 1.5
    phase = rng.uniform(0, 2 * np.pi, (n, omega.size))
    arg = omega * t[:, None, None] + phase
    q = (a * np.sin(arg)).sum(-1)
    dq = (a * omega * np.cos(arg)).sum(-1)
    ddq = (-a * omega**2 * np.sin(arg)).sum(-1)
    return t, q, dq, ddq


def _torque(module, q, dq, ddq, friction=None):
    tau = (
        np.einsum("kij,kj->ki", module.mass_matrix(q), ddq)
        + np.einsum("kij,kj->ki", module.coriolis_matrix(q, dq), dq)
        + module.gravity(q)
    )
    if friction is not None:  # (viscous, coulomb, width) per joint, added by the test
        viscous, coulomb, width = (np.asarray(x, float) for x in friction)
        tau = tau + viscous * dq + coulomb * np.tanh(dq / width)
    return tau


def _write_csv(path: Path, t, q, dq, ddq, tau, columns=None) -> Path:
    n = q.shape[1]
    blocks = {"t": t[:, None], "q": q, "dq": dq, "ddq": ddq, "tau": tau}
    names, data = [], []
    for prefix in columns or ("t", "q", "dq", "ddq", "tau"):
        if blocks[prefix] is None:
            continue
        names += ["t"] if prefix == "t" else [f"{prefix}{i + 1}" for i in range(n)]
        data.append(blocks[prefix])
    table = np.hstack(data)
    with path.open("w") as handle:
        handle.write(",".join(names) + "\n")
        for row in table:
            handle.write(",".join(repr(float(x)) for x in row) + "\n")
    return path


@dataclasses.dataclass
class Run:
    status: int
    stderr: str
    folder: Path
    record: dict | None


def _identify(capsys, spec: Path, data: Path, out: Path, *extra: str) -> Run:
    status = cli.main(["identify", str(spec), str(data), "-o", str(out), "--quiet", *extra])
    stderr = capsys.readouterr().err
    folder = out / load_spec(spec).name / "identify"
    record = None
    if status == 0:
        record = json.loads((folder / "identify.json").read_text())
    return Run(status, stderr, folder, record)


def _z(record, truth) -> np.ndarray:
    rows = record["base_parameters"]["parameters"]
    estimate = np.array([r["estimate"] for r in rows])
    std = np.array([r["std"] for r in rows])
    return (estimate - np.asarray(truth)) / std


@pytest.fixture(scope="module")
def twolink(tmp_path_factory):
    return _module(TWOLINK, tmp_path_factory.mktemp("twolink"))


@pytest.fixture(scope="module")
def puma(tmp_path_factory):
    return _module(PUMA, tmp_path_factory.mktemp("puma"))


def _spec_base_values(record) -> np.ndarray:
    return np.array([r["spec_value"] for r in record["base_parameters"]["parameters"]])


# --- recovery within the reported standard deviations ----------------------------------------


def test_twolink_with_logged_ddq_recovers_the_base_parameters(tmp_path, capsys, twolink):
    t, q, dq, ddq = _motion(2, 10.0, 500.0, seed=1)
    rng = np.random.default_rng(11)
    noise = 0.05
    tau = _torque(twolink, q, dq, ddq) + noise * rng.standard_normal(q.shape)
    data = _write_csv(tmp_path / "log.csv", t, q, dq, ddq, tau)
    run = _identify(capsys, TWOLINK, data, tmp_path / "out")
    assert run.status == 0, run.stderr
    record = run.record
    names = [r["name"] for r in record["base_parameters"]["parameters"]]
    assert names == ["mx1R", "my1", "Izz1R", "mx2", "my2", "Izz2"]
    # the data come from the spec itself: its base parameters are the truth
    truth = _spec_base_values(record)
    assert truth == pytest.approx([2.5, 0.0, 2.37, 0.6 * 2 * np.sqrt(3) / 2, -0.6, 0.97])
    z = _z(record, truth)
    assert np.all(np.abs(z) < 3), z
    for row, value in zip(record["base_parameters"]["parameters"], truth, strict=True):
        if abs(value) > 0.1:  # well excited, far from 0: well identified
            assert row["relative_std"] < 0.01, row
    assert record["base_parameters"]["parameters"][2]["expression"] == "Izz1 + m2"
    regression = record["regression"]
    assert np.isfinite(regression["condition_number"]) and regression["condition_number"] >= 1
    assert regression["equations"] == 2 * len(t)
    assert regression["sigma"] == pytest.approx(noise, rel=0.05)
    for residual in record["residuals"]:
        assert residual["rms"] == pytest.approx(noise, rel=0.05)
    assert record["acceleration"]["source"] == "logged"
    assert sorted(p.name for p in run.folder.iterdir()) == [
        "identify.json", "identify.md", "manifest.json"
    ]  # fmt: skip
    manifest = json.loads((run.folder / "manifest.json").read_text())
    assert manifest["command"] == "identify" and manifest["data"]["file"] == "log.csv"
    assert sorted(manifest["files"]) == ["identify.json", "identify.md"]
    markdown = (run.folder / "identify.md").read_text()
    assert "| 3 | `Izz1R` | `Izz1 + m2` | 2.37 |" in markdown
    assert "Condition number of the column-scaled regressor" in markdown


def test_twolink_without_ddq_differentiates_dq(tmp_path, capsys, twolink):
    t, q, dq, ddq = _motion(2, 20.0, 500.0, seed=2)
    rng = np.random.default_rng(12)
    tau = _torque(twolink, q, dq, ddq) + 0.05 * rng.standard_normal(q.shape)
    data = _write_csv(tmp_path / "log.csv", t, q, dq, None, tau)
    run = _identify(capsys, TWOLINK, data, tmp_path / "out")
    assert run.status == 0, run.stderr
    acceleration = run.record["acceleration"]
    assert acceleration["source"] == "savitzky-golay"
    assert acceleration["window_samples"] == 21  # the odd count nearest 40 ms at 2 ms
    assert acceleration["polyorder"] == 3 and acceleration["decimation"] == 11
    assert acceleration["filtered"] == ["q", "dq", "tau"]
    assert run.record["regression"]["samples"] == len(range(10, len(t) - 10, 11))
    z = _z(run.record, _spec_base_values(run.record))
    assert np.all(np.abs(z) < 3), z
    relative = [r["relative_std"] for r in run.record["base_parameters"]["parameters"]]
    assert max(relative[k] for k in (0, 2, 3, 4, 5)) < 0.01
    markdown = (run.folder / "identify.md").read_text()
    assert "Savitzky-Golay" in markdown and "parallel" in markdown


def test_window_option_sets_the_filter(tmp_path, capsys, twolink):
    t, q, dq, ddq = _motion(2, 10.0, 1000.0, seed=3)
    data = _write_csv(tmp_path / "log.csv", t, q, dq, None, _torque(twolink, q, dq, ddq))
    run = _identify(capsys, TWOLINK, data, tmp_path / "out", "--window", "0.02")
    assert run.status == 0, run.stderr
    assert run.record["acceleration"]["window_samples"] == 21
    # noise-free: the filtered derivative's error alone; tiny for this smooth motion
    rows = run.record["base_parameters"]["parameters"]
    truth = _spec_base_values(run.record)
    estimate = np.array([r["estimate"] for r in rows])
    assert np.abs(estimate - truth).max() < 1e-5 * np.abs(truth).max()
    run = _identify(capsys, TWOLINK, data, tmp_path / "out", "--window", "nan")
    assert run.status == 2 and "--window" in run.stderr


def test_puma560_recovers_its_36_base_parameters(tmp_path, capsys, puma):
    t, q, dq, ddq = _motion(6, 10.0, 400.0, seed=4, amplitude=[1, 0.8, 0.8, 2, 2, 2])
    rng = np.random.default_rng(14)
    noise = 0.002  # N m: the wrist's torques are a few hundredths of a N m
    tau = _torque(puma, q, dq, ddq) + noise * rng.standard_normal(q.shape)
    data = _write_csv(tmp_path / "log.csv", t, q, dq, ddq, tau)
    run = _identify(capsys, PUMA, data, tmp_path / "out")
    assert run.status == 0, run.stderr
    record = run.record
    assert record["base_parameters"]["count"] == 36
    truth = _spec_base_values(record)
    z = _z(record, truth)
    assert np.all(np.abs(z) < 3), z
    # the standard deviations are the estimates' spread, neither too small nor absurdly large
    assert 0.5 < np.sqrt(np.mean(z**2)) < 1.6, z
    rows = record["base_parameters"]["parameters"]
    big = [r for r, value in zip(rows, truth, strict=True) if abs(value) > 0.01]
    assert len(big) == 13
    assert all(r["relative_std"] < 0.01 for r in big), [(r["name"], r["relative_std"]) for r in big]
    small = [r["std"] for r, value in zip(rows, truth, strict=True) if abs(value) <= 0.01]
    assert max(small) < 1e-3  # even the wrist's tiny inertias: std below 1e-3 kg m^2
    assert np.isfinite(record["regression"]["condition_number"])
    assert record["regression"]["condition_number"] < 1e4


def test_friction_is_identified_on_request(tmp_path, capsys, twolink):
    t, q, dq, ddq = _motion(2, 10.0, 500.0, seed=5)
    friction = ([0.8, 0.5], [0.3, 0.2], [0.01, 0.01])  # the spec's default Coulomb width
    rng = np.random.default_rng(15)
    tau = _torque(twolink, q, dq, ddq, friction) + 0.02 * rng.standard_normal(q.shape)
    data = _write_csv(tmp_path / "log.csv", t, q, dq, ddq, tau)
    run = _identify(capsys, TWOLINK, data, tmp_path / "out", "--friction")
    assert run.status == 0, run.stderr
    rows = {r["name"]: r for r in run.record["base_parameters"]["parameters"]}
    for name, value in (("fv1", 0.8), ("fv2", 0.5), ("fc1", 0.3), ("fc2", 0.2)):
        assert abs(rows[name]["estimate"] - value) < 3 * rows[name]["std"], rows[name]
        assert rows[name]["spec_value"] == 0.0
    # without --friction the model misses it: the spec's values are far off and the report says so
    run = _identify(capsys, TWOLINK, data, tmp_path / "out2")
    assert run.status == 0, run.stderr
    assert run.record["regression"]["sigma"] > 0.1
    assert "more than 3 standard" in (run.folder / "identify.md").read_text()


# --- the standard deviations are the estimates' spread (Monte Carlo) -------------------------


@pytest.mark.parametrize("with_ddq", [True, False], ids=["logged-ddq", "savitzky-golay"])
def test_standard_deviations_match_the_spread_over_noise_draws(tmp_path, twolink, with_ddq):
    from pdcodegen.identify import identify
    from pdcodegen.identify.estimate import least_squares
    from pdcodegen.identify.filtering import states
    from pdcodegen.model.chain import build_chain
    from pdcodegen.model.regressor import regressor_function

    t, q, dq, ddq = _motion(2, 5.0, 250.0, seed=6)
    clean = _torque(twolink, q, dq, ddq)
    data = _write_csv(tmp_path / "log.csv", t, q, dq, ddq if with_ddq else None, clean)
    spec = load_spec(TWOLINK)
    first = identify(spec, data)
    function = regressor_function(build_chain(spec))
    rng = np.random.default_rng(16)
    estimates, stds = [], []
    for _ in range(250):
        noisy = dataclasses.replace(first.log, tau=clean + 0.1 * rng.standard_normal(q.shape))
        result = least_squares(function, first.base, states(noisy), str(data))
        estimates.append(result.values)
        stds.append(result.std)
    spread = np.std(estimates, axis=0, ddof=1)
    reported = np.mean(stds, axis=0)
    assert np.all(spread / reported > 0.8) and np.all(spread / reported < 1.2), spread / reported
    bias = np.abs(np.mean(estimates, axis=0) - first.base_spec)
    assert np.all(bias < 4 * spread / np.sqrt(len(estimates)) + 1e-9 * np.abs(first.base_spec))


# --- bad logs: exit 2, one line naming the problem, nothing written --------------------------


def _log_text(n: int = 2, rows: int = 400, ddq: bool = True, rate: float = 100.0) -> list[str]:
    t, q, dq, acc = _motion(n, rows / rate, rate, seed=7)
    tau = np.ones_like(q) + q  # never used: every case fails before the estimate
    names = ["t"] + [f"{p}{i + 1}" for p in ("q", "dq", *(("ddq",) if ddq else ()), "tau")
                     for i in range(n)]  # fmt: skip
    blocks = [t[:, None], q, dq, *((acc,) if ddq else ()), tau]
    table = np.hstack(blocks)
    return [",".join(names)] + [",".join(f"{x:.9g}" for x in row) for row in table]


def _replace_field(lines: list[str], line_no: int, column: str, text: str) -> list[str]:
    header = lines[0].split(",")
    fields = lines[line_no - 1].split(",")
    fields[header.index(column)] = text
    return [*lines[: line_no - 1], ",".join(fields), *lines[line_no:]]


def _drop_column(lines: list[str], column: str) -> list[str]:
    k = lines[0].split(",").index(column)
    return [",".join(f for j, f in enumerate(line.split(",")) if j != k) for line in lines]


def _non_uniform(lines: list[str]) -> list[str]:
    header, *rows = lines
    out = [header]
    for k, row in enumerate(rows):
        fields = row.split(",")
        if k >= 100:  # from the 100th sample on, the step is 1.5 times longer
            fields[0] = repr(0.99 + (k - 99) * 0.015)
        out.append(",".join(fields))
    return out


def _shuffle_t(lines: list[str]) -> list[str]:
    out = list(lines)
    a, b = out[10].split(","), out[11].split(",")
    a[0], b[0] = b[0], a[0]
    out[10], out[11] = ",".join(a), ",".join(b)
    return out


BAD_LOGS = {
    "missing-column": (lambda: _drop_column(_log_text(), "tau2"), "missing column tau2"),
    "nan": (
        lambda: _replace_field(_log_text(), 5, "q1", "nan"),
        "line 5, column q1: expected a finite decimal number, got 'nan'",
    ),
    "inf": (lambda: _replace_field(_log_text(), 7, "dq2", "1e999"), "line 7, column dq2"),
    "empty-field": (
        lambda: _replace_field(_log_text(), 9, "tau1", ""),
        "line 9, column tau1: expected a finite decimal number, got an empty field",
    ),
    "text": (lambda: _replace_field(_log_text(), 3, "t", "0x10"), "line 3, column t"),
    "underscore": (lambda: _replace_field(_log_text(), 3, "q2", "1_000"), "line 3, column q2"),
    "t-not-increasing": (
        lambda: _shuffle_t(_log_text()),
        "line 12, column t: expected t to increase strictly",
    ),
    "t-repeated": (
        lambda: _replace_field(_log_text(), 4, "t", _log_text()[2].split(",")[0]),
        "line 4, column t: expected t to increase strictly",
    ),
    "too-few-rows": (
        lambda: _log_text(rows=15),
        "15 samples; the 6 base parameters of twolink need at least 22",
    ),
    "too-few-rows-no-ddq": (lambda: _log_text(rows=60, ddq=False), "60 samples"),
    "non-uniform-without-ddq": (
        lambda: _non_uniform(_log_text(ddq=False)),
        "column t: the sampling is not uniform",
    ),
    "unknown-column": (
        lambda: [_log_text()[0].replace("tau1", "torque1"), *_log_text()[1:]],
        "line 1, column 8: unknown column 'torque1'",
    ),
    "duplicate-column": (
        lambda: [_log_text()[0].replace("dq2", "dq1"), *_log_text()[1:]],
        "column dq1 appears twice",
    ),
    "partial-ddq": (lambda: _drop_column(_log_text(), "ddq2"), "missing column ddq2"),
    "short-row": (
        lambda: [*_log_text()[:20], _log_text()[20].rsplit(",", 1)[0], *_log_text()[21:]],
        "line 21: 8 fields; the header names 9 columns",
    ),
    "blank-line": (lambda: [*_log_text()[:30], "", *_log_text()[30:]], "line 31: an empty line"),
    "header-only": (lambda: _log_text()[:1], "no samples after the header"),
    "empty-file": (lambda: [], "expected a header row"),
}


@pytest.mark.parametrize("case", sorted(BAD_LOGS))
def test_a_bad_log_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, case):
    make, expected = BAD_LOGS[case]
    lines = make()
    data = tmp_path / "bad.csv"
    data.write_text("\n".join(lines) + ("\n" if lines else ""))
    spec_out = tmp_path / "identified.yaml"
    out = tmp_path / "out"
    run = _identify(capsys, TWOLINK, data, out, "--write-spec", str(spec_out))
    assert run.status == 2, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert run.stderr.startswith(f"pdcodegen: error: {data}: ")
    assert expected in run.stderr, run.stderr
    assert not out.exists() and not spec_out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv"]


def test_a_log_too_large_or_not_utf8_is_refused(tmp_path, capsys, monkeypatch):
    from pdcodegen.identify import data as data_module

    path = tmp_path / "log.csv"
    path.write_text("\n".join(_log_text()) + "\n")
    monkeypatch.setattr(data_module, "MAX_DATA_BYTES", 1000)
    run = _identify(capsys, TWOLINK, path, tmp_path / "out")
    assert run.status == 2 and "larger than 1,000 bytes" in run.stderr
    monkeypatch.undo()
    path.write_bytes(b"t,q1\n\xff\n")
    run = _identify(capsys, TWOLINK, path, tmp_path / "out")
    assert run.status == 2 and "expected UTF-8 text, found the byte 0xff" in run.stderr
    run = _identify(capsys, TWOLINK, tmp_path / "absent.csv", tmp_path / "out")
    assert run.status == 2 and "cannot read the data file" in run.stderr
    assert not (tmp_path / "out").exists()


def test_a_motion_that_excites_nothing_is_bad_input(tmp_path, capsys, monkeypatch):
    lines = _log_text()
    header = lines[0].split(",")
    still = [lines[0]]
    for line in lines[1:]:  # the arm holds still: no inertia is excited
        fields = line.split(",")
        for name in header[1:7]:
            fields[header.index(name)] = "0.25" if name.startswith("q") else "0"
        still.append(",".join(fields))
    data = tmp_path / "still.csv"
    data.write_text("\n".join(still) + "\n")
    run = _identify(capsys, TWOLINK, data, tmp_path / "out")
    assert run.status == 2, run.stderr
    assert "does not excite the base parameter Izz1R at all" in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1
    # a motion that excites every parameter, but too weakly for the (here lowered) bound
    from pdcodegen.identify import estimate

    monkeypatch.setattr(estimate, "MAX_CONDITION", 2.0)
    data.write_text("\n".join(lines) + "\n")
    run = _identify(capsys, TWOLINK, data, tmp_path / "out")
    assert run.status == 2, run.stderr
    assert (
        "does not excite every base parameter: the scaled regressor's condition number is"
        in run.stderr
        and "least excited: " in run.stderr
    )
    assert not (tmp_path / "out").exists()


# --- --write-spec ------------------------------------------------------------------------------


def _changed_spec(tmp_path: Path, source: Path, replacements, name: str) -> Path:
    text = source.read_text()
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new)
    text = text.replace(f"name: {load_spec(source).name}", f"name: {name}", 1)
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return path


def _same_dynamics(a, b, n: int, seed: int = 8) -> float:
    """The largest relative difference of M, C, G of two generated modules at random states."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (200, n))
    dq = rng.uniform(-2, 2, (200, n))
    worst = 0.0
    for x, y in (
        (a.mass_matrix(q), b.mass_matrix(q)),
        (a.coriolis_matrix(q, dq), b.coriolis_matrix(q, dq)),
        (a.gravity(q), b.gravity(q)),
    ):
        worst = max(worst, float(np.abs(x - y).max() / np.abs(x).max()))
    return worst


ARM3 = """\
name: arm3
description: a 3-joint modified-DH arm with a prismatic joint and armature (identify tests)
kinematics: mdh
gravity: [0, 0, -9.81]
links:
  - {name: base, joint: revolute, a: 0, alpha: 0, d: 0.2, mass: 3,
     com: [0.05, 0, 0.1], inertia: {xx: 0.03, yy: 0.04, zz: 0.02, xy: 0.001}}
  - {name: upper, joint: revolute, a: 0.1, alpha: -90 deg, d: 0, mass: 2,
     com: [0.2, 0.01, 0], inertia: {xx: 0.01, yy: 0.05, zz: 0.05}}
  - {name: slide, joint: prismatic, a: 0.4, alpha: 90 deg, d: 0, mass: 1,
     com: [0, 0, -0.1], inertia: {xx: 0.008, yy: 0.008, zz: 0.001}, armature: 0.2}
"""


@pytest.mark.parametrize(
    "source, replacements, n",
    [
        (TWOLINK, [("  me: 2 ", "  me: 2.6 "), ("  Ie: 0.25 ", "  Ie: 0.3 ")], 2),
        (
            PUMA,
            [
                ("mass: 0.09,", "mass: 0.12,"),
                ("com: [0, 0, 0.032]", "com: [0, 0.004, 0.04]"),
                ("mass: 4.8,", "mass: 5.0,"),
            ],
            6,
        ),
        (
            ARM3,
            [
                ("mass: 1,", "mass: 1.3,"),
                ("armature: 0.2", "armature: 0.25"),
                ("com: [0.2, 0.01, 0]", "com: [0.22, 0.01, 0.01]"),
            ],
            3,
        ),
    ],
    ids=["twolink-planar", "puma560-dh", "arm3-mdh-prismatic-armature"],
)
def test_write_spec_round_trip_reproduces_the_dynamics(
    tmp_path, capsys, request, source, replacements, n
):
    # the robot that made the data differs from the spec (a heavier payload); identify with the
    # spec, write the identified spec, and its dynamics must be the robot's
    if isinstance(source, str):
        (tmp_path / "arm3.yaml").write_text(source)
        source = tmp_path / "arm3.yaml"
    robot = _changed_spec(tmp_path, source, replacements, "robot")
    truth = _module(robot, tmp_path / "truth")
    t, q, dq, ddq = _motion(n, 6.0, 200.0, seed=9, amplitude=[0.8] * (n - 1) + [0.3])
    tau = _torque(truth, q, dq, ddq)
    if n == 3:  # the generated M has the armature in it; check it is the changed one
        assert truth.mass_matrix(np.zeros(3))[2, 2] == pytest.approx(1.3 + 0.25)
    data = _write_csv(tmp_path / "log.csv", t, q, dq, ddq, tau)
    written = tmp_path / "identified.yaml"
    run = _identify(capsys, source, data, tmp_path / "out", "--write-spec", str(written))
    assert run.status == 0, run.stderr
    text = written.read_text()
    assert text.startswith("# Written by pdcodegen identify from ")
    assert run.record["written_spec"]["file"] == "identified.yaml"
    assert run.record["written_spec"]["changed"]
    identified = _module(written, tmp_path / "identified")
    assert _same_dynamics(truth, identified, n) < 1e-6
    fixture = {TWOLINK: "twolink", PUMA: "puma"}.get(source)
    original = request.getfixturevalue(fixture) if fixture else _module(source, tmp_path / "spec")
    assert _same_dynamics(truth, original, n) > 1e-3  # the robot did differ from the spec
    # and a second run never replaces the file
    before = written.read_bytes()
    run = _identify(capsys, source, data, tmp_path / "out", "--write-spec", str(written))
    assert run.status == 2 and "exists; --write-spec never replaces a file" in run.stderr
    assert written.read_bytes() == before


def test_write_spec_keeps_unchanged_fields_as_written(tmp_path, capsys, twolink):
    t, q, dq, ddq = _motion(2, 6.0, 200.0, seed=10)
    data = _write_csv(tmp_path / "log.csv", t, q, dq, ddq, _torque(twolink, q, dq, ddq))
    written = tmp_path / "same.yaml"
    run = _identify(capsys, TWOLINK, data, tmp_path / "out", "--write-spec", str(written))
    assert run.status == 0, run.stderr
    text = written.read_text()
    assert "mass: me" in text and "angle: -delta_e" in text and "inertia: I1" in text
    assert run.record["written_spec"]["changed"] == []
    assert load_spec(written).links[1].mass == load_spec(TWOLINK).links[1].mass


def test_write_spec_refusals(tmp_path, capsys, twolink):
    t, q, dq, ddq = _motion(2, 6.0, 200.0, seed=10)
    data = _write_csv(tmp_path / "log.csv", t, q, dq, ddq, _torque(twolink, q, dq, ddq))
    out = tmp_path / "out"
    cases = [
        (tmp_path / "x.txt", "needs a .yaml"),
        (tmp_path / "missing" / "x.yaml", "does not exist"),
        (out / "twolink" / "identify" / "x.yaml", "inside the result folder"),
        (data, "needs a .yaml"),
    ]
    (tmp_path / "taken.yaml").write_text("mine")
    cases.append((tmp_path / "taken.yaml", "exists; --write-spec never replaces a file"))
    for target, expected in cases:
        run = _identify(capsys, TWOLINK, data, out, "--write-spec", str(target))
        assert run.status == 2 and expected in run.stderr, (target, run.stderr)
        assert len(run.stderr.strip().splitlines()) == 1
        assert not out.exists()
    assert (tmp_path / "taken.yaml").read_text() == "mine"


def test_a_spec_with_runtime_parameters_is_identified_at_their_defaults(tmp_path, capsys, twolink):
    t, q, dq, ddq = _motion(2, 6.0, 200.0, seed=10)
    data = _write_csv(tmp_path / "log.csv", t, q, dq, ddq, _torque(twolink, q, dq, ddq))
    payload = ROOT / "tests" / "specs" / "twolink_payload.yaml"
    run = _identify(capsys, payload, data, tmp_path / "out")
    assert run.status == 0, run.stderr
    truth = [2.5, 0.0, 2.37, 0.6 * np.sqrt(3), -0.6, 0.97]
    assert _spec_base_values(run.record) == pytest.approx(truth)
    estimate = [r["estimate"] for r in run.record["base_parameters"]["parameters"]]
    assert estimate == pytest.approx(truth, abs=1e-9)
    # --write-spec is refused before any work: the identified values would replace them
    run = _identify(capsys, payload, tmp_path / "absent.csv", tmp_path / "out2",
                    "--write-spec", str(tmp_path / "x.yaml"))  # fmt: skip
    assert run.status == 2 and "run-time parameters (me, lce, Ie)" in run.stderr
    assert not (tmp_path / "x.yaml").exists() and not (tmp_path / "out2").exists()


def test_write_spec_refuses_a_urdf_robot_whose_urdf_it_could_not_name(tmp_path, capsys):
    # the written spec names its URDF relative to itself, inside its folder: a target beside
    # or below another folder is refused before any work (the data file does not even exist)
    (tmp_path / "elsewhere").mkdir()
    target = tmp_path / "elsewhere" / "x.yaml"
    run = _identify(capsys, ROOT / "derive" / "ur5e.yaml", tmp_path / "absent.csv",
                    tmp_path / "out", "--write-spec", str(target))  # fmt: skip
    assert run.status == 2, run.stderr
    assert "must be in the spec's folder or below it" in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["elsewhere"]
    assert not any((tmp_path / "elsewhere").iterdir())


def test_write_spec_refuses_a_non_physical_result(tmp_path, capsys, twolink):
    # torques that no physical robot near the spec gives: the closest standard parameters to
    # the spec's are then non-physical, and nothing is written
    t, q, dq, ddq = _motion(2, 6.0, 200.0, seed=10)
    tau = _torque(twolink, q, dq, ddq)
    # subtract a large inertia about joint 2: I_zz of the base parameter Izz2 turns negative
    tau = tau - 2.0 * np.stack([ddq[:, 0] + ddq[:, 1], ddq[:, 0] + ddq[:, 1]], axis=1)
    data = _write_csv(tmp_path / "log.csv", t, q, dq, ddq, tau)
    written = tmp_path / "identified.yaml"
    run = _identify(capsys, TWOLINK, data, tmp_path / "out", "--write-spec", str(written))
    assert run.status == 2, run.stderr
    assert "non-physical" in run.stderr and "links[1]" in run.stderr
    assert not written.exists() and not (tmp_path / "out").exists()


# --- the result folder and the report ---------------------------------------------------------


def test_text_from_file_names_reaches_the_report_escaped(tmp_path, capsys, twolink):
    t, q, dq, ddq = _motion(2, 4.0, 200.0, seed=10)
    data = _write_csv(tmp_path / "log_`*[x]|<b>.csv", t, q, dq, ddq, _torque(twolink, q, dq, ddq))
    run = _identify(capsys, TWOLINK, data, tmp_path / "out")
    assert run.status == 0, run.stderr
    markdown = (run.folder / "identify.md").read_text()
    assert r"log\_\`\*\[x\]\|&lt;b&gt;.csv" in markdown
    assert "<b>" not in markdown and "`*[x]" not in markdown
    assert run.record["data"]["file"] == "log_`*[x]|<b>.csv"  # JSON: the name as it is


def test_an_existing_result_folder_is_replaced_only_when_pdcodegen_wrote_it(
    tmp_path, capsys, twolink
):
    t, q, dq, ddq = _motion(2, 4.0, 200.0, seed=10)
    data = _write_csv(tmp_path / "log.csv", t, q, dq, ddq, _torque(twolink, q, dq, ddq))
    out = tmp_path / "out"
    assert _identify(capsys, TWOLINK, data, out).status == 0
    assert _identify(capsys, TWOLINK, data, out).status == 0  # its own folder: replaced
    (out / "twolink" / "identify" / "notes.txt").write_text("mine")
    run = _identify(capsys, TWOLINK, data, out, "--write-spec", str(tmp_path / "x.yaml"))
    assert run.status == 2 and "notes.txt, which pdcodegen did not write" in run.stderr
    assert (out / "twolink" / "identify" / "notes.txt").read_text() == "mine"
    assert not (tmp_path / "x.yaml").exists()


# --- hostile values: bounds on magnitudes, the time step and the rows (issue 23) --------------


def _scaled(lines: list[str], prefix: str, factor: float) -> list[str]:
    header = lines[0].split(",")
    columns = [k for k, n in enumerate(header) if n.rstrip("0123456789") == prefix]
    out = [lines[0]]
    for line in lines[1:]:
        fields = line.split(",")
        for k in columns:
            try:  # a field an earlier mutation made hostile, or a short row: left as it is
                fields[k] = repr(float(fields[k]) * factor)
            except (ValueError, IndexError):
                pass
        out.append(",".join(fields))
    return out


def _times(lines: list[str], step: float) -> list[str]:
    out = [lines[0]]
    for k, line in enumerate(lines[1:]):
        fields = line.split(",")
        fields[0] = repr(k * step)
        out.append(",".join(fields))
    return out


HOSTILE_VALUES = {
    "tau-1e308": (lambda: _replace_field(_log_text(), 5, "tau1", "1e308"),
                  "line 5, column tau1: expected a magnitude of at most 1e+10, got 1e+308"),
    "tau-1e300": (lambda: _replace_field(_log_text(), 9, "tau2", "-1e300"),
                  "line 9, column tau2: expected a magnitude of at most 1e+10, got -1e+300"),
    "dq-times-1e200": (lambda: _scaled(_log_text(), "dq", 1e200), "line 2, column dq1: expected "
                       "a magnitude of at most 1e+10"),
    "t-beyond-1e10-s": (lambda: _replace_field(_log_text(), 400, "t", "2e10"),
                        "line 400, column t: expected a magnitude of at most 1e+10"),
    "denormal-step-without-ddq": (
        lambda: _times(_log_text(ddq=False), 5e-324),
        "line 3, column t: a time step of 4.94e-324 s from line 2; expected steps of at least "
        "1e-09 s",
    ),
    "denormal-step-with-ddq": (lambda: _times(_log_text(), 5e-324), "line 3, column t: a time "
                               "step of 4.94e-324 s"),
    "repeated-time-message-has-plain-numbers": (
        lambda: _replace_field(_log_text(), 4, "t", _log_text()[2].split(",")[0]),
        "line 4, column t: expected t to increase strictly, got 0.01 after 0.01 on line 3",
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(HOSTILE_VALUES))
def test_finite_but_hostile_values_exit_2_naming_line_and_column(tmp_path, capsys, case):
    make, expected = HOSTILE_VALUES[case]
    data = tmp_path / "hostile.csv"
    data.write_text("\n".join(make()) + "\n")
    run = _identify(capsys, TWOLINK, data, tmp_path / "out", "--write-spec",
                    str(tmp_path / "x.yaml"))  # fmt: skip
    assert run.status == 2, run.stderr
    assert run.stderr.startswith(f"pdcodegen: error: {data}: ")
    assert expected in run.stderr, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hostile.csv"]


def test_a_window_of_too_many_samples_is_refused(tmp_path, capsys):
    # 10 s at 1 kHz would be 10,001 samples: a direct convolution of minutes
    lines = _times(_log_text(ddq=False, rows=2000), 0.001)
    data = tmp_path / "log.csv"
    data.write_text("\n".join(lines) + "\n")
    run = _identify(capsys, TWOLINK, data, tmp_path / "out", "--window", "10")
    assert run.status == 2, run.stderr
    assert "--window 10 s is 1e+04 samples" in run.stderr and "at most 1001" in run.stderr
    assert not (tmp_path / "out").exists()


def test_more_rows_than_the_limit_are_refused_before_parsing(tmp_path, capsys):
    from pdcodegen.identify.data import MAX_SAMPLES

    header = _log_text(rows=3)[0]
    data = tmp_path / "long.csv"  # 18 bytes a row: within the size limit, over the rows
    data.write_text("\n".join([header, *(["0,0,0,0,0,0,0,0,0"] * (MAX_SAMPLES + 1))]) + "\n")
    run = _identify(capsys, TWOLINK, data, tmp_path / "out")
    assert run.status == 2, run.stderr
    assert f"line {MAX_SAMPLES + 2}: more than {MAX_SAMPLES:,} samples" in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1


def test_least_squares_is_exact_under_scaling_and_never_warns(tmp_path, capsys, twolink):
    # torques in other units: the estimate scales with them (power-of-two column scaling is
    # exact, so the estimates agree to round-off), and no numpy warning is ever printed
    import warnings

    t, q, dq, ddq = _motion(2, 6.0, 200.0, seed=3)
    tau = _torque(twolink, q, dq, ddq) + 0.01 * np.random.default_rng(3).standard_normal(q.shape)
    estimates = {}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a numpy RuntimeWarning would be an internal error
        for factor in (1.0, 2.0**20, 1e-250):
            data = _write_csv(tmp_path / f"log{factor}.csv", t, q, dq, ddq, tau * factor)
            run = _identify(capsys, TWOLINK, data, tmp_path / f"out{factor}")
            assert run.status == 0, run.stderr
            rows = run.record["base_parameters"]["parameters"]
            estimates[factor] = np.array([r["estimate"] for r in rows]) / factor
    assert np.abs(estimates[2.0**20] - estimates[1.0]).max() <= 1e-12 * np.abs(estimates[1.0]).max()
    assert np.abs(estimates[1e-250] - estimates[1.0]).max() <= 1e-9 * np.abs(estimates[1.0]).max()


def test_an_overflow_in_the_least_squares_is_bad_input_not_a_crash(tmp_path, capsys, twolink,
                                                                   monkeypatch):  # fmt: skip
    # beyond the data bound (lifted here), the arithmetic itself overflows: exit 2, one line,
    # no warning text
    import warnings

    from pdcodegen.identify import data as data_module

    monkeypatch.setattr(data_module, "MAX_MAGNITUDE", 1e308)
    t, q, dq, ddq = _motion(2, 6.0, 200.0, seed=3)
    tau = _torque(twolink, q, dq, ddq) * 1e300
    data = _write_csv(tmp_path / "log.csv", t, q, dq, ddq, tau)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        run = _identify(capsys, TWOLINK, data, tmp_path / "out")
    assert run.status == 2, run.stderr
    assert "too large for the least squares in double precision" in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


_HOSTILE_TOKENS = (
    "1e308", "-1e300", "1e200", "1e11", "5e-324", "-4.9e-324", "1e-310", "2.2e-308", "0", "-0",
    "nan", "NaN", "-nan", "inf", "-inf", "Infinity", "1e999", "", " ", "\u0661\u0662",
    "\uff11", "\u0663.\u0665", "0x1p3", "1_0", "+", "-", ".", "e5", "1e", "1.2.3", "\u00a0",
    "9" * 70, "1" + "0" * 400, "1,5", "\"1\"", "#", "\x00",
)  # fmt: skip


def _hostile(rng: np.random.Generator, lines: list[str]) -> list[str]:
    """One to three random mutations of a valid log (values, times, rows, header, shape)."""
    lines = list(lines)
    for _ in range(int(rng.integers(1, 4))):
        kind = int(rng.integers(0, 11))
        header = lines[0].split(",") if lines else []
        rows = len(lines) - 1
        if kind <= 2 and rows > 0:  # a hostile token in a random field
            k = int(rng.integers(1, rows + 1))
            fields = lines[k].split(",")
            fields[int(rng.integers(0, len(fields)))] = str(rng.choice(_HOSTILE_TOKENS))
            lines[k] = ",".join(fields)
        elif kind == 3 and header:  # a whole column scaled by a huge or tiny power of ten
            prefix = str(rng.choice(["t", "q", "dq", "ddq", "tau"]))
            lines = _scaled(lines, prefix, float(f"1e{int(rng.integers(-320, 309))}"))
        elif kind == 4 and rows > 2:  # a time repeated or going back
            k = int(rng.integers(2, rows + 1))
            fields = lines[k].split(",")
            fields[0] = lines[k - int(rng.integers(1, 2 + (k > 2)))].split(",")[0]
            lines[k] = ",".join(fields)
        elif kind == 5 and rows > 0:  # a row one field short or long
            k = int(rng.integers(1, rows + 1))
            lines[k] = lines[k].rsplit(",", 1)[0] if rng.random() < 0.5 else lines[k] + ",1"
        elif kind == 6 and header:  # a header name dropped, doubled or unknown
            j = int(rng.integers(0, len(header)))
            header[j] = str(rng.choice(["", header[j - 1], "torque", header[j].upper()]))
            lines[0] = ",".join(header)
        elif kind == 7:  # empty or header only
            lines = [] if rng.random() < 0.5 else lines[:1]
        elif kind == 8 and rows > 0:  # the file cut short in a row
            k = int(rng.integers(1, rows + 1))
            lines = [*lines[:k], lines[k][: int(rng.integers(0, len(lines[k]) + 1))]]
        elif kind == 9 and header:  # the time step made denormal, tiny or huge
            lines = _times(lines, float(rng.choice([5e-324, 1e-300, 1e-10, 1e-9, 1e9])))
        elif kind == 10 and rows > 0:  # blank or whitespace lines
            lines.insert(int(rng.integers(1, rows + 1)), str(rng.choice(["", " ", "\t", ","])))
    return lines


@pytest.mark.parametrize("with_ddq", [True, False], ids=["ddq", "no-ddq"])
def test_random_hostile_logs_never_crash(tmp_path, capsys, twolink, with_ddq):
    """Seeded random hostile CSVs: exit 0 or 2, never 3; one line on stderr; nothing written
    for 2; no warning printed."""
    import warnings

    t, q, dq, ddq = _motion(2, 2.0, 200.0, seed=4)
    tau = _torque(twolink, q, dq, ddq) + 0.01 * np.random.default_rng(4).standard_normal(q.shape)
    path = _write_csv(tmp_path / "base.csv", t, q, dq, ddq if with_ddq else None, tau)
    base = path.read_text().splitlines()
    rng = np.random.default_rng(2311 + with_ddq)
    statuses = []
    for case in range(14):
        folder = tmp_path / f"case{case}"
        folder.mkdir()
        lines = _hostile(rng, base)
        data = folder / "log.csv"
        data.write_text("\n".join(lines) + ("\n" if lines else ""), encoding="utf-8")
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            run = _identify(capsys, TWOLINK, data, folder / "out", "--write-spec",
                            str(folder / "x.yaml"))  # fmt: skip
        assert run.status in (0, 2), (case, run.stderr, lines[:3])
        statuses.append(run.status)
        if run.status == 2:
            assert len(run.stderr.strip().splitlines()) == 1, (case, run.stderr)
            # the data's fault, or the closest physical robot's (a column scaled away)
            starts = (f"pdcodegen: error: {data}: ", "pdcodegen: error: --write-spec: ")
            assert run.stderr.startswith(starts), (case, run.stderr)
            assert sorted(p.name for p in folder.iterdir()) == ["log.csv"], case
        else:
            assert run.stderr == "", (case, run.stderr)
    assert 2 in statuses  # the mutations do reach the checks


# --- --write-spec: every path checked before any work (issue 23) ------------------------------


def test_write_spec_names_are_checked_before_any_work(tmp_path, capsys):
    # a data file that does not exist: each refusal must come before the data are read
    absent = tmp_path / "absent.csv"
    (tmp_path / "folder.yaml").mkdir()
    (tmp_path / "afile").write_text("x")
    cases = {
        "n" * 251 + ".yaml": "the --write-spec name has 256 bytes; the file system takes at "
        "most 255",
        "folder.yaml": "folder.yaml: is a folder; --write-spec writes a new file",
        "afile/x.yaml": "is not a folder",
        "missing/x.yaml": "does not exist",
        ".yaml": "needs a .yaml (or .yml) file name",
    }  # fmt: skip
    for name, expected in cases.items():
        run = _identify(capsys, TWOLINK, absent, tmp_path / "out", "--write-spec",
                        str(tmp_path / name))  # fmt: skip
        assert run.status == 2, (name, run.stderr)
        assert expected in run.stderr, (name, run.stderr)
        assert len(run.stderr.strip().splitlines()) == 1 and len(run.stderr) < 300, run.stderr
        assert ".pdcodegen" not in run.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "folder.yaml"]


def test_write_spec_with_a_long_name_writes_it_and_no_temporary_file(tmp_path, capsys, twolink):
    # 240 characters + .yaml fits a file name, but not with a temporary name built from it
    t, q, dq, ddq = _motion(2, 6.0, 200.0, seed=10)
    data = _write_csv(tmp_path / "log.csv", t, q, dq, ddq, _torque(twolink, q, dq, ddq))
    target = tmp_path / ("s" * 240 + ".yaml")
    run = _identify(capsys, TWOLINK, data, tmp_path / "out", "--write-spec", str(target))
    assert run.status == 0, run.stderr
    assert load_spec(target).name == "twolink"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["log.csv", "out", target.name])


def test_a_result_folder_that_fails_takes_the_written_spec_back(tmp_path, capsys, twolink,
                                                                 monkeypatch):  # fmt: skip
    import errno

    from pdcodegen import output

    t, q, dq, ddq = _motion(2, 6.0, 200.0, seed=10)
    data = _write_csv(tmp_path / "log.csv", t, q, dq, ddq, _torque(twolink, q, dq, ddq))

    def full(folder, files):
        raise OSError(errno.ENOSPC, "No space left on device", str(folder / "identify.md"))

    monkeypatch.setattr(output, "_write_tree", full)
    run = _identify(capsys, TWOLINK, data, tmp_path / "out", "--write-spec",
                    str(tmp_path / "x.yaml"))  # fmt: skip
    assert run.status == 2, run.stderr
    assert f"{tmp_path / 'out' / 'twolink' / 'identify' / 'identify.md'}: cannot write the " \
           "output (No space left on device)" in run.stderr  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]


# --- --write-spec for a URDF robot: the overlay spec (issue 21) --------------------------------


def _heavier_urdf(text: str, factor: float) -> str:
    """The URDF with every link's mass but the first times `factor` (a heavier arm)."""
    import re

    count = [0]

    def scale(match):
        count[0] += 1
        return f'<mass value="{float(match.group(1)) * (factor if count[0] > 1 else 1.0)!r}"'

    return re.sub(r'<mass value="([^"]+)"', scale, text)


@pytest.mark.parametrize("given", ["urdf-alone", "yaml-spec-with-urdf"])
def test_write_spec_for_a_urdf_robot_reproduces_the_data(tmp_path, capsys, given):
    from random_urdf import random_urdf, random_urdf_spec_yaml

    from pdcodegen.model import build_model
    from pdcodegen.model.regressor import evaluate, regressor_function, standard_parameters

    text = random_urdf(5, 3)
    robot = tmp_path / "robot"
    robot.mkdir()
    (robot / "arm.urdf").write_text(text)
    (tmp_path / "truth").mkdir()
    (tmp_path / "truth" / "arm.urdf").write_text(_heavier_urdf(text, 1.3))
    truth = _module(tmp_path / "truth" / "arm.urdf", tmp_path / "truth-module")
    t, q, dq, ddq = _motion(3, 6.0, 200.0, seed=9)
    tau = _torque(truth, q, dq, ddq)  # noise-free: the written spec must give these torques
    data = _write_csv(tmp_path / "log.csv", t, q, dq, ddq, tau)
    if given == "urdf-alone":
        source = robot / "arm.urdf"
    else:
        source = robot / "arm.yaml"
        # ROS gravity, as the URDF alone that made the data
        source.write_text(random_urdf_spec_yaml("arm.urdf", "base_link", "tool0", name="arm",
                                                ndof=3, gravity=False))  # fmt: skip
    # the written spec one folder above the URDF: urdf.file becomes robot/arm.urdf
    written = tmp_path / "identified.yaml"
    run = _identify(capsys, source, data, tmp_path / "out", "--write-spec", str(written))
    assert run.status == 0, run.stderr
    spec = load_spec(written)
    assert "urdf: {file: robot/arm.urdf" in written.read_text()
    assert spec.kinematics == "urdf" and spec.inputs[0][0] == "arm.urdf"
    assert run.record["written_spec"]["changed"]
    # re-derived: the written spec's regressor times its standard parameters is the data
    chain = build_model(spec).chain
    y = evaluate(regressor_function(chain), {"q": q, "dq": dq, "dq_r": dq, "ddq_r": ddq})
    predicted = y @ np.asarray(standard_parameters(chain))
    assert np.abs(predicted - tau).max() <= 1e-8 * np.abs(tau).max()
    # and its generated code is the heavier arm's, which the URDF alone is not
    identified = _module(written, tmp_path / "identified-module")
    assert _same_dynamics(truth, identified, 3) < 1e-6
    original = _module(robot / "arm.urdf", tmp_path / "original-module")
    assert _same_dynamics(truth, original, 3) > 1e-3
