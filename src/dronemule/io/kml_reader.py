"""Read sensor positions from KML 2.2 (``.kml``) or a KMZ archive (``.kmz``, zipped KML).

Every ``Placemark`` with a ``Point`` (in any ``Folder``/``Document``, also a ``MultiGeometry``
holding one Point) is a sensor; placemarks with other geometries (Polygon, LineString, ...) are
skipped, so one file can hold both sensors and areas. The result is the same
:class:`~dronemule.io.geojson_reader.GeoSensors` that :func:`read_geojson` gives, so the rest of
the program cannot tell the formats apart.

- ``name``: the sensor id (required, unique, stripped).
- ``coordinates``: ``lon,lat[,alt]``; the altitude is the sensor's elevation (as a GeoJSON
  Point's z). The one exception: ``0`` on a clamped-to-ground Point (what Google Earth writes
  for every placemark) yields to an ``elevation_m`` field.
- ``range_m``, ``data_bits``, ``elevation_m``: from ``ExtendedData`` (``Data``/``value`` or
  ``SchemaData``/``SimpleData``), else from ``key: value`` / ``key=value`` lines in the
  ``description`` (plain, ``<br>``-separated, or a two-column HTML table). Other ExtendedData
  fields go to ``extra`` as strings.

Errors are :class:`~dronemule.errors.InputError` s naming the file, the placemark (its 0-based
index among all Placemarks in document order, as ``row``) and the field. The XML is parsed
with expat and a document type declaration is refused (no entity can be defined, so no
"billion laughs"); a KMZ member is read up to :data:`MAX_KML_BYTES` only (no zip bomb).
"""

from __future__ import annotations

import math
import re
import zipfile
import zlib
from collections.abc import Iterator
from html.parser import HTMLParser
from os import PathLike
from typing import Any
from xml.etree.ElementTree import Element, TreeBuilder
from xml.parsers import expat

import numpy as np

from ..errors import InputError
from .geojson_reader import GeoSensors, _check_lat_lon, _err

__all__ = ["MAX_KML_BYTES", "read_kml_sensors"]

#: the largest KML document (uncompressed, in bytes) read from a file or a KMZ archive
MAX_KML_BYTES = 200 * 1024 * 1024

#: namespaces whose elements are KML ones (besides the root element's own)
_KML_NAMESPACES = frozenset({
    "http://www.opengis.net/kml/2.2", "http://earth.google.com/kml/2.0",
    "http://earth.google.com/kml/2.1", "http://earth.google.com/kml/2.2",
})
_GX_NAMESPACE = "http://www.google.com/kml/ext/2.2"

#: the fields read from ExtendedData or the description, and their lower bound
_FIELDS: dict[str, float | None] = {"range_m": 0.0, "data_bits": 0.0, "elevation_m": None}

_WHAT = "placemark"


class _Refused(Exception):
    """Raised from an expat handler to stop at a DOCTYPE or entity declaration."""


def _tree(data: bytes, name: str) -> Element:
    """Parse ``data`` into an Element tree whose KML tags carry no namespace.

    Elements of the KML namespaces (and of the root element's, unless it is Google's ``gx``)
    get their bare local name; others (``gx:``, ``atom:``, ...) keep ``{uri}local`` and so
    never match a KML name. Attribute names lose their namespace.
    """
    builder = TreeBuilder()
    parser = expat.ParserCreate(namespace_separator=" ")
    kml_ns = set(_KML_NAMESPACES)
    started = False

    def tag(raw: str) -> str:
        uri, _, local = raw.rpartition(" ")
        return local if not uri or uri in kml_ns else f"{{{uri}}}{local}"

    def start(raw: str, attrs: dict[str, str]) -> None:
        nonlocal started
        if not started:
            started = True
            uri = raw.rpartition(" ")[0]
            if uri and uri != _GX_NAMESPACE:
                kml_ns.add(uri)
        builder.start(tag(raw), {k.rpartition(" ")[2]: v for k, v in attrs.items()})

    def refuse(*_: Any) -> None:
        raise _Refused

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda raw: builder.end(tag(raw))
    parser.CharacterDataHandler = builder.data
    parser.StartDoctypeDeclHandler = refuse
    parser.EntityDeclHandler = refuse
    try:
        parser.Parse(data, True)
    except _Refused:
        raise InputError("refusing an XML document type declaration (<!DOCTYPE>): KML needs "
                         "none, and its entities could expand without bound", file=name) from None
    except expat.ExpatError as exc:
        raise InputError(f"invalid XML at line {exc.lineno} column {exc.offset + 1}: "
                         f"{expat.ErrorString(exc.code)}", file=name) from None
    except (LookupError, UnicodeError) as exc:  # the declared encoding, unknown or wrong
        raise InputError(f"cannot decode the XML: {exc}", file=name) from None
    root = builder.close()
    return root


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, name: str) -> bytes:
    """The member's bytes, refusing more than :data:`MAX_KML_BYTES` (whatever its header says)."""
    if info.file_size > MAX_KML_BYTES:
        raise InputError(f"the KMZ member {info.filename!r} is {info.file_size} bytes "
                         f"uncompressed, more than the {MAX_KML_BYTES} allowed", file=name)
    with zf.open(info) as f:
        data = f.read(MAX_KML_BYTES + 1)
    if len(data) > MAX_KML_BYTES:
        raise InputError(f"the KMZ member {info.filename!r} is more than {MAX_KML_BYTES} "
                         f"bytes uncompressed", file=name)
    return data


def _unzip(path: str | PathLike[str], name: str) -> bytes:
    """The KML in a KMZ: the root ``doc.kml``, else the first ``.kml`` member."""
    try:
        with zipfile.ZipFile(path) as zf:
            members = [i for i in zf.infolist() if not i.is_dir()]
            kml = [i for i in members if i.filename.lower().endswith(".kml")]
            doc = [i for i in kml if i.filename.lower() == "doc.kml"]
            if not kml:
                raise InputError("no .kml file in the KMZ archive", file=name)
            return _read_member(zf, (doc or kml)[0], name)
    except (zipfile.BadZipFile, zlib.error, EOFError) as exc:
        raise InputError(f"not a valid KMZ (zip) archive: {exc}", file=name) from None
    except (RuntimeError, NotImplementedError) as exc:  # encrypted, unknown compression
        raise InputError(f"cannot read the KMZ archive: {exc}", file=name) from None


def read_kml_tree(path: str | PathLike[str]) -> tuple[str, Element]:
    """The file's name and the root of its KML tree (a KMZ is unzipped first).

    Shared with the area reader; every failure is an :class:`InputError` naming the file.
    """
    name = str(path)
    try:
        with open(path, "rb") as f:
            head = f.read(4)
            is_zip = head == b"PK\x03\x04"
            data = b"" if is_zip else head + f.read(MAX_KML_BYTES + 1 - len(head))
    except FileNotFoundError:
        raise InputError("no such file", file=name) from None
    except IsADirectoryError:
        raise InputError("is a directory, not a file", file=name) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", file=name) from None
    if is_zip:
        data = _unzip(path, name)
    elif len(data) > MAX_KML_BYTES:
        raise InputError(f"more than {MAX_KML_BYTES} bytes: too big for a KML file", file=name)
    return name, _tree(data, name)


def placemarks(root: Element) -> Iterator[tuple[int, Element]]:
    """Every Placemark in document order, with its 0-based index (the ``row`` of errors)."""
    yield from enumerate(root.iter("Placemark"))


def child_text(el: Element, tag: str) -> str | None:
    """The text of ``el``'s first ``tag`` child (stripped), or None if it has none."""
    c = el.find(tag)
    return None if c is None else "".join(c.itertext()).strip()


def parse_coordinates(text: str, name: str, i: int, field: str,
                      what: str = _WHAT) -> list[tuple[float, ...]]:
    """The tuples of a KML ``coordinates`` text: ``lon,lat[,alt]`` separated by blanks.

    Blanks around the commas are tolerated. A value that is not a finite number, or a tuple of
    fewer than 2 or more than 3 values, is an :class:`InputError` naming ``field``.
    """
    out: list[tuple[float, ...]] = []
    for tup in re.sub(r"\s*,\s*", ",", text.strip()).split():
        parts = tup.split(",")
        if not 2 <= len(parts) <= 3:
            raise _err(f"coordinate tuple {tup[:40]!r} is not lon,lat[,alt]", name, i, field,
                       what)
        vals = []
        for k, p in enumerate(parts):
            try:
                x = float(p)
            except ValueError:
                x = math.nan
            if not math.isfinite(x):
                axis = ("lon", "lat", "altitude")[k]
                raise _err(f"coordinate {k} ({axis}) must be a finite number, got {p[:30]!r}",
                           name, i, field, what)
            vals.append(x)
        out.append(tuple(vals))
    return out


class _TextLines(HTMLParser):
    """Plain text of simple HTML as lines; table cells of one row joined by a tab."""

    _BREAKS = frozenset({"br", "p", "div", "tr", "li", "table", "ul", "ol", "h1", "h2", "h3",
                         "h4", "h5", "h6"})

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.parts: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag in self._BREAKS:
            self.parts.append("\n")
        elif tag in ("td", "th"):
            self.parts.append("\t")

    def handle_endtag(self, tag: str) -> None:
        self.handle_starttag(tag, [])

    def handle_data(self, data: str) -> None:
        self.parts.append(data.replace("\t", " "))


_KEY_VALUE = re.compile(r"^\s*([A-Za-z_][\w]*)\s*[:=]\s*(.*?)\s*$")


def _description_fields(text: str) -> dict[str, str]:
    """The :data:`_FIELDS` given in a description, as text (the first of each wins)."""
    p = _TextLines()
    p.feed(text)
    p.close()
    found: dict[str, str] = {}
    for line in "".join(p.parts).splitlines():
        cells = [c.strip() for c in line.split("\t") if c.strip()]
        if len(cells) == 2 and cells[0].rstrip(":=").strip().lower() in _FIELDS:
            key, value = cells[0].rstrip(":=").strip().lower(), cells[1]
        else:
            m = _KEY_VALUE.match(" ".join(cells))
            if m is None or m.group(1).lower() not in _FIELDS:
                continue
            key, value = m.group(1).lower(), m.group(2)
        found.setdefault(key, value)
    return found


def extended_data(pm: Element, name: str, i: int, what: str = _WHAT) -> dict[str, str]:
    """The placemark's ``ExtendedData`` fields (``Data`` and ``SimpleData``) as stripped text.

    A field given twice with different values is an :class:`InputError`.
    """
    out: dict[str, str] = {}
    ed = pm.find("ExtendedData")
    if ed is None:
        return out
    items: list[tuple[str | None, str]] = []
    for d in ed.iter("Data"):
        v = d.find("value")
        items.append((d.get("name"), "" if v is None else "".join(v.itertext()).strip()))
    for d in ed.iter("SimpleData"):
        items.append((d.get("name"), "".join(d.itertext()).strip()))
    for key, value in items:
        if key is None or not key.strip():
            continue
        key = key.strip()
        if key in out and out[key] != value:
            raise _err(f"ExtendedData gives {key!r} twice: {out[key][:30]!r} and "
                       f"{value[:30]!r}", name, i, key, what)
        out[key] = value
    return out


def _number(text: str | None, name: str, i: int, field: str) -> float:
    """A field's text as a float (NaN if absent or empty), checked as the GeoJSON reader does."""
    if text is None or not text.strip():
        return math.nan
    s = text.strip()
    try:
        x = float(s)
    except ValueError:
        raise _err(f"must be a number, got {s[:40]!r}", name, i, field, _WHAT) from None
    if not math.isfinite(x):
        raise _err(f"must be finite, got {s[:40]!r}", name, i, field, _WHAT)
    lo = _FIELDS[field]
    if lo is not None and x < lo:
        raise _err(f"must be >= {lo:g}, got {x:g}", name, i, field, _WHAT)
    return x


def _point(pm: Element, name: str, i: int) -> tuple[tuple[float, ...], bool] | None:
    """The placemark's one Point (its values, and whether it is clamped to the ground), or
    None when it has no Point; several Points are an error."""
    points = list(pm.iter("Point"))
    if not points:
        return None
    if len(points) > 1:
        raise _err(f"has {len(points)} Points; a sensor needs exactly one", name, i,
                   "geometry", _WHAT)
    pt = points[0]
    text = child_text(pt, "coordinates")
    coords = parse_coordinates(text or "", name, i, "coordinates")
    if len(coords) != 1:
        raise _err(f"a Point needs one lon,lat[,alt] tuple, got {len(coords)}", name, i,
                   "coordinates", _WHAT)
    mode = child_text(pt, "altitudeMode") or child_text(pt, f"{{{_GX_NAMESPACE}}}altitudeMode")
    return coords[0], mode in (None, "", "clampToGround", "clampToSeaFloor")


def read_kml_sensors(path: str | PathLike[str]) -> GeoSensors:
    """Read the Point placemarks of a KML or KMZ file as sensors (see the module docstring)."""
    name, root = read_kml_tree(path)
    rows: list[int] = []
    ids: list[str] = []
    lat, lon, rng, bits, elev = [], [], [], [], []
    extra: list[dict[str, Any]] = []
    for i, pm in placemarks(root):
        got = _point(pm, name, i)
        if got is None:
            continue
        c, clamped = got
        sid = child_text(pm, "name")
        if not sid:
            raise _err("a sensor Placemark needs a <name> (its id)", name, i, "name", _WHAT)
        x, y = c[0], c[1]
        _check_lat_lon(y, x, name, i, _WHAT)
        data = extended_data(pm, name, i)
        desc = child_text(pm, "description")
        from_desc = _description_fields(desc) if desc else {}
        fields = {f: data[f] if f in data else from_desc.get(f) for f in _FIELDS}
        rng.append(_number(fields["range_m"], name, i, "range_m"))
        bits.append(_number(fields["data_bits"], name, i, "data_bits"))
        z = c[2] if len(c) == 3 else math.nan
        pz = _number(fields["elevation_m"], name, i, "elevation_m")
        if not math.isnan(pz) and z == 0.0 and clamped:
            z = math.nan  # Google Earth's ",0" on a clamped Point says nothing
        if not math.isnan(z) and not math.isnan(pz) and z != pz:
            raise _err(f"two different elevations: coordinate altitude {z:g} and field "
                       f"elevation_m {pz:g}", name, i, "elevation_m", _WHAT)
        elev.append(pz if math.isnan(z) else z)
        rows.append(i)
        ids.append(sid)
        lat.append(y)
        lon.append(x)
        extra.append({k: v for k, v in data.items() if k not in _FIELDS})
    if not ids:
        raise InputError("no sensor Points in the file (no Placemark has a Point)", file=name)
    seen: dict[str, int] = {}
    for r, s in zip(rows, ids):
        if s in seen:
            raise _err(f"duplicate id '{s}' (also {_WHAT} {seen[s]})", name, r, "name", _WHAT)
        seen[s] = r
    return GeoSensors(tuple(ids), np.asarray(lat, float), np.asarray(lon, float),
                      np.asarray(rng, float), np.asarray(bits, float), tuple(extra), source=name,
                      elevation_m=np.asarray(elev, float))
