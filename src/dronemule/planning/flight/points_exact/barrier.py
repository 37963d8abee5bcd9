"""Log-barrier path-following method on the SOCP (the fallback of the primal-dual method).

Part of :mod:`dronemule.planning.flight.points_exact` (see its docstring for the method)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .banded import band_solve
from .layout import add_segment_block, band_add, seg_vec

# --------------------------------------------------------------------------------------------
# Log-barrier method (the fallback of the primal-dual method below). The waypoints are
# u_i = c_i + v_i, x = (v_1x, v_1y, ..., v_Mx, v_My), and
# D[j] = c_{j+1} - c_j (c_0 = a, c_{M+1} = b), so segment j is d_j = D[j] + v_{j+1} - v_j with
# v_0 = v_{M+1} = 0. The length variable t_j of the SOCP is minimised out analytically: for a
# fixed d the cone term  tau t - log(t^2 - |d|^2)  is smallest at t = eps + sqrt(eps^2 + |d|^2)
# (eps = 1/tau), which leaves the smooth segment term  h(d) = tau t - log(2 t eps)  and the same
# central path as the SOCP, without its ill-conditioning near t = |d|.
# --------------------------------------------------------------------------------------------

@njit(cache=True, nogil=True, error_model="numpy")
def _grad_hess(x: np.ndarray, dd: np.ndarray, r2: np.ndarray, tau: float,
               g: np.ndarray, ab: np.ndarray) -> bool:
    """Gradient ``g`` and Hessian ``ab`` (band form, see :func:`band_factor`) of the barrier.

    Returns False if a waypoint is not strictly inside its disk.
    """
    m = r2.shape[0]
    eps = 1.0 / tau
    g[:] = 0.0
    ab[:, :] = 0.0
    for k in range(4):
        ab[k, 4] = 1.0
    for j in range(m + 1):
        sx, sy = seg_vec(x, dd[j, 0], dd[j, 1], j, m, 2, 0)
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
        if j >= 1:
            g[2 * j - 2] -= gx
            g[2 * j - 1] -= gy
        if j < m:
            g[2 * j] += gx
            g[2 * j + 1] += gy
        add_segment_block(ab, j, m, hxx, hxy, hyy)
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
        band_add(ab, p, p, k * vx * vx + 2.0 * inv)
        band_add(ab, p, p + 1, k * vx * vy)
        band_add(ab, p + 1, p + 1, k * vy * vy + 2.0 * inv)
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def first_root(qa: float, qb: float, qc: float) -> float:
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


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _disk_load(x: np.ndarray, dx: np.ndarray, r2: np.ndarray, i: int
               ) -> tuple[float, float, float]:
    """Slack ``r_i^2 - |v_i|^2`` of waypoint i, ``v_i . dv_i`` and ``|dv_i|^2`` (the per-disk
    loads of :func:`_max_step` and :func:`_dphi`, inlined in both hot loops)."""
    p = 2 * i
    vx = x[p]
    vy = x[p + 1]
    ex = dx[p]
    ey = dx[p + 1]
    return r2[i] - vx * vx - vy * vy, vx * ex + vy * ey, ex * ex + ey * ey


@njit(cache=True, nogil=True, error_model="numpy")
def _max_step(x: np.ndarray, dx: np.ndarray, r2: np.ndarray) -> float:
    """Largest step along ``dx`` keeping every waypoint in its disk."""
    amax = np.inf
    for i in range(r2.shape[0]):
        qd, ve, ee = _disk_load(x, dx, r2, i)
        a = first_root(-ee, -2.0 * ve, qd)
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
        sx, sy = seg_vec(x, dd[j, 0], dd[j, 1], j, m, 2, 0)
        ex, ey = seg_vec(dx, 0.0, 0.0, j, m, 2, 0)
        s0 = math.hypot(eps, math.hypot(sx, sy))
        s1 = math.hypot(eps, math.hypot(sx + alpha * ex, sy + alpha * ey))
        dn2 = alpha * (2.0 * (sx * ex + sy * ey) + alpha * (ex * ex + ey * ey))
        dt = dn2 / (s0 + s1)
        lin += dt
        logs += math.log1p(dt / (eps + s0))
    for i in range(m):
        qd, ve, ee = _disk_load(x, dx, r2, i)
        dq = -alpha * (2.0 * ve + alpha * ee)
        ratio = dq / qd
        if not ratio > -1.0:
            return np.inf
        logs += math.log1p(ratio)
    return tau * lin - logs


@njit(cache=True, nogil=True, error_model="numpy")
def barrier_length(x: np.ndarray, dd: np.ndarray, m: int) -> float:
    tot = 0.0
    for j in range(m + 1):
        sx, sy = seg_vec(x, dd[j, 0], dd[j, 1], j, m, 2, 0)
        tot += math.hypot(sx, sy)
    return tot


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
def barrier_core(x: np.ndarray, dd: np.ndarray, r2: np.ndarray, tol: float, floor: float,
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
            stats[0] += band_solve(ab, g, dx)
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
        if nu / tau <= tol * max(barrier_length(x, dd, m), floor):
            break
        tau *= mu
    stats[2] = tau
    return newton
