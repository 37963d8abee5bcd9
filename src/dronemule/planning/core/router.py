"""Shortest paths around no-fly zones and inside a fence: a visibility graph router.

:class:`ZoneRouter` turns :class:`~dronemule.planning.core.zones.Zones` into one forbidden
region -- the zones buffered by ``buffer_m`` (grown so that the polygon contains the exact
buffer), united, plus the outside of the fence shrunk by ``buffer_m`` -- and answers every
geometric question of the planners about it, many queries at a time.

Shortest free paths bend only at convex corners of the obstacles, and a segment of one can
lie on such a path only if it is tangent to the obstacle at both ends (the corner's two ring
neighbours on one side of its line). The graph holds those corners and the unblocked tangent
segments between them; its chains (corners with only two edges, e.g. along a circle) are
contracted to edges between the other corners, the hubs, which get all-pairs distances
(Dijkstra). A query ``a -> b`` that is blocked joins ``a`` and ``b`` to the corners visible and
tangent from them: ``min |a u| + D[u, v] + |v b|``, a chain corner reaching the hubs at its
chain's ends. Blocking tests use the forbidden region shrunk by :data:`TOL` (1 cm), so legs
along its boundary or through its corners are free; they run in numba over a uniform grid of
the shrunk region's edges.

The buffers use mitre joins (limit :data:`MITRE_LIMIT`) rather than round ones: a mitre or
bevel contains the exact round buffer with one or two vertices per corner, so the buffered
polygon holds the exact buffer without extra vertices on the arcs.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numba import njit, prange
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import shortest_path
from shapely.geometry.base import BaseGeometry

from dronemule.errors import InfeasibleError, InputError

if TYPE_CHECKING:
    from .zones import Zones

__all__ = ["DISK_VERTICES", "MAX_HUBS", "MITRE_LIMIT", "TOL", "ZoneRouter"]

#: Blocking tolerance (m): a segment is blocked when it meets the forbidden region shrunk by it.
TOL = 1e-2

#: Mitre limit of the buffers: corners turning by up to ~49 degrees get one mitre vertex, sharper
#: ones a bevel at 1.1 buffers; both contain the exact (round) buffer with few vertices.
MITRE_LIMIT = 1.1

#: Extra buffer (m) on top of ``buffer_m`` against rounding.
MARGIN = 1e-3

#: Vertices of the polygon inscribed in a disk's circle in :meth:`ZoneRouter.free_region`.
DISK_VERTICES = 64

#: Shrink (m) of the free region before points are taken on its boundary, so that rounding
#: cannot put them inside the forbidden region.
EDGE_EPS = 1e-4

#: Tangent test slack (m): a neighbour this close to the segment's line counts as on it.
TANGENT_EPS = 1e-6

#: Work items from which the kernels run in parallel: below, starting the threads (and, on a
#: shared machine, waiting for them) dominates: the local search's calls of ~600 segments took
#: 10 ms each in parallel at load 2.5 on 2 cores, 0.1 ms serial
PARALLEL_MIN = 32_768

#: Most hubs the all-pairs matrices may have (12 bytes each pair: 8,000 hubs take 770 MB and
#: tens of seconds); more is refused as input too complex rather than exhausting memory.
MAX_HUBS = 8000


def _xy(P: object, name: str = "points") -> np.ndarray:
    """``P`` as a contiguous (m, 2) float64 array."""
    a = np.ascontiguousarray(np.asarray(P, dtype=np.float64))
    if a.ndim == 1:
        a = a.reshape(-1, 2)
    if a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f"{name} must be an (m, 2) array, got shape {a.shape}")
    return a


def _pt(p: object) -> np.ndarray:
    """``p`` as a (2,) float64 array."""
    a = np.asarray(p, dtype=np.float64).reshape(-1)
    if a.shape != (2,):
        raise ValueError(f"a point must have 2 coordinates, got {a.shape}")
    return a


@njit(cache=True, nogil=True)
def _tangent_at(ox: float, oy: float, dx: float, dy: float, px: float, py: float,
                nx: float, ny: float, eps: float) -> bool:
    """Whether the line through ``o`` with direction ``d`` has both ``p`` and ``n`` on one side
    (non-strictly, with slack ``eps`` in metres): it supports the corner ``o``."""
    s1 = dx * (py - oy) - dy * (px - ox)
    s2 = dx * (ny - oy) - dy * (nx - ox)
    if s1 * s2 >= 0.0:
        return True
    t = eps * eps * (dx * dx + dy * dy)
    return s1 * s1 <= t or s2 * s2 <= t


@njit(cache=True, nogil=True)
def _pair_count(X: np.ndarray, PX: np.ndarray, NX: np.ndarray, eps: float,
                out: np.ndarray) -> int:
    """Pairs ``i < j`` of corners with the segment tangent at both ends; written to ``out``
    (k, 2) when it has rows, only counted otherwise."""
    n = X.shape[0]
    write = out.shape[0] > 0
    k = 0
    for i in range(n):
        xi, yi = X[i, 0], X[i, 1]
        for j in range(i + 1, n):
            dx, dy = X[j, 0] - xi, X[j, 1] - yi
            if not _tangent_at(xi, yi, dx, dy, PX[i, 0], PX[i, 1], NX[i, 0], NX[i, 1], eps):
                continue
            if not _tangent_at(X[j, 0], X[j, 1], dx, dy, PX[j, 0], PX[j, 1], NX[j, 0],
                               NX[j, 1], eps):
                continue
            if write:
                out[k, 0] = i
                out[k, 1] = j
            k += 1
    return k


def _tangent_pairs(X: np.ndarray, PX: np.ndarray, NX: np.ndarray) -> np.ndarray:
    """(k, 2) int64 corner pairs ``i < j`` whose segment is tangent at both corners."""
    k = _pair_count(X, PX, NX, TANGENT_EPS, np.zeros((0, 2), np.int64))
    out = np.empty((max(k, 1), 2), np.int64)
    _pair_count(X, PX, NX, TANGENT_EPS, out)
    return out[:k]


@njit(cache=True, nogil=True)
def _tangent_count(qx: float, qy: float, K: np.ndarray, eps2: float) -> int:
    """How many corners ``u`` (rows of ``K``: x, y, prev - u, next - u) have the segment
    ``q -> u`` tangent at ``u`` (branch-free, so the loop vectorises)."""
    c = 0
    for u in range(K.shape[1]):
        dx, dy = K[0, u] - qx, K[1, u] - qy
        s1 = dx * K[3, u] - dy * K[2, u]
        s2 = dx * K[5, u] - dy * K[4, u]
        t = eps2 * (dx * dx + dy * dy)
        c += (s1 * s2 >= 0.0) | (s1 * s1 <= t) | (s2 * s2 <= t)
    return c


@njit(cache=True, nogil=True)
def _tangent_fill(qx: float, qy: float, K: np.ndarray, eps2: float, mask: np.ndarray,
                  idx: np.ndarray, k: int) -> None:
    """Write the corners counted by :func:`_tangent_count` to ``idx[k:]`` (through ``mask``,
    a scratch bool[n]: the flags vectorise, the scan is cheap)."""
    for u in range(K.shape[1]):
        dx, dy = K[0, u] - qx, K[1, u] - qy
        s1 = dx * K[3, u] - dy * K[2, u]
        s2 = dx * K[5, u] - dy * K[4, u]
        t = eps2 * (dx * dx + dy * dy)
        mask[u] = (s1 * s2 >= 0.0) | (s1 * s1 <= t) | (s2 * s2 <= t)
    for u in range(K.shape[1]):
        if mask[u]:
            idx[k] = u
            k += 1


@njit(cache=True, nogil=True)
def _point_tangents_ser(Q: np.ndarray, K: np.ndarray, eps2: float
                        ) -> tuple[np.ndarray, np.ndarray]:
    """CSR ``(ptr, idx)`` of the corners ``u`` with segment ``Q[q] -> u`` tangent at ``u``."""
    nq = Q.shape[0]
    ptr = np.zeros(nq + 1, np.int64)
    for q in range(nq):
        ptr[q + 1] = ptr[q] + _tangent_count(Q[q, 0], Q[q, 1], K, eps2)
    idx = np.empty(ptr[-1], np.int64)
    mask = np.empty(K.shape[1], np.bool_)
    for q in range(nq):
        _tangent_fill(Q[q, 0], Q[q, 1], K, eps2, mask, idx, ptr[q])
    return ptr, idx


@njit(cache=True, nogil=True, parallel=True)
def _point_tangents_par(Q: np.ndarray, K: np.ndarray, eps2: float
                        ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_point_tangents_ser` in parallel over the points (in chunks of 64)."""
    nq = Q.shape[0]
    cnt = np.zeros(nq + 1, np.int64)
    for q in prange(nq):
        cnt[q + 1] = _tangent_count(Q[q, 0], Q[q, 1], K, eps2)
    ptr = np.cumsum(cnt)
    idx = np.empty(ptr[-1], np.int64)
    for c in prange((nq + 63) // 64):
        mask = np.empty(K.shape[1], np.bool_)
        for q in range(64 * c, min(nq, 64 * c + 64)):
            _tangent_fill(Q[q, 0], Q[q, 1], K, eps2, mask, idx, ptr[q])
    return ptr, idx


@njit(cache=True, nogil=True)
def _cells(ax: float, ay: float, bx: float, by: float, x0: float, y0: float, h: float,
           nx: int, ny: int, out: np.ndarray) -> int:
    """The grid cells (``iy * nx + ix``) the segment ``a b`` may touch, written to ``out``
    (returns how many; -1 when ``out`` is too short): column by column, each column's y-range of
    the segment padded by ``1e-6 h`` against rounding, so the cover is conservative."""
    pad = 1e-6 * h
    xl, xr = min(ax, bx), max(ax, bx)
    if xr + pad < x0 or xl - pad > x0 + nx * h:
        return 0
    ix0 = max(0, min(nx - 1, int(math.floor((xl - pad - x0) / h))))
    ix1 = max(0, min(nx - 1, int(math.floor((xr + pad - x0) / h))))
    dx = bx - ax
    k = 0
    for ix in range(ix0, ix1 + 1):
        if dx != 0.0:
            c0 = min(max(x0 + ix * h, xl), xr)
            c1 = min(max(x0 + (ix + 1) * h, xl), xr)
            ya = ay + (c0 - ax) * (by - ay) / dx
            yb = ay + (c1 - ax) * (by - ay) / dx
            ylo, yhi = min(ya, yb), max(ya, yb)
        else:
            ylo, yhi = min(ay, by), max(ay, by)
        if yhi + pad < y0 or ylo - pad > y0 + ny * h:
            continue
        iy0 = max(0, min(ny - 1, int(math.floor((ylo - pad - y0) / h))))
        iy1 = max(0, min(ny - 1, int(math.floor((yhi + pad - y0) / h))))
        for iy in range(iy0, iy1 + 1):
            if k >= out.shape[0]:
                return -1
            out[k] = iy * nx + ix
            k += 1
    return k


@njit(cache=True, nogil=True)
def _grid_build(E: np.ndarray, x0: float, y0: float, h: float, nx: int, ny: int
                ) -> tuple[np.ndarray, np.ndarray]:
    """CSR ``(ptr, edges)`` of the edges ``E[e] = (x1, y1, x2, y2)`` registered in every cell
    they may touch (see :func:`_cells`)."""
    ne = E.shape[0]
    buf = np.empty(nx * ny + nx + ny + 8, np.int64)
    cnt = np.zeros(nx * ny + 1, np.int64)
    for e in range(ne):
        k = _cells(E[e, 0], E[e, 1], E[e, 2], E[e, 3], x0, y0, h, nx, ny, buf)
        for i in range(k):
            cnt[buf[i] + 1] += 1
    ptr = np.cumsum(cnt)
    fill = ptr[:-1].copy()
    edges = np.empty(ptr[-1], np.int64)
    for e in range(ne):
        k = _cells(E[e, 0], E[e, 1], E[e, 2], E[e, 3], x0, y0, h, nx, ny, buf)
        for i in range(k):
            edges[fill[buf[i]]] = e
            fill[buf[i]] += 1
    return ptr, edges


@njit(cache=True, nogil=True)
def _seg_meets(ax: float, ay: float, bx: float, by: float, cx: float, cy: float, dx: float,
               dy: float) -> bool:
    """Whether the closed segments ``a b`` and ``c d`` share a point (orientation tests)."""
    ux, uy = bx - ax, by - ay
    o1 = ux * (cy - ay) - uy * (cx - ax)
    o2 = ux * (dy - ay) - uy * (dx - ax)
    if (o1 > 0.0 and o2 > 0.0) or (o1 < 0.0 and o2 < 0.0):
        return False
    vx, vy = dx - cx, dy - cy
    o3 = vx * (ay - cy) - vy * (ax - cx)
    o4 = vx * (by - cy) - vy * (bx - cx)
    if (o3 > 0.0 and o4 > 0.0) or (o3 < 0.0 and o4 < 0.0):
        return False
    if o1 == 0.0 and o2 == 0.0:
        # collinear (or degenerate): the bounding boxes must overlap
        return (min(ax, bx) <= max(cx, dx) and min(cx, dx) <= max(ax, bx)
                and min(ay, by) <= max(cy, dy) and min(cy, dy) <= max(ay, by))
    return True


@njit(cache=True, nogil=True)
def _crosses(ax: float, ay: float, bx: float, by: float, E: np.ndarray, x0: float, y0: float,
             h: float, nx: int, ny: int, gptr: np.ndarray, gedge: np.ndarray) -> int:
    """The first grid edge segment ``a b`` meets (-1 for none): the cells it may touch (as in
    :func:`_cells`), walked from ``a``."""
    pad = 1e-6 * h
    xl, xr = min(ax, bx), max(ax, bx)
    if xr + pad < x0 or xl - pad > x0 + nx * h:
        return -1
    ix0 = max(0, min(nx - 1, int(math.floor((xl - pad - x0) / h))))
    ix1 = max(0, min(nx - 1, int(math.floor((xr + pad - x0) / h))))
    dx = bx - ax
    fwd = ax <= bx
    up = ay <= by
    for t in range(ix1 - ix0 + 1):
        ix = ix0 + t if fwd else ix1 - t
        if dx != 0.0:
            c0 = min(max(x0 + ix * h, xl), xr)
            c1 = min(max(x0 + (ix + 1) * h, xl), xr)
            ya = ay + (c0 - ax) * (by - ay) / dx
            yb = ay + (c1 - ax) * (by - ay) / dx
            ylo, yhi = min(ya, yb), max(ya, yb)
        else:
            ylo, yhi = min(ay, by), max(ay, by)
        if yhi + pad < y0 or ylo - pad > y0 + ny * h:
            continue
        iy0 = max(0, min(ny - 1, int(math.floor((ylo - pad - y0) / h))))
        iy1 = max(0, min(ny - 1, int(math.floor((yhi + pad - y0) / h))))
        for r in range(iy1 - iy0 + 1):
            c = (iy0 + r if up else iy1 - r) * nx + ix
            for s in range(gptr[c], gptr[c + 1]):
                e = gedge[s]
                if _seg_meets(ax, ay, bx, by, E[e, 0], E[e, 1], E[e, 2], E[e, 3]):
                    return e
    return -1


@njit(cache=True, nogil=True)
def _crosses_ser(A: np.ndarray, B: np.ndarray, E: np.ndarray, x0: float, y0: float, h: float,
                 nx: int, ny: int, gptr: np.ndarray, gedge: np.ndarray) -> np.ndarray:
    """bool[m]: segment ``A[i] B[i]`` meets one of the grid's edges."""
    out = np.zeros(A.shape[0], np.bool_)
    for i in range(A.shape[0]):
        out[i] = _crosses(A[i, 0], A[i, 1], B[i, 0], B[i, 1], E, x0, y0, h, nx, ny, gptr,
                          gedge) >= 0
    return out


@njit(cache=True, nogil=True, parallel=True)
def _crosses_par(A: np.ndarray, B: np.ndarray, E: np.ndarray, x0: float, y0: float, h: float,
                 nx: int, ny: int, gptr: np.ndarray, gedge: np.ndarray) -> np.ndarray:
    """:func:`_crosses_ser` in parallel."""
    out = np.zeros(A.shape[0], np.bool_)
    for i in prange(A.shape[0]):
        out[i] = _crosses(A[i, 0], A[i, 1], B[i, 0], B[i, 1], E, x0, y0, h, nx, ny, gptr,
                          gedge) >= 0
    return out


@njit(cache=True, nogil=True)
def _visible_point(Q: np.ndarray, q: int, ptr: np.ndarray, idx: np.ndarray, X: np.ndarray,
                   E: np.ndarray, x0: float, y0: float, h: float, nx: int, ny: int,
                   gptr: np.ndarray, gedge: np.ndarray, ok: np.ndarray) -> None:
    """``ok[s]`` for ``ptr[q] <= s < ptr[q + 1]``: segment ``Q[q] -> X[idx[s]]`` meets no grid
    edge. The last two blocking edges are tried first: they often block the next segment."""
    ax, ay = Q[q, 0], Q[q, 1]
    e0, e1 = -1, -1
    for s in range(ptr[q], ptr[q + 1]):
        bx, by = X[idx[s], 0], X[idx[s], 1]
        if e0 >= 0 and _seg_meets(ax, ay, bx, by, E[e0, 0], E[e0, 1], E[e0, 2], E[e0, 3]):
            continue
        if e1 >= 0 and _seg_meets(ax, ay, bx, by, E[e1, 0], E[e1, 1], E[e1, 2], E[e1, 3]):
            continue
        e = _crosses(ax, ay, bx, by, E, x0, y0, h, nx, ny, gptr, gedge)
        if e >= 0:
            e0, e1 = e, e0
        else:
            ok[s] = True


@njit(cache=True, nogil=True)
def _visible_ser(Q: np.ndarray, ptr: np.ndarray, idx: np.ndarray, X: np.ndarray,
                 E: np.ndarray, x0: float, y0: float, h: float, nx: int, ny: int,
                 gptr: np.ndarray, gedge: np.ndarray) -> np.ndarray:
    """bool[len(idx)]: segment ``Q[q] -> X[idx[s]]`` (``ptr[q] <= s < ptr[q + 1]``) meets no
    edge of the grid."""
    ok = np.zeros(idx.shape[0], np.bool_)
    for q in range(Q.shape[0]):
        _visible_point(Q, q, ptr, idx, X, E, x0, y0, h, nx, ny, gptr, gedge, ok)
    return ok


@njit(cache=True, nogil=True, parallel=True)
def _visible_par(Q: np.ndarray, ptr: np.ndarray, idx: np.ndarray, X: np.ndarray,
                 E: np.ndarray, x0: float, y0: float, h: float, nx: int, ny: int,
                 gptr: np.ndarray, gedge: np.ndarray) -> np.ndarray:
    """:func:`_visible_ser` in parallel over the points."""
    ok = np.zeros(idx.shape[0], np.bool_)
    for q in prange(Q.shape[0]):
        _visible_point(Q, q, ptr, idx, X, E, x0, y0, h, nx, ny, gptr, gedge, ok)
    return ok


@njit(cache=True, nogil=True)
def _compact(Q: np.ndarray, X: np.ndarray, ptr: np.ndarray, idx: np.ndarray, ok: np.ndarray,
             inside: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR ``(ptr, idx, dist)`` of the entries with ``ok`` of points not ``inside``, with the
    distances ``|Q[q] X[idx]|``."""
    nq = Q.shape[0]
    out_ptr = np.zeros(nq + 1, np.int64)
    n = 0
    for q in range(nq):
        if not inside[q]:
            for s in range(ptr[q], ptr[q + 1]):
                n += ok[s]
        out_ptr[q + 1] = n
    out_idx = np.empty(n, np.int64)
    out_d = np.empty(n)
    k = 0
    for q in range(nq):
        if inside[q]:
            continue
        for s in range(ptr[q], ptr[q + 1]):
            if ok[s]:
                u = idx[s]
                out_idx[k] = u
                out_d[k] = math.hypot(X[u, 0] - Q[q, 0], X[u, 1] - Q[q, 1])
                k += 1
    return out_ptr, out_idx, out_d


@njit(cache=True, nogil=True)
def _combine_one(a: int, b: int, ptr: np.ndarray, vidx: np.ndarray, vdist: np.ndarray,
                 D: np.ndarray, hub: np.ndarray, chain: np.ndarray, pos: np.ndarray,
                 cstart: np.ndarray, cend: np.ndarray, clen: np.ndarray
                 ) -> tuple[float, int, int, int, int]:
    """``min |a u| + d(u, v) + |v b|`` over the corners ``u`` visible from query point a and
    ``v`` visible from b (CSR ``ptr, vidx, vdist``), with ``d`` through the hub distances ``D``
    (a chain corner reaches the hubs at its chain's ends, or ``v`` along the chain).

    Returns the length, ``u``, ``v`` and the sides of the chains left (0: towards the start
    hub, 1: towards the end hub; 0 for hubs; -1, -1 when ``u`` and ``v`` meet along a chain).
    """
    val, bu, bv, su, sv = np.inf, -1, -1, 0, 0
    for s in range(ptr[a], ptr[a + 1]):
        u, du = vidx[s], vdist[s]
        if du >= val:
            continue
        cu = chain[u]
        if cu < 0:
            h0, r0, h1, r1 = hub[u], du, -1, np.inf
        else:
            h0, r0 = cstart[cu], du + pos[u]
            h1, r1 = cend[cu], du + clen[cu] - pos[u]
        for t in range(ptr[b], ptr[b + 1]):
            v, dv = vidx[t], vdist[t]
            cv = chain[v]
            if cv < 0:
                g0, q0, g1, q1 = hub[v], dv, -1, np.inf
            else:
                g0, q0 = cstart[cv], dv + pos[v]
                g1, q1 = cend[cv], dv + clen[cv] - pos[v]
                if cv == cu:
                    w = du + abs(pos[u] - pos[v]) + dv
                    if w < val:
                        val, bu, bv, su, sv = w, u, v, -1, -1
            w = r0 + D[h0, g0] + q0
            if w < val:
                val, bu, bv, su, sv = w, u, v, 0, 0
            if g1 >= 0:
                w = r0 + D[h0, g1] + q1
                if w < val:
                    val, bu, bv, su, sv = w, u, v, 0, 1
            if h1 >= 0:
                w = r1 + D[h1, g0] + q0
                if w < val:
                    val, bu, bv, su, sv = w, u, v, 1, 0
                if g1 >= 0:
                    w = r1 + D[h1, g1] + q1
                    if w < val:
                        val, bu, bv, su, sv = w, u, v, 1, 1
    return val, bu, bv, su, sv


@njit(cache=True, nogil=True)
def _combine_ser(ia: np.ndarray, ib: np.ndarray, ptr: np.ndarray, vidx: np.ndarray,
                 vdist: np.ndarray, D: np.ndarray, hub: np.ndarray, chain: np.ndarray,
                 pos: np.ndarray, cstart: np.ndarray, cend: np.ndarray, clen: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_combine_one` for the pairs ``(ia[k], ib[k])`` (inf and -1 without a path)."""
    m = ia.shape[0]
    best = np.full(m, np.inf)
    out = np.full((4, m), -1, np.int64)
    for k in range(m):
        best[k], out[0, k], out[1, k], out[2, k], out[3, k] = _combine_one(
            ia[k], ib[k], ptr, vidx, vdist, D, hub, chain, pos, cstart, cend, clen)
    return best, out[0], out[1], out[2], out[3]


@njit(cache=True, nogil=True, parallel=True)
def _combine_par(ia: np.ndarray, ib: np.ndarray, ptr: np.ndarray, vidx: np.ndarray,
                 vdist: np.ndarray, D: np.ndarray, hub: np.ndarray, chain: np.ndarray,
                 pos: np.ndarray, cstart: np.ndarray, cend: np.ndarray, clen: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_combine_ser` in parallel."""
    m = ia.shape[0]
    best = np.full(m, np.inf)
    out = np.full((4, m), -1, np.int64)
    for k in prange(m):
        best[k], out[0, k], out[1, k], out[2, k], out[3, k] = _combine_one(
            ia[k], ib[k], ptr, vidx, vdist, D, hub, chain, pos, cstart, cend, clen)
    return best, out[0], out[1], out[2], out[3]


class ZoneRouter:
    """Shortest free paths, free points and conflict checks for :class:`Zones` (see the module
    docstring for the method).

    Attributes
    ----------
    forbidden : shapely geometry
        The zones buffered by ``buffer_m`` and united, plus the outside of the fence shrunk
        by ``buffer_m`` (represented up to a box far around the fence): the flight never
        enters its interior.
    vertices : (n, 2) float array
        The graph's corners (convex corners of the obstacles).
    hubs : (h,) int array
        The corners that are not inside a chain of the graph (a chain: corners with just two
        graph edges, e.g. along a circle); chains are contracted to edges between hubs.
    dist : (h, h) float array
        Shortest free path lengths between hubs (inf between unconnected ones).
    n_edges : int
        Edges of the visibility graph between corners.
    """

    def __init__(self, zones: Zones) -> None:
        self.zones = zones
        b = float(zones.buffer_m)
        self._given = np.array([shapely.Polygon(p) for p in zones.polygons], dtype=object)
        self._fence_given = None if zones.fence is None else shapely.Polygon(zones.fence)
        grow = b + MARGIN if b > 0.0 else 0.0
        if len(self._given):
            bufd = self._given if grow == 0.0 else shapely.buffer(
                self._given, grow, join_style="mitre", mitre_limit=MITRE_LIMIT)
            union = shapely.unary_union(bufd)
        else:
            union = shapely.Polygon()
        self._box: BaseGeometry | None = None
        if self._fence_given is not None:
            fence = self._fence_given if grow == 0.0 else self._fence_given.buffer(
                -grow, join_style="mitre", mitre_limit=MITRE_LIMIT)
            free = fence.difference(union)
            x0, y0, x1, y1 = self._fence_given.bounds
            pad = 10.0 * max(x1 - x0, y1 - y0) + 1e4
            self._box = shapely.box(x0 - pad, y0 - pad, x1 + pad, y1 + pad)
            forbidden = self._box.difference(free)
        else:
            forbidden = union
        self.forbidden: BaseGeometry = forbidden
        self._shrunk: BaseGeometry = forbidden.buffer(-TOL)
        shapely.prepare(self.forbidden)
        shapely.prepare(self._shrunk)
        if self._box is not None:
            shapely.prepare(self._box)
        self._build_grid()
        self._build_graph()

    # ------------------------------------------------------------------ construction

    def _rings(self) -> list[np.ndarray]:
        """The boundary rings of ``forbidden`` as open (k, 2) arrays with the forbidden side on
        the left (exteriors counter-clockwise, holes clockwise), without the far box."""
        geom = shapely.orient_polygons(self.forbidden)
        rings = []
        for part in shapely.get_parts(geom):
            if part.is_empty:
                continue
            ext = np.asarray(part.exterior.coords)[:-1]
            if self._box is None or part.exterior.bounds != self._box.bounds:
                rings.append(ext)
            rings.extend(np.asarray(h.coords)[:-1] for h in part.interiors)
        return [r for r in rings if len(r) >= 3]

    def _build_grid(self) -> None:
        """The edges of ``forbidden`` shrunk by :data:`TOL` (but the far box) in a uniform grid:
        the blocking test of :meth:`blocked` and the visibility queries."""
        rings = shapely.get_rings(shapely.get_parts(self._shrunk))
        if self._box is not None and len(rings):
            # the far box's ring (shrunk): it reaches within a metre of the box's left side
            rings = rings[shapely.bounds(rings)[:, 0] > self._box.bounds[0] + 1.0]
        segs = []
        for ring in rings:
            c = shapely.get_coordinates(ring)
            segs.append(np.hstack([c[:-1], c[1:]]))
        E = np.ascontiguousarray(np.vstack(segs) if segs else np.zeros((0, 4)))
        self._edges = E
        if len(E):
            lo = np.minimum(E[:, :2].min(axis=0), E[:, 2:].min(axis=0))
            hi = np.maximum(E[:, :2].max(axis=0), E[:, 2:].max(axis=0))
        else:
            lo, hi = np.zeros(2), np.ones(2)
        span = np.maximum(hi - lo, 1e-3)
        h = max(math.sqrt(span[0] * span[1] / max(1, 2 * len(E))), float(span.max()) / 4096,
                1e-3)
        nx, ny = (int(v) for v in np.ceil(span / h) + 1)
        self._grid = (float(lo[0] - h / 2), float(lo[1] - h / 2), float(h), nx, ny)
        self._gptr, self._gedge = _grid_build(E, *self._grid)

    def _build_graph(self) -> None:
        """Corners, tangent unblocked edges and the all-pairs distances between corners."""
        X, PX, NX = [], [], []
        for ring in self._rings():
            prev, nxt = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
            e1, e2 = ring - prev, nxt - ring
            convex = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] > 0.0
            X.append(ring[convex])
            PX.append(prev[convex])
            NX.append(nxt[convex])
        empty = np.zeros((0, 2))
        self.vertices = np.ascontiguousarray(np.concatenate(X) if X else empty)
        self._prev = np.ascontiguousarray(np.concatenate(PX) if PX else empty)
        self._next = np.ascontiguousarray(np.concatenate(NX) if NX else empty)
        self._corners = np.ascontiguousarray(np.vstack(
            [self.vertices.T, (self._prev - self.vertices).T, (self._next - self.vertices).T]))
        pairs = _tangent_pairs(self.vertices, self._prev, self._next)
        ok = ~self._blocked_raw(self.vertices[pairs[:, 0]], self.vertices[pairs[:, 1]])
        pairs = pairs[ok]
        self.n_edges = len(pairs)
        w = np.hypot(*(self.vertices[pairs[:, 0]] - self.vertices[pairs[:, 1]]).T)
        self._contract(pairs, w)

    def _contract(self, pairs: np.ndarray, w: np.ndarray) -> None:
        """Contract the graph's chains (corners of degree 2, e.g. along a circle) to edges
        between hubs (the other corners, one per pure cycle), and compute the all-pairs
        distances between hubs: far fewer than corners, so the matrix stays small."""
        n = len(self.vertices)
        deg = np.bincount(pairs.ravel(), minlength=n)
        src = np.concatenate([pairs[:, 0], pairs[:, 1]])
        order = np.argsort(src, kind="stable")
        adj = np.concatenate([pairs[:, 1], pairs[:, 0]])[order].tolist()
        adjw = np.concatenate([w, w])[order].tolist()
        first = np.zeros(n + 1, np.int64)
        np.cumsum(deg, out=first[1:])
        start = first.tolist()
        is_hub = (deg != 2).tolist()
        chain = [-1] * n
        pos = [0.0] * n
        rank = [0] * n
        c_start: list[int] = []
        c_end: list[int] = []
        c_len: list[float] = []
        c_nodes: list[list[int]] = []

        def walk(h: int, k: int) -> None:
            """Follow the chain leaving hub ``h`` by adjacency entry ``k`` to the next hub."""
            prev, cur, acc = h, adj[k], adjw[k]
            if is_hub[cur] or chain[cur] >= 0:
                return
            cid = len(c_start)
            nodes: list[int] = []
            while not is_hub[cur]:
                chain[cur], pos[cur], rank[cur] = cid, acc, len(nodes)
                nodes.append(cur)
                e = start[cur] if adj[start[cur]] != prev else start[cur] + 1
                prev, cur = cur, adj[e]
                acc += adjw[e]
            c_start.append(h)
            c_end.append(cur)
            c_len.append(acc)
            c_nodes.append(nodes)

        for h in range(n):
            if is_hub[h]:
                for k in range(start[h], start[h + 1]):
                    walk(h, k)
        for x in range(n):
            if not is_hub[x] and chain[x] < 0:
                # a pure cycle: one of its corners becomes its hub
                is_hub[x] = True
                walk(x, start[x])
        hubs = np.flatnonzero(is_hub)
        hub_of = np.full(n, -1, np.int64)
        hub_of[hubs] = np.arange(len(hubs))
        # hub graph: direct edges between hubs and the chains between distinct hubs
        hi, hj = hub_of[pairs[:, 0]], hub_of[pairs[:, 1]]
        direct = (hi >= 0) & (hj >= 0)
        cs, ce = hub_of[np.array(c_start, np.int64)], hub_of[np.array(c_end, np.int64)]
        ei = np.concatenate([hi[direct], cs])
        ej = np.concatenate([hj[direct], ce])
        ew = np.concatenate([w[direct], np.array(c_len)])
        ec = np.concatenate([np.full(int(direct.sum()), -1, np.int64),
                             np.arange(len(c_start), dtype=np.int64)])
        keep = ei != ej
        ei, ej, ew, ec = ei[keep], ej[keep], ew[keep], ec[keep]
        lo, hi2 = np.minimum(ei, ej), np.maximum(ei, ej)
        order = np.lexsort((ew, hi2, lo))
        lo, hi2, ew, ec, ei = lo[order], hi2[order], ew[order], ec[order], ei[order]
        first_of = np.ones(len(lo), dtype=bool)
        first_of[1:] = (lo[1:] != lo[:-1]) | (hi2[1:] != hi2[:-1])
        lo, hi2, ew, ec = lo[first_of], hi2[first_of], ew[first_of], ec[first_of]
        H = len(hubs)
        if H > MAX_HUBS:
            raise InputError(f"the no-fly zones are too complex to route around: {H} corners "
                             f"of the visibility graph (at most {MAX_HUBS}); use fewer zones "
                             "or polygons with fewer vertices", field="polygons")
        # zero-length edges (coincident corners) must survive the sparse format
        graph = coo_matrix((np.maximum(ew, 1e-300), (lo, hi2)), shape=(H, H)).tocsr()
        if H:
            dist, pred = shortest_path(graph, method="D", directed=False,
                                       return_predecessors=True)
        else:
            dist, pred = np.zeros((0, 0)), np.zeros((0, 0), np.int32)
        self.dist: np.ndarray = np.ascontiguousarray(dist)
        self._pred: np.ndarray = pred
        self.hubs: np.ndarray = hubs
        self._hub_of = hub_of
        self._chain = np.array(chain, np.int64)
        self._pos = np.array(pos, np.float64)
        self._rank = rank
        self._cstart = cs.astype(np.int64)
        self._cend = ce.astype(np.int64)
        self._clen = np.array(c_len, np.float64)
        self._cnodes = c_nodes
        self._edge_chain = {(int(x), int(y)): int(c) for x, y, c in zip(lo, hi2, ec)}

    # ------------------------------------------------------------------ points and segments

    def allowed(self, P: np.ndarray) -> np.ndarray:
        """bool[m]: the point is not in the interior of ``forbidden`` (its boundary is allowed)."""
        P = _xy(P)
        ok = ~shapely.contains_xy(self.forbidden, P[:, 0], P[:, 1])
        if self._box is not None:
            ok &= shapely.contains_xy(self._box, P[:, 0], P[:, 1])
        return np.asarray(ok, dtype=bool)

    def _blocked_raw(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """bool[m]: segment ``A[i] B[i]`` meets ``forbidden`` shrunk by :data:`TOL`."""
        if len(A) == 0:
            return np.zeros(0, dtype=bool)
        A, B = np.ascontiguousarray(A), np.ascontiguousarray(B)
        crosses = _crosses_par if len(A) >= PARALLEL_MIN else _crosses_ser
        hit = crosses(A, B, self._edges, *self._grid, self._gptr, self._gedge)
        hit |= shapely.intersects_xy(self._shrunk, A[:, 0], A[:, 1])
        hit |= shapely.intersects_xy(self._shrunk, B[:, 0], B[:, 1])
        if self._box is not None:
            hit |= ~shapely.contains_xy(self._box, A[:, 0], A[:, 1])
            hit |= ~shapely.contains_xy(self._box, B[:, 0], B[:, 1])
        return hit

    def blocked(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """bool[m]: segment ``A[i] -> B[i]`` enters the interior of ``forbidden`` (segments along
        or touching its boundary are not blocked: the test is against ``forbidden`` shrunk by
        :data:`TOL`)."""
        A, B = _xy(A, "A"), _xy(B, "B")
        if A.shape != B.shape:
            raise ValueError(f"A and B differ in shape: {A.shape} and {B.shape}")
        return self._blocked_raw(A, B)

    def _visible(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CSR ``(ptr, idx, dist)`` of the corners tangent-visible from each point ``Q[q]``
        (none from points inside ``forbidden`` shrunk by :data:`TOL`)."""
        par = len(Q) >= PARALLEL_MIN // 16
        tangents = _point_tangents_par if par else _point_tangents_ser
        visible = _visible_par if par else _visible_ser
        ptr, idx = tangents(Q, self._corners, TANGENT_EPS ** 2)
        ok = visible(Q, ptr, idx, self.vertices, self._edges, *self._grid, self._gptr,
                     self._gedge)
        inside = shapely.intersects_xy(self._shrunk, Q[:, 0], Q[:, 1])
        if self._box is not None:
            inside |= ~shapely.contains_xy(self._box, Q[:, 0], Q[:, 1])
        return _compact(Q, self.vertices, ptr, idx, ok, np.asarray(inside, dtype=np.bool_))

    def _solve(self, A: np.ndarray, B: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Graph distances of the pairs ``A[i] -> B[i]`` (assumed blocked) with the first and
        last corner of each path and the chain sides taken (see :func:`_combine_one`)."""
        if len(A) == 0 or len(self.vertices) == 0:
            m = len(A)
            none = np.full(m, -1, np.int64)
            return np.full(m, np.inf), none, none, none, none
        Q, inv = np.unique(np.concatenate([A, B]), axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        ptr, idx, vd = self._visible(np.ascontiguousarray(Q))
        m = len(A)
        combine = _combine_par if m >= PARALLEL_MIN else _combine_ser
        return combine(inv[:m], inv[m:], ptr, idx, vd, self.dist, self._hub_of, self._chain,
                       self._pos, self._cstart, self._cend, self._clen)

    def distances(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """float[m]: shortest free path length ``A[i] -> B[i]`` (the Euclidean distance when the
        segment is not blocked, inf when no free path exists)."""
        A, B = _xy(A, "A"), _xy(B, "B")
        if A.shape != B.shape:
            raise ValueError(f"A and B differ in shape: {A.shape} and {B.shape}")
        d = np.hypot(*(B - A).T)
        blk = self._blocked_raw(A, B)
        if blk.any():
            d[blk] = self._solve(A[blk], B[blk])[0]
        return d

    def _to_hub(self, u: int, side: int) -> list[int]:
        """Corners from ``u`` along its chain to the hub at the chain's start (side 0) or end
        (side 1), both included (just ``[u]`` for a hub)."""
        c = int(self._chain[u])
        if c < 0:
            return [u]
        nodes, k = self._cnodes[c], self._rank[u]
        if side == 0:
            return nodes[k::-1] + [int(self.hubs[self._cstart[c]])]
        return nodes[k:] + [int(self.hubs[self._cend[c]])]

    def _corner_path(self, u: int, v: int, su: int, sv: int) -> list[int]:
        """The corners of the shortest graph path ``u -> v`` leaving u's chain by side ``su``
        and entering v's by ``sv`` (both -1: along their common chain)."""
        if su < 0:
            c = int(self._chain[u])
            ku, kv = self._rank[u], self._rank[v]
            nodes = self._cnodes[c]
            return nodes[ku:kv + 1] if ku <= kv else nodes[kv:ku + 1][::-1]
        head, tail = self._to_hub(u, su), self._to_hub(v, sv)[::-1]
        ha, hb = int(self._hub_of[head[-1]]), int(self._hub_of[tail[0]])
        hubs = [hb]
        row = self._pred[ha]
        while hubs[-1] != ha:
            hubs.append(int(row[hubs[-1]]))
        hubs.reverse()
        out = head
        for x, y in zip(hubs[:-1], hubs[1:]):
            c = self._edge_chain[(min(x, y), max(x, y))]
            if c >= 0:
                nodes = self._cnodes[c]
                out.extend(nodes if self._cstart[c] == x else nodes[::-1])
            out.append(int(self.hubs[y]))
        return out + tail[1:]

    def _polyline(self, a: np.ndarray, b: np.ndarray, u: int, v: int, su: int,
                  sv: int) -> np.ndarray:
        """``a``, the corners of the graph path ``u .. v``, ``b``, without repeated points."""
        pts = np.vstack([a, self.vertices[self._corner_path(u, v, su, sv)], b])
        keep = np.ones(len(pts), dtype=bool)
        keep[1:] = np.any(pts[1:] != pts[:-1], axis=1)
        keep[-1] = True
        out = pts[keep]
        if len(out) > 2 and np.array_equal(out[-1], out[-2]):
            out = out[:-1]
        return out

    def route(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(k, 2): the shortest free polyline from ``a`` to ``b`` (``[a, b]`` when not blocked);
        InfeasibleError when no free path exists."""
        a, b = _pt(a), _pt(b)
        if not self._blocked_raw(a[None], b[None])[0]:
            return np.vstack([a, b])
        d, u, v, su, sv = self._solve(a[None], b[None])
        if not np.isfinite(d[0]):
            raise InfeasibleError(f"no flight path from {a.tolist()} to {b.tolist()} avoids "
                                  "the no-fly zones")
        return self._polyline(a, b, int(u[0]), int(v[0]), int(su[0]), int(sv[0]))

    def route_path(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Route every leg of polyline ``P``: ``(Q, idx)`` with ``Q`` the routed polyline (leg
        joints not repeated) and ``Q[idx[j]] == P[j]``; InfeasibleError when a leg has no path."""
        P = _xy(P, "P")
        if len(P) < 2:
            return P.copy(), np.arange(len(P))
        blk = self._blocked_raw(P[:-1], P[1:])
        legs = np.flatnonzero(blk)
        d, u, v, su, sv = self._solve(P[:-1][legs], P[1:][legs])
        bad = np.flatnonzero(~np.isfinite(d))
        if len(bad):
            j = int(legs[bad[0]])
            raise InfeasibleError(f"no flight path for leg {j} from {P[j].tolist()} to "
                                  f"{P[j + 1].tolist()} avoids the no-fly zones")
        pieces = [P[:1]]
        idx = np.zeros(len(P), np.int64)
        n = 1
        k = 0
        for j in range(len(P) - 1):
            if blk[j]:
                inner = self._polyline(P[j], P[j + 1], int(u[k]), int(v[k]), int(su[k]),
                                       int(sv[k]))[1:-1]
                k += 1
                pieces.append(inner)
                n += len(inner)
            pieces.append(P[j + 1:j + 2])
            idx[j + 1] = n
            n += 1
        return np.vstack(pieces), idx

    # ------------------------------------------------------------------ disks

    def disk_blocked(self, C: np.ndarray, R: np.ndarray | float) -> np.ndarray:
        """bool[n]: disk ``(C[i], R[i])`` meets the interior of ``forbidden``."""
        C = _xy(C, "C")
        R = np.broadcast_to(np.asarray(R, dtype=np.float64), (len(C),))
        pts = shapely.points(C)
        near = np.asarray(shapely.dwithin(self.forbidden, pts, R), dtype=bool)
        if near.any():
            i = np.flatnonzero(near)
            near[i] = shapely.distance(self.forbidden, pts[i]) < R[i]
        if self._box is not None:
            near |= ~shapely.contains_xy(self._box, C[:, 0], C[:, 1])
        return near

    def _disk(self, c: np.ndarray, r: float) -> shapely.Polygon:
        """The polygon of :data:`DISK_VERTICES` vertices inscribed in the circle ``(c, r)``."""
        t = np.linspace(0.0, 2.0 * np.pi, DISK_VERTICES, endpoint=False)
        return shapely.Polygon(c + r * np.c_[np.cos(t), np.sin(t)])

    def free_region(self, c: np.ndarray, r: float) -> BaseGeometry:
        """The disk ``(c, r)`` minus ``forbidden``: the disk is the polygon inscribed in its
        circle, so every point of the region is within ``r`` of ``c``. May be empty."""
        c, r = _pt(c), float(r)
        disk = self._disk(c, r)
        if not self.disk_blocked(c[None], r)[0]:
            return disk
        # the overlay clips the big operand to the disk's envelope itself
        region = disk.difference(self.forbidden)
        polys = [g for g in shapely.get_parts(region)
                 if isinstance(g, shapely.Polygon) and not g.is_empty]
        if len(polys) == 1:
            return polys[0]
        return shapely.MultiPolygon(polys)

    def inscribed_disk(self, c: np.ndarray, r: float) -> tuple[np.ndarray, float] | None:
        """A disk inside :meth:`free_region` (about the largest): ``(c, r)`` itself when the disk
        is not blocked; None when the free region is empty or its inscribed radius < 1 cm."""
        c, r = _pt(c), float(r)
        if not self.disk_blocked(c[None], r)[0]:
            return c.copy(), r
        region = self.free_region(c, r)
        if region.is_empty:
            return None
        tol = r / 100.0
        line = shapely.maximum_inscribed_circle(region, tol)
        xy = np.asarray(line.coords)
        rad = float(line.length) - tol
        if rad < 1e-2:
            return None
        return xy[0].copy(), rad

    def boundary_points(self, c: np.ndarray, r: float, k: int) -> np.ndarray:
        """(m, 2), m ~ k: points spread evenly along the boundary of :meth:`free_region` (taken
        on the region shrunk by :data:`EDGE_EPS`, so each is allowed and within ``r`` of c)."""
        region = self.free_region(c, r)
        if region.is_empty or k <= 0:
            return np.zeros((0, 2))
        inner = region.buffer(-EDGE_EPS)
        if inner.is_empty:
            inner = region
        rings = shapely.get_parts(shapely.get_rings(shapely.get_parts(inner)))
        lengths = shapely.length(rings)
        step = float(lengths.sum()) / k
        out = []
        for ring, ln in zip(rings, lengths):
            n = max(1, round(ln / step))
            out.append(shapely.get_coordinates(
                shapely.line_interpolate_point(ring, np.arange(n) * (ln / n))))
        return np.concatenate(out)

    def nearest_free(self, c: np.ndarray, r: float, p: np.ndarray) -> np.ndarray:
        """The point of :meth:`free_region` nearest to ``p`` (``p`` itself when it lies there);
        InfeasibleError when the region is empty."""
        c, p = _pt(c), _pt(p)
        region = self.free_region(c, r)
        if region.is_empty:
            raise InfeasibleError(f"the disk at {c.tolist()} of radius {r} lies in the no-fly "
                                  "zones")
        pt = shapely.Point(p)
        if region.intersects(pt) and self.allowed(p[None])[0]:
            return p.copy()
        inner = region.buffer(-EDGE_EPS)
        if inner.is_empty:
            inner = region
        return np.asarray(shapely.shortest_line(inner, pt).coords[0])

    # ------------------------------------------------------------------ checks

    def conflicts(self, P: np.ndarray, polygons_shrink_m: float = 0.5
                  ) -> list[tuple[int, str, float]]:
        """Independent check of a final plan: ``(leg, zone name or "fence", length inside)`` for
        each leg of polyline ``P`` meeting a zone as given shrunk by ``polygons_shrink_m`` or
        leaving the fence as given grown by it; [] when the plan is clean."""
        P = _xy(P, "P")
        if len(P) < 2:
            return []
        s = float(polygons_shrink_m)
        legs = shapely.linestrings(np.stack([P[:-1], P[1:]], axis=1))
        out: list[tuple[int, str, float]] = []
        if len(self._given):
            zones = shapely.buffer(self._given, -s)
            tree = shapely.STRtree(zones)
            li, zi = tree.query(legs, predicate="intersects")
            order = np.lexsort((zi, li))
            li, zi = li[order], zi[order]
            inside = shapely.length(shapely.intersection(legs[li], zones[zi]))
            out.extend((int(i), self.zones.names[int(z)], float(x))
                       for i, z, x in zip(li, zi, inside))
        if self._fence_given is not None:
            fence = self._fence_given.buffer(s)
            shapely.prepare(fence)
            li = np.flatnonzero(~shapely.covered_by(legs, fence))
            outside = shapely.length(shapely.difference(legs[li], fence))
            out.extend((int(i), "fence", float(x)) for i, x in zip(li, outside))
        out.sort(key=lambda t: (t[0], t[1] == "fence"))
        return out

    def zone_at(self, p: np.ndarray) -> str | None:
        """Name of the zone (as given) containing ``p``, ``"fence"`` when ``p`` is outside the
        fence as given, else None."""
        pt = shapely.Point(_pt(p))
        if len(self._given):
            hit = np.flatnonzero(shapely.intersects(self._given, pt))
            if len(hit):
                return self.zones.names[int(hit[0])]
        if self._fence_given is not None and not self._fence_given.intersects(pt):
            return "fence"
        return None
