"""generated/ is committed output: regenerating each spec in derive/ must reproduce it exactly."""

from __future__ import annotations

import difflib
from pathlib import Path

import pytest

from pdcodegen.pipeline import derive_controller

ROOT = Path(__file__).resolve().parents[1]
SPECS = sorted((ROOT / "derive").glob("*.yaml"))
REFRESH = "pdcodegen derive derive/*.yaml"


def _tree(folder: Path) -> dict[str, bytes]:
    files = sorted(p for p in folder.rglob("*") if p.is_file())
    return {str(p.relative_to(folder)): p.read_bytes() for p in files}


@pytest.mark.parametrize("spec", SPECS, ids=[s.stem for s in SPECS])
def test_generated_folder_is_current(spec: Path, tmp_path: Path):
    result = derive_controller(spec, tmp_path, log=lambda *a, **k: None)
    fresh = _tree(result.directory)
    committed_dir = ROOT / "generated" / result.directory.name
    committed = _tree(committed_dir) if committed_dir.is_dir() else {}
    problems = []
    for name in sorted(set(fresh) | set(committed)):
        if name not in committed:
            problems.append(f"missing from generated/{committed_dir.name}: {name}")
        elif name not in fresh:
            problems.append(f"stale file in generated/{committed_dir.name}: {name}")
        elif fresh[name] != committed[name]:
            diff = difflib.unified_diff(
                committed[name].decode(errors="replace").splitlines(),
                fresh[name].decode(errors="replace").splitlines(),
                f"generated/{committed_dir.name}/{name}", f"fresh/{name}", lineterm="", n=2)
            problems.append("\n".join(list(diff)[:60]))
    assert not problems, (
        "generated/ is out of date:\n" + "\n".join(problems) + f"\n\nRefresh with:\n  {REFRESH}")
