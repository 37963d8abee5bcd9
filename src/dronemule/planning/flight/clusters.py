"""Clusters of sensors whose regions share a common point (paper, Theorem 2).

A cluster's region is the intersection of its members' disks; the UAV collects all members
at one point of it. Pairwise overlap is not enough: every cluster is checked to have a
non-empty common intersection, with the same candidates as
:func:`dronemule.planning.flight.boundaries.common_point` and the planners' predicate
(:func:`dronemule.planning.core.geometry.seg_covers`, strictly inside the final check's tolerance).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..core.geometry import circle_crossings, seg_covers
from ..core.spatial import nearest_overlapping

#: largest cluster considered (the exact emptiness test is O(k^3) in the cluster size)
MAX_CLUSTER = 24


@dataclass(frozen=True)
class Cluster:
    """Members (sensor indices, first one = where the cluster sits in the order)."""

    members: tuple[int, ...]


#: nearest overlapping sensors a cluster's first member considers (bounds the work per
#: sensor, and the memory, when very many regions overlap)
NEAR_CANDIDATES = 4 * MAX_CLUSTER


@njit(cache=True, nogil=True)
def _in_all(x: float, y: float, cx: np.ndarray, cy: np.ndarray, r: np.ndarray, idx: np.ndarray,
            m: int) -> bool:
    for t in range(m):
        i = idx[t]
        if not seg_covers(x, y, x, y, cx[i], cy[i], r[i]):
            return False
    return True


@njit(cache=True, nogil=True)
def _has_common_point(cx: np.ndarray, cy: np.ndarray, r: np.ndarray, idx: np.ndarray,
                      m: int) -> bool:
    """``boundaries.common_point(...) is not None`` for the disks ``idx[:m]`` (same candidates:
    leftmost disk points, then the circle crossings of every pair)."""
    for t in range(m):
        i = idx[t]
        if _in_all(cx[i] - r[i], cy[i], cx, cy, r, idx, m):
            return True
    for t in range(m):
        i = idx[t]
        for u in range(t + 1, m):
            j = idx[u]
            k, ax, ay, bx, by = circle_crossings(cx[i], cy[i], r[i], cx[j], cy[j], r[j])
            if k >= 1 and _in_all(ax, ay, cx, cy, r, idx, m):
                return True
            if k == 2 and _in_all(bx, by, cx, cy, r, idx, m):
                return True
    return False


@njit(cache=True, nogil=True)
def _cluster_kernel(cx: np.ndarray, cy: np.ndarray, r: np.ndarray, order: np.ndarray,
                    indptr: np.ndarray, indices: np.ndarray, max_cluster: int
                    ) -> tuple[np.ndarray, np.ndarray]:
    n = len(r)
    done = np.zeros(n, dtype=np.bool_)
    flat = np.empty(n, dtype=np.int64)
    starts = np.empty(n + 1, dtype=np.int64)
    members = np.empty(max_cluster, dtype=np.int64)
    k = 0
    nc = 0
    for s in order:
        if done[s]:
            continue
        done[s] = True
        members[0] = s
        m = 1
        for t in range(indptr[s], indptr[s + 1]):
            j = indices[t]
            if done[j]:
                continue
            if m >= max_cluster:
                break
            members[m] = j
            if _has_common_point(cx, cy, r, members, m + 1):
                m += 1
                done[j] = True
        starts[nc] = k
        for t in range(m):
            flat[k] = members[t]
            k += 1
        nc += 1
    starts[nc] = k
    return flat[:k], starts[: nc + 1]


def cluster_in_order(centers: np.ndarray, radii: np.ndarray, order: np.ndarray) -> list[Cluster]:
    """Greedy clustering along the visiting ``order`` (deterministic).

    Each sensor not yet clustered opens a cluster at its place in the order and takes the
    unclustered sensors whose disks overlap its own, nearest first (among its
    :data:`NEAR_CANDIDATES` nearest), as long as all the cluster's disks keep a common point.
    The clusters are returned in visiting order. O(N log N) time and O(N) memory for
    bounded overlap (compiled with numba).
    """
    c = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)
    r = np.ascontiguousarray(radii, dtype=np.float64).reshape(-1)
    n = len(r)
    if n == 0:
        return []
    indptr, indices = nearest_overlapping(c, r, NEAR_CANDIDATES)
    flat, starts = _cluster_kernel(np.ascontiguousarray(c[:, 0]), np.ascontiguousarray(c[:, 1]),
                                   r, np.asarray(order, dtype=np.int64), indptr, indices,
                                   MAX_CLUSTER)
    return [Cluster(tuple(int(v) for v in flat[starts[i]:starts[i + 1]]))
            for i in range(len(starts) - 1)]


def expand(clusters: list[Cluster]) -> np.ndarray:
    """Sensor order with each cluster's members consecutive (the order both methods share)."""
    if not clusters:
        return np.empty(0, dtype=np.int64)
    return np.asarray([m for cl in clusters for m in cl.members], dtype=np.int64)
