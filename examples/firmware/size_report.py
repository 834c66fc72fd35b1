"""Flash, RAM, stack and instructions per public function of the generated C on a Cortex-M4F.

    python examples/firmware/size_report.py [--spec SPEC] [--precision float|double]
                                            [--build DIR] [--write examples/firmware/size.md]

For float and double (or the one --precision), the code of SPEC (default: the two-link arm) is
generated with `pdcodegen derive --precision P` and
compiled alone with the firmware's architecture flags plus FLAGS below, at -Os and -O2:
- text and rodata per function: `arm-none-eabi-nm -S` of the object (each function has its own
  section, and the CasADi kernels are inlined into their public wrapper);
- frame: the function's own stack frame, from `-fstack-usage`;
- the library code it pulls in: the object linked alone (`--gc-sections`, every public symbol a
  root) against newlib's libm and libgcc, attributed per archive from the link map;
- peak stack and instructions per call, measured on QEMU's Cortex-M4F by `probe.c` (stack
  painting, so libm and libgcc's soft-double routines are included; SysTick under `-icount
  shift=0`, mean over 50 pseudo-random states in [-3, 3)). Instructions, not cycles: QEMU models
  no pipeline, wait states or FPU latency.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SPEC = ROOT / "derive" / "twolink.yaml"
ARCH = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"]
FLAGS = ["-std=c99", "-ffunction-sections", "-fdata-sections", "-fstack-usage"]
LINK = ["-nostartfiles", "--specs=nano.specs", "-Wl,--gc-sections"]
PRECISIONS = ("float", "double")
OPTIMISATIONS = ("-Os", "-O2")


@dataclass
class Function:
    name: str
    text: int = 0
    frame: int | None = None  # own stack frame, -fstack-usage
    stack: int | None = None  # peak, measured on the target
    instructions: float | None = None  # mean per call, measured on the target


@dataclass
class Build:
    precision: str
    optimisation: str
    functions: dict[str, Function] = field(default_factory=dict)
    rodata: int = 0
    data: int = 0
    bss: int = 0
    library: dict[str, int] = field(default_factory=dict)  # archive -> text + rodata bytes
    library_ram: int = 0  # data + bss the libraries bring


def _run(command: list[str], **kwargs) -> str:
    done = subprocess.run(command, capture_output=True, text=True, **kwargs)
    if done.returncode != 0:
        raise RuntimeError(f"`{' '.join(map(str, command))}` failed:\n{done.stderr.strip()}")
    return done.stdout


def robot_name(spec: Path) -> str:
    from pdcodegen.spec import load_spec

    return load_spec(spec).name


def generate(spec: Path, precision: str, outdir: Path) -> Path:
    _run([sys.executable, "-m", "pdcodegen", "derive", str(spec), "--precision", precision,
          "-o", str(outdir), "--quiet"])  # fmt: skip
    return outdir


def _symbols(path: Path) -> list[tuple[str, int, str]]:
    rows = []
    for line in _run(["arm-none-eabi-nm", "-S", "--defined-only", str(path)]).splitlines():
        parts = line.split()
        if len(parts) == 4:
            rows.append((parts[3], int(parts[1], 16), parts[2]))
    return rows


def _archive(path: str) -> str:
    match = re.search(r"lib(\w+)\.a\(", path)
    return f"lib{match.group(1)}" if match else "generated code"


def library_use(map_text: str) -> tuple[dict[str, int], int]:
    """Allocated bytes per archive from a GNU ld map: flash (text, rodata) and RAM (data, bss)."""
    body = map_text.split("Linker script and memory map", 1)[-1]
    whole = re.compile(r"^ (\.(?:text|rodata|data|bss)\S*)\s+0x[0-9a-f]+\s+0x([0-9a-f]+)\s+(\S+)$")
    alone = re.compile(r"^ (\.(?:text|rodata|data|bss)\S*)$")  # long names: the rest follows
    rest = re.compile(r"^\s+0x[0-9a-f]+\s+0x([0-9a-f]+)\s+(\S+)$")
    flash: dict[str, int] = {}
    ram = 0
    pending = None
    for line in body.splitlines():
        if match := whole.match(line):
            section, size, path = match.groups()
        elif pending and (match := rest.match(line)):
            section, (size, path) = pending, match.groups()
        else:
            pending = match.group(1) if (match := alone.match(line)) else None
            continue
        pending = None
        owner = _archive(path)
        if owner == "generated code":
            continue
        if section.startswith((".data", ".bss")):
            ram += int(size, 16)
        else:
            flash[owner] = flash.get(owner, 0) + int(size, 16)
    return flash, ram


def measure_static(robot: str, gen: Path, precision: str, optimisation: str, out: Path) -> Build:
    out.mkdir(parents=True, exist_ok=True)
    obj = out / f"{robot}.o"
    source = gen / robot / f"{robot}.c"
    _run(["arm-none-eabi-gcc", *ARCH, optimisation, *FLAGS, "-c", str(source), "-o", str(obj)],
         cwd=out)  # fmt: skip
    build = Build(precision, optimisation)
    public = []
    for name, size, kind in _symbols(obj):
        if kind in "Tt":
            build.functions[name] = Function(name, text=size)
            public.append(name)
        elif kind in "Rr":
            build.rodata += size
        elif kind in "Dd":
            build.data += size
        elif kind in "Bb":
            build.bss += size
    frames = {}  # in source order, which is the header's
    for line in (out / f"{robot}.su").read_text().splitlines():
        where, frame, _ = line.split("\t")
        frames[where.rsplit(":", 1)[-1]] = int(frame)
    build.functions = {
        name: Function(name, text=build.functions[name].text, frame=frame)
        for name, frame in frames.items()
        if name in build.functions
    }
    roots = [f"-Wl,-u,{name}" for name, _, kind in _symbols(obj) if kind.isupper()]
    link_map = out / "alone.map"
    _run(["arm-none-eabi-gcc", *ARCH, *LINK, f"-Wl,--entry={public[0]}", *roots, str(obj),
          "-lm", f"-Wl,-Map={link_map}", "-o", str(out / "alone.elf")])  # fmt: skip
    build.library, build.library_ram = library_use(link_map.read_text())
    return build


def measure_on_target(
    spec: Path, build: Build, gen: Path, out: Path, timeout: float = 600
) -> None:
    make = ["make", "-C", str(HERE), f"SPEC={spec.resolve()}", f"BUILD={out.resolve()}",
            f"GEN_DIR={gen.resolve()}", f"OPT={build.optimisation}",
            f"TIMEOUT={timeout:g}"]  # fmt: skip
    _run([*make, "probe"])
    text = _run([*make, "probe-run"], timeout=timeout + 60)
    per_tick = overhead = None
    for line in text.splitlines():
        words = line.split()
        if not words:
            continue
        fields = dict(w.split("=", 1) for w in words[1:] if "=" in w)
        if words[0] == "probe" and fields["precision"] != build.precision:
            raise RuntimeError(f"probe ran {fields['precision']}, expected {build.precision}")
        if words[0] == "calibration":
            per_tick = int(fields["instructions"]) / int(fields["ticks"])
        elif words[0] == "function":
            name = words[1]
            instructions = per_tick * int(fields["ticks"]) / int(fields["calls"])
            if name == "nothing":
                overhead = instructions
                continue
            function = build.functions[name]
            function.stack = int(fields["stack"])
            function.instructions = instructions - overhead
    if "done" not in text.split():
        raise RuntimeError(f"the probe did not finish:\n{text[-800:]}")


def _cells(f: Function) -> tuple[str, str]:
    """(stack (frame), instructions) of a function; "–" where the probe does not call it."""
    stack = "–" if f.stack is None else f"{f.stack} ({f.frame})"
    return stack, "–" if f.instructions is None else f"{f.instructions:.0f}"


def markdown(builds: list[Build]) -> str:
    """One table per optimisation: a column pair per precision measured."""
    lines = []
    for optimisation in OPTIMISATIONS:
        pair = {b.precision: b for b in builds if b.optimisation == optimisation}
        if not pair:
            continue
        f, d = pair.get("float"), pair.get("double")
        if f is None or d is None:
            lines += _single_markdown(optimisation, f or d)
            continue
        lines += [
            f"### `{optimisation}`",
            "",
            "| function | text float | text double | stack float (frame) "
            "| stack double (frame) | instructions float | instructions double |",
            "|---|---:|---:|---:|---:|---:|---:|",
        ]
        for name in f.functions:
            a, b = f.functions[name], d.functions[name]
            (sa, ia), (sb, ib) = _cells(a), _cells(b)
            lines.append(f"| `{name}` | {a.text} | {b.text} | {sa} | {sb} | {ia} | {ib} |")
        total_f = sum(x.text for x in f.functions.values())
        total_d = sum(x.text for x in d.functions.values())
        lines += [
            f"| all functions | {total_f} | {total_d} | | | | |",
            f"| gains (rodata) | {f.rodata} | {d.rodata} | | | | |",
            f"| data + bss | {f.data + f.bss} | {d.data + d.bss} | | | | |",
        ]
        for archive in sorted(set(f.library) | set(d.library)):
            what = {"libm": "libm: sin, cos", "libgcc": "libgcc: soft double"}.get(archive, archive)
            lines.append(
                f"| + {what} (text + rodata) | {f.library.get(archive, 0)} "
                f"| {d.library.get(archive, 0)} | | | | |"
            )
        lines.append(f"| + libraries' data + bss | {f.library_ram} | {d.library_ram} | | | | |")
        lines.append("")
    return "\n".join(lines)


def _single_markdown(optimisation: str, b: Build) -> list[str]:
    """The table of one precision alone (--precision)."""
    p = b.precision
    lines = [
        f"### `{optimisation}`, {p}",
        "",
        f"| function | text {p} | stack {p} (frame) | instructions {p} |",
        "|---|---:|---:|---:|",
    ]
    for name, f in b.functions.items():
        stack, instructions = _cells(f)
        lines.append(f"| `{name}` | {f.text} | {stack} | {instructions} |")
    lines += [
        f"| all functions | {sum(x.text for x in b.functions.values())} | | |",
        f"| gains (rodata) | {b.rodata} | | |",
        f"| data + bss | {b.data + b.bss} | | |",
    ]
    for archive in sorted(b.library):
        what = {"libm": "libm: sin, cos", "libgcc": "libgcc: soft double"}.get(archive, archive)
        lines.append(f"| + {what} (text + rodata) | {b.library[archive]} | | |")
    lines += [f"| + libraries' data + bss | {b.library_ram} | | |", ""]
    return lines


HEADER = """\
# Size and cost of the generated {robot} C on a Cortex-M4F

Written by `python examples/firmware/size_report.py {arguments}`
(`make -C examples/firmware size{make}`). Bytes, except instructions (mean per call).

Compiled with GCC {gcc} and newlib (nano libc, libm):

    arm-none-eabi-gcc {arch} {flags} -Os   (or -O2) -c {robot}.c

*text*: the function's own code. A kernel the compiler keeps out of line (one that several
functions share: the feed-forward Newton-Euler pass of both PD+ laws, the mass matrix that
forward dynamics also calls) is a static function of its own: its bytes are in *all functions*,
once, not in each caller's row, and its cost is in every caller's *instructions*. *stack*: peak bytes
below the caller's stack pointer, measured on QEMU's Cortex-M4F by painting, including libm
and libgcc; *frame*: the function's own frame from `-fstack-usage`. *instructions*: mean per
call over 50 pseudo-random states in [-3, 3), counted under `qemu-system-arm -icount shift=0`;
QEMU does not model cycles, so no time on silicon is claimed. The `+` rows are the library code
the generated object pulls in when linked alone; a firmware that already uses `sinf`/`cosf`
pays them once. Single precision runs on the FPU; double runs in software (libgcc), since the
Cortex-M4F's FPv4-SP FPU has no double-precision instructions: that is the factor of ~25 in
instructions and why firmware should use `--precision float`.

"""


def _shown(path: Path) -> str:
    """A path as a reader of the repository types it: relative to the repository when inside."""
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", type=Path, default=SPEC, help="robot spec (default: twolink)")
    parser.add_argument("--precision", choices=PRECISIONS, help="only this precision")
    parser.add_argument("--build", type=Path, default=HERE / "build" / "size")
    parser.add_argument("--write", type=Path, help="also write the tables to this Markdown file")
    args = parser.parse_args(argv)
    robot = robot_name(args.spec)
    builds = []
    for precision in [args.precision] if args.precision else PRECISIONS:
        gen = generate(args.spec, precision, args.build.resolve() / precision / "gen")
        for optimisation in OPTIMISATIONS:
            out = args.build.resolve() / precision / optimisation.lstrip("-")
            build = measure_static(robot, gen, precision, optimisation, out / "static")
            measure_on_target(args.spec, build, gen, out / "probe")
            builds.append(build)
    table = markdown(builds)
    print(table)
    if args.write:
        gcc = _run(["arm-none-eabi-gcc", "-dumpversion"]).strip()
        default = args.spec.resolve() == SPEC.resolve()
        spec_arg = "" if default else f"--spec {_shown(args.spec)} "
        precision_arg = f"--precision {args.precision} " if args.precision else ""
        header = HEADER.format(
            robot=robot,
            arguments=f"{spec_arg}{precision_arg}--write {_shown(args.write)}",
            make="" if default else f" SPEC=$PWD/{_shown(args.spec)}".replace("$PWD//", "/"),
            arch=" ".join(ARCH),
            flags=" ".join(FLAGS),
            gcc=gcc,
        )
        args.write.write_text(header + table, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
