"""Identification: the base parameters of a spec's robot from logged (t, q, dq, [ddq], tau).

`pdcodegen identify SPEC DATA.csv` (docs/identify.md), in stages:

1. `data.read_log`: the CSV, validated strictly (it is untrusted input).
2. `filtering.states`: the samples the regression uses: as logged when the log has ddq, else
   ddq differentiated from dq by a Savitzky-Golay filter, with q, dq and tau filtered alike
   (parallel filtering) and the samples decimated.
3. `estimate.least_squares`: OLS of the base parameters theta_b = beta theta
   (`model.regressor.base_parameters`) on the stacked base regressor at the logged states
   (dq_r = dq, ddq_r = ddq: the inverse dynamics), with standard deviations, the condition
   number and the residuals.
4. `report`: identify.md and identify.json; `spec_writer`: `--write-spec`, a spec with the
   standard parameters closest to the spec's own that have the identified base parameters.

The regressor, the standard parameters and the base parameters are `model.regressor`'s, on the
spec's chain (run-time parameters, if any, at the spec's values).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import PdcodegenError
from ..model.chain import build_chain
from .data import MAX_DATA_BYTES, DataError, Log, read_log
from .filtering import Acceleration, States

MIN_EXTRA_SAMPLES = 10  # the regression needs at least 2 r + this many samples


class IdentifyError(PdcodegenError):
    """Identification cannot do what was asked (exit 2): names what and why."""


@dataclass(frozen=True)
class Identification:
    """Everything `pdcodegen identify` found; `files()` renders the result folder."""

    spec: object  # RobotSpec
    chain: object  # the numeric Chain the regressor was built on
    layout: object  # regressor.Layout
    base: object  # regressor.BaseParameters
    log: Log
    states: States
    estimate: object  # estimate.Estimate
    theta_spec: np.ndarray  # the spec's standard parameters, p
    base_spec: np.ndarray  # the spec's base parameters, beta theta_spec, r

    @property
    def acceleration(self) -> Acceleration:
        return self.states.acceleration

    def files(self, written=None) -> dict[str, str]:
        """identify.md and identify.json (`written`: the `spec_writer.IdentifiedSpec` that
        --write-spec writes, or None)."""
        from .report import render_files

        return render_files(self, written)

    def data_record(self) -> dict:
        from ..safe_text import visible

        return {"file": visible(Path(self.log.path).name), "sha256": self.log.sha256}

    def summary_lines(self) -> list[str]:
        from .report import summary_lines

        return summary_lines(self)


def needed_samples(rank: int) -> int:
    """Samples the regression needs for `rank` base parameters: twice as many, plus 10."""
    return 2 * rank + MIN_EXTRA_SAMPLES


def identify(
    spec,
    data_path: str | Path,
    *,
    window_s: float | None = None,
    armature: bool | None = None,
    friction: bool | None = None,
    log=None,
) -> Identification:
    """Identify the base parameters of `spec`'s robot (a `RobotSpec` with values) from the log
    at `data_path`. `window_s`: the derivative filter's window (default ~40 ms); `armature`,
    `friction`: also identify them (default: when the spec's robot has any). Raises
    `DataError` / `IdentifyError` (exit 2) for bad data or a request that cannot be met."""
    from ..model import regressor
    from . import estimate, filtering

    say = log or (lambda *a, **k: None)
    spec.require_values("identification")
    chain = build_chain(spec)  # run-time parameters at their values: Chain.value
    data = read_log(data_path, chain.ndof)  # the file's format first: fast, before the model
    if data.ddq is None:
        filtering.check_uniform(data)
    lay = regressor.layout(chain, armature, friction)
    say(f"identify: {spec.name}: {data.rows} samples, {len(lay.names)} standard parameters")
    base = regressor.base_parameters(chain, armature=lay.armature, friction=lay.friction)
    need = needed_samples(base.rank)
    if data.ddq is None:
        step = filtering.check_uniform(data)
        window = filtering.window_samples(step, window_s, data.path)
        raw = filtering.needed_samples(need, window)
        if data.rows < raw:
            raise DataError(
                data.path, "", f"{data.rows} samples; the {base.rank} base parameters need "
                f"{need} samples in the regression (2 r + {MIN_EXTRA_SAMPLES}), and without "
                f"ddq the derivative filter (window {window}) keeps every "
                f"{(window + 1) // 2}th sample: log at least {raw} samples, or give ddq"
            )  # fmt: skip
    elif data.rows < need:
        raise DataError(
            data.path, "", f"{data.rows} samples; the {base.rank} base parameters of "
            f"{spec.name} need at least {need} (2 r + {MIN_EXTRA_SAMPLES})"
        )  # fmt: skip
    states = filtering.states(data, window_s)
    say(f"identify: {base.rank} base parameters; {states.acceleration.sentence()}")
    function = regressor.regressor_function(chain, lay.armature, lay.friction)
    result = estimate.least_squares(function, base, states, data.path)
    theta_spec = np.asarray(
        regressor.standard_parameters(chain, lay.armature, lay.friction), dtype=float
    )
    return Identification(
        spec=spec,
        chain=chain,
        layout=lay,
        base=base,
        log=data,
        states=states,
        estimate=result,
        theta_spec=theta_spec,
        base_spec=base.values(theta_spec),
    )


__all__ = [
    "MAX_DATA_BYTES",
    "DataError",
    "Identification",
    "IdentifyError",
    "identify",
    "needed_samples",
    "read_log",
]
