"""The disk-geometry core: numba kernels every planner, check and export uses.

A sensor's region is a closed disk ``(c, r)``; a path serves it when one of its segments
comes within ``r`` of ``c``. This module holds the only implementations of the quantities
that decision rests on -- the point-segment distance, the segment-disk intersection, the
reflection point (the best point of a disk between two points), the polyline length -- and
the single coverage predicate :func:`serves` with its one tolerance :data:`COVER_TOL`.

Soundness of the tolerance ("decide strictly, check leniently"): the final check
(:func:`serves`, used by :func:`dronemule.planning.core.served.first_service` and so by
``Result.feasible``) accepts a distance ``d <= r + cover_slack(r, scale)``, i.e. ``COVER_TOL r``
plus 64 ulps of the coordinates' magnitude, which bounds the rounding error of any distance
computed here. Every planner decision -- the route search's moves, the disks dropped as
served at the start or the end, cluster common points -- uses the stricter :func:`seg_covers`
(``d <= r (1 + SEARCH_TOL)``, ``SEARCH_TOL = COVER_TOL / 10``): the gap, ``0.9 COVER_TOL r``
plus the rounding term, exceeds the rounding errors of the two computations together, so
whatever a planner counts as served passes the final check (and the benchmark's independent
``r (1 + 1e-9)`` check).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

#: The coverage tolerance: a disk of radius ``r`` counts as served at distance
#: ``r (1 + COVER_TOL)`` (plus the rounding term of :func:`cover_slack`).
COVER_TOL = 1e-9

#: Rounding bound of a distance computed from coordinates of magnitude ``s``: ``ROUND_REL s``
#: (64 ulps; the kernels here err by at most ~10).
ROUND_REL = 64.0 * 2.0 ** -52

#: The planners' stricter margin, relative to ``r`` (see the module docstring for why).
SEARCH_TOL = 0.1 * COVER_TOL

#: Relative margin of the spatial pre-filters (k-d tree balls, grid reaches): they may only
#: return too many candidates, never too few, so their radii grow by this much.
QUERY_REL = 1e-12


@njit(cache=True, nogil=True)
def cover_slack(r: float, scale: float) -> float:
    """Absolute slack of the coverage test for a disk of radius ``r``.

    ``scale`` is the magnitude of the coordinates compared (any upper bound will do): the
    rounding error of a distance grows with it, not with ``r``. Works on arrays too.
    """
    return COVER_TOL * r + ROUND_REL * scale


def service_reach(radii: np.ndarray, scale: float) -> np.ndarray:
    """Each radius plus the largest slack :func:`serves` grants at coordinates of magnitude
    up to ``scale`` (:func:`cover_slack` on arrays): the radii of superset queries."""
    r = np.asarray(radii, dtype=np.float64)
    return r + (COVER_TOL * r + ROUND_REL * scale)


@njit(cache=True, nogil=True)
def dist(ax: float, ay: float, bx: float, by: float) -> float:
    """Euclidean distance of two points."""
    return math.sqrt((ax - bx) * (ax - bx) + (ay - by) * (ay - by))


@njit(cache=True, nogil=True)
def seg_param(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    """Parameter ``t`` in [0, 1] of the point ``a + t (b - a)`` of segment ab closest to c."""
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
    return t


@njit(cache=True, nogil=True)
def seg_d2(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    """Squared distance from point c to segment ab (a point when a == b)."""
    t = seg_param(ax, ay, bx, by, cx, cy)
    ex = ax + t * (bx - ax) - cx
    ey = ay + t * (by - ay) - cy
    return ex * ex + ey * ey


@njit(cache=True, nogil=True)
def seg_dist(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    """Distance from point c to segment ab."""
    return math.sqrt(seg_d2(ax, ay, bx, by, cx, cy))


def point_segment_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`seg_dist` from the point ``p`` to each segment ``a[i] b[i]`` (K, 2), as (K,)."""
    a, b = (np.ascontiguousarray(v, dtype=np.float64).reshape(-1, 2) for v in (a, b))
    q = np.asarray(p, dtype=np.float64).reshape(2)
    out = np.empty(a.shape[0])
    _seg_dists(float(q[0]), float(q[1]), a, b, out)
    return out


@njit(cache=True, nogil=True)
def _seg_dists(px: float, py: float, a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    for i in range(a.shape[0]):
        out[i] = seg_dist(a[i, 0], a[i, 1], b[i, 0], b[i, 1], px, py)


@njit(cache=True, nogil=True)
def _scale(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    return max(max(abs(ax), abs(ay)), max(abs(bx), abs(by)), max(abs(cx), abs(cy)))


@njit(cache=True, nogil=True)
def serve_radius(ax: float, ay: float, bx: float, by: float, cx: float, cy: float,
                 r: float) -> float:
    """``r`` plus the slack :func:`serves` grants for segment ab and the disk at c."""
    return r + cover_slack(r, _scale(ax, ay, bx, by, cx, cy))


@njit(cache=True, nogil=True)
def serves(ax: float, ay: float, bx: float, by: float, cx: float, cy: float, r: float) -> bool:
    """THE coverage predicate: does segment ab (a point when a == b) serve disk (c, r)?

    True when the distance is at most :func:`serve_radius` (``r`` with the tolerance
    :data:`COVER_TOL` and the rounding term of :func:`cover_slack`).
    """
    rr = serve_radius(ax, ay, bx, by, cx, cy, r)
    return seg_d2(ax, ay, bx, by, cx, cy) <= rr * rr


@njit(cache=True, nogil=True)
def seg_covers(ax: float, ay: float, bx: float, by: float, cx: float, cy: float,
               r: float) -> bool:
    """The planners' stricter predicate: distance at most ``r (1 + SEARCH_TOL)``.

    Implies :func:`serves` (module docstring), so no planner accepts a near miss.
    """
    rr = r * (1.0 + SEARCH_TOL)
    return seg_d2(ax, ay, bx, by, cx, cy) <= rr * rr


@njit(cache=True, nogil=True)
def _in_disks(x: float, y: float, centers: np.ndarray, radii: np.ndarray,
              search: bool) -> np.ndarray:
    out = np.empty(radii.shape[0], dtype=np.bool_)
    for i in range(radii.shape[0]):
        cx = centers[i, 0]
        cy = centers[i, 1]
        if search:
            out[i] = seg_covers(x, y, x, y, cx, cy, radii[i])
        else:
            out[i] = serves(x, y, x, y, cx, cy, radii[i])
    return out


def in_disks(x: np.ndarray, centers: np.ndarray, radii: np.ndarray,
             search: bool = False) -> np.ndarray:
    """Mask of the disks the point ``x`` serves (:func:`serves` on a zero-length segment).

    With ``search=True`` the planners' stricter :func:`seg_covers` decides (for the planners'
    own decisions, e.g. the disks dropped as served at the start or the end).
    """
    p = np.asarray(x, dtype=np.float64).reshape(2)
    c = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)
    r = np.ascontiguousarray(np.broadcast_to(np.asarray(radii, dtype=np.float64),
                                             (c.shape[0],)))
    return _in_disks(float(p[0]), float(p[1]), c, r, bool(search))


@njit(cache=True, nogil=True)
def segment_disk_interval(ax: float, ay: float, bx: float, by: float, cx: float, cy: float,
                          r: float) -> tuple[float, float]:
    """Parameters ``(t0, t1)`` of the part ``a + t (b - a)``, ``t0 <= t <= t1``, of segment ab
    inside the closed disk (c, r); ``(1.0, 0.0)`` (``t0 > t1``) when they do not meet.

    Non-empty exactly when ``seg_d2 <= r^2`` (so it agrees with :func:`serves` for the radius
    :func:`serve_radius`). The chord comes from the projection and the cross product, not the
    quadratic's discriminant, which cancels catastrophically for tiny radii. A point segment
    inside the disk gives ``(0, 1)``.
    """
    t = seg_param(ax, ay, bx, by, cx, cy)
    dx = bx - ax
    dy = by - ay
    ex = ax + t * dx - cx
    ey = ay + t * dy - cy
    if not ex * ex + ey * ey <= r * r:
        return 1.0, 0.0
    l2 = dx * dx + dy * dy
    if l2 == 0.0:
        return 0.0, 1.0
    ln = math.sqrt(l2)
    fx = cx - ax
    fy = cy - ay
    s = (fx * dx + fy * dy) / ln                  # centre's projection, along the segment
    perp = (fx * dy - fy * dx) / ln               # distance of the centre to the line
    h = math.sqrt(max(r * r - perp * perp, 0.0))  # half chord
    t0 = 0.0 if fx * fx + fy * fy <= r * r else max((s - h) / ln, 0.0)
    gx = cx - bx
    gy = cy - by
    t1 = 1.0 if gx * gx + gy * gy <= r * r else min((s + h) / ln, 1.0)
    # the closest point is inside: keep it inside the interval whatever the rounding
    return min(t0, t), max(t1, t)


@njit(cache=True, nogil=True)
def _intervals(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: np.ndarray, slack: bool,
               t0: np.ndarray, t1: np.ndarray) -> None:
    for i in range(r.shape[0]):
        ax, ay, bx, by, cx, cy = a[i, 0], a[i, 1], b[i, 0], b[i, 1], c[i, 0], c[i, 1]
        ri = serve_radius(ax, ay, bx, by, cx, cy, r[i]) if slack else r[i]
        t0[i], t1[i] = segment_disk_interval(ax, ay, bx, by, cx, cy, ri)


def segment_disk_intervals(a: np.ndarray, b: np.ndarray, centers: np.ndarray,
                           radii: np.ndarray, slack: bool = False
                           ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`segment_disk_interval` of the segments ``a[i] b[i]`` (K, 2) and disks ``i``.

    With ``slack`` the radii are those of :func:`serve_radius` (the service region of the
    final check, e.g. for in-range intervals); without, the true disks (e.g. upload length).
    Returns ``(t0, t1)``, each (K,); ``t0 > t1`` where a segment misses its disk.
    """
    a, b, c = (np.ascontiguousarray(v, dtype=np.float64).reshape(-1, 2) for v in (a, b, centers))
    r = np.ascontiguousarray(np.broadcast_to(np.asarray(radii, dtype=np.float64), (a.shape[0],)))
    t0 = np.empty(a.shape[0])
    t1 = np.empty(a.shape[0])
    _intervals(a, b, c, r, bool(slack), t0, t1)
    return t0, t1


def segment_disk_length(a: ArrayLike, b: ArrayLike, centers: ArrayLike,
                        radii: ArrayLike) -> np.ndarray:
    """Length of each segment ``a_i b_i`` inside the closed disk ``(centers_i, radii_i)``.

    Vectorised over the leading axis (all arguments broadcast).

    Parameters
    ----------
    a, b : array_like (..., 2)
        Segment end points.
    centers : array_like (..., 2)
        Disk centres.
    radii : array_like (...)
        Disk radii (>= 0).

    Returns
    -------
    ndarray (...)
        Intersection lengths, 0 for disjoint or tangent segments.
    """
    a, b, c = (np.asarray(v, dtype=np.float64) for v in (a, b, centers))
    rr = np.asarray(radii, dtype=np.float64)
    shape = np.broadcast_shapes(a.shape[:-1], b.shape[:-1], c.shape[:-1], rr.shape)
    a, b, c = (np.broadcast_to(v, shape + (2,)).reshape(-1, 2) for v in (a, b, c))
    t0, t1 = segment_disk_intervals(a, b, c, np.broadcast_to(rr, shape).reshape(-1))
    length = np.maximum(t1 - t0, 0.0) * segment_lengths(a, b)
    return length.reshape(shape)


@njit(cache=True, nogil=True)
def circle_crossings(x1: float, y1: float, r1: float, x2: float, y2: float, r2: float
                     ) -> tuple[int, float, float, float, float]:
    """Crossings of the circles (x1, y1, r1) and (x2, y2, r2): ``(k, ax, ay, bx, by)``.

    ``k`` is 0 (concentric, apart or nested), 1 (tangent: a == b) or 2 (a left of the
    direction from the first centre to the second, b right of it).
    """
    dvx = x2 - x1
    dvy = y2 - y1
    d = math.hypot(dvx, dvy)
    if d == 0.0 or d > r1 + r2 or d < abs(r1 - r2):
        return 0, 0.0, 0.0, 0.0, 0.0
    a = (r1 * r1 - r2 * r2 + d * d) / (2 * d)
    h = math.sqrt(max(r1 * r1 - a * a, 0.0))
    mx = x1 + a * dvx / d
    my = y1 + a * dvy / d
    if h == 0.0:
        return 1, mx, my, mx, my
    px = -dvy / d
    py = dvx / d
    return 2, mx + h * px, my + h * py, mx - h * px, my - h * py


@njit(cache=True, nogil=True)
def clip_to_disk(x: float, y: float, cx: float, cy: float, r: float) -> tuple[float, float]:
    """Shrink ``(x, y)`` towards ``(cx, cy)`` until it lies in the closed disk (in floats).

    The test keeps a margin of two ulps, so that any implementation of ``hypot`` (numba's,
    CPython's, numpy's) finds the result inside the disk. A point inside is returned as is.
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


@njit(cache=True, nogil=True)
def _unit(x: float, y: float) -> tuple[float, float]:
    """The direction of the (non-zero) vector (x, y)."""
    n = math.sqrt(x * x + y * y)
    return x / n, y / n


@njit(cache=True, nogil=True)
def reflection_point(px: float, py: float, qx: float, qy: float, cx: float, cy: float,
                     r: float) -> tuple[float, float]:
    """The point x of disk (c, r) minimising ``|p - x| + |x - q|``.

    If segment pq meets the disk, its point closest to c (no detour); otherwise the boundary
    point obeying the reflection law, by a safeguarded Newton iteration on the angle from the
    bisector of the directions of p and q. Exact to rounding, but the point may lie an ulp
    outside the disk: :func:`reflection_point_in_disk` clips it in.
    """
    if r <= 0.0:
        return cx, cy
    t = seg_param(px, py, qx, qy, cx, cy)
    hx = px + t * (qx - px)
    hy = py + t * (qy - py)
    ex = hx - cx
    ey = hy - cy
    if ex * ex + ey * ey <= r * r:
        return hx, hy
    ax = px - cx
    ay = py - cy
    bx = qx - cx
    by = qy - cy
    ua_x, ua_y = _unit(ax, ay)
    ub_x, ub_y = _unit(bx, by)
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
    for _ in range(50):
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


@njit(cache=True, nogil=True)
def reflection_point_in_disk(px: float, py: float, qx: float, qy: float, cx: float,
                             cy: float, r: float) -> tuple[float, float]:
    """:func:`reflection_point` clipped into the closed disk (``|x - c| <= r`` in floats)."""
    x, y = reflection_point(px, py, qx, qy, cx, cy, r)
    return clip_to_disk(x, y, cx, cy, r)


@njit(cache=True, nogil=True)
def path_length(P: np.ndarray, m: int) -> float:
    """Length of the polyline P[0] .. P[m + 1] (the search's route arrays; numba callers)."""
    s = 0.0
    for i in range(m + 1):
        s += dist(P[i, 0], P[i, 1], P[i + 1, 0], P[i + 1, 1])
    return s


def segment_lengths(points: np.ndarray, ends: np.ndarray | None = None) -> np.ndarray:
    """Lengths of the segments of a polyline (K, 2), as (K - 1,) (empty below two points);
    with ``ends``, of the segments ``points[i] ends[i]`` instead.

    The same arithmetic as :func:`dist`, so the sums agree with :func:`path_length` exactly.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    d = p[1:] - p[:-1] if ends is None else np.asarray(ends, dtype=np.float64).reshape(-1, 2) - p
    return np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])


def cumulative_length(points: np.ndarray) -> np.ndarray:
    """Arc length of a polyline (K, 2) at each of its points, as (K,) from 0 (the numpy
    twin of :func:`path_length`: the last entry is :func:`polyline_length`)."""
    seg = segment_lengths(points)
    out = np.zeros(seg.shape[0] + 1)
    np.cumsum(seg, out=out[1:])
    return out


def polyline_length(points: np.ndarray) -> float:
    """Euclidean length of a polyline (K, 2); 0 for fewer than two points."""
    return float(cumulative_length(points)[-1])
