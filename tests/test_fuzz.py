"""Fuzzing the CLI with mutated specs: whatever the input, a clean answer, quickly.

Seeded structural mutants of the shipped specs and of URDFs (`spec_mutator`) go through
`pdcodegen derive` in this process. For every one: exit status 0, 1 or 2 (never 3, an internal
error), no traceback, exactly one line on stderr with status 2, of at most 300 characters and
naming an input file, nothing written with status 2, and a time bound. Most mutants are
rejected while loading; for speed the derivation itself is stubbed (`load_only`), and a sample
of valid mutants of the small robots runs the real `prove` CLI.
The same harness runs 10,000+ mutants in `bench/fuzz_specs.py` (docs/hardening.md).
A failure names its seed: `spec_mutator.mutant(seed)` rebuilds the input.

Name mutants (`spec_mutator.name_mutant`: the robot's, links', joints', parameters' and run-time
parameters' names from the reserved tables and near misses) get the same clean answer, and every
one that derives gives code that works: the Python module imports, the C compiles with -Werror.
"""

from __future__ import annotations

import importlib.util
import random
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from spec_mutator import (
    NAME_BASES,
    load_only,
    mutant,
    name_mutant,
    run_cli,
    urdf_mutant,
    write,
    write_urdf_mutant,
)

from pdcodegen.errors import MAX_ERROR_LINE, SpecError, error_line
from pdcodegen.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
SEEDS = range(300)
URDF_SEEDS = range(100_000, 100_150)  # URDF mutants: a seed range of their own
SECONDS_TO_LOAD = 5.0  # the bound for a hostile input
SECONDS_TO_PROVE = 120.0  # one small robot, derivation and proof, on a loaded CI machine
FULL_RUNS = 3  # valid mutants of onelink / twolink that run the whole `prove`


def _problems(
    status: int, err: str, seconds: float, out: Path, bound: float, files: tuple[Path, ...] = ()
) -> list[str]:
    """What is wrong with one run's answer; `files`: the inputs, one of which (or the output
    folder) an exit-2 line must name."""
    problems = []
    if status not in (0, 1, 2):
        problems.append(f"exit status {status}")
    if "Traceback" in err:
        problems.append("a traceback")
    if status == 2:
        if len(err.splitlines()) != 1 or not err.endswith("\n"):
            problems.append(f"{len(err.splitlines())} lines on stderr")
        if len(err.rstrip("\n")) > MAX_ERROR_LINE:
            problems.append(f"a line of {len(err.rstrip())} characters")
        named = [f.name for f in files] + [out.name, ".urdf"]  # a spec's URDF has its own name
        if files and not any(name in err for name in named):
            problems.append("names no input file")
        if out.exists() and any(p.is_file() for p in out.rglob("*")):
            problems.append("wrote output")
    if seconds > bound:
        problems.append(f"{seconds:.1f} s")
    return problems


def _derive_mutants(folder: Path, seeds, make, label: str) -> list[int]:
    """`pdcodegen derive` (loading and validation only) of each mutant `make(seed, folder)`
    writes (its input file and a description of the mutant); asserts every answer is clean,
    returns the exit statuses."""
    failures, statuses = [], []
    with load_only():
        for seed in seeds:
            path, what = make(seed, folder)
            out = folder / f"out{seed}"
            status, err, seconds = run_cli(["derive", str(path), "-o", str(out), "--quiet"])
            statuses.append(status)
            for problem in _problems(status, err, seconds, out, SECONDS_TO_LOAD, (path,)):
                failures.append(f"{label} seed {seed} ({what}): {problem}: {err[:300]}")
            path.unlink(missing_ok=True)
    assert not failures, "\n".join(failures[:20])
    return statuses


def _spec_mutant(seed: int, folder: Path):
    m = mutant(seed)
    return write(m, folder), f"{m.base}: {', '.join(m.mutations)}"


def _urdf_mutant(seed: int, folder: Path):
    m = urdf_mutant(seed)
    return write_urdf_mutant(m, folder), ", ".join(m.mutations)


def test_mutated_specs_get_a_clean_answer(tmp_path):
    statuses = _derive_mutants(tmp_path, SEEDS, _spec_mutant, "spec")
    # the mutator must reach past the YAML: some mutants stay valid, most are rejected
    assert statuses.count(0) >= 10 and statuses.count(2) >= len(SEEDS) // 2


def test_mutated_urdfs_get_a_clean_answer(tmp_path):
    """URDF mutants (`spec_mutator.urdf_mutant`: cycles, long fixed and moving chains, hostile
    and CAD numbers, names, attributes, huge element counts), alone or through a spec."""
    statuses = _derive_mutants(tmp_path, URDF_SEEDS, _urdf_mutant, "urdf")
    assert statuses.count(0) >= 5 and statuses.count(2) >= len(URDF_SEEDS) // 2


def test_the_error_line_rule_holds_for_hostile_messages():
    """errors.error_line: whatever the path, field and problem, one line of at most
    MAX_ERROR_LINE characters that keeps the file's name and the field."""
    rng = random.Random(23)
    pieces = ["x" * 5000, "a\nb\r\nc", "\u202e", "\x00", "é" * 400, "9" * 300, "", " ", "\t"]
    for _ in range(500):
        parts = [rng.choice(["d", "x" * 200, "dir\nname"]) for _ in range(rng.randint(1, 30))]
        folder = "/".join(parts)
        path = f"{folder}/robot{rng.randrange(10)}.yaml"
        field = rng.choice(["links[0].mass", "", "line 3, column 7", rng.choice(pieces)])
        problem = "".join(rng.choice(pieces) for _ in range(rng.randint(1, 6)))
        line = error_line(SpecError(path, field, problem))
        assert "\n" not in line and "\r" not in line and len(line) <= MAX_ERROR_LINE, line
        assert line.startswith("pdcodegen: error: ") and path.rsplit("/", 1)[1] in line, line
        if field.startswith(("links", "line")):
            assert field in line, line


def _valid_small_mutants(count: int, tmp_path: Path) -> list[int]:
    seeds = []
    for seed in range(10_000, 20_000):
        m = mutant(seed)
        if m.base not in ("onelink", "twolink") or m.mutations == ():
            continue
        spec = write(m, tmp_path)
        try:
            load_spec(spec).require_values("code generation")
        except SpecError:
            continue
        finally:
            spec.unlink()
        seeds.append(seed)
        if len(seeds) == count:
            break
    return seeds


@pytest.mark.slow
def test_valid_mutants_of_small_robots_run_the_whole_prove(tmp_path):
    seeds = _valid_small_mutants(FULL_RUNS, tmp_path)
    assert len(seeds) == FULL_RUNS
    failures = []
    for seed in seeds:
        m = mutant(seed)
        spec = write(m, tmp_path)
        out = tmp_path / f"out{seed}"
        status, err, seconds = run_cli(["prove", str(spec), "-o", str(out), "--quiet"])
        for problem in _problems(status, err, seconds, out, SECONDS_TO_PROVE):
            failures.append(f"seed {seed} ({', '.join(m.mutations)}): {problem}: {err[:300]}")
        if status in (0, 1):  # a result was written, with its manifest
            assert any(out.rglob("manifest.json")), seed
    assert not failures, "\n".join(failures)


def test_in_process_runs_are_the_console_script(tmp_path):
    """The harness calls the console script's own function, and agrees with a real process."""
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["pdcodegen"] == "pdcodegen.cli:main"
    checked = 0
    with load_only():
        for seed in SEEDS:
            m = mutant(seed)
            spec = write(m, tmp_path)
            status, err, _ = run_cli(["derive", str(spec), "-o", str(tmp_path / "o"), "--quiet"])
            if status != 2:
                continue  # a valid one would run the whole derivation in the subprocess
            done = subprocess.run(
                [sys.executable, "-m", "pdcodegen", "derive", str(spec), "-o", str(tmp_path / "o")],
                capture_output=True,
                text=True,
                timeout=120,
            )
            assert (done.returncode, done.stderr) == (status, err), seed
            checked += 1
            if checked == 4:
                break
    assert checked == 4


NAME_SEEDS = range(300)
NAME_DERIVED = 8  # name mutants of the small robots derived for real (a few seconds each)


def test_name_mutants_get_a_clean_answer(tmp_path):
    failures, statuses = [], []
    with load_only():
        for seed in NAME_SEEDS:
            m = name_mutant(seed)
            spec = write(m, tmp_path)
            out = tmp_path / f"out{seed}"
            status, err, seconds = run_cli(["derive", str(spec), "-o", str(out), "--quiet"])
            statuses.append(status)
            for problem in _problems(status, err, seconds, out, SECONDS_TO_LOAD):
                what = ", ".join(m.mutations)
                failures.append(f"name seed {seed} ({what}): {problem}: {err[:300]}")
            spec.unlink()
    assert not failures, "\n".join(failures[:20])
    assert statuses.count(0) >= 30 and statuses.count(2) >= 30  # both kinds are reached


def _loads(spec: Path) -> bool:
    try:
        load_spec(spec).require_values("code generation")
    except SpecError:
        return False
    return True


@pytest.mark.slow
def test_name_mutants_that_derive_give_code_that_imports_and_compiles(tmp_path):
    derived, failures = 0, []
    for seed in range(50_000, 60_000):
        m = name_mutant(seed)
        if m.base not in NAME_BASES or not any(" parameter" in d or "runtime" in d or "robot" in d
                                               for d in m.mutations):  # fmt: skip
            continue
        spec = write(m, tmp_path)
        if not _loads(spec):
            continue
        out = tmp_path / f"out{seed}"
        status, err, _ = run_cli(["derive", str(spec), "-o", str(out), "--quiet"])
        assert status in (0, 1), f"name seed {seed} ({m.mutations}): {status} {err[:300]}"
        (folder,) = (p for p in out.iterdir() if p.is_dir())
        name = folder.name
        path = folder / f"{name}.py"
        module_spec = importlib.util.spec_from_file_location(f"fuzzed_{seed}", path)
        module = importlib.util.module_from_spec(module_spec)
        try:
            module_spec.loader.exec_module(module)
            module.mass_matrix([0.1] * module.NDOF)
        except Exception as exc:  # noqa: BLE001 - any failure is the finding
            failures.append(f"name seed {seed} ({m.mutations}): import: {exc!r}")
        run = subprocess.run(
            ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fsyntax-only",
             str(folder / f"{name}.c")],
            capture_output=True, text=True,
        )  # fmt: skip
        if run.returncode != 0:
            failures.append(f"name seed {seed} ({m.mutations}): gcc: {run.stderr[:300]}")
        derived += 1
        if derived == NAME_DERIVED:
            break
    assert derived == NAME_DERIVED
    assert not failures, "\n".join(failures)
