"""QGroundControl ``.plan`` (JSON) export.

Items: ``NAV_TAKEOFF`` (22) at the start, ``DO_CHANGE_SPEED`` (178, ground speed) to the cruise
speed, one ``NAV_WAYPOINT`` (16) per intermediate path point, then ``NAV_LAND`` (21) at the
end of an open path or ``NAV_RETURN_TO_LAUNCH`` (20) for a closed tour. Positions are in frame
3 (``GLOBAL_RELATIVE_ALT``, AltitudeMode 1: altitude above home), or with
:attr:`FlightPlan.alt_frame` ``'amsl'`` in frame 0 (``GLOBAL``, AltitudeMode 2: altitude above
mean sea level, ``home_amsl_m + altitude_m``); ``globalPlanAltitudeMode`` is then 2 as well.
``AMSLAltAboveTerrain`` stays ``null`` in both (it belongs to QGC's mode 3, "calculated above
terrain"). ``NAV_LAND`` is at the landing ground (:attr:`FlightPlan.land_altitude_m`: 0 above
home, or home's AMSL, unless the plan gives the ground at the landing point); commands without
a position use frame 2. Home is only ``plannedHomePosition`` ``[lat, lon, AMSL]``, never an
item. Every
item has exactly 7 params (``null`` = NaN, e.g. yaw "auto"), ``doJumpId`` runs 1..n, and
``geoFence`` / ``rallyPoints`` are present (empty without airspace), as QGC and MAVSDK require.

Airspace (:attr:`FlightPlan.fence`, :attr:`FlightPlan.no_fly`, :attr:`FlightPlan.rally`):
``geoFence`` (version 2) holds the fence as one inclusion polygon first, then one exclusion
polygon per no-fly area, in the plan's order; each polygon is its own vertices as given,
``[lat, lon]``, an open ring (QGC closes it), ``version`` 1. No ``circles`` and no
``breachReturn``: the autopilot's fence action (RTL, land) decides what a breach does.
``rallyPoints`` (version 2) holds one ``[lat, lon, alt]`` per rally point, alt = the flight
altitude above home (a UAV sent to a base arrives at the altitude it flies at; QGC and the
autopilots take rally altitudes above home, whatever the mission's frame).

Holds of an upload-aware plan are each ``NAV_WAYPOINT``'s param1 (hold time in seconds, the
unrounded value of ``plan.json``'s ``holds_s``). ``NAV_TAKEOFF`` and ``NAV_LAND`` have no hold
time, so a hold at the take-off point is an extra ``NAV_WAYPOINT`` on the start (after
``DO_CHANGE_SPEED``: the UAV climbs, then holds at flight altitude above the start), and a hold
at the landing point (or the return point of a closed tour) an extra ``NAV_WAYPOINT`` on it just
before ``NAV_LAND`` / ``NAV_RETURN_TO_LAUNCH``. A waypoint is used rather than
``NAV_LOITER_TIME`` because the reference note expresses every hold as a waypoint's hold time,
both autopilots honour it, and readers then find every hold in one place (param1 of command 16).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ...io.atomic import atomic_write_bytes
from .flightplan import FlightPlan

__all__ = ["SUFFIX", "render", "write", "items", "frame_of", "geofence", "rally_points"]

SUFFIX = ".plan"

CMD_WAYPOINT, CMD_RTL, CMD_LAND, CMD_TAKEOFF, CMD_CHANGE_SPEED = 16, 20, 21, 22, 178
FRAME_GLOBAL, FRAME_MISSION, FRAME_GLOBAL_RELATIVE_ALT = 0, 2, 3
#: QGC AltitudeMode of an item: 1 relative to home (frame 3), 2 AMSL (frame 0)
ALT_MODE_RELATIVE, ALT_MODE_AMSL = 1, 2
SPEED_TYPE_GROUND = 1
_DEG = 8  # decimals for degrees (~1 mm)
_ALT = 3


def _num(v: float, nd: int) -> float | int:
    r = round(float(v), nd)
    return int(r) if r.is_integer() and abs(r) < 2**53 else r


def frame_of(m: FlightPlan) -> tuple[int, int]:
    """``(MAV_FRAME, QGC AltitudeMode)`` of ``m``'s positioned items."""
    return (FRAME_GLOBAL, ALT_MODE_AMSL) if m.amsl_frame else \
        (FRAME_GLOBAL_RELATIVE_ALT, ALT_MODE_RELATIVE)


def _positioned(m: FlightPlan, cmd: int, jump: int, p1_4: list[Any], lat: float, lon: float,
                alt: float) -> dict[str, Any]:
    a = _num(alt, _ALT)
    frame, mode = frame_of(m)
    return {
        "AMSLAltAboveTerrain": None,
        "Altitude": a,
        "AltitudeMode": mode,
        "autoContinue": True,
        "command": cmd,
        "doJumpId": jump,
        "frame": frame,
        "params": p1_4 + [_num(lat, _DEG), _num(lon, _DEG), a],
        "type": "SimpleItem",
    }


def _plain(cmd: int, jump: int, params: list[Any]) -> dict[str, Any]:
    assert len(params) == 7
    return {"autoContinue": True, "command": cmd, "doJumpId": jump, "frame": FRAME_MISSION,
            "params": params, "type": "SimpleItem"}


def items(m: FlightPlan) -> list[dict[str, Any]]:
    """The mission items, in order, as QGC SimpleItems."""
    out: list[dict[str, Any]] = []
    alt = m.item_altitude_m
    out.append(_positioned(m, CMD_TAKEOFF, 1, [0, 0, 0, None], m.lat[0], m.lon[0], alt))
    out.append(_plain(CMD_CHANGE_SPEED, 2,
                      [SPEED_TYPE_GROUND, _num(m.cruise_speed_mps, 3), -1, 0, 0, 0, 0]))
    for _role, i, hold in m.mission_points()[1:-1]:
        p1: float | int = float(hold) if hold > 0 else 0
        out.append(_positioned(m, CMD_WAYPOINT, len(out) + 1,
                               [p1, _num(m.accept_radius_m, 3), 0, None], m.lat[i], m.lon[i],
                               alt))
    if m.closed:
        out.append(_plain(CMD_RTL, len(out) + 1, [0, 0, 0, 0, 0, 0, 0]))
    else:
        out.append(_positioned(m, CMD_LAND, len(out) + 1, [0, 0, 0, None], m.lat[-1],
                               m.lon[-1], m.land_altitude_m))
    return out


def geofence(m: FlightPlan) -> dict[str, Any]:
    """The ``geoFence`` object: the fence (inclusion), then the no-fly areas (exclusion)."""
    areas = ([(True, m.fence)] if m.fence is not None else []) + [(False, a) for a in m.no_fly]
    polygons = [{"inclusion": inc,
                 "polygon": [[_num(la, _DEG), _num(lo, _DEG)] for la, lo in zip(a.lat, a.lon)],
                 "version": 1} for inc, a in areas]
    return {"circles": [], "polygons": polygons, "version": 2}


def rally_points(m: FlightPlan) -> dict[str, Any]:
    """The ``rallyPoints`` object: ``[lat, lon, alt above home]`` per rally point."""
    alt = _num(m.altitude_m, _ALT)
    return {"points": [[_num(la, _DEG), _num(lo, _DEG), alt] for la, lo in m.rally],
            "version": 2}


def render(m: FlightPlan) -> bytes:
    """The QGroundControl ``.plan`` file as bytes (JSON)."""
    speed = _num(m.cruise_speed_mps, 3)
    doc = {
        "fileType": "Plan",
        "geoFence": geofence(m),
        "groundStation": "dronemule",
        "mission": {
            "cruiseSpeed": speed,
            "firmwareType": m.firmware_type,
            "globalPlanAltitudeMode": frame_of(m)[1],
            "hoverSpeed": speed,
            "items": items(m),
            "plannedHomePosition": [_num(m.home_lat, _DEG), _num(m.home_lon, _DEG),
                                    _num(m.home_amsl_m, _ALT)],
            "vehicleType": m.vehicle_type,
            "version": 2,
        },
        "rallyPoints": rally_points(m),
        "version": 1,
    }
    return (json.dumps(doc, indent=4, allow_nan=False) + "\n").encode("utf-8")


def write(m: FlightPlan, path: str | Path) -> Path:
    """Write the ``.plan`` file atomically."""
    return atomic_write_bytes(path, render(m))
