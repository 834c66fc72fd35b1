"""pdcodegen's generated C against Pinocchio's own algorithms run on CasADi SX and code-generated.

The peer a user would compare with: what `pinocchio.casadi` + `casadi.Function.generate` gives,
built in C++ through pinocchio/autodiff/casadi.hpp (bench/pinocchio/casadi_peer.cpp; the `pin`
wheel has no pinocchio.casadi): crba, computeCoriolisMatrix, computeGeneralizedGravity, aba and
the PD+ torque (two RNEA passes or crba + Coriolis + gravity, whichever has fewer instructions).
Per robot:
- the generated code: `pdcodegen derive SPEC` (or DIR/<name>/ with --generated DIR when it is
  there), its five kernels' CasADi Functions counted in-process (the kernel stage,
  `build_kernels`);
- the peer: the robot's Pinocchio model (tests/pinocchio_models.py, or Pinocchio's own URDF
  loader for a URDF spec) handed to casadi_peer as Model.saveToBinary, which writes peer.c;
- both compiled with the same gcc flags (bench_pinocchio.CFLAGS: -std=c99 -O2 -DNDEBUG, no
  -march) into one binary (bench/pinocchio/casadi_peer_timing.c), which first checks that both
  sides agree on 1024 random states (largest norm-wise relative difference <= 1e-9; otherwise
  the row says so and gives no ratio), then times them interleaved on the process CPU-time
  clock. ns/call: median over repeats; ratio: median over repeats of generated / peer within
  each repeat.
Operation counts: CasADi `n_instructions` of both Functions (inputs, outputs and constants
included), and `ops` without those (the arithmetic and the sin/cos).

Prints a Markdown table (docs/scaling.md has the last one, with the machine and the date).

python bench/bench_casadi_peer.py [--repeats N] [--calls N] [--random N:SEED ...]
                                  [--generated DIR] [SPEC ...]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import bench_pinocchio as bp  # bench/ is sys.path[0] when run as a script

ROOT = bp.ROOT
GENERATOR_CPP = Path(__file__).resolve().parent / "pinocchio" / "casadi_peer.cpp"
TIMING_C = Path(__file__).resolve().parent / "pinocchio" / "casadi_peer_timing.c"
# the order of casadi_peer_timing.c's KERNELS: (kernel, C arguments in the harness's `in`)
KERNELS = ("mass_matrix", "coriolis_matrix", "gravity", "forward_dynamics", "pdplus_linear")
ARITY = {"mass_matrix": 1, "coriolis_matrix": 2, "gravity": 1, "forward_dynamics": 3,
         "pdplus_linear": 7}  # fmt: skip
SHORT = {"mass_matrix": "M", "coriolis_matrix": "C", "gravity": "G", "forward_dynamics": "FD",
         "pdplus_linear": "PD+"}  # fmt: skip
# the generator only builds graphs: its own speed does not matter, its compile time does
GENERATOR_OPT = ["-O1"]
DEFAULT_SPECS = ("panda.yaml", "kinova_gen3.yaml", "puma560.yaml", "ur5e.yaml")
DEFAULT_RANDOM = ("7:7", "7:16", "7:17")


def casadi_dir() -> Path:
    import casadi

    return Path(casadi.__file__).parent


def generator_binary(tools: bp.Toolchain) -> Path:
    """casadi_peer.cpp compiled and linked against CasADi's libcasadi.so (minutes on a busy
    machine: Pinocchio's templates on SX), cached by content."""
    lib = casadi_dir()
    flags = [
        "-std=c++17",
        *GENERATOR_OPT,
        *bp.PINOCCHIO_DEFINES,
        "-isystem", str(tools.prefix / "include"),
        "-isystem", str(lib / "include"),
        "-isystem", str(tools.eigen),
    ]  # fmt: skip
    libs = [
        f"-L{lib}", f"-Wl,-rpath,{lib}", "-lcasadi",
        f"-L{tools.prefix / 'lib'}", f"-Wl,-rpath,{tools.prefix / 'lib'}", "-lboost_serialization",
    ]  # fmt: skip
    key = hashlib.sha256(
        "\0".join([GENERATOR_CPP.read_text(), bp._compiler("g++"), *flags, *libs]).encode()
    ).hexdigest()[:16]
    cache = Path(tempfile.gettempdir()) / f"pdcodegen-bench-{os.getuid()}"
    cache.mkdir(parents=True, exist_ok=True)
    binary = cache / f"casadi_peer-{key}"
    if not binary.is_file():
        print(
            f"compiling {GENERATOR_CPP.relative_to(ROOT)} (Pinocchio on casadi::SX, minutes) ...",
            file=sys.stderr,
            flush=True,
        )
        partial = binary.with_suffix(f".{os.getpid()}.tmp")
        subprocess.run(["g++", *flags, str(GENERATOR_CPP), "-o", str(partial), *libs], check=True)
        partial.replace(binary)
    return binary


@dataclass
class Row:
    name: str
    ndof: int
    how: str
    pd_form: str = ""
    check: dict = field(default_factory=dict)  # kernel -> largest relative difference
    generated: dict = field(default_factory=dict)  # kernel -> ns/call per repeat
    peer: dict = field(default_factory=dict)
    instructions: dict = field(default_factory=dict)  # kernel -> (generated, peer)
    ops: dict = field(default_factory=dict)
    error: str = ""

    def ratio(self, kernel: str) -> float:
        pairs = zip(self.generated[kernel], self.peer[kernel], strict=True)
        return statistics.median(g / p for g, p in pairs)

    def agrees(self, kernel: str) -> bool:
        return self.check.get(kernel, float("inf")) <= bp.AGREEMENT


def operations(function) -> int:
    """Instructions of a CasADi Function that compute: not inputs, outputs or constants."""
    import casadi as ca

    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER}
    return sum(function.instruction_id(k) not in skip for k in range(function.n_instructions()))


def generated_functions(spec_path: Path) -> dict:
    """kernel -> the CasADi Function pdcodegen emits it from (the kernel stage, no proofs)."""
    from pdcodegen.control.laws import build_control_laws
    from pdcodegen.kernels import build_kernels
    from pdcodegen.model import build_model
    from pdcodegen.spec import load_spec

    kernels = build_kernels(build_control_laws(build_model(load_spec(spec_path))))
    return {k: kernels.by_name(k).function for k in KERNELS}


GLUE_HEAD = """\
#include "{name}.h"
#include "peer.h"
typedef void (*bench_kernel)(const double *const *in, double *out);
const int bench_ndof = {macro}_NDOF;
const int bench_kernels = {count};
"""
GENERATED_WRAPPER = """\
static void generated_{kernel}(const double *const *in, double *out)
{{
    {name}_{kernel}({args}, out);
}}
"""
PEER_WRAPPER = """\
static casadi_int peer_{kernel}_iw[{iw} + 1];
static casadi_real peer_{kernel}_w[{w} + 1];
static void wrap_peer_{kernel}(const double *const *in, double *out)
{{
    const casadi_real *arg[{sz_arg}];
    casadi_real *res[{sz_res}];
    int i;
    for (i = 0; i < {arity}; ++i)
        arg[i] = in[i];
    res[0] = out;
    peer_{kernel}(arg, res, peer_{kernel}_iw, peer_{kernel}_w, 0);
}}
"""


def glue_source(name: str, sizes: dict) -> str:
    """The glue unit of casadi_peer_timing.c for robot `name` (`sizes`: kernel -> the peer
    Function's sz_arg, sz_res, sz_iw, sz_w)."""
    parts = [GLUE_HEAD.format(name=name, macro=name.upper(), count=len(KERNELS))]
    for kernel in KERNELS:
        arity = ARITY[kernel]
        sz_arg, sz_res, iw, w = sizes[kernel]
        args = ", ".join(f"in[{i}]" for i in range(arity))
        parts.append(GENERATED_WRAPPER.format(name=name, kernel=kernel, args=args))
        parts.append(
            PEER_WRAPPER.format(
                kernel=kernel, iw=iw, w=w, sz_arg=max(sz_arg, arity), sz_res=max(sz_res, 1),
                arity=arity,
            )
        )  # fmt: skip
    for side, prefix in (("generated", "generated_"), ("peer", "wrap_peer_")):
        entries = ", ".join(f"{prefix}{k}" for k in KERNELS)
        parts.append(f"const bench_kernel bench_{side}[] = {{{entries}}};\n")
    return "\n".join(parts)


def gcc(source: Path, target: Path, includes: list[Path]) -> None:
    command = ["gcc", *bp.CFLAGS, *[f"-I{i}" for i in includes], "-c", str(source)]
    subprocess.run([*command, "-o", str(target)], check=True)


def bench_robot(spec_path: Path, args, generator: Path, work: Path) -> Row:
    import casadi as ca

    from pdcodegen.spec import load_spec

    spec = load_spec(spec_path)
    work.mkdir(parents=True, exist_ok=True)
    given = args.generated / spec.name if args.generated else None
    if given is not None and (given / f"{spec.name}.c").is_file():
        code, how = given, f"code from {args.generated}"
    else:
        print(f"deriving {spec.name} ...", file=sys.stderr, flush=True)
        code, how = bp.generate_code(spec_path, spec.name, work / "out", None, False)
    row = Row(spec.name, spec.ndof, how)
    if code is None:
        row.error = how
        return row
    model_file = work / "model.bin"
    try:
        model = bp.reference_model(spec)
    except SystemExit as exc:  # what the peer cannot express (friction): this row says so
        row.error = str(exc)
        return row
    model.saveToBinary(str(model_file))
    peer = work / "peer"
    peer.mkdir(exist_ok=True)
    out = subprocess.run(
        [str(generator), str(model_file), str(peer) + "/"],
        check=True, capture_output=True, text=True,
    ).stdout.splitlines()  # fmt: skip
    sizes = {}
    for line in out:
        words = line.split()
        if words[0] == "pdplus":
            row.pd_form = words[1]
        else:
            sizes[words[0].removeprefix("peer_")] = tuple(int(w) for w in words[2:])
    ours = generated_functions(spec_path)
    for kernel in KERNELS:
        theirs = ca.Function.load(str(peer / f"peer_{kernel}.casadi"))
        row.instructions[kernel] = (ours[kernel].n_instructions(), theirs.n_instructions())
        row.ops[kernel] = (operations(ours[kernel]), operations(theirs))
    (work / "glue.c").write_text(glue_source(spec.name, sizes))
    objects = []
    for source, includes in (
        (code / f"{spec.name}.c", [code]),
        (peer / "peer.c", [peer]),
        (work / "glue.c", [code, peer]),
        (TIMING_C, []),
    ):
        target = work / f"{source.stem}.o"
        gcc(source, target, includes)
        objects.append(str(target))
    binary = work / "timing"
    subprocess.run(["gcc", *bp.CFLAGS, *objects, "-o", str(binary), "-lm"], check=True)
    print(f"timing {spec.name} ...", file=sys.stderr, flush=True)
    lines = subprocess.run(
        [str(binary), str(args.repeats), str(args.calls)],
        check=True, capture_output=True, text=True,
    ).stdout.splitlines()  # fmt: skip
    for line in lines:
        words = line.split()
        if words[0] == "check":
            row.check[words[1]] = float(words[2])
        elif words[0] == "time":
            row.generated.setdefault(words[1], []).append(float(words[3]))
            row.peer.setdefault(words[1], []).append(float(words[4]))
    return row


def machine() -> str:
    """The CPU (lscpu's model name, cores) and the OS, for the table's caption."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} logical CPUs, {platform.system()} {platform.release()}"


def table(rows: list[Row], args) -> list[str]:
    """The Markdown table: one row per robot and kernel."""
    import casadi

    from pdcodegen import __version__

    lines = [
        f"pdcodegen {__version__} ({bp.revision()}) vs "
        f"Pinocchio {bp.find_toolchain().pinocchio_version} on CasADi {casadi.__version__} SX, "
        f"both C compiled by {bp._compiler('gcc')} {' '.join(bp.CFLAGS)} (no -march); "
        f"{machine()}; {time.strftime('%Y-%m-%d')}. ns/call on the process CPU-time clock, "
        f"median of {args.repeats} interleaved repeats of {args.calls} calls; ratio: median of "
        "generated / peer within each repeat. The machine is shared and was busy: the ns "
        "move from run to run, the ratios less.",
        "",
        "| robot | n | kernel | generated ns | peer ns | ratio | instructions gen / peer "
        "| ops gen / peer | max rel diff |",
        "|---|--:|---|--:|--:|--:|--:|--:|--:|",
    ]
    for r in rows:
        if r.error:
            lines.append(f"| {r.name} | {r.ndof} | – | – | – | – | – | – | {r.error} |")
            continue
        for kernel in KERNELS:
            gi, pi = r.instructions[kernel]
            go, po = r.ops[kernel]
            label = SHORT[kernel] + (f" ({r.pd_form})" if kernel == "pdplus_linear" else "")
            if r.agrees(kernel):
                g = f"{statistics.median(r.generated[kernel]):.0f}"
                p = f"{statistics.median(r.peer[kernel]):.0f}"
                ratio = f"{r.ratio(kernel):.2f}"
            else:
                g = p = ratio = "differ"
            lines.append(
                f"| {r.name} | {r.ndof} | {label} | {g} | {p} | {ratio} | {gi} / {pi} "
                f"({gi / pi:.2f}) | {go} / {po} ({go / po:.2f}) | {r.check[kernel]:.1e} |"
            )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "specs",
        nargs="*",
        type=Path,
        help=f"robot specs (default: derive/{{{','.join(DEFAULT_SPECS)}}} and random arms)",
    )
    parser.add_argument("--repeats", type=int, default=11, help="interleaved repeats (default 11)")
    parser.add_argument(
        "--calls", type=int, default=20_000, help="calls per kernel and side per repeat (2e4)"
    )
    parser.add_argument(
        "--random",
        nargs="*",
        default=None,
        metavar="N:SEED",
        help="random DH arms of tests/random_arms.py, N joints, seed SEED (default: "
        f"{' '.join(DEFAULT_RANDOM)} with the default specs, none with SPECs given)",
    )
    parser.add_argument(
        "--generated",
        type=Path,
        metavar="DIR",
        help="use the code in DIR/<name>/ where it is there (e.g. generated/) instead of deriving",
    )
    args = parser.parse_args(argv)
    tools = bp.find_toolchain()
    generator = generator_binary(tools)
    specs = list(args.specs) or [ROOT / "derive" / s for s in DEFAULT_SPECS]
    randoms = args.random if args.random is not None else ([] if args.specs else DEFAULT_RANDOM)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_casadi_peer-") as tmp:
        tmp = Path(tmp)
        if randoms:
            from random_arms import random_dh_arm

            for item in randoms:
                n, seed = (int(x) for x in item.split(":"))
                path = tmp / f"random_dh_{n}_{seed}.yaml"
                path.write_text(random_dh_arm(seed, n))
                specs.append(path)
        for i, spec_path in enumerate(specs):
            rows.append(bench_robot(spec_path, args, generator, tmp / f"robot{i}"))
    print("\n".join(table(rows, args)))
    failed = [f"{r.name} {k}" for r in rows if not r.error for k in KERNELS if not r.agrees(k)]
    if failed:
        print(f"\ndiffer by more than {bp.AGREEMENT:g} (no ratio): {', '.join(failed)}")
    return 1 if failed or any(r.error for r in rows) else 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except KeyboardInterrupt:
        print("bench_casadi_peer: interrupted", file=sys.stderr)
        raise SystemExit(130) from None
