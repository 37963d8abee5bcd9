"""Who is served where: the final coverage check of every plan, and path clean-ups.

:func:`first_service` finds, for each sensor, the first segment of a flight path that serves
it and the first point within range (the plan's ``segment`` and ``served_at``, and so
``Result.feasible``); :func:`prune_waypoints` drops waypoints the path does not need and
:func:`simplify_path` collinear ones. All decide with the core predicate
:func:`dronemule.planning.core.geometry.serves` (one tolerance, ``COVER_TOL``); the core's
spatial query (:func:`dronemule.planning.core.spatial.segment_disk_candidates`) keeps them at
O((N + P) log N) for 10^5 sensors. :func:`in_range_lengths` measures the path inside each disk.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .geometry import (
    seg_dist,
    segment_disk_interval,
    segment_disk_length,
    serve_radius,
    serves,
    service_reach,
)
from .spatial import segment_disk_candidates


def _reach(path: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Radii with the largest slack :func:`serves` can grant here (for superset queries)."""
    scale = max(float(np.abs(path).max(initial=0.0)), float(np.abs(centers).max(initial=0.0)))
    return np.ascontiguousarray(service_reach(radii, scale))


def _segment_candidates(p: np.ndarray, c: np.ndarray, rr: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """CSR ``(indptr, indices)``: for each segment of the path ``p`` the sensors whose region
    (radii ``rr``) may reach it, a superset (:func:`..spatial.segment_disk_candidates`)."""
    seg, disk = segment_disk_candidates(p[:-1], p[1:], c, rr)
    indptr = np.searchsorted(seg, np.arange(len(p))).astype(np.int64)
    return indptr, disk


@njit(cache=True, nogil=True)
def _first_service_chunk(p: np.ndarray, c: np.ndarray, r: np.ndarray, k0: int,
                         indptr: np.ndarray, indices: np.ndarray, seg: np.ndarray,
                         at: np.ndarray) -> None:
    """Entry point of each candidate's disk (radius :func:`serve_radius`) on each segment."""
    for kk in range(len(indptr) - 1):
        k = k0 + kk
        ax, ay = p[k, 0], p[k, 1]
        bx, by = p[k + 1, 0], p[k + 1, 1]
        for t_ in range(indptr[kk], indptr[kk + 1]):
            j = indices[t_]
            if seg[j] >= 0:
                continue
            cx, cy = c[j, 0], c[j, 1]
            t0, t1 = segment_disk_interval(ax, ay, bx, by, cx, cy,
                                           serve_radius(ax, ay, bx, by, cx, cy, r[j]))
            if t0 > t1:
                continue
            seg[j] = k
            at[j, 0] = ax + t0 * (bx - ax)
            at[j, 1] = ay + t0 * (by - ay)


def first_service(path: np.ndarray, centers: np.ndarray, radii: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """For each sensor, the first segment ``k`` (path[k] -> path[k+1]) that comes within its
    radius, and the first point of that segment within range.

    Returns ``(segment, served_at)``; ``segment`` is -1 (and ``served_at`` NaN) for a sensor
    the path never reaches. The decision is :func:`dronemule.planning.core.geometry.serves`.
    KD-tree ball queries per segment, exact tests compiled with numba; O((N + P) log N).
    """
    p = np.ascontiguousarray(path, dtype=np.float64).reshape(-1, 2)
    c = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)
    r = np.asarray(radii, float).reshape(-1)
    n = len(c)
    seg = np.full(n, -1, dtype=np.int64)
    at = np.full((n, 2), np.nan)
    if n == 0 or len(p) == 0:
        return seg, at
    if len(p) == 1:
        p = np.vstack([p, p])
    rt = np.ascontiguousarray(r, dtype=np.float64)
    indptr, indices = _segment_candidates(p, c, _reach(p, c, r))
    _first_service_chunk(p, c, rt, 0, indptr, indices, seg, at)
    return seg, at


def in_range_lengths(path: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Length of the polyline ``path`` inside each closed disk (N,), summed over its segments
    (exact chords, :func:`..geometry.segment_disk_length`: separate passes add up)."""
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    r = np.broadcast_to(np.asarray(radii, dtype=np.float64), (len(c),))
    if len(c) == 0 or len(p) < 2:
        return np.zeros(len(c))
    k, j = segment_disk_candidates(p[:-1], p[1:], c, r)
    lengths = segment_disk_length(p[k], p[k + 1], c[j], r[j])
    return np.bincount(j, weights=lengths, minlength=len(c))


@njit(cache=True, nogil=True)
def _simplify_kernel(p: np.ndarray, rel: float) -> np.ndarray:
    n = len(p)
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    m = 1
    for i in range(1, n - 1):
        a = keep[m - 1]
        scale = max(1.0, max(abs(p[i, 0]), abs(p[i, 1])))
        if seg_dist(p[a, 0], p[a, 1], p[i + 1, 0], p[i + 1, 1], p[i, 0], p[i, 1]) <= rel * scale:
            continue
        keep[m] = i
        m += 1
    keep[m] = n - 1
    return keep[: m + 1]


def simplify_path(path: np.ndarray, rel: float = 1e-15) -> np.ndarray:
    """Drop repeated points and interior points lying on the segment of their neighbours
    (to rounding: ``rel`` times the coordinates' magnitude).

    The polyline is unchanged, so coverage and length are kept; waypoints that are merely
    unnecessary are the business of :func:`prune_waypoints`, which checks coverage.
    """
    p = np.ascontiguousarray(path, dtype=np.float64)
    if len(p) <= 2:
        return p.copy()
    return p[_simplify_kernel(p, float(rel))]


@njit(cache=True, nogil=True)
def _near_filter(p: np.ndarray, c: np.ndarray, r: np.ndarray, k0: int, indptr: np.ndarray,
                 indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Keep the candidates of each segment that are really within range of it."""
    out = np.empty(len(indices), dtype=np.int64)
    cnt = np.zeros(len(indptr) - 1, dtype=np.int64)
    m = 0
    for kk in range(len(indptr) - 1):
        k = k0 + kk
        for t in range(indptr[kk], indptr[kk + 1]):
            j = indices[t]
            if serves(p[k, 0], p[k, 1], p[k + 1, 0], p[k + 1, 1], c[j, 0], c[j, 1], r[j]):
                out[m] = j
                m += 1
                cnt[kk] += 1
    return out[:m], cnt


@njit(cache=True, nogil=True)
def _push(buf: np.ndarray, n: int, j: int) -> tuple[np.ndarray, int]:
    """Append ``j`` to ``buf[:n]``, doubling the buffer when it is full."""
    if n == len(buf):
        bigger = np.empty(2 * len(buf), dtype=np.int64)
        bigger[:n] = buf[:n]
        buf = bigger
    buf[n] = j
    return buf, n + 1


@njit(cache=True, nogil=True)
def _prune_kernel(p: np.ndarray, c: np.ndarray, rt: np.ndarray, indptr: np.ndarray,
                  indices: np.ndarray) -> np.ndarray:
    n = len(p)
    nc = len(rt)
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    m = 1
    mark = np.full(nc, -1, dtype=np.int64)
    stamp = 0
    cur = np.empty(max(16, indptr[1] - indptr[0]), dtype=np.int64)  # sensors of (keep[-1], p[i])
    nu = 0
    for t in range(indptr[0], indptr[1]):
        j = indices[t]
        if mark[j] != stamp:
            mark[j] = stamp
            cur[nu] = j
            nu += 1
    for i in range(1, n - 1):
        ai = keep[m - 1]
        ax, ay = p[ai, 0], p[ai, 1]
        ux, uy = p[i, 0], p[i, 1]
        bx, by = p[i + 1, 0], p[i + 1, 1]
        drop = True
        for part in range(2):
            if not drop:
                break
            lo = 0 if part == 0 else indptr[i]
            hi = nu if part == 0 else indptr[i + 1]
            for t in range(lo, hi):
                j = cur[t] if part == 0 else indices[t]
                cx, cy, rc = c[j, 0], c[j, 1], rt[j]
                # the new segment must reach the true radius (no slack): pruning never
                # turns a sensor served within the tolerance into a near miss
                if ((serves(ax, ay, ux, uy, cx, cy, rc) or serves(ux, uy, bx, by, cx, cy, rc))
                        and not seg_dist(ax, ay, bx, by, cx, cy) <= rc * (1.0 - 4e-16)):
                    drop = False
                    break
        if drop:  # the segment (keep[-1], p[i+1]) now carries the sensors of p[i] -> p[i+1]
            for t in range(indptr[i], indptr[i + 1]):
                j = indices[t]
                if mark[j] != stamp:
                    mark[j] = stamp
                    cur, nu = _push(cur, nu, j)
        else:
            keep[m] = i
            m += 1
            stamp += 1
            nu = 0
            for t in range(indptr[i], indptr[i + 1]):
                j = indices[t]
                if mark[j] != stamp:
                    mark[j] = stamp
                    cur, nu = _push(cur, nu, j)
    keep[m] = n - 1
    return keep[: m + 1]


def prune_waypoints(path: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Drop interior waypoints that the path does not need (never makes it longer).

    Waypoint ``i`` goes when every sensor within range of its two segments -- among those
    whose service depends on them, i.e. within range of the original segments they replace
    -- is within range of the straight segment from its predecessor to its successor;
    sensors served elsewhere stay served because the other segments do not change.
    Neighbour lists from a KD-tree and a numba sweep: O((N + P) log N) for bounded overlap.
    """
    p = np.ascontiguousarray(path, dtype=np.float64).reshape(-1, 2)
    c = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)
    r = np.asarray(radii, float).reshape(-1)
    if len(p) <= 2 or len(c) == 0:
        return p.copy()
    rt = np.ascontiguousarray(r, dtype=np.float64)
    indices, cnt = _near_filter(p, c, rt, 0, *_segment_candidates(p, c, _reach(p, c, r)))
    indptr = np.zeros(len(cnt) + 1, dtype=np.int64)
    np.cumsum(cnt, out=indptr[1:])
    return p[_prune_kernel(p, c, rt, indptr, indices)]
