"""Ground elevation from a digital elevation model (a GeoTIFF or any raster GDAL reads).

:class:`Dem` reads the first band once into memory (a 5,000 x 5,000 float32 DEM is 100 MB)
and samples it bilinearly between pixel centres, the same interpolation everywhere: the value
at a cell centre is the cell value, and in the half-cell border between the outermost centres
and the raster's edge the edge cells are extended (clamped). A point is *outside* the DEM
when it is outside the raster's extent, and *on nodata* when any of the four cells of its
bilinear stencil is nodata (the nodata value, a NaN, or masked), even with weight zero. Both
are :class:`~dronemule.errors.InputError` naming the file and what was sampled.

Coordinates reach the DEM's CRS with one pyproj transformation per call (``always_xy``): from
WGS84 for :meth:`Dem.sample_latlon`, from the planner's plane for the other methods, which
take a projection object duck-typed: anything with ``crs`` (text pyproj reads) and
``to_latlon(x, y)`` (used only for error messages, and to reach the DEM through WGS84 when
pyproj cannot read ``crs``).

Heights are metres above mean sea level, as the file has them: the band's unit, if set, and a
vertical CRS axis, if any, must be metres; horizontal units metres (projected CRS) or degrees
(geographic CRS).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyproj
import rasterio
import rasterio.features
import shapely
from pyproj.exceptions import CRSError
from rasterio.enums import MaskFlags
from rasterio.errors import NotGeoreferencedWarning, RasterioError
from rasterio.transform import Affine

from ..errors import InputError

__all__ = ["Dem"]

_WGS84 = "EPSG:4326"
_METRES = frozenset({"m", "metre", "meter", "metres", "meters"})

#: The obstacles: a point whose bilinear ground is above the level has a cell above it in its
#: stencil, so it lies within half a cell (in each axis) of that cell's square. The cells
#: within ``_DILATE_CELLS`` of one above (diagonals too) are traced, so such a point is at
#: least 1.5 cells inside; the simplification, with a tolerance of ``_SIMPLIFY_CELLS`` of the
#: smallest cell side (enough to straighten the staircase of cell edges), cuts at most that
#: much: half a cell of margin is left.
_DILATE_CELLS = 2
_SIMPLIFY_CELLS = 1.0
#: Longest edge (cells) of an obstacle before it is reprojected vertex by vertex.
_SEGMENT_CELLS = 4.0
#: Cells read beyond the window of the bounds (a cell outside reaches inside by its growth).
_PAD_CELLS = 3
#: Sampling step of :meth:`Dem.profile`, a little under half a cell so that plane scale
#: factors up to 1.001 (the projection's budget) keep the ground step under half a cell too.
_PROFILE_STEP = 0.5 * 0.999


def _is_metre(unit: str | None) -> bool:
    return (unit or "").strip().lower() in _METRES


def _is_nodata(raw: np.ndarray, nodata: float) -> np.ndarray:
    """The cells equal to the nodata value, compared in the raster's own type."""
    if math.isnan(nodata):
        return np.isnan(raw) if raw.dtype.kind == "f" else np.zeros(raw.shape, bool)
    if raw.dtype.kind == "f":
        return raw == raw.dtype.type(nodata)
    info = np.iinfo(raw.dtype)
    if nodata != math.floor(nodata) or not info.min <= nodata <= info.max:
        return np.zeros(raw.shape, bool)
    return raw == int(nodata)


class Dem:
    """A digital elevation model (GeoTIFF, any CRS, heights in metres AMSL), sampled bilinearly.

    ``path`` is the file as given (text), ``crs`` the DEM's CRS as text pyproj reads back
    (``"EPSG:32755"``, or WKT without an authority code), ``resolution_m`` the cell size in
    metres (the smaller side; for a geographic CRS measured on the ellipsoid at the centre),
    ``shape`` (rows, columns) and ``bounds_latlon`` (south, west, north, east) the extent.
    Raises :class:`InputError` naming the file when it cannot be read, is not a raster, has
    no CRS, more than one band, or units other than metres (degrees for a geographic CRS).
    """

    path: str
    crs: str
    resolution_m: float

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", NotGeoreferencedWarning)
                with rasterio.open(self.path) as ds:
                    self._read(ds)
        except RasterioError as exc:
            raise InputError(f"cannot read the DEM: {exc}", file=self.path) from None
        except MemoryError:
            raise InputError("the DEM does not fit in memory", file=self.path) from None
        self._planes: dict[str, _PlaneMap] = {}
        self._from_wgs84 = pyproj.Transformer.from_crs(_WGS84, self._crs, always_xy=True)
        self._to_wgs84 = pyproj.Transformer.from_crs(self._crs, _WGS84, always_xy=True)
        self.resolution_m = self._cell_sides_m(self.shape[1] / 2.0, self.shape[0] / 2.0)
        self.bounds_latlon = self._latlon_bounds()

    # -- reading -------------------------------------------------------------------------

    def _fail(self, message: str) -> InputError:
        return InputError(message, file=self.path)

    def _read(self, ds: Any) -> None:
        if ds.count != 1:
            raise self._fail(f"a DEM must have one band (heights), this raster has {ds.count}")
        if ds.crs is None:
            extra = " (ground control points are not supported)" if ds.gcps[0] else ""
            raise self._fail(f"the raster has no CRS{extra}: cannot place it on the ground")
        try:
            crs = pyproj.CRS.from_wkt(ds.crs.to_wkt())
        except CRSError as exc:
            raise self._fail(f"unknown CRS of the raster: {exc}") from None
        self._check_units(crs, ds.units[0] if ds.units else None)
        self._crs = crs
        self.crs = crs.to_string() if crs.to_epsg() is not None else crs.to_wkt()
        self._geographic = bool(crs.is_geographic)
        t = ds.transform
        if t.is_degenerate:
            raise self._fail("the raster's geotransform is degenerate (zero cell size)")
        self._transform: Affine = t
        self._inverse: Affine = ~t
        self.shape = (int(ds.height), int(ds.width))
        raw = ds.read(1)
        flags = ds.mask_flag_enums[0]
        if MaskFlags.all_valid in flags:
            bad = None
        elif MaskFlags.nodata in flags and ds.nodata is not None:
            bad = _is_nodata(raw, float(ds.nodata))
        else:
            bad = ds.read_masks(1) == 0
        z = raw if raw.dtype == np.float64 else raw.astype(np.float32, copy=False)
        if not z.flags.writeable:
            z = z.copy()
        if bad is not None:
            z[bad] = np.nan
        z[~np.isfinite(z)] = np.nan
        self._z = z
        self._n_valid = int(np.count_nonzero(~np.isnan(z)))
        if self._n_valid == 0:
            raise self._fail("the DEM has no valid cell (all nodata)")

    def _check_units(self, crs: pyproj.CRS, band_unit: str | None) -> None:
        if band_unit and not _is_metre(band_unit):
            raise self._fail(f"the heights are in {band_unit!r}: a DEM must be in metres")
        axes = crs.axis_info
        vertical = [a for a in axes if a.direction.lower() in ("up", "down")]
        for a in vertical:
            if not _is_metre(a.unit_name):
                raise self._fail(f"the vertical CRS is in {a.unit_name!r}: a DEM must be in "
                                 f"metres")
        horizontal = [a for a in axes if a not in vertical][:2]
        if crs.is_geographic:
            if not all((a.unit_name or "").lower().startswith("degree") for a in horizontal):
                raise self._fail(f"the geographic CRS ({crs.name}) is not in degrees")
        elif crs.is_projected:
            if not all(_is_metre(a.unit_name) for a in horizontal):
                units = sorted({a.unit_name for a in horizontal})
                raise self._fail(f"the CRS ({crs.name}) is in {', '.join(units)}: a DEM must "
                                 f"be in metres (or degrees for a geographic CRS)")
        else:
            raise self._fail(f"the CRS ({crs.name}) is neither projected nor geographic")

    def _cell_sides_m(self, col: float, row: float) -> float:
        """The smaller side (metres) of the cell at pixel ``(col, row)``."""
        t = self._transform
        if not self._geographic:
            return float(min(math.hypot(t.a, t.d), math.hypot(t.b, t.e)))
        geod = self._crs.get_geod() or pyproj.Geod(ellps="WGS84")
        x, y = _affine(t, np.array([col, col + 1.0, col]), np.array([row, row, row + 1.0]))
        lon, lat = self._to_wgs84.transform(x, y)
        _, _, d = geod.inv([lon[0], lon[0]], [lat[0], lat[0]], lon[1:], lat[1:])
        return float(min(d))

    def _latlon_bounds(self) -> tuple[float, float, float, float]:
        h, w = self.shape
        s = np.linspace(0.0, 1.0, 33)
        cols = np.concatenate([s * w, np.full(33, w), s[::-1] * w, np.zeros(33)])
        rows = np.concatenate([np.zeros(33), s * h, np.full(33, h), s[::-1] * h])
        x, y = _affine(self._transform, cols, rows)
        lon, lat = self._to_wgs84.transform(x, y, errcheck=False)
        lon, lat = np.asarray(lon, float), np.asarray(lat, float)
        return (float(np.nanmin(lat)), float(np.nanmin(lon)),
                float(np.nanmax(lat)), float(np.nanmax(lon)))

    # -- coordinates ---------------------------------------------------------------------

    def _plane(self, projection: Any) -> _PlaneMap:
        """The map plane <-> DEM CRS of ``projection``, cached per plane CRS."""
        key = str(projection.crs)
        if key not in self._planes:
            self._planes[key] = _PlaneMap(projection, self._crs, self._wrap)
        return self._planes[key]

    def _wrap(self, x: np.ndarray) -> np.ndarray:
        """Longitudes of a geographic DEM within 180 degrees of its centre (0..360 DEMs)."""
        if not self._geographic:
            return x
        h, w = self.shape
        cx = float(_affine(self._transform, np.array(w / 2.0), np.array(h / 2.0))[0])
        return (x - cx + 180.0) % 360.0 - 180.0 + cx

    def _from_plane(self, x: np.ndarray, y: np.ndarray, projection: Any
                    ) -> tuple[np.ndarray, np.ndarray]:
        return self._plane(projection).forward(x, y)

    def _pixel(self, X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """DEM CRS -> fractional (column, row) with 0 at the raster's outer corner."""
        inv = self._inverse
        return inv.a * X + inv.b * Y + inv.c, inv.d * X + inv.e * Y + inv.f

    # -- sampling ------------------------------------------------------------------------

    def _bilinear(self, col: np.ndarray, row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ground, outside) at fractional pixel (col, row); NaN ground: nodata in the stencil."""
        h, w = self.shape
        outside = ~((col >= 0.0) & (col <= w) & (row >= 0.0) & (row <= h))
        cf = np.clip(np.where(outside, 0.5, col) - 0.5, 0.0, w - 1.0)
        rf = np.clip(np.where(outside, 0.5, row) - 0.5, 0.0, h - 1.0)
        i0 = np.minimum(cf.astype(np.intp), max(w - 2, 0))
        j0 = np.minimum(rf.astype(np.intp), max(h - 2, 0))
        fx, fy = cf - i0, rf - j0
        i1 = np.minimum(i0 + 1, w - 1)
        j1 = np.minimum(j0 + 1, h - 1)
        z = self._z
        z00 = z[j0, i0].astype(np.float64)
        z01 = z[j0, i1].astype(np.float64)
        z10 = z[j1, i0].astype(np.float64)
        z11 = z[j1, i1].astype(np.float64)
        top = z00 + fx * (z01 - z00)
        bottom = z10 + fx * (z11 - z10)
        v = top + fy * (bottom - top)
        v[outside] = np.nan
        return v, outside

    def _sample_dem_crs(self, X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        col, row = self._pixel(X, Y)
        return self._bilinear(col, row)

    def _raise_bad(self, v: np.ndarray, outside: np.ndarray, label: Any,
                   latlon: Any) -> None:
        """Raise for the first point outside or on nodata; ``label(i)`` names it."""
        bad = np.flatnonzero(np.isnan(v))
        if bad.size == 0:
            return
        i = int(bad[0])
        lat, lon = latlon(i)
        where = f"({lat:.6f}, {lon:.6f})" if np.isfinite(lat) and np.isfinite(lon) else ""
        s, w, n, e = self.bounds_latlon
        if outside[i]:
            msg = (f"{label(i)} {where} is outside the DEM (it covers latitudes "
                   f"{s:.5f}..{n:.5f}, longitudes {w:.5f}..{e:.5f})")
        else:
            msg = (f"{label(i)} {where} is on or next to a nodata cell of the DEM: its ground "
                   f"elevation is unknown")
        raise InputError(" ".join(msg.split()), file=self.path)

    @staticmethod
    def _labeller(what: str | Sequence[str], n: int) -> Any:
        if isinstance(what, str):
            return (lambda i: what) if n == 1 else (lambda i: f"{what} (point {i})")
        names = list(what)
        if len(names) != n:
            raise InputError(f"{len(names)} names for {n} points")
        return lambda i: names[i]

    @staticmethod
    def _coords(a: Any, b: Any, names: str) -> tuple[np.ndarray, np.ndarray]:
        try:
            x, y = np.broadcast_arrays(np.asarray(a, dtype=np.float64),
                                       np.asarray(b, dtype=np.float64))
        except (TypeError, ValueError) as exc:
            raise InputError(f"{names}: expected numbers of the same shape ({exc})") from None
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise InputError(f"{names}: coordinates must be finite")
        return x, y

    def sample_latlon(self, lat: Any, lon: Any, *, what: str | Sequence[str] = "point"
                      ) -> np.ndarray:
        """Ground AMSL (metres) at WGS84 ``lat``/``lon`` (degrees, arrays broadcast).

        Bilinear between cell centres. Raises :class:`InputError` naming the file and
        ``what`` (one name, or one per point) for a point outside the DEM or on nodata.
        Returns an array of the broadcast shape (0-d for scalars).
        """
        la, lo = self._coords(lat, lon, "lat/lon")
        with np.errstate(all="ignore"):
            X, Y = self._from_wgs84.transform(lo.ravel(), la.ravel(), errcheck=False)
        v, outside = self._sample_dem_crs(self._wrap(np.asarray(X, float)), np.asarray(Y, float))
        self._raise_bad(v, outside, self._labeller(what, v.size),
                        lambda i: (la.ravel()[i], lo.ravel()[i]))
        return v.reshape(la.shape)

    def sample_xy(self, x: Any, y: Any, projection: Any, *,
                  what: str | Sequence[str] = "point") -> np.ndarray:
        """Ground AMSL (metres) at plane coordinates ``x``/``y`` of ``projection``.

        The same as :meth:`sample_latlon` (same errors), with one transformation from the
        plane's CRS to the DEM's.
        """
        xx, yy = self._coords(x, y, "x/y")
        fx, fy = xx.ravel(), yy.ravel()
        v, outside = self._sample_dem_crs(*self._from_plane(fx, fy, projection))
        self._raise_bad(v, outside, self._labeller(what, v.size),
                        lambda i: _latlon_of(projection, float(fx[i]), float(fy[i])))
        return v.reshape(xx.shape)

    # -- along a path --------------------------------------------------------------------

    def profile(self, path_xy: Any, projection: Any
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The ground along a polyline of plane coordinates: ``(s_m, xy, ground_amsl_m)``.

        Samples every vertex and points at most ``resolution_m / 2`` apart between them, plus
        the point of highest ground of each step where that lies inside the step (the bilinear
        ground along a straight line is quadratic within a cell, so its maximum can fall
        between samples): the profile's maximum is the path's highest ground. ``s_m`` is the
        distance along the path in plane metres. Raises :class:`InputError` naming "the
        flight path at <s> m" where the path leaves the DEM or passes over nodata.
        """
        p = np.asarray(path_xy, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] == 0:
            raise InputError(f"a path must be (k >= 1, 2) plane coordinates, got shape "
                             f"{p.shape}")
        if not np.all(np.isfinite(p)):
            raise InputError("the flight path's coordinates must be finite")
        seg = np.diff(p, axis=0)
        length = np.hypot(seg[:, 0], seg[:, 1])
        start = np.concatenate([[0.0], np.cumsum(length)])
        step = _PROFILE_STEP * self.resolution_m
        m = np.maximum(1, np.ceil(length / step)).astype(np.intp)
        which = np.repeat(np.arange(seg.shape[0]), m)
        first = np.concatenate([[0], np.cumsum(m)[:-1]]) if m.size else np.zeros(0, np.intp)
        t = (np.arange(which.size) - np.repeat(first, m)) / np.repeat(m, m)
        xy = np.concatenate([p[which] + t[:, None] * seg[which], p[-1:]])
        s = np.concatenate([start[which] + t * length[which], start[-1:]])

        def at(k: int) -> tuple[float, float]:
            return _latlon_of(projection, float(xy[k, 0]), float(xy[k, 1]))

        X, Y = self._from_plane(xy[:, 0], xy[:, 1], projection)
        col, row = self._pixel(X, Y)
        g, outside = self._bilinear(col, row)
        self._raise_bad(g, outside, lambda k: f"the flight path at {s[k]:.0f} m", at)
        if xy.shape[0] > 1:
            try:
                ta, ok = self._step_maxima(col, row, g)
            except _PathNodata as exc:
                j, f = exc.step, exc.t
                where = xy[j] + f * (xy[j + 1] - xy[j])
                sk = s[j] + f * (s[j + 1] - s[j])
                self._raise_bad(np.array([np.nan]), np.array([False]),
                                lambda _: f"the flight path at {sk:.0f} m",
                                lambda _: _latlon_of(projection, float(where[0]), float(where[1])))
                raise  # not reached
            if ta.size:
                kk = np.flatnonzero(ok)
                tk = ta[ok]
                new_xy = xy[kk] + tk[:, None] * (xy[kk + 1] - xy[kk])
                new_s = s[kk] + tk * (s[kk + 1] - s[kk])
                NX, NY = self._from_plane(new_xy[:, 0], new_xy[:, 1], projection)
                ng, nout = self._sample_dem_crs(NX, NY)
                if np.any(np.isnan(ng)):  # only by the transformation's rounding at an edge
                    ng = np.where(np.isnan(ng), -np.inf, ng)
                order = np.argsort(np.concatenate([np.arange(s.size), kk + tk]), kind="stable")
                xy = np.concatenate([xy, new_xy])[order]
                s = np.concatenate([s, new_s])[order]
                g = np.concatenate([g, ng])[order]
                keep = np.isfinite(g)
                xy, s, g = xy[keep], s[keep], g[keep]
        return s, xy, g

    def _step_maxima(self, col: np.ndarray, row: np.ndarray, g: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
        """Per step between consecutive samples: the fraction of its highest point, and
        whether that point is higher than both ends (else it need not be sampled).

        A step is short (half a cell), so it is taken as straight in pixel space; it is cut
        where it crosses a row or column of cell centres (where the bilinear stencil changes)
        and the ground along each piece is the quadratic through its ends and middle. Raises
        for a piece over nodata that the samples at the ends did not see.
        """
        ca, cb, ra, rb = col[:-1] - 0.5, col[1:] - 0.5, row[:-1] - 0.5, row[1:] - 0.5
        cuts = [np.zeros_like(ca), np.ones_like(ca)]
        for a, b in ((ca, cb), (ra, rb)):
            lo, hi, d = np.minimum(a, b), np.maximum(a, b), b - a
            base = np.floor(lo)
            for j in (1.0, 2.0):
                k = base + j
                inside = (k > lo) & (k < hi)
                with np.errstate(all="ignore"):
                    cuts.append(np.where(inside, (k - a) / np.where(d == 0, 1.0, d), np.nan))
        tc = np.sort(np.stack(cuts, axis=1), axis=1)  # NaN (no cut) last
        t0, t1 = tc[:, :-1], tc[:, 1:]
        valid = np.isfinite(t0) & np.isfinite(t1) & (t1 > t0)
        tm = 0.5 * (t0 + t1)

        def ground(tt: np.ndarray) -> np.ndarray:
            tt = np.where(np.isfinite(tt), tt, 0.0)
            c = ca[:, None] + tt * (cb - ca)[:, None] + 0.5
            r = ra[:, None] + tt * (rb - ra)[:, None] + 0.5
            return self._bilinear(c, r)[0]

        f0, fm, f1 = ground(t0), ground(tm), ground(t1)
        if np.any(valid & np.isnan(fm)):
            i, j = np.argwhere(valid & np.isnan(fm))[0]
            raise _PathNodata(int(i), float(tm[i, j]))
        B = 4.0 * fm - 3.0 * f0 - f1
        C = 2.0 * (f0 + f1) - 4.0 * fm
        with np.errstate(all="ignore"):
            tau = -B / (2.0 * C)
            interior = valid & (C < 0) & (tau > 0.0) & (tau < 1.0)
            tv = np.where(interior, t0 + tau * (t1 - t0), np.nan)
            fv = np.where(interior, f0 + B * tau + C * tau * tau, -np.inf)
        fc = np.where(valid, f1, -np.inf)  # the cuts (and the step's end)
        cand_t = np.concatenate([tv, t1], axis=1)
        cand_f = np.concatenate([fv, fc], axis=1)
        best = np.argmax(cand_f, axis=1)
        rows_ = np.arange(best.size)
        bt, bf = cand_t[rows_, best], cand_f[rows_, best]
        ends = np.maximum(g[:-1], g[1:])
        ok = np.isfinite(bt) & (bt > 0.0) & (bt < 1.0) & (bf > ends + 1e-9)
        return np.where(ok, bt, 0.0), ok

    def max_ground(self, path_xy: Any, projection: Any) -> tuple[float, float, np.ndarray]:
        """The highest ground along a polyline: ``(ground_amsl_m, s_m, xy)`` (the first one).

        Exact for the bilinear surface (see :meth:`profile`); the same errors.
        """
        s, xy, g = self.profile(path_xy, projection)
        k = int(np.argmax(g))
        return float(g[k]), float(s[k]), xy[k].copy()

    # -- areas above a level -------------------------------------------------------------

    def obstacles(self, level_amsl_m: float, projection: Any,
                  bounds_xy: tuple[float, float, float, float], *,
                  nodata_is_obstacle: bool = True) -> list[np.ndarray]:
        """The areas inside ``bounds_xy`` (x0, y0, x1, y1, plane) where the ground is above
        ``level_amsl_m``, as open counter-clockwise rings ``(k, 2)`` in plane coordinates.

        Conservative: every point inside the bounds whose bilinear ground exceeds the level
        lies inside a ring. Such a point has a cell above the level in its bilinear stencil,
        within half a cell of that cell's square in each axis; the cells above and their
        eight neighbours (reaching a cell out, a cell diagonal at the corners) are traced with
        rasterio, reprojected vertex by vertex (edges of 4 cells at most), simplified with a
        tolerance of 0.3 cell and clipped to the bounds; holes are filled. Nodata cells
        (where sampling raises) are obstacles too unless ``nodata_is_obstacle`` is False;
        the bounds' part outside the DEM is not (a leg there fails :meth:`profile`).
        """
        x0, y0, x1, y1 = (float(v) for v in bounds_xy)
        if not (all(math.isfinite(v) for v in (x0, y0, x1, y1)) and x1 > x0 and y1 > y0):
            raise InputError(f"bounds must be finite (x0, y0, x1, y1) with x0 < x1 and "
                             f"y0 < y1, got {tuple(bounds_xy)}")
        level = float(level_amsl_m)
        if not math.isfinite(level):
            raise InputError(f"the level must be a finite number, got {level_amsl_m}")
        u = np.linspace(0.0, 1.0, 65)
        bx = np.concatenate([x0 + u * (x1 - x0), np.full(65, x1), x1 - u * (x1 - x0),
                             np.full(65, x0)])
        by = np.concatenate([np.full(65, y0), y0 + u * (y1 - y0), np.full(65, y1),
                             y1 - u * (y1 - y0)])
        col, row = self._pixel(*self._from_plane(bx, by, projection))
        if not (np.all(np.isfinite(col)) and np.all(np.isfinite(row))):
            raise InputError("the bounds cannot be transformed to the DEM's CRS", file=self.path)
        h, w = self.shape
        c0 = max(int(np.floor(col.min())) - _PAD_CELLS, 0)
        c1 = min(int(np.ceil(col.max())) + _PAD_CELLS, w)
        r0 = max(int(np.floor(row.min())) - _PAD_CELLS, 0)
        r1 = min(int(np.ceil(row.max())) + _PAD_CELLS, h)
        if c0 >= c1 or r0 >= r1:
            return []
        sub = self._z[r0:r1, c0:c1]
        with np.errstate(invalid="ignore"):
            mask = sub > level
        if nodata_is_obstacle:
            mask |= np.isnan(sub)
        if not mask.any():
            return []
        grown = mask
        for _ in range(_DILATE_CELLS):
            grown = _dilate(grown)
        plane_map = self._plane(projection)
        t = self._transform

        def to_plane(c: np.ndarray) -> np.ndarray:
            return np.column_stack(plane_map.backward(*_affine(t, c[:, 0], c[:, 1])))

        side = min(self._cell_sides_m(c, r) for c in (c0, c1) for r in (r0, r1))
        tolerance = _SIMPLIFY_CELLS * min(side, self.resolution_m)
        cells = [shapely.Polygon(geom["coordinates"][0])  # the exterior: holes filled
                 for geom, _ in rasterio.features.shapes(
                     grown.view(np.uint8), mask=grown, connectivity=4,
                     transform=Affine.translation(c0, r0))]
        pieces = shapely.segmentize(np.asarray(cells, dtype=object), _SEGMENT_CELLS)
        pieces = shapely.transform(pieces, to_plane)
        pieces = shapely.simplify(pieces, tolerance, preserve_topology=True)
        plane = shapely.MultiPolygon(_merge(list(pieces)))
        clipped = shapely.intersection(plane, shapely.box(x0, y0, x1, y1))
        rings = []
        for q in _parts(clipped):
            q = shapely.Polygon(q.exterior)
            if q.area > 0.0:
                q = shapely.geometry.polygon.orient(q, 1.0)
                rings.append(np.asarray(q.exterior.coords, dtype=np.float64)[:-1].copy())
        return rings


class _PlaneMap:
    """Plane coordinates of a projection <-> the DEM's CRS: one pyproj transformer each way
    (none for the same CRS), or through WGS84 with the projection's own ``to_latlon`` and
    ``to_xy`` when pyproj cannot read its ``crs``."""

    def __init__(self, projection: Any, dem_crs: pyproj.CRS, wrap: Any) -> None:
        self._projection, self._wrap = projection, wrap
        self._fwd: pyproj.Transformer | None = None
        self._inv: pyproj.Transformer | None = None
        try:
            src = pyproj.CRS.from_user_input(projection.crs)
        except (CRSError, TypeError, ValueError):
            self._via_latlon = True
            self._fwd = pyproj.Transformer.from_crs(_WGS84, dem_crs, always_xy=True)
            self._inv = pyproj.Transformer.from_crs(dem_crs, _WGS84, always_xy=True)
            return
        self._via_latlon = False
        if src != dem_crs:
            self._fwd = pyproj.Transformer.from_crs(src, dem_crs, always_xy=True)
            self._inv = pyproj.Transformer.from_crs(dem_crs, src, always_xy=True)

    def forward(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Plane -> DEM CRS (non-finite where the transformation fails)."""
        if self._via_latlon:
            lat, lon = self._projection.to_latlon(x, y)
            x, y = np.asarray(lon, float), np.asarray(lat, float)
        if self._fwd is None:
            return x, y
        with np.errstate(all="ignore"):
            X, Y = self._fwd.transform(x, y, errcheck=False)
        return self._wrap(np.asarray(X, float)), np.asarray(Y, float)

    def backward(self, X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """DEM CRS -> plane."""
        if self._inv is not None:
            with np.errstate(all="ignore"):
                X, Y = self._inv.transform(X, Y, errcheck=False)
            X, Y = np.asarray(X, float), np.asarray(Y, float)
        if self._via_latlon:
            x, y = self._projection.to_xy(Y, X)
            return np.asarray(x, float), np.asarray(y, float)
        return X, Y


class _PathNodata(Exception):
    """A step of a profile whose middle is over nodata: step index and fraction."""

    def __init__(self, step: int, t: float) -> None:
        super().__init__(step, t)
        self.step, self.t = step, t


def _merge(polygons: list[Any]) -> list[Any]:
    """Disjoint polygons without holes covering ``polygons``: the overlapping ones (simplified
    apart, neighbours may overlap) united, then those inside another's filled hole dropped."""
    polygons = [q for q in polygons if not q.is_empty]
    if len(polygons) < 2:
        return [shapely.Polygon(q.exterior) for q in polygons]
    a, b = shapely.STRtree(polygons).query(polygons, predicate="intersects")
    parent = list(range(len(polygons)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, j in zip(a.tolist(), b.tolist()):
        ri, rj = root(i), root(j)
        if ri != rj:
            parent[max(ri, rj)] = min(ri, rj)
    groups: dict[int, list[Any]] = {}
    for i, q in enumerate(polygons):
        groups.setdefault(root(i), []).append(q)
    merged = [shapely.Polygon(p.exterior) for g in groups.values()
              for p in _parts(g[0] if len(g) == 1 else shapely.union_all(g))]
    a, b = shapely.STRtree(merged).query(merged, predicate="contains_properly")
    inner = set(b[a != b].tolist())
    return [q for i, q in enumerate(merged) if i not in inner]


def _dilate(mask: np.ndarray) -> np.ndarray:
    """The cells of ``mask`` and their eight neighbours."""
    out = mask.copy()
    out[1:, :] |= mask[:-1, :]
    out[:-1, :] |= mask[1:, :]
    rows = out.copy()
    out[:, 1:] |= rows[:, :-1]
    out[:, :-1] |= rows[:, 1:]
    return out


def _affine(t: Affine, cols: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The geotransform applied to arrays of (column, row)."""
    return t.a * cols + t.b * rows + t.c, t.d * cols + t.e * rows + t.f


def _parts(geom: Any) -> list[Any]:
    """The polygons of a (multi)polygon or collection."""
    if geom is None or geom.is_empty:
        return []
    if isinstance(geom, shapely.Polygon):
        return [geom]
    return [q for g in getattr(geom, "geoms", []) for q in _parts(g)]


def _latlon_of(projection: Any, x: float, y: float) -> tuple[float, float]:
    """(lat, lon) of a plane point for messages; NaN when the projection cannot say."""
    try:
        lat, lon = projection.to_latlon(x, y)
        return float(lat), float(lon)
    except Exception:  # only a message depends on it
        return float("nan"), float("nan")
