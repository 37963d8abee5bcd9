"""Sweep starts and window re-optimisation for dense instances (planning/search/sweep.py,
windows.py), checked with plain numpy geometry."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import dronemule.planning.search.ils as ils
from dronemule.planning.core.problem import Problem
from dronemule.planning.search import SearchParams, search
from dronemule.planning.search.sweep import (best_sweep, open_cycle, sweep_cycle, sweep_tour,
                                             turning_only)
from dronemule.planning.search.windows import window_search
from dronemule.planning.flight.solve import solve
from dronemule.planning.core.stop import MaxIterations, MaxRuntime


def _dense(n: int, seed: int) -> Problem:
    """n disks in [0, 100]^2, radii U(8, 16): the square is covered ~30 times over."""
    rng = np.random.RandomState(seed)
    c = rng.uniform(0, 100, (n, 2))
    r = rng.uniform(8, 16, n)
    return Problem.from_points(c, r, start=(50.0, 50.0))


def _dist_to_path(path: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance of each point c to the polyline (plain numpy)."""
    d = np.full(c.shape[0], np.inf)
    for a, b in zip(path[:-1], path[1:]):
        ab = b - a
        l2 = float(ab @ ab)
        t = np.zeros(c.shape[0]) if l2 == 0 else np.clip(((c - a) @ ab) / l2, 0, 1)
        d = np.minimum(d, np.hypot(*(c - (a + t[:, None] * ab)).T))
    return d


def _serves_all(path, c, r) -> bool:
    return bool(np.all(_dist_to_path(np.asarray(path, float), c) <= r * (1 + 1e-9)))


def _swept(p: Problem, prm: SearchParams):
    """The search context of p and its sweep start."""
    ctx = ils._Ctx(p, prm)
    s = ils._State(ctx.K, ctx.K, ctx.start, ctx.end)
    assert ils._sweep_start(ctx, s, MaxRuntime(60), prm)
    return ctx, s


@pytest.mark.parametrize("axis", [0, 1])
def test_sweep_cycle_is_a_permutation_in_strips(axis):
    rng = np.random.RandomState(axis)
    c = rng.uniform(0, 100, (500, 2))
    o = sweep_cycle(c, 10.0, axis)
    assert np.array_equal(np.sort(o), np.arange(500))
    # consecutive disks are close: no leg longer than a strip's length plus two widths
    legs = np.hypot(*np.diff(c[o], axis=0).T)
    assert legs.max() <= 100 + 20
    # the cycle closes near where it started (the return column ends at the first strip)
    assert np.hypot(*(c[o[-1]] - c[o[0]])) <= 30


def test_open_cycle_cuts_the_cheapest_edge():
    rng = np.random.RandomState(3)
    c = rng.uniform(0, 100, (60, 2))
    o = sweep_cycle(c, 15.0)
    s = e = np.array([50.0, 50.0])
    best = min(
        (np.hypot(*(s - c[np.roll(o, -(i + 1))][0])) + np.hypot(*(c[np.roll(o, -(i + 1))][-1] - e))
         + np.hypot(*np.diff(c[np.roll(o, -(i + 1))], axis=0).T).sum())
        for i in range(o.size))
    p = open_cycle(o, c, s, e)
    got = (np.hypot(*(s - c[p[0]])) + np.hypot(*(c[p[-1]] - e))
           + np.hypot(*np.diff(c[p], axis=0).T).sum())
    assert got == pytest.approx(best, rel=1e-12)


@pytest.mark.parametrize("seed", [0, 1])
def test_sweep_tour_serves_every_disk_and_drops_only_straight_points(seed):
    p = _dense(700, seed)
    t = sweep_tour(p.centers, p.radii, p.start, p.end, 25.0, seed % 2)
    path = np.vstack([p.start, t.points, p.end])
    assert _serves_all(path, p.centers, p.radii)
    assert t.length == pytest.approx(float(np.hypot(*np.diff(path, axis=0).T).sum()), rel=1e-12)
    keep = turning_only(p.start, t.points, p.end, 1e-9)
    short = np.vstack([p.start, t.points[keep], p.end])
    assert keep.size < t.points.shape[0]
    assert _serves_all(short, p.centers, p.radii)
    # the dropped points lie on the shortened path
    assert np.all(_dist_to_path(short, t.points) <= 1e-9 + 1e-12)


def test_best_sweep_is_the_shortest_it_tried(monkeypatch):
    import dronemule.planning.search.sweep as sw

    tried = []
    orig = sw.sweep_tour

    def spy(*a, **k):
        t = orig(*a, **k)
        tried.append(t.length)
        return t

    monkeypatch.setattr(sw, "sweep_tour", spy)
    p = _dense(500, 4)
    b = best_sweep(p.centers, p.radii, p.start, p.end, evals=4)
    assert len(tried) == 8  # 4 spacings in each orientation
    assert b.length == min(tried)
    path = np.vstack([p.start, b.points, p.end])
    assert _serves_all(path, p.centers, p.radii)


def _dense_params() -> SearchParams:
    """Sweep from 100 essential disks (so small instances take the dense path)."""
    return SearchParams(reduce_min_disks=100, window_iterations=10)


def test_dense_search_takes_the_sweep_and_stays_feasible(monkeypatch):
    calls = []
    orig = ils.best_sweep

    def spy(*a, **k):
        out = orig(*a, **k)
        calls.append(out.length)
        return out

    monkeypatch.setattr(ils, "best_sweep", spy)
    p = _dense(900, 5)
    r1 = search(p, MaxIterations(40), seed=3, params=_dense_params())
    assert calls, "the sweep start did not run"
    path = np.vstack([p.start, r1.waypoints, p.end])
    assert _serves_all(path, p.centers, p.radii)
    assert r1.length <= calls[0] + 1e-9 * calls[0]  # windows never lengthen the sweep
    r2 = search(p, MaxIterations(40), seed=3, params=_dense_params())
    assert np.array_equal(r1.waypoints, r2.waypoints)  # seed + iterations: same tour
    exact = solve(p, "exact")
    res = solve(p, "best", stop=MaxIterations(40), seed=3, params=_dense_params())
    assert res.length <= exact.length * (1 + 1e-12)
    assert _serves_all(np.asarray(res.path), p.centers, p.radii)


def test_window_search_shortens_a_sweep_and_keeps_it_feasible():
    p = _dense(900, 6)
    prm = _dense_params()
    ctx, s = _swept(p, prm)
    L0 = s.length()
    n = [0]

    def more():
        n[0] += 1
        return n[0] <= 30

    gained, windows = window_search(ctx, s, more, 0, prm, 20, 10)
    assert windows > 0
    assert s.length() == pytest.approx(L0 - gained, rel=1e-9)
    assert s.length() < L0
    path = s.P[: s.m + 2]
    assert _serves_all(path, ctx.ce, ctx.re)
    assert np.unique(s.seq[1: s.m + 1]).size == s.m


def test_long_tours_take_windows_and_stay_feasible_and_reproducible():
    # a sparse instance above window_above: windows instead of whole-tour iterations
    rng = np.random.RandomState(8)
    c = rng.uniform(0, 1000, (400, 2))
    r = rng.uniform(5, 25, 400)
    p = Problem.from_points(c, r, start=(0.0, 0.0))
    prm = SearchParams(window_above=100, window_iterations=10)
    r1 = search(p, MaxIterations(60), seed=1, params=prm)
    assert _serves_all(np.vstack([p.start, r1.waypoints, p.end]), c, r)
    r2 = search(p, MaxIterations(60), seed=1, params=prm)
    assert np.array_equal(r1.waypoints, r2.waypoints)
    exact = solve(p, "exact")
    res = solve(p, "best", stop=MaxIterations(60), seed=1, params=prm)
    assert res.length <= exact.length * (1 + 1e-12)
    assert _serves_all(np.asarray(res.path), c, r)


def test_ctrl_c_in_the_windows_keeps_the_best_tour(monkeypatch):
    orig = ils.window_search

    def interrupted(ctx, s, more, *a, **k):
        n = [0]

        def more2():
            n[0] += 1
            if n[0] > 5:
                raise KeyboardInterrupt
            return more()

        return orig(ctx, s, more2, *a, **k)

    monkeypatch.setattr(ils, "window_search", interrupted)
    p = _dense(900, 7)
    res = search(p, MaxIterations(200), seed=0, params=_dense_params())
    assert res.interrupted
    assert _serves_all(np.vstack([p.start, res.waypoints, p.end]), p.centers, p.radii)


def test_dense_open_path_from_corner_to_corner():
    rng = np.random.RandomState(9)
    c = rng.uniform(0, 100, (800, 2))
    r = rng.uniform(8, 16, 800)
    p = Problem.from_points(c, r, start=(-20.0, -20.0), end=(130.0, 120.0))
    res = solve(p, "best", stop=MaxIterations(30), seed=0, params=_dense_params())
    path = np.asarray(res.path)
    assert path[0].tolist() == [-20.0, -20.0] and path[-1].tolist() == [130.0, 120.0]
    assert _serves_all(path, c, r)
    assert res.length <= solve(p, "exact").length * (1 + 1e-12)


def test_two_window_workers_give_the_tour_of_one(monkeypatch):
    """The second window of each pair is searched in a forked process: the same tour as in
    this process alone (seeds and schedule do not depend on who solves), every disk served."""
    from dronemule.planning.search import windows

    rng = np.random.RandomState(11)
    c = rng.uniform(0, 2000, (900, 2))
    r = rng.uniform(5, 25, 900)
    p = Problem.from_points(c, r, start=(0.0, 0.0))
    forked = []
    orig = windows._ForkedSolver.solve_pair

    def spy(self, first, second):
        forked.append(self.worker.proc.pid)
        return orig(self, first, second)

    monkeypatch.setattr(windows._ForkedSolver, "solve_pair", spy)
    monkeypatch.setattr(windows, "fork_allowed", lambda: True)  # (threads other tests left)
    runs = [search(p, MaxIterations(120), seed=2,
                   params=SearchParams(window_above=100, window_width=20, window_iterations=8,
                                       workers=w)) for w in (1, 2)]
    assert forked, "no window pair went to the worker"
    assert np.array_equal(runs[0].waypoints, runs[1].waypoints)
    assert runs[0].length == runs[1].length
    assert _serves_all(np.vstack([p.start, runs[1].waypoints, p.end]), c, r)


def test_a_dead_window_worker_leaves_the_windows_to_this_process(monkeypatch):
    from dronemule.planning.search import windows

    monkeypatch.setattr(windows, "fork_allowed", lambda: True)

    rng = np.random.RandomState(12)
    c = rng.uniform(0, 2000, (700, 2))
    r = rng.uniform(5, 25, 700)
    p = Problem.from_points(c, r, start=(0.0, 0.0))
    prm = SearchParams(window_above=100, window_width=20, window_iterations=8)
    ctx = ils._Ctx(p, prm)
    s = ils._State(ctx.K, ctx.K, ctx.start, ctx.end)
    ctx.load_order(s, ils._centre_tour(ctx), 40)
    ctx.repair(s)
    L0 = s.length()
    solver = windows.window_solver(8, dataclasses.replace(prm, window_above=2**62), 2)
    assert isinstance(solver, windows._ForkedSolver)
    solver.worker.proc.kill()
    solver.worker.proc.join()
    n = [0]

    def more():
        n[0] += 1
        return n[0] <= 60

    try:
        gained, count = windows.window_pass(ctx, s, lambda: not more(), solver, 20)
    finally:
        solver.close()
    assert count > 0 and gained > 0 and not solver.alive
    assert s.length() == pytest.approx(L0 - gained, rel=1e-9)
    assert _serves_all(s.P[: s.m + 2], ctx.ce, ctx.re)


def test_no_fork_while_another_thread_runs():
    import threading

    from dronemule.planning.search import windows

    ev = threading.Event()
    t = threading.Thread(target=ev.wait, daemon=True)
    t.start()
    try:
        assert not windows.fork_allowed()
        solver = windows.window_solver(5, SearchParams(), 2)
        assert type(solver) is windows._LocalSolver
    finally:
        ev.set()
        t.join()


def test_window_search_takes_up_the_other_kinds_of_pass_before_it_stops(monkeypatch):
    """A pass that gains nothing hands over to the next kind (from the stretch, from the
    window's own centre tour, both 1.5 widths wide); a kind that gained resets the count, and
    the search stops once every kind in a row has gained nothing."""
    gains = iter([5.0, 0.0,            # kind 0 gains, then a fruitless pass: kind 1
                  0.0, 0.0,            # kind 1 nothing: kind 2
                  2.0, 1.0, 0.0,       # kind 2 gains: the count starts again
                  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    seen = []

    def fake_pass(ctx, s, out_of_time, solver, width, offset, first_seed, warm, *rest):
        seen.append((width, warm, offset))
        return next(gains), 1

    from dronemule.planning.search import windows

    monkeypatch.setattr(windows, "window_pass", fake_pass)
    p = _dense(200, 1)
    prm = dataclasses.replace(_dense_params(), workers=1).for_window()
    ctx, s = _swept(p, prm)
    total, count = window_search(ctx, s, lambda: True, 0, prm, 20, 5)
    assert total == 8.0 and count == len(seen)
    kinds = [(w, warm) for w, warm, _ in seen]
    assert kinds == [(20, True)] * 2 + [(20, False)] * 2 + [(30, True)] * 3 + \
        [(30, False)] * 2 + [(20, True)] * 2 + [(20, False)] * 2 + [(30, True)] * 2
    assert [o for _, _, o in seen[:4]] == [0, 10, 0, 10]   # offsets alternate within a kind
    assert windows.pass_kinds(20, False) == [(20, False), (30, False)]


def test_stamps_say_which_stretches_changed_since_a_kind_searched_them():
    """A stretch is dirty for a kind until that kind searched it; a splice that gains makes
    the stretches holding its disks dirty for the other kinds, not for the one that made it;
    one disk moved makes a stretch that holds it dirty again."""
    from dronemule.planning.search.windows import _Stamps, _Window

    p = _dense(200, 1)
    prm = _dense_params()
    ctx, s = _swept(p, prm)
    assert s.m >= 30
    st = _Stamps(ctx.K, 2)
    assert st.dirty(s, 0, 10, 0) and st.dirty(s, 0, 10, 1)
    st.searched(s, _Window(0, 10, np.zeros(0, np.int64), 0.0), 0, 0, False)
    assert not st.dirty(s, 0, 10, 0) and not st.dirty(s, 2, 8, 0)
    assert st.dirty(s, 0, 10, 1) and st.dirty(s, 5, 15, 0)   # (P[11..15] never searched)
    st.searched(s, _Window(10, 20, np.zeros(0, np.int64), 0.0), 1, 0, True)
    assert not st.dirty(s, 10, 20, 1)
    assert st.dirty(s, 0, 10, 0)       # P[10]'s disk moved after kind 0 searched it
    assert st.dirty(s, 10, 20, 0)


def test_a_skipping_pass_searches_only_the_changed_stretches():
    """After a pass in which no window gained, a skipping pass of the same kind solves no
    window, one without skipping solves them all again, and a skipping pass of another kind
    as many as the first; the tour stays as it was."""
    from dronemule.planning.search import windows

    p = _dense(400, 2)
    prm = _dense_params()
    ctx, s = _swept(p, prm)
    L0 = s.length()

    class Keep(windows._LocalSolver):
        """Every window's answer is its own stretch (no gain)."""

        def __init__(self):
            super().__init__(0, prm)
            self.calls = 0

        def solve(self, w):
            self.calls += 1
            return s.P[w.a + 1: w.b].copy(), w.start

    st = windows._Stamps(ctx.K, 2)
    keep = Keep()
    g, n = windows.window_pass(ctx, s, lambda: False, keep, 20, 0, 0, True, st, 0, True)
    assert g == 0.0 and n == keep.calls > 5
    g, n2 = windows.window_pass(ctx, s, lambda: False, keep, 20, 0, 0, True, st, 0, True)
    assert n2 == 0
    g, n3 = windows.window_pass(ctx, s, lambda: False, keep, 20, 0, 0, True, st, 0, False)
    assert n3 >= n    # (a skipping pass passes over the windows its own ones searched)
    g, n4 = windows.window_pass(ctx, s, lambda: False, keep, 20, 0, 0, True, st, 1, True)
    assert n4 == n
    assert s.length() == L0
    assert _serves_all(s.P[: s.m + 2], ctx.ce, ctx.re)


def test_window_search_takes_the_changed_stretches_first(monkeypatch):
    """With ``dirty_first``: passes over the changed stretches of the warm kinds, each untried
    kind once, then the one of the larger last gain per window; once neither gains, a
    whole pass of the next kind and offset in turn, the changed stretches again after it
    gained; the end after two whole passes of every kind in a row gained nothing."""
    gains = iter([5.0, 3.0, 1.0, 0.0, 0.0,   # skipping: narrow, wide, narrow, wide, narrow
                  2.0,                       # whole: narrow, offset 0, gains
                  0.0, 0.0,                  # skipping again: nothing
                  ] + [0.0] * 20)            # whole passes of every kind: nothing
    seen = []

    def fake_pass(ctx, s, out_of_time, solver, width, offset, first_seed, warm, stamps=None,
                  kind=0, skip=False):
        seen.append((width, warm, skip, offset))
        return next(gains), 1

    from dronemule.planning.search import windows

    monkeypatch.setattr(windows, "window_pass", fake_pass)
    p = _dense(200, 1)
    prm = dataclasses.replace(_dense_params(), workers=1).for_window()
    ctx, s = _swept(p, prm)
    total, count = window_search(ctx, s, lambda: True, 0, prm, 20, 5, dirty_first=True)
    assert total == 11.0 and count == len(seen) == 16
    N, W = (20, True), (30, True)
    assert [(w, warm, skip) for w, warm, skip, _ in seen] == [
        (*N, True), (*W, True), (*N, True), (*W, True), (*N, True),
        (*N, False), (*N, True), (*W, True),
        (*N, False), (20, False, False), (20, False, False), (*W, False), (*W, False),
        (30, False, False), (30, False, False), (*N, False)]
    assert [o for *_, o in seen[:5]] == [0, 0, 10, 15, 0]   # each kind's own alternation
    assert [o for *_, o in seen[8:12]] == [10, 0, 10, 0]    # whole passes: offset in turn
