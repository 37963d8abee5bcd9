"""Exports of a mission split into sorties.

One ``.plan`` and one ``.waypoints`` per sortie (``plan_u1_s1.plan``, ``plan_u1_s1.waypoints``,
...: 1-based UAV and sortie numbers), each the single-flight export of that sortie; and every
sortie in one file of each other format: ``plan.kml`` (a Folder per sortie holding that
sortie's path, waypoints and sensors), ``plan.geojson`` (each sortie's features with ``uav`` and
``sortie`` properties: a LineString per sortie) and ``plan.csv`` (the single-flight columns
after ``uav`` and ``sortie``). Everything is rendered before the first file is written, and
each file is written atomically.
"""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from . import csv_writer, geojson_writer, kml, qgc_plan, wpl, write_rendered
from .flightplan import FlightPlan

__all__ = [
    "PER_SORTIE",
    "export_sorties",
    "render_csv",
    "render_geojson",
    "render_kml",
    "sortie_stem",
]

#: formats written once per sortie; the others hold every sortie in one file
PER_SORTIE = {"plan": (qgc_plan.SUFFIX, qgc_plan.render), "waypoints": (wpl.SUFFIX, wpl.render)}

Sorties = Sequence[tuple[int, int, FlightPlan]]


def sortie_stem(uav: int, index: int) -> str:
    """File stem of a sortie's export (``plan_u1_s2``; 1-based numbers)."""
    return f"plan_u{int(uav)}_s{int(index)}"


def render_kml(fps: Sorties) -> bytes:
    """One KML document with a Folder per sortie (ids prefixed ``u<uav>s<index>-``)."""
    root = ET.Element("kml", xmlns=kml.KML_NS)
    doc = ET.SubElement(root, "Document", id="mission")
    ET.SubElement(doc, "name").text = "dronemule sorties"
    ET.SubElement(doc, "description").text = (
        f"{len(fps)} sorties of {len({u for u, _, _ in fps})} UAV(s); each Folder is one "
        f"flight from a base to a base")
    styles_done = False
    for u, k, fp in fps:
        sub = kml.build(fp).find("Document")
        assert sub is not None
        pre = f"u{u}s{k}-"
        if not styles_done:
            for st in sub.findall("Style"):
                doc.append(st)
            styles_done = True
        folder = ET.SubElement(doc, "Folder", id=f"sortie-u{u}-s{k}")
        ET.SubElement(folder, "name").text = f"UAV {u}, sortie {k}"
        for child in list(sub):
            if child.tag in ("name", "description", "Style"):
                continue
            for e in child.iter():
                if "id" in e.attrib:
                    e.set("id", pre + e.get("id", ""))
            folder.append(child)
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode", short_empty_elements=False)
    return ("<?xml version='1.0' encoding='UTF-8'?>\n" + body + "\n").encode("utf-8")


def render_geojson(fps: Sorties) -> bytes:
    """One FeatureCollection: every sortie's path (LineString), waypoints and sensors, each
    with ``uav`` and ``sortie`` properties (feature ids prefixed ``u<uav>s<index>-``)."""
    feats = []
    for u, k, fp in fps:
        for f in geojson_writer.to_dict(fp)["features"]:
            f["id"] = f"u{u}s{k}-{f['id']}"
            f["properties"] = {"uav": int(u), "sortie": int(k), **f["properties"]}
            feats.append(f)
    return (json.dumps({"type": "FeatureCollection", "features": feats}, indent=1,
                       allow_nan=False, ensure_ascii=False) + "\n").encode("utf-8")


def render_csv(fps: Sorties) -> bytes:
    """One CSV: ``uav``, ``sortie``, then the single-flight columns of each sortie's rows
    (cells escaped and quoted as in the single-flight CSV)."""
    if not fps:
        return b""
    lines = [csv_writer.line(["uav", "sortie", *csv_writer.header(fps[0][2])])]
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
        if n in PER_SORTIE:
            suffix, render = PER_SORTIE[n]
            data += [(out / f"{sortie_stem(u, k)}{suffix}", render(fp)) for u, k, fp in fps]
        else:
            suffix, render_all = _COMBINED[n]
            data.append((out / f"plan{suffix}", render_all(fps)))
    return write_rendered(data)
