"""Primal-dual interior-point method (Mehrotra, Nesterov-Todd) on the SOCP itself.

Part of :mod:`dronemule.planning.flight.points_exact` (see its docstring for the method)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .banded import band_backsolve, band_factor
from .barrier import first_root
from .layout import add_segment_block, band_add, seg_vec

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
        sx, sy = seg_vec(x, dd[j, 0], dd[j, 1], j, m, 3, 1)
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
        ex, ey = seg_vec(dx, 0.0, 0.0, j, m, 3, 1)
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
    """Band form (see :func:`band_factor`) of ``A' W^-2 A`` with the ``t`` unknowns eliminated.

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
        add_segment_block(ab, j, m, hxx, hxy, hyy)
    for i in range(m):
        k = m + 1 + i
        w1 = wb[k, 1]
        w2 = wb[k, 2]
        ie2 = sc[k, 1] * sc[k, 1]
        p = 2 * i
        band_add(ab, p, p, ie2 * (1.0 + 2.0 * w1 * w1))
        band_add(ab, p, p + 1, ie2 * 2.0 * w1 * w2)
        band_add(ab, p + 1, p + 1, ie2 * (1.0 + 2.0 * w2 * w2))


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
    band_backsolve(ab, inv, rv, dv, work)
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
        a = first_root(d0 * d0 - dX[k, 1] * dX[k, 1] - dX[k, 2] * dX[k, 2],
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
def pd_core(x: np.ndarray, dd: np.ndarray, r: np.ndarray, tol: float, floor: float,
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
        stats[3] += band_factor(ab, inv)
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
