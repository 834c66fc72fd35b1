"""Result folders: how every command writes its output without ever losing a user's files.

The one model, for every command: a command writes one *result folder* (`derive`:
`OUTDIR/<name>/`; `prove`: `OUTDIR/<name>/proof/`; `simulate`: `OUTDIR/<name>/<controller>/`;
`report`: `OUTDIR/`) holding its files and a `manifest.json` that lists each file with its
SHA-256. An existing result folder is replaced only when it holds exactly what its manifest
lists, unmodified: a file pdcodegen did not write, an edited file, a folder that holds no listed
file (an empty folder a user made there too), a symbolic link or a folder without a pdcodegen
manifest makes the command refuse (exit 2) and touch nothing. Every name is checked before any
work (a file name longer than the file system takes would fail only at the end).

A write that fails (a full disk, a quota) leaves what was there before: the new files are
removed, and so are the folders above the result that this write created, if still empty;
a folder that existed before is never removed.

Replacement is atomic: the new folder is written next to the old one under a name only
pdcodegen uses, then swapped in with one `renameat2(RENAME_EXCHANGE)` (Linux), so at every
instant the old or the new result is in place, complete. Writers into one parent folder take
an exclusive `flock` on it, so concurrent runs are serialised, and each removes the debris a
killed run left behind (staging folders, or on systems without `renameat2` the retired old
folder, which it first puts back if the result itself is missing).
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import hashlib
import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .errors import PdcodegenError
from .safe_text import visible

MANIFEST = "manifest.json"
GENERATOR = "pdcodegen"
_STAGING = ".pdcodegen-new-"  # prefixes of names only pdcodegen creates, inside the parent
_RETIRED = ".pdcodegen-old-"
_STEM_CHARS = 100  # of the result's name kept in a staging name (then a hash of the rest)
_NAME_MAX, _PATH_MAX = 255, 4096  # Linux's; pathconf gives the file system's where it can


class OutputError(PdcodegenError):
    """An output folder cannot be written without losing something, or the system refused."""


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _bytes(content: bytes | str) -> bytes:
    return content.encode("utf-8") if isinstance(content, str) else content


def manifest_text(files: dict[str, bytes | str], **about) -> str:
    """The manifest of a result folder: what it holds (hashes) and what made it; deterministic."""
    body = {
        "generator": GENERATOR,
        **about,
        "files": {rel: sha256(_bytes(content)) for rel, content in sorted(files.items())},
    }
    return json.dumps(body, indent=2, sort_keys=True) + "\n"


def _shown(path: Path) -> str:
    return visible(str(path))


def _refuse(target: Path, why: str) -> OutputError:
    return OutputError(
        f"{_shown(target)}: {why}; pdcodegen replaces only a folder it wrote itself "
        "(move it away or choose another -o)"
    )


def _stem(leaf: str) -> str:
    """The result's name as staging and retired names carry it: bounded, so that they fit in a
    file name whatever the result's name (and distinct for distinct names)."""
    if len(leaf.encode()) <= _STEM_CHARS:
        return leaf
    return leaf[: _STEM_CHARS // 2] + "~" + sha256(leaf.encode())[:16]


def _limit(folder: Path, name: str, default: int) -> int:
    try:
        return os.pathconf(folder, name)
    except (OSError, ValueError):
        return default


def _is_folder(path: Path) -> bool:
    try:
        return path.is_dir()
    except OSError:  # a name too long, among others: no folder to ask
        return False


def check_name_lengths(path: str | Path, label: str = "") -> None:
    """Raise `OutputError` when a component of `path` is longer than the file system takes, or
    the whole path is (`label`: what the path is, for the message)."""
    full = Path(os.path.abspath(path))
    existing = next((p for p in full.parents if _is_folder(p)), Path("/"))
    name_max = _limit(existing, "PC_NAME_MAX", _NAME_MAX)
    path_max = _limit(existing, "PC_PATH_MAX", _PATH_MAX)
    what = f"{label} " if label else ""
    for part in full.parts:
        size = len(os.fsencode(part))
        if size > name_max:
            raise OutputError(
                f"{_clipped(full.parent / part)}: the {what}name has {size} bytes; the file "
                f"system takes at most {name_max}: choose a shorter name"
            )
    if len(os.fsencode(str(full))) >= path_max:
        raise OutputError(
            f"{_clipped(Path(path))}: the {what}path has {len(os.fsencode(str(full)))} bytes; "
            f"the system takes fewer than {path_max}: choose a shorter one"
        )


def _clipped(path: Path, most: int = 120) -> str:
    """A path for a one-line message: a long one as its start and its end."""
    text = _shown(path)
    half = most // 2 - 2
    return text if len(text) <= most else f"{text[:half]}...{text[-half:]}"


def _check_ancestors(target: Path) -> None:
    """The nearest existing folder above `target` must be a folder we may write in."""
    for ancestor in Path(os.path.abspath(target)).parents:
        if os.path.lexists(ancestor):
            if not ancestor.is_dir():
                raise OutputError(f"{_shown(target)}: lies beneath {_shown(ancestor)}, a file")
            if not os.access(ancestor, os.W_OK | os.X_OK):
                raise OutputError(f"{_shown(ancestor)}: cannot write the output (not writable)")
            return


def check_replaceable(target: str | Path) -> None:
    """Raise `OutputError` unless `target` is absent or a result folder pdcodegen wrote, unedited.

    Commands call this before their work, so a refusal comes at once; `write_result` checks
    again, under the lock, before it replaces anything.
    """
    target = Path(target)
    check_name_lengths(target, "output")
    if not os.path.lexists(target):
        _check_ancestors(target)
        return
    if target.is_symlink():
        raise _refuse(target, "is a symbolic link")
    if not target.is_dir():
        raise _refuse(target, "exists and is not a folder")
    entries = sorted(target.iterdir())
    if not entries:
        return  # an empty folder holds nothing to lose
    manifest_path = target / MANIFEST
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
        listed = manifest["files"]
        if manifest.get("generator") != GENERATOR or not isinstance(listed, dict):
            raise ValueError
    except (OSError, ValueError, KeyError, TypeError):
        first = visible(entries[0].name)
        raise _refuse(target, f"holds {first} and no {MANIFEST} written by pdcodegen") from None
    folders = {parent.as_posix() for rel in listed for parent in Path(rel).parents}
    for path in sorted(target.rglob("*")):
        rel = path.relative_to(target).as_posix()
        if path.is_symlink():
            raise _refuse(target, f"holds a symbolic link, {visible(rel)}")
        if path.is_dir():
            if rel not in folders:  # even empty: the user made it, and may want it
                raise _refuse(target, f"holds the folder {visible(rel)}, which pdcodegen did not "
                              "write")  # fmt: skip
            continue
        if rel == MANIFEST:
            continue
        if rel not in listed:
            raise _refuse(target, f"holds {visible(rel)}, which pdcodegen did not write")
        if sha256(path.read_bytes()) != listed[rel]:
            raise _refuse(target, f"holds {visible(rel)}, changed since pdcodegen wrote it")


def _missing_folders(parent: Path) -> list[Path]:
    """`parent` and the folders above it that do not exist, deepest first."""
    missing = []
    for folder in (parent, *parent.parents):
        if os.path.lexists(folder):
            break
        missing.append(folder)
    return missing


def _remove_created(created: list[Path]) -> None:
    """Remove the folders this write created (deepest first), each only if still empty: another
    run may have put its result there meanwhile."""
    for folder in created:
        try:
            folder.rmdir()
        except OSError:
            return


def _prepare_parent(parent: Path) -> None:
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"{_shown(parent)}: a file is in the way of the output folder") from None
    except NotADirectoryError:
        raise OutputError(f"{_shown(parent)}: lies beneath a file, not a folder") from None
    if not parent.is_dir():
        raise OutputError(f"{_shown(parent)}: is not a folder")


@contextmanager
def _locked(parent: Path):
    """An exclusive flock on the parent folder: one writer at a time, across processes."""
    fd = os.open(parent, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


_RENAME_NOREPLACE, _RENAME_EXCHANGE = 1, 2
_AT_FDCWD = -100


def _renameat2(source: Path, target: Path, flags: int) -> bool:
    """renameat2(2) with `flags`; False where the system or file system does not offer it."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        call = libc.renameat2
    except (OSError, AttributeError):
        return False
    done = call(_AT_FDCWD, os.fsencode(source), _AT_FDCWD, os.fsencode(target), flags)
    if done == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(target))


def _owned_debris(parent: Path, leaf: str) -> list[Path]:
    return [
        p
        for p in parent.iterdir()
        if p.name.startswith((f"{_STAGING}{_stem(leaf)}-", f"{_RETIRED}{_stem(leaf)}-"))
        and not p.is_symlink()
    ]


def recover(target: str | Path) -> None:
    """Repair what a run killed while replacing `target` left behind (every write does this)."""
    target = Path(os.path.abspath(target))
    if target.parent.is_dir():
        with _locked(target.parent):
            _recover(target.parent, target)


def _recover(parent: Path, target: Path) -> None:
    """Undo what a killed run left (called under the lock, so no other writer is active)."""
    debris = _owned_debris(parent, target.name)
    retired = [p for p in debris if p.name.startswith(_RETIRED)]
    if retired and not os.path.lexists(target):
        # killed between moving the old result aside and moving the new one in
        os.rename(retired[0], target)
        debris.remove(retired[0])
    for p in debris:
        shutil.rmtree(p, ignore_errors=True)


# what to do about the errors of the environment a write meets most
_WRITE_HINTS = {
    errno.EFBIG: ": the file size limit (ulimit -f) is below the file's size; raise it",
    errno.ENOSPC: ": the disk is full; free space or write elsewhere (-o)",
    errno.EDQUOT: ": the disk quota is exceeded; free space or write elsewhere (-o)",
}


def _write_tree(folder: Path, files: dict[str, bytes]) -> None:
    """`files` into `folder` (the staging copy of the result; `write_result` names the result's
    own path in errors)."""
    for rel, data in sorted(files.items()):
        path = folder / rel
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with open(path, "wb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
        except OSError as exc:  # a write's error names no file: name the one being written
            raise OSError(exc.errno, exc.strerror, str(path)) from None
    os.chmod(folder, 0o755)


def _swap_in(staging: Path, target: Path) -> Path | None:
    """Put `staging` at `target`; returns the path now holding the old result (to delete)."""
    if not os.path.lexists(target):
        if _renameat2(staging, target, _RENAME_NOREPLACE):
            return None
        os.rename(staging, target)  # under the lock; no pdcodegen writer can race us
        return None
    if _renameat2(staging, target, _RENAME_EXCHANGE):
        return staging  # the old result now lives under the staging name
    retired = staging.with_name(staging.name.replace(_STAGING, _RETIRED, 1))
    os.rename(target, retired)  # a kill here is repaired by `_recover` at the next run
    os.rename(staging, target)
    return retired


def write_result(target: str | Path, files: dict[str, bytes | str], **about) -> Path:
    """Write the result folder `target` holding `files` and their manifest (see module doc).

    `about` goes into the manifest (what the result is and where it came from). Returns the
    folder. Raises `OutputError` (exit 2) rather than replace anything pdcodegen did not write.
    """
    target = Path(os.path.abspath(target))  # `-o .` names the current folder, not ""
    if target.name in ("", ".", "..") or MANIFEST in files:
        raise OutputError(f"{_shown(target)}: not a usable name for a result folder")
    data = {rel: _bytes(content) for rel, content in files.items()}
    data[MANIFEST] = manifest_text(data, **about).encode("utf-8")
    parent = target.parent
    check_name_lengths(target, "output")
    for rel in data:
        check_name_lengths(target / rel, "output")
    created = _missing_folders(parent)
    staging = None
    try:
        _prepare_parent(parent)
        with _locked(parent):
            _recover(parent, target)
            check_replaceable(target)
            staging = Path(tempfile.mkdtemp(prefix=f"{_STAGING}{_stem(target.name)}-", dir=parent))
            try:
                _write_tree(staging, data)
                old = _swap_in(staging, target)
            except BaseException:
                shutil.rmtree(staging, ignore_errors=True)
                raise
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
    except BaseException as exc:
        _remove_created(created)
        if not isinstance(exc, OSError):
            raise
        raise OutputError(
            f"{_shown(_user_path(exc.filename, staging, target, parent))}: cannot write the "
            f"output ({exc.strerror or exc}){_WRITE_HINTS.get(exc.errno, '')}"
        ) from None
    return target


def _user_path(filename, staging: Path | None, target: Path, parent: Path) -> Path:
    """The path a user knows for an OS error's file: inside the staging folder, the same file
    in the result folder (the staging name is pdcodegen's own)."""
    if not filename:
        return parent
    where = Path(os.fsdecode(filename))
    if staging is not None and where.is_relative_to(staging):
        return target / where.relative_to(staging)
    if where.name.startswith((_STAGING, _RETIRED)):
        return target
    return where
