"""Preprocessing of the route search: the disks it must serve, neighbour lists, a start order.

The search works on the *essential* disks only: a disk containing the start or the end is
served there, and a disk containing another disk is served whenever the smaller one is, so
both are dropped before any kernel runs. The k-nearest-neighbour lists restrict 2-opt, Or-opt,
insertion and perturbation to nearby disks, and the Hilbert order of the centres (the same
space-filling curve as the TSP backends of :mod:`..ordering`) seeds the first tour.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..geometry import in_disks
from ..ordering import hilbert_keys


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
