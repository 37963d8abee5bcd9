"""Mission Planner / MAVProxy geofence and rally files (``QGC WPL 110`` text).

Mission Planner keeps the mission, the geofence and the rally points apart (three MAVLink
mission types, three uploads), so the ``waypoints`` export writes up to three files beside one
another: ``<stem>.waypoints`` (the mission, :mod:`.wpl`), ``<stem>.fence.waypoints`` when the
plan has a fence or a no-fly area, and ``<stem>.rally.waypoints`` when it has rally points.
They are extra files of the ``waypoints`` format rather than formats of their own, so that
``--export waypoints`` gives a Mission Planner user everything that belongs to the flight, and
``all`` means the same list of formats for every plan (a plan without airspace writes exactly
the files it wrote before).

Both files use the mission file's layout (header ``QGC WPL 110``, twelve TAB-separated fields,
LF, 8 decimals for degrees) but, unlike a mission, have no home row: item 0 is the first fence
vertex or rally point, as an autopilot sends them back.

* Fence (mission type FENCE): the fence's vertices as ``MAV_CMD_NAV_FENCE_POLYGON_VERTEX_
  INCLUSION`` (5001), then each no-fly area's as ``..._EXCLUSION`` (5002); the vertices of one
  polygon are consecutive, in the order given, and each has param1 = that polygon's vertex
  count (how an autopilot tells where one polygon ends). Frame 0 (``GLOBAL``), altitude 0:
  polygon fences are horizontal. No ``MAV_CMD_NAV_FENCE_RETURN_POINT`` (5000): the plan names
  no breach-return point, and the autopilot's fence action applies (as in the ``.plan``).
* Rally (mission type RALLY): one ``MAV_CMD_NAV_RALLY_POINT`` (5100) per rally point, frame 3
  (``GLOBAL_RELATIVE_ALT``), altitude = the flight altitude above home.

pymavlink's ``mavwp.MissionItemProtocol_Fence`` and ``MissionItemProtocol_Rally`` load them
(MAVLink 2), as MAVProxy's ``fence load`` / ``rally load`` do.
"""

from __future__ import annotations

from .flightplan import FlightPlan
from .qgc_plan import FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT
from .wpl import HEADER, row

__all__ = ["FENCE_SUFFIX", "RALLY_SUFFIX", "CMD_FENCE_INCLUSION", "CMD_FENCE_EXCLUSION",
           "CMD_RALLY_POINT", "fence_rows", "rally_rows", "render_fence", "render_rally",
           "extra_files"]

FENCE_SUFFIX = ".fence.waypoints"
RALLY_SUFFIX = ".rally.waypoints"

CMD_FENCE_RETURN_POINT = 5000
CMD_FENCE_INCLUSION, CMD_FENCE_EXCLUSION = 5001, 5002
CMD_RALLY_POINT = 5100


def fence_rows(m: FlightPlan) -> list[str]:
    """The fence file's rows: the fence's vertices (inclusion), then each no-fly area's."""
    out: list[str] = []
    areas = ([(CMD_FENCE_INCLUSION, m.fence)] if m.fence is not None else []) + \
        [(CMD_FENCE_EXCLUSION, a) for a in m.no_fly]
    for cmd, a in areas:
        for la, lo in zip(a.lat, a.lon):
            out.append(row(len(out), 0, FRAME_GLOBAL, cmd, (a.n, 0, 0, 0), float(la),
                           float(lo), 0.0))
    return out


def rally_rows(m: FlightPlan) -> list[str]:
    """The rally file's rows: one rally point each, at the flight altitude above home."""
    return [row(k, 0, FRAME_GLOBAL_RELATIVE_ALT, CMD_RALLY_POINT, (0, 0, 0, 0), la, lo,
                m.altitude_m) for k, (la, lo) in enumerate(m.rally)]


def _text(rows: list[str]) -> bytes:
    return ("\n".join([HEADER, *rows]) + "\n").encode("ascii")


def render_fence(m: FlightPlan) -> bytes:
    """The ``.fence.waypoints`` file as bytes (a header only when the plan has no geofence)."""
    return _text(fence_rows(m))


def render_rally(m: FlightPlan) -> bytes:
    """The ``.rally.waypoints`` file as bytes (a header only when the plan has no rally point)."""
    return _text(rally_rows(m))


def extra_files(m: FlightPlan) -> list[tuple[str, bytes]]:
    """``(suffix, bytes)`` of the files that go with ``<stem>.waypoints``: the fence file when
    the plan has a fence or a no-fly area, the rally file when it has rally points."""
    out: list[tuple[str, bytes]] = []
    if m.has_geofence:
        out.append((FENCE_SUFFIX, render_fence(m)))
    if m.rally:
        out.append((RALLY_SUFFIX, render_rally(m)))
    return out
