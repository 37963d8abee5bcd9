"""Reader of metric sensor CSV files: a header with ``id,x,y`` and an optional ``range_m``.

Other columns are kept (as strings) and otherwise ignored. Rows are numbered as in the
geographic readers: the header is row 0, the first data row is row 1.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from os import PathLike
from typing import Any

import numpy as np

from ..errors import InputError
from .geojson_reader import _check_unique, _csv_number, _csv_rows, _err, _read_text


@dataclass(frozen=True, eq=False)
class MetricSensors:
    """Sensors in a plane (metres): ids, positions, per-sensor range (NaN where absent)."""

    ids: tuple[str, ...]
    xy: np.ndarray
    range_m: np.ndarray
    data_bits: np.ndarray
    extra: tuple[dict[str, Any], ...]
    source: str


def read_metric_csv(path: str | PathLike[str]) -> MetricSensors:
    """Read ``id,x,y[,range_m][,data_bits]`` (column names case-insensitive)."""
    name, rows = _csv_rows(path, "id, x and y")
    header = [h.strip().lower() for h in rows[0]]
    cols: dict[str, int] = {}
    for j, h in enumerate(header):
        if h in ("id", "x", "y", "range_m", "data_bits"):
            if h in cols:
                raise _err(f"two '{h}' columns", name, 0, h, "row")
            cols[h] = j
    for need in ("id", "x", "y"):
        if need not in cols:
            raise _err(f"no '{need}' column in the header {rows[0]}", name, 0, need, "row")
    others = [(j, rows[0][j].strip()) for j in range(len(header)) if j not in cols.values()]
    data = rows[1:]
    if not data:
        raise InputError("no data rows (no sensors)", file=name)
    ids: list[str] = []
    xy, rng, bits, extra = [], [], [], []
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
        rng.append(_csv_number(cells[cols["range_m"]], name, r, "range_m", required=False,
                               minimum=0.0) if "range_m" in cols else float("nan"))
        bits.append(_csv_number(cells[cols["data_bits"]], name, r, "data_bits",
                                required=False, minimum=0.0)
                    if "data_bits" in cols else float("nan"))
        extra.append({h: cells[j] for j, h in others})
    _check_unique(ids, name, "row", offset=1)
    return MetricSensors(tuple(ids), np.asarray(xy, float), np.asarray(rng, float),
                         np.asarray(bits, float), tuple(extra), name)


def csv_kind(path: str | PathLike[str]) -> str:
    """``metric`` when the header has x and y, ``geo`` when it has lat and lon."""
    name, text = _read_text(path)
    first = next((ln for ln in text.splitlines() if ln.strip()), "")
    if not first:
        raise InputError("empty file: expected a header with id,x,y or id,lat,lon", file=name)
    try:
        head = {h.strip().lower() for h in next(csv.reader([first]))} if first else set()
    except csv.Error:
        head = set()
    if {"x", "y"} <= head:
        return "metric"
    if head & {"lat", "latitude"} and head & {"lon", "lng", "long", "longitude"}:
        return "geo"
    raise InputError(f"the header {sorted(head)} has neither 'id,x,y' nor 'id,lat,lon' columns",
                     file=name, row=None)
