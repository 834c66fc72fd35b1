"""The whole tool in one function: load spec -> derive -> control laws -> prove -> emit -> write."""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from .control.laws import ControlLaws, build_control_laws
from .model import build_model
from .output import write_result
from .safe_text import visible
from .spec import load_spec
from .versions import tool_versions


@dataclass(frozen=True)
class DeriveResult:
    laws: ControlLaws
    report: object  # proofs.ProofReport
    directory: Path
    files: dict[str, str]


def derive_controller(
    spec_path: str | Path,
    outdir: str | Path = "generated",
    precision: str = "double",
    log=print,
    **options,
) -> DeriveResult:
    """Run every stage for one spec and write OUTDIR/<name>/ in one atomic move; `options`:
    `load_spec`'s (`base`, `tip`, `lock`, `xacro_args`: the command line's word on the robot
    file)."""
    spec = load_spec(spec_path, **options)  # first: a bad spec is reported before anything heavy
    spec.require_values("code generation")

    from .emit import emit_code  # imported here: the emit stage pulls in CasADi
    from .kernels import build_kernels
    from .prove.obligations import prove

    stage = _Stages(log)
    log(f"derive: {spec.name}: {spec.ndof} joints, {spec.kinematics} kinematics")
    log_notes(spec, log, "derive")
    with stage("model: kinematic chain and control laws"):
        laws = build_control_laws(build_model(spec))
    with stage("kernels: recursive algorithms in CasADi"):
        kernels = build_kernels(laws)
    with stage("prove"):
        report = prove(laws, kernels, log=log)
    log(f"derive: {report.summary_line()}")
    with stage("emit: C and Python"):
        files: dict[str, str] = {}
        files.update(report.files())
        files.update(emit_code(laws, precision=precision, kernels=kernels))
    directory = Path(outdir) / spec.name
    write_result(directory, files, **manifest_fields(spec, precision=precision))
    log(f"derive: wrote {directory}/ ({', '.join(sorted([*files, 'manifest.json']))})")
    return DeriveResult(laws=laws, report=report, directory=directory, files=files)


def log_notes(spec, log, command: str) -> None:
    """How the input was read (angles taken as exact, sub-trees merged, <dynamics> taken or
    not), one console line each: the proof report lists them too."""
    for note in spec.notes:
        log(f"{command}: {note}")


class _Stages:
    """`with stage(name):` logs one line per pipeline stage with its wall time."""

    def __init__(self, log):
        self.log = log

    @contextmanager
    def __call__(self, name: str):
        start = time.perf_counter()
        yield
        self.log(f"stage: {name:<44} {time.perf_counter() - start:7.2f} s")


def manifest_fields(spec, **extra) -> dict:
    """What a result folder's manifest says it came from: deterministic (no times, no paths)."""
    return {
        "spec": {"file": visible(Path(spec.path).name), "name": spec.name, "sha256": spec.sha256},
        "ndof": spec.ndof,
        "tool_versions": tool_versions(),
        **extra,
    }
