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
from .flightplan import FlightPlan

__all__ = ["SUFFIX", "KML_NS", "build", "render", "write", "xml_id"]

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
           scale: float | None = None) -> None:
    st = _el(doc, "Style", id=sid)
    if scale is not None:
        ic = _el(st, "IconStyle")
        _el(ic, "color", colour)
        _el(ic, "scale", f"{scale:g}")
    if line_width is not None:
        ls = _el(st, "LineStyle")
        _el(ls, "color", colour)
        _el(ls, "width", f"{line_width:g}")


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
