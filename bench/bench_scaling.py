"""How `pdcodegen derive` and the generated C scale with the number of joints (a Markdown table).

Robots: random standard-DH arms of tests/random_arms.py with n = 2..7 joints (seed n: the same arm
every run; arbitrary angles, revolute and prismatic joints, full inertia tensors) and a random
planar arm with 12 revolute links (seed 12). Per robot:
- derive wall / CPU: seconds of the whole CLI, `pdcodegen derive SPEC -o TMP --quiet` (a
  subprocess; CPU = user + system of it and its children), or "timeout" after --timeout s (the
  C columns then come from the code generator run alone, without the proofs, unless
  --no-fallback; the notes column says so);
- C lines: lines of the generated <name>.c + <name>.h; gcc s: seconds to compile <name>.c
  (gcc -O2, --compile-timeout);
- C ns/call: `<name>_pdplus_linear`, gcc -O2 -DNDEBUG (no -march), timed in a small C driver
  over a table of 1024 random states (as bench/handwritten/bench_driver.c), process CPU time,
  median of repeats;
- with --pinocchio: Pinocchio C++'s exact PD+ torque in the same binary as the generated law,
  interleaved, and the ratio generated / Pinocchio (bench/bench_pinocchio.py).

python bench/bench_scaling.py [--sizes N ...] [--planar-links N] [--timeout S] [--repeats N]
                              [--calls N] [--pinocchio] [--keep DIR] [--no-fallback]
                              [--compile-timeout S]
"""

from __future__ import annotations

import argparse
import signal
import statistics
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import bench_pinocchio as bp  # bench/ is sys.path[0] when run as a script

ROOT = bp.ROOT
sys.path.insert(0, str(ROOT / "tests"))

from random_arms import random_dh_arm, random_planar_arm  # noqa: E402

DRIVER = r"""
/* ns per call of pdplus_generated (the glue unit), one line per repeat */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef void (*pdplus_law)(const double *, const double *, const double *, const double *,
                           const double *, const double *, const double *, double *);
extern const int pdplus_ndof;
extern const pdplus_law pdplus_generated;

#define STATES 1024

static double now_ns(void) /* process CPU time: a busy shared machine's waits do not count */
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static double run(const double *input, long calls, double *tau, double *checksum)
{
    const int n = pdplus_ndof;
    double sum = 0.0;
    long i;
    int j;
    const double start = now_ns();
    for (i = 0; i < calls; ++i) {
        const double *x = input + (size_t)(i % STATES) * 7 * n;
        pdplus_generated(x, x + n, x + 2 * n, x + 3 * n, x + 4 * n, x + 5 * n, x + 6 * n, tau);
        for (j = 0; j < n; ++j)
            sum += tau[j];
    }
    *checksum += sum;
    return (now_ns() - start) / (double)calls;
}

int main(int argc, char **argv)
{
    const int repeats = argc > 1 ? atoi(argv[1]) : 11;
    const long calls = argc > 2 ? atol(argv[2]) : 100000;
    const int n = pdplus_ndof;
    double *input = malloc(sizeof(double) * STATES * 7 * n);
    double *tau = malloc(sizeof(double) * n);
    double checksum = 0.0;
    unsigned long seed = 12345;
    int k, r;

    if (!input || !tau)
        return 1;
    /* the LCG of bench/handwritten/bench_driver.c; gains (argument >= 5) in [1, 100] */
    for (k = 0; k < STATES * 7 * n; ++k) {
        const int argument = (k / n) % 7;
        double u;
        seed = seed * 6364136223846793005UL + 1442695040888963407UL;
        u = (double)(seed >> 11) / 9007199254740992.0;
        input[k] = argument >= 5 ? 1.0 + 99.0 * u : 6.0 * u - 3.0;
    }
    run(input, calls / 4, tau, &checksum); /* warm-up */
    for (r = 0; r < repeats; ++r)
        printf("%.3f\n", run(input, calls, tau, &checksum));
    fprintf(stderr, "checksum %g\n", checksum);
    free(input);
    free(tau);
    return checksum == checksum ? 0 : 3; /* NaN torques: fail */
}
"""


@dataclass
class Row:
    name: str
    ndof: int
    joints: str  # R / P per joint
    wall: float | None = None  # None: timed out
    cpu: float | None = None
    lines: int | None = None
    gcc: float | None = None  # seconds to compile <name>.c
    c_ns: float | None = None
    pinocchio_ns: float | None = None
    ratio: float | None = None
    notes: list[str] = field(default_factory=list)


def time_c(objects: list[str], work: Path, repeats: int, calls: int) -> float:
    """Median ns/call of the generated law (`objects`: bench_pinocchio.compile_generated) in
    the C driver DRIVER (gcc, bench_pinocchio.CFLAGS)."""
    (work / "driver.c").write_text(DRIVER)
    binary = work / "driver"
    subprocess.run(
        ["gcc", *bp.CFLAGS, *objects, str(work / "driver.c"), "-o", str(binary), "-lm"],
        check=True,
    )
    out = subprocess.run(
        [str(binary), str(repeats), str(calls)], check=True, capture_output=True, text=True
    ).stdout
    return statistics.median(float(line) for line in out.split())


def robots(sizes: list[int], planar_links: int) -> list[tuple[str, str]]:
    """(file name, spec text) of every robot of the table."""
    specs = [(f"random_dh_{n}_{n}.yaml", random_dh_arm(n, n)) for n in sizes]
    if planar_links > 0:
        specs.append(
            (
                f"random_planar_{planar_links}_{planar_links}.yaml",
                random_planar_arm(planar_links, planar_links),
            )
        )
    return specs


def _cell(value: float | None, digits: int, timeout: bool = False) -> str:
    if value is None:
        return "timeout" if timeout else "–"
    return f"{value:.{digits}f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--sizes",
        type=int,
        nargs="*",
        default=[2, 3, 4, 5, 6, 7],
        metavar="N",
        help="joints of the random DH arms (default 2 3 4 5 6 7)",
    )
    parser.add_argument(
        "--planar-links",
        type=int,
        default=12,
        metavar="N",
        help="links of the random planar arm (default 12; 0: none)",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=600.0,
        help="seconds allowed per derive (default 600), then 'timeout'",
    )
    parser.add_argument("--repeats", type=int, default=11, help="timing repeats (default 11)")
    parser.add_argument(
        "--calls", type=int, default=100_000, help="calls per timing repeat (default 1e5)"
    )
    parser.add_argument(
        "--pinocchio",
        action="store_true",
        help="also time Pinocchio's PD+ torque side by side (bench_pinocchio.py)",
    )
    parser.add_argument(
        "--keep",
        type=Path,
        metavar="DIR",
        help="write the specs and generated code to DIR (default: a temp dir)",
    )
    parser.add_argument(
        "--compile-timeout",
        type=float,
        default=1800.0,
        help="seconds allowed for gcc on the generated <name>.c (default 1800)",
    )
    parser.add_argument(
        "--no-fallback",
        action="store_true",
        help="after a derive timeout leave the C columns empty (default: generate the code "
        "without the proofs, to measure it anyway)",
    )
    args = parser.parse_args(argv)
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # ends a running derive too

    tools = obj = None
    if args.pinocchio:
        tools = bp.find_toolchain()
        obj = bp.bench_object(tools)
    print(
        f"`pdcodegen derive` and the generated C by number of joints ({bp.revision()}; "
        f"{bp._compiler('gcc')}, {' '.join(bp.CFLAGS)}, no -march). Robots: "
        "tests/random_arms.py, `random_dh_arm(seed=n, n)` and "
        f"`random_planar_arm(seed={args.planar_links}, {args.planar_links})`; joints R revolute, "
        f"P prismatic. Derive: the whole CLI, --timeout {args.timeout:g} s. C ns/call: "
        f"`<name>_pdplus_linear`, median of {args.repeats} repeats of {args.calls} calls."
    )
    if args.pinocchio:
        print(f"Pinocchio: {tools.describe()}; gen/pin: median ratio within interleaved repeats.")
    print()
    header = ["robot", "n", "joints", "derive wall s", "derive CPU s", "C lines", "gcc s"]
    header.append("C ns/call")
    if args.pinocchio:
        header += ["Pinocchio ns/call", "gen/pin"]
    header.append("notes")
    print("| " + " | ".join(header) + " |")
    print("|" + "|".join(["---", "--:", "---", *["--:"] * (len(header) - 4), "---"]) + "|")

    def emit(r: Row) -> None:
        """Print the row of a finished robot at once (a stopped run keeps what it measured)."""
        timeout = r.wall is None
        cells = [
            f"`{r.name}`",
            str(r.ndof),
            r.joints,
            _cell(r.wall, 1, timeout),
            _cell(r.cpu, 1, timeout),
            "–" if r.lines is None else str(r.lines),
            _cell(r.gcc, 1),
            _cell(r.c_ns, 1),
        ]
        if args.pinocchio:
            cells += [_cell(r.pinocchio_ns, 1), _cell(r.ratio, 3)]
        cells.append("; ".join(r.notes))
        print("| " + " | ".join(cells) + " |", flush=True)

    with tempfile.TemporaryDirectory(prefix="bench_scaling-") as tmp:
        base = args.keep or Path(tmp)
        (base / "specs").mkdir(parents=True, exist_ok=True)
        out = base / "out"
        for filename, text in robots(args.sizes, args.planar_links):
            from pdcodegen.spec import parse_spec

            spec_path = base / "specs" / filename
            spec_path.write_text(text)
            spec = parse_spec(text, str(spec_path))
            joints = "".join("P" if link.joint == "prismatic" else "R" for link in spec.links)
            row = Row(spec.name, spec.ndof, joints)
            print(f"deriving {spec.name} ({joints}) ...", file=sys.stderr, flush=True)
            row.wall, row.cpu, status, err = bp.run_limited(
                bp.derive_command(spec_path, out), args.timeout
            )
            print(
                f"  {row.wall:.1f} s wall, {row.cpu:.1f} s CPU, exit {status}",
                file=sys.stderr,
                flush=True,
            )
            code = out / spec.name
            if status is None:
                row.wall = row.cpu = None
                if args.no_fallback:
                    emit(row)
                    continue
                print("  emit-only ...", file=sys.stderr, flush=True)
                wall, _, status, err = bp.run_limited(bp.emit_only_command(spec_path, out), None)
                row.notes.append(f"C from the code generator alone (no proofs, {wall:.0f} s)")
            elif status == 1:
                row.notes.append("a proof obligation refuted (exit 1)")
            if not (code / f"{spec.name}.c").is_file():
                last = err.splitlines()[-1] if err else ""
                row.notes.append(f"no code (exit {status}: {last})")
                emit(row)
                continue
            row.lines = sum(
                len((code / f"{spec.name}{ext}").read_text().splitlines()) for ext in (".c", ".h")
            )
            work = base / "build" / spec.name
            try:
                objects, row.gcc = bp.compile_generated(code, spec.name, work, args.compile_timeout)
            except bp.BuildError as exc:
                row.notes.append(str(exc))
                emit(row)
                continue
            row.c_ns = time_c(objects, work, args.repeats, args.calls)
            if args.pinocchio:
                result = bp.bench_robot(
                    spec_path, objects, obj, tools, args.repeats, args.calls, work / "pinocchio"
                )
                row.pinocchio_ns = statistics.median(result.pinocchio)
                row.ratio = result.ratio
                if not result.agrees:
                    row.notes.append(f"torques differ from Pinocchio by {result.difference:.1e}")
            emit(row)
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except KeyboardInterrupt:
        print("bench_scaling: interrupted", file=sys.stderr)
        raise SystemExit(130) from None
