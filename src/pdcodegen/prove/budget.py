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

import functools
import signal
import sys
import threading
from contextlib import contextmanager

from ..errors import PdcodegenError

SAFETY_SECONDS = 1800.0  # per obligation; the largest allowed by the counts takes ~1 min idle
# Python calls one gain-shape computation may make: the built-in shapes' integrals need about
# 1e5, a shape SymPy cannot integrate in closed form reaches this in ~30 s
SHAPE_CALLS = 20_000_000


class CallBudgetExceeded(Exception):
    """A SymPy computation made more Python calls than its budget (`call_budget`)."""

    def __init__(self, what: str, calls: int):
        self.calls = calls
        super().__init__(f"{what} made more than {calls} Python calls (its budget)")


def call_budget(what: str, calls: int | None = None):
    """Decorator: the function may make at most `calls` (default `SHAPE_CALLS`) Python calls,
    counted with `sys.setprofile`, else it raises `CallBudgetExceeded`. Where a profiler is
    already installed (cProfile, a debugger) the count is not taken: the budget is then off."""

    def decorate(function):
        @functools.wraps(function)
        def counted(*args, **kwargs):
            limit = SHAPE_CALLS if calls is None else calls
            previous = sys.getprofile()
            if previous is not None:
                return function(*args, **kwargs)
            made = 0

            def count(frame, event, arg):
                nonlocal made
                if event == "call":
                    made += 1
                    if made > limit:
                        raise CallBudgetExceeded(what, limit)

            sys.setprofile(count)
            try:
                return function(*args, **kwargs)
            finally:
                sys.setprofile(None)

        return counted

    return decorate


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
