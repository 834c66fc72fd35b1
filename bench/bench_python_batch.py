"""Cost per state of the generated Python module on a batch of states, side by side (PUMA 560).

The module is the one `pdcodegen derive` ships (<name>.py: the kernel stage's recursions,
emitted by the current checkout without the proofs, which do not change it), or --module FILE.

- batch: one call of `pdplus_linear` on N states (arrays (N, n); gains (n,), shared), which the
  module evaluates with numpy, _CHUNK states per pass; target: <= 2 us per state;
- batch of every other model kernel (`mass_matrix`, `coriolis_matrix`, `gravity`,
  `forward_dynamics`) on the same N states;
- loop: a Python loop of single-state calls over the same states (the single-state path: Python
  floats and `math`);
- Pinocchio (if installed): a Python loop of Pinocchio's bindings computing the same torque,
  -kp e - kv de + M ddq_d + C(q, dq) dq_d + g with the Christoffel C, as two RNEA passes by
  polarization (bench/pinocchio/pdplus_bench.cpp says why that is exact);
- single: one single-state call on one state, and the same call of --baseline (a module from an
  earlier pdcodegen, e.g. `git show HEAD:generated/puma560/puma560.py > old.py`), to show the
  single-state path did not get slower.

All rows are measured in the same process, interleaved, --repeats times; each cell is the median.
The module is emitted from the current checkout (or taken from --module). --chunks times the batch
with other chunk sizes too (the module's _CHUNK is a plain constant).

python bench/bench_python_batch.py [--spec SPEC] [--module FILE] [--states N] [--loop N]
                                   [--repeats N] [--baseline FILE] [--chunks C,C,...]
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

TARGET = 2.0  # us per state, batch
# the model kernels timed on the batch besides pdplus_linear, and their arguments
MODEL_KERNELS = {
    "mass_matrix": ("q",),
    "coriolis_matrix": ("q", "dq"),
    "gravity": ("q",),
    "forward_dynamics": ("q", "dq", "tau"),
}
AGREEMENT = 1e-9  # largest relative difference to Pinocchio's torque accepted before timing


def load_module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def emit_module(spec_path: Path, folder: Path) -> Path:
    """`<name>.py` of the spec as `pdcodegen derive` writes it (pipeline.derive_controller's
    model, kernel and emit stages; the proof stage only adds report files), into `folder`."""
    from pdcodegen.control.laws import build_control_laws
    from pdcodegen.emit import emit_code
    from pdcodegen.kernels import build_kernels
    from pdcodegen.model import build_model
    from pdcodegen.spec import load_spec

    spec = load_spec(spec_path)
    laws = build_control_laws(build_model(spec))
    files = emit_code(laws, kernels=build_kernels(laws))
    path = folder / f"{spec.name}.py"
    path.write_text(files[path.name], encoding="utf-8")
    return path


def pinocchio_law(spec_path: Path):
    """The PD+ torque of one state with Pinocchio's Python bindings, or None without Pinocchio."""
    try:
        import pinocchio as pin
        from bench_pinocchio import reference_model
    except ImportError:
        return None
    from pdcodegen.spec import load_spec

    model = reference_model(load_spec(spec_path))
    still = reference_model(load_spec(spec_path))
    still.gravity.linear = np.zeros(3)
    data, still_data = model.createData(), still.createData()
    zero = np.zeros(model.nv)

    def law(q, dq, q_d, dq_d, ddq_d, kp, kv):
        # C(q, v) w = h((v + w) / 2) - h((v - w) / 2) with h(v) = rnea(q, v, 0) - g(q)
        plus = pin.rnea(model, data, q, 0.5 * (dq + dq_d), ddq_d)
        minus = pin.rnea(still, still_data, q, 0.5 * (dq - dq_d), zero)
        return plus - minus - kp * (q - q_d) - kv * (dq - dq_d)

    return law


def timed(function, calls: list[tuple]) -> tuple[float, float]:
    """(wall, CPU) seconds per call of `function` over `calls`, one pass.

    CPU time (of this process) leaves out the time the scheduler gave to other processes: on a
    shared machine it is the steadier of the two.
    """
    wall, cpu = time.perf_counter(), time.process_time()
    for args in calls:
        function(*args)
    return (time.perf_counter() - wall) / len(calls), (time.process_time() - cpu) / len(calls)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", type=Path, default=ROOT / "derive" / "puma560.yaml")
    parser.add_argument("--module", type=Path, help="a generated <name>.py to time instead")
    parser.add_argument("--states", type=float, default=1e5, help="batch size (default 1e5)")
    parser.add_argument("--loop", type=int, default=2000,
                        help="states of the loops of single calls per repeat (default 2000)")
    parser.add_argument("--repeats", type=int, default=7, help="interleaved repeats (default 7)")
    parser.add_argument("--baseline", type=Path, help="an earlier module: its single-state call")
    parser.add_argument("--chunks", default="", help="also time the batch with these _CHUNK")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        path = args.module or emit_module(args.spec, Path(tmp))
        m = load_module(path, "batch_generated")
    baseline = load_module(args.baseline, "batch_baseline") if args.baseline else None
    pinocchio = pinocchio_law(args.spec)  # the torque check below catches a --module mismatch
    n, count = m.NDOF, int(args.states)
    rng = np.random.default_rng(20240614)
    batch = [rng.uniform(-np.pi, np.pi, (count, n)), rng.uniform(-3, 3, (count, n)),
             rng.uniform(-np.pi, np.pi, (count, n)), rng.uniform(-3, 3, (count, n)),
             rng.uniform(-10, 10, (count, n))]
    gains = [rng.uniform(0.5, 100.0, n), rng.uniform(0.5, 50.0, n)]
    loop = [tuple(a[i] for a in batch) + tuple(gains) for i in range(min(args.loop, count))]

    # the batch is the single-state calls, state by state; Pinocchio computes the same torque
    tau = m.pdplus_linear(*batch, *gains)
    assert tau.shape == (count, n)
    for i, state in enumerate(loop):
        single = m.pdplus_linear(*state)
        assert np.array_equal(tau[i], single) or (
            np.max(np.abs(tau[i] - single)) <= 1e-15 * np.max(np.abs(single))), i
    if pinocchio is not None:
        worst = max(float(np.max(np.abs(pinocchio(*s) - tau[i])) / np.max(np.abs(tau[i])))
                    for i, s in enumerate(loop))
        if worst > AGREEMENT:
            print(f"Pinocchio's torque differs by {worst:.1e}: left out", file=sys.stderr)
            pinocchio = None

    chunks = [m._CHUNK] + [int(c) for c in args.chunks.split(",") if c]
    single_calls = [loop[0]] * max(len(loop), 200)

    def batch_call(chunk: int):
        def run():
            m._CHUNK = chunk
            m.pdplus_linear(*batch, *gains)

        return lambda: tuple(t / count for t in timed(run, [()]))

    rows = {f"batch, _CHUNK = {chunk}": batch_call(chunk) for chunk in chunks}
    arguments = {"q": batch[0], "dq": batch[1], "tau": batch[4]}

    def kernel_call(function, inputs: list):
        return lambda: tuple(t / count for t in timed(function, [tuple(inputs)]))

    for kernel, names in MODEL_KERNELS.items():
        rows[f"batch {kernel}"] = kernel_call(getattr(m, kernel), [arguments[k] for k in names])
    rows["loop of single-state calls"] = lambda: timed(m.pdplus_linear, loop)
    if pinocchio is not None:
        rows["loop of Pinocchio (Python bindings)"] = lambda: timed(pinocchio, loop)
    rows["single state, this module"] = lambda: timed(m.pdplus_linear, single_calls)
    if baseline is not None:
        rows["single state, --baseline"] = lambda: timed(baseline.pdplus_linear, single_calls)
    times: dict[str, list[tuple[float, float]]] = {label: [] for label in rows}
    labels = list(rows)
    for repeat in range(args.repeats):
        # each repeat in another order, so that no row always follows the same one
        for label in labels[repeat % len(labels) :] + labels[: repeat % len(labels)]:
            times[label].append(rows[label]())
    m._CHUNK = chunks[0]

    def median(label: str, which: int) -> float:
        return statistics.median(t[which] for t in times[label]) * 1e6

    loop_label = "loop of single-state calls"
    print(f"{path.stem} pdplus_linear, batch of {count} states, loops of {len(loop)} states, "
          f"median of {args.repeats} interleaved repeats (Python {sys.version.split()[0]}, "
          f"numpy {np.__version__})")
    print(f"{'method':<40} {'wall us/state':>14} {'CPU us/state':>13} {'x loop (CPU)':>13}")
    for label in labels:
        other = label.removeprefix("batch ") in MODEL_KERNELS  # not pdplus_linear: no loop ratio
        times_loop = "–" if other else f"{median(loop_label, 1) / median(label, 1):.1f}"
        print(f"{label:<40} {median(label, 0):>14.3f} {median(label, 1):>13.3f} "
              f"{times_loop:>13}")
    if baseline is not None:
        ratio = statistics.median(
            a[1] / b[1] for a, b in zip(times["single state, this module"],
                                       times["single state, --baseline"], strict=True))
        print(f"single state, this module / --baseline: {ratio:.3f} (median of per-repeat "
              "CPU-time ratios)")
    batch_median = median(labels[0], 1)  # CPU: on a shared machine wall time counts the others
    print(f"target: batch pdplus_linear <= {TARGET} us per state, CPU time "
          f"({'met' if batch_median <= TARGET else 'NOT met'}: {batch_median:.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
