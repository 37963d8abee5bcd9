"""Read sensor positions in WGS84 degrees: GeoJSON (RFC 7946) points, or a lat/lon CSV.

Both readers return a :class:`GeoSensors`. Every problem in the file is an
:class:`~dronemule.errors.InputError` naming the file, the feature (GeoJSON, 0-based index
in ``features``) or row (CSV, 1-based data row, the header being row 0) and the field;
nothing else escapes.

GeoJSON: a ``FeatureCollection`` of ``Point`` features ``[lon, lat(, elevation)]``. The
optional third value, the sensor's elevation in metres (height above the ellipsoid, as RFC 7946
says), is kept in ``elevation_m``; planning does not use it yet. Properties, all optional:
``id`` (string or integer; else the Feature's own ``id`` member; else the feature index),
``range_m`` (communication range in metres, >= 0), ``data_bits`` (>= 0) and ``elevation_m``
(metres; a Point's third coordinate gives the same, and both may be given only if they agree).
Other properties are kept in ``extra``. A ``crs`` member is accepted only if it names
CRS84/WGS84 (RFC 7946 removed it; anything else would mean the coordinates are not
longitude/latitude).

CSV: a header with ``lat`` and ``lon`` (also ``latitude``, ``longitude``, ``lng``, ``long``),
optional id, range, ``data_bits`` and ``elevation_m`` columns, case-insensitive (the column
names both CSV readers accept are :data:`CSV_COLUMNS`; the id column is ``id``, else
``sensor_id``, else ``name``; the range column ``range_m`` or ``range``); other columns go to
``extra`` as strings. Without an id column the sensors are numbered from 0 in file order.
Empty ``range_m``/``data_bits``/``elevation_m`` cells mean "absent" (NaN). A header with both
``lat,lon`` and ``x,y`` columns is refused (which pair is meant cannot be told).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = ["GeoSensors", "read_geojson", "read_latlon_csv", "read_sensors"]

_CRS84_NAMES = {
    "urn:ogc:def:crs:ogc:1.3:crs84", "urn:ogc:def:crs:ogc::crs84", "crs84", "ogc:crs84",
    "epsg:4326", "urn:ogc:def:crs:epsg::4326", "urn:ogc:def:crs:epsg:6.6:4326",
    "http://www.opengis.net/def/crs/ogc/1.3/crs84",
    "http://www.opengis.net/def/crs/epsg/0/4326",
}


def _frozen(a: Any) -> np.ndarray:
    arr = np.array(a, dtype=np.float64)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class GeoSensors:
    """Sensors in WGS84 degrees, in file order.

    ``range_m``, ``data_bits`` and ``elevation_m`` (metres, the GeoJSON Point's third
    coordinate or the ``elevation_m`` property / column) hold NaN where the file gives none;
    ``extra`` has one read-only mapping of the remaining properties (or CSV columns) per
    sensor.
    """

    ids: tuple[str, ...]
    lat: np.ndarray
    lon: np.ndarray
    range_m: np.ndarray
    data_bits: np.ndarray
    extra: tuple[Mapping[str, Any], ...]
    source: str = ""
    elevation_m: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.ids)
        if self.elevation_m is None:
            object.__setattr__(self, "elevation_m", np.full(n, np.nan))
        for name in ("lat", "lon", "range_m", "data_bits", "elevation_m"):
            arr = _frozen(getattr(self, name))
            if arr.shape != (n,):
                raise InputError(f"{name} has shape {arr.shape}, expected ({n},)", field=name)
            object.__setattr__(self, name, arr)
        extra = tuple(MappingProxyType(dict(e)) for e in self.extra) if self.extra else \
            tuple(MappingProxyType({}) for _ in range(n))
        if len(extra) != n:
            raise InputError(f"got {len(extra)} property sets for {n} sensors", field="extra")
        object.__setattr__(self, "ids", tuple(str(i) for i in self.ids))
        object.__setattr__(self, "extra", extra)

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def n(self) -> int:
        """Number of sensors."""
        return len(self.ids)

    def __repr__(self) -> str:
        return f"GeoSensors(n={self.n}, source={self.source!r})"


def _err(msg: str, file: str, index: int | None = None, field: str | None = None,
         what: str = "feature") -> InputError:
    text = f"{what} {index}: {msg}" if index is not None else msg
    e = InputError(text, file=file, field=field)
    e.row = index
    return e


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _short(v: Any, n: int = 40) -> str:
    """A short JSON rendering of ``v`` for a message (never fails)."""
    try:
        text = json.dumps(v)
    except (ValueError, TypeError, RecursionError):
        text = f"<{type(v).__name__}>"
    return text[:n]


def _as_float(v: int | float) -> float:
    """``float(v)``, with JSON integers too large for a double mapped to infinity (so that
    the finiteness checks, not an OverflowError, report them)."""
    try:
        return float(v)
    except OverflowError:
        return math.inf if v > 0 else -math.inf


def _read_text(path: str | PathLike[str]) -> tuple[str, str]:
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise InputError("no such file", file=name) from None
    except IsADirectoryError:
        raise InputError("is a directory, not a file", file=name) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", file=name) from None
    try:
        return name, data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start})", file=name) from None


def _csv_rows(path: str | PathLike[str], expected: str) -> tuple[str, list[list[str]]]:
    """The file's name and its CSV rows that are not blank (the header first).

    Raises :class:`InputError` on malformed CSV or when no row is left; ``expected`` names the
    header's columns in that message.
    """
    name, text = _read_text(path)
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise InputError(f"malformed CSV: {exc}", file=name) from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise InputError(f"empty file: expected a header with {expected} columns", file=name)
    return name, rows


def _check_crs(crs: Any, name: str) -> None:
    if crs is None:
        return
    props = crs.get("properties") if isinstance(crs, dict) else None
    cname = props.get("name") if isinstance(props, dict) else None
    if not (isinstance(cname, str) and cname.strip().lower() in _CRS84_NAMES):
        raise _err(f"unsupported 'crs' member {_short(crs, 80)}: RFC 7946 GeoJSON is "
                   f"always WGS84 longitude/latitude; reproject the file to EPSG:4326", name,
                   field="crs")


def _number(v: Any, name: str, i: int, field: str, *, minimum: float | None = None) -> float:
    if v is None:
        return float("nan")
    if not _is_number(v):
        raise _err(f"must be a number, got {_short(v)}", name, i, field)
    x = _as_float(v)
    if not math.isfinite(x):
        raise _err(f"must be finite, got {_short(v)}", name, i, field)
    if minimum is not None and x < minimum:
        raise _err(f"must be >= {minimum:g}, got {x:g}", name, i, field)
    return x


def _check_lat_lon(lat: float, lon: float, name: str, i: int, what: str) -> None:
    if not -90.0 <= lat <= 90.0:
        hint = " (coordinates swapped? GeoJSON is [lon, lat])" if what == "feature" and \
            -90 <= lon <= 90 else ""
        raise _err(f"latitude {lat:g} outside [-90, 90]{hint}", name, i, "lat", what)
    if not -180.0 <= lon <= 180.0:
        raise _err(f"longitude {lon:g} outside [-180, 180]", name, i, "lon", what)


def _sensor_id(v: Any, name: str, i: int, what: str) -> str:
    if isinstance(v, str):
        if not v.strip():
            raise _err("empty id", name, i, "id", what)
        return v.strip()
    if isinstance(v, int) and not isinstance(v, bool):
        if abs(v) >= 10 ** 100:
            raise _err(f"id is an integer of more than 100 digits, got {_short(v)}", name, i,
                       "id", what)
        return str(v)
    raise _err(f"id must be a string or an integer, got {_short(v)}", name, i,
               "id", what)


def _check_unique(ids: list[str], name: str, what: str, offset: int = 0) -> None:
    seen: dict[str, int] = {}
    for i, s in enumerate(ids):
        if s in seen:
            raise _err(f"duplicate id '{s}' (also {what} {seen[s] + offset})", name, i + offset,
                       "id", what)
        seen[s] = i


def parse_json(name: str, text: str) -> Any:
    """The JSON document ``text`` of the file ``name`` (InputError naming where it is not
    JSON). NaN / Infinity tokens (not JSON, but Python writes them) are parsed, then refused by
    the readers' per-field checks, which can name the feature and the field."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}",
                         file=name) from None
    except (ValueError, RecursionError) as exc:
        raise InputError(f"invalid JSON: {exc}", file=name) from None


def read_geojson(path: str | PathLike[str]) -> GeoSensors:
    """Read a GeoJSON FeatureCollection of Point features (see the module docstring)."""
    name, text = _read_text(path)
    doc = parse_json(name, text)
    if not isinstance(doc, dict):
        raise InputError(f"expected a GeoJSON FeatureCollection object, got a JSON "
                         f"{type(doc).__name__}", file=name, field="type")
    if doc.get("type") != "FeatureCollection":
        raise InputError(f"expected a GeoJSON FeatureCollection, got type "
                         f"{_short(doc.get('type'))}", file=name, field="type")
    _check_crs(doc.get("crs"), name)
    feats = doc.get("features")
    if not isinstance(feats, list):
        raise InputError("'features' must be a list", file=name, field="features")
    if not feats:
        raise InputError("the FeatureCollection has no features (no sensors)", file=name,
                         field="features")
    ids: list[str] = []
    lat, lon, rng, bits, elev = [], [], [], [], []
    extra: list[dict[str, Any]] = []
    for i, f in enumerate(feats):
        if not isinstance(f, dict) or f.get("type") != "Feature":
            raise _err("not a GeoJSON Feature object", name, i, "type")
        if "geometry" not in f:
            raise _err("missing 'geometry'", name, i, "geometry")
        g = f["geometry"]
        if not isinstance(g, dict):
            raise _err("geometry is null or not an object; a Point is needed", name, i,
                       "geometry")
        if g.get("type") != "Point":
            raise _err(f"geometry type {_short(g.get('type'), 30)} is not Point", name, i,
                       "geometry")
        c = g.get("coordinates")
        if not isinstance(c, list) or not 2 <= len(c) <= 3:
            raise _err("Point coordinates must be [lon, lat] or [lon, lat, alt]", name, i,
                       "coordinates")
        for k, v in enumerate(c):
            if not _is_number(v) or not math.isfinite(_as_float(v)):
                what = ("lon", "lat", "elevation")[k]
                raise _err(f"coordinate {k} ({what}) must be a finite number, got "
                           f"{_short(v, 30)}", name, i, "coordinates")
        x, y = _as_float(c[0]), _as_float(c[1])
        _check_lat_lon(y, x, name, i, "feature")
        props = f.get("properties")
        if props is None:
            props = {}
        if not isinstance(props, dict):
            raise _err("properties must be an object or null", name, i, "properties")
        if props.get("id") is not None:
            sid = _sensor_id(props["id"], name, i, "feature")
        elif f.get("id") is not None:
            sid = _sensor_id(f["id"], name, i, "feature")
        else:
            sid = str(i)
        ids.append(sid)
        lat.append(y)
        lon.append(x)
        rng.append(_number(props.get("range_m"), name, i, "range_m", minimum=0.0))
        bits.append(_number(props.get("data_bits"), name, i, "data_bits", minimum=0.0))
        z = _as_float(c[2]) if len(c) == 3 else math.nan
        pz = _number(props.get("elevation_m"), name, i, "elevation_m")
        if not math.isnan(z) and not math.isnan(pz) and z != pz:
            raise _err(f"two different elevations: coordinate z {z:g} and property "
                       f"elevation_m {pz:g}", name, i, "elevation_m")
        elev.append(pz if math.isnan(z) else z)
        extra.append({k: v for k, v in props.items()
                      if k not in ("id", "range_m", "data_bits", "elevation_m")})
    _check_unique(ids, name, "feature")
    return GeoSensors(tuple(ids), np.asarray(lat, float), np.asarray(lon, float),
                      np.asarray(rng, float), np.asarray(bits, float), tuple(extra), source=name,
                      elevation_m=np.asarray(elev, float))


#: the column names (case-insensitive, surrounding blanks ignored) both CSV readers know, and
#: the field each gives; any other column is kept in ``extra``
CSV_COLUMNS: Mapping[str, str] = MappingProxyType({
    "id": "id", "sensor_id": "id", "name": "id",
    "x": "x", "y": "y",
    "lat": "lat", "latitude": "lat",
    "lon": "lon", "lng": "lon", "long": "lon", "longitude": "lon",
    "range_m": "range_m", "range": "range_m",
    "data_bits": "data_bits", "elevation_m": "elevation_m",
})

#: the columns that may give the sensor ids, by precedence: the first one present is used and
#: the others are kept in ``extra``
ID_COLUMNS = ("id", "sensor_id", "name")

_BOTH_PAIRS = "has both lat,lon and x,y columns: keep one pair"


def _csv_fields(header: list[str]) -> set[str]:
    """The fields of :data:`CSV_COLUMNS` that a header's columns give."""
    return {CSV_COLUMNS[h.strip().lower()] for h in header if h.strip().lower() in CSV_COLUMNS}


def _csv_header(raw: list[str], name: str, used: tuple[str, ...]) -> dict[str, int]:
    """Field -> column index, for the fields in ``used`` (a reader's own fields).

    The id column is the first of :data:`ID_COLUMNS` present. Two columns for one field
    (``range`` and ``range_m``, ``lat`` and ``latitude``, ...), a header with both ``lat,lon``
    and ``x,y`` columns, and a header without any id column when ``used`` has ``id`` first
    (required) are :class:`InputError` s.
    """
    header = [h.strip().lower() for h in raw]
    fields = _csv_fields(raw)
    if {"x", "y"} <= fields and {"lat", "lon"} <= fields:
        raise InputError(_BOTH_PAIRS, file=name)
    cols: dict[str, int] = {}
    id_cols: dict[str, int] = {}
    for j, h in enumerate(header):
        key = CSV_COLUMNS.get(h)
        if key is None or key not in used:
            continue
        if key == "id":
            if h in id_cols:
                raise _err(f"two '{h}' columns", name, 0, "id", "row")
            id_cols[h] = j
            continue
        if key in cols:
            raise _err(f"two columns for '{key}' ('{raw[cols[key]].strip()}' and "
                       f"'{raw[j].strip()}'): keep one", name, 0, key, "row")
        cols[key] = j
    for h in ID_COLUMNS:
        if h in id_cols:
            cols["id"] = id_cols[h]
            break
    return cols


def _missing_id(raw: list[str], name: str) -> InputError:
    return _err(f"no id column in the header {raw}: expected 'id', 'sensor_id' or 'name'",
                name, 0, "id", "row")


def _csv_number(cell: str, name: str, row: int, field: str, *, required: bool,
                minimum: float | None = None) -> float:
    s = cell.strip()
    if not s:
        if required:
            raise _err("missing value", name, row, field, "row")
        return float("nan")
    try:
        x = float(s)
    except ValueError:
        raise _err(f"not a number: {s[:40]!r}", name, row, field, "row") from None
    if not math.isfinite(x):
        raise _err(f"must be finite, got {s[:40]!r}", name, row, field, "row")
    if minimum is not None and x < minimum:
        raise _err(f"must be >= {minimum:g}, got {x:g}", name, row, field, "row")
    return x


def read_latlon_csv(path: str | PathLike[str]) -> GeoSensors:
    """Read a CSV with ``lat``, ``lon`` and optional id, range, ``data_bits``, ``elevation_m``.

    The id column is ``id``, else ``sensor_id``, else ``name`` (the others present are kept in
    ``extra``); without any, the sensors are numbered from 0. The range column is ``range_m``
    or ``range`` (metres; both at once is an error). See the module docstring.
    """
    name, rows = _csv_rows(path, "lat and lon")
    header = [h.strip().lower() for h in rows[0]]
    cols = _csv_header(rows[0], name,
                       ("id", "lat", "lon", "range_m", "data_bits", "elevation_m"))
    for need in ("lat", "lon"):
        if need not in cols:
            raise _err(f"no '{need}' column in the header {rows[0]}", name, 0, need, "row")
    others = [(j, h.strip()) for j, h in enumerate(rows[0]) if j not in cols.values()]
    data = rows[1:]
    if not data:
        raise InputError("no data rows (no sensors)", file=name)
    ids: list[str] = []
    lat, lon, rng, bits, elev = [], [], [], [], []
    extra: list[dict[str, Any]] = []
    for r, cells in enumerate(data, start=1):
        if len(cells) != len(header):
            raise _err(f"has {len(cells)} fields, the header has {len(header)}", name, r,
                       None, "row")
        y = _csv_number(cells[cols["lat"]], name, r, "lat", required=True)
        x = _csv_number(cells[cols["lon"]], name, r, "lon", required=True)
        _check_lat_lon(y, x, name, r, "row")
        if "id" in cols:
            sid = cells[cols["id"]].strip()
            if not sid:
                raise _err("empty id", name, r, "id", "row")
        else:
            sid = str(r - 1)
        ids.append(sid)
        lat.append(y)
        lon.append(x)
        rng.append(_csv_number(cells[cols["range_m"]], name, r, "range_m", required=False,
                               minimum=0.0) if "range_m" in cols else float("nan"))
        bits.append(_csv_number(cells[cols["data_bits"]], name, r, "data_bits", required=False,
                                minimum=0.0) if "data_bits" in cols else float("nan"))
        elev.append(_csv_number(cells[cols["elevation_m"]], name, r, "elevation_m",
                                required=False) if "elevation_m" in cols else float("nan"))
        extra.append({h: cells[j] for j, h in others})
    _check_unique(ids, name, "row", offset=1)
    return GeoSensors(tuple(ids), np.asarray(lat, float), np.asarray(lon, float),
                      np.asarray(rng, float), np.asarray(bits, float), tuple(extra), source=name,
                      elevation_m=np.asarray(elev, float))


def read_sensors(path: str | PathLike[str]) -> GeoSensors:
    """Dispatch on the suffix: ``.csv`` -> :func:`read_latlon_csv`, else :func:`read_geojson`."""
    if Path(path).suffix.lower() in (".csv", ".txt"):
        return read_latlon_csv(path)
    return read_geojson(path)
