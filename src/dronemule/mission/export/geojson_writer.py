"""GeoJSON (RFC 7946) export: the path, the waypoints and the sensors as Features.

* one ``LineString`` Feature, ``kind: "path"``, all path points in flight order;
* one ``Point`` Feature per path point, ``kind: "waypoint"``, with ``seq``, ``role``
  (takeoff / waypoint / land / return), ``sensors`` (ids served there), ``alt_rel_home_m``,
  ``x``/``y`` in the planning CRS and ``cum_dist_m``;
* one ``Point`` Feature per sensor, ``kind: "sensor"``, with ``id``, ``range_m`` and
  ``served_by`` (the seq of its waypoint, or null).

Then, only when the plan has them (a plan without them renders exactly as before):

* one ``Polygon`` Feature per no-fly area, ``kind: "no_fly"``, with ``name``;
* one ``Polygon`` Feature for the operating fence, ``kind: "fence"``, with ``name``;
* one ``Point`` Feature per rally point, ``kind: "rally"``, with ``seq`` and
  ``alt_rel_home_m`` (the flight altitude).

Polygon rings are closed and the exterior counter-clockwise (RFC 7946), whatever the
orientation the area was given in (its vertices are otherwise kept, in order).

Positions are 2D ``[lon, lat]`` in WGS84 degrees (8 decimals): the mission altitude is above
home, not above the ellipsoid, so it lives in ``properties``. No ``crs`` member.

Upload-aware plans (:attr:`FlightPlan.timed`) add ``hold_s`` and ``t_arrive_s`` to each
waypoint and ``t_start_s``, ``t_end_s`` and ``channel`` (its upload window) to each sensor.

Terrain-aware plans (:attr:`FlightPlan.alt_amsl_m` given) add ``alt_amsl_m`` (metres above
mean sea level) as the last property of the path (the flight's one altitude) and of each
waypoint (its point's); a plan without it renders exactly as before.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ...io.atomic import atomic_write_bytes
from .flightplan import FlightPlan, FlightPlanArea

__all__ = ["SUFFIX", "airspace_features", "flight_features", "render", "write", "to_dict"]

SUFFIX = ".geojson"


def _pos(lon: float, lat: float) -> list[float]:
    return [round(float(lon), 8), round(float(lat), 8)]


def _feature(geom: dict[str, Any], props: dict[str, Any], fid: str) -> dict[str, Any]:
    return {"type": "Feature", "id": fid, "geometry": geom, "properties": props}


def _ring(a: FlightPlanArea) -> list[list[float]]:
    """The closed exterior ring, counter-clockwise in lon/lat (shoelace sign)."""
    lon, lat = a.lon, a.lat
    area2 = float(np.dot(lon, np.roll(lat, -1)) - np.dot(np.roll(lon, -1), lat))
    order = range(a.n) if area2 >= 0 else range(a.n - 1, -1, -1)
    pts = [_pos(lon[i], lat[i]) for i in order]
    return pts + pts[:1]


def airspace_features(no_fly: tuple[FlightPlanArea, ...], fence: FlightPlanArea | None,
                      rally: tuple[tuple[float, float], ...],
                      altitude_m: float) -> list[dict[str, Any]]:
    """The no-fly, fence and rally Features (``altitude_m``: the rally points' altitude
    above home)."""
    feats = [_feature({"type": "Polygon", "coordinates": [_ring(a)]},
                      {"kind": "no_fly", "name": a.name}, f"nofly-{k}")
             for k, a in enumerate(no_fly)]
    if fence is not None:
        feats.append(_feature({"type": "Polygon", "coordinates": [_ring(fence)]},
                              {"kind": "fence", "name": fence.name}, "fence"))
    feats += [_feature({"type": "Point", "coordinates": _pos(lo, la)},
                       {"kind": "rally", "seq": k, "alt_rel_home_m": altitude_m},
                       f"rally-{k}") for k, (la, lo) in enumerate(rally)]
    return feats


def to_dict(m: FlightPlan) -> dict[str, Any]:
    """The FeatureCollection: the path, its waypoints, the sensors, then the airspace."""
    return {"type": "FeatureCollection",
            "features": flight_features(m) + airspace_features(m.no_fly, m.fence, m.rally,
                                                               m.altitude_m)}


def flight_features(m: FlightPlan) -> list[dict[str, Any]]:
    """The path, its waypoints and the sensors, as Features."""
    cum = m.cumulative_distance_m()
    roles = m.roles
    feats = [_feature(
        {"type": "LineString", "coordinates": [_pos(lo, la) for la, lo in zip(m.lat, m.lon)]},
        {"kind": "path", "name": m.name, "method": m.method, "closed": m.closed,
         "length_m": round(float(cum[-1]), 3), "alt_rel_home_m": m.altitude_m,
         "home_amsl_m": m.home_amsl_m, "cruise_speed_mps": m.cruise_speed_mps,
         "planning_crs": m.crs, "n_points": m.n},
        "path")]
    if m.alt_amsl_m is not None:
        feats[0]["properties"]["alt_amsl_m"] = round(m.altitude_amsl_m, 3)
    arrive = m.arrival_s() if m.timed else None
    for i in range(m.n):
        props: dict[str, Any] = {
            "kind": "waypoint", "seq": i, "role": roles[i], "sensors": list(m.serves[i]),
            "alt_rel_home_m": m.altitude_m, "x": round(float(m.x[i]), 4),
            "y": round(float(m.y[i]), 4), "cum_dist_m": round(float(cum[i]), 3)}
        if arrive is not None:
            props["hold_s"] = float(m.holds[i])
            props["t_arrive_s"] = round(float(arrive[i]), 3)
        if m.alt_amsl_m is not None:
            props["alt_amsl_m"] = round(float(m.alt_amsl_m[i]), 3)
        feats.append(_feature({"type": "Point", "coordinates": _pos(m.lon[i], m.lat[i])},
                              props, f"wp-{i}"))
    for s in m.sensors:
        props = {"kind": "sensor", "id": s.id, "range_m": s.range_m,
                 "served_by": m.served_by(s.id), "x": round(s.x, 4), "y": round(s.y, 4)}
        w = m.windows.get(s.id)
        if m.timed and w is not None:
            props.update(t_start_s=w[0], t_end_s=w[1], channel=w[2])
        feats.append(_feature({"type": "Point", "coordinates": _pos(s.lon, s.lat)}, props,
                              f"sensor-{s.id}"))
    return feats


def render(m: FlightPlan) -> bytes:
    """The GeoJSON file as bytes (UTF-8, indented, strict JSON)."""
    return (json.dumps(to_dict(m), indent=1, allow_nan=False, ensure_ascii=False) + "\n"
            ).encode("utf-8")


def write(m: FlightPlan, path: str | Path) -> Path:
    """Write the ``.geojson`` file atomically."""
    return atomic_write_bytes(path, render(m))
