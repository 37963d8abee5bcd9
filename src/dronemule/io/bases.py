"""Bases of a sortie plan as an operator writes them: ``A,B;A,B`` text or a CSV file with
``x,y`` (metric input) or ``lat,lon`` (geographic input) columns."""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

from ..errors import InputError

__all__ = ["parse_point", "parse_point_list", "read_bases_csv", "looks_like_point_list"]

_NUM = r"\s*[-+0-9.eE]+\s*"
_PAIR = re.compile(rf"^{_NUM},{_NUM}(;{_NUM},{_NUM})*;?\s*$")


def parse_point(text: str | None, name: str) -> tuple[float, float] | None:
    """``"A,B"`` (``X,Y`` metres or ``LAT,LON``) to a pair of finite floats; None stays None.
    Errors name the option ``--name``."""
    if text is None:
        return None
    parts = [t.strip() for t in str(text).split(",")]
    try:
        if len(parts) != 2:
            raise ValueError
        a, b = float(parts[0]), float(parts[1])
    except ValueError:
        raise InputError(f"--{name}: expected two numbers 'A,B', got {text!r}",
                         field=name) from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise InputError(f"--{name}: coordinates must be finite, got {text!r}", field=name)
    return a, b


def looks_like_point_list(text: str) -> bool:
    """True when ``text`` has the shape ``A,B;A,B`` (numbers only)."""
    return bool(_PAIR.match(text))


def parse_point_list(text: str, *, field: str = "bases", geographic: bool = False
                     ) -> list[tuple[float, float]]:
    """``'A,B;A,B'`` to a list of finite pairs (InputError naming ``field`` otherwise)."""
    what = "LAT,LON" if geographic else "X,Y"
    pts: list[tuple[float, float]] = []
    if looks_like_point_list(text):
        try:
            for part in [t for t in text.split(";") if t.strip()]:
                a, b = (float(v) for v in part.split(","))
                pts.append((a, b))
        except ValueError:
            pts = []
    if not pts:
        raise InputError(f"--{field}: expected 'A,B;A,B' ({what} pairs), got {text!r}",
                         field=field)
    if not all(math.isfinite(a) and math.isfinite(b) for a, b in pts):
        raise InputError(f"--{field}: coordinates must be finite", field=field)
    return pts


def read_bases_csv(path: str | Path, *, geographic: bool) -> list[tuple[float, float]]:
    """The bases of a CSV file (columns ``lat,lon`` for geographic input, else ``x,y``)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the bases file: {exc}", file=str(p),
                         field="bases") from None
    want = ("lat", "lon") if geographic else ("x", "y")
    pts = []
    for i, row in enumerate(csv.DictReader(text.splitlines()), start=2):
        low = {str(k).strip().lower(): v for k, v in row.items() if k is not None}
        if any(w not in low for w in want):
            raise InputError(f"the bases file needs columns {want[0]},{want[1]}"
                             f"{' (geographic input)' if geographic else ''}",
                             file=str(p), field="bases")
        try:
            a, b = float(low[want[0]]), float(low[want[1]])
        except (TypeError, ValueError):
            raise InputError(f"bad {want[0]},{want[1]} {low[want[0]]!r},{low[want[1]]!r}",
                             file=str(p), row=i, field="bases") from None
        if not (math.isfinite(a) and math.isfinite(b)):
            raise InputError(f"{want[0]},{want[1]} must be finite", file=str(p), row=i,
                             field="bases")
        pts.append((a, b))
    if not pts:
        raise InputError("the bases file lists no base", file=str(p), field="bases")
    return pts
