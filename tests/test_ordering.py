"""The one Hilbert curve (ordering.hilbert_keys), shared by the TSP backends and the search."""

from __future__ import annotations

import numpy as np
import pytest

from dronemule.planning.flight.ordering import hilbert_keys
from dronemule.planning.search.construct import hilbert_order


@pytest.mark.parametrize("bits", [1, 2, 3, 4])
def test_hilbert_keys_walk_the_grid_cell_by_cell(bits):
    """On the full 2**bits grid the keys number the cells 0..n*n-1, consecutive cells are
    edge neighbours (a Hilbert curve), and every aligned 2**k block is one run of keys."""
    n = 2 ** bits
    g = np.array([(x, y) for x in range(n) for y in range(n)], dtype=float)
    # the snap to the grid is exact for these points (the test's precondition)
    assert np.array_equal(((g - g.min(0)) / (n - 1) * (n - 1)).astype(int), g.astype(int))
    key = hilbert_keys(g, bits=bits)
    assert sorted(key.tolist()) == list(range(n * n))
    walk = g[np.argsort(key)]
    steps = np.abs(np.diff(walk, axis=0)).sum(axis=1)
    assert np.all(steps == 1)
    for k in range(1, bits):
        s = 2 ** k
        block = (g[:, 0] // s) * n + g[:, 1] // s
        for b in np.unique(block):
            kk = np.sort(key[block == b])
            assert kk[-1] - kk[0] == s * s - 1


def test_search_start_order_is_the_hilbert_order():
    rng = np.random.default_rng(4)
    c = rng.uniform(-50, 80, (300, 2))
    assert np.array_equal(hilbert_order(c), np.argsort(hilbert_keys(c), kind="stable"))
    assert hilbert_order(c[:1]).tolist() == [0] and hilbert_order(c[:0]).size == 0


def _length(path: np.ndarray) -> float:
    return float(np.hypot(*np.diff(path, axis=0).T).sum())


@pytest.mark.parametrize("seed", range(12))
def test_improve_order_is_a_two_opt_and_or_opt_optimum(seed):
    """The one TSP 2-opt/Or-opt (also the search's start tour): from a poor order it ends
    where brute force finds no improving reversal nor move of 1-3 points."""
    from dronemule.planning.flight.ordering import improve_order

    n = 12
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 10, (n, 2))
    start, end = rng.uniform(0, 10, 2), rng.uniform(0, 10, 2)
    o = improve_order(pts, start, end, np.arange(n))
    assert sorted(o.tolist()) == list(range(n))
    path = np.vstack([start, pts[o], end])
    L = _length(path)
    assert L <= _length(np.vstack([start, pts, end]))
    tol = 1e-9
    for a in range(0, n):
        for b in range(a + 2, n + 1):
            new = path.copy()
            new[a + 1: b + 1] = path[a + 1: b + 1][::-1]
            assert _length(new) >= L - tol, ("2-opt", a, b)
    for i in range(1, n + 1):
        for k in range(1, 4):
            if i + k > n + 1:
                break
            blk = path[i: i + k]
            rest = np.vstack([path[:i], path[i + k:]])
            for j in range(rest.shape[0] - 1):
                for b in (blk, blk[::-1]):
                    new = np.vstack([rest[: j + 1], b, rest[j + 1:]])
                    assert _length(new) >= L - tol, ("or-opt", i, k, j)
