"""Atomic output: write to a temporary file in the target's folder, then rename.

Readers see the old file or the new one, never a partial one, also when the process is
killed mid-write (a killed writer may leave a hidden ``.NAME.*.tmp`` file, never a torn
``NAME``). Write errors become :class:`~dronemule.errors.InputError` naming the file.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..errors import InputError

_MODE = 0o644


def remove_quietly(path: str | os.PathLike[str]) -> None:
    """Remove a file if it is there; never raise."""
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


@contextmanager
def _removed_on_failure(tmp: str, target: Path) -> Iterator[None]:
    """Remove ``tmp`` if the block fails; an ``OSError`` becomes an error naming ``target``."""
    try:
        yield
    except BaseException as exc:
        remove_quietly(tmp)
        if isinstance(exc, OSError):
            raise InputError(f"cannot write: {exc.strerror or exc}", file=str(target)) from None
        raise


def _write_temp_with(target: Path, fill: Callable[[Path], object]) -> str:
    fd, tmp = _temp_for(target)
    os.close(fd)
    with _removed_on_failure(tmp, target):
        fill(Path(tmp))
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, _MODE)
    return tmp


def write_temp(path: str | os.PathLike[str], data: bytes) -> str:
    """Write ``data`` to a new temporary file beside ``path``; return its name.

    The temporary file is removed if anything fails.
    """
    return _write_temp_with(Path(path), lambda p: p.write_bytes(data))


def _replace(tmp: str, target: Path) -> Path:
    with _removed_on_failure(tmp, target):
        os.replace(tmp, target)
    return target


def atomic_write(path: str | os.PathLike[str], write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp_path)`` then rename ``tmp_path`` onto ``path`` (created folder).

    What ``write`` returns is ignored.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    return _replace(_write_temp_with(target, write), target)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Replace ``path`` with ``data`` atomically."""
    target = Path(path)
    return _replace(write_temp(target, data), target)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write a text file atomically (UTF-8, LF), creating its folder."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike[str], doc: Any) -> Path:
    """Write a JSON document atomically (strict JSON: NaN and infinities are refused)."""
    return atomic_write_text(path, json.dumps(doc, indent=1, allow_nan=False) + "\n")
