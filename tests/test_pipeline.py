"""The main job end to end: what `pdcodegen derive` writes, and that failures lose nothing."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from spec_mutator import run_cli

from pdcodegen import pipeline
from pdcodegen.errors import PdcodegenError
from pdcodegen.output import write_result

ROOT = Path(__file__).resolve().parents[1]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pdcodegen", *args], capture_output=True, text=True, timeout=600
    )


def test_derive_writes_the_contract_files(tmp_path):
    done = _run("derive", str(ROOT / "derive" / "onelink.yaml"), "-o", str(tmp_path), "--quiet")
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""  # --quiet
    folder = tmp_path / "onelink"
    assert sorted(p.name for p in folder.iterdir()) == [
        "manifest.json",
        "onelink.c",
        "onelink.h",
        "onelink.py",
        "proof.json",
        "proof.md",
    ]
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["spec"]["file"] == "onelink.yaml"
    assert set(manifest["files"]) == {
        "onelink.c",
        "onelink.h",
        "onelink.py",
        "proof.json",
        "proof.md",
    }
    text = "".join(p.read_text() for p in folder.iterdir())
    assert str(tmp_path) not in text and str(ROOT) not in text  # no absolute paths


def test_float_precision_changes_only_the_c(tmp_path):
    spec = str(ROOT / "derive" / "twolink.yaml")
    # the console script's main in this process: the process itself is tested above
    status, err, _ = run_cli(["derive", spec, "-o", str(tmp_path / "d"), "--quiet"])
    assert status == 0, err
    status, err, _ = run_cli(
        ["derive", spec, "-o", str(tmp_path / "f"), "--quiet", "--precision", "float"]
    )
    assert status == 0, err
    double, single = tmp_path / "d" / "twolink", tmp_path / "f" / "twolink"
    assert (double / "twolink.py").read_bytes() == (single / "twolink.py").read_bytes()
    assert "float" in (single / "twolink.h").read_text()
    assert (double / "twolink.c").read_bytes() != (single / "twolink.c").read_bytes()


def test_a_symbolic_parameter_is_bad_input_for_code_generation(tmp_path):
    spec = tmp_path / "sym.yaml"
    spec.write_text(
        "name: symarm\nkinematics: planar\ngravity: [0, -9.81, 0]\nparameters: {m: null}\n"
        "links:\n  - {joint: revolute, length: 0.5, mass: m, com: {distance: 0.5}, inertia: 0}\n"
    )
    (tmp_path / "out" / "symarm").mkdir(parents=True)
    (tmp_path / "out" / "symarm" / "keep.txt").write_text("earlier output")
    done = _run("derive", str(spec), "-o", str(tmp_path / "out"))
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "Traceback" not in done.stderr
    assert "sym.yaml: parameters.m:" in done.stderr
    assert [p.name for p in (tmp_path / "out" / "symarm").iterdir()] == ["keep.txt"]
    # the symbolic form is still provable
    status, err, _ = run_cli(["prove", str(spec), "-o", str(tmp_path / "proof"), "--quiet"])
    assert status == 0, err


def test_a_failure_after_the_proofs_leaves_earlier_output_untouched(tmp_path, monkeypatch):
    target = tmp_path / "onelink"
    write_result(target, {"onelink.c": "earlier"})

    def broken_emit(laws, precision="double", kernels=None):
        raise PdcodegenError("emit failed on purpose")

    import pdcodegen.emit

    monkeypatch.setattr(pdcodegen.emit, "emit_code", broken_emit)
    with pytest.raises(PdcodegenError):
        pipeline.derive_controller(ROOT / "derive" / "onelink.yaml", tmp_path, log=lambda *a: None)
    assert sorted(p.name for p in target.iterdir()) == ["manifest.json", "onelink.c"]
    assert (target / "onelink.c").read_text() == "earlier"
    assert [p.name for p in tmp_path.iterdir()] == ["onelink"]  # no staging folder left behind


def test_atomic_write_replaces_the_whole_folder(tmp_path):
    target = tmp_path / "robot"
    write_result(target, {"a.txt": "1", "sub/b.txt": b"2"})
    write_result(target, {"c.txt": "3"})
    assert sorted(str(p.relative_to(target)) for p in target.rglob("*")) == [
        "c.txt",
        "manifest.json",
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot"]


@pytest.mark.parametrize(
    "module", sorted((ROOT / "generated").glob("*/*.py")), ids=lambda p: p.stem
)
def test_generated_python_imports_only_what_it_uses(module):
    import ast

    tree = ast.parse(module.read_text())
    imported = {
        alias.asname or alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.Import | ast.ImportFrom)
        for alias in node.names
    }
    used = {node.id for node in ast.walk(tree) if isinstance(node, ast.Name)}
    assert imported <= used, imported - used


def test_derive_of_several_specs_checks_them_all_before_writing(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((ROOT / "derive" / "onelink.yaml").read_text().replace("mass: m", "mass: -1"))
    done = _run(
        "derive", str(ROOT / "derive" / "onelink.yaml"), str(bad), "-o", str(tmp_path / "o")
    )
    assert done.returncode == 2
    assert "bad.yaml: links[0].mass" in done.stderr
    assert not (tmp_path / "o").exists()  # not even the good spec's folder


def test_version():
    done = _run("--version")
    assert done.returncode == 0 and done.stdout.startswith("pdcodegen ")
