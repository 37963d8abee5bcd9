"""The flight plan every exporter writes: a planned path in metres and in WGS84 degrees.

A :class:`FlightPlan` is the vehicle-level view of a plan: the path in flight order (``start``
first, ``end`` last; a closed tour ends with its start again), the sensors, and which path
point serves which sensor. It is built from a ``plan.json`` document
(:meth:`FlightPlan.from_plan`), usually through the public
:meth:`dronemule.mission.mission.Mission.flight_plan`. How the exporters turn it into vehicle
commands:

* path point 0 (the start) is the home / take-off position: ``NAV_TAKEOFF`` to ``altitude_m``
  above it, then ``DO_CHANGE_SPEED`` to ``cruise_speed_mps``;
* path points 1 .. n-2 are ``NAV_WAYPOINT`` at ``altitude_m`` above home;
* the last point is ``NAV_LAND`` (open path) or ``NAV_RETURN_TO_LAUNCH`` (closed tour, the
  point being the start again).

Altitudes: a flight keeps one altitude, ``altitude_m`` above home = ``home_amsl_m +
altitude_m`` above mean sea level. :attr:`FlightPlan.alt_frame` says how the mission items
express it: ``'relative'`` (MAVLink frame 3, above home, the default) or ``'amsl'`` (frame 0),
the frame a terrain-aware plan uses, since its bases stand on ground of other heights than
home. :attr:`FlightPlan.alt_amsl_m` (one AMSL altitude per path point) marks a terrain-aware
plan: the GeoJSON and CSV exports then carry it; a plan without it exports as before.

Holds (upload-aware plans, ``holds_s`` and ``schedule`` of ``plan.json``): the hold at a path
point is its ``NAV_WAYPOINT``'s hold time (param1, seconds, as QGroundControl and ArduPilot
read it). Take-off and landing commands have no hold time, so a hold at path point 0 becomes a
``NAV_WAYPOINT`` on the start, at flight altitude, right after take-off, and a hold at the last
point a ``NAV_WAYPOINT`` on it before ``NAV_LAND`` / ``NAV_RETURN_TO_LAUNCH`` (see
:meth:`FlightPlan.mission_points`). :attr:`FlightPlan.windows` gives each sensor's upload window.

Sensor attribution (:meth:`FlightPlan.from_plan`): a sensor whose plan entry says ``segment``
``k`` (first within range on the leg ``path[k] -> path[k+1]``) is served by whichever of the
two ends of that leg is nearer to the sensor (ties: ``path[k+1]``), so a waypoint lists the
sensors heard best from there. Without a segment, the leg nearest ``served_at`` (or the
sensor) is used.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...errors import InputError
from ...planning.core.geometry import point_segment_distances

__all__ = ["ALT_FRAMES", "FlightPlanArea", "FlightPlanSensor", "FlightPlan", "nearer_end",
           "ROLE_TAKEOFF", "ROLE_WAYPOINT", "ROLE_LAND", "ROLE_RETURN"]

ROLE_TAKEOFF, ROLE_WAYPOINT, ROLE_LAND, ROLE_RETURN = "takeoff", "waypoint", "land", "return"

#: Points closer than this (metres in the plane) are the same point.
_SAME_M = 1e-6
#: Points closer than this (degrees) are the same point.
_SAME_DEG = 1e-9
#: AMSL altitudes of a flight's points may differ from its one altitude by this much (metres).
_SAME_ALT_M = 1e-3
#: Altitude frames of the mission items (see :attr:`FlightPlan.alt_frame`).
ALT_FRAMES = ("relative", "amsl")


def _ro(a: Any, name: str) -> np.ndarray:
    try:
        arr = np.array(a, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be numbers", field=name) from None
    arr.setflags(write=False)
    return arr


def _finite(v: Any, name: str) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {v!r}", field=name) from None
    if not math.isfinite(x):
        raise InputError(f"{name} must be finite, got {x}", field=name)
    return x


@dataclass(frozen=True)
class FlightPlanSensor:
    """One sensor: id, planar position (CRS metres), WGS84 position, slant range (metres)."""

    id: str
    x: float
    y: float
    lat: float
    lon: float
    range_m: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "id", str(self.id))
        for name in ("x", "y", "lat", "lon"):
            object.__setattr__(self, name, _finite(getattr(self, name), f"sensor {self.id} {name}"))
        r = float(self.range_m)
        if math.isnan(r) or r < 0 or math.isinf(r):
            raise InputError(f"sensor {self.id}: range must be a finite number >= 0, got {r}",
                             field="range_m")
        object.__setattr__(self, "range_m", r)
        if not (-90 <= self.lat <= 90 and -180 <= self.lon <= 180):
            raise InputError(f"sensor {self.id}: position ({self.lat}, {self.lon}) is not a "
                             f"WGS84 latitude/longitude", field="lat")


@dataclass(frozen=True, eq=False)
class FlightPlanArea:
    """A named polygon in WGS84 degrees: a no-fly area or the operating fence.

    Parameters
    ----------
    name : str
        Shown by the exports (KML and GeoJSON names, the map's tooltip).
    lat, lon : arrays (k,)
        The vertices in order, an open ring (the first vertex is not repeated at the end; a
        repeated one is dropped here, so every exporter can close the ring itself where its
        format wants it closed). At least 3 vertices, each a valid WGS84 latitude/longitude.
        Stored as read-only float arrays; the orientation is kept as given (the ``.plan`` and
        the Mission Planner files take the vertices as they are; GeoJSON reorients).
    """

    name: str
    lat: np.ndarray
    lon: np.ndarray

    def __post_init__(self) -> None:
        name = str(self.name)
        lat, lon = _ro(self.lat, f"area {name} lat"), _ro(self.lon, f"area {name} lon")
        if lat.size != lon.size:
            raise InputError(f"area {name}: {lat.size} latitudes for {lon.size} longitudes",
                             field="polygon")
        bad = np.flatnonzero(~(np.isfinite(lat) & np.isfinite(lon)))
        if bad.size:
            raise InputError(f"area {name}: vertex {int(bad[0])} is not finite",
                             field="polygon")
        bad = np.flatnonzero((np.abs(lat) > 90) | (np.abs(lon) > 180))
        if bad.size:
            i = int(bad[0])
            raise InputError(f"area {name}: vertex {i} ({lat[i]}, {lon[i]}) is not a WGS84 "
                             f"latitude/longitude", field="polygon")
        if lat.size > 1 and abs(lat[-1] - lat[0]) <= _SAME_DEG and \
                abs(lon[-1] - lon[0]) <= _SAME_DEG:
            lat, lon = lat[:-1].copy(), lon[:-1].copy()   # a closed ring: make it open
            lat.setflags(write=False)
            lon.setflags(write=False)
        if lat.size < 3:
            raise InputError(f"area {name}: a polygon needs at least 3 vertices, got "
                             f"{lat.size}", field="polygon")
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "lat", lat)
        object.__setattr__(self, "lon", lon)

    @property
    def n(self) -> int:
        """Number of vertices (of the open ring)."""
        return int(self.lat.size)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, FlightPlanArea) and self.name == other.name and \
            np.array_equal(self.lat, other.lat) and np.array_equal(self.lon, other.lon)

    def __hash__(self) -> int:
        return hash((self.name, self.lat.tobytes(), self.lon.tobytes()))


@dataclass(frozen=True, eq=False)
class FlightPlan:
    """A flight path with the sensors it serves, ready for export.

    Parameters
    ----------
    x, y : arrays (n,)
        Path points in the planning plane (metres, ``crs``), in flight order.
    lat, lon : arrays (n,)
        The same points in WGS84 degrees.
    serves : n tuples of sensor ids
        Sensors served at each path point (may be empty).
    sensors : tuple of FlightPlanSensor
    altitude_m : float
        Flight altitude above the take-off point (home), > 0.
    home_amsl_m : float
        Height of home above mean sea level (``.plan``/WPL home, KML absolute altitudes).
    cruise_speed_mps : float
        Horizontal speed, > 0.
    closed : bool
        Closed tour: the path returns to its start (appended if missing) and ends with RTL.
    crs : str
        The planning plane's CRS (``LocalProjection.crs``).
    firmware_type, vehicle_type : int
        MAV_AUTOPILOT (3 ArduPilot, 12 PX4, 0 generic) and MAV_TYPE (2 quadrotor) for ``.plan``.
    holds_s : array (n,), optional
        Hover time at each path point (s); None: an A1 plan without a schedule (no holds, and
        the exports keep their A1 form).
    windows : mapping, optional
        Sensor id to its upload window ``(t_start_s, t_end_s, channel)``.
    accept_radius_m : float
        Waypoint acceptance radius of the mission items (``NAV_WAYPOINT`` param2, metres;
        0: the autopilot's default). A plan with a position margin carries the margin, so the
        autopilot never counts a waypoint reached farther off than the plan allows.
    no_fly : tuple of FlightPlanArea
        Areas the path keeps out of: the exclusion polygons of the geofence.
    fence : FlightPlanArea, optional
        The operating area the path stays inside: the inclusion polygon of the geofence.
    rally : tuple of (lat, lon)
        Rally points (the landing bases), WGS84 degrees; their altitude is ``altitude_m``
        above home, the flight altitude.
    alt_frame : {'relative', 'amsl'}
        Altitude frame of the mission items. ``'relative'`` (default): MAVLink frame 3
        (``GLOBAL_RELATIVE_ALT``, QGC AltitudeMode 1), altitudes above home
        (``altitude_m``). ``'amsl'``: frame 0 (``GLOBAL``, AltitudeMode 2), every positioned
        item at :attr:`altitude_amsl_m` = ``home_amsl_m + altitude_m`` above mean sea level,
        which holds over any terrain whatever the autopilot takes home to be.
    alt_amsl_m : array (n,), optional
        AMSL altitude of each path point (a terrain-aware plan). A flight keeps one altitude,
        so every value must be ``home_amsl_m + altitude_m`` within 1 mm. When given, the
        GeoJSON waypoints and the CSV rows get an ``alt_amsl_m`` property / column (last);
        without it they are as they were.
    land_amsl_m : float, optional
        Ground height AMSL at the landing point (a base may lie higher or lower than home):
        the altitude of ``NAV_LAND`` (frame 0: this value; frame 3: this minus
        ``home_amsl_m``). ``None``: the ground at home (0 above home), as before.
    """

    x: np.ndarray
    y: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    serves: tuple[tuple[str, ...], ...]
    sensors: tuple[FlightPlanSensor, ...]
    altitude_m: float
    home_amsl_m: float = 0.0
    cruise_speed_mps: float = 10.0
    closed: bool = False
    crs: str = ""
    name: str = "dronemule mission"
    method: str = ""
    firmware_type: int = 3
    vehicle_type: int = 2
    holds_s: Any = None
    windows: Mapping[str, tuple[float, float, int]] = field(default_factory=dict)
    accept_radius_m: float = 0.0
    no_fly: tuple[FlightPlanArea, ...] = ()
    fence: FlightPlanArea | None = None
    rally: tuple[tuple[float, float], ...] = ()
    alt_frame: str = "relative"
    alt_amsl_m: Any = None
    land_amsl_m: float | None = None
    _served_by: Mapping[str, int] = field(default_factory=dict, init=False, repr=False,
                                          compare=False)

    def __post_init__(self) -> None:
        x, y = _ro(self.x, "x"), _ro(self.y, "y")
        lat, lon = _ro(self.lat, "lat"), _ro(self.lon, "lon")
        n = x.size
        if not (y.size == lat.size == lon.size == n):
            raise InputError(f"path arrays differ in length: x {n}, y {y.size}, lat {lat.size}, "
                             f"lon {lon.size}", field="path")
        if n == 0:
            raise InputError("empty path", field="path")
        serves = tuple(tuple(str(s) for s in ids) for ids in self.serves)
        if len(serves) != n:
            raise InputError(f"serves has {len(serves)} entries for {n} path points",
                             field="serves")
        for arr, nm in ((x, "x"), (y, "y"), (lat, "lat"), (lon, "lon")):
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise InputError(f"path point {int(bad[0])}: {nm} is not finite", field=nm)
        bad = np.flatnonzero((np.abs(lat) > 90) | (np.abs(lon) > 180))
        if bad.size:
            i = int(bad[0])
            raise InputError(f"path point {i}: ({lat[i]}, {lon[i]}) is not a WGS84 "
                             f"latitude/longitude", field="lat")
        timed = self.holds_s is not None
        holds = np.zeros(n) if not timed else np.array(self.holds_s, dtype=np.float64).reshape(-1)
        if holds.size != n:
            raise InputError(f"holds_s has {holds.size} entries for {n} path points",
                             field="holds_s")
        bad = np.flatnonzero(~np.isfinite(holds) | (holds < 0))
        if bad.size:
            raise InputError(f"path point {int(bad[0])}: hold {holds[bad[0]]} s is not a "
                             f"finite number >= 0", field="holds_s")
        amsl = None
        if self.alt_amsl_m is not None:
            amsl = np.array(_ro(self.alt_amsl_m, "alt_amsl_m"))
            if amsl.size != n:
                raise InputError(f"alt_amsl_m has {amsl.size} entries for {n} path points",
                                 field="alt_amsl_m")
        closed = bool(self.closed)
        if closed and (n == 1 or abs(lat[-1] - lat[0]) > _SAME_DEG
                       or abs(lon[-1] - lon[0]) > _SAME_DEG):
            x, y = np.append(x, x[0]), np.append(y, y[0])
            lat, lon = np.append(lat, lat[0]), np.append(lon, lon[0])
            serves = serves + ((),)
            holds = np.append(holds, 0.0)
            amsl = None if amsl is None else np.append(amsl, amsl[0])
            for a in (x, y, lat, lon):
                a.setflags(write=False)
        if x.size < 2:
            raise InputError("an open path needs at least a start and an end point", field="path")
        sensors = tuple(self.sensors)
        by_id: dict[str, FlightPlanSensor] = {}
        for s in sensors:
            if not isinstance(s, FlightPlanSensor):
                raise InputError(f"sensors must be FlightPlanSensor, got {type(s).__name__}",
                                 field="sensors")
            if s.id in by_id:
                raise InputError(f"duplicate sensor id '{s.id}'", field="id")
            by_id[s.id] = s
        served_by: dict[str, int] = {}
        for i, ids in enumerate(serves):
            for sid in ids:
                if sid not in by_id:
                    raise InputError(f"path point {i} serves unknown sensor '{sid}'",
                                     field="serves")
                if sid in served_by:
                    raise InputError(f"sensor '{sid}' is attributed to path points "
                                     f"{served_by[sid]} and {i}", field="serves")
                served_by[sid] = i
        alt = _finite(self.altitude_m, "altitude_m")
        if alt <= 0:
            raise InputError(f"flight altitude above take-off must be > 0 m, got {alt:g}",
                             field="altitude_m")
        speed = _finite(self.cruise_speed_mps, "cruise_speed_mps")
        if speed <= 0:
            raise InputError(f"cruise speed must be > 0 m/s, got {speed:g}",
                             field="cruise_speed_mps")
        for k, v in (("x", x), ("y", y), ("lat", lat), ("lon", lon)):
            object.__setattr__(self, k, v)
        object.__setattr__(self, "serves", serves)
        object.__setattr__(self, "sensors", sensors)
        object.__setattr__(self, "closed", closed)
        object.__setattr__(self, "altitude_m", alt)
        object.__setattr__(self, "home_amsl_m", _finite(self.home_amsl_m, "home_amsl_m"))
        frame = str(self.alt_frame)
        if frame not in ALT_FRAMES:
            raise InputError(f"altitude frame must be one of {', '.join(ALT_FRAMES)}, got "
                             f"{self.alt_frame!r}", field="alt_frame")
        object.__setattr__(self, "alt_frame", frame)
        if amsl is not None:
            want = self.home_amsl_m + alt
            bad = np.flatnonzero(~(np.abs(amsl - want) <= _SAME_ALT_M))
            if bad.size:
                i = int(bad[0])
                raise InputError(f"path point {i}: alt_amsl_m {amsl[i]:g} m is not the "
                                 f"flight's altitude, home {self.home_amsl_m:g} m + "
                                 f"{alt:g} m = {want:g} m AMSL (a flight keeps one altitude)",
                                 field="alt_amsl_m")
            amsl.setflags(write=False)
        object.__setattr__(self, "alt_amsl_m", amsl)
        if self.land_amsl_m is not None:
            object.__setattr__(self, "land_amsl_m", _finite(self.land_amsl_m, "land_amsl_m"))
        acc = _finite(self.accept_radius_m, "accept_radius_m")
        if acc < 0:
            raise InputError(f"acceptance radius must be >= 0, got {acc}",
                             field="accept_radius_m")
        object.__setattr__(self, "accept_radius_m", acc)
        object.__setattr__(self, "cruise_speed_mps", speed)
        object.__setattr__(self, "firmware_type", int(self.firmware_type))
        object.__setattr__(self, "vehicle_type", int(self.vehicle_type))
        object.__setattr__(self, "crs", str(self.crs))
        object.__setattr__(self, "_served_by", served_by)
        holds.setflags(write=False)
        object.__setattr__(self, "holds_s", holds if timed else None)
        wins: dict[str, tuple[float, float, int]] = {}
        for sid, w in dict(self.windows or {}).items():
            if str(sid) not in by_id:
                raise InputError(f"window of unknown sensor '{sid}'", field="schedule")
            t0, t1, ch = w
            wins[str(sid)] = (_finite(t0, f"window of {sid}"), _finite(t1, f"window of {sid}"),
                              int(ch))
        object.__setattr__(self, "windows", wins)
        no_fly = tuple(self.no_fly or ())
        for area in no_fly + ((self.fence,) if self.fence is not None else ()):
            if not isinstance(area, FlightPlanArea):
                raise InputError(f"no-fly areas and the fence must be FlightPlanArea, got "
                                 f"{type(area).__name__}", field="airspace")
        object.__setattr__(self, "no_fly", no_fly)
        rally: list[tuple[float, float]] = []
        for j, pt in enumerate(self.rally or ()):
            try:
                la, lo = pt
            except (TypeError, ValueError):
                raise InputError(f"rally point {j} must be (lat, lon), got {pt!r}",
                                 field="rally") from None
            la, lo = _finite(la, f"rally point {j} lat"), _finite(lo, f"rally point {j} lon")
            if not (-90 <= la <= 90 and -180 <= lo <= 180):
                raise InputError(f"rally point {j}: ({la}, {lo}) is not a WGS84 "
                                 f"latitude/longitude", field="rally")
            rally.append((la, lo))
        object.__setattr__(self, "rally", tuple(rally))

    # ------------------------------------------------------------------ derived values
    @property
    def n(self) -> int:
        """Number of path points (take-off, waypoints and the final land / return point)."""
        return int(self.x.size)

    @property
    def roles(self) -> tuple[str, ...]:
        """``takeoff``, ``waypoint`` ..., then ``land`` (open) or ``return`` (closed)."""
        last = ROLE_RETURN if self.closed else ROLE_LAND
        return (ROLE_TAKEOFF,) + (ROLE_WAYPOINT,) * (self.n - 2) + (last,)

    @property
    def timed(self) -> bool:
        """Whether the plan has an upload schedule (holds and windows)."""
        return self.holds_s is not None

    @property
    def holds(self) -> np.ndarray:
        """Hover time at each path point (zeros for an A1 plan)."""
        return np.zeros(self.n) if self.holds_s is None else self.holds_s

    def mission_points(self) -> list[tuple[str, int, float]]:
        """The positioned mission items as ``(role, path point, hold s)``, in order.

        ``takeoff`` at point 0; a ``waypoint`` at point 0 when it has a hold (take-off has no
        hold time: the UAV climbs above the start, then holds there as at a waypoint); a
        ``waypoint`` per intermediate point with its hold; a ``waypoint`` at the last point
        when it has a hold, then ``land`` / ``return`` there. Holds go into the waypoints'
        param1 (NAV_WAYPOINT hold time, seconds).
        """
        h = self.holds
        out: list[tuple[str, int, float]] = [(ROLE_TAKEOFF, 0, 0.0)]
        if h[0] > 0:
            out.append((ROLE_WAYPOINT, 0, float(h[0])))
        out += [(ROLE_WAYPOINT, i, float(h[i])) for i in range(1, self.n - 1)]
        if h[-1] > 0:
            out.append((ROLE_WAYPOINT, self.n - 1, float(h[-1])))
        out.append((ROLE_RETURN if self.closed else ROLE_LAND, self.n - 1, 0.0))
        return out

    def arrival_s(self) -> np.ndarray:
        """Time (s from take-off) the UAV reaches each path point, holds included, at the
        cruise speed in the planning plane (the timeline's clock)."""
        seg = np.hypot(np.diff(self.x), np.diff(self.y)) / self.cruise_speed_mps
        h = self.holds
        return np.concatenate([[0.0], np.cumsum(seg + h[:-1])])

    @property
    def home_lat(self) -> float:
        """Latitude of home, the take-off point (path point 0)."""
        return float(self.lat[0])

    @property
    def home_lon(self) -> float:
        """Longitude of home, the take-off point (path point 0)."""
        return float(self.lon[0])

    @property
    def altitude_amsl_m(self) -> float:
        """Flight altitude above mean sea level (home AMSL + altitude above home)."""
        return self.home_amsl_m + self.altitude_m

    @property
    def amsl_frame(self) -> bool:
        """Whether the mission items are in frame 0 (AMSL) rather than 3 (above home)."""
        return self.alt_frame == "amsl"

    @property
    def item_altitude_m(self) -> float:
        """Altitude of the positioned mission items in their frame: above home (frame 3) or
        AMSL (frame 0)."""
        return self.altitude_amsl_m if self.amsl_frame else self.altitude_m

    @property
    def land_altitude_m(self) -> float:
        """Altitude of ``NAV_LAND`` in the items' frame: the landing ground (:attr:`land_amsl_m`,
        else home's), AMSL in frame 0 or above home in frame 3."""
        ground = self.home_amsl_m if self.land_amsl_m is None else self.land_amsl_m
        return ground if self.amsl_frame else ground - self.home_amsl_m

    @property
    def has_geofence(self) -> bool:
        """Whether the plan has a fence or a no-fly area (a geofence to export)."""
        return self.fence is not None or bool(self.no_fly)

    @property
    def has_airspace(self) -> bool:
        """Whether the plan has a fence, a no-fly area or a rally point."""
        return self.has_geofence or bool(self.rally)

    def served_by(self, sensor_id: str) -> int | None:
        """Index of the path point serving this sensor, or None."""
        return self._served_by.get(str(sensor_id))

    def planar_length_m(self) -> float:
        """Path length in the planning plane."""
        return float(np.hypot(np.diff(self.x), np.diff(self.y)).sum())

    def cumulative_distance_m(self) -> np.ndarray:
        """WGS84 geodesic distance flown from the start to each path point."""
        from ..projection import GEOD

        if self.n < 2:
            return np.zeros(self.n)
        _, _, d = GEOD.inv(self.lon[:-1], self.lat[:-1], self.lon[1:], self.lat[1:])
        return np.concatenate([[0.0], np.cumsum(np.asarray(d, float))])

    def __repr__(self) -> str:
        return (f"FlightPlan(n={self.n}, closed={self.closed}, sensors={len(self.sensors)}, "
                f"altitude_m={self.altitude_m}, crs={self.crs!r})")

    # ------------------------------------------------------------------ from plan.json
    @classmethod
    def from_plan(cls, plan: Mapping[str, Any], projection: Any, *,
                  altitude_m: float | None = None, home_amsl_m: float = 0.0,
                  cruise_speed_mps: float | None = None, name: str | None = None,
                  firmware_type: int = 3, vehicle_type: int = 2,
                  no_fly: Sequence[FlightPlanArea] = (), fence: FlightPlanArea | None = None,
                  rally: Sequence[tuple[float, float]] = (), alt_frame: str = "relative",
                  alt_amsl_m: Any = None, land_amsl_m: float | None = None) -> FlightPlan:
        """Build a mission from dronemule's plan.json dict and the plan's LocalProjection.

        ``altitude_m`` and ``cruise_speed_mps`` default to the plan's ``parameters``
        (``altitude_m``/``altitude``, ``cruise_speed_mps``/``speed_mps``/``speed``); the speed
        falls back to 10 m/s, a missing altitude is an error. ``path`` is completed with
        ``start`` / ``end`` if it does not begin / finish there (segment numbers shift along).
        ``no_fly``, ``fence`` and ``rally`` are passed on as they are (see the class), as are
        ``alt_frame`` and ``land_amsl_m``. ``alt_amsl_m`` is one number per point of the
        completed path, or a single number for all of them (a flight keeps one altitude).
        """
        if not isinstance(plan, Mapping):
            raise InputError("plan must be a JSON object", field="plan")
        params = plan.get("parameters") or {}
        if not isinstance(params, Mapping):
            raise InputError("'parameters' must be an object", field="parameters")
        if altitude_m is None:
            altitude_m = _first(params, ("altitude_m", "altitude"))
            if altitude_m is None:
                raise InputError("the plan gives no flight altitude; pass altitude_m",
                                 field="altitude_m")
        if cruise_speed_mps is None:
            cruise_speed_mps = _first(params, ("cruise_speed_mps", "speed_mps", "speed"))
            if cruise_speed_mps is None:
                cruise_speed_mps = 10.0
        closed = bool(plan.get("closed", False))
        path = _points(plan.get("path"), "path")
        start = _point(plan.get("start"), "start") if plan.get("start") is not None else None
        end = _point(plan.get("end"), "end") if plan.get("end") is not None else None
        if closed and start is None and path.shape[0]:
            start = path[0]
        if start is None and path.shape[0] == 0:
            raise InputError("the plan has neither a path nor a start", field="path")
        raw_h = plan.get("holds_s")
        holds = None
        if raw_h is not None:
            holds = np.asarray(_ro(raw_h, "holds_s"), float).copy()
            if holds.size != path.shape[0]:
                raise InputError(f"holds_s has {holds.size} entries for {path.shape[0]} path "
                                 f"points", field="holds_s")
        shift = 0
        if start is not None and (path.shape[0] == 0 or not _same(path[0], start)):
            path = np.vstack([start[None, :], path])
            shift = 1
            holds = None if holds is None else np.concatenate([[0.0], holds])
        if not closed and end is not None and not _same(path[-1], end):
            path = np.vstack([path, end[None, :]])
            holds = None if holds is None else np.append(holds, 0.0)
        if closed and not (path.shape[0] > 1 and _same(path[-1], path[0])):
            path = np.vstack([path, path[:1]])
            holds = None if holds is None else np.append(holds, 0.0)
        windows: dict[str, tuple[float, float, int]] = {}
        for e in plan.get("schedule") or []:
            if not isinstance(e, Mapping):
                raise InputError("schedule entries must be objects", field="schedule")
            windows[str(e.get("id"))] = (_finite(e.get("t_start_s"), "schedule t_start_s"),
                                         _finite(e.get("t_end_s"), "schedule t_end_s"),
                                         int(e.get("channel", 0)))
        lat, lon = projection.to_latlon(path[:, 0], path[:, 1])
        lat, lon = np.atleast_1d(np.asarray(lat, float)), np.atleast_1d(np.asarray(lon, float))
        if not (np.all(np.isfinite(lat)) and np.all(np.isfinite(lon))):
            raise InputError("the path does not map to valid latitude/longitude in "
                             f"{getattr(projection, 'crs', projection)}", field="path")

        raw = plan.get("sensors") or []
        if not isinstance(raw, Sequence) or isinstance(raw, (str, bytes)):
            raise InputError("'sensors' must be a list", field="sensors")
        n = path.shape[0]
        serves: list[list[str]] = [[] for _ in range(n)]
        sensors: list[FlightPlanSensor] = []
        for j, s in enumerate(raw):
            if not isinstance(s, Mapping):
                raise InputError(f"sensor {j} is not an object", field="sensors")
            sid = str(s.get("id", j))
            sx = _finite(s.get("x"), f"sensors[{j}].x")
            sy = _finite(s.get("y"), f"sensors[{j}].y")
            if s.get("lat") is not None and s.get("lon") is not None:
                slat = _finite(s["lat"], f"sensors[{j}].lat")
                slon = _finite(s["lon"], f"sensors[{j}].lon")
            else:
                slat, slon = (float(v) for v in projection.to_latlon(sx, sy))
            r = s.get("range_m")
            rng = _finite(r, f"sensors[{j}].range_m") if r is not None else 0.0
            sensors.append(FlightPlanSensor(sid, sx, sy, slat, slon, rng))
            wp = s.get("waypoint")
            if wp is not None and not plan.get("sorties"):   # where its upload happens
                if isinstance(wp, bool) or not isinstance(wp, (int, np.integer)) or \
                        not 0 <= int(wp) + shift < n:
                    raise InputError(f"sensor {sid}: waypoint must be a path index, got {wp!r}",
                                     field=f"sensors[{j}].waypoint")
                serves[int(wp) + shift].append(sid)
                continue
            k = _leg(s, j, path, shift, np.array([sx, sy]))
            if k is None:
                continue
            serves[nearer_end(path, k, np.array([sx, sy]))].append(sid)
        amsl = alt_amsl_m
        if amsl is not None and np.ndim(amsl) == 0:
            amsl = np.full(n, _finite(amsl, "alt_amsl_m"))
        return cls(path[:, 0], path[:, 1], lat, lon, tuple(tuple(v) for v in serves),
                   tuple(sensors), altitude_m=altitude_m, home_amsl_m=home_amsl_m,
                   cruise_speed_mps=cruise_speed_mps, closed=closed,
                   crs=str(getattr(projection, "crs", "")),
                   name=name or f"dronemule {plan.get('method', 'mission')}",
                   method=str(plan.get("method", "")), firmware_type=firmware_type,
                   vehicle_type=vehicle_type, holds_s=holds, windows=windows,
                   accept_radius_m=float(params.get("margin_m") or 0.0),
                   no_fly=tuple(no_fly), fence=fence, rally=tuple(rally), alt_frame=alt_frame,
                   alt_amsl_m=amsl, land_amsl_m=land_amsl_m)


def nearer_end(path: np.ndarray, k: int, centre: np.ndarray) -> int:
    """The end of leg ``path[k] -> path[k+1]`` nearer to ``centre`` (ties: ``k + 1``): the
    path point a sensor first served on that leg is attributed to."""
    a, b = path[k], path[k + 1]
    return k if np.hypot(*(a - centre)) < np.hypot(*(b - centre)) else k + 1


def _first(params: Mapping[str, Any], keys: tuple[str, ...]) -> Any:
    for k in keys:
        if params.get(k) is not None:
            return params[k]
    return None


def _point(v: Any, name: str) -> np.ndarray:
    try:
        p = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"'{name}' must be [x, y]", field=name) from None
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise InputError(f"'{name}' must be [x, y] with finite numbers, got {v!r}", field=name)
    return p


def _points(v: Any, name: str) -> np.ndarray:
    if v is None:
        return np.zeros((0, 2))
    try:
        p = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"'{name}' must be a list of [x, y]", field=name) from None
    if p.size == 0:
        return np.zeros((0, 2))
    if p.ndim != 2 or p.shape[1] != 2:
        raise InputError(f"'{name}' must be a list of [x, y], got shape {p.shape}", field=name)
    bad = np.flatnonzero(~np.all(np.isfinite(p), axis=1))
    if bad.size:
        raise InputError(f"'{name}' point {int(bad[0])} is not finite", field=name)
    return p


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.hypot(*(a - b)) <= _SAME_M)


def _leg(s: Mapping[str, Any], j: int, path: np.ndarray, shift: int,
         centre: np.ndarray) -> int | None:
    """Index k of the leg path[k] -> path[k+1] that serves sensor j, or None."""
    nlegs = path.shape[0] - 1
    if nlegs < 1:
        return None
    seg = s.get("segment")
    if seg is not None:
        if isinstance(seg, bool) or not isinstance(seg, (int, np.integer, float)) or \
                not float(seg).is_integer():
            raise InputError(f"sensor {s.get('id', j)}: segment must be an integer, got {seg!r}",
                             field=f"sensors[{j}].segment")
        k = int(seg)
        if k < 0:
            return None  # not served
        k += shift
        if k >= nlegs:
            raise InputError(f"sensor {s.get('id', j)}: segment {int(seg)} is not a leg of the "
                             f"path ({nlegs - shift} legs)", field=f"sensors[{j}].segment")
        return k
    at = s.get("served_at")
    p = _point(at, f"sensors[{j}].served_at") if at is not None else centre
    return int(np.argmin(point_segment_distances(p, path[:-1], path[1:])))
