"""The Lyapunov function a run records: the law's own (`ControlLaw.lyapunov`), or none.

A law without one (computed torque, whose closed loop is proven linear and exponentially stable
without a V of the robot's state; PD + gravity along a moving q_d; a law appended in a test)
records none, and the run's metrics and figures say so.
"""

from __future__ import annotations

from ..call_budget import CallBudgetExceeded
from ..control.law import Lyapunov

__all__ = ["Lyapunov", "lyapunov_of"]


def lyapunov_of(laws, law, gains: dict) -> Lyapunov | None:
    """The law's V for these gains (argument -> per-joint floats) and the spec's q_d, or None
    (also where a spec's own gain shape has no closed-form integral within its call budget:
    nothing is recorded rather than a V that was not derived)."""
    if law.lyapunov is None:
        return None
    try:
        return law.lyapunov(laws, law, gains)
    except CallBudgetExceeded:
        return None
