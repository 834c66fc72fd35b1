"""Command line: `pdcodegen derive|prove ...`; bad input is one line on stderr and exit status 2."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import PdcodegenError


def _log(quiet: bool):
    return (lambda *a, **k: None) if quiet else (lambda *a, **k: print(*a, **k, file=sys.stderr))


def cmd_derive(args) -> int:
    from .pipeline import derive_controller

    result = derive_controller(args.spec, args.output, precision=args.precision, log=_log(args.quiet))
    if result.report.refuted:
        print(f"pdcodegen: {result.report.summary_line()}: see {result.directory}/proof.md",
              file=sys.stderr)
        return 1
    return 0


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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pdcodegen",
        description="Derive, prove and generate PD+ trajectory-tracking controllers for manipulators.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("derive", help="derive, prove and emit C + Python code for a robot spec")
    p.add_argument("spec", help="robot spec (YAML), e.g. derive/twolink.yaml")
    p.add_argument("-o", "--output", default="generated", help="output folder (default: generated/)")
    p.add_argument("--precision", choices=("double", "float"), default="double",
                   help="floating-point type of the generated C (default: double)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=cmd_derive)

    p = sub.add_parser("prove", help="write the proof-check report (proof.md, proof.json)")
    p.add_argument("spec", help="robot spec (YAML)")
    p.add_argument("-o", "--output", help="output folder (default: generated/<name>/proof/)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=cmd_prove)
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
