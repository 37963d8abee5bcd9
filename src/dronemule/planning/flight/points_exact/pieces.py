"""The driver: split the order into independent pieces at pinned disks, start points, the
primal-dual solve with the barrier fallback, and :func:`solve_points`.

Part of :mod:`dronemule.planning.flight.points_exact` (see its docstring for the method)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ....errors import InputError
from ...core.geometry import polyline_length
from .barrier import barrier_core, barrier_length
from .layout import seg_vec
from .primal_dual import pd_core
from .reflection import clip_all, sweep

# A disk whose radius is below this fraction of the instance's size pins its point at the centre.
_PIN_REL = 1e-13
# Floor (relative to the instance's size) of the length used to turn ``tol`` into a gap target.
_LEN_FLOOR = 1e-2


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
            sx, sy = seg_vec(x, dd[j, 0], dd[j, 1], j, m, 3, 1)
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
    it = pd_core(x, dd, r, tol, _LEN_FLOOR, 100, stats)
    v = np.stack([x[1::3], x[2::3]], axis=1)
    if it < 0 and stats[0] > max(100.0 * tol, 1e-6):
        vb = _barrier_run(dd, c, r, c + v, tol)
        if (barrier_length(vb.reshape(-1), dd, m)
                < barrier_length(np.ascontiguousarray(v.reshape(-1)), dd, m)):
            v = vb
    return np.array([sh0, sh1]) + scale * (c + v)


def _barrier_run(dd: np.ndarray, c: np.ndarray, r: np.ndarray, w: np.ndarray,
                 tol: float) -> np.ndarray:
    """Barrier method on a scaled piece from the start ``w``; returns the offsets ``v``."""
    m = r.shape[0]
    xb = np.empty(2 * m)
    _start_point(dd, c, r, np.ascontiguousarray(w), xb, False)
    tau0 = (3.0 * m + 2.0) / max(barrier_length(xb, dd, m), _LEN_FLOOR)
    barrier_core(xb, dd, r * r, tol, _LEN_FLOOR, tau0, 500, np.zeros(4))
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
        return np.zeros((0, 2)), polyline_length(np.vstack([a, c, b]))
    start = c.copy()
    warm = None
    if x0 is not None:
        w = np.asarray(x0, dtype=np.float64)
        if w.shape != (m, 2):
            raise InputError(f"x0 must have shape ({m}, 2), got {w.shape}")
        if np.all(np.isfinite(w)):
            warm = np.ascontiguousarray(w.copy())
            clip_all(warm, c, r)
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
    clip_all(u, c, r)
    sweep(a, b, u, c, r, True)
    sweep(a, b, u, c, r, False)
    clip_all(u, c, r)
    length = polyline_length(np.vstack([a, u, b]))
    for cand in (c, warm):
        if cand is not None:
            lc = polyline_length(np.vstack([a, cand, b]))
            if lc < length:
                u, length = cand.copy(), lc
    return u, length
