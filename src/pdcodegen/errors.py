"""Errors a user can act on; the CLI turns them into one line on stderr and an exit status.

`error_line` is the one rule for that line: one line of visible characters, at most
`MAX_ERROR_LINE` characters, and when an error names a file (`path`), a field or element
(`field`) and a problem, the file and the field survive any shortening (a 4,000-character path
keeps its end, where the file name is; a long problem keeps its head and tail).
"""

from __future__ import annotations

from .safe_text import visible

MAX_ERROR_LINE = 300  # characters of the whole stderr line, "pdcodegen: error: " included
_MOST_PATH = 90
_MOST_FIELD = 70


class PdcodegenError(Exception):
    """Base class: anything the CLI reports without a traceback."""

    exit_status = 2


class SpecError(PdcodegenError):
    """A robot spec is malformed: names the file, the field and what was expected."""

    def __init__(self, path: str, field: str, problem: str):
        self.path = str(path)
        self.field = field
        self.problem = problem
        where = f"{self.path}: {field}" if field else self.path
        super().__init__(f"{where}: {problem}")


def one_line(text: object) -> str:
    """`text` on one line of visible characters (runs of white space become one space)."""
    return visible(" ".join(str(text).split()))


def shortened(text: str, most: int, keep_end: bool = False) -> str:
    """`text` in at most `most` characters: its head and tail around `...` (`keep_end`: its
    end only, as for a path whose file name matters most)."""
    if len(text) <= most:
        return text
    if keep_end:
        return "..." + text[len(text) - (most - 3) :]
    keep = most - 5
    head = (keep * 2) // 3
    return text[:head] + " ... " + text[len(text) - (keep - head) :]


def error_line(exc: BaseException, label: str = "error", suffix: str = "") -> str:
    """The stderr line for `exc`: `pdcodegen: LABEL: FILE: FIELD: PROBLEM` (or the message),
    one line, at most `MAX_ERROR_LINE` characters with `suffix` (kept whole) at the end."""
    prefix = f"pdcodegen: {label}: "
    room = MAX_ERROR_LINE - len(prefix) - len(suffix)
    path, problem = getattr(exc, "path", None), getattr(exc, "problem", None)
    if isinstance(path, str) and isinstance(problem, str):  # SpecError, DataError, ...
        field = one_line(getattr(exc, "field", None) or getattr(exc, "where", None) or "")
        head = shortened(one_line(path), _MOST_PATH, keep_end=True)
        if field:
            head += ": " + shortened(field, _MOST_FIELD)
        body = shortened(one_line(problem), max(room - len(head) - 2, 20))
        text = f"{head}: {body}"
    else:
        text = one_line(exc)
    return prefix + shortened(text, room) + suffix
