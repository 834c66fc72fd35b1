"""The Lyapunov function a run records, as each law's theory states it (or none).

A law's V is registered here by the law's `family`, as its obligations are in `prove.laws`: a
family with no entry (computed torque, whose closed loop is proven linear and exponentially
stable without a V of the robot's state; a law appended in a test) records none, and the run's
metrics and figures say so. Registered:

- PD+ (eq. 13-14): V = 1/2 de^T M(q) de + sum_i int_0^e_i s k_p,i(s) ds along any q_d, with the
  closed form of the integral from the control stage (`control.shape_integral.integral`, the one
  the proof stage checks), so the V plotted is the V proven non-increasing;
- PD + gravity (Takegaki-Arimoto): V = 1/2 dq^T M(q) dq + 1/2 e^T Kp e, a Lyapunov function of
  the closed loop for a constant q_d only: for a moving q_d none is recorded.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..control import pd_gravity, pdplus
from ..control.shape_integral import integral


@dataclass(frozen=True)
class Lyapunov:
    """V along a run: `value(q, dq, q_d, dq_d, mass)` of one sample, and what V is, in words."""

    text: str
    value: Callable


def _potentials(law, gains) -> list[Callable[[float], float]]:
    """int_0^e_i s k_p,i(s) ds per joint, numeric, from the closed form of the law's kp shape."""
    closed = integral(law.kp_shape)
    x = sp.Symbol("x", real=True)
    n = len(gains["kp"])
    parameters = gains.get("alpha", (1.0,) * n)  # a shape without a parameter ignores it
    return [
        sp.lambdify(
            x, closed.at(x, sp.Float(gains["kp"][i], 17), sp.Float(parameters[i], 17)), "math"
        )
        for i in range(n)
    ]


def _pdplus(laws, law, gains) -> Lyapunov:
    potential = _potentials(law, gains)

    def value(q, dq, q_d, dq_d, mass):
        de = dq - dq_d
        e = q - q_d
        return 0.5 * de @ mass @ de + sum(p(float(x)) for p, x in zip(potential, e, strict=True))

    return Lyapunov("V = 1/2 de^T M(q) de + sum_i int_0^e_i s k_p,i(s) ds (eq. 13-14)", value)


def _pd_gravity(laws, law, gains) -> Lyapunov | None:
    trajectory = laws.trajectory
    constant = trajectory is not None and trajectory.dq_d.is_zero_matrix is True
    if not constant:
        return None  # V' = -dq^T Kv dq holds for a constant q_d only
    kp = np.asarray(gains["kp"], dtype=float)

    def value(q, dq, q_d, dq_d, mass):
        e = q - q_d
        return 0.5 * dq @ mass @ dq + 0.5 * float(e @ (kp * e))

    return Lyapunov("V = 1/2 dq^T M(q) dq + 1/2 e^T Kp e (constant q_d)", value)


# family -> V of the law's closed loop: an open table, as `prove.laws`'s obligations are
LYAPUNOV: dict[str, Callable] = {pdplus.FAMILY: _pdplus, pd_gravity.NAME: _pd_gravity}


def lyapunov_of(laws, law, gains: dict) -> Lyapunov | None:
    """The law's V for these gains (argument -> per-joint floats) and the spec's q_d, or None."""
    make = LYAPUNOV.get(law.family)
    return make(laws, law, gains) if make is not None else None
