"""Budgets of the proof stage: counts decide, a wall-clock guard only stops a run.

Every budget that can change an obligation's status counts work, never seconds: terms of a
reduced polynomial (`model.trigpoly.term_budget`), term operations (`model.trigpoly.work_budget`),
the closed form's size in all (`model.CLOSED_FORM_TOTAL_TERMS`), seeded states. So the report,
statuses included, is the same on any machine and under any load. An obligation over a count
budget is "not proven (budget)", never "proven".

SymPy work on expressions a spec may write itself (its own gain shapes: integrals, limits,
simplification) has no term count, so it is bounded by the number of Python function calls it
makes (`call_budget`, through `sys.setprofile`): a count as well, the same for the same inputs.

Behind the counts, a wall-clock guard (`safety_stop`) catches what they fail to bound: it never
turns into a status. It stops the whole run with `ProofTimeLimit` (exit status 3: the counts
should have bounded the obligation, a defect to report), naming the obligation. The limit is
generous (a loaded machine must never reach it on a run the counts allow), and uses SIGALRM, so
it applies in the main thread on POSIX; elsewhere it is a no-op and the counts alone apply.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

from ..call_budget import SHAPE_CALLS, CallBudgetExceeded, call_budget
from ..errors import PdcodegenError

__all__ = ["SHAPE_CALLS", "CallBudgetExceeded", "call_budget", "safety_stop"]

SAFETY_SECONDS = 1800.0  # per obligation; the largest allowed by the counts takes ~1 min idle
class ProofTimeLimit(PdcodegenError):
    """An obligation ran past the wall-clock safety stop: the run stops, no status is made up."""

    exit_status = 3

    def __init__(self, obligation: str, seconds: float):
        self.obligation, self.seconds = obligation, seconds
        super().__init__(
            f"prove: obligation {obligation} ran longer than {seconds:g} s; this limit is a "
            "safety stop, not a verdict (its count budgets should have bounded it: please "
            "report it); nothing was written"
        )


class _Expired(BaseException):
    """Raised by the alarm inside the obligation; a BaseException so that no `except
    Exception` of the checked code can swallow it."""


@contextmanager
def safety_stop(obligation: str, seconds: float | None = None):
    """Run the block; past `seconds` (default `SAFETY_SECONDS`) of wall-clock time raise
    `ProofTimeLimit`."""
    seconds = SAFETY_SECONDS if seconds is None else seconds
    usable = (
        seconds > 0
        and hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
        and signal.getitimer(signal.ITIMER_REAL)[0] == 0  # an enclosing limit already applies
    )
    if not usable:
        yield
        return

    def expire(signum, frame):
        raise _Expired

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    except _Expired:
        raise ProofTimeLimit(obligation, seconds) from None
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
