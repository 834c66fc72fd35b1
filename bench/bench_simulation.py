"""How long the paper's three closed-loop scenarios take to simulate, by path.

Run: python bench/bench_simulation.py [--repeats N]

Derivation happens once, outside the timings; each row is the median of N repeats of one
`simulate` call in CPU seconds (Python path: generated module under solve_ivp; C path:
compiled generated C at 1 kHz RK4, hold and no-hold runs; both: what `pdcodegen simulate`
does, including torques, V(t) and metrics). All rows are measured in the same run, interleaved.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import tempfile
from pathlib import Path

from pdcodegen.control.laws import build_control_laws
from pdcodegen.model import build_model
from pdcodegen.simulate.closed_loop import simulate
from pdcodegen.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = [("onelink", "linear"), ("twolink", "linear"), ("twolink", "nonlinear")]
PATHS = {"python": ("python",), "c": ("c",), "both": ("python", "c")}


def cpu_seconds() -> float:
    """CPU time of this process and the children it waited for (gcc): on a shared machine the
    others' share of the cores is not counted, as it is in wall time."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(
        resource.RUSAGE_CHILDREN
    )
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    quiet = lambda *a, **k: None  # noqa: E731
    laws = {name: build_control_laws(build_model(load_spec(ROOT / "derive" / f"{name}.yaml")))
            for name in {s for s, _ in SCENARIOS}}
    times: dict[tuple[str, str, str], list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeats):
            for name, controller in SCENARIOS:
                for label, paths in PATHS.items():
                    start = cpu_seconds()
                    simulate(laws[name], controller, paths=paths, log=quiet,
                             build_folder=Path(tmp) / label)
                    times.setdefault((name, controller, label), []).append(
                        cpu_seconds() - start)
    print(f"{'scenario':<22}" + "".join(f"{label + ' [s]':>12}" for label in PATHS))
    totals = dict.fromkeys(PATHS, 0.0)
    for name, controller in SCENARIOS:
        row = f"{name + ' ' + controller:<22}"
        for label in PATHS:
            median = statistics.median(times[(name, controller, label)])
            totals[label] += median
            row += f"{median:12.2f}"
        print(row)
    print(f"{'all three':<22}" + "".join(f"{totals[label]:12.2f}" for label in PATHS))
    print("(each cell: median CPU time of one simulate() call, its compiler subprocesses"
          " included, code emission and C compile included)")


if __name__ == "__main__":
    main()
