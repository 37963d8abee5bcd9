"""CSV export: one row per path point, in flight order.

Columns: ``seq`` (0 = take-off), ``role`` (takeoff / waypoint / land / return), ``lat``,
``lon`` (WGS84, 8 decimals), ``alt_rel_home_m`` (flight altitude above home), ``x``, ``y``
(planning CRS metres), ``sensors`` (ids served there, separated by ``;``), ``cum_dist_m``
(WGS84 geodesic distance flown from the start). Comma-separated, LF line ends, UTF-8.

Upload-aware plans (:attr:`FlightPlan.timed`) add :data:`TIMED_COLUMNS`: ``hold_s`` (hover at
the point), ``t_arrive_s`` (arrival time, s from take-off) and ``windows`` (the upload window
``t_start-t_end`` of each sensor in ``sensors``, same order, separated by ``;``).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from ...io.atomic import atomic_write_bytes
from .flightplan import FlightPlan

__all__ = ["SUFFIX", "COLUMNS", "TIMED_COLUMNS", "render", "write"]

SUFFIX = ".csv"
COLUMNS = ("seq", "role", "lat", "lon", "alt_rel_home_m", "x", "y", "sensors", "cum_dist_m")
TIMED_COLUMNS = ("hold_s", "t_arrive_s", "windows")


def render(m: FlightPlan) -> bytes:
    """The CSV file as bytes: one row per path point (UTF-8, LF)."""
    buf = io.StringIO(newline="")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS + (TIMED_COLUMNS if m.timed else ()))
    cum = m.cumulative_distance_m()
    roles = m.roles
    arrive = m.arrival_s() if m.timed else None
    for i in range(m.n):
        row = [i, roles[i], f"{m.lat[i]:.8f}", f"{m.lon[i]:.8f}", f"{m.altitude_m:g}",
               f"{m.x[i]:.3f}", f"{m.y[i]:.3f}", ";".join(m.serves[i]), f"{cum[i]:.3f}"]
        if arrive is not None:
            win = [m.windows.get(sid) for sid in m.serves[i]]
            row += [repr(float(m.holds[i])), f"{arrive[i]:.3f}",
                    ";".join("" if x is None else f"{x[0]!r}-{x[1]!r}" for x in win)]
        w.writerow(row)
    return buf.getvalue().encode("utf-8")


def write(m: FlightPlan, path: str | Path) -> Path:
    """Write the ``.csv`` file atomically."""
    return atomic_write_bytes(path, render(m))
