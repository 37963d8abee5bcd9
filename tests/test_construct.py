"""The search's preprocessing (essential disks) against a brute-force oracle, and its orbiting
start orders."""

from __future__ import annotations

import numpy as np
import pytest

from dronemule.planning.core.problem import Problem
from dronemule.planning.core.stop import MaxIterations, MaxRuntime
from dronemule.planning.search import SearchParams, search
from dronemule.planning.search.construct import essential_disks, ring_order


def brute_essential(c: np.ndarray, r: np.ndarray, start, end) -> np.ndarray:
    """O(n^2) definition: drop disks holding start/end (with the 1e-9 r slack the search
    uses for the ends) and disks containing another disk (of identical ones keep the first)."""
    n = r.size
    keep = []
    for a in range(n):
        if any(np.hypot(*(np.asarray(p, float) - c[a])) <= r[a] for p in (start, end)):
            continue
        keep.append(a)
    out = []
    for a in keep:
        dom = False
        for b in keep:
            if b == a:
                continue
            d = float(np.hypot(*(c[b] - c[a])))
            if d + r[b] <= r[a] and not (d == 0.0 and r[b] == r[a] and b > a):
                dom = True
                break
        if not dom:
            out.append(a)
    return np.asarray(out, np.int64)


@pytest.mark.parametrize("seed", range(6))
def test_essential_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = 300
    c = rng.uniform(0, 100, (n, 2))
    r = rng.uniform(1, 12, n)
    # nested and identical disks, the cases the rule is about
    c[10:20] = c[0:10]
    r[10:20] = r[0:10]
    c[20:30] = c[30:40] + rng.uniform(-0.5, 0.5, (10, 2))
    r[20:30] = r[30:40] + 2.0
    start = end = np.array([-50.0, -50.0])
    got = essential_disks(c, r, start, end)
    want = brute_essential(c, r, start, end)
    assert np.array_equal(got, want)
    # every dropped disk contains some kept disk (so serving the kept ones serves it)
    dropped = np.setdiff1d(np.arange(n), got)
    for a in dropped:
        d = np.hypot(*(c[got] - c[a]).T)
        assert np.any(d + r[got] <= r[a])


@pytest.mark.parametrize("n,rings", [(1, 3), (2, 1), (7, 3), (100, 1), (101, 4), (300, 8)])
def test_ring_order_layers(n, rings):
    """A permutation in ``rings`` layers of equal size (within one), nested by distance from
    the bounding-box centre, each layer monotone in angle, the directions alternating."""
    rng = np.random.default_rng(n + rings)
    c = rng.uniform(-50, 50, (n, 2))
    o = ring_order(c, rings)
    assert sorted(o.tolist()) == list(range(n))
    if n < 2:
        return
    mid = (c.min(0) + c.max(0)) / 2
    d = np.hypot(*(c[o] - mid).T)
    a = np.arctan2(c[o, 1] - mid[1], c[o, 0] - mid[0])
    # the k-th layer: the disks of distance rank i with floor(i rings / n) = k
    sizes = np.bincount(np.arange(n) * rings // n, minlength=rings)
    assert sizes.max() - sizes.min() <= 1
    lo = 0
    prev_max = -np.inf
    for k, size in enumerate(sizes):
        seg = slice(lo, lo + size)
        lo += size
        if size == 0:
            continue
        assert d[seg].min() >= prev_max  # the layers nest
        prev_max = d[seg].max()
        step = np.diff(a[seg])
        assert np.all(step >= 0) if k % 2 == 0 else np.all(step <= 0)


def _band(rings: int = 6, inner: float = 50.0, step: float = 10.0, r: float = 9.3) -> Problem:
    """A lone square band of ``rings`` nested frames of disks around the depot (the bubbles
    family's kind): nested loops serve it, the centre tour's curve zig-zags across it."""
    pts = []
    for j in range(rings):
        h = inner + j * step
        k = int(round(2 * h / step))
        t = np.linspace(-h, h, k + 1)[:-1]
        pts += [np.stack([t, np.full_like(t, -h)], 1), np.stack([np.full_like(t, h), t], 1),
                np.stack([-t, np.full_like(t, h)], 1), np.stack([np.full_like(t, -h), -t], 1)]
    c = np.concatenate(pts)
    return Problem.from_points(c, np.full(c.shape[0], r), start=(0.0, 0.0))


def _reaches_all(p: Problem, waypoints: np.ndarray) -> bool:
    """Does the closed path come within range of every centre (numpy point-segment test)?"""
    path = np.vstack([p.start, np.asarray(waypoints, float).reshape(-1, 2), p.end])
    dmin = np.full(p.n, np.inf)
    for a, b in zip(path[:-1], path[1:]):
        ab = b - a
        l2 = float(ab @ ab)
        t = np.zeros(p.n) if l2 == 0 else np.clip(((p.centers - a) @ ab) / l2, 0, 1)
        dmin = np.minimum(dmin, np.hypot(*(p.centers - (a + t[:, None] * ab)).T))
    return bool(np.all(dmin <= p.radii * (1 + 1e-9)))


def test_orbiting_start_on_a_band():
    """On a band the orbiting starts lead to a shorter tour than the centre tour alone (same
    seed and iterations); both tours serve every disk."""
    p = _band()
    with_rings = search(p, MaxIterations(0), seed=0)
    without = search(p, MaxIterations(0), seed=0, params=SearchParams(ring_starts=0))
    for res in (with_rings, without):
        assert _reaches_all(p, res.waypoints)
    assert with_rings.length < 0.97 * without.length


def test_orbiting_starts_keep_the_shortest_and_fit_the_time_left():
    """The start becomes the shortest serving one (here an orbiting one, shorter than the
    centre tour); no orbiting start when the time left cannot hold one (a spent clock)."""
    from dronemule.planning.search.ils import _centre_tour, _Ctx, _ring_starts, _State

    p = _band(rings=4)
    prm = SearchParams()
    ctx = _Ctx(p, prm)
    s = _State(ctx.K, ctx.K, ctx.start, ctx.end)
    ctx.load_order(s, _centre_tour(ctx), 200)
    ctx.repair(s)
    ctx.initial_improve(s)
    centre = s.length()
    stop = MaxRuntime(1e-9)
    stop.start()
    assert _ring_starts(ctx, s, stop, prm, 8, spent=0.01) == 0
    assert s.length() == centre
    stop = MaxRuntime(100.0)
    stop.start()
    assert _ring_starts(ctx, s, stop, prm, 8, spent=1.0) == prm.ring_starts
    assert ctx.feasible(s) and s.length() < centre
    assert _reaches_all(p, s.P[1: s.m + 1])
