"""Clusters of sensors whose regions share a common point (paper, Theorem 2).

A cluster's region is the intersection of its members' disks; the UAV collects all members
at one point of it. Pairwise overlap is not enough: every cluster is checked to have a
non-empty common intersection (:func:`dronemule.geometry.common_point`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .geometry import common_point

#: largest cluster considered (the exact emptiness test is O(k^3) in the cluster size)
MAX_CLUSTER = 24


@dataclass(frozen=True)
class Cluster:
    """Members (sensor indices, first one = where the cluster sits in the order)."""

    members: tuple[int, ...]


def cluster_in_order(centers: np.ndarray, radii: np.ndarray, order: np.ndarray) -> list[Cluster]:
    """Greedy clustering along the visiting ``order`` (deterministic).

    Each sensor not yet clustered opens a cluster at its place in the order and takes the
    unclustered sensors whose disks overlap its own, nearest first, as long as all the
    cluster's disks keep a common point. The clusters are returned in visiting order.
    """
    c = np.asarray(centers, float)
    r = np.asarray(radii, float)
    n = len(r)
    if n == 0:
        return []
    tree = cKDTree(c)
    rmax = float(r.max())
    done = np.zeros(n, dtype=bool)
    out: list[Cluster] = []
    for s in np.asarray(order, dtype=np.int64):
        s = int(s)
        if done[s]:
            continue
        done[s] = True
        members = [s]
        near = tree.query_ball_point(c[s], r[s] + rmax)
        near = [j for j in near if not done[j] and np.hypot(*(c[j] - c[s])) <= r[s] + r[j]]
        near.sort(key=lambda j: (float(np.hypot(*(c[j] - c[s]))), j))
        for j in near:
            if len(members) >= MAX_CLUSTER:
                break
            trial = members + [j]
            if common_point(c[trial], r[trial]) is not None:
                members = trial
                done[j] = True
        out.append(Cluster(tuple(members)))
    return out


def expand(clusters: list[Cluster]) -> np.ndarray:
    """Sensor order with each cluster's members consecutive (the order both methods share)."""
    if not clusters:
        return np.empty(0, dtype=np.int64)
    return np.asarray([m for cl in clusters for m in cl.members], dtype=np.int64)
