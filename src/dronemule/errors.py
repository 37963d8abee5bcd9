"""Exceptions that the CLI turns into exit codes: bad input (2) and no solution (3)."""

from __future__ import annotations

from typing import Any


class DronemuleError(Exception):
    """Base class of every error dronemule raises on purpose."""

    exit_code = 1


class InputError(DronemuleError, ValueError):
    """Bad input or usage; the message names the file, row and field where known (exit 2)."""

    exit_code = 2

    def __init__(self, message: str, *, file: str | None = None, row: int | None = None,
                 field: str | None = None) -> None:
        parts = []
        if file is not None:
            parts.append(str(file))
        if row is not None:
            parts.append(f"row {row}")
        if field is not None:
            parts.append(f"field '{field}'")
        prefix = ", ".join(parts)
        super().__init__(f"{prefix}: {message}" if prefix else message)
        self.file, self.row, self.field = file, row, field


class InfeasibleError(DronemuleError):
    """The problem has no solution, e.g. the battery cannot cover the flight (exit 3).

    ``result`` is what was computed before giving up (e.g. the range sweep's curve), or None.
    """

    exit_code = 3
    result: Any = None
