"""Reduction of a heavily overlapping instance to proxy disks (in the spirit of pair-center).

Two disks whose regions intersect can both be served at one point of their intersection, so
a tour only has to turn at one disk inside the intersection. The reduction merges, greedily
and closest pair first, clusters of disks into one *proxy*: the largest disk inside the
intersection of the cluster's proxy and the next disk (for centre distance d <= r1 + r2, the
disk on the segment between the centres with radius (r1 + r2 - d) / 2). A merge is allowed
only while the proxy keeps a radius of at least ``min_ratio`` times its members' smallest
radius, so the reduced instance leaves the tour room to move. Every proxy lies strictly inside
each of its members (re-checked with the core's strict predicate), so any path that serves a
proxy serves all its members: a tour of the reduced instance is a tour of the original.

A uniform grid (cell 2 r_max) for the candidate neighbours and a heap with lazy deletion,
compiled with numba: O(n log n) for bounded radius spread (0.2 s at n = 15k).
:func:`overlap_degree` measures how much an instance overlaps (the gate of the search).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..core.geometry import in_disks
from ..core.spatial import cell, cell_id, point_grid, segment_disk_candidates

#: relative shrink of every proxy radius: a path within the search's tolerance of a proxy
#: is then strictly inside each member (the tolerance is 1e-10 relative, this 1e-8)
SHRINK = 1e-8


@dataclass(frozen=True)
class Reduction:
    """Proxy disks and, for each, its members (indices of the input disks).

    ``members[indptr[p]:indptr[p + 1]]`` are the disks proxy ``p`` stands for; every input
    disk is the member of exactly one proxy.
    """

    centers: np.ndarray
    radii: np.ndarray
    indptr: np.ndarray
    members: np.ndarray

    @property
    def size(self) -> int:
        """Number of proxy disks."""
        return int(self.radii.size)

    def members_of(self, p: int) -> np.ndarray:
        """The input disks proxy ``p`` stands for."""
        return self.members[self.indptr[p]: self.indptr[p + 1]]

    def owner(self) -> np.ndarray:
        """For each input disk, the proxy it belongs to."""
        own = np.empty(self.members.size, np.int64)
        for p in range(self.size):
            own[self.members_of(p)] = p
        return own


def overlap_degree(centers: np.ndarray, radii: np.ndarray, sample: int = 2000) -> float:
    """Mean number of *other* disks containing a disk's centre (at most ``sample`` disks,
    an evenly spaced deterministic subset): about 3 for the pair-center generator at n = 16k."""
    c = np.ascontiguousarray(centers, float).reshape(-1, 2)
    r = np.asarray(radii, float).reshape(-1)
    n = r.size
    if n < 2:
        return 0.0
    idx = np.unique(np.linspace(0, n - 1, min(n, sample)).astype(np.int64))
    k, j = segment_disk_candidates(c[idx], c[idx], c, r)
    a = idx[k]
    other = j != a
    a, j = a[other], j[other]
    d = np.hypot(c[j, 0] - c[a, 0], c[j, 1] - c[a, 1])
    return int(np.count_nonzero(d < r[j])) / idx.size


@njit(cache=True)
def _lens_disk(x1: float, y1: float, r1: float, x2: float, y2: float, r2: float
               ) -> tuple[float, float, float]:
    """Largest disk inside the intersection of two disks (radius -1 when they do not meet)."""
    d = math.hypot(x2 - x1, y2 - y1)
    if d + r2 <= r1:
        return x2, y2, r2
    if d + r1 <= r2:
        return x1, y1, r1
    if d > r1 + r2 or d == 0.0:
        return x1, y1, -1.0
    t = 0.5 * (d + r1 - r2) / d
    return x1 + t * (x2 - x1), y1 + t * (y2 - y1), 0.5 * (r1 + r2 - d)


@njit(cache=True)
def _find(parent: np.ndarray, a: int) -> int:
    """Root of a in the union-find (path halving)."""
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@njit(cache=True)
def _push_pairs(a, px, py, pr, parent, version, seen, x0, y0, cs, nx, ny, start, items,
                rmax, heap):
    """Push the candidate merges of cluster a with every cluster its proxy may meet (a proxy
    lies inside its members, so they have a member within pr[a] + rmax of a's centre)."""
    reach = pr[a] + rmax
    i0 = cell(px[a] - reach, x0, cs, nx)
    i1 = cell(px[a] + reach, x0, cs, nx)
    j0 = cell(py[a] - reach, y0, cs, ny)
    j1 = cell(py[a] + reach, y0, cs, ny)
    seen[seen.shape[0] - 1] += 1  # the last slot is the push counter: a fresh stamp per call
    stamp = seen[seen.shape[0] - 1]
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            q = cell_id(i, j, nx)
            for t in range(start[q], start[q + 1]):
                b = _find(parent, items[t])
                if b == a or seen[b] == stamp:
                    continue
                seen[b] = stamp
                d = math.hypot(px[b] - px[a], py[b] - py[a])
                if d >= pr[a] + pr[b]:
                    continue
                lo = min(a, b)
                hi = max(a, b)
                heapq.heappush(heap, (d, lo, hi, version[lo], version[hi]))


@njit(cache=True)
def _merge(c, r, min_ratio, x0, y0, cs, nx, ny, start, items):
    """The greedy closest-pair merge; returns proxies by root, alive roots, member links."""
    n = r.shape[0]
    rmax = r.max()
    px = c[:, 0].copy()
    py = c[:, 1].copy()
    pr = r.copy()
    rmin = r.copy()
    parent = np.arange(n)
    alive = np.ones(n, np.bool_)
    version = np.zeros(n, np.int64)
    nxt = np.full(n, -1, np.int64)
    tail = np.arange(n)
    seen = np.zeros(n + 1, np.int64)  # stamps of the clusters met by a push; last: counter
    heap = [(0.0, 0, 0, 0, 0)]
    heap.pop()
    for a in range(n):
        # pairs of input disks once (b > a), then every merge pushes its proxy's pairs
        reach = r[a] + rmax
        i0 = cell(px[a] - reach, x0, cs, nx)
        i1 = cell(px[a] + reach, x0, cs, nx)
        j0 = cell(py[a] - reach, y0, cs, ny)
        j1 = cell(py[a] + reach, y0, cs, ny)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                q = cell_id(i, j, nx)
                for t in range(start[q], start[q + 1]):
                    b = items[t]
                    if b <= a:
                        continue
                    d = math.hypot(px[b] - px[a], py[b] - py[a])
                    if d < r[a] + r[b]:
                        heap.append((d, a, b, 0, 0))
    heapq.heapify(heap)
    while len(heap):
        d, a, b, va, vb = heapq.heappop(heap)
        if not (alive[a] and alive[b]) or version[a] != va or version[b] != vb:
            continue
        cx, cy, rn = _lens_disk(px[a], py[a], pr[a], px[b], py[b], pr[b])
        if rn < 0.0:
            continue
        lo_r = min(rmin[a], rmin[b])
        if rn < min_ratio * lo_r:
            continue
        parent[b] = a
        alive[b] = False
        nxt[tail[a]] = b
        tail[a] = tail[b]
        px[a] = cx
        py[a] = cy
        pr[a] = rn
        rmin[a] = lo_r
        version[a] += 1
        _push_pairs(a, px, py, pr, parent, version, seen, x0, y0, cs, nx, ny, start, items,
                    rmax, heap)
    pc = np.empty((n, 2))
    pc[:, 0] = px
    pc[:, 1] = py
    return pc, pr, alive, nxt


def reduce_disks(centers: np.ndarray, radii: np.ndarray, min_ratio: float = 0.5) -> Reduction:
    """Merge overlapping disks into proxies, closest pair first (see the module docstring).

    Parameters
    ----------
    centers, radii : ndarray
        The disks (n, 2) and (n,), typically the search's essential disks.
    min_ratio : float
        A merge must leave the proxy a radius of at least this fraction of the smallest
        member radius (smaller proxies pin the tour; 0 merges as long as disks intersect).
    """
    c = np.ascontiguousarray(centers, float).reshape(-1, 2)
    r = np.asarray(radii, float).reshape(-1)
    n = r.size
    if n == 0:
        return Reduction(np.zeros((0, 2)), np.zeros(0), np.zeros(1, np.int64),
                         np.zeros(0, np.int64))
    # cells of at least 2 r_max (neighbours in adjacent cells)
    g = point_grid(c, 2.0 * float(r.max()))
    pc, pr, alive, nxt = _merge(c, r, float(min_ratio), g.x0, g.y0, g.cs, g.nx, g.ny, g.start,
                                g.items)
    roots = np.flatnonzero(alive)
    indptr = np.zeros(roots.size + 1, np.int64)
    members = np.empty(n, np.int64)
    k = 0
    for p, a in enumerate(roots):
        j = int(a)
        while j >= 0:
            members[k] = j
            k += 1
            j = int(nxt[j])
        indptr[p + 1] = k
    red = Reduction(pc[roots].copy(), pr[roots] * (1.0 - SHRINK), indptr, members)
    return _checked(red, c, r)


def _checked(red: Reduction, c: np.ndarray, r: np.ndarray) -> Reduction:
    """Split every proxy that is not strictly inside all its members back into its members.

    The test is independent of the merge arithmetic: the proxy's farthest point from each
    member centre (distance + proxy radius) must be within the member radius, and the proxy
    centre must serve the member by the core's strict predicate.
    """
    pcs, prs, parts = [], [], []
    for p in range(red.size):
        mem = red.members_of(p)
        d = np.hypot(c[mem, 0] - red.centers[p, 0], c[mem, 1] - red.centers[p, 1])
        ok = bool(np.all(d + red.radii[p] <= r[mem]))
        ok = ok and bool(np.all(in_disks(red.centers[p], c[mem], r[mem], search=True)))
        if ok or mem.size == 1:
            pcs.append(red.centers[p] if mem.size > 1 else c[mem[0]])
            prs.append(red.radii[p] if mem.size > 1 else r[mem[0]])
            parts.append(mem)
        else:
            for j in mem:
                pcs.append(c[j])
                prs.append(r[j])
                parts.append(np.array([j], np.int64))
    indptr = np.zeros(len(parts) + 1, np.int64)
    indptr[1:] = np.cumsum([m.size for m in parts])
    return Reduction(np.asarray(pcs, float).reshape(-1, 2), np.asarray(prs, float),
                     indptr,
                     np.concatenate(parts).astype(np.int64) if parts else np.zeros(0, np.int64))


def gate(centers: np.ndarray, radii: np.ndarray, min_disks: int, min_overlap: float) -> bool:
    """Reduce first? Only with more than ``min_disks`` essential disks whose centres lie, on
    average, in at least ``min_overlap`` other disks (:func:`overlap_degree`)."""
    n = int(np.asarray(radii).size)
    return n > min_disks and overlap_degree(centers, radii) >= min_overlap


def unfold(red: Reduction, waypoints: np.ndarray, proxies: np.ndarray,
           centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """For each waypoint of a tour of the reduced instance (at proxy ``proxies[i]``), the member
    disk it is tightest in (least slack): the disk the waypoint turns at in the original."""
    w = np.asarray(waypoints, float).reshape(-1, 2)
    out = np.empty(w.shape[0], np.int64)
    for i, p in enumerate(np.asarray(proxies, np.int64)):
        mem = red.members_of(int(p))
        slack = radii[mem] - np.hypot(centers[mem, 0] - w[i, 0], centers[mem, 1] - w[i, 1])
        out[i] = mem[int(np.argmin(slack))]
    return out
