"""Read a log of (t, q, dq, [ddq], tau) from CSV, strictly: a log is untrusted input.

The file is comma-separated UTF-8 text: one header row naming the columns, then one row per
sample. The columns are `t`, `q1..qn`, `dq1..dqn`, optionally `ddq1..ddqn`, and `tau1..taun`
(n = the spec's joints), in any order, each exactly once, and no others. Every field is a finite
decimal number (`float` syntax; `nan`, `inf` and empty fields are refused), `t` strictly
increases. The file is at most `MAX_DATA_BYTES`. Every problem is one `DataError`:

    FILE: line L, column NAME: what was expected, and what was found

(line 1 is the header), exit status 2, and nothing is written.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import PdcodegenError
from ..safe_text import visible

MAX_DATA_BYTES = 50_000_000  # a 10-minute log of 7 joints at 1 kHz with ddq is about 30 MB
MAX_FIELD_CHARS = 64  # of one number (shown clipped in messages)
_BLOCK = 20_000  # rows converted to floats at a time (numpy), then checked for finiteness
# a field: a decimal number, optionally with an exponent, spaces around it allowed
_NUMBER = re.compile(r"[ \t]*[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?[ \t]*")
# a character no field of a data row may hold (letters of nan/inf, '_', non-ASCII digits, ...)
_NOT_IN_ROWS = re.compile(r"[^0-9eE+\-., \t]")


class DataError(PdcodegenError):
    """A data file is unusable: names the file, the line and column, and what was expected."""

    def __init__(self, path: str | Path, where: str, problem: str):
        self.path = visible(str(path))
        self.where = where
        self.problem = problem
        text = f"{self.path}: {where}: {problem}" if where else f"{self.path}: {problem}"
        super().__init__(text)


@dataclass(frozen=True)
class Log:
    """The logged samples, (N,) and (N, n) arrays of floats; `ddq` None when not logged."""

    path: str
    sha256: str
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray | None
    tau: np.ndarray
    lines: np.ndarray  # the file line of each sample (1-based; line 1 is the header)

    @property
    def rows(self) -> int:
        return len(self.t)

    @property
    def ndof(self) -> int:
        return self.q.shape[1]


def expected_columns(ndof: int, with_ddq: bool = True) -> list[str]:
    names = ["t"]
    for prefix in ("q", "dq", *(("ddq",) if with_ddq else ()), "tau"):
        names += [f"{prefix}{i + 1}" for i in range(ndof)]
    return names


def _shown(text: str) -> str:
    text = visible(text)
    return repr(text if len(text) <= MAX_FIELD_CHARS else text[:MAX_FIELD_CHARS] + "...")


def _read_text(path: Path) -> tuple[str, str]:
    import hashlib

    from ..files import InputFileError, read_input

    try:
        data = read_input(path, MAX_DATA_BYTES, "a data log")
    except InputFileError as exc:
        if not exc.too_large:
            raise DataError(path, "", f"cannot read the data file ({exc})") from None
        raise DataError(
            path, "", f"larger than {MAX_DATA_BYTES:,} bytes; identify reads logs up to that size "
            "(decimate the log, or keep an excerpt that moves every joint)"
        ) from None  # fmt: skip
    try:
        text = io.TextIOWrapper(io.BytesIO(data), encoding="utf-8", newline=None).read()
    except UnicodeDecodeError as exc:
        raise DataError(
            path, "", f"expected UTF-8 text, found the byte 0x{data[exc.start]:02x} at offset "
            f"{exc.start}"
        ) from None  # fmt: skip
    return text.removeprefix("\ufeff"), hashlib.sha256(data).hexdigest()


def _header(path: Path, line: str, ndof: int) -> tuple[list[str], bool]:
    names = [field.strip() for field in line.split(",")]
    required = expected_columns(ndof, with_ddq=False)
    optional = [f"ddq{i + 1}" for i in range(ndof)]
    known = set(required) | set(optional)
    expected = f"t, q1..q{ndof}, dq1..dq{ndof}, optionally ddq1..ddq{ndof}, tau1..tau{ndof}"
    if len(names) > len(known):
        raise DataError(
            path, "line 1", f"{len(names)} columns; expected at most {len(known)} ({expected})"
        )
    seen: set[str] = set()
    for k, name in enumerate(names, start=1):
        if name not in known:
            shown = _shown(name) if name else "an empty name"
            raise DataError(
                path, f"line 1, column {k}", f"unknown column {shown}; expected the columns "
                f"{expected} for the spec's {ndof} joint{'s' if ndof != 1 else ''}"
            )  # fmt: skip
        if name in seen:
            raise DataError(path, f"line 1, column {k}", f"column {name} appears twice")
        seen.add(name)
    missing = [name for name in required if name not in seen]
    if missing:
        raise DataError(
            path, "line 1", f"missing column {missing[0]}"
            + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else "")
            + f"; expected the columns {expected}"
        )  # fmt: skip
    some_ddq = [name for name in optional if name in seen]
    if some_ddq and len(some_ddq) != ndof:
        absent = next(name for name in optional if name not in seen)
        raise DataError(
            path, "line 1", f"missing column {absent}: give every ddq1..ddq{ndof} or none "
            "(without them, ddq is the derivative of dq)"
        )  # fmt: skip
    return names, bool(some_ddq)


def _bad_field(path: Path, line_no: int, names: list[str], fields: list[str]) -> DataError:
    """The first field of a row that is not a finite number, as a DataError."""
    for name, text in zip(names, fields, strict=True):
        stripped = text.strip(" \t")
        value = float(stripped) if _NUMBER.fullmatch(text) else None
        if value is None or not math.isfinite(value):
            got = "an empty field" if not stripped else _shown(stripped)
            return DataError(
                path, f"line {line_no}, column {name}",
                f"expected a finite decimal number, got {got}",
            )  # fmt: skip
    raise AssertionError("no bad field in a row that failed")  # pragma: no cover


def read_log(path: str | Path, ndof: int) -> Log:
    """The log at `path` for a robot of `ndof` joints; `DataError` on any problem."""
    path = Path(path)
    text, digest = _read_text(path)
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()  # the final newline
    if not lines or not lines[0].strip():
        raise DataError(path, "line 1", "expected a header row naming the columns (t, q1, ...)")
    names, with_ddq = _header(path, lines[0], ndof)
    width = len(names)
    blocks: list[np.ndarray] = []
    numbers: list[int] = []
    pending: list[list[str]] = []
    pending_lines: list[int] = []

    def flush() -> None:
        if not pending:
            return
        try:
            block = np.array(pending, dtype=np.float64)
        except ValueError:
            block = None
        if block is None or not np.isfinite(block).all():
            if block is None:  # the first row that does not convert
                bad = next(k for k, row in enumerate(pending) if not _all_numbers(row))
            else:
                bad = int(np.argwhere(~np.isfinite(block))[0][0])
            raise _bad_field(path, pending_lines[bad], names, pending[bad])
        blocks.append(block)
        numbers.extend(pending_lines)
        pending.clear()
        pending_lines.clear()

    for k in range(1, len(lines)):
        line = lines[k]
        if not line.strip():
            raise DataError(
                path, f"line {k + 1}", f"an empty line; expected {width} comma-separated numbers"
            )
        fields = line.split(",")
        if len(fields) != width:
            raise DataError(
                path, f"line {k + 1}", f"{len(fields)} fields; the header names {width} columns"
            )
        if _NOT_IN_ROWS.search(line):
            raise _bad_field(path, k + 1, names, fields)
        pending.append(fields)
        pending_lines.append(k + 1)
        if len(pending) >= _BLOCK:
            flush()
    flush()
    if not blocks:
        raise DataError(path, "line 2", "no samples after the header")
    table = np.concatenate(blocks)
    line_numbers = np.asarray(numbers)
    column = {name: table[:, k] for k, name in enumerate(names)}
    t = column["t"]
    steps = np.diff(t)
    if steps.size and not (steps > 0).all():
        bad = int(np.argmax(~(steps > 0))) + 1
        raise DataError(
            path, f"line {line_numbers[bad]}, column t", f"expected t to increase strictly, got "
            f"{float(t[bad])!r} after {float(t[bad - 1])!r} on line {line_numbers[bad - 1]}"
        )  # fmt: skip

    def stack(prefix: str) -> np.ndarray:
        return np.stack([column[f"{prefix}{i + 1}"] for i in range(ndof)], axis=1)

    return Log(
        path=str(path),
        sha256=digest,
        t=t.copy(),
        q=stack("q"),
        dq=stack("dq"),
        ddq=stack("ddq") if with_ddq else None,
        tau=stack("tau"),
        lines=line_numbers,
    )


def _all_numbers(row: list[str]) -> bool:
    return all(_NUMBER.fullmatch(text) for text in row)


__all__ = ["MAX_DATA_BYTES", "DataError", "Log", "expected_columns", "read_log"]
