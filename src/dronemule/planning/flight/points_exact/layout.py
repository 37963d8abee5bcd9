"""The variable layout both interior-point methods share: segment vectors from the waypoint
offsets, and the 2x2 blocks of a segment term in the banded (block-tridiagonal) Hessian.

Waypoint ``i`` (1-based, ``1..m``) has its offset ``v_i`` at ``x[stride (i - 1) + off]`` (the
barrier method: ``stride 2, off 0``; the primal-dual method, whose ``t_j`` sit in between:
``stride 3, off 1``). Segment ``j`` (``0..m``) is ``d_j = D_j - v_j + v_{j+1}`` with
``v_0 = v_{m+1} = 0``; the operations keep that order so both methods round alike.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, error_model="numpy")
def seg_vec(x: np.ndarray, bx: float, by: float, j: int, m: int, stride: int,
            off: int) -> tuple[float, float]:
    """``(bx, by) - v_j + v_{j+1}``: segment ``j`` (with ``b = D_j``) or its change (``b = 0``)."""
    sx = bx
    sy = by
    if j >= 1:
        sx -= x[stride * (j - 1) + off]
        sy -= x[stride * (j - 1) + off + 1]
    if j < m:
        sx += x[stride * j + off]
        sy += x[stride * j + off + 1]
    return sx, sy


@njit(cache=True, nogil=True, error_model="numpy")
def band_add(ab: np.ndarray, i: int, j: int, v: float) -> None:
    """Add ``v`` to entry ``(i, j)`` of the symmetric band matrix stored in ``ab``."""
    if i > j:
        i, j = j, i
    ab[j + 4, 4 + i - j] += v


@njit(cache=True, nogil=True, error_model="numpy")
def add_segment_block(ab: np.ndarray, j: int, m: int, hxx: float, hxy: float,
                      hyy: float) -> None:
    """Add the Hessian ``H`` of segment ``j``'s term: ``+H`` on the blocks of ``v_j`` and
    ``v_{j+1}``, ``-H`` on their coupling (``d_j`` depends on ``v_{j+1} - v_j``)."""
    p = 2 * j - 2
    q = 2 * j
    if j >= 1:
        band_add(ab, p, p, hxx)
        band_add(ab, p, p + 1, hxy)
        band_add(ab, p + 1, p + 1, hyy)
    if j < m:
        band_add(ab, q, q, hxx)
        band_add(ab, q, q + 1, hxy)
        band_add(ab, q + 1, q + 1, hyy)
        if j >= 1:
            band_add(ab, p, q, -hxx)
            band_add(ab, p, q + 1, -hxy)
            band_add(ab, p + 1, q, -hxy)
            band_add(ab, p + 1, q + 1, -hyy)
