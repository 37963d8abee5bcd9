"""Numba geometric kernels: point-segment distance and the exact reflection point in a disk."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# a disk counts as served inside the search when d^2 <= r^2 * (1 + COVER_EPS2); the final
# check allows r * (1 + 1e-9), so paths accepted inside the search always pass it
COVER_EPS2 = 2e-10


@njit(cache=True, inline="always")
def seg_d2(ax, ay, bx, by, cx, cy):
    """Squared distance from point c to segment ab."""
    dx = bx - ax
    dy = by - ay
    l2 = dx * dx + dy * dy
    t = 0.0
    if l2 > 0.0:
        t = ((cx - ax) * dx + (cy - ay) * dy) / l2
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
    ex = ax + t * dx - cx
    ey = ay + t * dy - cy
    return ex * ex + ey * ey


@njit(cache=True, inline="always")
def seg_covers(ax, ay, bx, by, cx, cy, r):
    return seg_d2(ax, ay, bx, by, cx, cy) <= r * r * (1.0 + COVER_EPS2)


@njit(cache=True, inline="always")
def dist(ax, ay, bx, by):
    return math.sqrt((ax - bx) * (ax - bx) + (ay - by) * (ay - by))


@njit(cache=True)
def _gprime(t, px, py, qx, qy, cx, cy, r):
    s = math.sin(t)
    c = math.cos(t)
    x = cx + r * c
    y = cy + r * s
    tx = -s
    ty = c
    ux = px - x
    uy = py - y
    vx = qx - x
    vy = qy - y
    nu = math.sqrt(ux * ux + uy * uy)
    nv = math.sqrt(vx * vx + vy * vy)
    g = 0.0
    if nu > 0.0:
        g -= (ux * tx + uy * ty) / nu
    if nv > 0.0:
        g -= (vx * tx + vy * ty) / nv
    return g


@njit(cache=True)
def reflection_point(px, py, qx, qy, cx, cy, r):
    """The point x of disk (c, r) minimising |p - x| + |x - q|."""
    if r <= 0.0:
        return cx, cy
    dx = qx - px
    dy = qy - py
    l2 = dx * dx + dy * dy
    t = 0.0
    if l2 > 0.0:
        t = ((cx - px) * dx + (cy - py) * dy) / l2
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
    hx = px + t * dx
    hy = py + t * dy
    ex = hx - cx
    ey = hy - cy
    if ex * ex + ey * ey <= r * r:
        return hx, hy
    ax = px - cx
    ay = py - cy
    bx = qx - cx
    by = qy - cy
    ta = math.atan2(ay, ax)
    tb = math.atan2(by, bx)
    diff = tb - ta
    while diff > math.pi:
        diff -= 2.0 * math.pi
    while diff <= -math.pi:
        diff += 2.0 * math.pi
    if abs(diff) < 1e-15:
        return cx + r * math.cos(ta), cy + r * math.sin(ta)
    lo = ta
    hi = ta + diff
    glo = _gprime(lo, px, py, qx, qy, cx, cy, r)
    ghi = _gprime(hi, px, py, qx, qy, cx, cy, r)
    if glo * ghi > 0.0:
        # no sign change (numerically flat): take the better end / bisector
        na = math.sqrt(ax * ax + ay * ay)
        nb = math.sqrt(bx * bx + by * by)
        sx = ax / na + bx / nb
        sy = ay / na + by / nb
        ns = math.sqrt(sx * sx + sy * sy)
        return cx + r * sx / ns, cy + r * sy / ns
    # Illinois regula falsi with bisection safeguard
    side = 0
    tt = 0.5 * (lo + hi)
    for it in range(80):
        if ghi != glo:
            tt = (lo * ghi - hi * glo) / (ghi - glo)
        else:
            tt = 0.5 * (lo + hi)
        if not ((tt - lo) * (tt - hi) <= 0.0):
            tt = 0.5 * (lo + hi)
        g = _gprime(tt, px, py, qx, qy, cx, cy, r)
        if g * glo > 0.0:
            lo = tt
            glo = g
            if side == -1:
                ghi *= 0.5
            side = -1
        else:
            hi = tt
            ghi = g
            if side == 1:
                glo *= 0.5
            side = 1
        if abs(hi - lo) < 1e-13:
            break
    return cx + r * math.cos(tt), cy + r * math.sin(tt)


@njit(cache=True)
def path_length(P, m):
    """Length of the polyline P[0] .. P[m + 1]."""
    s = 0.0
    for i in range(m + 1):
        s += dist(P[i, 0], P[i, 1], P[i + 1, 0], P[i + 1, 1])
    return s


def polyline_length(points: np.ndarray) -> float:
    d = np.diff(np.asarray(points, dtype=np.float64), axis=0)
    return float(np.sqrt((d * d).sum(axis=1)).sum())
