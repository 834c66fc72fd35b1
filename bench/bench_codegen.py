"""Cost per call of the generated code, side by side with what it replaces (two-link arm).

- C: generated `twolink_pdplus_linear` vs the hand-written `bench/handwritten/twolink_pdplus.c`,
  both compiled with `gcc -std=c99 -O2`, timed in one process, interleaved (bench_driver.c);
  target: generated within 10 % of hand-written.
- Python: the generated module's `pdplus_linear` vs calling the CasADi Function it was printed
  from; target: the module at least 20x faster.

python bench/bench_codegen.py [--repeats N] [--calls N]
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import subprocess
import sys
import tempfile
import timeit
from pathlib import Path

import numpy as np

from pdcodegen.control.laws import build_control_laws
from pdcodegen.emit import emit_code
from pdcodegen.kernels import build_kernels
from pdcodegen.model.closed_form import derive
from pdcodegen.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
HANDWRITTEN = Path(__file__).resolve().parent / "handwritten"
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]


def bench_c(folder: Path, repeats: int, calls: int) -> tuple[list[float], list[float], float]:
    """(generated ns/call per repeat, hand-written ns/call per repeat, largest difference)."""
    driver = folder / "bench_driver"
    compile_ = ["gcc", *CFLAGS, f"-I{folder}", f"-I{HANDWRITTEN}", str(folder / "twolink.c"),
                str(HANDWRITTEN / "twolink_pdplus.c"), str(HANDWRITTEN / "bench_driver.c"),
                "-o", str(driver), "-lm"]
    subprocess.run(compile_, check=True)
    out = subprocess.run([str(driver), str(repeats), str(calls)], check=True, capture_output=True,
                         text=True).stdout.splitlines()
    pairs = [tuple(map(float, line.split())) for line in out if not line.startswith("difference")]
    difference = float(out[-1].split()[1])
    return [g for g, _ in pairs], [h for _, h in pairs], difference


def bench_python(folder: Path, laws, repeats: int, number: int) -> tuple[list[float], list[float]]:
    """(module us/call per repeat, CasADi Function us/call per repeat), interleaved."""
    spec = importlib.util.spec_from_file_location("twolink_generated", folder / "twolink.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    function = next(k.function for k in build_kernels(laws) if k.name == "pdplus_linear")
    rng = np.random.default_rng(1)
    args = [rng.uniform(-3, 3, 2) for _ in range(5)] + [rng.uniform(1, 100, 2) for _ in range(2)]
    generated = np.asarray(module.pdplus_linear(*args))
    reference = np.asarray(function(*args)).ravel()
    assert np.allclose(generated, reference, rtol=1e-12, atol=0), (generated, reference)
    ours, theirs = [], []
    slow = max(number // 20, 1)  # the CasADi call is ~30x slower: fewer calls, similar time
    for _ in range(repeats):
        ours.append(timeit.timeit(lambda: module.pdplus_linear(*args), number=number) / number)
        theirs.append(timeit.timeit(lambda: function(*args), number=slow) / slow)
    return [t * 1e6 for t in ours], [t * 1e6 for t in theirs]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21, help="interleaved repeats (default 21)")
    parser.add_argument("--calls", type=int, default=2_000_000,
                        help="C calls per repeat (default 2e6); Python makes calls/100")
    args = parser.parse_args(argv)

    laws = build_control_laws(derive(load_spec(ROOT / "derive" / "twolink.yaml")))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, text in emit_code(laws).items():
            (folder / name).write_text(text, encoding="utf-8")
        c_gen, c_hand, difference = bench_c(folder, args.repeats, args.calls)
        py_gen, py_casadi = bench_python(folder, laws, args.repeats, max(args.calls // 100, 20))

    g, h = statistics.median(c_gen), statistics.median(c_hand)
    p, c = statistics.median(py_gen), statistics.median(py_casadi)
    # ratios per repeat, then their median: each pair ran back to back, so a busy machine
    # slows both members of a pair rather than skewing the comparison
    c_ratio = statistics.median(a / b for a, b in zip(c_gen, c_hand, strict=True))
    py_ratio = statistics.median(b / a for a, b in zip(py_gen, py_casadi, strict=True))
    print(f"twolink pdplus_linear, median of {args.repeats} interleaved repeats "
          f"(gcc -O2; Python {sys.version.split()[0]})")
    print(f"{'implementation':<44} {'per call':>12} {'ratio':>22}")
    print(f"{'C, generated (twolink_pdplus_linear)':<44} {g:>9.1f} ns {c_ratio:>12.3f} x hand")
    print(f"{'C, hand-written (bench/handwritten)':<44} {h:>9.1f} ns {1:>12.3f} x hand")
    print(f"{'Python, generated module (twolink.py)':<44} {p:>9.2f} us {py_ratio:>12.1f} x faster")
    print(f"{'Python, calling the CasADi Function':<44} {c:>9.2f} us {1:>12.1f} x faster")
    print(f"generated vs hand-written C results: largest relative difference {difference:.1e}")
    print("ratios: median over repeats of the ratio within each interleaved pair; ratio of the "
          f"fastest repeats (noise only adds time): C {min(c_gen) / min(c_hand):.3f}, "
          f"Python {min(py_casadi) / min(py_gen):.1f}")
    print(f"targets: C within 10 % of hand-written ({'met' if c_ratio <= 1.1 else 'NOT met'}); "
          f"Python >= 20x faster than CasADi ({'met' if py_ratio >= 20 else 'NOT met'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
