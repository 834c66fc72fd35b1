"""A user cache of what `simulate` and `report` rebuild otherwise: generated code, compiled kernels.

An entry is a folder `<root>/<kind>-<sha256 of its key>/` holding its files and `entry.json`
(the key in full, the SHA-256 of every file, and an HMAC-SHA256 of that listing). The key names
everything the entry depends on: the spec's text (its SHA-256) and file name, the tool versions,
a hash of pdcodegen's own source and templates (so an edited checkout never reuses code an older
generator wrote), the Python, the platform and the C compiler.

Trust (the threat model is in docs/hardening.md): an entry holds code that `simulate` runs (a
Python module, a shared object), so an entry is used only when it is this user's own, unchanged
work. Every entry is authenticated by an HMAC under a per-user secret key (`key_path`: 32 random
bytes, mode 0600, outside the cache, on a path no other user can change), which another local
user cannot compute even with write access to the cache; and every file is read through a
descriptor opened without following links, whose `fstat` must show a regular file (or folder)
owned by this user that nobody else may write, so there is no check-then-open race. The bytes
checked are the bytes returned: the caller writes them into a private folder and loads them from
there. An entry that fails any check is never used: it is rebuilt, with one line saying why; an
entry of another user is moved aside (`.pdcodegen-foreign-*`), not deleted.

Writing never loses anything: an entry is built in a staging folder of its own under the root and
renamed into place in one step, so a concurrent or killed run sees the old entry, the new one or
none; the cache deletes only names it creates (`<kind>-<hex>`, `.pdcodegen-staging-*`, ...) in
its root, and refuses a root it does not own or that others may write (it then runs uncached).

The root is `$PDCODEGEN_CACHE_DIR`, else `$XDG_CACHE_HOME/pdcodegen`, else `~/.cache/pdcodegen`;
the key is `$PDCODEGEN_CACHE_KEY`, else `$XDG_CONFIG_HOME/pdcodegen/cache.key`, else
`~/.config/pdcodegen/cache.key`.
"""

from __future__ import annotations

import errno
import hashlib
import hmac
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
KEY_ENV_VAR = "PDCODEGEN_CACHE_KEY"
FORMAT = 2  # 2: entries carry an HMAC (format 1 entries are never read)
ENTRY = "entry.json"
KEY_BYTES = 32
_STAGING, _RETIRED, _FOREIGN = ".pdcodegen-staging-", ".pdcodegen-retired-", ".pdcodegen-foreign-"
_ENTRY_NAME = re.compile(r"[a-z]+-[0-9a-f]{64}")
# staging folders older than this belong to a killed run (a build takes seconds), not a live one
_DEBRIS_AGE = 3600.0
# an entry file larger than this is not ours (a compiled kernel of 20 joints is a few MB)
MAX_FILE_BYTES = 256 * 1024 * 1024
_OPEN_FLAGS = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)


def _user_path(variable: str, xdg: str, home: str, *leaf: str) -> Path:
    """`$variable`, else `$xdg/<leaf>` (an absolute XDG base only), else `~/<home>/<leaf>`."""
    explicit = os.environ.get(variable)
    if explicit:
        return Path(explicit)
    base = os.environ.get(xdg)
    return (Path(base) if base and os.path.isabs(base) else Path.home() / home).joinpath(*leaf)


def default_root() -> Path:
    return _user_path(ENV_VAR, "XDG_CACHE_HOME", ".cache", "pdcodegen")


def default_key_path() -> Path:
    return _user_path(KEY_ENV_VAR, "XDG_CONFIG_HOME", ".config", "pdcodegen", "cache.key")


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


class Untrusted(Exception):
    """An object of the cache that this user did not write alone; the message says why."""


def _owned_problem(info: os.stat_result) -> str | None:
    """Why an object with this `fstat`/`lstat` is not this user's alone, or None."""
    if info.st_uid != os.geteuid():
        return "owned by another user"
    if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return "others may write to it"
    return None


def _safe_ancestors_problem(path: Path) -> str | None:
    """Why another user could replace something at `path` by renaming a folder above it, or None.

    Every folder from `/` to `path`'s parent must belong to this user or root and be writable by
    nobody else, unless it is sticky (`/tmp`): there others cannot rename what is not theirs."""
    real = Path(os.path.realpath(path.parent))
    for folder in (real, *real.parents):
        info = os.lstat(folder)
        if info.st_uid not in (0, os.geteuid()):
            return f"{visible(str(folder))} is owned by another user"
        if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH) and not info.st_mode & stat.S_ISVTX:
            return f"others may write to {visible(str(folder))}"
    return None


def _read_fd(fd: int, what: str, secret: bool = False) -> bytes:
    """The whole content of an opened regular file that is this user's alone (and that nobody
    else may read, when it is `secret`)."""
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        raise Untrusted(f"{what} is not a regular file")
    problem = _owned_problem(info)
    if problem:
        raise Untrusted(f"{what} is {problem}")
    if secret and info.st_mode & 0o077:
        raise Untrusted(f"{what} may be read by others (chmod 600 it, or delete it)")
    if info.st_size > MAX_FILE_BYTES:
        raise Untrusted(f"{what} is larger than any entry pdcodegen writes")
    chunks, size = [], 0
    while chunk := os.read(fd, 1 << 20):
        size += len(chunk)
        if size > MAX_FILE_BYTES:
            raise Untrusted(f"{what} grew while it was read")
        chunks.append(chunk)
    return b"".join(chunks)


def _read_file(name: str, dir_fd: int | None = None, secret: bool = False) -> bytes:
    fd = os.open(name, _OPEN_FLAGS, dir_fd=dir_fd)
    try:
        return _read_fd(fd, name if dir_fd is not None else visible(name), secret)
    finally:
        os.close(fd)


def load_key(path: Path) -> bytes:
    """The user's cache key at `path`, created (0600, in a 0700 folder) when there is none.

    Raises `Untrusted` when the key or a folder above it could have been written by anyone else:
    a key another user chose would let that user authenticate entries."""
    os.makedirs(path.parent, mode=0o700, exist_ok=True)
    problem = _safe_ancestors_problem(path)
    if problem:
        raise Untrusted(problem)
    try:
        key = _read_file(str(path), secret=True)
    except FileNotFoundError:
        key = _create_key(path)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise Untrusted(f"{visible(str(path))} is a symbolic link") from exc
        raise
    if len(key) != KEY_BYTES:
        raise Untrusted(f"{visible(str(path))} is not a key pdcodegen wrote ({len(key)} bytes)")
    return key


def _create_key(path: Path) -> bytes:
    """Write a new random key next to `path` and link it into place: a concurrent run that wins
    the race keeps its key, and nobody ever reads a half-written one."""
    key = os.urandom(KEY_BYTES)
    fd, scratch = tempfile.mkstemp(prefix=".cache.key-", dir=path.parent)  # 0600
    try:
        os.write(fd, key)
        os.fsync(fd)
        os.close(fd)
        try:
            os.link(scratch, path)
        except FileExistsError:
            return _read_file(str(path), secret=True)
        return key
    finally:
        os.unlink(scratch)


class Cache:
    """Entries under `root`, authenticated with the key at `key_path`; `log` gets one line when
    the cache or an entry cannot be used, and why."""

    def __init__(
        self, root: str | Path | None = None, log=print, key_path: str | Path | None = None
    ):
        self.root = Path(root) if root is not None else default_root()
        self.key_path = Path(key_path) if key_path is not None else default_key_path()
        self.log = log
        self._usable: bool | None = None
        self._key = b""

    # -- the root and the key ---------------------------------------------------------------

    def usable(self) -> bool:
        """The root exists (created 0700), is a real folder, ours, and only we may write it; the
        key is ours alone."""
        if self._usable is None:
            why = self._root_problem()
            if why:
                self.log(f"cache: not used ({visible(str(self.root))}: {why})")
            else:
                try:
                    self._key = load_key(self.key_path)
                except (Untrusted, OSError) as exc:
                    why = str(exc) if isinstance(exc, Untrusted) else exc.strerror or str(exc)
                    self.log(f"cache: not used (key {visible(str(self.key_path))}: {why})")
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
        problem = _owned_problem(info)
        if problem:
            return problem
        if not os.access(self.root, os.W_OK | os.X_OK):
            return "not writable"
        return None

    def entry_path(self, kind: str, key: dict) -> Path:
        return self.root / f"{kind}-{_sha256(_canonical(key))}"

    def _mac(self, listing: dict) -> str:
        return hmac.new(self._key, _canonical(listing), hashlib.sha256).hexdigest()

    # -- reading ----------------------------------------------------------------------------

    def get(self, kind: str, key: dict) -> dict[str, bytes] | None:
        """The entry's files (name -> bytes) when it is this user's, authentic and intact."""
        if not self.usable():
            return None
        folder = self.entry_path(kind, key)
        try:
            return self._read_entry(folder, kind, key)
        except FileNotFoundError:
            return None
        except (Untrusted, OSError, ValueError) as exc:
            why = exc if isinstance(exc, Untrusted) else "unreadable or incomplete"
            self.log(f"cache: {folder.name[:16]}... not used ({why}); building it afresh")
            return None

    def _read_entry(self, folder: Path, kind: str, key: dict) -> dict[str, bytes]:
        """The files of the entry in `folder`; raises `Untrusted` (or OSError, ValueError) when
        it is not this user's authentic entry for `key`, FileNotFoundError when there is none."""
        try:
            fd = os.open(folder, _OPEN_FLAGS | os.O_DIRECTORY)
        except OSError as exc:
            if exc.errno in (errno.ELOOP, errno.ENOTDIR):
                raise Untrusted("not a folder") from exc
            raise
        try:
            problem = _owned_problem(os.fstat(fd))
            if problem:
                raise Untrusted(f"the folder is {problem}")
            listing = json.loads(_read_file(ENTRY, fd).decode("utf-8"))
            if not isinstance(listing, dict) or not isinstance(listing.get("mac"), str):
                raise Untrusted("not authenticated")
            mac = listing.pop("mac")
            if not hmac.compare_digest(mac, self._mac(listing)):
                raise Untrusted("not authenticated by this user's cache key")
            if listing.get("kind") != kind or _canonical(listing.get("key")) != _canonical(key):
                raise Untrusted("an entry of another key")
            listed = listing.get("files")
            if not isinstance(listed, dict) or set(os.listdir(fd)) - {ENTRY} != set(listed):
                raise Untrusted("its files differ from its listing")
            files = {}
            for filename, digest in listed.items():
                data = _read_file(filename, fd)
                if _sha256(data) != digest:
                    raise Untrusted(f"{filename} differs from its listing")
                files[filename] = data
            return files
        finally:
            os.close(fd)

    def _intact(self, folder: Path, kind: str, key: dict) -> bool:
        try:
            self._read_entry(folder, kind, key)
            return True
        except (Untrusted, OSError, ValueError):
            return False

    # -- writing ----------------------------------------------------------------------------

    def put(self, kind: str, key: dict, files: dict[str, bytes]) -> Path | None:
        """Store `files` as the entry for `key`; returns its folder, or None when not stored."""
        if not self.usable():
            return None
        target = self.entry_path(kind, key)
        staging = None
        try:
            self._remove_debris()
            staging = Path(tempfile.mkdtemp(prefix=_STAGING, dir=self.root))  # 0700
            for filename, data in files.items():
                _check_name(filename)
                _write_new(staging / filename, data)
            listing = {"kind": kind, "key": key, "files": {n: _sha256(d) for n, d in files.items()}}
            listing["mac"] = self._mac(listing)
            # written last: a staging folder without it is never complete
            _write_new(
                staging / ENTRY, (json.dumps(listing, indent=1, sort_keys=True) + "\n").encode()
            )
            if self._publish(staging, target, kind, key):
                staging = None
                return target
            return target if self._intact(target, kind, key) else None
        except OSError as exc:  # a full disk or the like: the run goes on uncached
            self.log(f"cache: could not store {target.name} ({exc.strerror or exc})")
            return None
        finally:
            if staging is not None:
                shutil.rmtree(staging, ignore_errors=True)

    def _publish(self, staging: Path, target: Path, kind: str, key: dict) -> bool:
        """Rename `staging` to `target`: True if ours is now in place, False if another is kept."""
        try:
            os.rename(staging, target)
            return True
        except OSError:
            pass  # target exists (a concurrent run won, or a stale, corrupt or foreign entry)
        if self._intact(target, kind, key):
            return False  # an intact entry of the same key: same content, keep it
        if not _ENTRY_NAME.fullmatch(target.name):
            return False
        try:
            foreign = _owned_problem(os.lstat(target)) is not None
        except OSError:
            foreign = False
        prefix = _FOREIGN if foreign else _RETIRED
        aside = Path(tempfile.mkdtemp(prefix=prefix, dir=target.parent)) / target.name
        try:
            os.rename(target, aside)  # move the bad entry aside in one step
        except OSError:
            shutil.rmtree(aside.parent, ignore_errors=True)
            return False
        if foreign:
            # not ours to delete: kept for the user to look at
            self.log(f"cache: moved an entry another user wrote aside to {visible(str(aside))}")
        try:
            os.rename(staging, target)
            return True
        except OSError:
            return False  # a concurrent run put its (intact) entry in first
        finally:
            if not foreign:
                _remove(aside.parent)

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


def _write_new(path: Path, data: bytes) -> None:
    """Create `path` (never through a link, never an existing file), 0600, holding `data`."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view) :]
    finally:
        os.close(fd)


def _remove(path: Path) -> None:
    """Delete a cache-owned name: a folder tree, or a file or link itself (not its target)."""
    try:
        if stat.S_ISDIR(os.lstat(path).st_mode):
            shutil.rmtree(path, ignore_errors=True)
        else:
            os.unlink(path)
    except OSError:
        pass
