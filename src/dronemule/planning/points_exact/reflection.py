"""Exact one-disk moves: the reflection point of a disk between two fixed points, path length and the Gauss-Seidel sweep of reflection moves.

Part of :mod:`dronemule.planning.points_exact` (see its docstring for the method)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


# --------------------------------------------------------------------------------------------
# Scalar kernels: the best point of one disk between two fixed points
# --------------------------------------------------------------------------------------------

@njit(cache=True, nogil=True, error_model="numpy")
def _inside(x: float, y: float, cx: float, cy: float, r: float) -> tuple[float, float]:
    """Shrink ``(x, y)`` towards ``(cx, cy)`` until it lies in the closed disk (in floats).

    The test keeps a margin of two ulps, so that any implementation of ``hypot`` (numba's,
    CPython's, numpy's) finds the result inside the disk.
    """
    ex = x - cx
    ey = y - cy
    n = math.hypot(ex, ey)
    rr = r * (1.0 - 2.0 ** -51)
    if n <= rr:
        return x, y
    if r <= 0.0 or n == 0.0:
        return cx, cy
    f = rr / n
    shrink = 2.0 ** -52
    for _ in range(52):
        nx = cx + ex * f
        ny = cy + ey * f
        if math.hypot(nx - cx, ny - cy) <= rr:
            return nx, ny
        f *= 1.0 - shrink
        shrink *= 2.0
    return cx, cy


@njit(cache=True, nogil=True, error_model="numpy")
def _reflect(px: float, py: float, qx: float, qy: float,
             cx: float, cy: float, r: float) -> tuple[float, float]:
    """Point of the disk ``(c, r)`` minimising ``|p - x| + |x - q|`` (see reflection_point)."""
    if not r > 0.0:
        return cx, cy
    dx = qx - px
    dy = qy - py
    l2 = dx * dx + dy * dy
    s = 0.0
    if l2 > 0.0:
        s = ((cx - px) * dx + (cy - py) * dy) / l2
        if s < 0.0:
            s = 0.0
        elif s > 1.0:
            s = 1.0
    zx = px + s * dx
    zy = py + s * dy
    if math.hypot(zx - cx, zy - cy) <= r:
        # the segment meets the disk: its point closest to the centre is optimal
        return _inside(zx, zy, cx, cy, r)
    # Both p and q lie outside the disk; the optimum is on the arc between their projections.
    ppx = px - cx
    ppy = py - cy
    qqx = qx - cx
    qqy = qy - cy
    tp = math.atan2(ppy, ppx)
    tq = math.atan2(qqy, qqx)
    delta = tq - tp
    if delta > math.pi:
        delta -= 2.0 * math.pi
    elif delta < -math.pi:
        delta += 2.0 * math.pi
    if delta < 0.0:
        lo = tq
        hi = tq - delta
    else:
        lo = tp
        hi = tp + delta
    if hi - lo <= 1e-15:
        th = tp
        return _inside(cx + r * math.cos(th), cy + r * math.sin(th), cx, cy, r)
    # start at the direction of the segment's point closest to the centre (inside the bracket)
    th = math.atan2(zy - cy, zx - cx)
    while th < lo:
        th += 2.0 * math.pi
    while th > hi:
        th -= 2.0 * math.pi
    if not (lo < th < hi):
        th = 0.5 * (lo + hi)
    for _ in range(100):
        ct = math.cos(th)
        st = math.sin(th)
        ux = r * ct
        uy = r * st
        ax = ux - ppx
        ay = uy - ppy
        bx = ux - qqx
        by = uy - qqy
        na = math.hypot(ax, ay)
        nb = math.hypot(bx, by)
        if na == 0.0 or nb == 0.0:
            break  # x coincides with p or q (which is then on the circle): optimal
        # d/dth |x - p| = r (x - p) . e_perp / |x - p| with e_perp = (-sin, cos)
        ea = (-st * ax + ct * ay) / na
        eb = (-st * bx + ct * by) / nb
        h = r * (ea + eb)
        # second derivative: (r^2 - r (x-p).e - (r ea)^2) / |x-p|, (x-p).e = r - p.e
        hp = (r * (ct * ppx + st * ppy) - r * r * ea * ea) / na \
            + (r * (ct * qqx + st * qqy) - r * r * eb * eb) / nb
        if h < 0.0:
            lo = th
        elif h > 0.0:
            hi = th
        else:
            break
        if hi - lo <= 4e-16 * (1.0 + abs(th)):
            break
        nt = th - h / hp if hp > 0.0 else 0.5 * (lo + hi)
        if not (lo < nt < hi):
            nt = 0.5 * (lo + hi)
        if abs(nt - th) <= 1e-15 * (1.0 + abs(th)):
            th = nt
            break
        th = nt
    return _inside(cx + r * math.cos(th), cy + r * math.sin(th), cx, cy, r)


@njit(cache=True, nogil=True, error_model="numpy")
def _reflect_many(p: np.ndarray, q: np.ndarray, c: np.ndarray, r: np.ndarray,
                  out: np.ndarray, cost: np.ndarray) -> None:
    for k in range(r.shape[0]):
        x, y = _reflect(p[k, 0], p[k, 1], q[k, 0], q[k, 1], c[k, 0], c[k, 1], r[k])
        out[k, 0] = x
        out[k, 1] = y
        cost[k] = math.hypot(p[k, 0] - x, p[k, 1] - y) + math.hypot(x - q[k, 0], y - q[k, 1])


def reflection_point(p: np.ndarray, q: np.ndarray, c: np.ndarray, r: float) -> np.ndarray:
    """Point of the closed disk ``(c, r)`` minimising ``||p - x|| + ||x - q||``.

    If the segment ``pq`` meets the disk, the answer is the point of the segment closest to
    ``c`` (the detour is zero); otherwise it is the boundary point satisfying the reflection
    law, found by a safeguarded Newton iteration on the angle, bracketed by the angles of the
    projections of ``p`` and ``q``.

    Parameters
    ----------
    p, q : array_like, shape (2,)
        The fixed neighbours (previous and next waypoints).
    c : array_like, shape (2,)
        Disk centre.
    r : float
        Disk radius (``>= 0``; 0 returns ``c``).

    Returns
    -------
    numpy.ndarray, shape (2,)
        The optimal point, with ``||x - c|| <= r`` exactly in floating point.
    """
    x, y = _reflect(float(p[0]), float(p[1]), float(q[0]), float(q[1]),
                    float(c[0]), float(c[1]), float(r))
    return np.array([x, y])


def reflection_points(p: np.ndarray, q: np.ndarray, centers: np.ndarray,
                      radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`reflection_point` with broadcasting.

    Parameters
    ----------
    p, q : array_like, shape (K, 2) or (2,)
        Previous and next points.
    centers : array_like, shape (K, 2) or (2,)
        Disk centres.
    radii : array_like, shape (K,) or scalar
        Disk radii (``>= 0``).

    Returns
    -------
    points : numpy.ndarray, shape (K, 2)
        Optimal point of each disk.
    lengths : numpy.ndarray, shape (K,)
        ``||p - x|| + ||x - q||`` at those points (subtract ``||p - q||`` for the detour).
    """
    p = np.atleast_2d(np.asarray(p, dtype=np.float64))
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    c = np.atleast_2d(np.asarray(centers, dtype=np.float64))
    r = np.atleast_1d(np.asarray(radii, dtype=np.float64))
    k = max(p.shape[0], q.shape[0], c.shape[0], r.shape[0])
    p = np.ascontiguousarray(np.broadcast_to(p, (k, 2)))
    q = np.ascontiguousarray(np.broadcast_to(q, (k, 2)))
    c = np.ascontiguousarray(np.broadcast_to(c, (k, 2)))
    r = np.ascontiguousarray(np.broadcast_to(r, (k,)))
    out = np.empty((k, 2))
    cost = np.empty(k)
    _reflect_many(p, q, c, r, out, cost)
    return out, cost


# --------------------------------------------------------------------------------------------
# Path helpers
# --------------------------------------------------------------------------------------------

def path_length(a: np.ndarray, b: np.ndarray, points: np.ndarray) -> float:
    """Length of the polyline ``a -> points[0] -> ... -> points[-1] -> b``.

    Parameters
    ----------
    a, b : array_like, shape (2,)
        Start and end (equal for a closed tour).
    points : array_like, shape (M, 2)
        Waypoints in visiting order (``M`` may be 0).

    Returns
    -------
    float
        Euclidean length of the polyline.
    """
    a = np.asarray(a, dtype=np.float64).reshape(1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(1, 2)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    w = np.concatenate([a, pts, b])
    d = np.diff(w, axis=0)
    return float(np.sum(np.hypot(d[:, 0], d[:, 1])))


@njit(cache=True, nogil=True, error_model="numpy")
def _clip_all(u: np.ndarray, c: np.ndarray, r: np.ndarray) -> None:
    for i in range(r.shape[0]):
        x, y = _inside(u[i, 0], u[i, 1], c[i, 0], c[i, 1], r[i])
        u[i, 0] = x
        u[i, 1] = y


@njit(cache=True, nogil=True, error_model="numpy")
def _sweep(a: np.ndarray, b: np.ndarray, u: np.ndarray, c: np.ndarray, r: np.ndarray,
           forward: bool) -> None:
    """One Gauss-Seidel pass of exact single-point moves; never lengthens the path."""
    m = r.shape[0]
    for k in range(m):
        i = k if forward else m - 1 - k
        if i == 0:
            px, py = a[0], a[1]
        else:
            px, py = u[i - 1, 0], u[i - 1, 1]
        if i == m - 1:
            qx, qy = b[0], b[1]
        else:
            qx, qy = u[i + 1, 0], u[i + 1, 1]
        x, y = _reflect(px, py, qx, qy, c[i, 0], c[i, 1], r[i])
        old = math.hypot(px - u[i, 0], py - u[i, 1]) + math.hypot(u[i, 0] - qx, u[i, 1] - qy)
        new = math.hypot(px - x, py - y) + math.hypot(x - qx, y - qy)
        if new <= old:
            u[i, 0] = x
            u[i, 1] = y
