"""Load a deployment from any supported file into a
:class:`~dronemule.planning.core.problem.Problem`.

Formats: metric CSV (``id,x,y[,range_m]``), geographic CSV (``id,lat,lon``), GeoJSON
FeatureCollection of Points, KML / KMZ Placemarks with Points, and Mennell ``.cetsp`` (its
depot is start and end). No-fly zones and an operating fence come from their own files
(:mod:`dronemule.mission.airspace`) and travel with the problem (``Problem.zones``). A CSV is
metric or geographic by its header (``x,y`` or ``lat,lon`` columns, under the readers' names,
:data:`~dronemule.io.geojson_reader.CSV_COLUMNS`; both pairs is an error). With
geographic input the points are projected to a local metric CRS and the projection is kept
so that the plan can be transformed back; the :class:`Deployment` also records how it was
loaded (``inputs``), which ``plan.json`` reports.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..io.cetsp_reader import MAX_METRES as CETSP_MAX_METRES
from ..io.cetsp_reader import read_cetsp
from ..io.sensors_csv import csv_kind, read_metric_csv
from ..planning.core.problem import Problem


@dataclass(frozen=True, eq=False)
class Deployment:
    """A problem plus what is needed to report it: the projection and sensors' lat/lon.

    Attributes
    ----------
    problem : Problem
        What the planners solve (metres; for geographic input in the local projection, with
        the ranges shrunk by the projection's scale error).
    projection : LocalProjection or None
        WGS84 <-> plane, for geographic input.
    lat, lon : arrays (N,) or None
        The sensors' WGS84 positions as read.
    source : str
        The file read.
    geographic : bool
        Whether the input was latitude/longitude.
    given_ranges : array (N,)
        The ranges as given.
    inputs : dict
        ``range_m``, ``start`` and ``end`` as passed to :func:`load_deployment` (points as
        ``"A,B"`` text), recorded in ``plan.json``'s ``parameters``.
    data_bits : array (N,) or None
        Per-sensor ``data_bits`` as read (CSV column, GeoJSON property; NaN where a sensor
        gives none, None for formats without it), for the upload timeline.
    elevation_m : array (N,) or None
        Per-sensor elevation in metres as read (GeoJSON Point's third coordinate or
        ``elevation_m`` property, CSV ``elevation_m`` column; NaN where a sensor gives none,
        None for formats without it): the sensors' ground on terrain (:attr:`terrain`).
    warnings : tuple of str
        Things about the input the user should know that are not errors, one line each
        without the ``warning:`` prefix (the CLI prints them).
    airspace : Airspace or None
        The no-fly zones and the fence as read (``problem.zones`` holds them in the plane,
        without a buffer; the planner adds it).
    terrain : Terrain or None
        The ground of the sensors, of home and (with a DEM) everywhere
        (:class:`~dronemule.mission.terrain.Terrain`); None on flat ground.
    """

    problem: Problem
    projection: Any = None
    lat: np.ndarray | None = None
    lon: np.ndarray | None = None
    source: str = ""
    geographic: bool = False
    given_ranges: np.ndarray | None = None
    inputs: Mapping[str, Any] = field(default_factory=dict)
    data_bits: np.ndarray | None = None
    elevation_m: np.ndarray | None = None
    warnings: tuple[str, ...] = ()
    airspace: Any = None
    terrain: Any = None

    def at_altitude(self, altitude_m: float, *, check: bool = True) -> Deployment:
        """The deployment flown at ``altitude_m`` above home: on terrain every sensor's
        region from its own vertical distance (InfeasibleError naming a sensor the aircraft
        passes too far above or below to hear; with ``check=False`` such a sensor gets an
        empty region instead: a provisional problem); flat, the problem at that altitude."""
        import dataclasses

        pr = self.problem
        h = float(altitude_m)
        if self.terrain is None:
            r = np.asarray(self.given_ranges if self.given_ranges is not None else pr.ranges)
            if self.geographic:
                r = np.asarray(self.projection.planar_slant_range(r, h), float)
            new = Problem(pr.centers, r, pr.start, pr.end, closed=pr.closed, altitude=h,
                          ids=pr.ids, zones=pr.zones)
            return dataclasses.replace(self, problem=new)
        from .terrain import unreachable_by_height

        dz = self.terrain.heights(h)
        r = np.asarray(self.given_ranges, float)
        if check:
            unreachable_by_height(pr.ids, r, dz, 0.0, h)
        else:
            dz = np.clip(dz, -r, r)
        k = 1.0 if self.projection is None else min(1.0, float(self.projection.min_scale))
        r_plan = np.sqrt(k * k * np.maximum(r * r - dz * dz, 0.0) + dz * dz)
        new = Problem(pr.centers, r_plan, pr.start, pr.end, closed=pr.closed, altitude=h,
                      ids=pr.ids, zones=pr.zones, heights=dz)
        return dataclasses.replace(self, problem=new)

    def bits(self, default: float) -> np.ndarray:
        """Bits per sensor: its own ``data_bits`` where given, else ``default``."""
        b = np.full(self.problem.n, float(default))
        if self.data_bits is not None:
            own = np.asarray(self.data_bits, float)
            b = np.where(np.isnan(own), b, own)
        return b


def point_text(pt: Sequence[float] | None) -> str | None:
    """``(a, b)`` as ``"a,b"`` with the shortest exact decimals
    (``(0.0, 1e4)`` -> ``"0,10000"``)."""
    if pt is None:
        return None

    def num(v: float) -> str:
        t = repr(float(v))
        return t[:-2] if t.endswith(".0") else t

    return ",".join(num(v) for v in pt)


#: largest coordinate magnitude, range and altitude accepted, in metres (a million km: far
#: beyond any flight, small enough that squares and sums of distances stay finite)
MAX_METRES = CETSP_MAX_METRES


def _check_extent(centers: np.ndarray, ranges: np.ndarray, ids: Sequence[str], src: str,
                  start: Sequence[float] | np.ndarray | None,
                  end: Sequence[float] | np.ndarray | None, altitude: float) -> None:
    """Refuse numbers so large that the geometry would overflow (exit 2, not a crash)."""
    c = np.asarray(centers, float).reshape(-1, 2)
    big = np.flatnonzero(np.abs(c).max(axis=1) > MAX_METRES) if len(c) else np.empty(0, int)
    if big.size:
        i = int(big[0])
        raise InputError(f"sensor '{ids[i]}' at ({c[i, 0]:g}, {c[i, 1]:g}) m is beyond the "
                         f"supported extent (|x|, |y| <= {MAX_METRES:g} m)", file=src,
                         row=i + 1, field="x")
    r = np.asarray(ranges, float).reshape(-1)
    big = np.flatnonzero(r > MAX_METRES)
    if big.size:
        i = int(big[0])
        raise InputError(f"sensor '{ids[i]}': range {r[i]:g} m exceeds the supported maximum "
                         f"{MAX_METRES:g} m", file=src, row=i + 1, field="range_m")
    for name, pt in (("start", start), ("end", end)):
        if pt is not None and max(abs(float(pt[0])), abs(float(pt[1]))) > MAX_METRES:
            raise InputError(f"--{name} ({float(pt[0]):g}, {float(pt[1]):g}) is beyond the "
                             f"supported extent (|x|, |y| <= {MAX_METRES:g} m)", field=name)
    if altitude > MAX_METRES:
        raise InputError(f"--altitude {altitude:g} m exceeds the supported maximum "
                         f"{MAX_METRES:g} m", field="altitude")


def _file_kind(path: Path) -> str:
    """``cetsp``, ``geojson``, ``metric`` or ``geo`` (lat/lon CSV), by suffix and CSV header."""
    suf = path.suffix.lower()
    if suf == ".cetsp":
        return "cetsp"
    if suf in (".geojson", ".json"):
        return "geojson"
    if suf in (".kml", ".kmz"):
        return "kml"
    if suf in (".csv", ".txt"):
        return csv_kind(path)
    raise InputError(f"unknown file type '{suf or '(none)'}': expected .csv, .geojson, .json, "
                     ".kml, .kmz or .cetsp", file=str(path))


def _ranges(given: np.ndarray, default: float | None, ids: Sequence[str], src: str) -> np.ndarray:
    r = np.asarray(given, float).copy()
    miss = np.isnan(r)
    if np.any(miss):
        if default is None:
            i = int(np.flatnonzero(miss)[0])
            raise InputError(f"sensor '{ids[i]}' has no range: give --range or a range_m value",
                             file=src, row=i + 1, field="range_m")
        r[miss] = default
    return r


def load_deployment(path: str | Path, *, range_m: float | None = None,
                    altitude: float | None = 0.0,
                    start: Sequence[float] | None = None, end: Sequence[float] | None = None,
                    closed: bool = False, crs: str | None = None,
                    no_fly: Sequence[str | Path] = (), fence: str | Path | None = None,
                    dem: str | Path | None = None, sensor_height: float = 0.0,
                    home_amsl: float | None = None) -> Deployment:
    """Read a sensors file and build the problem.

    Parameters
    ----------
    range_m : float, optional
        Range of the sensors without a ``range_m`` of their own (``.cetsp`` radii win).
    start, end : (x, y) metres, or (lat, lon) degrees for geographic input
        ``end`` omitted or ``closed`` gives a closed tour; a ``.cetsp`` file's depot is used
        when ``start`` is omitted.
    crs : str, optional
        Projected CRS for geographic input (default: UTM zone of the deployment's centre).
    no_fly : sequence of paths
        Files of no-fly zones (GeoJSON Polygon / MultiPolygon features, KML or KMZ
        polygons; lon/lat for geographic input, x/y metres for a metric one).
    fence : path, optional
        File with the one inclusion polygon of the operating area.
    dem : path, optional
        A GeoTIFF elevation model (any CRS, metres AMSL): the ground of the sensors without
        an elevation of their own, of home and the bases, and of every leg
        (:mod:`dronemule.mission.terrain`). Geographic input only.
    sensor_height : float
        Antennas above their ground (m).
    altitude : float or None
        Flight altitude above the take-off point (m); None: chosen by the planner
        (``--altitude auto``, with a DEM): the deployment's problem is then provisional.
    home_amsl : float, optional
        The take-off point's ground (m AMSL); default the DEM's there. Needed when the
        sensors give elevations and there is no DEM.
    """
    if dem is not None and Path(path).suffix.lower() not in (".geojson", ".json", ".kml",
                                                             ".kmz", ".csv", ".txt"):
        raise InputError("--dem needs geographic input (GeoJSON, KML or a lat,lon CSV)",
                         field="dem")
    if altitude is None and dem is None:
        raise InputError("--altitude auto needs a DEM (--dem FILE)", field="altitude")
    dep = _load(path, range_m=range_m, altitude=0.0 if altitude is None else altitude,
                start=start, end=end, closed=closed,
                crs=crs, dem=dem, sensor_height=sensor_height, home_amsl=home_amsl,
                altitude_auto=altitude is None)
    if dem is not None and not dep.geographic:
        raise InputError("--dem needs geographic input (GeoJSON, KML or a lat,lon CSV)",
                         field="dem")
    from .airspace import check_outside_zones, load_airspace

    air = load_airspace(tuple(no_fly), fence, geographic=dep.geographic)
    if air is None:
        return dep
    proj = dep.projection
    zones = air.zones(proj.to_xy if dep.geographic else None)
    pr = dep.problem
    ends = {"--start": pr.start} if pr.closed else {"--start": pr.start, "--end": pr.end}
    shown = {k: f"{k} {dep.inputs[k[2:]]}" for k in ends if dep.inputs.get(k[2:])}
    check_outside_zones(zones, ends, shown)
    import dataclasses

    return dataclasses.replace(dep, problem=pr.with_zones(zones), airspace=air,
                               inputs={**dep.inputs, "no_fly": [str(q) for q in no_fly],
                                       "fence": None if fence is None else str(fence)})


def _load(path: str | Path, *, range_m: float | None, altitude: float,
          start: Sequence[float] | None, end: Sequence[float] | None, closed: bool,
          crs: str | None, dem: str | Path | None = None, sensor_height: float = 0.0,
          home_amsl: float | None = None, altitude_auto: bool = False) -> Deployment:
    """:func:`load_deployment` without the airspace."""
    p = Path(path)
    if range_m is not None and not (np.isfinite(range_m) and range_m >= 0):
        raise InputError(f"--range must be a finite number >= 0, got {range_m}", field="range")
    if range_m is not None and range_m > MAX_METRES:
        raise InputError(f"--range {range_m:g} m exceeds the supported maximum {MAX_METRES:g} m",
                         field="range")
    inputs = {"range_m": None if range_m is None else float(range_m),
              "start": point_text(start), "end": point_text(end)}
    if not (np.isfinite(altitude) and altitude >= 0):
        raise InputError(f"--altitude must be a finite number >= 0, got {altitude}",
                         field="altitude")
    if not p.is_file():
        raise InputError("no such file", file=str(p))
    kind = _file_kind(p)
    if closed and end is not None and start is not None and tuple(end) != tuple(start):
        raise InputError("--closed with an --end different from --start", field="end")
    if kind == "cetsp":
        pr = read_cetsp(p)
        s = pr.start if start is None else np.asarray(start, float)
        is_closed = closed or end is None or tuple(end) == tuple(s)
        rc = pr.ranges if range_m is None else np.full(pr.n, float(range_m))
        _check_extent(pr.centers, rc, pr.ids, str(p), s, None if is_closed else end, altitude)
        prob = Problem(pr.centers, rc, s, s if is_closed else np.asarray(end, float),
                       closed=is_closed, altitude=altitude, ids=pr.ids)
        _check_altitude(prob.ranges, altitude, prob.ids, str(p))
        return Deployment(prob, source=str(p), given_ranges=prob.ranges, inputs=inputs)
    if start is None:
        raise InputError("--start is required for this input", field="start")
    is_closed = closed or end is None or tuple(end) == tuple(start)
    if kind == "metric":
        ms = read_metric_csv(p)
        r = _ranges(ms.range_m, range_m, ms.ids, str(p))
        _check_extent(ms.xy, r, ms.ids, str(p), start, None if is_closed else end, altitude)
        elev = np.asarray(ms.elevation_m, float)
        s = np.asarray(start, float)
        e = s if is_closed else np.asarray(end, float)
        if not np.isnan(elev).all():   # elevations: 3-D regions (a DEM needs lat/lon input)
            from .terrain import terrain_of

            terrain = terrain_of(elev, None, sensor_height, home_amsl, None, None, start,
                                 None, ms.ids, str(p))
            dep = Deployment(Problem(ms.xy, r, s, e, closed=is_closed, altitude=0.0,
                                     ids=ms.ids, heights=0.0 * r),
                             source=str(p), given_ranges=r, inputs=inputs,
                             data_bits=np.asarray(ms.data_bits, float), elevation_m=elev,
                             terrain=terrain)
            return dep.at_altitude(altitude)
        _check_altitude(r, altitude, ms.ids, str(p))
        prob = Problem(ms.xy, r, s, e, closed=is_closed, altitude=altitude, ids=ms.ids)
        return Deployment(prob, source=str(p), given_ranges=r, inputs=inputs,
                          data_bits=np.asarray(ms.data_bits, float), elevation_m=elev)
    from ..io.geojson_reader import read_geojson, read_latlon_csv
    from .projection import LocalProjection

    if kind == "kml":
        from ..io.kml_reader import read_kml_sensors

        gs = read_kml_sensors(p)
    else:
        gs = read_geojson(p) if kind == "geojson" else read_latlon_csv(p)
    _check_latlon(start, "start")
    if not is_closed:
        _check_latlon(end, "end")
    r = _ranges(gs.range_m, range_m, gs.ids, str(p))
    _check_extent(np.zeros((0, 2)), r, gs.ids, str(p), None, None, altitude)
    elev = np.asarray(gs.elevation_m, float)
    on_terrain = dem is not None or not np.isnan(elev).all()
    if not on_terrain:
        _check_altitude(r, altitude, gs.ids, str(p))
    lat = np.asarray(gs.lat, float)
    lon = np.asarray(gs.lon, float)
    ends = [start] if is_closed or end is None else [start, end]
    pts_lat = np.concatenate([lat, [float(q[0]) for q in ends]])
    pts_lon = np.concatenate([lon, [float(q[1]) for q in ends]])
    proj = LocalProjection.for_points(pts_lat, pts_lon, crs=crs)
    x, y = proj.to_xy(lat, lon)
    sx, sy = proj.to_xy(start[0], start[1])
    e = np.array([sx, sy], float)
    if not is_closed:
        assert end is not None
        ex, ey = proj.to_xy(end[0], end[1])
        e = np.array([ex, ey], float)
    if on_terrain:
        from .terrain import terrain_of

        terrain = terrain_of(elev, dem, sensor_height, home_amsl, lat, lon, start,
                             None if is_closed else end, gs.ids, str(p))
        dep = Deployment(Problem(np.column_stack([x, y]), r, np.array([sx, sy], float), e,
                                 closed=is_closed, altitude=0.0, ids=gs.ids, heights=0.0 * r),
                         projection=proj, lat=lat, lon=lon, source=str(p), geographic=True,
                         given_ranges=r, inputs={**inputs, "dem": None if dem is None
                                                 else str(dem)},
                         data_bits=np.asarray(gs.data_bits, float), elevation_m=elev,
                         terrain=terrain)
        if altitude_auto:   # the planner chooses it: provisional, at the highest antenna
            top = float(np.max(terrain.ground_amsl_m)) + terrain.sensor_height_m if len(r) \
                else terrain.home_amsl_m
            return dep.at_altitude(max(0.0, top - terrain.home_amsl_m), check=False)
        return dep.at_altitude(altitude)
    r_plan = np.asarray(proj.planar_slant_range(r, altitude), float)
    prob = Problem(np.column_stack([x, y]), r_plan, np.array([sx, sy], float), e,
                   closed=is_closed, altitude=altitude, ids=gs.ids)
    return Deployment(prob, projection=proj, lat=lat, lon=lon, source=str(p), geographic=True,
                      given_ranges=r, inputs=inputs, data_bits=np.asarray(gs.data_bits, float),
                      elevation_m=elev)


def _check_altitude(r: np.ndarray, h: float, ids: Sequence[str], src: str) -> None:
    bad = np.flatnonzero(np.asarray(r) < h)
    if bad.size:
        i = int(bad[0])
        raise InputError(f"sensor '{ids[i]}': altitude {h:g} m exceeds its range {r[i]:g} m, "
                         "so the UAV can never hear it", file=src, row=i + 1, field="range_m")


def _check_latlon(pt: Sequence[float] | None, name: str) -> None:
    if pt is None:
        raise InputError(f"--{name} is required", field=name)
    lat, lon = pt
    if not -90.0 <= lat <= 90.0:
        raise InputError(f"--{name}: latitude {lat} outside [-90, 90] (give LAT,LON)",
                         field=name)
    if not -180.0 <= lon <= 180.0:
        raise InputError(f"--{name}: longitude {lon} outside [-180, 180] (give LAT,LON)",
                         field=name)
