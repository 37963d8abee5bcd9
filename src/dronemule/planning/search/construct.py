"""Preprocessing (served and dominated disks, neighbour lists) and the starting tour."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..geometry import in_disks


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
    c = centers[idx]
    r = radii[idx]
    tree = cKDTree(c)
    dominated = np.zeros(idx.size, bool)
    for a in range(idx.size):
        cand = np.asarray(tree.query_ball_point(c[a], r[a] * (1 + 1e-12) + 1e-300), dtype=np.int64)
        cand = cand[cand != a]
        if cand.size == 0:
            continue
        dd = np.hypot(c[cand, 0] - c[a, 0], c[cand, 1] - c[a, 1])
        inside = dd + r[cand] <= r[a]
        identical = (dd == 0.0) & (r[cand] == r[a])
        inside &= ~(identical & (cand > a))
        if inside.any():
            dominated[a] = True
    return idx[~dominated].astype(np.int64)


def knn_lists(centers: np.ndarray, k: int) -> np.ndarray:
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


def _hilbert_d(n: int, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Hilbert curve index of integer points in [0, n)^2 (n a power of two), vectorised."""
    x = x.copy()
    y = y.copy()
    d = np.zeros(x.shape, np.int64)
    s = n // 2
    while s > 0:
        rx = ((x & s) > 0).astype(np.int64)
        ry = ((y & s) > 0).astype(np.int64)
        d += s * s * ((3 * rx) ^ ry)
        # rotate
        m = ry == 0
        flip = m & (rx == 1)
        x[flip] = s - 1 - x[flip]
        y[flip] = s - 1 - y[flip]
        t = x[m].copy()
        x[m] = y[m]
        y[m] = t
        s //= 2
    return d


def hilbert_order(centers: np.ndarray) -> np.ndarray:
    n = centers.shape[0]
    if n <= 1:
        return np.arange(n, dtype=np.int64)
    lo = centers.min(axis=0)
    span = max(float((centers.max(axis=0) - lo).max()), 1e-300)
    side = 1 << 16
    q = np.clip(((centers - lo) / span * (side - 1)).astype(np.int64), 0, side - 1)
    return np.argsort(_hilbert_d(side, q[:, 0], q[:, 1]), kind="stable").astype(np.int64)
