"""Tests of the proxy reduction for heavy overlap (planning/search/reduce.py) and its gate."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import dronemule.planning.search.ils as ils
from dronemule.planning.core.problem import Problem
from dronemule.planning.search import SearchParams, search
from dronemule.planning.search.reduce import gate, overlap_degree, reduce_disks
from dronemule.planning.core.served import first_service
from dronemule.planning.flight.solve import solve
from dronemule.planning.core.stop import MaxIterations


def _overlapping(n: int, seed: int) -> Problem:
    """n disks in [-1, 1]^2 with radii U(0.06, 0.1): each centre lies in ~4 other disks."""
    rng = np.random.RandomState(seed)
    c = rng.uniform(-1, 1, (n, 2))
    r = rng.uniform(0.06, 0.1, n)
    return Problem.from_points(c, r, start=(-1.2, -1.2))


def _sparse(n: int, seed: int) -> Problem:
    """n disks in a square of side 100 sqrt(n) with radii U(5, 30): little overlap, like the
    shared CETSP instances."""
    rng = np.random.RandomState(seed)
    side = 100.0 * np.sqrt(n)
    c = rng.uniform(0, side, (n, 2))
    r = rng.uniform(5, 30, n)
    return Problem.from_points(c, r, start=(0.0, 0.0))


def _seg_dist(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distances of the points c to the segment ab (plain numpy)."""
    ab = b - a
    l2 = float(ab @ ab)
    if l2 == 0.0:
        return np.hypot(*(c - a).T)
    t = np.clip(((c - a) @ ab) / l2, 0.0, 1.0)
    return np.hypot(*(c - (a + t[:, None] * ab)).T)


def _serves_all(path: np.ndarray, c: np.ndarray, r: np.ndarray) -> bool:
    """Every disk within reach of some segment (numpy, independent of the package)."""
    d = np.full(r.size, np.inf)
    for k in range(path.shape[0] - 1):
        d = np.minimum(d, _seg_dist(path[k], path[k + 1], c))
    return bool(np.all(d <= r * (1 + 1e-9)))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_proxies_inside_every_member_and_a_partition(seed):
    p = _overlapping(1500, seed)
    c, r = p.centers, p.radii
    red = reduce_disks(c, r, 0.5)
    assert red.size < 0.8 * p.n  # heavy overlap: a real reduction
    assert np.array_equal(np.sort(red.members), np.arange(p.n))  # each disk in one proxy
    for q in range(red.size):
        mem = red.members_of(q)
        d = np.hypot(*(c[mem] - red.centers[q]).T)
        # the farthest point of the proxy from each member centre is inside that member
        assert np.all(d + red.radii[q] <= r[mem]), q
        if mem.size > 1:
            # ... and the proxy keeps the minimum radius ratio
            assert red.radii[q] >= 0.5 * r[mem].min() * (1 - 1e-6)


def test_min_ratio_trades_size_for_room():
    p = _overlapping(1200, 3)
    sizes = [reduce_disks(p.centers, p.radii, m).size for m in (0.0, 0.5, 0.9)]
    assert sizes[0] < sizes[1] < sizes[2] <= p.n


def test_tour_of_reduced_instance_serves_the_original():
    p = _overlapping(1500, 4)
    red = reduce_disks(p.centers, p.radii, 0.7)
    q = Problem(red.centers, red.radii, p.start, p.end, closed=True)
    res = solve(q, "exact")
    path = np.asarray(res.path)
    seg, _ = first_service(path, p.centers, p.radii)
    assert np.all(seg >= 0)
    assert _serves_all(path, p.centers, p.radii)


@pytest.mark.parametrize("n,seed", [(100, 0), (500, 1), (1000, 2), (2000, 3)])
def test_gate_off_for_small_instances_with_little_overlap(n, seed):
    p = _sparse(n, seed)
    assert overlap_degree(p.centers, p.radii) < 1.0
    prm = SearchParams()
    assert not gate(p.centers, p.radii, prm.reduce_min_disks, prm.reduce_min_overlap)


def test_gate_needs_both_size_and_overlap():
    prm = SearchParams()
    small = _overlapping(1500, 5)  # heavy overlap but below the size threshold
    assert overlap_degree(small.centers, small.radii) >= prm.reduce_min_overlap
    assert not gate(small.centers, small.radii, prm.reduce_min_disks, prm.reduce_min_overlap)
    big = _overlapping(2500, 5)
    assert gate(big.centers, big.radii, prm.reduce_min_disks, prm.reduce_min_overlap)
    sparse = _sparse(2500, 5)
    assert not gate(sparse.centers, sparse.radii, prm.reduce_min_disks, prm.reduce_min_overlap)


def _gated_params() -> SearchParams:
    """The reduction on from 400 essential disks (small instances keep the test fast)."""
    return SearchParams(reduce_min_disks=400, sweep=False)  # the reduction, not the sweep


def test_gated_search_is_feasible_and_never_longer_than_exact(monkeypatch):
    calls = []
    orig = ils.reduce_disks

    def spy(*a, **k):
        out = orig(*a, **k)
        calls.append(out.size)
        return out

    monkeypatch.setattr(ils, "reduce_disks", spy)
    p = _overlapping(900, 6)
    exact = solve(p, "exact")
    res = solve(p, "best", stop=MaxIterations(60), seed=0, params=_gated_params())
    assert calls and calls[0] < p.n  # the reduction did run
    path = np.asarray(res.path)
    assert _serves_all(path, p.centers, p.radii)
    seg, _ = first_service(path, p.centers, p.radii)
    assert np.all(seg >= 0)
    assert res.length <= exact.length + 1e-9 * exact.length
    # the search itself (before solve's fallback) returns a feasible tour too
    sr = search(p, MaxIterations(30), seed=1, params=_gated_params())
    w = np.vstack([p.start, sr.waypoints, p.end])
    assert _serves_all(w, p.centers, p.radii)
    assert np.isclose(sr.length, np.sum(np.hypot(*np.diff(w, axis=0).T)))


def test_gated_search_is_deterministic_with_seed_and_max_iterations():
    p = _overlapping(900, 7)
    a = search(p, MaxIterations(40), seed=3, params=_gated_params())
    b = search(p, MaxIterations(40), seed=3, params=_gated_params())
    assert a.iterations == b.iterations
    assert np.array_equal(a.waypoints, b.waypoints)
    assert np.array_equal(a.order, b.order)


def test_dense_cluster_with_far_outliers():
    """Tiny radii and a huge extent (the grid stays about 4n cells): still a valid reduction."""
    rng = np.random.RandomState(8)
    c = np.vstack([rng.uniform(0, 0.01, (2500, 2)), rng.uniform(0, 1e6, (10, 2))])
    r = np.full(c.shape[0], 1e-3)
    red = reduce_disks(c, r, 0.5)
    assert red.size < 0.5 * c.shape[0]
    assert np.array_equal(np.sort(red.members), np.arange(c.shape[0]))
    for q in range(red.size):
        mem = red.members_of(q)
        assert np.all(np.hypot(*(c[mem] - red.centers[q]).T) + red.radii[q] <= r[mem])


def test_reduced_starts_keep_their_local_search_below_windows(monkeypatch):
    """The proxies' constructions run with no time left; above the window bound they still
    get the full local search and exact polish of a whole-tour start (without it a start
    tour here is 20% longer), so the start does not depend on where windows begin."""
    starts = []
    orig = ils._load_unfolded

    def spy(ctx, s, red, sub):
        starts.append(sub.length)
        return orig(ctx, s, red, sub)

    monkeypatch.setattr(ils, "_load_unfolded", spy)
    p = _overlapping(900, 6)
    base = dataclasses.replace(_gated_params(), reduce_starts=2, window_reduce_starts=2)
    search(p, MaxIterations(3), seed=2, params=base)
    whole = list(starts)
    starts.clear()
    # windows above 50 disks: the main search windows, the proxies' constructions must not
    search(p, MaxIterations(3), seed=2, params=dataclasses.replace(base, window_above=50))
    assert len(whole) == 2 and starts == whole


def _reduced_start_length(p: Problem, params: SearchParams) -> float:
    """The length of the best reduced start, built under a 60 s clock (all starts fit)."""
    from dronemule.planning.core.stop import MaxRuntime

    ctx = ils._Ctx(p, params)
    best = ils._State(ctx.K, ctx.K, ctx.start, ctx.end)
    stop = MaxRuntime(60.0)
    stop.start()
    _, interrupted, loaded, _ = ils._reduced_starts(p, ctx, best, stop, 4, params)
    assert loaded and not interrupted and ctx.feasible(best)
    path = np.vstack([p.start, best.P[1: best.m + 1], p.end])
    assert _serves_all(path, ctx.ce, ctx.re)  # every essential disk, checked independently
    return best.length()


def test_reduced_starts_split_between_two_processes():
    """Under a time limit with two workers the odd starts are a forked helper's: the same two
    starts as in one process (start 1 is the shorter one here, so the helper's tour must have
    come back)."""
    if not ils.fork_allowed():
        pytest.skip("this platform cannot fork")
    p = _overlapping(900, 8)
    one = dataclasses.replace(_gated_params(), reduce_starts=2, workers=1)
    first = _reduced_start_length(p, dataclasses.replace(one, reduce_starts=1))
    both = _reduced_start_length(p, one)
    assert both < first - 1e-9 * first  # start 1 beats start 0 on this instance
    split = _reduced_start_length(p, dataclasses.replace(one, workers=2))
    assert split == pytest.approx(both, rel=1e-12)
