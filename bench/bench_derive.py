"""How long each stage of `pdcodegen derive` takes for each spec in derive/ (CPU seconds, median).

The stages `pipeline.derive_controller` runs, in one process, SymPy's cache cleared before each
repeat: load (the spec), model (chain and control laws), kernels (the recursions in CasADi),
prove (every obligation) and emit (C and Python; nothing is written). Times are the process's
CPU time (`time.process_time`), which a busy shared machine disturbs least; the total's min and
max over the repeats show the spread.

python bench/bench_derive.py [--repeats N] [--precision double|float] [SPEC ...]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from sympy.core.cache import clear_cache

from pdcodegen.control.laws import build_control_laws
from pdcodegen.emit import emit_code
from pdcodegen.kernels import build_kernels
from pdcodegen.model import build_model
from pdcodegen.prove.obligations import prove
from pdcodegen.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("load", "model", "kernels", "prove", "emit")


def time_spec(path: Path, repeats: int, precision: str) -> tuple[int, dict[str, list[float]]]:
    """(joints, stage -> CPU seconds per repeat)."""
    times: dict[str, list[float]] = {stage: [] for stage in STAGES}
    ndof = 0
    for _ in range(repeats):
        clear_cache()
        marks = [time.process_time()]
        spec = load_spec(path)
        marks.append(time.process_time())
        laws = build_control_laws(build_model(spec))
        marks.append(time.process_time())
        kernels = build_kernels(laws)
        marks.append(time.process_time())
        prove(laws, kernels, log=lambda *a, **k: None)
        marks.append(time.process_time())
        emit_code(laws, precision=precision, kernels=kernels)
        marks.append(time.process_time())
        for stage, start, end in zip(STAGES, marks, marks[1:], strict=False):
            times[stage].append(end - start)
        ndof = spec.ndof
    return ndof, times


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "specs", nargs="*", type=Path, help="spec files (default: every derive/*.yaml)"
    )
    parser.add_argument("--repeats", type=int, default=3, help="runs per spec (default: 3)")
    parser.add_argument("--precision", choices=("double", "float"), default="double")
    args = parser.parse_args(argv)
    specs = args.specs or sorted((ROOT / "derive").glob("*.yaml"))

    print(f"CPU seconds per stage, median of {args.repeats} runs (SymPy cache cleared)")
    head = " ".join(f"{s:>8}" for s in (*STAGES, "total", "min", "max"))
    print(f"{'spec':<20} {'joints':>6} {head}")
    for path in specs:
        ndof, times = time_spec(path, args.repeats, args.precision)
        totals = [sum(run) for run in zip(*times.values(), strict=True)]
        cells = [statistics.median(times[s]) for s in STAGES]
        cells += [statistics.median(totals), min(totals), max(totals)]
        print(f"{path.stem:<20} {ndof:>6} " + " ".join(f"{c:>8.2f}" for c in cells), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
