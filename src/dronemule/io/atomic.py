"""Atomic output: write to a temporary file in the target's folder, then rename.

An existing file is never left half-written, also when the process is killed mid-write.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any, Callable


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` then rename ``tmp_path`` onto ``path`` (same folder)."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        write(tmp_path)
        os.chmod(tmp_path, 0o644)
        os.replace(tmp_path, target)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return target


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write a text file atomically (UTF-8, LF)."""
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8", newline="\n"))


def atomic_write_json(path: str | Path, doc: Any) -> Path:
    """Write a JSON document atomically (strict JSON: NaN and infinities are refused)."""
    return atomic_write_text(path, json.dumps(doc, indent=1, allow_nan=False) + "\n")
