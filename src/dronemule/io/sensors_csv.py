"""Reader of metric sensor CSV files: a header with an id column, ``x`` and ``y`` (metres), and
optional range, ``data_bits`` and ``elevation_m`` columns.

The column names are those of the lat/lon CSV reader
(:data:`~dronemule.io.geojson_reader.CSV_COLUMNS`, case-insensitive): the id column is ``id``,
else ``sensor_id``, else ``name``; the range column is ``range_m`` or ``range``. Other columns
are kept (as strings) and otherwise ignored. Rows are numbered as in the geographic readers:
the header is row 0, the first data row is row 1.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from os import PathLike
from typing import Any

import numpy as np

from ..errors import InputError
from .geojson_reader import (
    _BOTH_PAIRS,
    _check_unique,
    _csv_fields,
    _csv_header,
    _csv_number,
    _csv_rows,
    _err,
    _missing_id,
    _read_text,
)


@dataclass(frozen=True, eq=False)
class MetricSensors:
    """Sensors in a plane (metres): ids, positions, per-sensor range, ``data_bits`` and
    ``elevation_m`` (NaN where absent)."""

    ids: tuple[str, ...]
    xy: np.ndarray
    range_m: np.ndarray
    data_bits: np.ndarray
    extra: tuple[dict[str, Any], ...]
    source: str
    elevation_m: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.elevation_m is None:
            object.__setattr__(self, "elevation_m", np.full(len(self.ids), np.nan))


def read_metric_csv(path: str | PathLike[str]) -> MetricSensors:
    """Read ``id,x,y[,range_m][,data_bits][,elevation_m]`` (column names case-insensitive).

    The id column is ``id``, else ``sensor_id``, else ``name`` (when several are present the
    first of these is used and the others are kept in ``extra``); a header with none of them is
    an error. The range column is ``range_m`` or ``range`` (metres; both is an error). A header
    that also has ``lat,lon`` columns is an error.
    """
    name, rows = _csv_rows(path, "id, x and y")
    header = rows[0]
    cols = _csv_header(header, name, ("id", "x", "y", "range_m", "data_bits", "elevation_m"))
    if "id" not in cols:
        raise _missing_id(header, name)
    for need in ("x", "y"):
        if need not in cols:
            raise _err(f"no '{need}' column in the header {header}", name, 0, need, "row")
    others = [(j, header[j].strip()) for j in range(len(header)) if j not in cols.values()]
    data = rows[1:]
    if not data:
        raise InputError("no data rows (no sensors)", file=name)

    def opt(cells: list[str], r: int, key: str, minimum: float | None) -> float:
        if key not in cols:
            return float("nan")
        return _csv_number(cells[cols[key]], name, r, key, required=False, minimum=minimum)

    ids: list[str] = []
    xy, rng, bits, elev, extra = [], [], [], [], []
    for r, cells in enumerate(data, start=1):
        if len(cells) != len(header):
            raise _err(f"has {len(cells)} fields, the header has {len(header)}", name, r,
                       None, "row")
        sid = cells[cols["id"]].strip()
        if not sid:
            raise _err("empty id", name, r, "id", "row")
        ids.append(sid)
        xy.append((_csv_number(cells[cols["x"]], name, r, "x", required=True),
                   _csv_number(cells[cols["y"]], name, r, "y", required=True)))
        rng.append(opt(cells, r, "range_m", 0.0))
        bits.append(opt(cells, r, "data_bits", 0.0))
        elev.append(opt(cells, r, "elevation_m", None))
        extra.append({h: cells[j] for j, h in others})
    _check_unique(ids, name, "row", offset=1)
    return MetricSensors(tuple(ids), np.asarray(xy, float), np.asarray(rng, float),
                         np.asarray(bits, float), tuple(extra), name,
                         np.asarray(elev, float))


def csv_kind(path: str | PathLike[str]) -> str:
    """``metric`` when the header has x and y, ``geo`` when it has lat and lon (any of the
    readers' names for them, :data:`~dronemule.io.geojson_reader.CSV_COLUMNS`).

    A header with both pairs is an :class:`InputError` (never taken as metric), as is one with
    neither.
    """
    name, text = _read_text(path)
    first = next((ln for ln in text.splitlines() if ln.strip()), "")
    if not first:
        raise InputError("empty file: expected a header with id,x,y or id,lat,lon", file=name)
    try:
        head = next(csv.reader([first]))
    except csv.Error:
        head = []
    fields = _csv_fields(head)
    metric, geo = {"x", "y"} <= fields, {"lat", "lon"} <= fields
    if metric and geo:
        raise InputError(_BOTH_PAIRS, file=name)
    if metric:
        return "metric"
    if geo:
        return "geo"
    raise InputError(f"the header {sorted(h.strip().lower() for h in head)} has neither "
                     "'id,x,y' nor 'id,lat,lon' columns", file=name, row=None)
