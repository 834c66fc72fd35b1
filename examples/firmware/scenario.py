"""The firmware's scenario header from a spec: which robot, its simulation settings, as C.

    python scenario.py SPEC --name             # print the robot's name (the Makefile's ROBOT)
    python scenario.py SPEC --header OUT.h     # write OUT.h (left untouched when unchanged)

main.c cannot read YAML: this writes what it needs to know of the spec (the robot's name and
header, its number of joints, `simulation.rate_hz`, `t_final`, `q0`, `dq0`, whether the
generated functions take run-time parameters first) as macros and two constant arrays, so
`make run SPEC=...` closes the spec's own loop. run_on_target.py checks what the firmware
prints against the spec again. Exit status 2 with one line on stderr when the spec cannot drive
the firmware (no simulation, no trajectory, no linear gains, symbolic values).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

PRINTS_PER_SECOND = 100  # samples the firmware prints: every 10 ms


def scenario(spec) -> dict:
    """The spec's closed-loop scenario in numbers; ValueError naming what is missing."""
    sim = spec.simulation
    values = spec.numeric_parameters
    if sim is None or spec.trajectory is None:
        raise ValueError("the firmware needs the spec's simulation: and trajectory: sections")
    if "linear" not in spec.controllers:
        raise ValueError("the firmware needs controller.linear gains in the spec")
    rate = float(sim.rate_hz.xreplace(values))
    t_final = float(sim.t_final.xreplace(values))
    steps = round(t_final * rate)
    if not (rate.is_integer() and abs(steps / rate - t_final) < 1e-9 and steps > 0):
        raise ValueError(
            f"the firmware runs a whole number of steps at an integer rate: rate_hz {rate:g}, "
            f"t_final {t_final:g}"
        )
    every = max(1, round(rate / PRINTS_PER_SECOND))
    return {
        "name": spec.name,
        "ndof": spec.ndof,
        "rate_hz": int(rate),
        "t_final": t_final,
        "steps": steps,
        "print_every": every,
        "q0": [float(v.xreplace(values)) for v in sim.q0],
        "dq0": [float(v.xreplace(values)) for v in sim.dq0],
        "runtime": bool(spec.runtime),
        "laws": [law for law in ("linear", "nonlinear") if law in spec.controllers],
    }


def _float(x: float) -> str:
    if not math.isfinite(x):
        raise ValueError(f"a non-finite initial state {x!r}")
    return f"{x:.9g}f" if "." in f"{x:.9g}" or "e" in f"{x:.9g}" else f"{x:.9g}.0f"


def header(spec_path: str, s: dict) -> str:
    from pdcodegen.safe_text import escape

    name, upper = s["name"], s["name"].upper()
    source = escape(Path(spec_path).name, "c")
    lines = [
        f"/* The scenario of {source} for main.c, written by scenario.py: do not edit. */",
        "#ifndef SCENARIO_H",
        "#define SCENARIO_H",
        "",
        f'#include "{name}.h"',
        "",
        f"#define ROBOT {name}",
        f'#define ROBOT_NAME "{name}"',
        f"#define NDOF {upper}_NDOF",
        f"#define ROBOT_SINGLE_PRECISION {upper}_SINGLE_PRECISION",
        f"#define ROBOT_HAS_TORQUE_LIMITS {upper}_HAS_TORQUE_LIMITS",
        f"#define ROBOT_HAS_NONLINEAR_GAINS {upper}_HAS_NONLINEAR_GAINS",
        f"#define ROBOT_HAS_RUNTIME_PARAMETERS {int(s['runtime'])}",
        f"#define RATE_HZ {s['rate_hz']}u",
        f"#define T_FINAL_S {s['t_final']:.9g}",
        f"#define STEPS {s['steps']}u",
        f"#define PRINT_EVERY {s['print_every']}u /* steps between printed samples */",
        "static const float q0[NDOF] = {" + ", ".join(_float(v) for v in s["q0"]) + "};",
        "static const float dq0[NDOF] = {" + ", ".join(_float(v) for v in s["dq0"]) + "};",
        "",
        "#endif /* SCENARIO_H */",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec")
    parser.add_argument("--name", action="store_true", help="print the robot's name")
    parser.add_argument("--header", type=Path, help="write the scenario header here")
    args = parser.parse_args(argv)
    from pdcodegen.errors import PdcodegenError
    from pdcodegen.safe_text import visible
    from pdcodegen.spec import load_spec

    try:
        spec = load_spec(args.spec)
        if args.name:
            print(spec.name)
        if args.header is not None:
            text = header(args.spec, scenario(spec))
            old = args.header.read_text() if args.header.exists() else None
            if text != old:  # untouched when unchanged: make rebuilds nothing
                args.header.parent.mkdir(parents=True, exist_ok=True)
                args.header.write_text(text)
    except (PdcodegenError, ValueError) as error:
        print(f"scenario.py: {visible(args.spec)}: {visible(str(error))}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
