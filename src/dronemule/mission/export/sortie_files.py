"""Exports of a mission split into sorties.

One ``.plan`` and one ``.waypoints`` per sortie (``plan_u1_s1.plan``, ``plan_u1_s1.waypoints``,
...: 1-based UAV and sortie numbers), each the single-flight export of that sortie (so each
sortie's ``.plan`` has the geofence and rally points its FlightPlan carries, and its
``.waypoints`` comes with ``plan_u1_s1.fence.waypoints`` / ``plan_u1_s1.rally.waypoints`` when
there are some: every sortie is uploaded on its own); and every sortie in one file of each
other format: ``plan.kml`` (a Folder per sortie holding that sortie's path, waypoints and
sensors), ``plan.geojson`` (each sortie's features with ``uav`` and ``sortie`` properties: a
LineString per sortie) and ``plan.csv`` (the single-flight columns after ``uav`` and
``sortie``). The no-fly areas, the fence and the rally points of the sorties are one
mission's, so the combined KML and GeoJSON hold them once, after the sorties (the distinct
ones of all sorties, in order of first appearance). Everything is rendered before the first
file is written, and each file is written atomically.
"""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from . import FORMATS, csv_writer, geojson_writer, kml, qgc_plan, wpl, write_rendered
from .flightplan import FlightPlan, FlightPlanArea

__all__ = [
    "PER_SORTIE",
    "export_sorties",
    "render_csv",
    "render_geojson",
    "render_kml",
    "shared_airspace",
    "sortie_stem",
]

#: formats written once per sortie; the others hold every sortie in one file
PER_SORTIE = {"plan": (qgc_plan.SUFFIX, qgc_plan.render), "waypoints": (wpl.SUFFIX, wpl.render)}

Sorties = Sequence[tuple[int, int, FlightPlan]]


def shared_airspace(fps: Sorties) -> tuple[tuple[FlightPlanArea, ...], FlightPlanArea | None,
                                           tuple[tuple[float, float], ...]]:
    """``(no_fly, fence, rally)`` of the mission the sorties fly: the distinct no-fly areas and
    rally points of all sorties in order of first appearance, and the first sortie's fence."""
    no_fly: dict[FlightPlanArea, None] = {}
    rally: dict[tuple[float, float], None] = {}
    fence = None
    for _, _, fp in fps:
        no_fly.update(dict.fromkeys(fp.no_fly))
        rally.update(dict.fromkeys(fp.rally))
        if fence is None:
            fence = fp.fence
    return tuple(no_fly), fence, tuple(rally)


def sortie_stem(uav: int, index: int) -> str:
    """File stem of a sortie's export (``plan_u1_s2``; 1-based numbers)."""
    return f"plan_u{int(uav)}_s{int(index)}"


def render_kml(fps: Sorties) -> bytes:
    """One KML document with a Folder per sortie (ids prefixed ``u<uav>s<index>-``), then the
    mission's no-fly, fence and rally Folders once (:func:`shared_airspace`)."""
    root = ET.Element("kml", xmlns=kml.KML_NS)
    doc = ET.SubElement(root, "Document", id="mission")
    ET.SubElement(doc, "name").text = "dronemule sorties"
    ET.SubElement(doc, "description").text = (
        f"{len(fps)} sorties of {len({u for u, _, _ in fps})} UAV(s); each Folder is one "
        f"flight from a base to a base")
    no_fly, fence, rally = shared_airspace(fps)
    styles_done = False
    for u, k, fp in fps:
        sub = kml.build(fp).find("Document")
        assert sub is not None
        pre = f"u{u}s{k}-"
        if not styles_done:
            for st in sub.findall("Style"):
                if not kml.is_airspace(st):
                    doc.append(st)
            styles_done = True
        folder = ET.SubElement(doc, "Folder", id=f"sortie-u{u}-s{k}")
        ET.SubElement(folder, "name").text = f"UAV {u}, sortie {k}"
        for child in list(sub):
            if child.tag in ("name", "description", "Style") or kml.is_airspace(child):
                continue
            for e in child.iter():
                if "id" in e.attrib:
                    e.set("id", pre + e.get("id", ""))
            folder.append(child)
    if no_fly or fence is not None or rally:
        alt = fps[0][2].altitude_m
        amsl = fps[0][2].altitude_amsl_m
        at = next(i for i, e in enumerate(doc) if e.tag == "Folder")
        for j, st in enumerate(kml.airspace_styles(no_fly, fence, rally)):
            doc.insert(at + j, st)   # styles before the first Folder (the schema's order)
        doc.extend(kml.airspace_folders(no_fly, fence, rally, alt, amsl, set()))
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode", short_empty_elements=False)
    return ("<?xml version='1.0' encoding='UTF-8'?>\n" + body + "\n").encode("utf-8")


def render_geojson(fps: Sorties) -> bytes:
    """One FeatureCollection: every sortie's path (LineString), waypoints and sensors, each
    with ``uav`` and ``sortie`` properties (feature ids prefixed ``u<uav>s<index>-``), then
    the mission's no-fly areas, fence and rally points once (:func:`shared_airspace`)."""
    feats = []
    for u, k, fp in fps:
        for f in geojson_writer.flight_features(fp):
            f["id"] = f"u{u}s{k}-{f['id']}"
            f["properties"] = {"uav": int(u), "sortie": int(k), **f["properties"]}
            feats.append(f)
    if fps:
        no_fly, fence, rally = shared_airspace(fps)
        feats += geojson_writer.airspace_features(no_fly, fence, rally, fps[0][2].altitude_m)
    return (json.dumps({"type": "FeatureCollection", "features": feats}, indent=1,
                       allow_nan=False, ensure_ascii=False) + "\n").encode("utf-8")


def render_csv(fps: Sorties) -> bytes:
    """One CSV: ``uav``, ``sortie``, then the single-flight columns of each sortie's rows
    (cells escaped and quoted as in the single-flight CSV)."""
    if not fps:
        return b""
    head = csv_writer.header(fps[0][2])
    for u, k, fp in fps:
        if csv_writer.header(fp) != head:
            raise ValueError(f"sortie {k} of UAV {u} has other CSV columns than the first "
                             f"sortie ({', '.join(csv_writer.header(fp))})")
    lines = [csv_writer.line(["uav", "sortie", *head])]
    for u, k, fp in fps:
        lines += [csv_writer.line([int(u), int(k), *r]) for r in csv_writer.rows(fp)]
    return "".join(lines).encode("utf-8")


_COMBINED = {"kml": (kml.SUFFIX, render_kml), "geojson": (geojson_writer.SUFFIX, render_geojson),
             "csv": (csv_writer.SUFFIX, render_csv)}


def export_sorties(fps: Sorties, outdir: str | os.PathLike[str], names: Sequence[str]
                   ) -> list[Path]:
    """Write the exports ``names`` of the sorties ``(uav, index, FlightPlan)`` into
    ``outdir``; returns the paths written (per-sortie files in sortie order)."""
    out = Path(outdir)
    data: list[tuple[Path, bytes]] = []
    for n in names:
        if n in PER_SORTIE:   # the single-flight files, extras included, of each sortie
            data += [(out / f"{sortie_stem(u, k)}{suffix}", blob) for u, k, fp in fps
                     for suffix, blob in FORMATS[n].rendered(fp)]
        else:
            suffix, render_all = _COMBINED[n]
            data.append((out / f"plan{suffix}", render_all(fps)))
    return write_rendered(data)
