"""The long fuzz run: 10,000+ seeded spec mutants through `pdcodegen derive`, with a watchdog.

python bench/fuzz_specs.py [--count 10000] [--start 0] [--timeout 30] [--full 20] [--json FILE]
                           [--urdf]

Mutants come from `tests/spec_mutator.py` (the fuzz test's, seeds 0 ... count-1; with `--urdf`
its URDF mutants, alone or through a spec) and run in a
worker process through the CLI's own `main`, loading and validation as `pdcodegen derive`
does them, with the derivation stubbed (`load_only`); `--full N` also runs N valid mutants of
onelink / twolink through the whole `pdcodegen prove`. The parent kills a worker whose mutant
runs past `--timeout` seconds (counted as a run over the bound) and goes on with the next seed;
workers run under a 4 GiB address-space limit, so a memory blow-up ends as an error, not a
swapped machine. Reported: exit statuses, tracebacks (must be 0), internal errors (status 3),
status-2 answers that are not one line, longer than 300 characters, naming no input file or that
wrote output, runs over the bound, run times,
peak memory of the workers (getrusage), and the most frequent rejections. The result is in
docs/hardening.md.
"""

from __future__ import annotations

import argparse
import collections
import json
import re
import resource
import selectors
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
MEMORY_LIMIT = 4 << 30  # address space of a worker, bytes


def _worker(start: int, stop: int, full: list[int], urdf: bool = False) -> None:
    """Run seeds start..stop-1 (and the `full` seeds through the real prove), one JSON line each;
    `urdf`: URDF mutants (`spec_mutator.urdf_mutant`) instead of spec mutants."""
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    from spec_mutator import load_only, mutant, run_cli, urdf_mutant, write, write_urdf_mutant

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)

        def one(seed: int, command: str, stub: bool) -> None:
            if urdf and stub:
                m = urdf_mutant(seed)
                spec = write_urdf_mutant(m, folder)
            else:
                m = mutant(seed)
                spec = write(m, folder)
            out = folder / f"out{seed}"
            argv = [command, str(spec), "-o", str(out), "--quiet"]
            if stub:
                with load_only():
                    status, err, seconds = run_cli(argv)
            else:
                status, err, seconds = run_cli(argv)
            wrote = out.exists() and any(p.is_file() for p in out.rglob("*"))
            record = {
                "seed": seed,
                "command": command if not stub else "derive (load only)",
                "base": m.base,
                "mutations": m.mutations,
                "status": status,
                "lines": len(err.splitlines()),
                "traceback": "Traceback" in err,
                "wrote": wrote,
                "seconds": seconds,
                "message": err.strip()[:400],
                "length": len(err.rstrip("\n")),
                "names_file": spec.name in err or out.name in err or ".urdf" in err,
                "maxrss_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
            }
            print(json.dumps(record), flush=True)
            for path in folder.glob(f"fuzz_{seed}.*"):
                path.unlink()
            if out.exists():
                subprocess.run(["rm", "-rf", str(out)], check=False)

        for seed in range(start, stop):
            one(seed, "derive", stub=True)
        for seed in full:
            one(seed, "prove", stub=False)


def _valid_small(count: int) -> list[int]:
    """Seeds (from 1,000,000 on) of valid onelink / twolink mutants, for the full runs."""
    from spec_mutator import mutant, write

    from pdcodegen.errors import SpecError
    from pdcodegen.spec import load_spec

    seeds = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(1_000_000, 1_100_000):
            if len(seeds) == count:
                break
            m = mutant(seed)
            if m.base not in ("onelink", "twolink"):
                continue
            spec = write(m, Path(tmp))
            try:
                load_spec(spec).require_values("code generation")
                seeds.append(seed)
            except SpecError:
                pass
    return seeds


def _run(seeds: list[int], full: list[int], timeout: float, full_timeout: float, urdf: bool):
    """Feed seeds to workers; yields records, and a record with status "timeout" for a hang."""
    queue = [("load", s) for s in seeds] + [("full", s) for s in full]
    position = 0
    while position < len(queue):
        loads = [s for kind, s in queue[position:] if kind == "load"]
        fulls = [s for kind, s in queue[position:] if kind == "full"]
        start, stop = (loads[0], loads[-1] + 1) if loads else (0, 0)
        worker = subprocess.Popen(
            [sys.executable, __file__, *(["--urdf"] if urdf else []), "--worker", str(start),
             str(stop), *map(str, fulls)],  # fmt: skip
            stdout=subprocess.PIPE,
            text=True,
            cwd=ROOT,
        )
        selector = selectors.DefaultSelector()
        selector.register(worker.stdout, selectors.EVENT_READ)
        while position < len(queue):
            kind, seed = queue[position]
            bound = timeout if kind == "load" else full_timeout
            if not selector.select(bound):
                worker.kill()
                worker.wait()
                yield {"seed": seed, "status": "timeout", "seconds": bound, "kind": kind}
                position += 1
                break
            line = worker.stdout.readline()
            if not line:  # the worker died (a crash of the interpreter itself)
                worker.wait()
                yield {"seed": seed, "status": f"worker died ({worker.returncode})", "kind": kind}
                position += 1
                break
            record = json.loads(line)
            record["kind"] = kind
            yield record
            position += 1
        else:
            worker.wait()
        selector.close()
        worker.stdout.close()


def _category(message: str) -> str:
    # "pdcodegen: error: FILE: FIELD: PROBLEM" -> PROBLEM with numbers and quoted text generalised
    problem = message.split(": ", 3)[-1]
    problem = re.sub(r"'[^']*'|\"[^\"]*\"", "'…'", problem)
    problem = re.sub(r"\d+(\.\d+)?(e[+-]?\d+)?", "N", problem)
    return problem[:80]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=10_000, help="mutants (default 10000)")
    parser.add_argument("--start", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--timeout", type=float, default=30.0, help="seconds per mutant")
    parser.add_argument("--full", type=int, default=0, help="valid small mutants to prove")
    parser.add_argument("--json", type=Path, help="write every record to this file")
    parser.add_argument("--urdf", action="store_true", help="URDF mutants instead of specs")
    parser.add_argument("--worker", nargs="+", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        _worker(args.worker[0], args.worker[1], args.worker[2:], urdf=args.urdf)
        return 0

    began = time.perf_counter()
    full = _valid_small(args.full) if args.full else []
    records = list(
        _run(list(range(args.start, args.start + args.count)), full, args.timeout, 300.0,
             args.urdf)  # fmt: skip
    )
    elapsed = time.perf_counter() - began
    peak_kib = max(
        [resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss]
        + [r.get("maxrss_kib", 0) for r in records]
    )
    statuses = collections.Counter(str(r["status"]) for r in records)
    tracebacks = [r for r in records if r.get("traceback")]
    internal = [r for r in records if r["status"] == 3]
    odd = [r for r in records if r["status"] not in (0, 1, 2, 3)]  # timeouts, dead workers
    not_one_line = [r for r in records if r["status"] == 2 and r["lines"] != 1]
    wrote = [r for r in records if r["status"] == 2 and r["wrote"]]
    too_long = [r for r in records if r["status"] == 2 and r["length"] > 300]
    unnamed = [r for r in records if r["status"] == 2 and not r["names_file"]]
    over = [r for r in records if r.get("seconds", 0) > args.timeout or r["status"] == "timeout"]
    times = sorted(r["seconds"] for r in records if isinstance(r["status"], int))
    reasons = collections.Counter(
        _category(r["message"]) for r in records if r["status"] == 2 and r["kind"] == "load"
    )

    loads = sum(r["kind"] == "load" for r in records)
    print(f"fuzz_specs: {loads} mutants (seeds {args.start}..{args.start + args.count - 1})")
    print(f"  + {len(full)} valid onelink/twolink mutants through the whole `pdcodegen prove`")
    print(f"  exit statuses: {dict(sorted(statuses.items()))}")
    print(f"  tracebacks: {len(tracebacks)}; internal errors (status 3): {len(internal)}")
    print(
        f"  status 2 not on one line: {len(not_one_line)}; status 2 that wrote output: {len(wrote)}"
    )
    print(
        f"  status 2 longer than 300 characters: {len(too_long)}; naming no input: {len(unnamed)}"
    )
    print(f"  runs over {args.timeout:g} s: {len(over)}; other failures: {len(odd)}")
    if times:
        p99 = times[min(len(times) - 1, int(len(times) * 0.99))]
        print(
            f"  seconds per run: median {statistics.median(times):.3f}, 99th percentile "
            f"{p99:.3f}, max {times[-1]:.3f}"
        )
    print(f"  peak memory (max RSS of a worker): {peak_kib / 1024:.0f} MiB")
    print(f"  total time: {elapsed:.0f} s")
    print("  most frequent rejections:")
    for reason, n in reasons.most_common(12):
        print(f"    {n:5d}  {reason}")
    for r in (tracebacks + internal + odd + not_one_line + wrote + over + too_long + unnamed)[:20]:
        print(f"  FAIL seed {r['seed']}: {r['status']} {r.get('mutations')} {r.get('message')}")
    if args.json:
        args.json.write_text(json.dumps(records, indent=1) + "\n")
    bad = tracebacks or internal or odd or not_one_line or wrote or over or too_long or unnamed
    return 1 if bad or peak_kib > (1 << 20) else 0


if __name__ == "__main__":
    sys.exit(main())
