"""The spatial queries of the planners: which disks can these segments reach?

:func:`segment_disk_candidates` is the one numpy/scipy query (a k-d tree) of segments against
disks: for segments ``a[i] b[i]`` and disks ``(centers[j], radii[j])`` it returns the pairs
``(i, j)`` whose distance may be at most ``radii[j]``, a superset that the callers filter with
the exact predicates of :mod:`dronemule.planning.core.geometry`. :func:`nearest_overlapping`
is its bounded cousin for disks against disks: each disk's few nearest overlapping ones, in
memory linear in the disks however many overlap. :class:`Grid` is the one uniform grid of
the numba kernels (cells ``iy * nx + ix``, :func:`cell`, :func:`cell_id`): of disks registered
in every cell their bounding box overlaps (:func:`disk_grid`) or of points (:func:`point_grid`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from .geometry import QUERY_REL, ROUND_REL, seg_d2

__all__ = ["Grid", "cell", "cell_id", "disk_grid", "nearest_overlapping", "point_grid",
           "segment_disk_candidates"]

#: Disks per k-d tree query block of :func:`nearest_overlapping` (bounds its memory).
_BLOCK = 4096


def segment_disk_candidates(a: np.ndarray, b: np.ndarray, centers: np.ndarray,
                            radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``(seg_idx, disk_idx)``, sorted by segment then disk, of every segment
    ``a[i] b[i]`` (K, 2) and disk ``(centers[j], radii[j])`` (N, 2), (N,) within distance
    ``radii[j]`` of each other -- a superset: callers decide each pair exactly.

    The disks go into a uniform grid (:func:`disk_grid`, by the bounding boxes of their radii
    grown by :data:`QUERY_REL` and the rounding term :data:`ROUND_REL`); each segment walks the
    cells it passes through, column by column with a margin, and keeps the disks whose centre
    lies within the grown radius of it. Compiled, in two passes (count, fill): O(K + N +
    pairs) time and memory, whatever the overlap. Zero-length segments are points.
    """
    a, b, c = (np.ascontiguousarray(v, dtype=np.float64).reshape(-1, 2) for v in (a, b, centers))
    r = np.ascontiguousarray(np.broadcast_to(np.asarray(radii, dtype=np.float64), (len(c),)))
    nseg, n = len(a), len(c)
    none = np.zeros(0, np.int64)
    if nseg == 0 or n == 0:
        return none, none
    scale = max(1.0, float(np.max(np.abs(a))), float(np.max(np.abs(b))),
                float(np.max(np.abs(c))))
    reach = np.maximum(r, 0.0) * (1.0 + QUERY_REL) + ROUND_REL * scale
    g = disk_grid(c, reach)
    eps = 4.0 * ROUND_REL * scale
    mark = np.zeros(n, np.int64)
    indptr = np.zeros(nseg + 1, np.int64)
    _segment_pairs(a, b, c, reach, g.x0, g.y0, g.cs, g.nx, g.ny, g.start, g.items, eps, mark,
                   0, indptr, none)
    np.cumsum(indptr, out=indptr)
    disk = np.empty(int(indptr[-1]), np.int64)
    _segment_pairs(a, b, c, reach, g.x0, g.y0, g.cs, g.nx, g.ny, g.start, g.items, eps, mark,
                   nseg, indptr, disk)
    seg = np.repeat(np.arange(nseg, dtype=np.int64), np.diff(indptr))
    return seg, disk


@njit(cache=True, nogil=True)
def _segment_pairs(a, b, c, reach, x0, y0, cs, nx, ny, gstart, gitems, eps, mark, stamp0,
                   indptr, out):
    """The grid walk of :func:`segment_disk_candidates`: with an empty ``out``, each segment's
    count into ``indptr[i + 1]``; else its disks, sorted, into ``out[indptr[i]:]`` (``mark``
    is scratch, stamped ``stamp0 + i + 1`` for segment i)."""
    fill = out.shape[0] > 0
    delta = 1e-7 * cs  # (a column's x-range grows by this: rounding of steep segments)
    for i in range(a.shape[0]):
        stamp = stamp0 + i + 1
        ax, ay, bx, by = a[i, 0], a[i, 1], b[i, 0], b[i, 1]
        minx = min(ax, bx) - eps
        maxx = max(ax, bx) + eps
        dx = bx - ax
        k = indptr[i] if fill else 0
        k0 = k
        for ix in range(cell(minx, x0, cs, nx), cell(maxx, x0, cs, nx) + 1):
            xl = minx if ix == 0 else max(minx, x0 + ix * cs - delta)
            xr = maxx if ix == nx - 1 else min(maxx, x0 + (ix + 1) * cs + delta)
            if dx != 0.0 and xr >= xl:
                tl = min(1.0, max(0.0, (xl - ax) / dx))
                tr = min(1.0, max(0.0, (xr - ax) / dx))
                ya = ay + tl * (by - ay)
                yb = ay + tr * (by - ay)
                ylo = min(ya, yb) - eps
                yhi = max(ya, yb) + eps
            else:
                ylo = min(ay, by) - eps
                yhi = max(ay, by) + eps
            for iy in range(cell(ylo, y0, cs, ny), cell(yhi, y0, cs, ny) + 1):
                q = cell_id(ix, iy, nx)
                for t in range(gstart[q], gstart[q + 1]):
                    d = gitems[t]
                    if mark[d] == stamp:
                        continue
                    mark[d] = stamp
                    rr = reach[d] + eps
                    if seg_d2(ax, ay, bx, by, c[d, 0], c[d, 1]) <= rr * rr:
                        if fill:
                            out[k] = d
                        k += 1
        if fill:
            out[k0:k] = np.sort(out[k0:k])
        else:
            indptr[i + 1] = k


def nearest_overlapping(centers: np.ndarray, radii: np.ndarray, k: int,
                        block: int = 2 * _BLOCK) -> tuple[np.ndarray, np.ndarray]:
    """For each disk i, the other disks j among its ``k`` nearest centres (within
    ``r_i + r_max``, nearest first, ties by index) whose disks overlap its own
    (``|c_i - c_j| <= r_i + r_j``), as CSR arrays ``(indptr, indices)``.

    A k-nearest k-d tree query in blocks of disks: O(N k) memory and O(N k log N) time even
    where every centre lies in hundreds of disks (all pairs within reach would be O(N^2) there).
    """
    c = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)
    r = np.ascontiguousarray(radii, dtype=np.float64).reshape(-1)
    n = r.size
    indptr = np.zeros(n + 1, dtype=np.int64)
    kk = min(int(k) + 1, n)   # the disk itself is its own nearest
    if n < 2 or kk < 2:
        return indptr, np.zeros(0, np.int64)
    reach = r + float(r.max())
    tree = cKDTree(c)
    counts = np.zeros(n, dtype=np.int64)
    parts = []
    for lo in range(0, n, block):
        hi = min(n, lo + block)
        bound = float(reach[lo:hi].max()) * (1.0 + QUERY_REL) + 1e-300
        d, j = tree.query(c[lo:hi], k=kk, distance_upper_bound=bound)
        rows = np.repeat(np.arange(lo, hi, dtype=np.int64), kk)
        j = np.asarray(j, dtype=np.int64).reshape(-1)
        ok = (j < n)
        rows, j = rows[ok], j[ok]
        ok = rows != j
        rows, j = rows[ok], j[ok]
        d = np.hypot(c[j, 0] - c[rows, 0], c[j, 1] - c[rows, 1])
        ok = (d <= reach[rows]) & (d <= r[rows] + r[j])
        rows, j, d = rows[ok], j[ok], d[ok]
        o = np.lexsort((j, d, rows))
        counts[lo:hi] = np.bincount(rows - lo, minlength=hi - lo)
        parts.append(j[o])
    np.cumsum(counts, out=indptr[1:])
    return indptr, np.concatenate(parts)


@dataclass(frozen=True)
class Grid:
    """Cells of side ``cs`` from ``(x0, y0)``, ``nx`` by ``ny``; the items (disk or point ids)
    of cell ``cell_id(ix, iy, nx)`` are ``items[start[c]:start[c + 1]]``."""

    x0: float
    y0: float
    cs: float
    nx: int
    ny: int
    start: np.ndarray  # (nx*ny+1,) int64
    items: np.ndarray  # ids


@njit(cache=True)
def cell(v: float, v0: float, cs: float, n: int) -> int:
    """Index of the cell (clamped to 0 .. n - 1) that coordinate v falls in."""
    return max(0, min(n - 1, int(math.floor((v - v0) / cs))))


@njit(cache=True)
def cell_id(ix: int, iy: int, nx: int) -> int:
    """The one cell order of :class:`Grid`: row by row (``iy``), ``ix`` within a row."""
    return iy * nx + ix


@njit(cache=True)
def _bbox_cells(centers, radii, d, x0, y0, cs, nx, ny):
    """Cell ranges (ix0, ix1, iy0, iy1) of disk d's bounding box."""
    cx = centers[d, 0]
    cy = centers[d, 1]
    r = radii[d]
    return (cell(cx - r, x0, cs, nx), cell(cx + r, x0, cs, nx),
            cell(cy - r, y0, cs, ny), cell(cy + r, y0, cs, ny))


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
                counts[cell_id(ix, iy, nx) + 1] += 1
    start = np.cumsum(counts)
    fillp = start[:-1].copy()
    items = np.empty(start[-1], np.int64)
    for d in range(centers.shape[0]):
        ix0, ix1, iy0, iy1 = _bbox_cells(centers, radii, d, x0, y0, cs, nx, ny)
        for ix in range(ix0, ix1 + 1):
            for iy in range(iy0, iy1 + 1):
                q = cell_id(ix, iy, nx)
                items[fillp[q]] = d
                fillp[q] += 1
    return start, items


def disk_grid(centers: np.ndarray, radii: np.ndarray) -> Grid:
    """The grid of the disks, each in every cell its bounding box overlaps: cells about two
    median radii wide, at most ~16 entries a disk."""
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


def point_grid(c: np.ndarray, min_cell: float) -> Grid:
    """The grid of the points c, each in its cell: cells of at least ``min_cell`` (at most
    about 4n of them); the points of a cell in increasing order."""
    n = c.shape[0]
    x0 = float(c[:, 0].min())
    y0 = float(c[:, 1].min())
    wx = float(c[:, 0].max()) - x0
    wy = float(c[:, 1].max()) - y0
    cs = max(min_cell, math.sqrt(wx * wy / (4.0 * n)), max(wx, wy) / (4.0 * n), 1e-300)
    nx = int(wx / cs) + 1
    ny = int(wy / cs) + 1
    ix = np.minimum(((c[:, 0] - x0) / cs).astype(np.int64), nx - 1)
    iy = np.minimum(((c[:, 1] - y0) / cs).astype(np.int64), ny - 1)
    key = iy * nx + ix  # cell_id
    items = np.argsort(key, kind="stable").astype(np.int64)
    start = np.searchsorted(key[items], np.arange(nx * ny + 1)).astype(np.int64)
    return Grid(x0, y0, cs, nx, ny, start, items)
