"""Read polygon areas (no-fly zones, the operating fence) from GeoJSON, KML or KMZ.

GeoJSON: a FeatureCollection, a Feature or a bare geometry; each ``Polygon`` is an
:class:`Area`, each part of a ``MultiPolygon`` (or of a ``GeometryCollection``) one too, named
``<name> #k`` (k from 1) when the feature has more than one. The name comes from the
properties ``name``, ``Name`` or ``id``, else the Feature's ``id``, else ``<what> <index>``.
KML/KMZ: every Placemark's ``Polygon`` (``outerBoundaryIs``/``LinearRing``, also inside a
``MultiGeometry``), named by its ``<name>``. Features or placemarks without a polygon (Points,
LineStrings, ...) are skipped; a file without any polygon is an error.

A ring is kept as given, ``(lon, lat)`` (z dropped), orientation unchanged, without its
closing vertex. Interior rings (holes) are dropped, which fills them: the area can only grow,
the safe side for a no-fly zone, and :attr:`Area.filled_holes` says so (a fence with holes is
refused: filling them would let the drone fly where it may not). Errors name the file, the
feature (GeoJSON, its index in ``features``) or placemark (KML, its index among all
Placemarks) as ``row``, and the field ``geometry``: fewer than 3 distinct vertices, a number
that is not finite, a latitude/longitude out of range (``geographic=True``; with
``geographic=False`` the values are plane metres and any finite value is accepted), or a
self-intersecting ring (where, as shapely's ``explain_validity`` says). Duplicate names get
`` (2)``, `` (3)``, ... appended.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from os import PathLike
from typing import Any
from xml.etree.ElementTree import Element

import numpy as np
import shapely
from shapely.validation import explain_validity

from ..errors import InputError
from .geojson_reader import _as_float, _err, _is_number, _read_text, _short, parse_json
from .kml_reader import child_text, parse_coordinates, placemarks, read_kml_tree

__all__ = ["Area", "read_areas", "read_fence"]

_NOT_POLYGONS = frozenset({"Point", "MultiPoint", "LineString", "MultiLineString"})


@dataclass(frozen=True, eq=False)
class Area:
    """A named polygon: its outer ring as an open ``(k, 2)`` read-only float64 array.

    ``filled_holes`` is True when the source polygon had interior rings, which were dropped.
    Two areas are equal when name, flag and ring (bit for bit) are.
    """

    name: str
    ring: np.ndarray
    filled_holes: bool = False

    def __post_init__(self) -> None:
        ring = np.array(self.ring, dtype=np.float64)
        if ring.ndim != 2 or ring.shape[1] != 2 or ring.shape[0] < 3:
            raise InputError(f"an area ring must be (k >= 3, 2), got shape {ring.shape}",
                             field="geometry")
        ring.setflags(write=False)
        object.__setattr__(self, "ring", ring)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Area):
            return NotImplemented
        return (self.name == other.name and self.filled_holes == other.filled_holes
                and np.array_equal(self.ring, other.ring))

    def __hash__(self) -> int:
        return hash((self.name, self.filled_holes, self.ring.shape, self.ring.tobytes()))


class _Ctx:
    """Where a ring comes from, for the error messages."""

    def __init__(self, file: str, index: int, what: str, part: str = "") -> None:
        self.file, self.index, self.what, self.part = file, index, what, part

    def err(self, msg: str) -> InputError:
        return _err(f"{self.part}{msg}", self.file, self.index, "geometry", self.what)


def _area(name: str, shell: list[tuple[float, float]], holes: int, ctx: _Ctx,
          geographic: bool) -> Area:
    """Check an outer ring (lon, lat pairs, closed or not) and make it an :class:`Area`."""
    for x, y in shell:
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ctx.err(f"coordinates must be finite numbers, got ({x:g}, {y:g})")
        if geographic and not -90.0 <= y <= 90.0:
            raise ctx.err(f"latitude {y:g} outside [-90, 90] (coordinates are lon, lat)")
        if geographic and not -180.0 <= x <= 180.0:
            raise ctx.err(f"longitude {x:g} outside [-180, 180]")
    if len(shell) > 1 and shell[0] == shell[-1]:
        shell = shell[:-1]
    if len(set(shell)) < 3:
        raise ctx.err(f"a polygon needs at least 3 distinct vertices, got {len(set(shell))}")
    poly = shapely.Polygon(shell)
    if not poly.is_valid:
        raise ctx.err(f"invalid polygon ring: {explain_validity(poly)} (it must not cross "
                      f"or touch itself)")
    return Area(name, np.asarray(shell, dtype=np.float64), filled_holes=holes > 0)


# --- GeoJSON ---------------------------------------------------------------------------------

def _ring(v: Any, ctx: _Ctx) -> list[tuple[float, float]]:
    """A GeoJSON linear ring as (lon, lat) pairs (z and further values dropped)."""
    if not isinstance(v, list):
        raise ctx.err(f"a ring must be a list of positions, got {_short(v, 30)}")
    out = []
    for pos in v:
        if not isinstance(pos, list) or len(pos) < 2 or not all(_is_number(c) for c in pos):
            raise ctx.err(f"a position must be [lon, lat(, z)] numbers, got {_short(pos, 30)}")
        out.append((_as_float(pos[0]), _as_float(pos[1])))
    return out


def _polygons(g: Any, ctx: _Ctx, depth: int = 0) -> Iterator[tuple[Any, str]]:
    """The Polygon coordinate arrays of a GeoJSON geometry (with a part label for errors)."""
    if g is None:
        return
    if not isinstance(g, dict):
        raise ctx.err("geometry must be an object or null")
    t = g.get("type")
    if t in _NOT_POLYGONS:
        return
    if t == "Polygon":
        yield g.get("coordinates"), ""
    elif t == "MultiPolygon":
        parts = g.get("coordinates")
        if not isinstance(parts, list):
            raise ctx.err("MultiPolygon coordinates must be a list of polygons")
        for k, p in enumerate(parts, start=1):
            yield p, f"polygon #{k}: "
    elif t == "GeometryCollection" and depth < 8:
        gs = g.get("geometries")
        if not isinstance(gs, list):
            raise ctx.err("GeometryCollection 'geometries' must be a list")
        for sub in gs:
            yield from _polygons(sub, ctx, depth + 1)
    else:
        raise ctx.err(f"unknown geometry type {_short(t, 30)}")


def _feature_name(f: dict[str, Any], default: str) -> str:
    props = f.get("properties")
    cands = [props.get(k) for k in ("name", "Name", "id")] if isinstance(props, dict) else []
    for v in [*cands, f.get("id")]:
        if isinstance(v, str) and v.strip():
            return v.strip()
        if isinstance(v, int) and not isinstance(v, bool):
            return str(v)
    return default


def _geojson_areas(name: str, text: str, what: str, geographic: bool) -> list[Area]:
    doc = parse_json(name, text)
    if not isinstance(doc, dict):
        raise InputError(f"expected a GeoJSON object, got a JSON {type(doc).__name__}",
                         file=name, field="type")
    if doc.get("type") == "FeatureCollection":
        feats = doc.get("features")
        if not isinstance(feats, list):
            raise InputError("'features' must be a list", file=name, field="features")
    elif doc.get("type") == "Feature":
        feats = [doc]
    else:
        feats = [{"type": "Feature", "geometry": doc, "properties": None}]
    areas: list[Area] = []
    for i, f in enumerate(feats):
        if not isinstance(f, dict) or f.get("type") != "Feature":
            raise _err("not a GeoJSON Feature object", name, i, "type")
        ctx = _Ctx(name, i, "feature")
        base = _feature_name(f, f"{what} {i}")
        polys = list(_polygons(f.get("geometry"), ctx))
        for k, (coords, part) in enumerate(polys, start=1):
            ctx.part = part
            if not isinstance(coords, list) or not coords:
                raise ctx.err("Polygon coordinates must be a non-empty list of rings")
            shell = _ring(coords[0], ctx)
            for hole in coords[1:]:
                _ring(hole, ctx)
            label = f"{base} #{k}" if len(polys) > 1 else base
            areas.append(_area(label, shell, len(coords) - 1, ctx, geographic))
    return areas


# --- KML -------------------------------------------------------------------------------------

def _kml_areas(path: str | PathLike[str], what: str, geographic: bool) -> tuple[str, list[Area]]:
    name, root = read_kml_tree(path)
    areas: list[Area] = []
    for i, pm in placemarks(root):
        polys: list[Element] = list(pm.iter("Polygon"))
        base = child_text(pm, "name") or f"{what} {i}"
        for k, poly in enumerate(polys, start=1):
            ctx = _Ctx(name, i, "placemark", f"polygon #{k}: " if len(polys) > 1 else "")
            outer = poly.find("outerBoundaryIs/LinearRing/coordinates")
            if outer is None:
                raise ctx.err("a Polygon needs outerBoundaryIs/LinearRing/coordinates")
            shell = [(c[0], c[1]) for c in parse_coordinates(
                "".join(outer.itertext()), name, i, "geometry", "placemark")]
            holes = poly.findall("innerBoundaryIs")
            for h in holes:
                for c in h.iter("coordinates"):
                    parse_coordinates("".join(c.itertext()), name, i, "geometry", "placemark")
            label = f"{base} #{k}" if len(polys) > 1 else base
            areas.append(_area(label, shell, len(holes), ctx, geographic))
    return name, areas


# --- both ------------------------------------------------------------------------------------

def _is_kml(path: str | PathLike[str]) -> bool:
    """True for a KMZ (zip) or an XML file, by content (the suffix may lie)."""
    try:
        with open(path, "rb") as f:
            head = f.read(64)
    except OSError:
        return False  # the reader below reports it
    if head.startswith(b"PK\x03\x04"):
        return True
    for bom in (b"\xef\xbb\xbf", b"\xff\xfe", b"\xfe\xff"):
        if head.startswith(bom):
            head = head[len(bom):]
    return head.replace(b"\x00", b"").lstrip().startswith(b"<")


def _unique(areas: list[Area]) -> tuple[Area, ...]:
    """The areas with repeated names made unique by `` (2)``, `` (3)``, ... suffixes."""
    taken = {a.name for a in areas}
    seen: set[str] = set()
    out = []
    for a in areas:
        if a.name in seen:
            k = 2
            while f"{a.name} ({k})" in taken:
                k += 1
            a = Area(f"{a.name} ({k})", a.ring, a.filled_holes)
            taken.add(a.name)
        seen.add(a.name)
        out.append(a)
    return tuple(out)


def _read(path: str | PathLike[str], what: str, geographic: bool) -> tuple[str, list[Area]]:
    if _is_kml(path):
        return _kml_areas(path, what, geographic)
    name, text = _read_text(path)
    return name, _geojson_areas(name, text, what, geographic)


def read_areas(path: str | PathLike[str], *, what: str = "no-fly zone",
               geographic: bool = True) -> tuple[Area, ...]:
    """Every polygon of a GeoJSON, KML or KMZ file as an :class:`Area` (see the module
    docstring); ``what`` names the areas in messages and default names."""
    name, areas = _read(path, what, geographic)
    if not areas:
        raise InputError(f"no polygon in the file: expected {what} Polygons", file=name,
                         field="geometry")
    return _unique(areas)


def read_fence(path: str | PathLike[str], *, geographic: bool = True) -> Area:
    """The one polygon of a file: the operating fence. Any other count, or a fence with
    holes, is an :class:`InputError`."""
    name, areas = _read(path, "fence", geographic)
    if len(areas) != 1:
        raise InputError(f"expected exactly one fence polygon, found {len(areas)}", file=name,
                         field="geometry")
    if areas[0].filled_holes:
        raise InputError("the fence polygon has holes: give its outer ring as the fence and "
                         "the holes as no-fly zones", file=name, field="geometry")
    return areas[0]
