"""CPU time of `pdcodegen simulate` of the PUMA 560 with an empty cache and with a warm one.

Run: python bench/bench_simulate_cache.py [--repeats N] [--t-final S] [--controller C]

Each repeat starts from an empty cache folder (PDCODEGEN_CACHE_DIR in a temporary folder) and
runs the CLI as a user would, in a subprocess, three times:

1. cold: derive, emit, compile, simulate, draw; fills the cache;
2. warm: the same command again: code, compiled C and figures from the cache;
3. warm kernels only: the figure entries removed first, so the figures are drawn again.

CPU time is user + system of the command and its children (the C compiler), from
`getrusage(RUSAGE_CHILDREN)`. The spec is derive/puma560.yaml copied with a short t_final
(default 0.1 s), so the simulation itself is small next to derivation and compilation. The
acceptance of issue 13: warm <= 20 % of cold. Every warm run's files are checked to be
byte-identical to the cold run's, and each warm run must report its cache hit (a run whose
pdcodegen sources change meanwhile misses, by design, and is repeated).
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HIT = "from the cache"


def _cpu_of(command: list[str], env: dict) -> tuple[float, str]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=1200)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"failed ({done.returncode}): {' '.join(command)}\n{done.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, done.stderr


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--t-final", type=float, default=0.1, help="simulated seconds")
    parser.add_argument("--controller", default="linear", choices=("linear", "nonlinear"))
    args = parser.parse_args()
    times: dict[str, list[float]] = {"cold": [], "warm": [], "warm, figures drawn": []}
    with tempfile.TemporaryDirectory(prefix="bench-cache-") as tmp:
        tmp = Path(tmp)
        text = (ROOT / "derive" / "puma560.yaml").read_text()
        if "t_final: 10" not in text:
            sys.exit("derive/puma560.yaml: no `t_final: 10` to shorten")
        spec = tmp / "puma560.yaml"
        spec.write_text(text.replace("t_final: 10", f"t_final: {args.t_final:g}"))
        for repeat in range(args.repeats):
            cache = tmp / f"cache{repeat}"
            env = {**os.environ, "PDCODEGEN_CACHE_DIR": str(cache)}

            def run(label: str, out: Path, env=env) -> str:
                command = [sys.executable, "-m", "pdcodegen", "simulate", str(spec)]
                command += ["--controller", args.controller, "-o", str(out)]
                cpu, stderr = _cpu_of(command, env)
                times[label].append(cpu)
                return stderr

            run("cold", tmp / f"cold{repeat}")
            for label in ("warm", "warm, figures drawn"):
                for _attempt in range(3):
                    if label == "warm, figures drawn":
                        for entry in cache.glob("figures-*"):
                            shutil.rmtree(entry)
                    out = tmp / f"{label.split(',')[0]}{repeat}"
                    if HIT in run(label, out):
                        break
                    times[label].pop()  # the sources changed under us: a miss, measure again
                    shutil.rmtree(out)
                else:
                    sys.exit(f"{label}: no cache hit in three attempts")
                cold_files = _files(tmp / f"cold{repeat}" / "puma560" / args.controller)
                warm_files = _files(out / "puma560" / args.controller)
                if cold_files != warm_files:
                    sys.exit(f"{label}: the cached run wrote other files than the cold run")
    cold = statistics.median(times["cold"])
    print(
        f"pdcodegen simulate puma560 (t_final {args.t_final:g} s) --controller {args.controller}, "
        f"{args.repeats} repeats, CPU time (user + system, with the compiler)"
    )
    for label, values in times.items():
        median = statistics.median(values)
        shown = ", ".join(f"{v:.2f}" for v in values)
        print(f"  {label:<22} median {median:6.2f} s  ({shown})  {median / cold:6.1%} of cold")
    verdict = "meets" if statistics.median(times["warm"]) <= 0.2 * cold else "MISSES"
    print(f"warm <= 20 % of cold: {verdict} the acceptance of issue 13")


if __name__ == "__main__":
    main()
