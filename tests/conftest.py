"""Shared fixtures: each spec in derive/ is derived at most once per test session."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from pdcodegen.model.closed_form import Dynamics, derive
from pdcodegen.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def derived():
    """`derived(name, symbolic=False)`: the `Dynamics` of derive/<name>.yaml, cached."""
    cache: dict[tuple[str, bool], Dynamics] = {}

    def get(name: str, symbolic: bool = False) -> Dynamics:
        if (name, symbolic) not in cache:
            cache[name, symbolic] = derive(load_spec(ROOT / "derive" / f"{name}.yaml"), symbolic)
        return cache[name, symbolic]

    return get


@pytest.fixture(autouse=True, scope="session")
def private_cache_key(tmp_path_factory):
    """The tests never read or write the user's own cache key (~/.config/pdcodegen/cache.key);
    tests started as processes inherit the variable."""
    before = os.environ.get("PDCODEGEN_CACHE_KEY")
    os.environ["PDCODEGEN_CACHE_KEY"] = str(tmp_path_factory.mktemp("cache-key") / "cache.key")
    yield
    if before is None:
        os.environ.pop("PDCODEGEN_CACHE_KEY", None)
    else:
        os.environ["PDCODEGEN_CACHE_KEY"] = before


@pytest.fixture
def crawling_clock(monkeypatch):
    """`crawling_clock()` from then on makes every reading of time.monotonic / perf_counter
    1000 s later than the one before: a machine under any load, for tests that budgets are
    counts and never seconds."""
    import time

    def start() -> None:
        clock = {"now": 0.0}

        def crawling() -> float:
            clock["now"] += 1000.0
            return clock["now"]

        monkeypatch.setattr(time, "monotonic", crawling)
        monkeypatch.setattr(time, "perf_counter", crawling)

    return start


# MuJoCo fixes its OpenGL backend when it is first imported: import it the way pdcodegen does
# (an offscreen backend) before any test module imports it on its own
from pdcodegen.mujoco_import import import_mujoco  # noqa: E402

import_mujoco()
# rendering the motion costs seconds a run: the tests of `simulate` skip it unless they test it
os.environ.setdefault("PDCODEGEN_NO_RENDER", "1")
