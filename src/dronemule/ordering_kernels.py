"""numba kernels for the scalable TSP backend (2-opt with neighbour lists and Or-opt)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _d(p: np.ndarray, i: int, j: int) -> float:
    return np.sqrt((p[i, 0] - p[j, 0]) ** 2 + (p[i, 1] - p[j, 1]) ** 2)


@njit(cache=True)
def two_opt_neighbours(p: np.ndarray, tour: np.ndarray, nb: np.ndarray,
                       max_rounds: int = 50) -> np.ndarray:
    """2-opt on a path with fixed first and last nodes, candidate moves from neighbour lists.

    ``tour`` lists node ids (first and last fixed); ``nb[i]`` are the nearest nodes of ``i``.
    Segment reversals are done in place; O(N k) per round plus the reversal cost.
    """
    n = len(tour)
    pos = np.empty(n, dtype=np.int64)
    for i in range(n):
        pos[tour[i]] = i
    for _ in range(max_rounds):
        improved = False
        for i in range(n - 1):
            a = tour[i]
            b = tour[i + 1]
            dab = _d(p, a, b)
            for kk in range(nb.shape[1]):
                c = nb[a, kk]
                j = pos[c]
                if j <= i + 1 or j >= n - 1 + 0:
                    # need a - b ... c - d with j > i+1 and j+1 < n
                    if not (j > i + 1 and j + 1 < n):
                        continue
                dac = _d(p, a, c)
                if dac >= dab:
                    break
                if j + 1 >= n:
                    continue
                d = tour[j + 1]
                delta = dac + _d(p, b, d) - dab - _d(p, c, d)
                if delta < -1e-12:
                    lo, hi = i + 1, j
                    while lo < hi:
                        t = tour[lo]
                        tour[lo] = tour[hi]
                        tour[hi] = t
                        pos[tour[lo]] = lo
                        pos[tour[hi]] = hi
                        lo += 1
                        hi -= 1
                    improved = True
                    b = tour[i + 1]
                    dab = _d(p, a, b)
        if not improved:
            break
    return tour
