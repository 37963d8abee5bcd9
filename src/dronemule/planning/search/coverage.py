"""Which disks a polyline serves, for the route search, with a uniform grid (10^5 disks).

Each disk is registered in every grid cell that its bounding box overlaps; a segment only
visits the cells it passes through (column by column), so a check costs O(segments x local
density) instead of O(segments x disks). The search's moves decide with the core's stricter
:func:`dronemule.planning.core.geometry.seg_covers`; :func:`uncovered_disks`, the search's last
check, with the final predicate :func:`dronemule.planning.core.geometry.serves`. A grid walk can
only miss a disk, never invent one, so both stay sound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..core.geometry import COVER_TOL, seg_covers, serves


@dataclass(frozen=True)
class Grid:
    """Cells of side ``cs`` from ``(x0, y0)``, ``nx`` by ``ny``; the disks of cell ``c`` are
    ``items[start[c]:start[c + 1]]``."""

    x0: float
    y0: float
    cs: float
    nx: int
    ny: int
    start: np.ndarray  # (nx*ny+1,) int64
    items: np.ndarray  # disk ids


@njit(cache=True)
def _cell(v: float, v0: float, cs: float, n: int) -> int:
    """Index of the cell (clamped to 0 .. n - 1) that coordinate v falls in."""
    return max(0, min(n - 1, int(math.floor((v - v0) / cs))))


@njit(cache=True)
def _bbox_cells(centers, radii, d, x0, y0, cs, nx, ny):
    """Cell ranges (ix0, ix1, iy0, iy1) of disk d's bounding box."""
    cx = centers[d, 0]
    cy = centers[d, 1]
    r = radii[d]
    return (_cell(cx - r, x0, cs, nx), _cell(cx + r, x0, cs, nx),
            _cell(cy - r, y0, cs, ny), _cell(cy + r, y0, cs, ny))


@njit(cache=True)
def _count_cells(centers, radii, x0, y0, cs, nx, ny):
    tot = 0
    for d in range(centers.shape[0]):
        ix0, ix1, iy0, iy1 = _bbox_cells(centers, radii, d, x0, y0, cs, nx, ny)
        tot += (ix1 - ix0 + 1) * (iy1 - iy0 + 1)
    return tot


@njit(cache=True)
def _fill(centers, radii, x0, y0, cs, nx, ny):
    counts = np.zeros(nx * ny + 1, np.int64)
    for d in range(centers.shape[0]):
        ix0, ix1, iy0, iy1 = _bbox_cells(centers, radii, d, x0, y0, cs, nx, ny)
        for ix in range(ix0, ix1 + 1):
            for iy in range(iy0, iy1 + 1):
                counts[iy * nx + ix + 1] += 1
    start = np.cumsum(counts)
    fillp = start[:-1].copy()
    items = np.empty(start[-1], np.int64)
    for d in range(centers.shape[0]):
        ix0, ix1, iy0, iy1 = _bbox_cells(centers, radii, d, x0, y0, cs, nx, ny)
        for ix in range(ix0, ix1 + 1):
            for iy in range(iy0, iy1 + 1):
                c = iy * nx + ix
                items[fillp[c]] = d
                fillp[c] += 1
    return start, items


def build_grid(centers: np.ndarray, radii: np.ndarray) -> Grid:
    """The grid of the disks: cells about two median radii wide, at most ~16 entries a disk."""
    centers = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    n = centers.shape[0]
    if n == 0:
        return Grid(0.0, 0.0, 1.0, 1, 1, np.zeros(2, np.int64), np.zeros(0, np.int64))
    lo = (centers - radii[:, None]).min(axis=0)
    hi = (centers + radii[:, None]).max(axis=0)
    span = np.maximum(hi - lo, 1e-12)
    area = float(span[0] * span[1])
    cs = max(2.0 * float(np.median(radii)), math.sqrt(area / n), float(span.max()) / 2048.0, 1e-12)
    while True:
        nx = int(span[0] / cs) + 1
        ny = int(span[1] / cs) + 1
        tot = _count_cells(centers, radii, float(lo[0]), float(lo[1]), cs, nx, ny)
        if tot <= 16 * n + 100000 or (nx == 1 and ny == 1):
            break
        cs *= 1.5
    start, items = _fill(centers, radii, float(lo[0]), float(lo[1]), cs, nx, ny)
    return Grid(float(lo[0]), float(lo[1]), cs, nx, ny, start, items)


@njit(cache=True)
def _walk(ax, ay, bx, by, centers, radii, x0, y0, cs, nx, ny, gstart, gitems, mark, stamp,
          out, nout, final):
    """Mark with stamp (and append to out[nout:]) the disks not yet marked that segment ab
    serves: by :func:`serves` when final, else by the search's :func:`seg_covers`."""
    minx = min(ax, bx)
    maxx = max(ax, bx)
    ix0 = _cell(minx, x0, cs, nx)
    ix1 = _cell(maxx, x0, cs, nx)
    dxab = bx - ax
    for ix in range(ix0, ix1 + 1):
        xl = max(minx, x0 + ix * cs)
        xr = min(maxx, x0 + (ix + 1) * cs)
        if ix == 0:
            xl = minx
        if ix == nx - 1:
            xr = maxx
        if abs(dxab) > 1e-300 and xr >= xl:
            ya = ay + (xl - ax) * (by - ay) / dxab
            yb = ay + (xr - ax) * (by - ay) / dxab
            ylo = min(ya, yb)
            yhi = max(ya, yb)
        else:
            ylo = min(ay, by)
            yhi = max(ay, by)
        for iy in range(_cell(ylo, y0, cs, ny), _cell(yhi, y0, cs, ny) + 1):
            c = iy * nx + ix
            for k in range(gstart[c], gstart[c + 1]):
                d = gitems[k]
                if mark[d] == stamp:
                    continue
                cx = centers[d, 0]
                cy = centers[d, 1]
                if final:
                    ok = serves(ax, ay, bx, by, cx, cy, radii[d])
                else:
                    ok = seg_covers(ax, ay, bx, by, cx, cy, radii[d])
                if ok:
                    mark[d] = stamp
                    if nout < out.shape[0]:
                        out[nout] = d
                    nout += 1
    return nout


@njit(cache=True)
def collect_segment(ax: float, ay: float, bx: float, by: float, centers: np.ndarray,
                    radii: np.ndarray, x0: float, y0: float, cs: float, nx: int, ny: int,
                    gstart: np.ndarray, gitems: np.ndarray, mark: np.ndarray, stamp: int,
                    out: np.ndarray, nout: int) -> int:
    """Append to out[nout:] every disk served by segment ab (the search's predicate) not yet
    marked with stamp, marking it; returns the new count (may exceed len(out): overflow)."""
    return _walk(ax, ay, bx, by, centers, radii, x0, y0, cs, nx, ny, gstart, gitems, mark,
                 stamp, out, nout, False)


@njit(cache=True)
def _unmarked(P, m, centers, radii, x0, y0, cs, nx, ny, gstart, gitems, mark, stamp, final):
    """Disks no segment of P[0..m+1] serves (mark is scratch, stamp a fresh value)."""
    none = np.empty(0, dtype=np.int64)
    for j in range(m + 1):
        _walk(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], centers, radii, x0, y0, cs, nx, ny,
              gstart, gitems, mark, stamp, none, 0, final)
    cnt = 0
    for d in range(centers.shape[0]):
        if mark[d] != stamp:
            cnt += 1
    out = np.empty(cnt, np.int64)
    cnt = 0
    for d in range(centers.shape[0]):
        if mark[d] != stamp:
            out[cnt] = d
            cnt += 1
    return out


@njit(cache=True)
def find_uncovered(P: np.ndarray, m: int, centers: np.ndarray, radii: np.ndarray, x0: float,
                   y0: float, cs: float, nx: int, ny: int, gstart: np.ndarray,
                   gitems: np.ndarray, mark: np.ndarray, stamp: int) -> np.ndarray:
    """Disks the polyline P[0..m+1] does not serve by the search's predicate."""
    return _unmarked(P, m, centers, radii, x0, y0, cs, nx, ny, gstart, gitems, mark, stamp,
                     False)


def uncovered_disks(path: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                    rel: float | None = None, grid: Grid | None = None) -> np.ndarray:
    """Indices of the disks that the polyline ``path`` (K, 2) does not serve (final predicate).

    ``rel`` is deprecated: the tolerance is the core's ``COVER_TOL``, the only value accepted.
    """
    if rel is not None and rel != COVER_TOL:
        raise ValueError(f"the coverage tolerance is COVER_TOL = {COVER_TOL}, not {rel}")
    centers = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    if centers.shape[0] == 0:
        return np.zeros(0, np.int64)
    path = np.ascontiguousarray(path, dtype=np.float64).reshape(-1, 2)
    if path.shape[0] == 1:
        path = np.vstack([path, path])
    g = grid if grid is not None else build_grid(centers, radii)
    mark = np.zeros(centers.shape[0], dtype=np.int64)
    return _unmarked(path, path.shape[0] - 2, centers, radii, g.x0, g.y0, g.cs, g.nx, g.ny,
                     g.start, g.items, mark, 1, True)
