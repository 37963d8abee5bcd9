"""Mission Planner / QGC text waypoint file (``QGC WPL 110``, ``.waypoints``).

Row 0 is home (command 16, frame 0, current 1, altitude AMSL). Then ``NAV_TAKEOFF`` (22) to the
flight altitude, ``DO_CHANGE_SPEED`` (178, frame 2) to the cruise speed, one ``NAV_WAYPOINT``
(16) per intermediate path point, and ``NAV_LAND`` (21) at the end of an open path or
``NAV_RETURN_TO_LAUNCH`` (20) for a closed tour; positions in frame 3 (above home), or frame 0
(AMSL, ``home_amsl_m + altitude_m``) with :attr:`FlightPlan.alt_frame` ``'amsl'``, commands
without a position in frame 2 (MISSION), as in the ``.plan``. Twelve
TAB-separated fields per row, LF line ends, 8 decimals for degrees; yaw is written 0 (as
Mission Planner does: the autopilot's yaw behaviour applies). No comment lines.

Holds are each ``NAV_WAYPOINT``'s param1 (seconds), rounded *up* to the file's 6 decimals (a
hold may never shrink, or a window could end before its upload); holds at take-off and landing
are extra waypoints, as in the ``.plan`` (see :mod:`.qgc_plan`).

A plan's geofence and rally points go into files of their own beside this one
(``.fence.waypoints``, ``.rally.waypoints``, see :mod:`.fence_files`).
"""

from __future__ import annotations

import math
from pathlib import Path

from ...io.atomic import atomic_write_bytes
from .flightplan import FlightPlan
from .qgc_plan import (
    CMD_CHANGE_SPEED,
    CMD_LAND,
    CMD_RTL,
    CMD_TAKEOFF,
    CMD_WAYPOINT,
    FRAME_GLOBAL,
    FRAME_GLOBAL_RELATIVE_ALT,
    FRAME_MISSION,
    SPEED_TYPE_GROUND,
)

__all__ = ["SUFFIX", "HEADER", "render", "row", "rows", "write"]

SUFFIX = ".waypoints"
HEADER = "QGC WPL 110"


def _p(v: float) -> str:
    s = f"{float(v):.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def row(i: int, current: int, frame: int, cmd: int, p: tuple[float, float, float, float],
        lat: float, lon: float, alt: float) -> str:
    """One TAB-separated row: index, current, frame, command, param1-4, lat, lon, alt,
    autocontinue (1)."""
    fields = [str(i), str(current), str(frame), str(cmd), *(_p(v) for v in p),
              f"{lat:.8f}", f"{lon:.8f}", f"{alt:.6f}", "1"]
    return "\t".join(fields)


def rows(m: FlightPlan) -> list[str]:
    """The WPL rows: home, take-off, speed, waypoints and the land / RTL row."""
    out = [row(0, 1, FRAME_GLOBAL, CMD_WAYPOINT, (0, 0, 0, 0), m.home_lat, m.home_lon,
               m.home_amsl_m)]
    rel = FRAME_GLOBAL if m.amsl_frame else FRAME_GLOBAL_RELATIVE_ALT
    alt = m.item_altitude_m
    out.append(row(1, 0, rel, CMD_TAKEOFF, (0, 0, 0, 0), m.lat[0], m.lon[0], alt))
    out.append(row(2, 0, FRAME_MISSION, CMD_CHANGE_SPEED,
                   (SPEED_TYPE_GROUND, m.cruise_speed_mps, -1, 0), 0.0, 0.0, 0.0))
    for _, i, hold in m.mission_points()[1:-1]:
        p1 = math.ceil(hold * 1e6) / 1e6 if hold > 0 else 0.0
        out.append(row(len(out), 0, rel, CMD_WAYPOINT, (p1, m.accept_radius_m, 0, 0), m.lat[i],
                       m.lon[i], alt))
    if m.closed:
        out.append(row(len(out), 0, FRAME_MISSION, CMD_RTL, (0, 0, 0, 0), 0.0, 0.0, 0.0))
    else:
        out.append(row(len(out), 0, rel, CMD_LAND, (0, 0, 0, 0), m.lat[-1], m.lon[-1],
                       m.land_altitude_m))
    return out


def render(m: FlightPlan) -> bytes:
    """The ``.waypoints`` file as bytes (header, tab-separated rows, LF)."""
    return ("\n".join([HEADER, *rows(m)]) + "\n").encode("ascii")


def write(m: FlightPlan, path: str | Path) -> Path:
    """Write the ``.waypoints`` file atomically."""
    return atomic_write_bytes(path, render(m))
