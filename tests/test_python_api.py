"""The documented Python API: docs/python-api.md runs as written and prints what it shows."""

from __future__ import annotations

import contextlib
import io
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import pdcodegen

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "python-api.md"


def _blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, re.S | re.M)


def _expected_output(block: str) -> list[str]:
    """The `# ...` lines that follow a print: what the doc says the block prints."""
    expected, after_print = [], False
    for line in block.splitlines():
        if line.startswith("# ") and after_print:
            expected.append(line[2:])
        else:
            after_print = "print(" in line
    return expected


def _matches(pattern: str, line: str) -> bool:
    """`...` in the doc stands for any text (numbers that need not be spelled out)."""
    regex = ".*".join(re.escape(part) for part in pattern.split("..."))
    return re.fullmatch(regex, line) is not None


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """Every python block of the doc, in order, in one namespace, from a copy of the repo root."""
    work = tmp_path_factory.mktemp("api")
    (work / "derive").mkdir()
    shutil.copy(ROOT / "derive" / "twolink.yaml", work / "derive")
    namespace: dict = {}
    printed = []
    with contextlib.chdir(work):
        for k, block in enumerate(_blocks(DOC.read_text(encoding="utf-8"))):
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                exec(compile(block, f"{DOC.name} block {k + 1}", "exec"), namespace)
            printed.append((block, out.getvalue().splitlines()))
    return namespace, printed, work


def test_the_doc_has_the_stages():
    blocks = _blocks(DOC.read_text(encoding="utf-8"))
    code = "\n".join(blocks)
    for call in (
        "load_spec",
        "build_model",
        "mass_matrix",
        "coriolis_matrix",
        "gravity_vector",
        "build_control_laws",
        "run_proofs",
        "emit_code",
        "simulate_closed_loop",
        "scenario_figures",
    ):
        assert f"pdc.{call}(" in code, call
    assert len(blocks) >= 6


def test_every_block_prints_what_the_doc_shows(session):
    _, printed, _ = session
    for block, lines in printed:
        expected = _expected_output(block)
        assert len(lines) == len(expected), (block, lines)
        for want, got in zip(expected, lines, strict=True):
            assert _matches(want, got), (want, got)


def test_the_session_wrote_code_and_figures(session):
    _, _, work = session
    out = work / "api-example"
    assert {"twolink.c", "twolink.h", "twolink.py", "torque.png"} <= {p.name for p in out.iterdir()}
    assert (out / "torque.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_matrices_are_in_sin_and_cos_of_q(session):
    namespace, _, _ = session
    model = namespace["model"]
    internal = {s.name for s in namespace["model"].closed_form().mass_matrix.free_symbols}
    assert {"s2", "c2"} <= internal  # the internal form, which the helpers turn into sin/cos
    for matrix in (namespace["M"], namespace["C"], namespace["G"]):
        names = {s.name for s in matrix.free_symbols}
        assert not names & {"s1", "c1", "s2", "c2"}, names
        assert names <= {"q1", "q2", "dq1", "dq2"}
    q = model.q
    assert namespace["M"].has(sp.cos(q[1])) and namespace["G"].has(sp.cos(q[0]))


def test_matrices_agree_with_the_generated_module(session):
    """The SymPy M, C, G evaluated at seeded states equal the generated Python's kernels."""
    namespace, _, work = session
    model = namespace["model"]
    loader = {}
    exec((work / "api-example" / "twolink.py").read_text(), loader)
    q, dq = model.q, model.dq
    M, C, G = (sp.lambdify((q, dq), namespace[k], "numpy") for k in ("M", "C", "G"))
    rng = np.random.default_rng(13)
    for _ in range(20):
        qs, dqs = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3, 3, 2)
        np.testing.assert_allclose(M(qs, dqs), loader["mass_matrix"](qs), atol=1e-12)
        np.testing.assert_allclose(C(qs, dqs), loader["coriolis_matrix"](qs, dqs), atol=1e-12)
        np.testing.assert_allclose(
            np.ravel(G(qs, dqs)), loader["gravity"](qs), rtol=1e-12, atol=1e-12
        )


def test_exports_are_the_objects_the_cli_uses():
    from pdcodegen import pipeline
    from pdcodegen.control import laws
    from pdcodegen.emit import emit_code
    from pdcodegen.prove import obligations
    from pdcodegen.simulate import closed_loop, plots
    from pdcodegen.spec import load_spec

    assert pdcodegen.run_proofs is obligations.prove
    assert pdcodegen.simulate_closed_loop is closed_loop.simulate
    assert pdcodegen.scenario_figures is plots.scenario_figures
    assert pdcodegen.emit_code is emit_code
    assert pdcodegen.load_spec is load_spec
    assert pdcodegen.build_control_laws is laws.build_control_laws
    assert pdcodegen.derive_controller is pipeline.derive_controller
    for name in pdcodegen.__all__:
        assert getattr(pdcodegen, name) is not None, name
    with pytest.raises(AttributeError):
        pdcodegen.no_such_name  # noqa: B018


def test_matrices_accept_spec_laws_and_dynamics(session):
    namespace, _, _ = session
    spec, laws, model = namespace["spec"], namespace["laws"], namespace["model"]
    expected = namespace["M"]
    for robot in (spec, laws, model, model.closed_form()):
        assert sp.simplify(pdcodegen.mass_matrix(robot) - expected) == sp.zeros(2, 2)
    with pytest.raises(TypeError):
        pdcodegen.mass_matrix("derive/twolink.yaml")


def test_import_stays_light():
    """`import pdcodegen` (and so the CLI's start) loads none of the heavy dependencies."""
    code = (
        "import sys, pdcodegen; "
        "print(sorted(m for m in ('sympy', 'numpy', 'casadi', 'scipy', 'matplotlib') "
        "if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


# --- every name the docs give exists ---------------------------------------------------------

DOCS = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]
_DOTTED = re.compile(r"\bpdcodegen(?:\.[A-Za-z_]\w*)+")
_FROM_IMPORT = re.compile(r"^\s*from (pdcodegen(?:\.\w+)*) import \(?([\w, \n]+)\)?", re.M)
_SOURCE_PATH = re.compile(r"\bsrc/pdcodegen/[\w/]+\.py\b")
_INLINE = re.compile(r"`([^`\n]+)`")
_CALL = re.compile(r"(?<![\w.])([a-z_][a-z0-9_]*)\(")


def _code(text: str) -> list[str]:
    """What a doc shows as code: fenced blocks and inline `code`."""
    fenced = re.findall(r"^```\w*\n(.*?)^```", text, re.S | re.M)
    rest = re.sub(r"^```\w*\n.*?^```", "", text, flags=re.S | re.M)
    return fenced + _INLINE.findall(rest)


def _resolve(dotted: str):
    """The object `pdcodegen.a.b.c` names: the longest importable module, then attributes."""
    import importlib

    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(dotted)


def _package_names() -> set[str]:
    """Every name defined in a pdcodegen module (functions, classes, methods, constants)."""
    import importlib
    import inspect
    import pkgutil

    names: set[str] = set()
    for info in pkgutil.walk_packages(pdcodegen.__path__, "pdcodegen."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            names.add(name)
            if inspect.isclass(obj):
                names.update(vars(obj))
    return names


def _generated_names() -> set[str]:
    """The functions of the generated code (generated/), also without the robot's prefix
    (`<name>_saturate` in the docs), and of the firmware example and the tests' helpers."""
    names: set[str] = set()
    for path in (ROOT / "generated").glob("*/*"):
        if path.suffix in (".py", ".h"):
            found = set(re.findall(r"\b(\w+)\s*\(", path.read_text()))
            prefix = f"{path.parent.name}_"
            names |= found | {n.removeprefix(prefix) for n in found if n.startswith(prefix)}
    for path in [*(ROOT / "examples").rglob("*.[ch]"), *(ROOT / "tests").glob("*.py")]:
        names.update(re.findall(r"^(?:def |[a-z][\w ]*\b)(\w+)\(", path.read_text(), re.M))
    return names


def _declared(block: str) -> set[str]:
    """Functions a doc's own block defines (`def f(`, a C prototype `void f(`)."""
    return set(re.findall(r"^\s*(?:def|void|int|double|float|bool)\s+\**(\w+)\(", block, re.M))


@pytest.mark.parametrize("doc", DOCS, ids=[d.name for d in DOCS])
def test_every_pdcodegen_name_in_the_docs_exists(doc):
    text = doc.read_text(encoding="utf-8")
    missing = []
    for block in _code(text):
        for dotted in _DOTTED.findall(block):
            try:
                _resolve(dotted)
            except (ImportError, AttributeError):
                missing.append(dotted)
        for module, names in _FROM_IMPORT.findall(block):
            for name in (n.strip() for n in names.replace("\n", ",").split(",")):
                if name:
                    try:
                        _resolve(f"{module}.{name}")
                    except (ImportError, AttributeError):
                        missing.append(f"{module}.{name}")
    missing += [p for p in _SOURCE_PATH.findall(text) if not (ROOT / p).is_file()]
    assert not missing, f"{doc.name} names what does not exist: {sorted(set(missing))}"


def test_every_function_called_in_the_docs_code_exists():
    """A call `name(...)` in the docs' code is a pdcodegen function or method, a function of
    the generated code, or Python's / numpy's: a renamed or removed function shows here."""
    import builtins

    known = _package_names() | _generated_names() | set(dir(builtins)) | set(dir(np))
    known |= set(dir(sp)) | set(pdcodegen.__all__)
    known |= {"renameat2"}  # the Linux system call the README names
    robots = [p.name for p in (ROOT / "generated").iterdir() if p.is_dir()]
    known |= {f"{robot}_{name}" for robot in robots for name in known}  # <name>_saturate
    unknown = {}
    for doc in DOCS:
        blocks = _code(doc.read_text(encoding="utf-8"))
        defined = set().union(*map(_declared, blocks))
        for block in blocks:
            for name in _CALL.findall(block):
                if name not in known and name not in defined:
                    unknown.setdefault(doc.name, set()).add(name)
    assert not unknown, unknown
