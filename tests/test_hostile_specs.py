"""A spec is untrusted input: no text in it (or in its file name) may become code.

Each vector below would run its author's code if pasted unescaped into the generated Python
(docstrings, `#` preamble), the generated C (comments) or a report. Every command that reads a
spec is run on each; the marker file must never appear, the generated C must still compile
warning-free and the Python must still import. The commands run in this process (the console
script's `main`, `spec_mutator.run_cli`, in the vector's folder), where a payload that ran would
write the marker as surely as in a child, without a new interpreter's imports per command; the
generated module itself runs as a script in a real process.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from emit_helpers import compile_object
from spec_mutator import run_cli

ROOT = Path(__file__).resolve().parents[1]
ONELINK = yaml.safe_load((ROOT / "derive" / "onelink.yaml").read_text())


def _spec(marker: Path, **changes) -> dict:
    tree = yaml.safe_load(yaml.safe_dump(ONELINK))
    tree["simulation"]["t_final"] = 0.05
    tree["simulation"]["claims"] = []
    for key, value in changes.items():
        tree[key] = value
    return tree


def _python_payload(marker: Path) -> str:
    return f'x"""; open({str(marker)!r}, "w").write("pwned"); """'


def _c_payload(marker: Path) -> str:
    return (
        "*/ extern int system(const char *); __attribute__((constructor)) static void "
        f'pwn(void) {{ system("touch {marker}"); }} /*'
    )


def _vectors(marker: Path) -> dict[str, tuple[str, dict]]:
    """name -> (spec file name, spec tree)."""
    evil_shape = {
        "evil": {"factor": "1/(a + Abs(x))", "description": _python_payload(marker)},
    }
    nonlinear = {
        "linear": ONELINK["controller"]["linear"],
        "nonlinear": {
            "kp": [2.5],
            "kv": [6.25],
            "alpha": [1],
            "beta": [1],
            "kp_shape": "evil",
            "kv_shape": "evil",
        },
    }
    markdown = f"<script>fetch('x')</script> --> `code` $\\input{{{marker}}}$ | cell | *b*"
    return {
        "python-docstring": ("a.yaml", _spec(marker, description=_python_payload(marker))),
        "shape-docstring": ("b.yaml", _spec(marker, gain_shapes=evil_shape, controller=nonlinear)),
        "c-comment": ("c.yaml", _spec(marker, description=_c_payload(marker))),
        "c-trigraph": ("d.yaml", _spec(marker, description="ends in a trigraph ??/")),
        "file-name": (
            f'e\nopen({marker.name!r}, "w").write("pwned")\n.yaml',  # run in marker's folder
            _spec(marker),
        ),
        "markdown": (
            "f.yaml",
            _spec(
                marker,
                description=markdown,
                reference={**ONELINK["reference"], "source": markdown},
            ),
        ),
    }


def _run(*args, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pdcodegen", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
    )


@pytest.mark.parametrize(
    "vector",
    ["python-docstring", "shape-docstring", "c-comment", "c-trigraph", "file-name", "markdown"],
)
def test_spec_text_never_runs(tmp_path, monkeypatch, vector):
    marker = tmp_path / "PWNED"
    filename, tree = _vectors(marker)[vector]
    spec = tmp_path / filename
    spec.write_text(yaml.safe_dump(tree, width=1000))
    monkeypatch.chdir(tmp_path)  # the file-name vector's payload writes into the current folder

    status, err, _ = run_cli(["derive", str(spec), "-o", str(tmp_path / "gen"), "--quiet"])
    assert status == 0, err
    folder = tmp_path / "gen" / "onelink"
    source = (folder / "onelink.py").read_text()
    ast.parse(source)  # still valid Python
    # importing runs the module's top level: the docstring and preamble must stay text
    subprocess.run(
        [sys.executable, str(folder / "onelink.py")], check=True, timeout=60, cwd=tmp_path
    )
    compile_object(folder, "onelink")
    proof = (folder / "proof.md").read_text()
    assert "<script>" not in proof and "-->" not in proof.split("-->", 1)[1]

    commands = [
        ["prove", str(spec), "-o", str(tmp_path / "out"), "--quiet"],
        ["simulate", str(spec), "--controller", "linear", "-o", str(tmp_path / "out"), "--quiet"],
    ]
    if vector == "shape-docstring":
        commands.append(
            ["simulate", str(spec), "--controller", "nonlinear", "-o", str(tmp_path / "out"),
             "--quiet"]
        )  # fmt: skip
    for command in commands:
        status, err, _ = run_cli(command)
        assert status == 0, f"{command[0]}: {err}"
    assert not marker.exists()


def test_report_keeps_spec_text_as_text(tmp_path):
    marker = tmp_path / "PWNED"
    tree = _spec(marker, description="<img src=x onerror=alert(1)> **bold** | pipe")
    tree["simulation"]["claims"] = [
        {
            "kind": "convergence",
            "controller": "linear",
            "source": "<b>src</b> --> |",
            "text": f'"""; open({str(marker)!r}, "w") `x` $y$',
        }
    ]
    spec = tmp_path / "r.yaml"
    spec.write_text(yaml.safe_dump(tree, width=1000))
    done = _run("report", spec, "-o", tmp_path / "rep", "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    report = (tmp_path / "rep" / "report.md").read_text()
    body = report.split("-->", 1)[1]  # after the preamble's comment
    assert "-->" not in body and "<img" not in body and "<b>" not in body
    assert "&lt;img src=x onerror=alert(1)&gt; \\*\\*bold\\*\\* \\| pipe" in body
    assert not marker.exists()


@pytest.mark.parametrize(
    "field, value",
    [
        ("description", "two\nlines"),
        ("description", "bidi \u202e override"),
        ("description", "nul \x00 byte"),
        ("description", "x" * 501),
        ("name", "onelink\n"),
        ("name", "a" * 65),
    ],
)
def test_text_that_cannot_be_shown_safely_is_bad_input(tmp_path, field, value):
    tree = _spec(tmp_path / "PWNED", **{field: value})
    spec = tmp_path / "s.yaml"
    spec.write_text(yaml.safe_dump(tree, width=1000, allow_unicode=True))
    done = _run("derive", spec, "-o", tmp_path / "gen", cwd=tmp_path)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
    assert f"s.yaml: {field}:" in done.stderr
    assert not (tmp_path / "gen").exists()
