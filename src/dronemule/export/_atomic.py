"""Atomic file writes: a temporary file in the target directory, then ``os.replace``."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..errors import InputError

__all__ = ["atomic_write_bytes", "remove_quietly"]

_MODE = 0o644


def remove_quietly(path: str | os.PathLike[str]) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def _temp_for(path: Path) -> tuple[int, str]:
    try:
        return tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except FileNotFoundError:
        raise InputError("output directory does not exist", file=str(path.parent)) from None
    except OSError as exc:
        raise InputError(f"cannot write here: {exc.strerror or exc}",
                         file=str(path.parent)) from None


def write_temp(path: str | os.PathLike[str], data: bytes) -> str:
    """Write ``data`` to a new temporary file beside ``path``; return its name.

    The temporary file is removed if anything fails.
    """
    target = Path(path)
    fd, tmp = _temp_for(target)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _MODE)
    except BaseException as exc:
        remove_quietly(tmp)
        if isinstance(exc, OSError):
            raise InputError(f"cannot write: {exc.strerror or exc}", file=str(target)) from None
        raise
    return tmp


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Replace ``path`` with ``data`` atomically: readers see the old file or the new one."""
    target = Path(path)
    tmp = write_temp(target, data)
    try:
        os.replace(tmp, target)
    except BaseException as exc:
        remove_quietly(tmp)
        if isinstance(exc, OSError):
            raise InputError(f"cannot write: {exc.strerror or exc}", file=str(target)) from None
        raise
    return target
