"""Ordinary least squares for the base parameters, with the standard deviations.

The regressor of the base parameters, Y_b(q, dq, dq, ddq) (n x r: the inverse dynamics,
dq_r = dq, ddq_r = ddq), is stacked over the N samples into W (N n x r, sample by sample,
joint by joint) and the torques into tau (N n), and

    theta_b = argmin |W theta_b - tau|^2,

solved by QR (never the normal equations): the samples are taken in chunks, each chunk's rows
appended to the triangular factor of the rows before (`qr([R; W_k tau_k])`), so memory stays
small whatever the log's length, and the augmented factor R = qr([W tau]) gives at once the
solution (R_11 theta_b = R_12) and the residual norm (|R_22|). Each column of [W tau] is
divided by a power of two at or above its largest entry before it enters the factor (exact, and
no overflow whatever the units), and W's columns are scaled to unit norm for the solution and
the condition number (QR keeps column norms: those of R's columns).

With e = tau - W theta_b the residual and m = N n equations,

    sigma^2 = |e|^2 / (m - r),    Cov(theta_b) = sigma^2 (W^T W)^-1 = sigma^2 R_11^-1 R_11^-T,

the textbook covariance for independent residuals of equal variance on every equation
(Gautier and Khalil's identification of the base parameters uses the same); std_k =
sqrt(Cov_kk), relative std = std_k / |theta_b,k|. The condition number is that of W with its
columns scaled to unit norm (the ratio of its extreme singular values): it does not depend on
the parameters' units, and a large one means some combination of base parameters is poorly
excited by the logged motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_triangular

from ..model.regressor import BaseParameters, evaluate
from .data import DataError
from .filtering import States

CHUNK = 4096  # samples per regressor evaluation
KEEP_BYTES = 200_000_000  # keep W for the residuals when it is at most this large, else recompute
MAX_CONDITION = 1e10  # a column-scaled W worse than this: the data do not excite every parameter


@dataclass(frozen=True)
class Estimate:
    """The least-squares estimate of the base parameters (in `BaseParameters.independent`'s
    order) and what the report says about it."""

    values: np.ndarray  # r
    covariance: np.ndarray  # r x r
    sigma: float  # the residual's standard deviation, sqrt(|e|^2 / (m - r))
    equations: int  # m = samples x joints
    samples: int
    condition: float  # of W, columns scaled to unit norm
    residual_rms: np.ndarray  # per joint
    residual_max: np.ndarray  # per joint, largest |e|
    torque_rms: np.ndarray  # per joint, of the regressed torque (for scale)

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))

    @property
    def relative_std(self) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            out = self.std / np.abs(self.values)
        return np.where(self.values != 0, out, np.inf)


def _rows(function, base: BaseParameters, states: States, a: int, b: int, path: str):
    dq = states.dq[a:b]
    y = evaluate(function, {"q": states.q[a:b], "dq": dq, "dq_r": dq, "ddq_r": states.ddq[a:b]})
    w = base.reduce(y).reshape(-1, base.rank)
    if not np.isfinite(w).all():  # the data's bounds keep it finite; this says where if not
        row = int(np.argwhere(~np.isfinite(w))[0][0]) // states.tau.shape[1]
        raise DataError(
            path, f"line {states.lines[a + row]}", "the regressor is not finite at this "
            "sample: its q, dq and ddq are too large for the spec's geometry"
        )  # fmt: skip
    return w


def _power_of_two(x: np.ndarray) -> np.ndarray:
    """The least power of two >= each x (1 for 0): a column scale that divides exactly."""
    positive = x > 0
    exponent = np.ceil(np.log2(np.where(positive, x, 1.0)))
    return np.where(positive, np.ldexp(1.0, exponent.astype(int)), 1.0)


def least_squares(function, base: BaseParameters, states: States, data_path: str) -> Estimate:
    """OLS of the base parameters on `states` (see the module doc); `DataError` when the data
    leave a base parameter unexcited (a zero column, or a condition number over
    `MAX_CONDITION`), or when their magnitudes would overflow the arithmetic.

    Floating-point overflow, division by zero and invalid operations raise instead of warning
    (underflow is harmless: it rounds a negligible term to 0)."""
    try:
        with np.errstate(over="raise", divide="raise", invalid="raise", under="ignore"):
            return _least_squares(function, base, states, data_path)
    except FloatingPointError as exc:
        raise DataError(
            data_path, "", f"the logged values are too large for the least squares in double "
            f"precision ({exc}); check the units of the log (s, rad or m, N m or N)"
        ) from None  # fmt: skip


def _least_squares(function, base: BaseParameters, states: States, data_path: str) -> Estimate:
    n, r, count = states.tau.shape[1], base.rank, states.rows
    names = base.base_names
    keep = count * n * r * 8 <= KEEP_BYTES
    kept: list[np.ndarray] = []
    # The factor is R of [W tau] with each column divided by a power of two at or above its
    # largest entry so far (exact: R of [W tau] S is R S), so no column's squares overflow or
    # drown the others in the Householder steps, whatever the units.
    factor = np.zeros((0, r + 1))
    column_scale = np.ones(r + 1)
    for a in range(0, count, CHUNK):
        b = min(a + CHUNK, count)
        w = _rows(function, base, states, a, b, data_path)
        block = np.column_stack([w, states.tau[a:b].reshape(-1)])
        scale = np.maximum(column_scale, _power_of_two(np.abs(block).max(axis=0)))
        factor = np.linalg.qr(np.vstack([factor * (column_scale / scale), block / scale]), "r")
        column_scale = scale
        if keep:
            kept.append(w)
    equations = count * n
    w_scale, tau_scale = column_scale[:r], column_scale[r]
    norms = np.linalg.norm(factor[:, :r], axis=0)  # of the scaled columns: each >= 1/2 or 0
    physical = norms * w_scale
    largest = physical.max() if r else 1.0
    for k in range(r):
        if not physical[k] > 1e-14 * largest:
            raise DataError(
                data_path, "", f"the logged motion does not excite the base parameter "
                f"{names[k]} at all (its regressor column is zero): log a motion that moves "
                "every joint, at several speeds and accelerations"
            )  # fmt: skip
    r11 = factor[:r, :r] / norms
    _, singular, vt = np.linalg.svd(r11)
    condition = float(singular[0] / singular[-1]) if singular[-1] > 0 else float("inf")
    if not condition <= MAX_CONDITION:
        weakest = np.argsort(-np.abs(vt[-1]))[:3]
        listed = ", ".join(names[k] for k in weakest)
        raise DataError(
            data_path, "", f"does not excite every base parameter: the scaled regressor's "
            f"condition number is {condition:.3g} (above {MAX_CONDITION:.0e}); least excited: "
            f"{listed[:60]}. Log a richer motion (all joints, several frequencies)"
        )  # fmt: skip
    scaled = solve_triangular(r11, factor[:r, r])
    values = scaled / norms / w_scale * tau_scale
    residual = float(abs(factor[r, r])) * tau_scale if factor.shape[0] > r else 0.0
    sigma = residual / np.sqrt(equations - r)
    inverse = solve_triangular(r11, np.eye(r))
    covariance = sigma**2 * (inverse @ inverse.T) / np.outer(physical, physical)

    squares = np.zeros(n)
    worst = np.zeros(n)
    for index, a in enumerate(range(0, count, CHUNK)):
        b = min(a + CHUNK, count)
        w = kept[index] if keep else _rows(function, base, states, a, b, data_path)
        e = (states.tau[a:b].reshape(-1) - w @ values).reshape(-1, n)
        squares += (e**2).sum(axis=0)
        worst = np.maximum(worst, np.abs(e).max(axis=0))
    return Estimate(
        values=values,
        covariance=covariance,
        sigma=float(sigma),
        equations=equations,
        samples=count,
        condition=condition,
        residual_rms=np.sqrt(squares / count),
        residual_max=worst,
        torque_rms=np.sqrt((states.tau**2).mean(axis=0)),
    )
