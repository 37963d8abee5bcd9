"""Band Cholesky factorisation and solves of the block-tridiagonal Newton systems.

Part of :mod:`dronemule.planning.flight.points_exact` (see its docstring for the method)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, error_model="numpy")
def band_factor(ab: np.ndarray, inv: np.ndarray) -> int:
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
def band_backsolve(ab: np.ndarray, inv: np.ndarray, rhs: np.ndarray, out: np.ndarray,
                    work: np.ndarray) -> None:
    """Solve ``U^T U out = rhs`` with the factor from :func:`band_factor` (``work``: n + 4)."""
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
def band_solve(ab: np.ndarray, rhs: np.ndarray, out: np.ndarray) -> int:
    """Factor ``ab`` in place and solve ``A out = rhs``; returns the number of bad pivots."""
    n = ab.shape[0] - 4
    inv = np.empty(n + 4)
    work = np.empty(n + 4)
    bad = band_factor(ab, inv)
    band_backsolve(ab, inv, rhs, out, work)
    return bad
