"""Preprocessing of the route search: the disks it must serve, neighbour lists, a start order.

The search works on the *essential* disks only: a disk containing the start or the end is
served there, and a disk containing another disk is served whenever the smaller one is, so
both are dropped before any kernel runs. The k-nearest-neighbour lists restrict 2-opt, Or-opt,
insertion and perturbation to nearby disks, and the Hilbert order of the centres (the same
space-filling curve as the TSP backends of :mod:`..ordering`) seeds the first tour.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from ..core.geometry import QUERY_REL, in_disks
from ..core.spatial import cell, cell_id, point_grid
from ..flight.ordering import hilbert_keys


def essential_disks(centers: np.ndarray, radii: np.ndarray, start: np.ndarray,
                    end: np.ndarray) -> np.ndarray:
    """Indices of the disks the search must serve.

    Dropped: disks containing start or end (served there) and disks that contain another
    disk (served whenever the smaller one is); of identical disks the first one is kept.
    """
    n = centers.shape[0]
    if n == 0:
        return np.zeros(0, np.int64)
    keep = np.ones(n, bool)
    for p in (start, end):
        keep &= ~in_disks(p, centers, radii, search=True)
    idx = np.flatnonzero(keep)
    if idx.size <= 1:
        return idx.astype(np.int64)
    c = np.ascontiguousarray(centers[idx], dtype=np.float64)
    r = np.ascontiguousarray(radii[idx], dtype=np.float64)
    dominated = _dominated(c, r)
    return idx[~dominated].astype(np.int64)


def _dominated(c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """For each disk, does it contain another disk (the first of identical disks is kept)?

    A uniform grid of the centres (cells of the largest radius, at most ~4 n cells): a disk
    only contains disks whose centres lie within its radius, so O(n x disks per cell)."""
    g = point_grid(c, float(r.max()))
    return _dominated_kernel(c, r, g.x0, g.y0, g.cs, g.nx, g.ny, g.start, g.items)


@njit(cache=True)
def _dominated_kernel(c, r, x0, y0, cs, nx, ny, start, items):
    """The scan of :func:`_dominated`: disk a is dominated when some other disk b has
    d(a, b) + r_b <= r_a (for identical disks, only by an earlier one)."""
    n = r.shape[0]
    out = np.zeros(n, np.bool_)
    for a in range(n):
        ra = r[a]
        reach = ra * (1.0 + QUERY_REL) + 1e-300
        i0 = cell(c[a, 0] - reach, x0, cs, nx)
        i1 = cell(c[a, 0] + reach, x0, cs, nx)
        j0 = cell(c[a, 1] - reach, y0, cs, ny)
        j1 = cell(c[a, 1] + reach, y0, cs, ny)
        found = False
        for i in range(i0, i1 + 1):
            if found:
                break
            for j in range(j0, j1 + 1):
                if found:
                    break
                q = cell_id(i, j, nx)
                for t in range(start[q], start[q + 1]):
                    b = items[t]
                    if b == a:
                        continue
                    dd = math.hypot(c[b, 0] - c[a, 0], c[b, 1] - c[a, 1])
                    if dd + r[b] <= ra:
                        if dd == 0.0 and r[b] == ra and b > a:
                            continue
                        found = True
                        break
        out[a] = found
    return out


def knn_lists(centers: np.ndarray, k: int) -> np.ndarray:
    """The k nearest other disks of each disk (by centre), closest first, shape (n, min(k, n-1)).

    Duplicated centres can push a disk out of its own query; the row is then padded with its
    first neighbour so that every row has the same length.
    """
    n = centers.shape[0]
    k = min(k, n - 1)
    if k <= 0:
        return np.zeros((n, 0), np.int64)
    tree = cKDTree(centers)
    _, nb = tree.query(centers, k=k + 1)
    nb = np.asarray(nb, dtype=np.int64).reshape(n, k + 1)
    out = np.empty((n, k), np.int64)
    for i in range(n):
        row = nb[i]
        row = row[row != i][:k]
        if row.size < k:  # duplicates of i pushed i out of place
            row = np.concatenate([row, np.full(k - row.size, row[0] if row.size else i)])
        out[i] = row
    return out


def hilbert_order(centers: np.ndarray) -> np.ndarray:
    """The disks in Hilbert-curve order of their centres (the start of the centre tour)."""
    n = centers.shape[0]
    if n <= 1:
        return np.arange(n, dtype=np.int64)
    return np.argsort(hilbert_keys(centers), kind="stable").astype(np.int64)


def ring_order(centers: np.ndarray, rings: int) -> np.ndarray:
    """The disks in ``rings`` concentric layers around the centre of their bounding box (equal
    counts, by distance), each layer by angle, in alternating directions: a start that orbits.

    Bands of overlapping disks around a hole (Mennell's bubbles, concentric circles) are best
    served in nested loops, a basin the centre tour's space-filling curve rarely leads to."""
    n = centers.shape[0]
    if n <= 1 or rings < 1:
        return np.arange(n, dtype=np.int64)
    mid = (centers.min(0) + centers.max(0)) / 2
    d = np.hypot(centers[:, 0] - mid[0], centers[:, 1] - mid[1])
    ang = np.arctan2(centers[:, 1] - mid[1], centers[:, 0] - mid[0])
    rank = np.empty(n, np.int64)
    rank[np.argsort(d, kind="stable")] = np.arange(n)
    layer = rank * rings // n
    parts = []
    for k in range(rings):
        idx = np.flatnonzero(layer == k)
        idx = idx[np.argsort(ang[idx], kind="stable")]
        parts.append(idx if k % 2 == 0 else idx[::-1])
    return np.concatenate(parts).astype(np.int64)
