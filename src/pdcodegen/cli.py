"""Command line `pdcodegen derive|prove|simulate|report`: bad input is one stderr line, exit 2."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from .errors import PdcodegenError


def _log(quiet: bool):
    return (lambda *a, **k: None) if quiet else (lambda *a, **k: print(*a, **k, file=sys.stderr))


def cmd_derive(args) -> int:
    from .pipeline import derive_controller
    from .spec import load_spec

    for spec in args.spec:  # every spec is checked before anything is written
        load_spec(spec).require_values("code generation")
    status = 0
    for spec in args.spec:
        result = derive_controller(
            spec, args.output, precision=args.precision, log=_log(args.quiet)
        )
        if result.report.refuted:
            print(
                f"pdcodegen: {result.report.summary_line()}: see {result.directory}/proof.md",
                file=sys.stderr,
            )
            status = 1
    return status


def cmd_prove(args) -> int:
    from .control_laws import build_control_laws
    from .dynamics import derive
    from .output import write_directory_atomically
    from .proofs import prove
    from .spec import load_spec

    log = _log(args.quiet)
    spec = load_spec(args.spec)
    report = prove(build_control_laws(derive(spec)), log=log)
    out = Path(args.output) if args.output else Path("generated") / spec.name / "proof"
    write_directory_atomically(out, report.files())
    log(f"prove: wrote {out}/proof.md, {out}/proof.json: {report.summary_line()}")
    return 1 if report.refuted else 0


def cmd_simulate(args) -> int:
    from .control_laws import build_control_laws
    from .dynamics import derive
    from .output import write_directory_atomically
    from .plots import scenario_figures
    from .simulate import metrics_json, simulate, trajectory_csv
    from .spec import load_spec

    log = _log(args.quiet)
    spec = load_spec(args.spec)
    paths = ("python", "c") if args.path == "both" else (args.path,)
    result = simulate(
        build_control_laws(derive(spec)), args.controller, paths=paths, log=log, rate_hz=args.rate
    )
    every = max(1, round(result.rate_hz / args.sample_rate))
    files: dict[str, str | bytes] = {"metrics.json": metrics_json(result.metrics)}
    reference = result.runs.get("python") or result.runs["c"]
    files["trajectory.csv"] = trajectory_csv(reference, result.joint_names, every)
    if "c" in result.runs and reference.path != "c":
        files["trajectory_c.csv"] = trajectory_csv(result.runs["c"], result.joint_names, every)
    for figure, png in scenario_figures(result, tuple(link.joint for link in spec.links)).items():
        files[f"{figure}.png"] = png
    out = Path(args.output) if args.output else Path("out") / spec.name / args.controller
    write_directory_atomically(out, files)
    m = result.metrics
    for j in m["joints"]:
        log(
            f"simulate: joint {j['joint']}: settles at {j['settling_time']:.3f} s, "
            f"peak |e| {j['peak_error']:.4g}, peak |tau| {j['peak_torque']:.4g}"
        )
    log(
        f"simulate: V(t) non-increasing: {m['lyapunov_nonincreasing']}"
        + (
            f"; python vs C (zero-order hold) max |q diff| {m['python_c_max_difference']:.3g} rad"
            if "python_c_max_difference" in m
            else ""
        )
    )
    log(f"simulate: wrote {out}/ ({', '.join(sorted(files))})")
    return 0


def cmd_report(args) -> int:
    from .report import write_report

    specs = args.specs or sorted(str(p) for p in Path("derive").glob("*.yaml"))
    if not specs:
        print("pdcodegen: error: no specs given and none in derive/", file=sys.stderr)
        return 2
    out = write_report(specs, args.output, log=_log(args.quiet))
    _log(args.quiet)(f"report: wrote {out}/report.md")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pdcodegen",
        description="Derive, prove and generate PD+ trajectory-tracking controllers.",
    )
    parser.add_argument("--version", action="version", version=f"pdcodegen {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("derive", help="derive, prove and emit C + Python code for a robot spec")
    p.add_argument("spec", nargs="+", help="robot spec(s) (YAML), e.g. derive/twolink.yaml")
    p.add_argument(
        "-o", "--output", default="generated", help="output folder (default: generated/)"
    )
    p.add_argument(
        "--precision",
        choices=("double", "float"),
        default="double",
        help="floating-point type of the generated C (default: double)",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=cmd_derive)

    p = sub.add_parser("prove", help="write the proof-check report (proof.md, proof.json)")
    p.add_argument("spec", help="robot spec (YAML)")
    p.add_argument("-o", "--output", help="output folder (default: generated/<name>/proof/)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=cmd_prove)

    p = sub.add_parser("simulate", help="simulate the closed loop with the generated code")
    p.add_argument("spec", help="robot spec (YAML)")
    p.add_argument("--controller", required=True, choices=("linear", "nonlinear"))
    p.add_argument("-o", "--output", help="output folder (default: out/<name>/<controller>/)")
    p.add_argument(
        "--path",
        choices=("both", "python", "c"),
        default="both",
        help="generated Python under solve_ivp, compiled C at the spec's rate, or both",
    )
    p.add_argument(
        "--rate", type=float, help="C path step rate in Hz (default: the spec's simulation.rate_hz)"
    )
    p.add_argument(
        "--sample-rate",
        type=float,
        default=100.0,
        help="rows per second in trajectory.csv (default 100)",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("report", help="reproduction report: the paper's claims vs simulation")
    p.add_argument("specs", nargs="*", help="robot specs (default: every spec in derive/)")
    p.add_argument(
        "-o",
        "--output",
        default="docs/reproduction",
        help="output folder (default: docs/reproduction/)",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=cmd_report)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except PdcodegenError as exc:
        print(f"pdcodegen: error: {exc}", file=sys.stderr)
        return exc.exit_status


if __name__ == "__main__":
    sys.exit(main())
