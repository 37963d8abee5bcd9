"""Which disks a polyline serves, with a uniform grid so that it scales to 10^5 disks.

Each disk is registered in every grid cell that its bounding box overlaps; a segment only
visits the cells it passes through (column by column), so a check costs O(segments x local
density) instead of O(segments x disks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..geometry import COVER_EPS2, seg_d2


@dataclass(frozen=True)
class Grid:
    x0: float
    y0: float
    cs: float
    nx: int
    ny: int
    start: np.ndarray  # (nx*ny+1,) int64
    items: np.ndarray  # disk ids


@njit(cache=True)
def _count_cells(centers, radii, x0, y0, cs, nx, ny):
    tot = 0
    for d in range(centers.shape[0]):
        ix0 = max(0, min(nx - 1, int(math.floor((centers[d, 0] - radii[d] - x0) / cs))))
        ix1 = max(0, min(nx - 1, int(math.floor((centers[d, 0] + radii[d] - x0) / cs))))
        iy0 = max(0, min(ny - 1, int(math.floor((centers[d, 1] - radii[d] - y0) / cs))))
        iy1 = max(0, min(ny - 1, int(math.floor((centers[d, 1] + radii[d] - y0) / cs))))
        tot += (ix1 - ix0 + 1) * (iy1 - iy0 + 1)
    return tot


@njit(cache=True)
def _fill(centers, radii, x0, y0, cs, nx, ny):
    counts = np.zeros(nx * ny + 1, np.int64)
    for d in range(centers.shape[0]):
        ix0 = max(0, min(nx - 1, int(math.floor((centers[d, 0] - radii[d] - x0) / cs))))
        ix1 = max(0, min(nx - 1, int(math.floor((centers[d, 0] + radii[d] - x0) / cs))))
        iy0 = max(0, min(ny - 1, int(math.floor((centers[d, 1] - radii[d] - y0) / cs))))
        iy1 = max(0, min(ny - 1, int(math.floor((centers[d, 1] + radii[d] - y0) / cs))))
        for ix in range(ix0, ix1 + 1):
            for iy in range(iy0, iy1 + 1):
                counts[iy * nx + ix + 1] += 1
    start = np.cumsum(counts)
    fillp = start[:-1].copy()
    items = np.empty(start[-1], np.int64)
    for d in range(centers.shape[0]):
        ix0 = max(0, min(nx - 1, int(math.floor((centers[d, 0] - radii[d] - x0) / cs))))
        ix1 = max(0, min(nx - 1, int(math.floor((centers[d, 0] + radii[d] - x0) / cs))))
        iy0 = max(0, min(ny - 1, int(math.floor((centers[d, 1] - radii[d] - y0) / cs))))
        iy1 = max(0, min(ny - 1, int(math.floor((centers[d, 1] + radii[d] - y0) / cs))))
        for ix in range(ix0, ix1 + 1):
            for iy in range(iy0, iy1 + 1):
                c = iy * nx + ix
                items[fillp[c]] = d
                fillp[c] += 1
    return start, items


def build_grid(centers: np.ndarray, radii: np.ndarray) -> Grid:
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
def mark_segment(ax, ay, bx, by, centers, radii, x0, y0, cs, nx, ny, gstart, gitems,
                 mark, stamp):
    """Set mark[d] = stamp for every disk d within reach of segment ab."""
    collect_segment(ax, ay, bx, by, centers, radii, x0, y0, cs, nx, ny, gstart, gitems,
                    mark, stamp, np.empty(0, dtype=np.int64), 0)


@njit(cache=True)
def find_uncovered(P, m, centers, radii, x0, y0, cs, nx, ny, gstart, gitems, mark, stamp):
    """Disks not served by the polyline P[0..m+1] (mark is scratch, stamp a fresh value)."""
    for j in range(m + 1):
        mark_segment(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], centers, radii,
                     x0, y0, cs, nx, ny, gstart, gitems, mark, stamp)
    if m == -1:
        pass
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
def _point_marks(px, py, centers, radii, x0, y0, cs, nx, ny, gstart, gitems, mark, stamp):
    mark_segment(px, py, px, py, centers, radii, x0, y0, cs, nx, ny, gstart, gitems, mark, stamp)


@njit(cache=True)
def _max_violation(path, centers, radii, x0, y0, cs, nx, ny, gstart, gitems, rel):
    """Distance of every disk to the polyline, relative excess over r*(1+rel) (<=0 is fine)."""
    n = centers.shape[0]
    best = np.full(n, np.inf)
    for j in range(path.shape[0] - 1):
        ax = path[j, 0]
        ay = path[j, 1]
        bx = path[j + 1, 0]
        by = path[j + 1, 1]
        minx = min(ax, bx)
        maxx = max(ax, bx)
        ix0 = max(0, min(nx - 1, int(math.floor((minx - x0) / cs))))
        ix1 = max(0, min(nx - 1, int(math.floor((maxx - x0) / cs))))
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
            iy0 = max(0, min(ny - 1, int(math.floor((ylo - y0) / cs))))
            iy1 = max(0, min(ny - 1, int(math.floor((yhi - y0) / cs))))
            for iy in range(iy0, iy1 + 1):
                c = iy * nx + ix
                for k in range(gstart[c], gstart[c + 1]):
                    d = gitems[k]
                    v = seg_d2(ax, ay, bx, by, centers[d, 0], centers[d, 1])
                    if v < best[d]:
                        best[d] = v
    return best


def uncovered_disks(path: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                    rel: float = 1e-9, grid: Grid | None = None) -> np.ndarray:
    """Indices of the disks that the polyline ``path`` (K, 2) misses by more than ``rel``*r."""
    centers = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    if centers.shape[0] == 0:
        return np.zeros(0, np.int64)
    path = np.ascontiguousarray(path, dtype=np.float64).reshape(-1, 2)
    if path.shape[0] == 1:
        path = np.vstack([path, path])
    g = grid if grid is not None else build_grid(centers, radii)
    best = _max_violation(path, centers, radii, g.x0, g.y0, g.cs, g.nx, g.ny, g.start, g.items, rel)
    lim = (radii * (1.0 + rel)) ** 2
    return np.flatnonzero(~(best <= lim))


@njit(cache=True)
def collect_segment(ax, ay, bx, by, centers, radii, x0, y0, cs, nx, ny, gstart, gitems,
                    mark, stamp, out, nout):
    """Append to out[nout:] every disk served by segment ab not yet marked with stamp."""
    minx = min(ax, bx)
    maxx = max(ax, bx)
    ix0 = max(0, min(nx - 1, int(math.floor((minx - x0) / cs))))
    ix1 = max(0, min(nx - 1, int(math.floor((maxx - x0) / cs))))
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
        iy0 = max(0, min(ny - 1, int(math.floor((ylo - y0) / cs))))
        iy1 = max(0, min(ny - 1, int(math.floor((yhi - y0) / cs))))
        for iy in range(iy0, iy1 + 1):
            c = iy * nx + ix
            for k in range(gstart[c], gstart[c + 1]):
                d = gitems[k]
                if mark[d] == stamp:
                    continue
                r = radii[d]
                if seg_d2(ax, ay, bx, by, centers[d, 0], centers[d, 1]) <= r * r * (1.0 + COVER_EPS2):
                    mark[d] = stamp
                    if nout < out.shape[0]:
                        out[nout] = d
                    nout += 1
    return nout
