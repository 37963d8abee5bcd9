"""Numba geometric kernels: point-segment distance and the exact reflection point in a disk."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# a disk counts as served inside the search when d^2 <= r^2 * (1 + COVER_EPS2); the final
# check allows r * (1 + 1e-9), so paths accepted inside the search always pass it
COVER_EPS2 = 2e-10


@njit(cache=True)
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


@njit(cache=True)
def seg_covers(ax, ay, bx, by, cx, cy, r):
    return seg_d2(ax, ay, bx, by, cx, cy) <= r * r * (1.0 + COVER_EPS2)


@njit(cache=True)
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
    na = math.sqrt(ax * ax + ay * ay)
    nb = math.sqrt(bx * bx + by * by)
    ua_x = ax / na
    ua_y = ay / na
    ub_x = bx / nb
    ub_y = by / nb
    sx = ua_x + ub_x
    sy = ua_y + ub_y
    ns = math.sqrt(sx * sx + sy * sy)
    if ns < 1e-300:
        return cx + r * ua_x, cy + r * ua_y
    # x(phi) = c + r (cos(phi) z + sin(phi) w): z bisects the directions of p and q, which
    # sit at phi = -alpha and +alpha; the optimum lies in between (Newton, safeguarded)
    zx = sx / ns
    zy = sy / ns
    if zx * ub_y - zy * ub_x >= 0.0:
        wx = -zy
        wy = zx
    else:
        wx = zy
        wy = -zx
    alpha = 0.5 * math.atan2(abs(ua_x * ub_y - ua_y * ub_x), ua_x * ub_x + ua_y * ub_y)
    phi = 0.0
    for it in range(50):
        cphi = math.cos(phi)
        sphi = math.sin(phi)
        ox = r * (cphi * zx + sphi * wx)
        oy = r * (cphi * zy + sphi * wy)
        tx = r * (cphi * wx - sphi * zx)
        ty = r * (cphi * wy - sphi * zy)
        ux = ax - ox
        uy = ay - oy
        vx = bx - ox
        vy = by - oy
        nu = math.sqrt(ux * ux + uy * uy)
        nv = math.sqrt(vx * vx + vy * vy)
        if nu <= 0.0 or nv <= 0.0:
            break
        du = ux * tx + uy * ty
        dv = vx * tx + vy * ty
        g = -du / nu - dv / nv
        h = ((r * r + (ux * ox + uy * oy)) / nu - du * du / (nu * nu * nu)
             + (r * r + (vx * ox + vy * oy)) / nv - dv * dv / (nv * nv * nv))
        if h > 0.0:
            stp = -g / h
        else:
            stp = -g * 0.5 / (r * r / min(nu, nv) + 1e-300)
        nphi = phi + stp
        if nphi < -alpha:
            nphi = 0.5 * (phi - alpha)
        elif nphi > alpha:
            nphi = 0.5 * (phi + alpha)
        if abs(nphi - phi) < 1e-14:
            phi = nphi
            break
        phi = nphi
    cphi = math.cos(phi)
    sphi = math.sin(phi)
    return cx + r * (cphi * zx + sphi * wx), cy + r * (cphi * zy + sphi * wy)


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
