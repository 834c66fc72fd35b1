"""A user cache of what `simulate` and `report` rebuild otherwise: generated code, compiled kernels.

An entry is a folder `<root>/<kind>-<sha256 of its key>/` holding its files and `entry.json`
(the key in full and the SHA-256 of every file). The key names everything the entry depends on:
the spec's text (its SHA-256) and file name, the tool versions, a hash of pdcodegen's own source
and templates (so an edited checkout never reuses code an older generator wrote), the Python,
the platform and the C compiler. An entry is used only when its `entry.json` holds that exact key,
the folder holds exactly the listed files and every file has its listed hash: a stale, partial or
corrupt entry is never used, it is rebuilt and replaced.

Writing never loses anything: an entry is built in a staging folder of its own under the root and
renamed into place in one step, so a concurrent or killed run sees the old entry, the new one or
none; the cache deletes only names it creates (`<kind>-<hex>`, `.pdcodegen-staging-*`, ...) in
its root, and refuses a root it does not own or that others may write (it then runs uncached).

The root is `$PDCODEGEN_CACHE_DIR`, else `$XDG_CACHE_HOME/pdcodegen`, else `~/.cache/pdcodegen`.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import re
import shutil
import stat
import subprocess
import sys
import tempfile
import time
from functools import cache
from pathlib import Path

from ..safe_text import visible
from ..versions import tool_versions

ENV_VAR = "PDCODEGEN_CACHE_DIR"
FORMAT = 1
ENTRY = "entry.json"
_STAGING, _RETIRED = ".pdcodegen-staging-", ".pdcodegen-retired-"
_ENTRY_NAME = re.compile(r"[a-z]+-[0-9a-f]{64}")
# staging folders older than this belong to a killed run (a build takes seconds), not a live one
_DEBRIS_AGE = 3600.0


def default_root() -> Path:
    explicit = os.environ.get(ENV_VAR)
    if explicit:
        return Path(explicit)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg and os.path.isabs(xdg) else Path.home() / ".cache"
    return base / "pdcodegen"


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@cache
def generator_sha256() -> str:
    """SHA-256 over pdcodegen's own source (Python, C driver) and templates, as they are now."""
    from ..templating import templates_dir

    package = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for base, patterns in ((package, ("*.py", "*.c")), (templates_dir(), ("*.jinja",))):
        files = sorted({p for pattern in patterns for p in base.rglob(pattern)})
        for path in files:
            digest.update(str(path.relative_to(base)).encode() + b"\0")
            digest.update(_sha256(path.read_bytes()).encode() + b"\0")
    return digest.hexdigest()


@cache
def compiler_identity() -> str:
    """`cc --version`'s first line: a compiled kernel is reused only with the same compiler."""
    try:
        done = subprocess.run(["cc", "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return "none"
    lines = done.stdout.strip().splitlines()
    return lines[0] if done.returncode == 0 and lines else "none"


def environment_key() -> dict:
    """What any entry depends on besides its own inputs."""
    return {
        "format": FORMAT,
        "tool_versions": tool_versions(),
        "generator_sha256": generator_sha256(),
        "python": sys.version,
        "platform": f"{sys.platform}-{platform.machine()}",
    }


class Cache:
    """Entries under `root`; `log` gets one line when the cache cannot be used, and why."""

    def __init__(self, root: str | Path | None = None, log=print):
        self.root = Path(root) if root is not None else default_root()
        self.log = log
        self._usable: bool | None = None

    # -- the root ---------------------------------------------------------------------------

    def usable(self) -> bool:
        """The root exists (created 0700), is a real folder, ours, and only we may write it."""
        if self._usable is None:
            why = self._root_problem()
            if why:
                self.log(f"cache: not used ({visible(str(self.root))}: {why})")
            self._usable = why is None
        return self._usable

    def _root_problem(self) -> str | None:
        try:
            os.makedirs(self.root, mode=0o700, exist_ok=True)
            info = os.lstat(self.root)
        except OSError as exc:
            return exc.strerror or str(exc)
        if stat.S_ISLNK(info.st_mode) or not stat.S_ISDIR(info.st_mode):
            return "not a folder (a symbolic link or a file)"
        if info.st_uid != os.getuid():
            return "owned by another user"
        if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
            return "others may write to it"
        if not os.access(self.root, os.W_OK | os.X_OK):
            return "not writable"
        return None

    def entry_path(self, kind: str, key: dict) -> Path:
        return self.root / f"{kind}-{_sha256(_canonical(key))}"

    # -- reading ----------------------------------------------------------------------------

    def get(self, kind: str, key: dict) -> dict[str, bytes] | None:
        """The entry's files (name -> bytes) when it is complete and intact, else None."""
        if not self.usable():
            return None
        return _read_entry(self.entry_path(kind, key), kind, key)

    # -- writing ----------------------------------------------------------------------------

    def put(self, kind: str, key: dict, files: dict[str, bytes]) -> Path | None:
        """Store `files` as the entry for `key`; returns its folder, or None when not stored."""
        if not self.usable():
            return None
        target = self.entry_path(kind, key)
        staging = None
        try:
            self._remove_debris()
            staging = Path(tempfile.mkdtemp(prefix=_STAGING, dir=self.root))
            for filename, data in files.items():
                _check_name(filename)
                (staging / filename).write_bytes(data)
            listing = {"kind": kind, "key": key, "files": {n: _sha256(d) for n, d in files.items()}}
            # written last: a staging folder without it is never complete
            (staging / ENTRY).write_text(json.dumps(listing, indent=1, sort_keys=True) + "\n")
            if _publish(staging, target, kind, key):
                staging = None
                return target
            return target if _read_entry(target, kind, key) is not None else None
        except OSError as exc:  # a full disk or the like: the run goes on uncached
            self.log(f"cache: could not store {target.name} ({exc.strerror or exc})")
            return None
        finally:
            if staging is not None:
                shutil.rmtree(staging, ignore_errors=True)

    def _remove_debris(self) -> None:
        now = time.time()
        for path in self.root.iterdir():
            if path.name.startswith((_STAGING, _RETIRED)):
                try:
                    if now - os.lstat(path).st_mtime > _DEBRIS_AGE:
                        _remove(path)
                except OSError:
                    pass  # another run removed it first


def _canonical(value) -> bytes:
    return json.dumps(value, sort_keys=True, separators=(",", ":")).encode()


def _check_name(filename: str) -> None:
    if filename == ENTRY or "/" in filename or filename.startswith(".") or not filename:
        raise ValueError(f"not a cache file name: {filename!r}")


def _read_entry(folder: Path, kind: str, key: dict) -> dict[str, bytes] | None:
    try:
        info = os.lstat(folder)
    except OSError:
        return None
    if not stat.S_ISDIR(info.st_mode):
        return None
    try:
        listing = json.loads((folder / ENTRY).read_text(encoding="utf-8"))
        if (
            not isinstance(listing, dict)
            or listing.get("kind") != kind
            or _canonical(listing.get("key")) != _canonical(key)
            or not isinstance(listing.get("files"), dict)
        ):
            return None
        names = set(os.listdir(folder)) - {ENTRY}
        if names != set(listing["files"]):
            return None
        files = {}
        for filename, digest in listing["files"].items():
            path = folder / filename
            if not stat.S_ISREG(os.lstat(path).st_mode):
                return None
            data = path.read_bytes()
            if _sha256(data) != digest:
                return None
            files[filename] = data
        return files
    except (OSError, ValueError, UnicodeDecodeError):
        return None


def _publish(staging: Path, target: Path, kind: str, key: dict) -> bool:
    """Rename `staging` to `target`; True if ours is now in place, False if another's is kept."""
    try:
        os.rename(staging, target)
        return True
    except OSError:
        pass  # target exists (a concurrent run won, or a stale or corrupt entry is there)
    if _read_entry(target, kind, key) is not None:
        return False  # an intact entry of the same key: same content, keep it
    if not _ENTRY_NAME.fullmatch(target.name):
        return False
    retired = Path(tempfile.mkdtemp(prefix=_RETIRED, dir=target.parent)) / target.name
    try:
        os.rename(target, retired)  # move the bad entry aside in one step, then delete it
    except OSError:
        shutil.rmtree(retired.parent, ignore_errors=True)
        return False
    try:
        os.rename(staging, target)
        return True
    except OSError:
        return False  # a concurrent run put its (intact) entry in first
    finally:
        _remove(retired.parent)


def _remove(path: Path) -> None:
    """Delete a cache-owned name: a folder tree, or a file or link itself (not its target)."""
    try:
        if stat.S_ISDIR(os.lstat(path).st_mode):
            shutil.rmtree(path, ignore_errors=True)
        else:
            os.unlink(path)
    except OSError:
        pass
