"""CSV export: one row per path point, in flight order.

Columns: ``seq`` (0 = take-off), ``role`` (takeoff / waypoint / land / return), ``lat``,
``lon`` (WGS84, 8 decimals), ``alt_rel_home_m`` (flight altitude above home), ``x``, ``y``
(planning CRS metres), ``sensors`` (ids served there, separated by ``;``), ``cum_dist_m``
(WGS84 geodesic distance flown from the start). Comma-separated, LF line ends, UTF-8.

Upload-aware plans (:attr:`FlightPlan.timed`) add :data:`TIMED_COLUMNS`: ``hold_s`` (hover at
the point), ``t_arrive_s`` (arrival time, s from take-off) and ``windows`` (the upload window
``t_start-t_end`` of each sensor in ``sensors``, same order, separated by ``;``).

Terrain-aware plans (:attr:`FlightPlan.alt_amsl_m` given) add :data:`TERRAIN_COLUMNS` last:
``alt_amsl_m``, the point's altitude above mean sea level (so readers of the columns before
keep working); a plan without it has exactly the columns above.

Text cells (``role``, ``sensors``: the ids come from the input file) that a spreadsheet would
run as a formula -- starting with ``=``, ``+``, ``-``, ``@``, a tab or a carriage return -- are
written with a leading single quote (``'=HYPERLINK(...)``), see :func:`text_cell`; numbers are
written as plain numbers (a negative coordinate stays ``-38.1...``). A cell with a comma, a
double quote, a line feed or a carriage return is quoted (RFC 4180).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ...io.atomic import atomic_write_bytes
from .flightplan import FlightPlan

__all__ = ["SUFFIX", "COLUMNS", "TIMED_COLUMNS", "TERRAIN_COLUMNS", "header", "line", "render",
           "rows", "text_cell", "write"]

SUFFIX = ".csv"
COLUMNS = ("seq", "role", "lat", "lon", "alt_rel_home_m", "x", "y", "sensors", "cum_dist_m")
TIMED_COLUMNS = ("hold_s", "t_arrive_s", "windows")
TERRAIN_COLUMNS = ("alt_amsl_m",)

#: first characters that make a spreadsheet (Excel, LibreOffice, Sheets) read a cell as a formula
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def text_cell(text: str) -> str:
    """``text`` for a CSV text cell, with a ``'`` in front when a spreadsheet would run it as a
    formula (for text only: numbers are written as they are)."""
    return "'" + text if text.startswith(FORMULA_START) else text


def line(cells: Sequence[object]) -> str:
    """One CSV line (LF): a cell with ``,``, ``"``, LF or CR in double quotes (Python's
    ``csv.writer`` with an LF line end leaves a lone CR unquoted, which splits the row)."""
    out = []
    for c in cells:
        t = str(c)
        out.append('"' + t.replace('"', '""') + '"' if any(ch in t for ch in ',"\r\n') else t)
    return ",".join(out) + "\n"


def header(m: FlightPlan) -> tuple[str, ...]:
    """The column names of ``m``'s rows."""
    return COLUMNS + (TIMED_COLUMNS if m.timed else ()) + \
        (TERRAIN_COLUMNS if m.alt_amsl_m is not None else ())


def rows(m: FlightPlan) -> list[list[object]]:
    """The cells of every row (text cells already escaped), one row per path point."""
    out: list[list[object]] = []
    cum = m.cumulative_distance_m()
    roles = m.roles
    arrive = m.arrival_s() if m.timed else None
    for i in range(m.n):
        row: list[object] = [i, text_cell(roles[i]), f"{m.lat[i]:.8f}", f"{m.lon[i]:.8f}",
                             f"{m.altitude_m:g}", f"{m.x[i]:.3f}", f"{m.y[i]:.3f}",
                             text_cell(";".join(m.serves[i])), f"{cum[i]:.3f}"]
        if arrive is not None:
            win = [m.windows.get(sid) for sid in m.serves[i]]
            row += [repr(float(m.holds[i])), f"{arrive[i]:.3f}",
                    ";".join("" if x is None else f"{x[0]!r}-{x[1]!r}" for x in win)]
        if m.alt_amsl_m is not None:
            row.append(f"{m.alt_amsl_m[i]:.3f}")
        out.append(row)
    return out


def render(m: FlightPlan) -> bytes:
    """The CSV file as bytes: one row per path point (UTF-8, LF)."""
    return (line(header(m)) + "".join(line(r) for r in rows(m))).encode("utf-8")


def write(m: FlightPlan, path: str | Path) -> Path:
    """Write the ``.csv`` file atomically."""
    return atomic_write_bytes(path, render(m))
