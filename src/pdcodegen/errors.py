"""Errors a user can act on; the CLI turns them into one line on stderr and an exit status."""

from __future__ import annotations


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
