"""The airspace of a deployment: no-fly zones and the operating fence, read from files,
projected into the planning plane, and checked.

The zones are kept as the authority draws them (the exports write their own vertices); the
plan keeps a buffer from them (``--zone-buffer``, default the position margin), which the
planner applies (:meth:`~dronemule.planning.core.zones.Zones.with_buffer`). The checks here
use shapely on the zones as given, independently of the router that planned the legs.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..planning.core.zones import Zones

__all__ = ["Airspace", "load_airspace", "check_outside_zones", "check_clear_of_buffer",
           "leg_conflicts", "CHECK_TOL_M"]

#: the independent check of the legs allows this much less than the buffer (m): the routes
#: run along the buffered zones' edges, and the buffer's polygon is drawn outside the exact
#: offset, so this is rounding only
CHECK_TOL_M = 0.01


@dataclass(frozen=True, eq=False)
class Airspace:
    """No-fly areas and the fence as read (input coordinates: lon/lat, or x/y metres).

    Attributes
    ----------
    no_fly : tuple of Area
        The zones, each an open ring as given.
    fence : Area or None
        The inclusion polygon of the operating area.
    sources : tuple of str
        The files read.
    geographic : bool
        Rings are (lon, lat) degrees (else x, y metres of the plane).
    """

    no_fly: tuple[Any, ...]
    fence: Any = None
    sources: tuple[str, ...] = ()
    geographic: bool = True

    def zones(self, to_xy: Callable[[np.ndarray, np.ndarray], tuple[Any, Any]] | None
              ) -> Zones:
        """The zones in the planning plane (no buffer yet); ``to_xy(lat, lon)`` projects
        geographic rings."""
        def plane(ring: np.ndarray) -> np.ndarray:
            r = np.asarray(ring, float)
            if not self.geographic or to_xy is None:
                return r.copy()
            x, y = to_xy(r[:, 1], r[:, 0])
            return np.column_stack([np.atleast_1d(x), np.atleast_1d(y)]).astype(float)

        return Zones(tuple(plane(a.ring) for a in self.no_fly),
                     names=tuple(a.name for a in self.no_fly),
                     fence=None if self.fence is None else plane(self.fence.ring))

    def to_dict(self, buffer_m: float) -> dict[str, Any]:
        """``plan.json``'s ``airspace``: the zones and the fence as given (``polygon`` as
        [lat, lon] pairs for geographic input, ``polygon_xy`` in metres otherwise)."""
        def area(a: Any) -> dict[str, Any]:
            r = np.asarray(a.ring, float)
            if self.geographic:
                return {"name": a.name, "polygon": [[float(la), float(lo)] for lo, la in r]}
            return {"name": a.name, "polygon_xy": [[float(x), float(y)] for x, y in r]}

        return {"buffer_m": float(buffer_m), "sources": list(self.sources),
                "no_fly": [area(a) for a in self.no_fly],
                "fence": None if self.fence is None else area(self.fence)}


def load_airspace(no_fly: Sequence[str | Path] = (), fence: str | Path | None = None, *,
                  geographic: bool = True) -> Airspace | None:
    """Read the no-fly files (GeoJSON, KML or KMZ polygons) and the fence file; None when
    neither is given. Zone names are made unique across files."""
    from ..io.zones_reader import read_areas, read_fence

    if not no_fly and fence is None:
        return None
    areas: list[Any] = []
    seen: dict[str, int] = {}
    import dataclasses

    for path in no_fly:
        for a in read_areas(path, what="no-fly zone", geographic=geographic):
            name = a.name
            if name in seen:
                seen[name] += 1
                name = f"{a.name} ({seen[a.name]})"
            seen.setdefault(name, 1)
            areas.append(a if name == a.name else dataclasses.replace(a, name=name))
    f = None if fence is None else read_fence(fence, geographic=geographic)
    sources = tuple(str(p) for p in no_fly) + (() if fence is None else (str(fence),))
    return Airspace(tuple(areas), f, sources, geographic)


def _polygons(zones: Zones) -> list[Any]:
    import shapely

    return [shapely.Polygon(p) for p in zones.polygons]


def check_outside_zones(zones: Zones, points: Mapping[str, np.ndarray],
                        shown: Mapping[str, str] | None = None) -> None:
    """InputError when a start, end or base lies inside a zone as given or outside the
    fence (``points``: option name to plane position; ``shown``: how to print it)."""
    import shapely

    polys = _polygons(zones)
    fence = None if zones.fence is None else shapely.Polygon(zones.fence)
    for name, p in points.items():
        pt = shapely.Point(float(p[0]), float(p[1]))
        what = (shown or {}).get(name, name)
        for zname, poly in zip(zones.names, polys):
            if poly.covers(pt):
                raise InputError(f"{what} lies inside no-fly zone '{zname}'; take off, land "
                                 f"and swap batteries outside every zone",
                                 field=name.split()[0].lstrip("-"))
        if fence is not None and not fence.covers(pt):
            raise InputError(f"{what} lies outside the operating fence "
                             f"({pt.distance(fence.exterior):,.0f} m away); the fence must "
                             f"contain home and every base", field=name.split()[0].lstrip("-"))


def check_clear_of_buffer(zones: Zones, points: Mapping[str, np.ndarray],
                          shown: Mapping[str, str] | None = None) -> None:
    """InputError when a start, end or base lies within the buffer kept from the zones (or
    from the fence's edge): the flight could not leave it."""
    import shapely

    b = float(zones.buffer_m)
    if b <= 0:
        return
    polys = _polygons(zones)
    fence = None if zones.fence is None else shapely.Polygon(zones.fence)
    for name, p in points.items():
        pt = shapely.Point(float(p[0]), float(p[1]))
        what = (shown or {}).get(name, name)
        field = name.split()[0].lstrip("-")
        for zname, poly in zip(zones.names, polys):
            d = poly.distance(pt)
            if d < b:
                raise InputError(f"{what} is {d:,.1f} m from no-fly zone '{zname}', inside "
                                 f"the {b:g} m buffer the flight keeps from zones; move it, or "
                                 f"give a smaller --zone-buffer", field=field)
        if fence is not None and fence.exterior.distance(pt) < b:
            d = fence.exterior.distance(pt)
            raise InputError(f"{what} is {d:,.1f} m inside the fence's edge, within the {b:g} "
                             f"m buffer the flight keeps from it; move it, or give a smaller "
                             f"--zone-buffer", field=field)


def leg_conflicts(path: np.ndarray, zones: Zones, clearance_m: float) -> list[str]:
    """Independent check of a flight (shapely on the zones as given): every leg keeps
    ``clearance_m`` (less :data:`CHECK_TOL_M`) from every zone and from the fence's edge
    inside it. One line per conflict; empty when clean."""
    import shapely

    p = np.asarray(path, float)
    if len(p) < 2:
        return []
    keep = np.any(p[1:] != p[:-1], axis=1)
    a, b = p[:-1][keep], p[1:][keep]
    legs = shapely.linestrings(np.stack([a, b], axis=1))
    where = np.flatnonzero(keep)
    d = max(0.0, float(clearance_m) - CHECK_TOL_M)
    out: list[str] = []
    polys = _polygons(zones)
    if polys:
        tree = shapely.STRtree(polys)
        if d > 0:
            li, zi = tree.query(legs, predicate="dwithin", distance=d)
        else:
            li, zi = tree.query(legs, predicate="intersects")
            inner = shapely.intersection(legs[li], np.asarray(polys, dtype=object)[zi])
            hit = shapely.length(inner) > 0
            li, zi = li[hit], zi[hit]
        for i, j in zip(li.tolist(), zi.tolist()):
            gap = float(shapely.distance(legs[i], polys[j]))
            out.append(f"leg {int(where[i])} passes {gap:.2f} m from no-fly zone "
                       f"'{zones.names[j]}' (the plan keeps {clearance_m:g} m)")
    if zones.fence is not None:
        fence = shapely.Polygon(zones.fence)
        inner_f = fence.buffer(-d) if d > 0 else fence
        bad = np.flatnonzero(~shapely.covers(inner_f, legs))
        for i in bad.tolist():
            out.append(f"leg {int(where[i])} leaves the operating fence (or comes within "
                       f"{clearance_m:g} m of its edge)")
    return out
