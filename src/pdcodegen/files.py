"""Reading an input file (spec, URDF, data log): a regular file of bounded size, or an error.

Every input reader goes through `read_input`, so no reader can block or run away on what a
path names: a FIFO (whose `open` waits for a writer forever), a character device (`/dev/zero`
never ends, `/dev/stdin` waits for a terminal), a directory or a socket. The file is opened
with `O_NONBLOCK` (so opening a FIFO returns at once instead of waiting for a writer) and
checked with `fstat` on the opened descriptor, not on the path, so nothing can swap the file
between the check and the read; only then is it read, through that descriptor, at most
`limit` bytes. Symbolic links are followed, as users expect of an input path: what must be a
regular file is the object finally opened.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

# what a non-regular file is, for the message
_KINDS = (
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISSOCK, "a socket"),
)


class InputFileError(Exception):
    """Why a path cannot be read as an input file, without the path (the caller
    names the file and the field in its own error type); `too_large` when only its size is
    wrong (the caller says what its limit is for)."""

    def __init__(self, problem: str, too_large: bool = False):
        super().__init__(problem)
        self.too_large = too_large


def _kind(mode: int) -> str:
    for test, name in _KINDS:
        if test(mode):
            return name
    return "not a regular file"


def read_input(path: str | Path, limit: int, what: str = "an input file") -> bytes:
    """The bytes of the regular file `path`, at most `limit` of them, else `InputFileError`.

    `what` names the kind of file in the message ("a spec", "a URDF", "a data log")."""
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        try:  # a socket cannot be opened at all (ENXIO): say what it is, not "no such device"
            mode = os.stat(path).st_mode
        except OSError:
            mode = None
        if mode is not None and not stat.S_ISREG(mode):
            raise InputFileError(_not_regular(mode, what)) from None
        raise InputFileError(exc.strerror or str(exc)) from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise InputFileError(_not_regular(info.st_mode, what))
        if info.st_size > limit:
            raise InputFileError(_too_large(info.st_size, limit, what), too_large=True)
        os.set_blocking(fd, True)  # a regular file: reads never block anyway
        chunks, size = [], 0
        while size <= limit:  # the file may grow while it is read: still at most limit + 1
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise InputFileError(exc.strerror or str(exc)) from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > limit:
        raise InputFileError(_too_large(len(data), limit, what), too_large=True)
    return data


def _not_regular(mode: int, what: str) -> str:
    return f"{_kind(mode)}, not a regular file; {what} must be a regular file"


def _too_large(size: int, limit: int, what: str) -> str:
    return f"{size:,} bytes or more; {what} is at most {limit:,} bytes"
