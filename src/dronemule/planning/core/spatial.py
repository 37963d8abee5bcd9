"""The spatial queries of the planners: which disks can these segments reach?

:func:`segment_disk_candidates` is the one numpy/scipy query (a k-d tree): for segments
``a[i] b[i]`` and disks ``(centers[j], radii[j])`` it returns the pairs ``(i, j)`` whose
distance may be at most ``radii[j]``, a superset that the callers filter with the exact
predicates of :mod:`dronemule.planning.core.geometry`. :class:`Grid` is the one uniform grid of
the numba kernels (cells ``iy * nx + ix``, :func:`cell`, :func:`cell_id`): of disks registered
in every cell their bounding box overlaps (:func:`disk_grid`) or of points (:func:`point_grid`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from .geometry import QUERY_REL, ROUND_REL, segment_lengths

__all__ = ["Grid", "cell", "cell_id", "disk_grid", "point_grid", "segment_disk_candidates"]

#: Disks per k-d tree query block (bounds the memory of the neighbour lists).
_BLOCK = 4096


def segment_disk_candidates(a: np.ndarray, b: np.ndarray, centers: np.ndarray,
                            radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``(seg_idx, disk_idx)``, sorted by segment then disk, of every segment
    ``a[i] b[i]`` (K, 2) and disk ``(centers[j], radii[j])`` (N, 2), (N,) within distance
    ``radii[j]`` of each other -- a superset: callers decide each pair exactly.

    The segments are cut (for indexing only) into pieces no longer than about the median
    radius, a k-d tree holds the pieces' midpoints and each disk queries the ball of its radius
    plus the longest half piece (grown by :data:`QUERY_REL` and the rounding term
    :data:`ROUND_REL`), so long segments and mixed radii stay cheap: O((K + N) log K) for
    bounded overlap, in blocks of disks. Zero-length segments are points.
    """
    a, b, c = (np.ascontiguousarray(v, dtype=np.float64).reshape(-1, 2) for v in (a, b, centers))
    r = np.ascontiguousarray(np.broadcast_to(np.asarray(radii, dtype=np.float64), (len(c),)))
    nseg, n = len(a), len(c)
    none = np.zeros(0, np.int64)
    if nseg == 0 or n == 0:
        return none, none
    seg_len = segment_lengths(a, b)
    total = float(seg_len.sum())
    piece = max(float(np.median(r)), total / (8.0 * (nseg + n)))
    k = np.ones(nseg, np.int64)
    if piece > 0.0:
        k = np.maximum(1, np.ceil(seg_len / piece)).astype(np.int64)
    owner = np.repeat(np.arange(nseg), k)
    j = np.arange(owner.size) - np.repeat(np.cumsum(k) - k, k)
    d = (b - a)[owner]
    kk = k[owner][:, None]
    pa = a[owner] + (j[:, None] / kk) * d
    pb = a[owner] + ((j[:, None] + 1) / kk) * d
    half = 0.5 * float(np.max(segment_lengths(pa, pb)))
    scale = max(1.0, float(np.max(np.abs(a))), float(np.max(np.abs(b))),
                float(np.max(np.abs(c))))
    tree = cKDTree(0.5 * (pa + pb))
    keys = []
    for lo in range(0, n, _BLOCK):
        hi = min(n, lo + _BLOCK)
        near = tree.query_ball_point(c[lo:hi], (r[lo:hi] + half) * (1.0 + QUERY_REL)
                                     + ROUND_REL * scale, return_sorted=False)
        counts = np.fromiter((len(x) for x in near), np.int64, hi - lo)
        if not counts.sum():
            continue
        disk = np.repeat(np.arange(lo, hi, dtype=np.int64), counts)
        pieces = np.fromiter((q for x in near for q in x), np.int64, int(counts.sum()))
        keys.append(owner[pieces] * n + disk)
    if not keys:
        return none, none
    key = np.unique(np.concatenate(keys))
    return key // n, key % n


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
