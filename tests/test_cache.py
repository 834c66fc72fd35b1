"""The cache of generated code, compiled kernels and figures behind `simulate` and `report`."""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

import pdcodegen.emit
from pdcodegen.control.laws import build_control_laws
from pdcodegen.model import build_model
from pdcodegen.simulate import cache as cache_module
from pdcodegen.simulate import closed_loop, plots
from pdcodegen.simulate.cache import Cache, default_root
from pdcodegen.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
ONELINK = ROOT / "derive" / "onelink.yaml"


def quiet(*args, **kwargs):
    pass


def _short_onelink(folder: Path, extra: str = "") -> Path:
    """The one-link spec over 0.5 s (a short run), with `extra` text appended."""
    path = folder / "onelink.yaml"
    path.write_text(ONELINK.read_text().replace("t_final: 20", "t_final: 0.5") + extra)
    return path


def _laws(path: Path):
    return build_control_laws(build_model(load_spec(path)))


@pytest.fixture
def spec_path(tmp_path):
    return _short_onelink(tmp_path)


@pytest.fixture
def no_rebuild(monkeypatch):
    """After this, deriving or compiling fails the test: only a cache hit can simulate."""

    def fail(*args, **kwargs):
        raise AssertionError("derived or compiled although the cache should have hit")

    def arm():
        monkeypatch.setattr(pdcodegen.emit, "emit_code", fail)
        monkeypatch.setattr(closed_loop, "_compile_closed_loop", fail)

    return arm


def _entries(root: Path, kind: str = "kernels") -> list[Path]:
    return sorted(p for p in root.iterdir() if p.name.startswith(f"{kind}-"))


def test_second_simulate_skips_derivation_and_compilation(tmp_path, spec_path, no_rebuild):
    cache = Cache(tmp_path / "cache", log=quiet)
    laws = _laws(spec_path)
    first = closed_loop.simulate(laws, "linear", log=quiet, cache=cache)
    assert not first.cached and len(_entries(cache.root)) == 1
    no_rebuild()
    lines = []
    second = closed_loop.simulate(_laws(spec_path), "linear", log=lines.append, cache=cache)
    assert second.cached
    assert any("from the cache" in line for line in lines)
    assert second.metrics == first.metrics
    for path in first.runs:
        np.testing.assert_array_equal(second.runs[path].q, first.runs[path].q)


def test_cached_code_is_the_code_emit_writes(tmp_path, spec_path):
    cache = Cache(tmp_path / "cache", log=quiet)
    laws = _laws(spec_path)
    closed_loop.simulate(laws, "linear", log=quiet, cache=cache)
    stored = cache.get("kernels", closed_loop.kernel_cache_key(laws, with_c=True))
    for name, text in pdcodegen.emit.emit_code(laws).items():
        assert stored[name] == text.encode()


def test_a_changed_spec_never_hits(tmp_path, spec_path):
    cache = Cache(tmp_path / "cache", log=quiet)
    closed_loop.simulate(_laws(spec_path), "linear", log=quiet, cache=cache)
    # a comment only: same robot, other text; a different mass: another robot
    for k, extra in enumerate(("\n# a comment\n", "")):
        folder = tmp_path / f"v{k}"
        folder.mkdir()
        path = _short_onelink(folder, extra)
        if not extra:
            path.write_text(path.read_text().replace("m: 2 ", "m: 3 "))
        result = closed_loop.simulate(_laws(path), "linear", log=quiet, cache=cache)
        assert not result.cached
    assert len(_entries(cache.root)) == 3


@pytest.mark.parametrize(
    "change",
    [
        ("tool_versions", lambda: {"pdcodegen": "99.0", "sympy": "1", "casadi": "1"}),
        ("generator_sha256", lambda: "0" * 64),
        ("compiler_identity", lambda: "cc (another compiler) 1.0"),
    ],
    ids=["tool-version", "generator-source", "compiler"],
)
def test_a_changed_tool_never_hits(tmp_path, spec_path, monkeypatch, change):
    cache = Cache(tmp_path / "cache", log=quiet)
    laws = _laws(spec_path)
    assert not closed_loop.simulate(laws, "linear", log=quiet, cache=cache).cached
    assert closed_loop.simulate(laws, "linear", log=quiet, cache=cache).cached
    monkeypatch.setattr(cache_module, change[0], change[1])
    assert not closed_loop.simulate(laws, "linear", log=quiet, cache=cache).cached
    assert len(_entries(cache.root)) == 2


def _corrupt(entry: Path, how: str) -> None:
    py = next(entry.glob("*.py"))
    if how == "flipped-byte":
        library = next(entry.glob("*.so"))
        data = bytearray(library.read_bytes())
        data[len(data) // 2] ^= 0x01
        library.write_bytes(bytes(data))
    elif how == "code-edited":
        # were the entry used, this would end the test run: it must never execute
        py.write_text(py.read_text() + "\nraise SystemExit('corrupt cache entry executed')\n")
    elif how == "truncated":
        py.write_bytes(py.read_bytes()[:100])
    elif how == "extra-file":
        (entry / "extra.txt").write_text("x")
    elif how == "no-listing":
        (entry / "entry.json").unlink()
    elif how == "listing-garbage":
        (entry / "entry.json").write_text("{not json")
    elif how == "other-key":
        listing = (entry / "entry.json").read_text()
        (entry / "entry.json").write_text(listing.replace('"spec_sha256": "', '"spec_sha256": "0'))


CORRUPTIONS = (
    "flipped-byte",
    "code-edited",
    "truncated",
    "extra-file",
    "no-listing",
    "listing-garbage",
    "other-key",
)


@pytest.mark.parametrize("how", CORRUPTIONS)
def test_a_corrupt_entry_is_never_used_and_is_replaced(tmp_path, spec_path, how):
    cache = Cache(tmp_path / "cache", log=quiet)
    laws = _laws(spec_path)
    first = closed_loop.simulate(laws, "linear", log=quiet, cache=cache)
    (entry,) = _entries(cache.root)
    _corrupt(entry, how)
    again = closed_loop.simulate(laws, "linear", log=quiet, cache=cache)
    assert not again.cached
    assert again.metrics == first.metrics
    (entry,) = _entries(cache.root)  # replaced by an intact one, nothing left over
    assert sorted(p.name for p in cache.root.iterdir()) == [entry.name]
    assert closed_loop.simulate(laws, "linear", log=quiet, cache=cache).cached


def _put_many(root: str, worker: int, rounds: int) -> None:
    cache = Cache(root, log=quiet)
    rng = np.random.default_rng(worker)
    payload = {"a.bin": bytes(range(256)) * 400, "b.txt": b"same content for every writer"}
    for _ in range(rounds):
        cache.put("kernels", {"k": 1}, payload)
        got = cache.get("kernels", {"k": 1})
        assert got is None or got == payload
        time.sleep(float(rng.uniform(0, 0.002)))


def test_concurrent_writers_leave_one_intact_entry(tmp_path):
    root = tmp_path / "cache"
    context = multiprocessing.get_context("fork")
    workers = [context.Process(target=_put_many, args=(str(root), w, 25)) for w in range(4)]
    for w in workers:
        w.start()
    for w in workers:
        w.join(timeout=120)
        assert w.exitcode == 0
    cache = Cache(root, log=quiet)
    assert cache.get("kernels", {"k": 1})["b.txt"] == b"same content for every writer"
    assert [p.name for p in root.iterdir()] == [cache.entry_path("kernels", {"k": 1}).name]


def test_writing_never_touches_files_of_the_user(tmp_path):
    root = tmp_path / "cache"
    root.mkdir(mode=0o700)
    mine = {
        "notes.txt": b"my notes",
        "kernels-mine/data.txt": b"not a cache entry: the name is not kernels-<sha256>",
        ".pdcodegen-staging-mine/fresh.txt": b"new: not debris of a killed run",
        ".staging-old/kept.txt": b"old, but not a name the cache uses",
    }
    for name, data in mine.items():
        (root / name).parent.mkdir(exist_ok=True)
        (root / name).write_bytes(data)
    two_hours_ago = time.time() - 7200
    os.utime(root / ".staging-old", (two_hours_ago, two_hours_ago))
    cache = Cache(root, log=quiet)
    key = {"k": 2}
    cache.put("kernels", key, {"x": b"1"})
    _corrupt_listing = cache.entry_path("kernels", key) / "entry.json"
    _corrupt_listing.write_text("garbage")
    assert cache.get("kernels", key) is None
    cache.put("kernels", key, {"x": b"2"})
    assert cache.get("kernels", key) == {"x": b"2"}
    for name, data in mine.items():
        assert (root / name).read_bytes() == data


def test_debris_of_a_killed_run_is_removed_after_an_hour(tmp_path):
    root = tmp_path / "cache"
    cache = Cache(root, log=quiet)
    assert cache.usable()
    old, fresh = root / ".pdcodegen-staging-old", root / ".pdcodegen-retired-fresh"
    for folder in (old, fresh):
        folder.mkdir()
        (folder / "f").write_text("x")
    two_hours_ago = time.time() - 7200
    os.utime(old, (two_hours_ago, two_hours_ago))
    cache.put("kernels", {"k": 3}, {"x": b"1"})
    assert not old.exists() and fresh.exists()


def test_a_root_others_may_write_is_not_used(tmp_path, spec_path):
    root = tmp_path / "shared"
    root.mkdir()
    root.chmod(0o777)
    lines = []
    cache = Cache(root, log=lines.append)
    result = closed_loop.simulate(_laws(spec_path), "linear", log=quiet, cache=cache)
    assert not result.cached
    assert list(root.iterdir()) == []
    assert any("others may write" in line for line in lines)


def test_a_symlinked_root_is_not_used(tmp_path):
    (tmp_path / "real").mkdir(mode=0o700)
    (tmp_path / "link").symlink_to(tmp_path / "real")
    cache = Cache(tmp_path / "link", log=quiet)
    assert not cache.usable()
    assert cache.put("kernels", {"k": 4}, {"x": b"1"}) is None
    assert list((tmp_path / "real").iterdir()) == []


def test_default_root(monkeypatch, tmp_path):
    monkeypatch.setenv("PDCODEGEN_CACHE_DIR", str(tmp_path / "explicit"))
    assert default_root() == tmp_path / "explicit"
    monkeypatch.delenv("PDCODEGEN_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_root() == tmp_path / "xdg" / "pdcodegen"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/not/allowed")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert default_root() == tmp_path / "home" / ".cache" / "pdcodegen"


def test_figures_come_from_the_cache_only_for_the_same_data(tmp_path, spec_path, monkeypatch):
    cache = Cache(tmp_path / "cache", log=quiet)
    result = closed_loop.simulate(_laws(spec_path), "linear", log=quiet, cache=cache)
    joint_types = ("revolute",)
    drawn = plots.cached_figures(result, joint_types, cache)
    assert drawn == plots.scenario_figures(result, joint_types)  # deterministic bytes

    def fail(*args, **kwargs):
        raise AssertionError("drew figures although the cache should have hit")

    real = plots.scenario_figures
    monkeypatch.setattr(plots, "scenario_figures", fail)
    assert plots.cached_figures(result, joint_types, cache) == drawn
    result.runs["python"].q[5, 0] += 1e-12  # one number of the data differs: drawn afresh
    monkeypatch.setattr(plots, "scenario_figures", real)
    assert plots.cached_figures(result, joint_types, cache) == real(result, joint_types)
    assert len(_entries(cache.root, "figures")) == 2


def _cli(spec: Path, out: Path, cache_dir: Path, *flags: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pdcodegen", "simulate", str(spec), "--controller", "linear"]
        + ["-o", str(out), *flags],
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "PDCODEGEN_CACHE_DIR": str(cache_dir)},
    )


def test_cli_no_cache_neither_reads_nor_writes(tmp_path, spec_path):
    cache_dir = tmp_path / "cache"
    done = _cli(spec_path, tmp_path / "a", cache_dir, "--no-cache")
    assert done.returncode == 0, done.stderr
    assert not cache_dir.exists()
    done = _cli(spec_path, tmp_path / "b", cache_dir)
    assert done.returncode == 0, done.stderr
    assert len(_entries(cache_dir)) == 1 and len(_entries(cache_dir, "figures")) == 1
    # the cached run writes the same files as the uncached one
    for name in ("metrics.json", "trajectory.csv", "torque.png", "lyapunov.png"):
        a = (tmp_path / "a" / "onelink" / "linear" / name).read_bytes()
        assert a == (tmp_path / "b" / "onelink" / "linear" / name).read_bytes(), name


# -- trust: the cache runs only code this user wrote (docs/hardening.md, threat model) -------

MARKER_PY = "open({marker!r}, 'w').write('planted Python ran')\n"
MARKER_C = """#include <stdio.h>
__attribute__((constructor)) static void planted(void)
{{
    FILE *f = fopen("{marker}", "w");
    if (f) {{ fputs("planted constructor ran", f); fclose(f); }}
}}
"""


def _planted_files(entry: Path, marker: Path, folder: Path) -> dict[str, bytes]:
    """The files of `entry` with its Python module and shared object replaced by code that
    writes `marker` when it is imported or loaded."""
    files = {p.name: p.read_bytes() for p in entry.iterdir() if p.name != "entry.json"}
    (py,) = [n for n in files if n.endswith(".py")]
    (so,) = [n for n in files if n.endswith(".so")]
    files[py] = MARKER_PY.format(marker=str(marker)).encode()
    source = folder / "planted.c"
    source.write_text(MARKER_C.format(marker=str(marker)))
    subprocess.run(
        ["cc", "-shared", "-fPIC", str(source), "-o", str(folder / "planted.so")], check=True
    )
    files[so] = (folder / "planted.so").read_bytes()
    return files


def _plant(entry: Path, files: dict[str, bytes], listing: dict) -> None:
    """What an attacker writes: the files and an entry.json whose hashes match them."""
    entry.mkdir(mode=0o755)
    for name, data in files.items():
        (entry / name).write_bytes(data)
    listing = dict(listing)
    listing["files"] = {n: hashlib.sha256(d).hexdigest() for n, d in files.items()}
    (entry / "entry.json").write_text(json.dumps(listing, indent=1, sort_keys=True) + "\n")


def _listing(entry: Path) -> dict:
    return json.loads((entry / "entry.json").read_text())


def test_a_same_user_rehashed_entry_is_never_run(tmp_path, spec_path):
    """Changed code with matching SHA-256s but no valid HMAC: rebuilt, never imported or loaded."""
    cache = Cache(tmp_path / "cache", log=quiet)
    laws = _laws(spec_path)
    first = closed_loop.simulate(laws, "linear", log=quiet, cache=cache)
    (entry,) = _entries(cache.root)
    marker = tmp_path / "marker"
    files = _planted_files(entry, marker, tmp_path)
    listing = _listing(entry)
    for forged_mac in (listing["mac"], "0" * 64, None):
        shutil.rmtree(entry)
        forged = {k: v for k, v in listing.items() if k != "mac"}
        if forged_mac:
            forged["mac"] = forged_mac
        _plant(entry, files, forged)
        entry.chmod(0o700)
        lines = []
        cache = Cache(cache.root, log=lines.append)
        again = closed_loop.simulate(_laws(spec_path), "linear", log=quiet, cache=cache)
        assert not again.cached and again.metrics == first.metrics
        assert not marker.exists()
        assert any("not authenticated" in line for line in lines), lines
        assert closed_loop.simulate(laws, "linear", log=quiet, cache=cache).cached


def test_an_entry_made_under_another_key_is_not_used(tmp_path, spec_path):
    root = tmp_path / "cache"
    mine = Cache(root, log=quiet, key_path=tmp_path / "a" / "cache.key")
    laws = _laws(spec_path)
    assert not closed_loop.simulate(laws, "linear", log=quiet, cache=mine).cached
    lines = []
    other = Cache(root, log=lines.append, key_path=tmp_path / "b" / "cache.key")
    assert not closed_loop.simulate(laws, "linear", log=quiet, cache=other).cached
    assert other.get("kernels", closed_loop.kernel_cache_key(laws, with_c=True)) is not None


@pytest.mark.parametrize("how", ["group-writable-file", "symlinked-file", "group-writable-folder"])
def test_entry_files_others_could_have_written_are_not_used(tmp_path, spec_path, how):
    cache = Cache(tmp_path / "cache", log=quiet)
    laws = _laws(spec_path)
    closed_loop.simulate(laws, "linear", log=quiet, cache=cache)
    (entry,) = _entries(cache.root)
    key = closed_loop.kernel_cache_key(laws, with_c=True)
    py = next(entry.glob("*.py"))
    if how == "group-writable-file":
        py.chmod(0o620)
    elif how == "symlinked-file":
        # the same bytes, elsewhere: a link is never followed, whatever it points to
        (tmp_path / "copy.py").write_bytes(py.read_bytes())
        py.unlink()
        py.symlink_to(tmp_path / "copy.py")
    else:
        entry.chmod(0o770)
    lines = []
    cache = Cache(cache.root, log=lines.append)
    assert cache.get("kernels", key) is None
    assert any("not used" in line for line in lines), lines
    assert not closed_loop.simulate(laws, "linear", log=quiet, cache=cache).cached
    assert cache.get("kernels", key) is not None  # rebuilt, intact


@pytest.mark.parametrize("how", ["mode-0644", "symlink", "folder-others-write", "short", "fifo"])
def test_a_key_others_could_know_disables_the_cache(tmp_path, spec_path, how):
    folder = tmp_path / "config"
    folder.mkdir(mode=0o700)
    key = folder / "cache.key"
    if how == "mode-0644":
        key.write_bytes(os.urandom(32))
        key.chmod(0o644)
    elif how == "symlink":
        (tmp_path / "real.key").write_bytes(os.urandom(32))
        (tmp_path / "real.key").chmod(0o600)
        key.symlink_to(tmp_path / "real.key")
    elif how == "folder-others-write":
        folder.chmod(0o777)
    elif how == "short":
        key.write_bytes(b"guessable")
        key.chmod(0o600)
    else:
        os.mkfifo(key, 0o600)  # must not block
    lines = []
    cache = Cache(tmp_path / "cache", log=lines.append, key_path=key)
    result = closed_loop.simulate(_laws(spec_path), "linear", log=quiet, cache=cache)
    assert not result.cached and not cache.usable()
    assert list((tmp_path / "cache").iterdir()) == []
    assert len(lines) == 1 and "key" in lines[0], lines


def test_the_key_is_created_private_once_by_concurrent_runs(tmp_path):
    from pdcodegen.simulate.cache import load_key

    path = tmp_path / "config" / "pdcodegen" / "cache.key"
    context = multiprocessing.get_context("fork")
    with context.Pool(4) as pool:
        keys = pool.map(load_key, [path] * 8)
    assert len(set(keys)) == 1 and len(keys[0]) == 32
    assert keys[0] == load_key(path)
    assert stat_mode(path) == 0o600 and stat_mode(path.parent) == 0o700
    assert sorted(p.name for p in path.parent.iterdir()) == ["cache.key"]


def stat_mode(path: Path) -> int:
    return path.stat().st_mode & 0o777


def test_default_key_path(monkeypatch, tmp_path):
    from pdcodegen.simulate.cache import default_key_path

    monkeypatch.setenv("PDCODEGEN_CACHE_KEY", str(tmp_path / "k"))
    assert default_key_path() == tmp_path / "k"
    monkeypatch.delenv("PDCODEGEN_CACHE_KEY")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "xdg"))
    assert default_key_path() == tmp_path / "xdg" / "pdcodegen" / "cache.key"
    monkeypatch.setenv("XDG_CONFIG_HOME", "relative")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert default_key_path() == tmp_path / "home" / ".config" / "pdcodegen" / "cache.key"


def _as_user(uid: int, gid: int, job, *args) -> None:
    """Run `job(*args)` in a child process with another user's identity."""
    pid = os.fork()
    if pid == 0:
        try:
            os.setgroups([])
            os.setgid(gid)
            os.setuid(uid)
            job(*args)
            os._exit(0)
        except BaseException:
            os._exit(1)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() != 0,
    reason="planting an entry as a second local user needs root to switch users",
)
def test_an_entry_another_local_user_planted_is_never_run(spec_path):
    """The issue's attack: the root was once world-writable; another user planted an entry whose
    hashes match its own code; the victim then made the root private again."""
    import pwd

    try:
        attacker = pwd.getpwnam("nobody")
    except KeyError:
        pytest.skip("no 'nobody' user to act as the second local user")
    # not under pytest's private temporary folder: the other user must reach the cache
    base = Path(tempfile.mkdtemp(prefix="pdcodegen-attack-", dir="/tmp"))
    try:
        base.chmod(0o755)
        shared = base / "drop"
        shared.mkdir()
        shared.chmod(0o777)  # where the planted code would leave its marker
        marker = shared / "marker"
        laws = _laws(spec_path)
        # what the attacker copies: a genuine entry of the same key, built elsewhere
        genuine = Cache(base / "genuine", log=quiet)
        closed_loop.simulate(laws, "linear", log=quiet, cache=genuine)
        (entry,) = _entries(genuine.root)
        files = _planted_files(entry, marker, base)
        listing = _listing(entry)

        root = base / "cache"
        root.mkdir()
        root.chmod(0o777)
        victim = Cache(root, log=quiet)
        assert not victim.usable()  # refused while others may write it
        target = root / entry.name
        _as_user(attacker.pw_uid, attacker.pw_gid, _plant, target, files, listing)
        assert target.stat().st_uid == attacker.pw_uid
        root.chmod(0o700)  # the victim follows the advice

        lines = []
        victim = Cache(root, log=lines.append)
        result = closed_loop.simulate(laws, "linear", log=lines.append, cache=victim)
        assert not result.cached
        assert not marker.exists(), "the planted code ran as the victim"
        assert not any("from the cache" in line for line in lines)
        assert any("owned by another user" in line for line in lines), lines
        assert any("moved an entry another user wrote aside" in line for line in lines), lines
        # the foreign entry is kept aside, not deleted; the victim's own entry is in place
        (aside,) = root.glob(".pdcodegen-foreign-*/" + entry.name)
        assert aside.stat().st_uid == attacker.pw_uid
        again = closed_loop.simulate(laws, "linear", log=quiet, cache=Cache(root, log=quiet))
        assert again.cached and not marker.exists()
    finally:
        shutil.rmtree(base, ignore_errors=True)
