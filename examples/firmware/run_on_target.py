"""Build the firmware, run it on QEMU's Cortex-M4F and compare it with the desktop double run.

    python examples/firmware/run_on_target.py [--spec SPEC] [--build DIR] [--gen-dir DIR]
                                              [--timeout S] [--write examples/firmware/results.md]

`make build SPEC=...` generates the robot's float code with `pdcodegen derive` (default: the
two-link arm of derive/twolink.yaml) and cross-compiles it with the firmware; QEMU
(`mps2-an386`, `-icount shift=0`) runs it; the printed samples are compared, at the same steps,
with `pdcodegen.simulate.closed_loop`'s generated double C at the spec's rate (RK4, zero-order
hold, saturated at the spec's torque limits) -- the same loop in double precision. Exit status 1
if a check fails.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SPEC = ROOT / "derive" / "twolink.yaml"
LAWS = ("linear", "nonlinear")  # those of them the spec has gains for run
TOOLS = ("make", "arm-none-eabi-gcc", "qemu-system-arm")

# The acceptance bounds (rad): the on-target run tracks, and it is the desktop run.
FINAL_ERROR_BOUND = 1e-3
DESKTOP_DEVIATION_BOUND = 1e-3


class FirmwareError(RuntimeError):
    """The firmware did not build, did not run, or printed something unexpected."""


@dataclass
class TargetRun:
    """One law's run on the target as printed: samples every print_every steps."""

    law: str
    step: np.ndarray  # (samples,) step index of each sample
    q: np.ndarray  # (samples, joints)
    e: np.ndarray  # (samples, joints), e = q - q_d
    final_error: np.ndarray  # (joints,) |e| at t_final
    peak_error: np.ndarray  # (joints,) max |e| over every step
    cost: dict[str, int] = field(default_factory=dict)


@dataclass
class TargetOutput:
    scenario: dict[str, str]
    instructions_per_tick: float
    overhead_instructions: float  # of one measurement around nothing
    runs: dict[str, TargetRun]

    def instructions(self, law: str, ticks: str, calls: str) -> float:
        """Mean instructions per call of the function measured in `ticks` (QEMU -icount)."""
        cost = self.runs[law].cost
        per_call = self.instructions_per_tick * cost[ticks] / cost[calls]
        return per_call - self.overhead_instructions


@dataclass
class Comparison:
    law: str
    target: TargetRun
    desktop_final_error: np.ndarray
    desktop_peak_error: np.ndarray
    max_deviation: np.ndarray  # (joints,) max over samples of |q_target - q_desktop|
    samples: int
    trajectory_instructions: float  # per call of <name>_desired_trajectory
    law_instructions: float  # per call of <name>_pdplus_<law>
    plant_instructions: float  # per call of <name>_forward_dynamics

    def failures(self) -> list[str]:
        out = []
        for i, value in enumerate(self.target.final_error):
            if not value < FINAL_ERROR_BOUND:
                out.append(f"{self.law}: final error of joint {i + 1} is {value:.3e} rad")
        for i, value in enumerate(self.max_deviation):
            if not value < DESKTOP_DEVIATION_BOUND:
                out.append(f"{self.law}: joint {i + 1} deviates {value:.3e} rad from the desktop")
        return out


def missing_tools() -> list[str]:
    """The cross toolchain, newlib for the M4F's hard-float ABI and QEMU, whichever are absent."""
    missing = [tool for tool in TOOLS if shutil.which(tool) is None]
    if "arm-none-eabi-gcc" not in missing:
        arch = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"]
        found = subprocess.run(
            ["arm-none-eabi-gcc", *arch, "-print-file-name=libm.a"], capture_output=True, text=True
        ).stdout.strip()
        if not Path(found).is_absolute():
            missing.append("libnewlib-arm-none-eabi")
    return missing


def _make(target: str, build: Path, gen_dir: Path | None, timeout: float, spec: Path) -> str:
    command = [
        "make", "-C", str(HERE), f"SPEC={spec.resolve()}", f"BUILD={build.resolve()}",
        f"PYTHON={sys.executable}",
    ]  # fmt: skip
    if gen_dir is not None:
        command.append(f"GEN_DIR={gen_dir.resolve()}")
    command += [f"TIMEOUT={timeout:g}", target]
    done = subprocess.run(command, capture_output=True, text=True, timeout=timeout + 120)
    if done.returncode != 0:
        raise FirmwareError(
            f"`{' '.join(command)}` failed (status {done.returncode}):\n"
            f"{done.stderr.strip()[-4000:]}\n{done.stdout.strip()[-2000:]}"
        )
    return done.stdout


def build_and_run(
    build: Path, gen_dir: Path | None = None, timeout: float = 120, spec: Path = SPEC
) -> str:
    """Cross-compile the firmware for `spec`'s robot, then run it under QEMU with a time limit;
    returns the semihosting output."""
    _make("build", build, gen_dir, timeout, spec)
    return _make("run", build, gen_dir, timeout, spec)


def spec_laws(spec_path: Path):
    """The control laws of the spec (the desktop side of the comparison)."""
    from pdcodegen.control.laws import build_control_laws
    from pdcodegen.model import build_model
    from pdcodegen.spec import load_spec

    return build_control_laws(build_model(load_spec(spec_path)))


def laws_of(laws) -> tuple[str, ...]:
    """The laws the firmware runs: those the spec has gains for."""
    return tuple(law for law in LAWS if law in laws.spec.controllers)


def _vector(token: str, key: str) -> np.ndarray:
    name, _, values = token.partition("=")
    if name != key:
        raise FirmwareError(f"expected {key}=..., got {token!r}")
    return np.array([float(v) for v in values.split(",")])


def parse_output(text: str) -> TargetOutput:
    """The firmware's line records (see main.c) as arrays."""
    scenario: dict[str, str] = {}
    instructions_per_tick = overhead = float("nan")
    runs: dict[str, TargetRun] = {}
    rows: list[list[float]] = []
    law = None
    finished = False
    for line in text.splitlines():
        words = line.split()
        if not words:
            continue
        kind = words[0]
        if kind == "scenario":
            scenario = dict(w.split("=", 1) for w in words[1:])
        elif kind == "calibration":
            fields = dict(w.split("=", 1) for w in words[1:])
            instructions_per_tick = int(fields["instructions"]) / int(fields["ticks"])
            overhead = (
                instructions_per_tick
                * int(fields["empty_ticks"])
                / int(fields["empty_measurements"])
            )
        elif kind == "begin":
            law, rows = words[1], []
        elif kind == "s":
            rows.append([float(w) for w in words[1:]])
        elif kind in ("final", "peak", "cost"):
            if words[1] != law:
                raise FirmwareError(f"{kind} record for {words[1]} inside the run of {law}")
            if kind == "final":
                final = _vector(words[2], "e")
            elif kind == "peak":
                peak = _vector(words[2], "e")
            else:
                cost = {k: int(v) for k, v in (w.split("=", 1) for w in words[2:])}
        elif kind == "end":
            data = np.array(rows)
            n = (data.shape[1] - 1) // 2
            rate = float(scenario["rate_hz"])
            step = np.rint(data[:, 0] * rate).astype(int)
            runs[law] = TargetRun(
                law, step, data[:, 1 : 1 + n], data[:, 1 + n :], final, peak, cost
            )
            law = None
        elif kind == "done":
            finished = True
    if not finished:
        raise FirmwareError(f"the firmware did not finish; its output ended with:\n{text[-800:]}")
    return TargetOutput(scenario, instructions_per_tick, overhead, runs)


def check_scenario(scenario: dict[str, str], laws) -> None:
    """The firmware's hard-coded scenario is still the spec's (main.c cannot read YAML)."""
    spec = laws.spec
    values = spec.numeric_parameters
    sim = spec.simulation
    if scenario.get("robot") != spec.name:
        raise FirmwareError(
            f"the firmware runs {scenario.get('robot')!r}, the spec is {spec.name!r}"
        )
    expected = {
        "rate_hz": float(sim.rate_hz.xreplace(values)),
        "t_final": float(sim.t_final.xreplace(values)),
    }
    for key, value in expected.items():
        if float(scenario[key]) != value:
            raise FirmwareError(f"main.c runs {key} = {scenario[key]}, the spec says {value:g}")
    for key, exprs in (("q0", sim.q0), ("dq0", sim.dq0)):
        spec_values = [float(v.xreplace(values)) for v in exprs]
        # main.c holds them as float: equal to float rounding
        if not np.allclose(
            _vector(f"{key}={scenario[key]}", key), spec_values, rtol=1e-6, atol=1e-9
        ):
            raise FirmwareError(
                f"main.c starts from {key} = {scenario[key]}, the spec says {spec_values}"
            )


def desktop_runs(laws) -> dict:
    """The generated double C at the spec's rate, RK4 with zero-order hold, per law."""
    from pdcodegen.simulate.closed_loop import simulate

    quiet = lambda *a, **k: None  # noqa: E731
    return {law: simulate(laws, law, paths=("c",), log=quiet) for law in laws_of(laws)}


def compare(output: TargetOutput, desktop: dict) -> list[Comparison]:
    result = []
    if sorted(output.runs) != sorted(desktop):
        raise FirmwareError(
            f"the firmware ran {sorted(output.runs)}, the desktop {sorted(desktop)}"
        )
    for law in desktop:
        target = output.runs[law]
        sim = desktop[law]
        run = sim.runs["c"]
        joints = sim.metrics["joints"]
        deviation = np.max(np.abs(target.q - run.q[target.step]), axis=0)
        result.append(
            Comparison(
                law=law,
                target=target,
                desktop_final_error=np.array([j["final_error"] for j in joints]),
                desktop_peak_error=np.array([j["peak_error"] for j in joints]),
                max_deviation=deviation,
                samples=len(target.step),
                trajectory_instructions=output.instructions(law, "trajectory_ticks", "periods"),
                law_instructions=output.instructions(law, "law_ticks", "periods"),
                plant_instructions=output.instructions(law, "plant_ticks", "plant_calls"),
            )
        )
    return result


def markdown_table(comparisons: list[Comparison], robot: str = "twolink") -> str:
    lines = [
        "| law | joint | final error, target (float) | final error, desktop (double) "
        "| peak error, target | peak error, desktop | max \\|q_target − q_desktop\\| |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in comparisons:
        for i in range(len(c.max_deviation)):
            lines.append(
                f"| {c.law} | {i + 1} | {c.target.final_error[i]:.3e} rad "
                f"| {c.desktop_final_error[i]:.3e} rad | {c.target.peak_error[i]:.4f} rad "
                f"| {c.desktop_peak_error[i]:.4f} rad | {c.max_deviation[i]:.2e} rad |"
            )
    lines += [
        "",
        f"| law | `{robot}_desired_trajectory` | `{robot}_pdplus_<law>` "
        f"| control period (both) | `{robot}_forward_dynamics` (plant) |",
        "|---|---|---|---|---|",
    ]
    for c in comparisons:
        period = c.trajectory_instructions + c.law_instructions
        lines.append(
            f"| {c.law} | {c.trajectory_instructions:.0f} | {c.law_instructions:.0f} "
            f"| {period:.0f} | {c.plant_instructions:.0f} |"
        )
    return "\n".join(lines) + "\n"


RESULTS_HEADER = """\
# On-target run: generated float controller on QEMU's Cortex-M4F vs desktop double

Written by `python examples/firmware/run_on_target.py --write examples/firmware/results.md`.
The scenario of {spec} ({robot}), {rate} Hz, {t_final} s, RK4 plant with zero-order hold on
both sides; deviation taken over the {samples} samples the firmware prints (every {every} ms).
Errors are |q − q_d| (final: at t = {t_final} s; peak: over every step; for the paper's
two-link arm reached in the first second's transient from q(0) = 0 towards q_d(0) = (1, 0)).

Mean instructions per call, over the whole run, from SysTick under `qemu-system-arm -icount
shift=0` (one instruction per virtual nanosecond), calibrated on a loop of known length, with
the measurement's own overhead subtracted (see `measure.c`). They include newlib's `sinf`/`cosf`.
They count instructions, not cycles: QEMU does not model the Cortex-M4's pipeline, flash wait
states or FPU latencies, so no time on silicon is claimed.

"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--spec", type=Path, default=SPEC, help="the robot's spec (default derive/twolink.yaml)"
    )
    parser.add_argument("--build", type=Path, help="build folder (default build/<robot>)")
    parser.add_argument(
        "--gen-dir", type=Path, help="code generated with --precision float (default: derive)"
    )
    parser.add_argument("--timeout", type=float, default=120, help="QEMU time limit in seconds")
    parser.add_argument("--write", type=Path, help="also write the tables to this Markdown file")
    args = parser.parse_args(argv)

    missing = missing_tools()
    if missing:
        print(
            f"run_on_target: missing {', '.join(missing)} (apt-get install "
            "gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm)",
            file=sys.stderr,
        )
        return 2
    from pdcodegen.errors import PdcodegenError

    try:
        laws = spec_laws(args.spec)
    except PdcodegenError as error:
        print(f"run_on_target: {error}", file=sys.stderr)
        return 2
    build = args.build or HERE / "build" / laws.spec.name
    try:
        output = parse_output(build_and_run(build, args.gen_dir, args.timeout, args.spec))
        check_scenario(output.scenario, laws)
        comparisons = compare(output, desktop_runs(laws))
    except (FirmwareError, subprocess.TimeoutExpired) as error:
        print(f"run_on_target: {error}", file=sys.stderr)
        return 1
    table = markdown_table(comparisons, laws.spec.name)
    print(table, end="")
    if args.write:
        s = output.scenario
        rate = float(s["rate_hz"])
        text = RESULTS_HEADER.format(
            spec=args.spec.name, robot=laws.spec.name, rate=f"{rate:g}",
            t_final=f"{float(s['t_final']):g}", samples=comparisons[0].samples,
            every=f"{1000 * int(s['print_every']) / rate:g}",
        ) + table  # fmt: skip
        args.write.write_text(text, encoding="utf-8")
    failures = [f for c in comparisons for f in c.failures()]
    for failure in failures:
        print(f"run_on_target: FAIL {failure}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
