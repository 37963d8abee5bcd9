"""Reader of Mennell's ``.cetsp`` close-enough TSP benchmark files (``x y z radius demand``)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..planning.core.problem import Problem

#: largest coordinate or radius accepted (see dronemule.io.deployment.MAX_METRES)
MAX_METRES = 1e9

_DEPOT = re.compile(r"//\s*Depot\s*(?:is|:)?\s*:?\s*([^,\s]+)\s*,\s*([^,\s]+)", re.IGNORECASE)


def read_cetsp(path: str | Path) -> Problem:
    """Read a ``.cetsp`` instance as a closed-tour :class:`Problem` from its depot.

    Comment lines start with ``//``; the depot is given as ``//Depot: X, Y, Z`` or
    ``//Depot is X, Y, Z``. Sensor ids are the 1-based line numbers of the targets.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", file=str(p)) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("not a text file (invalid UTF-8)", file=str(p)) from None
    depot = None
    pts: list[tuple[float, float, float]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("//"):
            m = _DEPOT.search(s)
            if m and depot is None:
                try:
                    depot = (float(m.group(1)), float(m.group(2)))
                except ValueError:
                    raise InputError("depot coordinates are not numbers", file=str(p),
                                     row=lineno, field="depot") from None
            continue
        fields = s.split()
        if len(fields) < 4:
            raise InputError(f"expected 'x y z radius [demand]', got {len(fields)} fields",
                             file=str(p), row=lineno)
        vals = []
        for name, tok in zip(("x", "y", "z", "radius"), fields[:4]):
            try:
                v = float(tok)
            except ValueError:
                raise InputError(f"not a number: {tok!r}", file=str(p), row=lineno,
                                 field=name) from None
            if not np.isfinite(v):
                raise InputError(f"not a finite number: {tok!r}", file=str(p), row=lineno,
                                 field=name)
            if abs(v) > MAX_METRES:
                raise InputError(f"{tok!r} is beyond the supported magnitude "
                                 f"{MAX_METRES:g}", file=str(p), row=lineno, field=name)
            vals.append(v)
        if vals[3] < 0:
            raise InputError(f"negative radius {vals[3]}", file=str(p), row=lineno, field="radius")
        pts.append((vals[0], vals[1], vals[3]))
    if depot is None:
        raise InputError("no depot line ('//Depot: X, Y, Z')", file=str(p))
    if not np.all(np.isfinite(depot)):
        raise InputError("depot coordinates must be finite", file=str(p), field="depot")
    if max(abs(depot[0]), abs(depot[1])) > MAX_METRES:
        raise InputError(f"depot coordinates beyond the supported magnitude {MAX_METRES:g}",
                         file=str(p), field="depot")
    if not pts:
        raise InputError("no targets", file=str(p))
    a = np.asarray(pts, dtype=np.float64)
    home = np.asarray(depot)
    return Problem(a[:, :2], a[:, 2], home, home, closed=True,
                   ids=tuple(str(i + 1) for i in range(len(pts))))
