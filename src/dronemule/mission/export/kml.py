"""KML 2.2 export (Google Earth, most GIS), valid against the OGC schema fastkml ships.

A Document with a Folder ``Flight path`` (one Placemark with the path LineString), a Folder
``Waypoints`` (one Point Placemark per path point, in flight order, with the sensors it serves)
and a Folder ``Sensors`` (one Point Placemark per sensor, clamped to the ground).

Altitudes: path and waypoints use ``altitudeMode`` ``absolute`` (above mean sea level) with
altitude = ``home_amsl_m`` + ``altitude_m`` (the mission flies at a constant height above home,
so this is right whatever the terrain; with the default home AMSL 0 it is only right for home
at sea level, as the Document's description says). Element ids are valid ``xs:ID`` values.
Written with the standard library (:mod:`xml.etree.ElementTree`), so a plain install exports
KML; text XML 1.0 cannot hold (control characters) is an :class:`~dronemule.errors.InputError`.

Airspace, only when the plan has it (a plan without it renders exactly as before): a Folder
``No-fly zones`` with one Polygon Placemark per no-fly area (red, semi-transparent fill), a
Folder ``Fence`` with the operating fence as an outline (a Polygon without fill), both
``clampToGround`` (the areas are ground areas, whatever the flight altitude), and a Folder
``Rally points`` with one Point Placemark per rally point at the flight altitude (``absolute``,
as the waypoints). KML rings are closed, so each ring repeats its first vertex at the end.

Upload-aware plans (:attr:`FlightPlan.timed`) add ``hold_s`` and ``t_arrive_s`` to each
waypoint's ExtendedData (and the hold to its description), and ``t_start_s``, ``t_end_s`` and
``channel`` (its upload window) to each sensor's.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

from ...errors import InputError
from ...io.atomic import atomic_write_bytes
from .flightplan import FlightPlan, FlightPlanArea

__all__ = ["SUFFIX", "KML_NS", "airspace_folders", "airspace_styles", "build", "is_airspace",
           "render", "write", "xml_id"]

SUFFIX = ".kml"
KML_NS = "http://www.opengis.net/kml/2.2"
#: characters outside XML 1.0's Char production (C0 controls but tab/LF/CR, surrogates, ...)
_NOT_XML = re.compile("[^\x09\x0a\x0d\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def xml_id(prefix: str, raw: str, used: set[str]) -> str:
    """A unique xs:ID (an NCName) made of ``prefix`` and ``raw``."""
    body = re.sub(r"[^A-Za-z0-9._-]", "_", str(raw))
    base = f"{prefix}-{body}" if body else prefix
    cand, k = base, 2
    while cand in used:
        cand, k = f"{base}-{k}", k + 1
    used.add(cand)
    return cand


def _xml_text(text: str) -> str:
    """``text`` unchanged, or an InputError if XML 1.0 cannot hold one of its characters."""
    bad = _NOT_XML.search(text)
    if bad:
        raise InputError(f"KML export: text {text[:40]!r} holds character "
                         f"U+{ord(bad.group()):04X}, which XML cannot hold")
    return text


def _el(parent: ET.Element, tag: str, text: str | None = None, **attrs: str) -> ET.Element:
    e = ET.SubElement(parent, tag, {k: _xml_text(v) for k, v in attrs.items()})
    if text is not None:
        e.text = _xml_text(text)
    return e


def _coord(lon: float, lat: float, alt: float | None = None) -> str:
    if alt is None:
        return f"{lon:.8f},{lat:.8f}"
    return f"{lon:.8f},{lat:.8f},{alt:.3f}"


def _data(parent: ET.Element, pairs: list[tuple[str, str]]) -> None:
    ext = _el(parent, "ExtendedData")
    for k, v in pairs:
        d = _el(ext, "Data", name=k)
        _el(d, "value", v)


def _style(doc: ET.Element, sid: str, colour: str, *, line_width: float | None = None,
           scale: float | None = None, fill: str | None = None) -> ET.Element:
    """A Style: IconStyle (``scale``), LineStyle (``line_width``) and PolyStyle (``fill``:
    the fill colour, ``"none"`` for an outline only), in the schema's order."""
    st = _el(doc, "Style", id=sid)
    if scale is not None:
        ic = _el(st, "IconStyle")
        _el(ic, "color", colour)
        _el(ic, "scale", f"{scale:g}")
    if line_width is not None:
        ls = _el(st, "LineStyle")
        _el(ls, "color", colour)
        _el(ls, "width", f"{line_width:g}")
    if fill is not None:
        ps = _el(st, "PolyStyle")
        if fill == "none":
            _el(ps, "fill", "0")
            _el(ps, "outline", "1")
        else:
            _el(ps, "color", fill)
            _el(ps, "fill", "1")
            _el(ps, "outline", "1")
    return st


#: ids of the airspace Styles and Folders (the sortie KML moves them out of the sorties)
_AIRSPACE_IDS = frozenset({"style-nofly", "style-fence", "style-rally", "folder-nofly",
                           "folder-fence", "folder-rally"})


def is_airspace(e: ET.Element) -> bool:
    """Whether ``e`` (a child of :func:`build`'s Document) is an airspace Style or Folder."""
    return e.get("id") in _AIRSPACE_IDS


def airspace_styles(no_fly: tuple[FlightPlanArea, ...], fence: FlightPlanArea | None,
                    rally: tuple[tuple[float, float], ...]) -> list[ET.Element]:
    """The Styles the airspace Placemarks use (KML colours are ``aabbggrr``)."""
    holder = ET.Element("holder")
    if no_fly:
        _style(holder, "style-nofly", "ff0000ff", line_width=2, fill="660000ff")
    if fence is not None:
        _style(holder, "style-fence", "ff00a5ff", line_width=3, fill="none")
    if rally:
        _style(holder, "style-rally", "ff00d7ff", scale=1.0)
    return list(holder)


def _ring(a: FlightPlanArea) -> str:
    pts = [_coord(float(lo), float(la)) for la, lo in zip(a.lat, a.lon)]
    return " ".join(pts + pts[:1])


def _area(parent: ET.Element, a: FlightPlanArea, pid: str, style: str,
          pairs: list[tuple[str, str]]) -> None:
    pm = _el(parent, "Placemark", id=pid)
    _el(pm, "name", a.name)
    _el(pm, "styleUrl", style)
    _data(pm, pairs + [("vertices", str(a.n))])
    poly = _el(pm, "Polygon")
    _el(poly, "altitudeMode", "clampToGround")
    outer = _el(poly, "outerBoundaryIs")
    ring = _el(outer, "LinearRing")
    _el(ring, "coordinates", _ring(a))


def airspace_folders(no_fly: tuple[FlightPlanArea, ...], fence: FlightPlanArea | None,
                     rally: tuple[tuple[float, float], ...], altitude_m: float,
                     altitude_amsl_m: float, used: set[str]) -> list[ET.Element]:
    """The Folders ``No-fly zones``, ``Fence`` and ``Rally points`` (those not empty).

    ``altitude_m`` / ``altitude_amsl_m``: the rally points' altitude above home (in their
    data) and above mean sea level (their coordinates); ``used`` collects the ids given.
    """
    out: list[ET.Element] = []
    if no_fly:
        folder = ET.Element("Folder", id="folder-nofly")
        _el(folder, "name", "No-fly zones")
        for k, a in enumerate(no_fly):
            _area(folder, a, xml_id("nofly", str(k), used), "#style-nofly",
                  [("kind", "no_fly")])
        out.append(folder)
    if fence is not None:
        folder = ET.Element("Folder", id="folder-fence")
        _el(folder, "name", "Fence")
        _area(folder, fence, xml_id("fence", "", used), "#style-fence", [("kind", "fence")])
        out.append(folder)
    if rally:
        folder = ET.Element("Folder", id="folder-rally")
        _el(folder, "name", "Rally points")
        for k, (la, lo) in enumerate(rally):
            pm = _el(folder, "Placemark", id=xml_id("rally", str(k), used))
            _el(pm, "name", f"rally {k + 1}")
            _el(pm, "styleUrl", "#style-rally")
            _data(pm, [("kind", "rally"), ("alt_rel_home_m", f"{altitude_m:g}")])
            pt = _el(pm, "Point")
            _el(pt, "altitudeMode", "absolute")
            _el(pt, "coordinates", _coord(lo, la, altitude_amsl_m))
        out.append(folder)
    used.update(e.get("id", "") for e in out)
    return out


def build(m: FlightPlan) -> ET.Element:
    """The KML document as an element tree root.

    Tags are unqualified and the root carries ``xmlns`` = :data:`KML_NS`, so the serialised
    document is in the KML 2.2 default namespace (parse :func:`render` for qualified names).
    """
    used: set[str] = set()
    root = ET.Element("kml", xmlns=KML_NS)
    doc = _el(root, "Document", id=xml_id("mission", "", used))
    _el(doc, "name", m.name)
    amsl = m.altitude_amsl_m
    _el(doc, "description",
        f"dronemule {'closed tour' if m.closed else 'open path'}, {m.n} path points, "
        f"{len(m.sensors)} sensors, method {m.method or 'n/a'}. Altitudes are absolute (AMSL): "
        f"home {m.home_amsl_m:g} m AMSL + {m.altitude_m:g} m above home = {amsl:g} m. "
        f"Cruise speed {m.cruise_speed_mps:g} m/s. Planning CRS {m.crs or 'n/a'}.")
    _style(doc, "style-path", "ff00aaff", line_width=3)
    _style(doc, "style-waypoint", "ff00ffff", scale=0.8)
    _style(doc, "style-sensor", "ff0000ff", scale=0.6)
    doc.extend(airspace_styles(m.no_fly, m.fence, m.rally))

    folder = _el(doc, "Folder", id=xml_id("folder", "path", used))
    _el(folder, "name", "Flight path")
    pm = _el(folder, "Placemark", id=xml_id("path", "", used))
    _el(pm, "name", "Flight path")
    _el(pm, "styleUrl", "#style-path")
    _data(pm, [("length_m", f"{float(m.cumulative_distance_m()[-1]):.3f}"),
               ("closed", "true" if m.closed else "false"),
               ("alt_rel_home_m", f"{m.altitude_m:g}")])
    ls = _el(pm, "LineString")
    _el(ls, "tessellate", "0")
    _el(ls, "altitudeMode", "absolute")
    _el(ls, "coordinates", " ".join(_coord(lo, la, amsl) for la, lo in zip(m.lat, m.lon)))

    folder = _el(doc, "Folder", id=xml_id("folder", "waypoints", used))
    _el(folder, "name", "Waypoints")
    roles = m.roles
    arrive = m.arrival_s() if m.timed else None
    for i in range(m.n):
        pm = _el(folder, "Placemark", id=xml_id("wp", str(i), used))
        served = m.serves[i]
        _el(pm, "name", f"{i} {roles[i]}")
        desc = "serves: " + (", ".join(served) if served else "none")
        pairs = [("seq", str(i)), ("role", roles[i]), ("sensors", ";".join(served)),
                 ("alt_rel_home_m", f"{m.altitude_m:g}")]
        if arrive is not None:
            desc += f"; hold {float(m.holds[i]):.3f} s"
            pairs += [("hold_s", repr(float(m.holds[i]))), ("t_arrive_s", f"{arrive[i]:.3f}")]
        _el(pm, "description", desc)
        _el(pm, "styleUrl", "#style-waypoint")
        _data(pm, pairs)
        pt = _el(pm, "Point")
        _el(pt, "altitudeMode", "absolute")
        _el(pt, "coordinates", _coord(float(m.lon[i]), float(m.lat[i]), amsl))

    folder = _el(doc, "Folder", id=xml_id("folder", "sensors", used))
    _el(folder, "name", "Sensors")
    for s in m.sensors:
        pm = _el(folder, "Placemark", id=xml_id("sensor", s.id, used))
        _el(pm, "name", s.id)
        by = m.served_by(s.id)
        _el(pm, "description", f"range {s.range_m:g} m; "
            + (f"served at path point {by}" if by is not None else "not served"))
        _el(pm, "styleUrl", "#style-sensor")
        pairs = [("id", s.id), ("range_m", f"{s.range_m:g}"),
                 ("served_by", "" if by is None else str(by))]
        w = m.windows.get(s.id)
        if m.timed and w is not None:
            pairs += [("t_start_s", repr(w[0])), ("t_end_s", repr(w[1])),
                      ("channel", str(w[2]))]
        _data(pm, pairs)
        pt = _el(pm, "Point")
        _el(pt, "altitudeMode", "clampToGround")
        _el(pt, "coordinates", _coord(s.lon, s.lat))
    doc.extend(airspace_folders(m.no_fly, m.fence, m.rally, m.altitude_m, m.altitude_amsl_m,
                                used))
    return root


def render(m: FlightPlan) -> bytes:
    """The ``.kml`` file's bytes: UTF-8 with an XML declaration, indented by two spaces."""
    root = build(m)
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode", short_empty_elements=False)
    return ("<?xml version='1.0' encoding='UTF-8'?>\n" + body + "\n").encode("utf-8")


def write(m: FlightPlan, path: str | Path) -> Path:
    """Write the ``.kml`` file atomically."""
    return atomic_write_bytes(path, render(m))
