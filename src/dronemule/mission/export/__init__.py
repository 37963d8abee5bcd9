"""Export a :class:`~dronemule.mission.export.flightplan.FlightPlan` to ground-control formats.

``FORMATS`` maps each format name to an :class:`ExportFormat` (file suffix, ``render`` to
bytes, ``write`` to a path). :func:`parse_export_list` reads a ``--export`` value and
:func:`export_all` writes the chosen files. Every file is written atomically (temporary file
in the same directory, then ``os.replace``); all formats are rendered before the first file
is written, and nothing temporary is left behind on error.

A format may write extra files beside its main one (:attr:`ExportFormat.extras`): the
``waypoints`` format adds Mission Planner's ``<stem>.fence.waypoints`` when the plan has a
fence or a no-fly area and ``<stem>.rally.waypoints`` when it has rally points (see
:mod:`.fence_files`: extra files of ``waypoints`` rather than formats of their own, so the
format list, ``all`` included, is the same for every plan). They are rendered and written
with the rest, each right after its format's main file.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import NamedTuple

from ...errors import InputError
from ...io.atomic import remove_quietly, write_temp
from . import csv_writer, fence_files, geojson_writer, kml, qgc_plan, wpl
from .flightplan import FlightPlan, FlightPlanArea, FlightPlanSensor

__all__ = ["ExportFormat", "FORMATS", "FlightPlan", "FlightPlanArea", "FlightPlanSensor",
           "parse_export_list", "export_all", "rendered_files"]


def _no_extras(_m: FlightPlan) -> list[tuple[str, bytes]]:
    return []


class ExportFormat(NamedTuple):
    """One export format.

    ``render`` gives the main file's bytes, ``write`` writes it alone; ``extras`` gives the
    ``(suffix, bytes)`` of the files that go with it for this plan (none for most formats).
    """

    name: str
    suffix: str
    render: Callable[[FlightPlan], bytes]
    write: Callable[[FlightPlan, str | Path], Path]
    description: str
    extras: Callable[[FlightPlan], list[tuple[str, bytes]]] = _no_extras

    def rendered(self, m: FlightPlan) -> list[tuple[str, bytes]]:
        """``(suffix, bytes)`` of every file of this format for ``m``: the main one first."""
        return [(self.suffix, self.render(m)), *self.extras(m)]


FORMATS: dict[str, ExportFormat] = {
    "plan": ExportFormat("plan", qgc_plan.SUFFIX, qgc_plan.render, qgc_plan.write,
                         "QGroundControl .plan (JSON)"),
    "waypoints": ExportFormat("waypoints", wpl.SUFFIX, wpl.render, wpl.write,
                              "Mission Planner / QGC WPL 110 text (with .fence.waypoints and "
                              ".rally.waypoints when the plan has a geofence / rally points)",
                              fence_files.extra_files),
    "kml": ExportFormat("kml", kml.SUFFIX, kml.render, kml.write, "KML 2.2 (Google Earth)"),
    "geojson": ExportFormat("geojson", geojson_writer.SUFFIX, geojson_writer.render,
                            geojson_writer.write, "GeoJSON (RFC 7946)"),
    "csv": ExportFormat("csv", csv_writer.SUFFIX, csv_writer.render, csv_writer.write,
                        "CSV, one row per waypoint"),
}

_ALIASES = {"wpl": "waypoints", "qgc": "plan", "json": "geojson"}


def parse_export_list(spec: str | Iterable[str]) -> list[str]:
    """``"plan,kml"`` -> ``["plan", "kml"]``; ``"all"`` -> every format, in FORMATS order.

    Case and blanks are ignored, duplicates dropped, aliases ``wpl`` (waypoints), ``qgc``
    (plan) and ``json`` (geojson) accepted; an unknown or empty list is an InputError.
    """
    parts = spec.split(",") if isinstance(spec, str) else list(spec)
    names: list[str] = []
    for raw in parts:
        p = str(raw).strip().lower()
        if not p:
            continue
        if p == "all":
            names.extend(FORMATS)
            continue
        p = _ALIASES.get(p, p)
        if p not in FORMATS:
            raise InputError(f"unknown export format '{str(raw).strip()}'; choose from "
                             f"{', '.join(FORMATS)} or all", field="export")
        names.append(p)
    if not names:
        raise InputError(f"no export format given; choose from {', '.join(FORMATS)} or all",
                         field="export")
    return list(dict.fromkeys(names))


def write_rendered(data: Sequence[tuple[Path, bytes]]) -> list[Path]:
    """Write every ``(target, blob)``: all to temporary files first, then each renamed over
    its target; on any error the temporary files are removed (files already renamed into
    place stay, complete). Returns the targets in order."""
    temps: list[tuple[str, Path]] = []
    try:
        for target, blob in data:
            temps.append((write_temp(target, blob), target))
        done: list[Path] = []
        for tmp, target in temps:
            try:
                os.replace(tmp, target)
            except OSError as exc:
                raise InputError(f"cannot write: {exc.strerror or exc}",
                                 file=str(target)) from None
            done.append(target)
        return done
    finally:
        for tmp, _ in temps:
            if os.path.exists(tmp):
                remove_quietly(tmp)


def rendered_files(mission: FlightPlan, names: Iterable[str], stem: str
                   ) -> list[tuple[str, bytes]]:
    """``(file name, bytes)`` of every file of the formats ``names``, in order (each format's
    main file, then its extras)."""
    return [(f"{stem}{suffix}", blob) for n in names
            for suffix, blob in FORMATS[n].rendered(mission)]


def export_all(mission: FlightPlan, outdir: str | os.PathLike[str],
               formats: str | Iterable[str] = "all", *, stem: str = "mission") -> list[Path]:
    """Write ``<outdir>/<stem><suffix>`` for each format (and its extra files); return the
    paths written.

    ``outdir`` is created if missing. Every format is rendered first, then each file goes
    to a temporary file beside its target and is renamed over it; on any error the
    temporary files are removed (files already renamed into place stay, complete).
    """
    names = parse_export_list(formats)
    if not stem or "/" in stem or os.sep in stem or stem in (".", ".."):
        raise InputError(f"bad output file stem {stem!r}", field="stem")
    out = Path(outdir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create output directory: {exc.strerror or exc}",
                         file=str(out)) from None
    if not out.is_dir():
        raise InputError("output path is not a directory", file=str(out))
    return write_rendered([(out / name, blob)
                           for name, blob in rendered_files(mission, names, stem)])
