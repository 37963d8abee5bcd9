"""A synthetic DEM for the tests: a plain with a Gaussian hill and a Gaussian valley.

The heights are an analytic function of local metres (x east, y north from the south-west
corner, in the UTM zone of the corner), so the tests can check samples against it. The raster
is written in any CRS (UTM by default, or EPSG:4326 with cells of about ``cell_m``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pyproj
import rasterio
from rasterio.transform import from_origin
from scipy.optimize import minimize

__all__ = ["write_hill_dem", "utm_epsg"]

Bump = tuple[float, float, float, float]  # x, y (local metres), height, sigma


def utm_epsg(lat: float, lon: float) -> int:
    """The EPSG code of the standard UTM zone of a point."""
    zone = int(math.floor((lon + 180.0) / 6.0)) % 60 + 1
    return (32600 if lat >= 0 else 32700) + zone


def _height(base: float, bumps: tuple[Bump, ...]) -> Callable[[Any, Any], Any]:
    def ground(x: Any, y: Any) -> Any:
        x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
        z = np.full(np.broadcast(x, y).shape, base)
        for bx, by, bh, bs in bumps:
            z = z + bh * np.exp(-((x - bx) ** 2 + (y - by) ** 2) / (2.0 * bs * bs))
        return z
    return ground


def write_hill_dem(path: str | Path, *, origin_latlon: tuple[float, float] = (-38.10, 144.05),
                   size_m: tuple[float, float] = (12000, 8000), cell_m: float = 30.0,
                   base_m: float = 100.0, hill: Bump = (6000, 4000, 250.0, 1200.0),
                   valley: Bump = (9500, 4000, -150.0, 900.0), epsg: int = 32755,
                   nodata: float | None = None,
                   nodata_block: tuple[float, float, float, float] | None = None,
                   band_unit: str | None = None) -> dict[str, Any]:
    """Write the hill DEM (float32, one band) to ``path`` and return its helpers.

    The local frame is the UTM zone of ``origin_latlon`` (the south-west corner), shifted to
    put the corner at (0, 0). A raster in that zone (the default) has its cells exactly on
    the local ``size_m`` rectangle; in another CRS it covers the rectangle's bounding box with
    cells of ``cell_m`` metres (projected) or the degrees of ``cell_m`` at the corner
    (geographic). ``nodata_block`` (local x0, y0, x1, y1) writes ``nodata`` (default -9999)
    in the cells whose centres are inside it. Returns ``path``, ``crs``, ``transform``,
    ``shape`` (rows, cols), ``cell`` (x, y sizes in CRS units), ``nodata``, ``frame_crs``,
    ``to_latlon(x, y)`` and ``to_local(lat, lon)``, ``ground(x, y)`` (the analytic heights),
    ``summit_local``/``summit_latlon``/``summit_m`` and ``valley_local``/``valley_latlon``/
    ``valley_m`` (the exact extremes of ``ground``), ``cell_centres_local`` (x, y arrays of
    the raster's centres) and ``data`` (the array written).
    """
    frame = utm_epsg(*origin_latlon)
    to_frame = pyproj.Transformer.from_crs("EPSG:4326", f"EPSG:{frame}", always_xy=True)
    from_frame = pyproj.Transformer.from_crs(f"EPSG:{frame}", "EPSG:4326", always_xy=True)
    e0, n0 = to_frame.transform(origin_latlon[1], origin_latlon[0])
    sx, sy = float(size_m[0]), float(size_m[1])
    ground = _height(base_m, (tuple(hill), tuple(valley)))  # type: ignore[arg-type]

    def to_latlon(x: Any, y: Any) -> tuple[Any, Any]:
        lon, lat = from_frame.transform(np.asarray(x, float) + e0, np.asarray(y, float) + n0)
        return lat, lon

    def to_local(lat: Any, lon: Any) -> tuple[Any, Any]:
        e, n = to_frame.transform(np.asarray(lon, float), np.asarray(lat, float))
        return np.asarray(e) - e0, np.asarray(n) - n0

    crs = pyproj.CRS.from_epsg(epsg)
    same = epsg == frame
    if same:
        dx = dy = float(cell_m)
        west, north = e0, n0 + sy
        width, height = int(round(sx / dx)), int(round(sy / dy))
    else:
        u = np.linspace(0.0, 1.0, 101)
        ex = np.concatenate([u * sx, np.full(101, sx), u * sx, np.zeros(101)])
        ey = np.concatenate([np.zeros(101), u * sy, np.full(101, sy), u * sy])
        to_crs = pyproj.Transformer.from_crs(f"EPSG:{frame}", crs, always_xy=True)
        cx, cy = to_crs.transform(ex + e0, ey + n0)
        if crs.is_geographic:
            geod = pyproj.Geod(ellps="WGS84")
            lat0, lon0 = origin_latlon
            lon_e, _, _ = geod.fwd(lon0, lat0, 90.0, cell_m)
            _, lat_n, _ = geod.fwd(lon0, lat0, 0.0, cell_m)
            dx, dy = abs(lon_e - lon0), abs(lat_n - lat0)
        else:
            dx = dy = float(cell_m)
        west, north = float(np.min(cx)), float(np.max(cy))
        width = int(math.ceil((np.max(cx) - west) / dx - 1e-9))
        height = int(math.ceil((north - np.min(cy)) / dy - 1e-9))
    transform = from_origin(west, north, dx, dy)
    cols, rows = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    X, Y = west + cols * dx, north - rows * dy
    if same:
        lx, ly = X - e0, Y - n0
    else:
        back = pyproj.Transformer.from_crs(crs, f"EPSG:{frame}", always_xy=True)
        fx, fy = back.transform(X, Y)
        lx, ly = np.asarray(fx) - e0, np.asarray(fy) - n0
    data = ground(lx, ly).astype(np.float32)
    if nodata_block is not None:
        nodata = -9999.0 if nodata is None else nodata
        bx0, by0, bx1, by1 = nodata_block
        data[(lx >= bx0) & (lx <= bx1) & (ly >= by0) & (ly <= by1)] = nodata
    with rasterio.open(path, "w", driver="GTiff", width=width, height=height, count=1,
                       dtype="float32", crs=crs.to_wkt(), transform=transform,
                       nodata=nodata, tiled=True, blockxsize=256, blockysize=256) as ds:
        ds.write(data, 1)
        if band_unit is not None:
            ds.set_band_unit(1, band_unit)

    def extreme(b: Bump, sign: float) -> tuple[float, float]:
        r = minimize(lambda p: -sign * float(ground(p[0], p[1])), np.array(b[:2], float),
                     method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-12,
                                                    "maxiter": 4000})
        return float(r.x[0]), float(r.x[1])

    summit = extreme(hill, 1.0)
    bottom = extreme(valley, -1.0)
    return {
        "path": str(path), "crs": f"EPSG:{epsg}", "transform": transform,
        "shape": (height, width), "cell": (dx, dy), "nodata": nodata,
        "frame_crs": f"EPSG:{frame}", "origin_en": (e0, n0),
        "to_latlon": to_latlon, "to_local": to_local, "ground": ground,
        "summit_local": summit, "summit_latlon": tuple(float(v) for v in to_latlon(*summit)),
        "summit_m": float(ground(*summit)),
        "valley_local": bottom, "valley_latlon": tuple(float(v) for v in to_latlon(*bottom)),
        "valley_m": float(ground(*bottom)),
        "cell_centres_local": (lx, ly), "data": data,
    }
