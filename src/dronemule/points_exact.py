"""Exact collection points for a fixed visiting order (the inner problem of the close-enough TSP).

Given the order in which the UAV visits the sensors, the best place to meet each sensor's
communication disk is the solution of the convex problem

.. math::

    \\min_{u_1..u_M} \\|a-u_1\\| + \\sum_{i=1}^{M-1} \\|u_i-u_{i+1}\\| + \\|u_M-b\\|
    \\quad \\text{s.t.} \\quad \\|u_i-c_i\\| \\le r_i ,

a second-order cone program (SOCP). :func:`solve_points` solves it with a primal-dual
interior-point method whose Newton systems are banded, so that one iteration costs O(M) and
10-25 iterations are typical whatever M; a final sweep of exact one-point "reflection" moves
(:func:`reflection_point`) polishes the result without ever lengthening it.

Method
------
The SOCP is  ``min sum_j t_j  s.t.  (t_j, d_j) in Q^3,  (r_i, v_i) in Q^3``  with
``v_i = u_i - c_i`` (offset of waypoint ``i`` from its centre, which keeps precision for tiny
disks far from the origin), ``d_j = c_{j+1} + v_{j+1} - c_j - v_j`` the segments
(``u_0 = a``, ``u_{M+1} = b``) and ``Q^3`` the Lorentz cone. The solver is a Mehrotra
predictor-corrector method with Nesterov-Todd scaling, started from a feasible primal point
(the warm start or the centres, pulled into the disks) and a feasible dual point. Its normal
equations ``A' W^-2 A dx = rhs`` are formed with the ``t`` unknowns eliminated in closed form
(avoiding the cancellation of an explicit Schur complement), which leaves a 2M x 2M block
tridiagonal system in the waypoint offsets; it is solved by a band Cholesky factorisation
(numba) with one step of iterative refinement. The method stops when a bound on the distance to
the optimum (duality gap plus what the dual residual could hide) is below ``tol`` times the
length; on the rare degenerate instances where round-off stalls it above ``max(100 tol, 1e-6)``
a log-barrier path-following method (self-concordant, with ``t`` minimised out analytically)
takes over from its point. Disks of radius 0 (or numerically 0) pin their waypoint at the centre
and split the problem into independent pieces.

The scalar kernels (:func:`reflection_point`, :func:`reflection_points`) and the interior-point
kernels are compiled with numba (``cache=True``: the first call in a fresh checkout compiles
them, which takes some seconds).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .errors import InputError

__all__ = ["solve_points", "path_length", "reflection_point", "reflection_points"]

# A disk whose radius is below this fraction of the instance's size pins its point at the centre.
_PIN_REL = 1e-13
# Floor (relative to the instance's size) of the length used to turn ``tol`` into a gap target.
_LEN_FLOOR = 1e-2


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


# --------------------------------------------------------------------------------------------
# Log-barrier method (the fallback of the primal-dual method below). The waypoints are u_i = c_i + v_i, x = (v_1x, v_1y, ..., v_Mx, v_My), and
# D[j] = c_{j+1} - c_j (c_0 = a, c_{M+1} = b), so segment j is d_j = D[j] + v_{j+1} - v_j with
# v_0 = v_{M+1} = 0. The length variable t_j of the SOCP is minimised out analytically: for a
# fixed d the cone term  tau t - log(t^2 - |d|^2)  is smallest at t = eps + sqrt(eps^2 + |d|^2)
# (eps = 1/tau), which leaves the smooth segment term  h(d) = tau t - log(2 t eps)  and the same
# central path as the SOCP, without its ill-conditioning near t = |d|.
# --------------------------------------------------------------------------------------------

@njit(cache=True, nogil=True, error_model="numpy")
def _seg(x: np.ndarray, dd: np.ndarray, j: int, m: int) -> tuple[float, float]:
    sx = dd[j, 0]
    sy = dd[j, 1]
    if j >= 1:
        sx -= x[2 * j - 2]
        sy -= x[2 * j - 1]
    if j < m:
        sx += x[2 * j]
        sy += x[2 * j + 1]
    return sx, sy


@njit(cache=True, nogil=True, error_model="numpy")
def _badd(ab: np.ndarray, i: int, j: int, v: float) -> None:
    if i > j:
        i, j = j, i
    ab[j + 4, 4 + i - j] += v


@njit(cache=True, nogil=True, error_model="numpy")
def _grad_hess(x: np.ndarray, dd: np.ndarray, r2: np.ndarray, tau: float,
               g: np.ndarray, ab: np.ndarray) -> bool:
    """Gradient ``g`` and Hessian ``ab`` (band form, see :func:`_band_factor`) of the barrier.

    Returns False if a waypoint is not strictly inside its disk.
    """
    m = r2.shape[0]
    eps = 1.0 / tau
    g[:] = 0.0
    ab[:, :] = 0.0
    for k in range(4):
        ab[k, 4] = 1.0
    for j in range(m + 1):
        sx, sy = _seg(x, dd, j, m)
        nn = math.hypot(sx, sy)
        s = math.hypot(eps, nn)
        t = eps + s
        tan = tau / t            # gradient factor and curvature across the segment
        rad = 1.0 / (t * s)      # curvature along the segment
        gx = tan * sx
        gy = tan * sy
        if nn > 0.0:
            ux = sx / nn
            uy = sy / nn
            hxx = tan * uy * uy + rad * ux * ux
            hyy = tan * ux * ux + rad * uy * uy
            hxy = (rad - tan) * ux * uy
        else:
            hxx = tan
            hyy = tan
            hxy = 0.0
        p = 2 * j - 2
        q = 2 * j
        if j >= 1:
            g[p] -= gx
            g[p + 1] -= gy
            _badd(ab, p, p, hxx)
            _badd(ab, p, p + 1, hxy)
            _badd(ab, p + 1, p + 1, hyy)
        if j < m:
            g[q] += gx
            g[q + 1] += gy
            _badd(ab, q, q, hxx)
            _badd(ab, q, q + 1, hxy)
            _badd(ab, q + 1, q + 1, hyy)
            if j >= 1:
                _badd(ab, p, q, -hxx)
                _badd(ab, p, q + 1, -hxy)
                _badd(ab, p + 1, q, -hxy)
                _badd(ab, p + 1, q + 1, -hyy)
    for i in range(m):
        p = 2 * i
        vx = x[p]
        vy = x[p + 1]
        qd = r2[i] - vx * vx - vy * vy
        if not qd > 0.0:
            return False
        inv = 1.0 / qd
        k = 4.0 * inv * inv
        g[p] += 2.0 * vx * inv
        g[p + 1] += 2.0 * vy * inv
        _badd(ab, p, p, k * vx * vx + 2.0 * inv)
        _badd(ab, p, p + 1, k * vx * vy)
        _badd(ab, p + 1, p + 1, k * vy * vy + 2.0 * inv)
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def _first_root(qa: float, qb: float, qc: float) -> float:
    """Smallest positive root of ``qa a^2 + qb a + qc`` (``qc > 0``), or inf."""
    best = np.inf
    if qa == 0.0:
        if qb < 0.0:
            best = -qc / qb
        return best
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return best
    sq = math.sqrt(disc)
    qq = -0.5 * (qb + sq) if qb >= 0.0 else -0.5 * (qb - sq)
    if qq != 0.0:
        r1 = qq / qa
        r2 = qc / qq
        if r1 > 0.0 and r1 < best:
            best = r1
        if r2 > 0.0 and r2 < best:
            best = r2
    return best


@njit(cache=True, nogil=True, error_model="numpy")
def _max_step(x: np.ndarray, dx: np.ndarray, r2: np.ndarray) -> float:
    """Largest step along ``dx`` keeping every waypoint in its disk."""
    amax = np.inf
    for i in range(r2.shape[0]):
        p = 2 * i
        vx = x[p]
        vy = x[p + 1]
        ex = dx[p]
        ey = dx[p + 1]
        qd = r2[i] - vx * vx - vy * vy
        a = _first_root(-(ex * ex + ey * ey), -2.0 * (vx * ex + vy * ey), qd)
        if a < amax:
            amax = a
    return amax


@njit(cache=True, nogil=True, error_model="numpy")
def _dphi(x: np.ndarray, dx: np.ndarray, dd: np.ndarray, r2: np.ndarray, tau: float,
          alpha: float) -> float:
    """``phi(x + alpha dx) - phi(x)`` computed without cancellation (inf if infeasible)."""
    m = r2.shape[0]
    eps = 1.0 / tau
    lin = 0.0
    logs = 0.0
    for j in range(m + 1):
        sx, sy = _seg(x, dd, j, m)
        ex = 0.0
        ey = 0.0
        if j >= 1:
            ex -= dx[2 * j - 2]
            ey -= dx[2 * j - 1]
        if j < m:
            ex += dx[2 * j]
            ey += dx[2 * j + 1]
        s0 = math.hypot(eps, math.hypot(sx, sy))
        s1 = math.hypot(eps, math.hypot(sx + alpha * ex, sy + alpha * ey))
        dn2 = alpha * (2.0 * (sx * ex + sy * ey) + alpha * (ex * ex + ey * ey))
        dt = dn2 / (s0 + s1)
        lin += dt
        logs += math.log1p(dt / (eps + s0))
    for i in range(m):
        p = 2 * i
        vx = x[p]
        vy = x[p + 1]
        ex = dx[p]
        ey = dx[p + 1]
        qd = r2[i] - vx * vx - vy * vy
        dq = -alpha * (2.0 * (vx * ex + vy * ey) + alpha * (ex * ex + ey * ey))
        ratio = dq / qd
        if not ratio > -1.0:
            return np.inf
        logs += math.log1p(ratio)
    return tau * lin - logs


@njit(cache=True, nogil=True, error_model="numpy")
def _length(x: np.ndarray, dd: np.ndarray, m: int) -> float:
    tot = 0.0
    for j in range(m + 1):
        sx, sy = _seg(x, dd, j, m)
        tot += math.hypot(sx, sy)
    return tot


@njit(cache=True, nogil=True, error_model="numpy")
def _band_factor(ab: np.ndarray, inv: np.ndarray) -> int:
    """Cholesky factorisation, in place, of an SPD band matrix of half-bandwidth 4.

    ``ab`` has shape ``(n + 4, 5)``: row ``j + 4`` holds column ``j`` of the upper band,
    ``ab[j + 4, 4 + i - j] = A[i, j]`` for ``j - 4 <= i <= j``; rows 0..3 are an identity pad
    (``ab[k] = (0, 0, 0, 0, 1)``) so that every loop has a fixed trip count. ``ab`` is
    overwritten by the factor ``U`` (``A = U^T U``) and ``inv`` (length ``n + 4``) by the
    reciprocals of its diagonal. A pivot that is not safely positive (round-off near the end of
    an interior-point path) is replaced by a huge value, which freezes that direction (the
    usual interior-point safeguard). Returns the number of such pivots.
    """
    n = ab.shape[0] - 4
    bad = 0
    for k in range(4):
        inv[k] = 1.0
    for j in range(4, n + 4):
        for l in range(4):
            i = j - 4 + l
            s = ab[j, l]
            for k in range(l):
                s -= ab[i, 4 + k - l] * ab[j, k]
            ab[j, l] = s * inv[i]
        s = ab[j, 4]
        d0 = s
        for k in range(4):
            s -= ab[j, k] * ab[j, k]
        if not s > 1e-30 * abs(d0) or not s > 0.0:
            s = 1e128
            bad += 1
        p = math.sqrt(s)
        ab[j, 4] = p
        inv[j] = 1.0 / p
    return bad


@njit(cache=True, nogil=True, error_model="numpy")
def _band_backsolve(ab: np.ndarray, inv: np.ndarray, rhs: np.ndarray, out: np.ndarray,
                    work: np.ndarray) -> None:
    """Solve ``U^T U out = rhs`` with the factor from :func:`_band_factor` (``work``: n + 4)."""
    n = ab.shape[0] - 4
    for k in range(4):
        work[k] = 0.0
    for j in range(4, n + 4):
        s = rhs[j - 4]
        for k in range(4):
            s -= ab[j, k] * work[j - 4 + k]
        work[j] = s * inv[j]
    for j in range(n + 3, 3, -1):
        yj = work[j] * inv[j]
        work[j] = yj
        for k in range(4):
            work[j - 4 + k] -= ab[j, k] * yj
    for j in range(n):
        out[j] = work[j + 4]


@njit(cache=True, nogil=True, error_model="numpy")
def _band_solve(ab: np.ndarray, rhs: np.ndarray, out: np.ndarray) -> int:
    """Factor ``ab`` in place and solve ``A out = rhs``; returns the number of bad pivots."""
    n = ab.shape[0] - 4
    inv = np.empty(n + 4)
    work = np.empty(n + 4)
    bad = _band_factor(ab, inv)
    _band_backsolve(ab, inv, rhs, out, work)
    return bad


@njit(cache=True, nogil=True, error_model="numpy")
def _move(x: np.ndarray, dx: np.ndarray, r2: np.ndarray, alpha: float) -> bool:
    """``x += alpha dx`` if every point stays strictly inside its disk in floating point."""
    m = r2.shape[0]
    for i in range(m):
        vx = x[2 * i] + alpha * dx[2 * i]
        vy = x[2 * i + 1] + alpha * dx[2 * i + 1]
        if not r2[i] - vx * vx - vy * vy > 0.0:
            return False
    for k in range(2 * m):
        x[k] += alpha * dx[k]
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def _barrier_core(x: np.ndarray, dd: np.ndarray, r2: np.ndarray, tol: float, floor: float,
                  tau0: float, max_newton: int, stats: np.ndarray) -> int:
    """Log-barrier path following from the strictly feasible ``x`` (updated in place).

    Damped Newton on the self-concordant barrier for each ``tau`` (backtracking on the exact
    barrier difference, never below the step ``1/(1+lambda)`` that self-concordance guarantees),
    then ``tau *= 50`` until ``nu / tau <= tol * length``. Returns the number of Newton
    iterations (negative if the path was left early because of round-off; ``x`` is then still
    strictly feasible and near-optimal).
    """
    m = r2.shape[0]
    n = 2 * m
    nu = 3.0 * m + 2.0
    g = np.empty(n)
    ab = np.empty((n + 4, 5))
    dx = np.empty(n)
    tau = tau0
    mu = 50.0
    newton = 0
    while newton < max_newton:
        prev = np.inf
        for _ in range(60):
            newton += 1
            if not _grad_hess(x, dd, r2, tau, g, ab):
                return -newton
            for k in range(n):
                g[k] = -g[k]
            stats[0] += _band_solve(ab, g, dx)
            lam2 = np.dot(g, dx)
            if not (lam2 >= 0.0) or not np.isfinite(lam2):
                return -newton
            alpha = min(1.0, 0.99 * _max_step(x, dx, r2))
            damped = min(1.0 / (1.0 + math.sqrt(lam2)), alpha)
            while alpha > damped and _dphi(x, dx, dd, r2, tau, alpha) > -0.01 * alpha * lam2:
                alpha *= 0.5
            if alpha < damped:
                alpha = damped
            while not _move(x, dx, r2, alpha):
                alpha *= 0.5
                if alpha <= 1e-16:
                    return -newton
            # centred enough, or at the round-off floor (no quadratic decrease any more)
            if lam2 <= 1e-2 or (lam2 < 1e-1 and lam2 > 0.25 * prev) or newton >= max_newton:
                break
            prev = lam2
        stats[1] += 1
        if nu / tau <= tol * max(_length(x, dd, m), floor):
            break
        tau *= mu
    stats[2] = tau
    return newton


# --------------------------------------------------------------------------------------------
# Primal-dual interior-point method on the SOCP itself (the main solver).
#   variables  x = (t_0, v_1x, v_1y, t_1, ..., v_Mx, v_My, t_M)   (n = 3M + 1)
#   cones      k = j in 0..M:        s_k = (t_j, d_j),  d_j = D[j] + v_{j+1} - v_j
#              k = M + 1 + i:        s_k = (r_i, v_i)
#   primal     min sum t_j   s.t. s = A x + b in K
#   dual       max -b'z      s.t. A'z = c, z in K   (z_k0 = 1 on the segment cones)
# Nesterov-Todd scaling, Mehrotra predictor-corrector; the normal matrix A' W^-2 A, with the t
# unknowns eliminated, is block tridiagonal in the offsets v (band width 3).
# The primal iterate stays feasible by construction (s is recomputed from x).
# --------------------------------------------------------------------------------------------

@njit(cache=True, nogil=True, error_model="numpy")
def _jdet(v0: float, v1: float, v2: float) -> float:
    """``v0^2 - v1^2 - v2^2`` (the Lorentz determinant)."""
    n = math.hypot(v1, v2)
    return (v0 - n) * (v0 + n)


@njit(cache=True, nogil=True, error_model="numpy")
def _cone_s(x: np.ndarray, dd: np.ndarray, r: np.ndarray, S: np.ndarray) -> None:
    """Cone slacks ``s = A x + b`` of the iterate ``x``."""
    m = r.shape[0]
    for j in range(m + 1):
        sx = dd[j, 0]
        sy = dd[j, 1]
        if j >= 1:
            sx -= x[3 * j - 2]
            sy -= x[3 * j - 1]
        if j < m:
            sx += x[3 * j + 1]
            sy += x[3 * j + 2]
        S[j, 0] = x[3 * j]
        S[j, 1] = sx
        S[j, 2] = sy
    for i in range(m):
        S[m + 1 + i, 0] = r[i]
        S[m + 1 + i, 1] = x[3 * i + 1]
        S[m + 1 + i, 2] = x[3 * i + 2]


@njit(cache=True, nogil=True, error_model="numpy")
def _a_mul(dx: np.ndarray, m: int, out: np.ndarray) -> None:
    """``out = A dx`` (cone by cone)."""
    for j in range(m + 1):
        ex = 0.0
        ey = 0.0
        if j >= 1:
            ex -= dx[3 * j - 2]
            ey -= dx[3 * j - 1]
        if j < m:
            ex += dx[3 * j + 1]
            ey += dx[3 * j + 2]
        out[j, 0] = dx[3 * j]
        out[j, 1] = ex
        out[j, 2] = ey
    for i in range(m):
        out[m + 1 + i, 0] = 0.0
        out[m + 1 + i, 1] = dx[3 * i + 1]
        out[m + 1 + i, 2] = dx[3 * i + 2]


@njit(cache=True, nogil=True, error_model="numpy")
def _at_mul(y: np.ndarray, m: int, out: np.ndarray) -> None:
    """``out = A' y``."""
    out[:] = 0.0
    for j in range(m + 1):
        out[3 * j] += y[j, 0]
        if j >= 1:
            out[3 * j - 2] -= y[j, 1]
            out[3 * j - 1] -= y[j, 2]
        if j < m:
            out[3 * j + 1] += y[j, 1]
            out[3 * j + 2] += y[j, 2]
    for i in range(m):
        out[3 * i + 1] += y[m + 1 + i, 1]
        out[3 * i + 2] += y[m + 1 + i, 2]


@njit(cache=True, nogil=True, error_model="numpy")
def _w_mul(wb: np.ndarray, sc: np.ndarray, k: int, y0: float, y1: float,
           y2: float) -> tuple[float, float, float]:
    """``W_k y`` with ``W = eta [[w0, w1'], [w1, I + w1 w1' / (1 + w0)]]``.

    ``sc[k] = (eta, 1/eta, 1/(1 + w0), 1/det(lambda), 1/lambda_0)`` (see :func:`_nt_scaling`).
    """
    w0 = wb[k, 0]
    w1 = wb[k, 1]
    w2 = wb[k, 2]
    wy = w1 * y1 + w2 * y2
    f = y0 + wy * sc[k, 2]
    e = sc[k, 0]
    return e * (w0 * y0 + wy), e * (y1 + f * w1), e * (y2 + f * w2)


@njit(cache=True, nogil=True, error_model="numpy")
def _w_inv(wb: np.ndarray, sc: np.ndarray, k: int, y0: float, y1: float,
           y2: float) -> tuple[float, float, float]:
    """``W_k^-1 y`` (the same with ``w1 -> -w1`` and ``eta -> 1/eta``)."""
    w0 = wb[k, 0]
    w1 = wb[k, 1]
    w2 = wb[k, 2]
    wy = w1 * y1 + w2 * y2
    f = -y0 + wy * sc[k, 2]
    e = sc[k, 1]
    return e * (w0 * y0 - wy), e * (y1 + f * w1), e * (y2 + f * w2)


@njit(cache=True, nogil=True, error_model="numpy")
def _nt_scaling(S: np.ndarray, Z: np.ndarray, wb: np.ndarray, sc: np.ndarray,
                lam: np.ndarray) -> bool:
    """Nesterov-Todd scaling ``W z = W^-1 s = lambda`` of every cone; False if not interior."""
    for k in range(S.shape[0]):
        ds = _jdet(S[k, 0], S[k, 1], S[k, 2])
        dz = _jdet(Z[k, 0], Z[k, 1], Z[k, 2])
        if not (ds > 0.0 and dz > 0.0 and S[k, 0] > 0.0 and Z[k, 0] > 0.0):
            return False
        a = math.sqrt(ds)
        b = math.sqrt(dz)
        ia = 1.0 / a
        ib = 1.0 / b
        s0 = S[k, 0] * ia
        s1 = S[k, 1] * ia
        s2 = S[k, 2] * ia
        z0 = Z[k, 0] * ib
        z1 = Z[k, 1] * ib
        z2 = Z[k, 2] * ib
        ig = 0.5 / math.sqrt(0.5 * (1.0 + s0 * z0 + s1 * z1 + s2 * z2))
        w0 = (s0 + z0) * ig
        wb[k, 0] = w0
        wb[k, 1] = (s1 - z1) * ig
        wb[k, 2] = (s2 - z2) * ig
        e = math.sqrt(a * ib)
        sc[k, 0] = e
        sc[k, 1] = 1.0 / e
        sc[k, 2] = 1.0 / (1.0 + w0)
        sc[k, 3] = ia * ib          # 1 / det(lambda), det(lambda) = sqrt(det s det z)
        l0, l1, l2 = _w_mul(wb, sc, k, Z[k, 0], Z[k, 1], Z[k, 2])
        lam[k, 0] = l0
        lam[k, 1] = l1
        lam[k, 2] = l2
        sc[k, 4] = 1.0 / l0
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def _normal_matrix(wb: np.ndarray, sc: np.ndarray, m: int, ab: np.ndarray,
                   ratio: np.ndarray, ip00: np.ndarray) -> None:
    """Band form (see :func:`_band_factor`) of ``A' W^-2 A`` with the ``t`` unknowns eliminated.

    For a segment cone ``W^-2 = (2 w~ w~' - J) / eta^2`` with ``w~ = (w0, -w1)``; eliminating
    ``dt_j`` leaves ``(I - g g' + g g' / (1 + 2|w1|^2)) / eta^2`` on ``dv_{j+1} - dv_j``
    (``g = w1 / |w1|``), formed here without the cancellation that the explicit Schur
    complement would suffer near the end of the path. ``ratio[j] = p / p00`` and
    ``ip00[j] = 1 / p00`` are kept to eliminate and recover ``dt_j``. The unknowns are
    ``dv`` only: ``v_i`` (1-based) at ``2i - 2, 2i - 1``.
    """
    ab[:, :] = 0.0
    for k in range(4):
        ab[k, 4] = 1.0
    for j in range(m + 1):
        w0 = wb[j, 0]
        w1 = wb[j, 1]
        w2 = wb[j, 2]
        ie2 = sc[j, 1] * sc[j, 1]
        n2 = w1 * w1 + w2 * w2
        g0 = 1.0 + 2.0 * n2
        ip00[j] = 1.0 / (g0 * ie2)
        ratio[j, 0] = -2.0 * w0 * w1 / g0
        ratio[j, 1] = -2.0 * w0 * w2 / g0
        if n2 > 0.0:
            nn = math.sqrt(n2)
            ux = w1 / nn
            uy = w2 / nn
            rad = 1.0 / g0
            hxx = ie2 * (uy * uy + rad * ux * ux)
            hyy = ie2 * (ux * ux + rad * uy * uy)
            hxy = ie2 * (rad - 1.0) * ux * uy
        else:
            hxx = ie2
            hyy = ie2
            hxy = 0.0
        p = 2 * j - 2
        q = 2 * j
        if j >= 1:
            _badd(ab, p, p, hxx)
            _badd(ab, p, p + 1, hxy)
            _badd(ab, p + 1, p + 1, hyy)
        if j < m:
            _badd(ab, q, q, hxx)
            _badd(ab, q, q + 1, hxy)
            _badd(ab, q + 1, q + 1, hyy)
            if j >= 1:
                _badd(ab, p, q, -hxx)
                _badd(ab, p, q + 1, -hxy)
                _badd(ab, p + 1, q, -hxy)
                _badd(ab, p + 1, q + 1, -hyy)
    for i in range(m):
        k = m + 1 + i
        w1 = wb[k, 1]
        w2 = wb[k, 2]
        ie2 = sc[k, 1] * sc[k, 1]
        p = 2 * i
        _badd(ab, p, p, ie2 * (1.0 + 2.0 * w1 * w1))
        _badd(ab, p, p + 1, ie2 * 2.0 * w1 * w2)
        _badd(ab, p + 1, p + 1, ie2 * (1.0 + 2.0 * w2 * w2))


@njit(cache=True, nogil=True, error_model="numpy")
def _normal_solve(ab: np.ndarray, inv: np.ndarray, ratio: np.ndarray, ip00: np.ndarray,
                  m: int, rhs: np.ndarray, rv: np.ndarray, dv: np.ndarray, work: np.ndarray,
                  dx: np.ndarray) -> None:
    """Solve ``(A' W^-2 A) dx = rhs`` with the factor of the reduced matrix (``dt`` eliminated)."""
    for i in range(m):
        rv[2 * i] = rhs[3 * i + 1]
        rv[2 * i + 1] = rhs[3 * i + 2]
    for j in range(m + 1):
        ht = rhs[3 * j]
        if j >= 1:
            rv[2 * j - 2] += ratio[j, 0] * ht
            rv[2 * j - 1] += ratio[j, 1] * ht
        if j < m:
            rv[2 * j] -= ratio[j, 0] * ht
            rv[2 * j + 1] -= ratio[j, 1] * ht
    _band_backsolve(ab, inv, rv, dv, work)
    for i in range(m):
        dx[3 * i + 1] = dv[2 * i]
        dx[3 * i + 2] = dv[2 * i + 1]
    for j in range(m + 1):
        ex = 0.0
        ey = 0.0
        if j >= 1:
            ex -= dv[2 * j - 2]
            ey -= dv[2 * j - 1]
        if j < m:
            ex += dv[2 * j]
            ey += dv[2 * j + 1]
        dx[3 * j] = ip00[j] * rhs[3 * j] - ratio[j, 0] * ex - ratio[j, 1] * ey


@njit(cache=True, nogil=True, error_model="numpy")
def _w_inv_rows(wb: np.ndarray, sc: np.ndarray, Y: np.ndarray, out: np.ndarray) -> None:
    """``out[k] = W_k^-1 Y[k]`` for every cone (``out`` may be ``Y``)."""
    for k in range(Y.shape[0]):
        a0, a1, a2 = _w_inv(wb, sc, k, Y[k, 0], Y[k, 1], Y[k, 2])
        out[k, 0] = a0
        out[k, 1] = a1
        out[k, 2] = a2


@njit(cache=True, nogil=True, error_model="numpy")
def _lam_solve(lam: np.ndarray, sc: np.ndarray, rc: np.ndarray, y: np.ndarray) -> None:
    """``y = lam \\ rc``: solve ``lam o y = rc`` (Jordan product) cone by cone."""
    for k in range(lam.shape[0]):
        l0 = lam[k, 0]
        l1 = lam[k, 1]
        l2 = lam[k, 2]
        r0 = rc[k, 0]
        r1 = rc[k, 1]
        r2 = rc[k, 2]
        u0 = (l0 * r0 - l1 * r1 - l2 * r2) * sc[k, 3]
        il0 = sc[k, 4]
        y[k, 0] = u0
        y[k, 1] = (r1 - u0 * l1) * il0
        y[k, 2] = (r2 - u0 * l2) * il0


@njit(cache=True, nogil=True, error_model="numpy")
def _comp_rhs(lam: np.ndarray, wb: np.ndarray, sc: np.ndarray, dsa: np.ndarray,
              dza: np.ndarray, shift: float, rc: np.ndarray) -> None:
    """``rc = -lam o lam + shift e - (W^-1 dsa) o (W dza)`` (``dsa``, ``dza`` unused when
    ``shift < 0``: plain affine-scaling right-hand side)."""
    for k in range(lam.shape[0]):
        l0 = lam[k, 0]
        l1 = lam[k, 1]
        l2 = lam[k, 2]
        rc[k, 0] = -(l0 * l0 + l1 * l1 + l2 * l2)
        rc[k, 1] = -2.0 * l0 * l1
        rc[k, 2] = -2.0 * l0 * l2
        if shift >= 0.0:
            a0, a1, a2 = _w_inv(wb, sc, k, dsa[k, 0], dsa[k, 1], dsa[k, 2])
            b0, b1, b2 = _w_mul(wb, sc, k, dza[k, 0], dza[k, 1], dza[k, 2])
            rc[k, 0] += shift - (a0 * b0 + a1 * b1 + a2 * b2)
            rc[k, 1] -= a0 * b1 + b0 * a1
            rc[k, 2] -= a0 * b2 + b0 * a2


@njit(cache=True, nogil=True, error_model="numpy")
def _pd_direction(wb: np.ndarray, sc: np.ndarray, lam: np.ndarray, rc: np.ndarray,
                  rd: np.ndarray, m: int, ab: np.ndarray, inv: np.ndarray,
                  ratio: np.ndarray, ip00: np.ndarray, tmp: np.ndarray, res: np.ndarray,
                  corr: np.ndarray, rv: np.ndarray, dv: np.ndarray, work: np.ndarray,
                  y: np.ndarray, dx: np.ndarray, ds: np.ndarray, dz: np.ndarray) -> None:
    """Newton direction for ``A dx = ds``, ``A' dz = -rd``, ``lam o (W dz + W^-1 ds) = rc``.

    With ``u = lam \\ rc``: ``(A' W^-2 A) dx = rd + A' W^-1 u`` (solved with ``dt``
    eliminated, see :func:`_normal_matrix`) and ``dz = W^-1 (u - W^-1 ds)``.
    """
    _lam_solve(lam, sc, rc, y)
    _w_inv_rows(wb, sc, y, dz)
    _at_mul(dz, m, tmp)
    for k in range(tmp.shape[0]):
        tmp[k] += rd[k]
    # solve, then one step of iterative refinement on the full normal equations (matrix-free
    # product), which keeps the dual residual A'z - c from drifting when ill-conditioned
    dx[:] = 0.0
    for k in range(tmp.shape[0]):
        res[k] = tmp[k]
    for step in range(2):
        if step == 1:
            _a_mul(dx, m, ds)
            _w_inv_rows(wb, sc, ds, ds)
            _w_inv_rows(wb, sc, ds, ds)
            _at_mul(ds, m, res)
            for k in range(tmp.shape[0]):
                res[k] = tmp[k] - res[k]
        _normal_solve(ab, inv, ratio, ip00, m, res, rv, dv, work, corr)
        for k in range(dx.shape[0]):
            dx[k] += corr[k]
    _a_mul(dx, m, ds)
    _w_inv_rows(wb, sc, ds, dz)
    for k in range(dz.shape[0]):
        dz[k, 0] = y[k, 0] - dz[k, 0]
        dz[k, 1] = y[k, 1] - dz[k, 1]
        dz[k, 2] = y[k, 2] - dz[k, 2]
    _w_inv_rows(wb, sc, dz, dz)


@njit(cache=True, nogil=True, error_model="numpy")
def _cone_step(X: np.ndarray, dX: np.ndarray) -> float:
    """Largest ``alpha`` with every ``X_k + alpha dX_k`` in its (closed) cone."""
    amax = np.inf
    for k in range(X.shape[0]):
        x0 = X[k, 0]
        d0 = dX[k, 0]
        a = _first_root(d0 * d0 - dX[k, 1] * dX[k, 1] - dX[k, 2] * dX[k, 2],
                        2.0 * (x0 * d0 - X[k, 1] * dX[k, 1] - X[k, 2] * dX[k, 2]),
                        _jdet(x0, X[k, 1], X[k, 2]))
        if a < amax:
            amax = a
        if d0 < 0.0 and -x0 / d0 < amax:
            amax = -x0 / d0
    return amax


@njit(cache=True, nogil=True, error_model="numpy")
def _copy(src: np.ndarray, dst: np.ndarray) -> None:
    for k in range(src.shape[0]):
        dst[k] = src[k]


@njit(cache=True, nogil=True, error_model="numpy")
def _pd_core(x: np.ndarray, dd: np.ndarray, r: np.ndarray, tol: float, floor: float,
             max_iter: int, stats: np.ndarray) -> int:
    """Primal-dual path following from the strictly feasible ``x`` (updated in place).

    The error bound of an iterate is ``max(s'z, pobj - dobj) + |A'z - c|_1 |x|_inf``; the
    method stops when it is below ``tol * max(sum t, floor)`` and returns the number of
    iterations, or, negated, when the bound stalls (round-off on a degenerate face) or the
    iteration limit is hit. ``x`` is then the best iterate, primal feasible in any case.
    ``stats`` receives (best relative bound, gap, dual residual, bad pivots).
    """
    m = r.shape[0]
    n = 3 * m + 1
    kk = 2 * m + 1
    S = np.empty((kk, 3))
    Z = np.zeros((kk, 3))
    wb = np.empty((kk, 3))
    sc = np.empty((kk, 5))
    lam = np.empty((kk, 3))
    rc = np.empty((kk, 3))
    y = np.empty((kk, 3))
    dsa = np.empty((kk, 3))   # predictor
    dza = np.empty((kk, 3))
    ds = np.empty((kk, 3))    # corrector
    dz = np.empty((kk, 3))
    dx = np.empty(n)
    rd = np.empty(n)
    tmp = np.empty(n)
    res = np.empty(n)
    corr = np.empty(n)
    nv = 2 * m
    rv = np.empty(nv)
    dv = np.empty(nv)
    work = np.empty(nv + 4)
    ab = np.empty((nv + 4, 5))
    inv = np.empty(nv + 4)
    ratio = np.empty((m + 1, 2))
    ip00 = np.empty(m + 1)
    _cone_s(x, dd, r, S)
    # dual start: z = (1, 0, 0) on the segments (A'z = c), balanced on the disks
    mu0 = 0.0
    for j in range(m + 1):
        mu0 += S[j, 0]
    mu0 /= m + 1
    for j in range(m + 1):
        Z[j, 0] = 1.0
    for i in range(m):
        Z[m + 1 + i, 0] = mu0 / r[i]
    it = 0
    best = np.inf
    best_x = np.empty(n)
    _copy(x, best_x)
    stale = 0
    while True:
        _at_mul(Z, m, rd)
        for j in range(m + 1):
            rd[3 * j] -= 1.0
        gap = 0.0
        for k in range(kk):
            gap += S[k, 0] * Z[k, 0] + S[k, 1] * Z[k, 1] + S[k, 2] * Z[k, 2]
        pobj = 0.0
        dobj = 0.0
        for j in range(m + 1):
            pobj += S[j, 0]
            dobj -= dd[j, 0] * Z[j, 1] + dd[j, 1] * Z[j, 2]
        for i in range(m):
            dobj -= r[i] * Z[m + 1 + i, 0]
        # bound on pobj - optimum: the gaps, plus what the dual residual can hide (|x| <~ 1)
        rnorm = 0.0
        xmax = 1.0
        for k in range(n):
            rnorm += math.fabs(rd[k])
            if math.fabs(x[k]) > xmax:
                xmax = math.fabs(x[k])
        err = max(gap, pobj - dobj) + rnorm * xmax
        target = tol * max(pobj, floor)
        if err < best:
            stale = 0 if err < 0.5 * best else stale + 1
            best = err
            _copy(x, best_x)
            stats[0] = err / max(pobj, floor)
        else:
            stale += 1
        stats[1] = gap
        stats[2] = rnorm
        if best <= target:
            _copy(best_x, x)
            return it
        # give up when the bound has stopped halving: soon once round-off is the likely cause
        # (bound already small), only after a long plateau otherwise
        if it >= max_iter or stale >= (4 if stats[0] <= 1e-6 else 12):
            _copy(best_x, x)
            return -it
        it += 1
        mu = gap / kk
        if not _nt_scaling(S, Z, wb, sc, lam):
            _copy(best_x, x)
            return -it
        _normal_matrix(wb, sc, m, ab, ratio, ip00)
        stats[3] += _band_factor(ab, inv)
        # phase 0, predictor (affine scaling): rc = -lam o lam;
        # phase 1, corrector: rc = -lam o lam + sigma mu e - (W^-1 dsa) o (W dza).
        # (one call site per kernel keeps the compiled code, and numba's compile time, small)
        shift = -1.0
        alpha = 0.0
        for phase in range(2):
            dsp = dsa if phase == 0 else ds
            dzp = dza if phase == 0 else dz
            _comp_rhs(lam, wb, sc, dsa, dza, shift, rc)
            _pd_direction(wb, sc, lam, rc, rd, m, ab, inv, ratio, ip00, tmp, res, corr, rv, dv,
                          work, y, dx, dsp, dzp)
            alpha = min(_cone_step(S, dsp), _cone_step(Z, dzp))
            if phase == 0:
                aa = min(1.0, alpha)
                g2 = 0.0
                for k in range(kk):
                    for l in range(3):
                        g2 += (S[k, l] + aa * dsa[k, l]) * (Z[k, l] + aa * dza[k, l])
                shift = min(1.0, (max(g2, 0.0) / gap) ** 3) * mu
        alpha = min(1.0, 0.99 * alpha)
        check = 0.0
        for k in range(n):
            check += dx[k]
        for k in range(kk):
            check += dz[k, 0] + dz[k, 1] + dz[k, 2]
        if not (alpha > 0.0 and np.isfinite(check)):
            # no usable step (round-off produced inf/nan): keep the best iterate
            _copy(best_x, x)
            return -it
        for k in range(n):
            x[k] += alpha * dx[k]
        for k in range(kk):
            for l in range(3):
                Z[k, l] += alpha * dz[k, l]
        _cone_s(x, dd, r, S)


@njit(cache=True, nogil=True, error_model="numpy")
def _start_point(dd: np.ndarray, c: np.ndarray, r: np.ndarray, u0: np.ndarray,
                 x: np.ndarray, with_t: bool) -> None:
    """Strictly interior start: the warm start pulled into 0.9 of each disk (scaled units).

    With ``with_t`` the layout is the SOCP's ``(t_0, v_1, t_1, ...)`` and every ``t_j`` is set a
    little above its segment length; otherwise ``x = (v_1, v_2, ...)``.
    """
    m = r.shape[0]
    step = 3 if with_t else 2
    off = 1 if with_t else 0
    for i in range(m):
        vx = u0[i, 0] - c[i, 0]
        vy = u0[i, 1] - c[i, 1]
        n = math.hypot(vx, vy)
        if n > 0.9 * r[i]:
            f = 0.9 * r[i] / n
            vx *= f
            vy *= f
        x[step * i + off] = vx
        x[step * i + off + 1] = vy
    if with_t:
        tot = 0.0
        for j in range(m + 1):
            sx = dd[j, 0]
            sy = dd[j, 1]
            if j >= 1:
                sx -= x[3 * j - 2]
                sy -= x[3 * j - 1]
            if j < m:
                sx += x[3 * j + 1]
                sy += x[3 * j + 2]
            x[3 * j] = math.hypot(sx, sy)
            tot += x[3 * j]
        pad = 1e-2 * max(tot, 1e-3) / (m + 1)
        for j in range(m + 1):
            x[3 * j] = 1.1 * x[3 * j] + pad


@njit(cache=True, nogil=True, error_model="numpy")
def _setup_piece(pa: np.ndarray, pb: np.ndarray, c0: np.ndarray, r0: np.ndarray,
                 w0: np.ndarray, scaled: np.ndarray, r: np.ndarray, dd: np.ndarray,
                 x: np.ndarray) -> tuple[float, float, float]:
    """Scale one piece (every radius > 0, between the fixed points ``pa`` and ``pb``) to unit
    size: ``scaled[0]`` the centres, ``scaled[1]`` the warm start, ``r`` the radii, ``dd`` the
    centre-to-centre vectors, ``x`` the SOCP start. Returns the shift and the scale."""
    m = r0.shape[0]
    lo0 = min(pa[0], pb[0])
    hi0 = max(pa[0], pb[0])
    lo1 = min(pa[1], pb[1])
    hi1 = max(pa[1], pb[1])
    rmax = 0.0
    for i in range(m):
        lo0 = min(lo0, c0[i, 0])
        hi0 = max(hi0, c0[i, 0])
        lo1 = min(lo1, c0[i, 1])
        hi1 = max(hi1, c0[i, 1])
        rmax = max(rmax, r0[i])
    sh0 = 0.5 * (lo0 + hi0)
    sh1 = 0.5 * (lo1 + hi1)
    scale = max(hi0 - lo0, hi1 - lo1, rmax, 1e-300)
    for i in range(m):
        scaled[0, i, 0] = (c0[i, 0] - sh0) / scale
        scaled[0, i, 1] = (c0[i, 1] - sh1) / scale
        scaled[1, i, 0] = (w0[i, 0] - sh0) / scale
        scaled[1, i, 1] = (w0[i, 1] - sh1) / scale
        r[i] = r0[i] / scale
    px = (pa[0] - sh0) / scale
    py = (pa[1] - sh1) / scale
    for j in range(m + 1):
        qx = scaled[0, j, 0] if j < m else (pb[0] - sh0) / scale
        qy = scaled[0, j, 1] if j < m else (pb[1] - sh1) / scale
        dd[j, 0] = qx - px
        dd[j, 1] = qy - py
        px = qx
        py = qy
    _start_point(dd, scaled[0], r, scaled[1], x, True)
    return sh0, sh1, scale


def _solve_piece(pa: np.ndarray, pb: np.ndarray, c0: np.ndarray, r0: np.ndarray,
                 w0: np.ndarray, tol: float) -> np.ndarray:
    """Waypoints of one piece (every radius > 0) between the fixed points ``pa`` and ``pb``.

    Scales the piece to unit size and runs the primal-dual method; if round-off stopped it above
    ``max(100 tol, 1e-6)``, the barrier method continues from its point and the shorter result
    is kept. (The kernels are called from Python, not from another numba function: numba
    re-optimises a callee's code inside every caller, so nesting them would multiply the
    compile time.)
    """
    m = r0.shape[0]
    scaled = np.empty((2, m, 2))
    r = np.empty(m)
    dd = np.empty((m + 1, 2))
    x = np.zeros(3 * m + 1)
    sh0, sh1, scale = _setup_piece(pa, pb, c0, r0, w0, scaled, r, dd, x)
    c = scaled[0]
    stats = np.zeros(4)
    it = _pd_core(x, dd, r, tol, _LEN_FLOOR, 100, stats)
    v = np.stack([x[1::3], x[2::3]], axis=1)
    if it < 0 and stats[0] > max(100.0 * tol, 1e-6):
        vb = _barrier_run(dd, c, r, c + v, tol)
        if _length(vb.reshape(-1), dd, m) < _length(np.ascontiguousarray(v.reshape(-1)), dd, m):
            v = vb
    return np.array([sh0, sh1]) + scale * (c + v)


def _barrier_run(dd: np.ndarray, c: np.ndarray, r: np.ndarray, w: np.ndarray,
                 tol: float) -> np.ndarray:
    """Barrier method on a scaled piece from the start ``w``; returns the offsets ``v``."""
    m = r.shape[0]
    xb = np.empty(2 * m)
    _start_point(dd, c, r, np.ascontiguousarray(w), xb, False)
    tau0 = (3.0 * m + 2.0) / max(_length(xb, dd, m), _LEN_FLOOR)
    _barrier_core(xb, dd, r * r, tol, _LEN_FLOOR, tau0, 500, np.zeros(4))
    return xb.reshape(m, 2)


def _barrier_piece(pa: np.ndarray, pb: np.ndarray, c0: np.ndarray, r0: np.ndarray,
                   w0: np.ndarray, tol: float) -> np.ndarray:
    """The fallback alone (barrier method) on one piece; for tests and comparisons."""
    m = r0.shape[0]
    scaled = np.empty((2, m, 2))
    r = np.empty(m)
    dd = np.empty((m + 1, 2))
    sh0, sh1, scale = _setup_piece(pa, pb, c0, r0, w0, scaled, r, dd, np.zeros(3 * m + 1))
    v = _barrier_run(dd, scaled[0], r, scaled[1], tol)
    return np.array([sh0, sh1]) + scale * (scaled[0] + v)


def _as_points(arr: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(arr, dtype=np.float64).reshape(-1)
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be a finite point (x, y)")
    return a


def solve_points(a: np.ndarray, b: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                 x0: np.ndarray | None = None, tol: float = 1e-9) -> tuple[np.ndarray, float]:
    """Optimal waypoints of a fixed visiting order of disks (exact SOCP solution).

    Solves ``min ||a-u_1|| + sum_i ||u_i-u_{i+1}|| + ||u_M-b||`` subject to
    ``||u_i - c_i|| <= r_i`` with a banded primal-dual interior-point method (O(M) work per
    iteration, see the module docstring), followed by exact single-point polishing moves.

    Parameters
    ----------
    a, b : array_like, shape (2,)
        Fixed start and end (equal for a closed tour from a depot).
    centers : array_like, shape (M, 2)
        Disk centres in visiting order; ``M`` may be 0.
    radii : array_like, shape (M,)
        Disk radii, ``>= 0`` (0 pins the waypoint at the centre).
    x0 : array_like, shape (M, 2), optional
        Warm start (may be infeasible). The result is never longer than its projection onto
        the disks, nor than the path through the centres.
    tol : float
        Relative optimality tolerance on the length: the solver stops when its bound on the
        distance to the optimum is below ``tol`` times the length (lengths below 1 % of the
        instance's extent count as 1 % of it). Round-off limits what can be certified to
        about 1e-9..1e-8; the default asks for 1e-9.

    Returns
    -------
    points : numpy.ndarray, shape (M, 2)
        Waypoints, each with ``||u_i - c_i|| <= r_i`` exactly (clipped in floating point).
    length : float
        Length of the path through ``points``, recomputed from them.

    Raises
    ------
    InputError
        On badly shaped or non-finite input or a negative radius.
    """
    a = _as_points(a, "a")
    b = _as_points(b, "b")
    c = np.asarray(centers, dtype=np.float64)
    if c.size == 0:
        c = c.reshape(0, 2)
    if c.ndim != 2 or c.shape[1] != 2:
        raise InputError(f"centers must have shape (M, 2), got {c.shape}")
    m = c.shape[0]
    r = np.asarray(radii, dtype=np.float64).reshape(-1)
    if r.shape == (1,) and m != 1:
        r = np.full(m, r[0])
    if r.shape != (m,):
        raise InputError(f"radii must have shape ({m},), got {r.shape}")
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(r))):
        raise InputError("centers and radii must be finite")
    if np.any(r < 0):
        raise InputError("radii must be >= 0")
    if not (tol > 0):
        raise InputError("tol must be > 0")
    c = np.ascontiguousarray(c)
    r = np.ascontiguousarray(r)
    if m == 0:
        return np.zeros((0, 2)), path_length(a, b, c)
    start = c.copy()
    warm = None
    if x0 is not None:
        w = np.asarray(x0, dtype=np.float64)
        if w.shape != (m, 2):
            raise InputError(f"x0 must have shape ({m}, 2), got {w.shape}")
        if np.all(np.isfinite(w)):
            warm = np.ascontiguousarray(w.copy())
            _clip_all(warm, c, r)
            start = warm.copy()
    pts = np.concatenate([a[None, :], b[None, :], c])
    size = float(max(np.ptp(pts, axis=0).max(), r.max()))
    pinned = r <= _PIN_REL * size
    u = c.copy()
    free = np.flatnonzero(~pinned)
    if free.size:
        # split at the pinned waypoints into independent pieces
        cuts = np.flatnonzero(np.diff(free) != 1) + 1
        for piece in np.split(free, cuts):
            i0, i1 = int(piece[0]), int(piece[-1]) + 1
            pa = a if i0 == 0 else c[i0 - 1]
            pb = b if i1 == m else c[i1]
            u[i0:i1] = _solve_piece(pa, pb, c[i0:i1], r[i0:i1], start[i0:i1], float(tol))
    _clip_all(u, c, r)
    _sweep(a, b, u, c, r, True)
    _sweep(a, b, u, c, r, False)
    _clip_all(u, c, r)
    length = path_length(a, b, u)
    for cand in (c, warm):
        if cand is not None:
            lc = path_length(a, b, cand)
            if lc < length:
                u, length = cand.copy(), lc
    return u, length
