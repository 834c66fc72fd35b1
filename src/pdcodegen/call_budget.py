"""A count of Python calls as the budget of SymPy work on expressions a spec may write itself.

A spec may define its own gain shapes; integrating, simplifying or taking limits of them has no
term count of its own, so every stage that does it (the control stage's closed-form integral,
the proof stage's shape lemmas, the simulation's Lyapunov function through the former) bounds it
by the number of Python function calls it makes, counted through `sys.setprofile`: a count, the
same for the same inputs on any machine, never seconds.
"""

from __future__ import annotations

import functools
import sys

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
