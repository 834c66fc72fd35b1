"""The states the regressor is evaluated at, from a log: as logged, or with ddq differentiated.

With ddq logged, every sample is used as it is (no filter, any sampling).

Without ddq, it is the derivative of dq by a zero-phase Savitzky-Golay filter
(`scipy.signal.savgol_filter`, cubic, `deriv=1`): each sample's ddq is the slope at its centre
of the cubic fitted by least squares to the L samples around it. The log must be uniformly
sampled (every step within `UNIFORM_TOLERANCE` of the median step), since the filter's weights
assume it. *Parallel filtering*: q, dq and tau pass through the same smoothing filter (the
same window, the same cubic, `deriv=0`), so the regressor, built from the filtered states and
the differentiated ddq, and the torque it is regressed on have seen the same filter, and the
filter's effect on the signals cancels in the regression (Gautier 1997).

Then `half = (L - 1) / 2` samples are dropped at each end (there the filter's window sticks out
of the log and the fit is one-sided) and the rest is **decimated** by `D = (L + 1) / 2`: the
smoothing makes neighbouring samples' noise correlated, and the standard deviations of the
least-squares estimate assume independent residuals. For the cubic Savitzky-Golay smoother the
autocorrelation of white noise passed through it is -0.04 at a lag of D (L = 41; -0.10 for the
smallest window, L = 7) and below 0.11 in magnitude at every lag beyond, so the decimated
samples' residuals are nearly independent; the smoothing has already cut each sample's noise
variance by a factor of about L / 2.2, so the standard deviations come out only 7 % (L = 41)
to 16 % (L = 7) larger than white residuals at every sample would give.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .data import DataError, Log

DEFAULT_WINDOW_S = 0.04  # seconds: the window of the Savitzky-Golay filter, ~ 40 ms
POLYORDER = 3
MIN_WINDOW = 5  # samples (odd, > POLYORDER)
MIN_DEFAULT_WINDOW = 7  # the default window never has fewer samples (slow logs)
MAX_WINDOW_S = 10.0  # --window at most this
# The filter is a direct convolution: its time grows with window x samples (a 10,001-sample
# window over 1e6 samples of 2 joints took 17 s per signal, 1,001 samples 0.8 s). 1,001 samples
# are 1 s at 1 kHz, 25 times the default window.
MAX_WINDOW_SAMPLES = 1001
UNIFORM_TOLERANCE = 0.01  # relative: every step within 1 % of the median step


@dataclass(frozen=True)
class Acceleration:
    """How ddq was obtained, and which samples the regression uses."""

    source: str  # "logged" | "savitzky-golay"
    window: int | None = None  # samples
    window_s: float | None = None
    polyorder: int | None = None
    decimation: int | None = None
    step: float | None = None  # the median sampling step, s
    trimmed: int | None = None  # samples dropped at each end

    def record(self) -> dict:
        if self.source == "logged":
            return {"source": "logged", "filtered": []}
        return {
            "source": "savitzky-golay",
            "window_samples": self.window,
            "window_s": self.window_s,
            "polyorder": self.polyorder,
            "deriv": 1,
            "mode": "interp",
            "sample_step_s": self.step,
            "filtered": ["q", "dq", "tau"],
            "trimmed_each_end": self.trimmed,
            "decimation": self.decimation,
        }

    def sentence(self) -> str:
        if self.source == "logged":
            return "ddq as logged (the ddq columns of the file); no filter, every sample used"
        return (
            f"ddq differentiated from dq by a zero-phase Savitzky-Golay filter (cubic, window "
            f"{self.window} samples = {self.window_s * 1000:.4g} ms at the log's step of "
            f"{self.step * 1000:.4g} ms); q, dq and tau smoothed by the same filter (parallel "
            f"filtering); {self.trimmed} samples dropped at each end, then every "
            f"{self.decimation}th sample used (decimation, so that the residuals are nearly "
            "independent)"
        )


@dataclass(frozen=True)
class States:
    """The samples the regression uses: (N, n) arrays, and the log's line of each."""

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    lines: np.ndarray
    acceleration: Acceleration

    @property
    def rows(self) -> int:
        return len(self.q)


def window_samples(step: float, window_s: float | None, path: str = "") -> int:
    """The odd number of samples nearest `window_s` (default `DEFAULT_WINDOW_S`, then at least
    `MIN_DEFAULT_WINDOW` and at most `MAX_WINDOW_SAMPLES`), at least `MIN_WINDOW`; `DataError`
    when a given `window_s` needs more than `MAX_WINDOW_SAMPLES`."""
    seconds = DEFAULT_WINDOW_S if window_s is None else window_s
    ratio = seconds / step  # step >= data.MIN_STEP_S and seconds <= MAX_WINDOW_S: finite
    if ratio > MAX_WINDOW_SAMPLES:
        if window_s is not None:
            raise DataError(
                path, "", f"--window {window_s:g} s is {ratio:.4g} samples at the log's step of "
                f"{step:.6g} s; the derivative filter takes at most {MAX_WINDOW_SAMPLES} "
                f"samples ({MAX_WINDOW_SAMPLES * step:.4g} s here): give a shorter --window"
            )  # fmt: skip
        return MAX_WINDOW_SAMPLES
    count = int(round(ratio))
    count += 1 - count % 2  # odd: a centred window
    least = MIN_DEFAULT_WINDOW if window_s is None else MIN_WINDOW
    return max(count, least)


def check_uniform(log: Log) -> float:
    """The median step of `log`; `DataError` naming the first step off it by more than
    `UNIFORM_TOLERANCE` (the derivative route needs uniform sampling)."""
    steps = np.diff(log.t)
    if steps.size == 0:
        raise DataError(log.path, "line 2", "one sample only")
    step = float(np.median(steps))
    off = np.abs(steps - step) > UNIFORM_TOLERANCE * step
    if off.any():
        k = int(np.argmax(off)) + 1
        raise DataError(
            log.path, f"line {log.lines[k]}, column t",
            f"the sampling is not uniform: step {steps[k - 1]:.6g} s from line "
            f"{log.lines[k - 1]}, median step {step:.6g} s (tolerance "
            f"{UNIFORM_TOLERANCE:.0%}); differentiating dq needs uniform sampling: resample the "
            f"log uniformly or log ddq1..ddq{log.ndof}",
        )  # fmt: skip
    return step


def needed_samples(equations_rows: int, window: int) -> int:
    """Samples a uniformly sampled log needs for `equations_rows` samples after trimming and
    decimation with a `window`-sample filter."""
    half, decimation = (window - 1) // 2, (window + 1) // 2
    return 2 * half + (equations_rows - 1) * decimation + 1


def states(log: Log, window_s: float | None = None) -> States:
    """The regression's samples: as logged when the log has ddq, else filtered (module doc)."""
    if log.ddq is not None:
        return States(log.q, log.dq, log.ddq, log.tau, log.lines, Acceleration("logged"))
    from scipy.signal import savgol_filter

    step = check_uniform(log)
    window = window_samples(step, window_s, log.path)
    if window > log.rows:
        raise DataError(
            log.path, "", f"{log.rows} samples, fewer than the {window} of the derivative "
            f"filter's window ({window * step * 1000:.4g} ms); log longer or give ddq"
        )  # fmt: skip

    def smooth(x: np.ndarray, deriv: int = 0) -> np.ndarray:
        return savgol_filter(x, window, POLYORDER, deriv=deriv, delta=step, axis=0, mode="interp")

    half, decimation = (window - 1) // 2, (window + 1) // 2
    keep = slice(half, log.rows - half, decimation)
    acceleration = Acceleration(
        source="savitzky-golay",
        window=window,
        window_s=window * step,
        polyorder=POLYORDER,
        decimation=decimation,
        step=step,
        trimmed=half,
    )
    return States(
        q=smooth(log.q)[keep],
        dq=smooth(log.dq)[keep],
        ddq=smooth(log.dq, deriv=1)[keep],
        tau=smooth(log.tau)[keep],
        lines=log.lines[keep],
        acceleration=acceleration,
    )
