"""Input limits and environment faults: each hostile input of issue 11 is answered with exit 2,
one line on stderr naming the file and the field, nothing written, and quickly.

The CLI runs in this process (`spec_mutator.run_cli`, the console script's `main`); for inputs
that must be rejected while loading, `load_only` stands in for the derivation, so an input that
were wrongly accepted fails the test (exit 0) instead of starting a long derivation.
"""

from __future__ import annotations

import copy
import errno
import hashlib
import sys
import time
from pathlib import Path

import pytest
import yaml
from spec_mutator import load_only, run_cli

from pdcodegen.errors import SpecError
from pdcodegen.spec import limits, load_spec, parse_spec

ROOT = Path(__file__).resolve().parents[1]
ONELINK = yaml.safe_load((ROOT / "derive" / "onelink.yaml").read_text())
SECONDS = 5.0  # the bound for every hostile value


def _tree(**changes) -> dict:
    """onelink.yaml with `changes` ({"a/b/0": value}) applied, and a short simulation."""
    tree = copy.deepcopy(ONELINK)
    tree["simulation"]["t_final"] = 0.05
    tree["simulation"]["claims"] = []
    for path, value in changes.items():
        node = tree
        keys = [int(k) if k.isdigit() else k for k in path.split("/")]
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value
    return tree


def _write(folder: Path, content: dict | str | bytes, name: str = "s.yaml") -> Path:
    path = folder / name
    if isinstance(content, dict):
        content = yaml.safe_dump(content, width=10**9, allow_unicode=True)
    path.write_bytes(content if isinstance(content, bytes) else content.encode("utf-8"))
    return path


def _assert_rejected(folder: Path, spec: Path, field: str, expected: str) -> str:
    out = folder / "out"
    with load_only():
        status, err, seconds = run_cli(["derive", str(spec), "-o", str(out), "--quiet"])
    assert status == 2, err
    assert len(err.splitlines()) == 1 and err.endswith("\n"), err
    assert "Traceback" not in err
    assert err.startswith(f"pdcodegen: error: {spec}: {field}"), err
    assert expected in err, err
    assert seconds < SECONDS, f"{seconds:.1f} s"
    assert not out.exists()
    return err


HOSTILE_VALUES = [
    # (id, changes, field named, what the message says)
    ("tower", {"links/0/mass": "9**9**9**9"}, "links[0].mass", "a power of a power"),
    ("2**2**64", {"links/0/mass": "2**2**64"}, "links[0].mass", "exponent"),
    ("big-exponent", {"links/0/mass": "(2**2)**64"}, "links[0].mass", "above 16"),
    ("nested-powers", {"links/0/mass": "(((2**16)**16)**16)"}, "links[0].mass", "beyond 1e30"),
    ("exp-tower", {"links/0/mass": "exp(exp(exp(100)))"}, "links[0].mass", "beyond 1e30"),
    ("float-literal", {"links/0/mass": "1e999999999"}, "links[0].mass", "at most 1e30"),
    ("huge-exponent-literal", {"links/0/mass": "1e" + "9" * 30}, "links[0].mass", "exponent"),
    ("yaml-1e308", {"links/0/mass": 1.0e308}, "links[0].mass", "at most 1e30"),
    ("10**400", {"links/0/mass": "10**400"}, "links[0].mass", "exponent"),
    ("product-beyond", {"links/0/mass": "1e20*1e20"}, "links[0].mass", "beyond 1e30"),
    ("denormal", {"links/0/mass": 5e-324}, "links[0].mass", "at least 1e-30"),
    ("tiny-product", {"links/0/mass": "1e-20*1e-20"}, "links[0].mass", "at least 1e-30"),
    ("tiny-parameter", {"parameters/m": 1e-31}, "parameters.m", "at least 1e-30"),
    ("parameter-power", {"parameters/m": 1e20, "links/0/mass": "m**2"}, "links[0].mass", "1e30"),
    ("int-5000-digits", {"links/0/mass": "9" * 5000}, "links[0].mass", "at most 2000"),
    ("sum-2000-terms", {"links/0/mass": "+".join(["1"] * 2000)}, "links[0].mass", "at most 2000"),
    ("q0-long-string", {"simulation/q0": ["1" * 100_000]}, "simulation.q0[0]", "at most 2000"),
    ("deep-parentheses", {"links/0/mass": "(" * 21 + "1" + ")" * 21}, "links[0].mass", "21"),
    ("deep-calls", {"links/0/mass": "sin(" * 30 + "1" + ")" * 30}, "links[0].mass", "deep"),
    ("unknown-exponent", {"trajectory/q_d": ["t**t"]}, "trajectory.q_d[0]", "exponent"),
    ("division-by-zero", {"links/0/mass": "1/(1-1)"}, "links[0].mass", "divides by zero"),
    ("hex", {"links/0/mass": "0x10"}, "links[0].mass", "decimal number"),
    ("imaginary", {"links/0/mass": "1j"}, "links[0].mass", "decimal number"),
    ("t-final", {"simulation/t_final": 1_000_000}, "simulation.t_final", "steps"),
    ("rate", {"simulation/rate_hz": 10_000_000}, "simulation.rate_hz", "at most"),
    ("name-newline", {"name": "onelink\n"}, "name", "C identifier"),
    ("name-250", {"name": "a" * 250}, "name", "at most 64 characters"),
    (
        "100-links",
        {"links": [dict(ONELINK["links"][0], name=f"l{i}") for i in range(100)]},
        "links",
        f"at most {limits.MAX_LINKS} joints",
    ),
    ("parameters", {"parameters": {f"p{i}": 1 for i in range(201)}}, "parameters", "at most"),
]


@pytest.mark.parametrize(
    "changes, field, expected", [c[1:] for c in HOSTILE_VALUES], ids=[c[0] for c in HOSTILE_VALUES]
)
def test_hostile_value_is_rejected_quickly(tmp_path, changes, field, expected):
    _assert_rejected(tmp_path, _write(tmp_path, _tree(**changes)), field, expected)


def _alias_bomb(field: str) -> str:
    lines = ["a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 9)]
    return "\n".join(lines).replace("a8: &a8", f"{field}: &a8") + "\n"


HOSTILE_YAML = [
    ("deep-nesting", "name: " + "[" * 900 + "]" * 900 + "\n", "line 1", "nested more than 20"),
    ("deep-mapping", "name: " + "{a: " * 900 + "1" + "}" * 900 + "\n", "line 1", "nested"),
    ("alias-bomb-kinematics", _alias_bomb("kinematics"), "line ", "aliases expanded"),
    ("alias-bomb-name", _alias_bomb("name"), "line ", "aliases expanded"),
    (
        "many-aliases",
        "a: &a 1\nb: [" + ", ".join(["*a"] * 101) + "]\n",
        "line 2",
        "more than 100 aliases",
    ),
    ("recursive-alias", "name: &a [*a]\n", "line 1", "recursive alias"),
    ("list-key", "? [a, b]\n: 1\n", "line 1", "a mapping key must be a name, found a list"),
    ("mapping-key", "? {a: 1}\n: 1\n", "line 1", "found a mapping"),
    ("int-4301-digits", "name: " + "9" * 4301 + "\n", "line 1", "an integer of 4301"),
    ("impossible-date", "name: 2001-02-30\n", "line 1, column 7",
     "YAML error: a value cannot be read (day is out of range"),  # fmt: skip
    ("nodes", "name: [" + ", ".join(["1"] * 20_001) + "]\n", "line 1", "more than 20000"),
]


@pytest.mark.parametrize(
    "text, field, expected", [c[1:] for c in HOSTILE_YAML], ids=[c[0] for c in HOSTILE_YAML]
)
def test_hostile_yaml_is_rejected_quickly(tmp_path, text, field, expected):
    _assert_rejected(tmp_path, _write(tmp_path, text), field, expected)


@pytest.mark.parametrize(
    "changes",
    [
        {"links/0/mass": "+".join(["1"] * 500_000)},  # the 500,000-term sum
        {"simulation/q0": ["x" * 10**6]},  # and its 10**6-character q0
        {"description": "# " + "x" * limits.MAX_SPEC_BYTES},
    ],
    ids=["sum-500000-terms", "q0-of-a-million-characters", "long-comment"],
)
def test_file_size_limit(tmp_path, changes):
    spec = _write(tmp_path, _tree(**changes))
    err = _assert_rejected(tmp_path, spec, "a spec is at most", "bytes")
    assert str(limits.MAX_SPEC_BYTES) in err
    with pytest.raises(SpecError, match="at most"):
        parse_spec("#" * (limits.MAX_SPEC_BYTES + 1))


def test_a_device_file_is_refused_before_reading(tmp_path):
    if not Path("/dev/zero").exists():
        pytest.skip("no /dev/zero")
    start = time.perf_counter()
    with pytest.raises(SpecError, match="a character device, not a regular file"):
        load_spec("/dev/zero")
    assert time.perf_counter() - start < SECONDS


def test_invalid_utf8_is_bad_input(tmp_path):
    data = b"name: onelink\ndescription: caf\xe9\n"
    spec = _write(tmp_path, data)
    _assert_rejected(tmp_path, spec, "expected UTF-8 text", f"0xe9 at offset {data.index(0xE9)}")


def test_bounded_reading_keeps_the_text_and_its_hash(tmp_path):
    # the manifest and generated preambles carry the spec's sha256: reading in bounded chunks
    # must give the same text as Path.read_text (universal newlines) did
    text = yaml.safe_dump(_tree()).replace("\n", "\r\n")
    spec = _write(tmp_path, text)
    loaded = load_spec(spec)
    assert loaded.sha256 == hashlib.sha256(spec.read_text(encoding="utf-8").encode()).hexdigest()


def test_total_expression_size_is_bounded(tmp_path):
    # 60 distinct expressions of 1,900 characters: each within its own limit, 114,000 in all
    parameters = {f"p{i}": "+".join([str(i)] * 950)[:1900].rstrip("+") for i in range(60)}
    spec = _write(tmp_path, _tree(parameters={**ONELINK["parameters"], **parameters}))
    _assert_rejected(tmp_path, spec, "parameters.p", "characters in all")


def test_an_alias_used_many_times_is_parsed_once():
    # 20 links x 3 fields use one 1,900-character expression: 114,000 characters if each use
    # were parsed and counted, 1,900 as read
    expression = "(" + "+".join(["m"] * 632) + ")/632"
    assert len(expression) < limits.MAX_EXPRESSION_CHARS
    n = limits.MAX_LINKS
    tree = _tree()
    del tree["links"], tree["reference"]
    tree["controller"]["linear"] = {"kp": [1] * n, "kv": [1] * n}
    tree["trajectory"]["q_d"] = ["0"] * n
    tree["simulation"].update(q0=[0] * n, dq0=[0] * n)
    links = ["links:"]
    for i in range(n):
        mass = f"&e '{expression}'" if i == 0 else "*e"
        links.append(
            f"- {{name: l{i}, joint: revolute, mass: {mass}, length: *e, com: {{distance: *e}}, "
            "inertia: 0}"
        )
    text = yaml.safe_dump(tree, width=10**9) + "\n".join(links) + "\n"
    start = time.perf_counter()
    spec = parse_spec(text, "s.yaml")
    assert time.perf_counter() - start < SECONDS
    assert spec.ndof == n and spec.links[-1].length == spec.links[0].mass


VALUES_AT_THE_LIMITS = [
    {"links/0/mass": "1e30"},
    {"links/0/mass": 1e30 * (1 - 1e-15)},
    {"links/0/mass": "1e-30"},
    {"links/0/mass": 0},
    {"links/0/mass": "0.0"},
    {"links/0/mass": "m*2**16"},
    {"links/0/mass": "m*(1/2)**(-16)"},
    {"links/0/mass": "(" * 20 + "m" + ")" * 20},
    {"links/0/mass": "+".join(["m"] * 666)},  # 1,997 characters
    {"links/0/mass": "sqrt(m**2)*exp(-1)**2"},
    {"trajectory/q_d": ["sin(2*pi*t)**16"]},
    {"simulation/t_final": 200, "simulation/rate_hz": 1000},  # 200,000 steps
    {"links": [dict(ONELINK["links"][0], name=f"l{i}") for i in range(limits.MAX_LINKS)]},
]


@pytest.mark.parametrize("changes", VALUES_AT_THE_LIMITS)
def test_values_within_the_limits_are_accepted(changes):
    tree = _tree(**changes)
    if len(tree["links"]) > 1:  # per-joint lists follow the number of joints
        n = len(tree["links"])
        tree["controller"]["linear"] = {"kp": [1] * n, "kv": [1] * n}
        tree["trajectory"]["q_d"] = ["0"] * n
        tree["simulation"].update(q0=[0] * n, dq0=[0] * n)
        del tree["reference"]
    parse_spec(yaml.safe_dump(tree), "s.yaml")


def test_shipped_specs_are_far_from_the_limits():
    for path in sorted((ROOT / "derive").glob("*.yaml")):
        assert path.stat().st_size < limits.MAX_SPEC_BYTES // 10
        spec = load_spec(path)
        assert spec.ndof <= limits.MAX_LINKS


# ---- CLI arguments and the environment ----------------------------------------------------------


@pytest.mark.parametrize(
    "option, value",
    [
        ("--rate", "0"),
        ("--rate", "-1"),
        ("--rate", "nan"),
        ("--rate", "inf"),
        ("--rate", "1e9"),
        ("--rate", "fast"),
        ("--sample-rate", "0"),
        ("--sample-rate", "nan"),
        ("--sample-rate", "-inf"),
    ],
)
def test_bad_rates_are_usage_errors(tmp_path, option, value):
    spec = _write(tmp_path, _tree())
    status, err, seconds = run_cli(
        ["simulate", str(spec), "--controller", "linear", option, value, "-o", str(tmp_path)]
    )
    assert status == 2 and len(err.splitlines()) == 1, err
    assert option in err and "Traceback" not in err
    assert seconds < SECONDS


@pytest.mark.parametrize("command", ["derive", "prove"])
def test_output_naming_a_file_is_refused(tmp_path, command):
    spec = _write(tmp_path, _tree())
    blocker = tmp_path / "a-file"
    blocker.write_text("keep me\n")
    for output in (blocker, blocker / "below"):
        status, err, _ = run_cli([command, str(spec), "-o", str(output), "--quiet"])
        assert status == 2 and len(err.splitlines()) == 1, err
        assert "a-file" in err and "file" in err
    assert blocker.read_text() == "keep me\n"


@pytest.mark.parametrize(
    "where, error",
    [
        ("fsync", OSError(errno.ENOSPC, "No space left on device")),
        ("mkdtemp", OSError(errno.EROFS, "Read-only file system")),
    ],
    ids=["ENOSPC", "EROFS"],
)
def test_full_or_read_only_output_is_exit_2(tmp_path, monkeypatch, where, error):
    import pdcodegen.output as output

    def fail(*args, **kwargs):
        raise error

    monkeypatch.setattr(output.os if where == "fsync" else output.tempfile, where, fail)
    spec = _write(tmp_path, _tree())
    out = tmp_path / "out"
    status, err, _ = run_cli(["prove", str(spec), "-o", str(out), "--quiet"])
    assert status == 2, err
    assert len(err.splitlines()) == 1 and error.strerror in err, err
    assert not [p for p in out.rglob("*") if not p.is_dir()]  # nothing written


def test_no_c_compiler_is_exit_2(tmp_path, monkeypatch):
    empty = tmp_path / "bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    spec = _write(tmp_path, _tree())
    out = tmp_path / "out"
    status, err, _ = run_cli(
        ["simulate", str(spec), "--controller", "linear", "--path", "c", "-o", str(out), "--quiet"]
    )
    assert status == 2, err
    assert len(err.splitlines()) == 1 and "no C compiler" in err and "--path python" in err
    assert not out.exists()


def test_missing_matplotlib_is_exit_2(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # `import matplotlib` now fails
    for module in [m for m in sys.modules if m.startswith(("matplotlib.", "pdcodegen.simulate"))]:
        monkeypatch.delitem(sys.modules, module)
    spec = _write(tmp_path, _tree())
    status, err, _ = run_cli(
        ["simulate", str(spec), "--controller", "linear", "-o", str(tmp_path / "out")]
    )
    assert status == 2, err
    assert len(err.splitlines()) == 1 and "'matplotlib' is missing" in err, err


def test_a_broken_pdcodegen_module_is_an_internal_error(monkeypatch, tmp_path):
    # a missing module of pdcodegen itself is our bug, not the environment: status 3
    monkeypatch.setitem(sys.modules, "pdcodegen.simulate.plots", None)
    spec = _write(tmp_path, _tree())
    status, err, _ = run_cli(
        ["simulate", str(spec), "--controller", "linear", "-o", str(tmp_path / "out")]
    )
    assert status == 3 and "internal error" in err and len(err.splitlines()) == 1, err


# ---- found by the fuzz run ----------------------------------------------------------------------


def test_tolerance_and_stated_times_are_numbers_when_loaded():
    # bench/fuzz_specs.py, seed 1000245: `tolerance: m1` reached `float()` in the proof stage
    tree = _tree(**{"reference/tolerance": "m", "reference/symbolic": False})
    tree["simulation"]["claims"] = [
        {
            "kind": "settling",
            "controller": "linear",
            "joint": 1,
            "settling_time": "6*m",
            "source": "s",
            "text": "t",
        }
    ]
    spec = parse_spec(yaml.safe_dump(tree), "s.yaml")
    assert spec.references[0].tolerance == 2  # m: 2
    assert spec.simulation.claims[0].settling_time == 12
    tree["parameters"]["m"] = None  # symbolic: no number to compare with
    with pytest.raises(SpecError, match=r"claims\[0\]\.settling_time: expected a number"):
        parse_spec(yaml.safe_dump(tree), "s.yaml")
    tree["simulation"]["claims"] = []
    with pytest.raises(SpecError, match=r"reference\.tolerance: expected a number"):
        parse_spec(yaml.safe_dump(tree), "s.yaml")
