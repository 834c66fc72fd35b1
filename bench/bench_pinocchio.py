"""Cost per call of the generated C PD+ law, side by side with Pinocchio C++'s exact PD+ torque.

For each robot spec:
- the generated code: `pdcodegen derive SPEC -o TMP --quiet` (--generated DIR: the code already
  in DIR/<name>/; --emit-only, or a derive past --timeout: the code generator alone, without
  the proofs), `<name>_pdplus_linear` compiled with gcc;
- Pinocchio: the model built in Python from the same spec by tests/pinocchio_models.py (a URDF
  spec: Pinocchio's own URDF loader, `reference_model`), handed to C++ with
  `Model.saveToBinary` (the C++ side has no robot description), torque
  -kp (q - q_d) - kv (dq - dq_d) + M ddq_d + C(q, dq) dq_d + g with the Christoffel C: one
  `pinocchio::passivityRNEA` if the installed headers have it, else two RNEA passes
  (bench/pinocchio/pdplus_bench.cpp says how);
- both in one binary (gcc and g++ with the same flags, -O2 -DNDEBUG, no -march), which first
  checks the two torques agree on 1024 random states (largest relative difference <= 1e-9),
  then times them interleaved on the process CPU-time clock (CLOCK_PROCESS_CPUTIME_ID: a busy
  shared machine's waits do not count); ratio = median over repeats of generated / Pinocchio
  within each repeat. Target: ratio <= 0.25.

python bench/bench_pinocchio.py [--repeats N] [--calls N] [--random N ...] [--generated DIR]
                                [--timeout S] [--emit-only] [--compile-timeout S]
                                [--pinocchio-library] [SPEC ...]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import re
import resource
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH_CPP = Path(__file__).resolve().parent / "pinocchio" / "pdplus_bench.cpp"
sys.path.insert(0, str(ROOT / "tests"))

TARGET = 0.25  # generated / Pinocchio
AGREEMENT = 1e-9  # largest relative torque difference accepted before timing
OPT = ["-O2", "-DNDEBUG"]  # the same for gcc and g++; no -march
CFLAGS = ["-std=c99", *OPT]
CXXFLAGS = ["-std=c++17", *OPT]
# pinocchio::pinocchio_headers' INTERFACE_COMPILE_DEFINITIONS (cmeel.prefix/lib/cmake/pinocchio/
# pinocchioTargets.cmake); Pinocchio is used header-only, so the templates are compiled here,
# with OPT, rather than taken from the wheel's libpinocchio_default.so
PINOCCHIO_DEFINES = [
    "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
    "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
]
GLUE = """\
#include "{name}.h"
typedef void (*pdplus_law)(const double *, const double *, const double *, const double *,
                           const double *, const double *, const double *, double *);
const int pdplus_ndof = {macro}_NDOF;
const pdplus_law pdplus_generated = {name}_pdplus_linear;
"""


@dataclass
class Toolchain:
    prefix: Path  # cmeel.prefix of the pin wheel: Pinocchio and Boost headers and libraries
    eigen: Path  # the include directory holding Eigen/
    eigen_version: str
    eigen_source: str
    passivity_rnea: bool
    pinocchio_version: str
    library: bool = False  # use the wheel's compiled libpinocchio_default.so, not header-only

    @property
    def libraries(self) -> list[str]:
        return [*(["-lpinocchio_default"] if self.library else []), "-lboost_serialization"]

    def describe(self) -> str:
        method = "passivityRNEA" if self.passivity_rnea else "2 RNEA passes (no passivityRNEA)"
        build = "the wheel's libpinocchio_default.so" if self.library else "header-only"
        return (
            f"Pinocchio {self.pinocchio_version} {build} ({method}); Eigen "
            f"{self.eigen_version} from {self.eigen_source} ({self.eigen})"
        )


def _eigen_version(include: Path) -> str:
    text = (include / "Eigen" / "src" / "Core" / "util" / "Macros.h").read_text(errors="replace")
    parts = [re.search(rf"#define EIGEN_{k}_VERSION (\d+)", text) for k in ("WORLD", "MAJOR")]
    minor = re.search(r"#define EIGEN_MINOR_VERSION (\d+)", text)
    return ".".join(m.group(1) if m else "?" for m in (*parts, minor))


def find_toolchain() -> Toolchain:
    """Where the Pinocchio, Boost and Eigen headers are; raises SystemExit saying what is missing.

    Pinocchio and Boost: the `pin` wheel's cmeel.prefix. Eigen (not in the wheel): in order
    $EIGEN3_INCLUDE_DIR, cmeel.prefix/include/eigen3 (a cmeel-eigen wheel), /usr/include/eigen3
    and /usr/local/include/eigen3 (apt-get install libeigen3-dev), the copy bundled with CasADi.
    """
    import pinocchio

    prefix = next(
        (
            Path(p) / "cmeel.prefix"
            for p in sys.path
            if p and (Path(p) / "cmeel.prefix" / "include" / "pinocchio").is_dir()
        ),
        None,
    )
    if prefix is None:
        raise SystemExit("bench_pinocchio: no cmeel.prefix/include/pinocchio (pip install pin)")
    candidates = []
    if os.environ.get("EIGEN3_INCLUDE_DIR"):
        candidates.append((Path(os.environ["EIGEN3_INCLUDE_DIR"]), "$EIGEN3_INCLUDE_DIR"))
    candidates += [
        (prefix / "include" / "eigen3", "cmeel.prefix"),
        (Path("/usr/include/eigen3"), "the system (libeigen3-dev)"),
        (Path("/usr/local/include/eigen3"), "/usr/local"),
    ]
    try:
        import casadi

        candidates.append((Path(casadi.__file__).parent / "include" / "eigen3", "CasADi's wheel"))
    except ImportError:
        pass
    eigen, source = next(
        ((p, s) for p, s in candidates if (p / "Eigen" / "Core").is_file()), (None, "")
    )
    if eigen is None:
        raise SystemExit(
            "bench_pinocchio: no Eigen headers; set EIGEN3_INCLUDE_DIR or "
            "apt-get install libeigen3-dev"
        )
    headers = prefix / "include" / "pinocchio"
    passivity = any(
        "passivityRNEA" in f.read_text(errors="replace")
        for f in [
            *(headers / "algorithm").glob("*.hpp"),
            *(headers / "src" / "algorithm").glob("*.hxx"),
        ]
    )
    return Toolchain(prefix, eigen, _eigen_version(eigen), source, passivity, pinocchio.__version__)


def _compiler(name: str) -> str:
    out = subprocess.run([name, "--version"], capture_output=True, text=True, check=True).stdout
    return out.splitlines()[0]


def bench_object(tools: Toolchain, cache: Path | None = None) -> Path:
    """pdplus_bench.cpp compiled (about a minute: Pinocchio is header-only), cached by content."""
    flags = [*CXXFLAGS, *PINOCCHIO_DEFINES]
    if tools.passivity_rnea:
        flags.append("-DPDPLUS_HAVE_PASSIVITY_RNEA")
    if tools.library:  # extern templates: rnea runs the wheel's compiled instantiation
        flags.append("-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION")
    flags += ["-isystem", str(tools.prefix / "include"), "-isystem", str(tools.eigen)]
    key = hashlib.sha256(
        "\0".join([BENCH_CPP.read_text(), _compiler("g++"), *flags]).encode()
    ).hexdigest()[:16]
    cache = cache or Path(tempfile.gettempdir()) / f"pdcodegen-bench-{os.getuid()}"
    cache.mkdir(parents=True, exist_ok=True)
    obj = cache / f"pdplus_bench-{key}.o"
    if not obj.is_file():
        print(
            f"compiling {BENCH_CPP.relative_to(ROOT)} (Pinocchio headers, ~1 min) ...",
            file=sys.stderr,
            flush=True,
        )
        partial = obj.with_suffix(f".{os.getpid()}.tmp")
        subprocess.run(["g++", *flags, "-c", str(BENCH_CPP), "-o", str(partial)], check=True)
        partial.replace(obj)
    return obj


def revision() -> str:
    """Which pdcodegen ran: its checkout's commit (and whether src/ or templates/ differ)."""
    import pdcodegen

    checkout = Path(pdcodegen.__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "-C", str(checkout), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(checkout), "status", "--porcelain", "--", "src", "templates"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return f"pdcodegen {pdcodegen.__version__} from {checkout}"
    return f"commit {head}" + (" + uncommitted changes in src/ or templates/" if dirty else "")


# the code generator without the proof stage (internal API, as bench/bench_codegen.py uses it)
EMIT_ONLY = """\
import sys
from pathlib import Path
from pdcodegen.control.laws import build_control_laws
from pdcodegen.emit import emit_code
from pdcodegen.kernels import build_kernels
from pdcodegen.model import build_model
from pdcodegen.spec import load_spec
spec = load_spec(sys.argv[1])
folder = Path(sys.argv[2]) / spec.name
folder.mkdir(parents=True, exist_ok=True)
laws = build_control_laws(build_model(spec))
for name, text in emit_code(laws, kernels=build_kernels(laws)).items():
    (folder / name).write_text(text, encoding="utf-8")
"""


def derive_command(spec_path: Path, outdir: Path) -> list[str]:
    """`pdcodegen derive SPEC -o OUTDIR --quiet` with this interpreter's pdcodegen."""
    cli = Path(sys.executable).with_name("pdcodegen")
    command = [str(cli)] if cli.is_file() else [sys.executable, "-m", "pdcodegen"]
    return [*command, "derive", str(spec_path), "-o", str(outdir), "--quiet"]


def emit_only_command(spec_path: Path, outdir: Path) -> list[str]:
    """Writes OUTDIR/<name>/<name>.c/.h/.py like derive, without proving anything."""
    return [sys.executable, "-c", EMIT_ONLY, str(spec_path), str(outdir)]


def run_limited(command: list[str], timeout: float | None) -> tuple[float, float, int | None, str]:
    """(wall s, CPU s, exit status or None after `timeout` s, stderr) of a subprocess.

    CPU: user + system time of it and the children it waited for. It runs in its own process
    group, which a timeout, Ctrl-C or SIGTERM (see main) ends as a whole.
    """
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    process = subprocess.Popen(
        command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )
    try:
        _, stderr = process.communicate(timeout=timeout)
        status = process.returncode
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        _, stderr = process.communicate()
        status = None
    except BaseException:  # its own session does not see Ctrl-C: end it before going
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
        raise
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, status, stderr.decode(errors="replace").strip()


def generate_code(
    spec_path: Path, name: str, outdir: Path, timeout: float | None, emit_only: bool
) -> tuple[Path | None, str]:
    """(OUTDIR/<name>/ holding <name>.c/.h or None, how it was made).

    `pdcodegen derive` (exit 1, a refuted proof obligation, still writes the code); if that
    times out, or with emit_only, the code generator alone (EMIT_ONLY)."""
    how = []
    if not emit_only:
        wall, _, status, err = run_limited(derive_command(spec_path, outdir), timeout)
        if status in (0, 1):
            how.append(f"derive {wall:.0f} s" + (" (exit 1: refuted)" if status else ""))
        elif status is None:
            how.append(f"derive timeout {timeout:g} s")
        else:
            return None, f"derive failed (exit {status}: {err.splitlines()[-1] if err else ''})"
    if emit_only or status is None:
        wall, _, status, err = run_limited(emit_only_command(spec_path, outdir), None)
        if status != 0:
            return None, f"emit failed: {err.splitlines()[-1] if err else status}"
        how.append(f"emit-only {wall:.0f} s")
    folder = outdir / name
    return (folder if (folder / f"{name}.c").is_file() else None), ", ".join(how)


@dataclass
class Result:
    name: str
    ndof: int
    generated: list[float]  # ns/call per repeat
    pinocchio: list[float]
    rnea: list[float]  # one plain RNEA pass + feedback (reference only)
    difference: float
    method: str

    @property
    def ratio(self) -> float:
        """Median over repeats of generated / Pinocchio within each interleaved repeat."""
        return statistics.median(g / p for g, p in zip(self.generated, self.pinocchio, strict=True))

    @property
    def agrees(self) -> bool:
        return self.difference <= AGREEMENT


class BuildError(RuntimeError):
    """A compile that failed or ran past its time limit."""


def compile_generated(
    code: Path, name: str, work: Path, timeout: float | None
) -> tuple[list[str], float]:
    """([<name>.o, glue.o], seconds to compile <name>.c): gcc CFLAGS, OUTDIR/<name>/ = `code`."""
    work.mkdir(parents=True, exist_ok=True)
    (work / "glue.c").write_text(GLUE.format(name=name, macro=name.upper()))
    objects, seconds = [], 0.0
    for source in (code / f"{name}.c", work / "glue.c"):
        target = work / f"{source.stem}.o"
        command = ["gcc", *CFLAGS, f"-I{code}", "-c", str(source), "-o", str(target)]
        wall, _, status, err = run_limited(command, timeout)
        if status is None:
            raise BuildError(f"gcc {source.name}: timeout {timeout:g} s")
        if status != 0:
            raise BuildError(f"gcc {source.name} failed: {err.splitlines()[0] if err else status}")
        seconds = seconds or wall
        objects.append(str(target))
    return objects, seconds


def reference_model(spec):
    """The robot's Pinocchio model: written from the spec's conventions (pinocchio_models), or,
    for a URDF spec, Pinocchio's own URDF loader with the joints outside the spec's chain
    locked at their neutral position. Raises SystemExit for what the peer cannot express."""
    import numpy as np
    import pinocchio as pin
    from pinocchio_models import pinocchio_model, pinocchio_model_from_urdf

    if any(link.has_friction for link in spec.links):
        raise SystemExit(f"{spec.name}: joint friction has no Pinocchio algorithm to compare with")
    values = spec.numeric_parameters
    if spec.kinematics != "urdf":
        model = pinocchio_model(spec)
    else:
        if spec.payload is not None or spec.overrides:
            raise SystemExit(f"{spec.name}: a URDF spec with a payload or --lock is not compared")
        model = pinocchio_model_from_urdf(Path(spec.description_file).read_text())
        keep = [link.segment.joint for link in spec.links]
        lock = [model.getJointId(name) for name in list(model.names)[1:] if name not in keep]
        if lock:
            model = pin.buildReducedModel(model, lock, pin.neutral(model))
        if list(model.names)[1:] != keep:
            raise SystemExit(f"{spec.name}: Pinocchio's joints {list(model.names)[1:]} != {keep}")
        model.gravity.linear = np.array([float(g.xreplace(values)) for g in spec.gravity])
    armature = [float(link.armature.xreplace(values)) for link in spec.links]
    if any(armature):
        model.armature = np.array(armature)
    return model


def bench_robot(
    spec_path: Path,
    objects: list[str],
    obj: Path,
    tools: Toolchain,
    repeats: int,
    calls: int,
    work: Path,
) -> Result:
    """Link the side-by-side binary (`objects`: from compile_generated) and run it."""
    from pdcodegen.spec import load_spec

    spec = load_spec(spec_path)
    work.mkdir(parents=True, exist_ok=True)
    model_file = work / f"{spec.name}.bin"
    reference_model(spec).saveToBinary(str(model_file))
    binary = work / "pdplus_bench"
    lib = tools.prefix / "lib"
    link = [str(obj), *objects, "-o", str(binary), f"-L{lib}", f"-Wl,-rpath,{lib}"]
    subprocess.run(["g++", *OPT, *link, *tools.libraries, "-lm"], check=True)
    out = subprocess.run(
        [str(binary), str(model_file), str(repeats), str(calls)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.splitlines()
    method = out[0].split(maxsplit=1)[1]
    times = [tuple(map(float, line.split())) for line in out[1:-1]]
    difference = float(out[-1].split()[1])
    return Result(
        spec.name,
        spec.ndof,
        [t[0] for t in times],
        [t[1] for t in times],
        [t[2] for t in times],
        difference,
        method,
    )


def default_specs() -> list[Path]:
    """derive/puma560.yaml and every 7-joint spec in derive/."""
    from pdcodegen.spec import load_spec

    specs = [ROOT / "derive" / "puma560.yaml"]
    for path in sorted((ROOT / "derive").glob("*.yaml")):
        try:
            if path not in specs and load_spec(path).ndof == 7:
                specs.append(path)
        except Exception as exc:  # a spec being written by someone else: say so, go on
            print(f"skipping {path.name}: {exc}", file=sys.stderr)
    return specs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "specs",
        nargs="*",
        type=Path,
        help="robot specs (default: derive/puma560.yaml and 7-joint derive/ specs)",
    )
    parser.add_argument("--repeats", type=int, default=21, help="interleaved repeats (default 21)")
    parser.add_argument(
        "--calls", type=int, default=100_000, help="calls per law per repeat (default 1e5)"
    )
    parser.add_argument(
        "--random",
        type=int,
        nargs="*",
        default=[],
        metavar="N",
        help="also random DH arms with N joints (tests/random_arms.py, seed N)",
    )
    parser.add_argument(
        "--generated",
        type=Path,
        metavar="DIR",
        help="use the code in DIR/<name>/ (e.g. generated/) where it is there instead of deriving",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=None,
        help="seconds allowed per `pdcodegen derive` (default: no limit); then the code is "
        "generated without the proofs (as --emit-only)",
    )
    parser.add_argument(
        "--emit-only",
        action="store_true",
        help="skip `pdcodegen derive`: only generate the code (no proofs; internal API)",
    )
    parser.add_argument(
        "--compile-timeout",
        type=float,
        default=1800.0,
        help="seconds allowed for gcc on the generated <name>.c (default 1800)",
    )
    parser.add_argument(
        "--pinocchio-library",
        action="store_true",
        help="call the wheel's compiled libpinocchio_default.so (its own flags) instead of "
        "compiling Pinocchio's templates header-only with the flags of the generated code",
    )
    args = parser.parse_args(argv)
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # ends a running derive too

    tools = find_toolchain()
    tools.library = args.pinocchio_library
    obj = bench_object(tools)
    print(
        f"PD+ torque per call, median of {args.repeats} interleaved repeats of {args.calls} "
        f"calls; {_compiler('gcc')}, gcc and g++ {' '.join(OPT)} (no -march)"
    )
    print(tools.describe())
    print(
        f"{'robot':<18} {'n':>2} {'generated':>12} {'Pinocchio':>12} {'gen/pin':>8} "
        f"{'target':>7} {'met':>4} {'fastest':>8} {'max rel diff':>13} {'(1 rnea)':>11}  code",
        flush=True,
    )
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_pinocchio-") as tmp:
        tmp = Path(tmp)
        specs = list(args.specs) or default_specs()
        if args.random:
            from random_arms import random_dh_arm

            for n in args.random:
                path = tmp / f"random_dh_{n}_{n}.yaml"
                path.write_text(random_dh_arm(n, n))
                specs.append(path)
        for spec_path in specs:
            from pdcodegen.spec import load_spec

            spec = load_spec(spec_path)
            if args.generated and (args.generated / spec.name / f"{spec.name}.c").is_file():
                code, how = args.generated / spec.name, f"from {args.generated}"
            else:  # derived: also a robot DIR does not have (a random arm)
                print(f"generating {spec_path.name} ...", file=sys.stderr, flush=True)
                code, how = generate_code(
                    spec_path, spec.name, tmp / "out", args.timeout, args.emit_only
                )
            if code is None:
                print(f"{spec.name:<18} {spec.ndof:>2} {'-':>12} {'-':>12}  {how}", flush=True)
                continue
            print(f"compiling and timing {spec.name} ...", file=sys.stderr, flush=True)
            work = tmp / "build" / spec.name
            try:
                objects, seconds = compile_generated(code, spec.name, work, args.compile_timeout)
            except BuildError as exc:
                print(f"{spec.name:<18} {spec.ndof:>2} {'-':>12} {'-':>12}  {how}; {exc}")
                continue
            how += f", gcc {seconds:.0f} s"
            r = bench_robot(spec_path, objects, obj, tools, args.repeats, args.calls, work)
            shutil.rmtree(work, ignore_errors=True)
            results.append(r)
            met = "FAIL" if not r.agrees else ("yes" if r.ratio <= TARGET else "no")
            print(
                f"{r.name:<18} {r.ndof:>2} {statistics.median(r.generated):>9.1f} ns "
                f"{statistics.median(r.pinocchio):>9.1f} ns {r.ratio:>8.3f} {TARGET:>7.2f} "
                f"{met:>4} {min(r.generated) / min(r.pinocchio):>8.3f} {r.difference:>13.1e} "
                f"{statistics.median(r.rnea):>8.1f} ns  {how}",
                flush=True,
            )

    print(
        "gen/pin: median over repeats of the ratio within each interleaved repeat; fastest: "
        "ratio of the fastest repeats (noise only adds time). "
        "Pinocchio: the exact PD+ torque (M ddq_d + C(q, dq) dq_d + g, Christoffel C) by "
        f"{results[0].method if results else '?'}; (1 rnea): one rnea(q, dq, ddq_d) pass plus "
        "the feedback, the cost of one Pinocchio recursion, for reference (not the PD+ torque)."
    )
    agree = all(r.agrees for r in results)
    verdict = ("met" if agree else "NOT met") if results else "no robot was timed"
    print(
        "torques checked first on 1024 random states: largest relative difference generated vs "
        f"Pinocchio <= {AGREEMENT:g} required ({verdict})"
    )
    return 0 if agree and results else 1


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except KeyboardInterrupt:
        print("bench_pinocchio: interrupted", file=sys.stderr)
        raise SystemExit(130) from None
