"""Tests of the recombination of two pool members (:mod:`dronemule.planning.search.crossover`)."""

from __future__ import annotations

import numpy as np
import pytest

from dronemule.planning.core.problem import Problem
from dronemule.planning.search import SearchParams, search
from dronemule.planning.search import crossover as xo
from dronemule.planning.search import ils
from dronemule.planning.search import localsearch as ls
from dronemule.planning.core.stop import MaxIterations


def _dist_to_path(path: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance of each point c (N, 2) to the polyline path (plain numpy point-segment)."""
    d = np.full(c.shape[0], np.inf)
    for a, b in zip(path[:-1], path[1:]):
        ab = b - a
        l2 = float(ab @ ab)
        t = np.zeros(c.shape[0]) if l2 == 0 else np.clip(((c - a) @ ab) / l2, 0.0, 1.0)
        d = np.minimum(d, np.hypot(*(c - (a + t[:, None] * ab)).T))
    return d


def _problem(n: int, seed: int, closed: bool = True) -> Problem:
    """Random disks in a 40 x 40 box, radii 0.5-3 (many turning points, some overlap)."""
    rng = np.random.default_rng(seed)
    c = rng.uniform(0, 40, (n, 2))
    r = rng.uniform(0.5, 3.0, n)
    if closed:
        return Problem.from_points(c, r, start=(20.0, 20.0))
    return Problem.from_points(c, r, start=(0.0, 0.0), end=(40.0, 10.0), closed=False)


def _parents(p: Problem, seed: int):
    """The search's context and two different feasible members (random constructions)."""
    ctx = ils._Ctx(p, SearchParams())
    ls.seed_rng(seed)
    a = ils._State(ctx.K, ctx.K, ctx.start, ctx.end)
    b = ils._State(ctx.K, ctx.K, ctx.start, ctx.end)
    ils._random_construct(ctx, a)
    ils._random_construct(ctx, b)
    assert ctx.feasible(a) and ctx.feasible(b)
    return ctx, a, b


@pytest.mark.parametrize("seed,closed", [(1, True), (2, False), (3, True)])
def test_transplant_is_a_consistent_turning_sequence(seed, closed):
    p = _problem(60, seed, closed)
    ctx, a, b = _parents(p, seed)
    assert not np.array_equal(a.seq[1: a.m + 1], b.seq[1: b.m + 1])
    rng = np.random.default_rng(seed)
    for _ in range(10):
        L = int(rng.integers(2, a.m + 1))
        i0 = int(rng.integers(1, a.m - L + 2))
        i1 = i0 + L - 1
        P = np.empty_like(b.P)
        seq = np.empty_like(b.seq)
        m = xo.transplant(a.P, a.seq, a.m, b.P, b.seq, b.m, i0, i1, ctx.dk, ctx.cov, P, seq)
        child = seq[1: m + 1]
        # every disk at most once, valid ids, ends marked, start/end points are b's
        assert np.unique(child).size == m and child.min() >= 0 and child.max() < ctx.K
        assert seq[0] == -1 and seq[m + 1] == -1
        assert np.array_equal(P[0], b.P[0]) and np.array_equal(P[m + 1], b.P[b.m + 1])
        block = a.seq[i0: i1 + 1]
        # the block appears contiguous, forwards or reversed, with a's waypoints
        k = int(np.flatnonzero(child == block[0])[0])
        fwd = child[k: k + L]
        rev = child[k - L + 1: k + 1][::-1] if k - L + 1 >= 0 else None
        assert np.array_equal(fwd, block) or (rev is not None and np.array_equal(rev, block))
        for d, q in zip(block, a.P[i0: i1 + 1]):
            assert np.array_equal(P[1 + int(np.flatnonzero(child == d)[0])], q)
        # the rest is b's sequence in b's order, without the disks the block serves
        rest = child[~np.isin(child, block)]
        bseq = b.seq[1: b.m + 1]
        kept = bseq[np.isin(bseq, rest)]
        assert np.array_equal(kept, rest)
        removed = bseq[~np.isin(bseq, child)]
        if removed.size:
            d = _dist_to_path(a.P[i0: i1 + 1], ctx.ce[removed])
            assert np.all(d <= ctx.re[removed] * (1 + 1e-7))


@pytest.mark.parametrize("seed,closed", [(4, True), (5, False)])
def test_recombined_child_serves_every_disk(seed, closed):
    p = _problem(70, seed, closed)
    ctx, a, b = _parents(p, seed)
    for k in range(5):
        c = ils._State(ctx.K, ctx.K, ctx.start, ctx.end)
        c.copy_from(b)
        m, ok, L = xo.recombine(a.P, a.seq, a.m, c.route, c.m, ctx.dk, ctx.cov, ctx.prm,
                                100 + k, 0.1, 0.6, 0, True, False)
        assert ok
        assert np.unique(c.seq[1: m + 1]).size == m
        assert all(c.pos[c.seq[i]] == i for i in range(1, m + 1))
        assert np.count_nonzero(c.pos >= 0) == m
        path = c.P[: m + 2]
        served = _dist_to_path(path, p.centers) <= p.radii * (1 + 1e-7)
        assert served.all(), np.flatnonzero(~served)
        assert L == pytest.approx(float(np.hypot(*np.diff(path, axis=0).T).sum()), rel=1e-12)


def test_recombine_is_deterministic():
    p = _problem(50, 7)
    ctx, a, b = _parents(p, 7)
    out = []
    for _ in range(2):
        c = ils._State(ctx.K, ctx.K, ctx.start, ctx.end)
        c.copy_from(b)
        m, ok, L = xo.recombine(a.P, a.seq, a.m, c.route, c.m, ctx.dk, ctx.cov, ctx.prm, 42,
                                0.1, 0.5, 0, True, False)
        out.append((m, ok, L, c.P[: m + 2].copy()))
    assert out[0][:3] == out[1][:3]
    assert np.array_equal(out[0][3], out[1][3])


def test_search_with_crossover_same_seed_same_tour():
    p = _problem(60, 8)
    prm = SearchParams(xover_prob=0.5)
    r1 = search(p, MaxIterations(150), seed=3, params=prm)
    r2 = search(p, MaxIterations(150), seed=3, params=prm)
    assert r1.length == r2.length
    assert np.array_equal(r1.waypoints, r2.waypoints)
    path = np.vstack([p.start, r1.waypoints, p.end])
    assert np.all(_dist_to_path(path, p.centers) <= p.radii * (1 + 1e-9))


def test_tour_distance_counts_shared_edges():
    p = _problem(40, 11)
    ctx, a, b = _parents(p, 11)
    ea, eb = ils.tour_edges(a), ils.tour_edges(b)
    assert ea.size == a.m + 1 and ils.tour_distance(ea, ea) == 0.0
    # reversing the whole turning sequence keeps every (undirected) edge
    r = ils._State(ctx.K, ctx.K, ctx.start, ctx.end)
    r.copy_from(a)
    r.seq[1: r.m + 1] = a.seq[1: a.m + 1][::-1].copy()
    er = ils.tour_edges(r)
    assert ils.tour_distance(ea, er) == pytest.approx(2 / (a.m + 1))  # only the two ends differ
    # a 2-opt move of the middle changes exactly two edges
    t = ils._State(ctx.K, ctx.K, ctx.start, ctx.end)
    t.copy_from(a)
    i, j = 3, a.m - 3
    t.seq[i: j + 1] = a.seq[i: j + 1][::-1].copy()
    assert ils.tour_distance(ea, ils.tour_edges(t)) == pytest.approx(2 / (a.m + 1))
    d = ils.tour_distance(ea, eb)
    assert 0.0 < d <= 1.0 and d == pytest.approx(ils.tour_distance(eb, ea), abs=1 / a.m)


def test_search_with_diversity_same_seed_same_tour():
    p = _problem(60, 9)
    prm = SearchParams(xover_prob=0.5, xover_distance=True, diverse_min=0.5, diverse_every=5,
                       elite_restart=True, restart_after=30)
    r1 = search(p, MaxIterations(300), seed=4, params=prm)
    r2 = search(p, MaxIterations(300), seed=4, params=prm)
    assert r1.length == r2.length
    assert np.array_equal(r1.waypoints, r2.waypoints)
    path = np.vstack([p.start, r1.waypoints, p.end])
    assert np.all(_dist_to_path(path, p.centers) <= p.radii * (1 + 1e-9))
