"""Tests of the route search (``best`` planner): feasibility, lengths, determinism, edge cases."""

from __future__ import annotations

import numpy as np
import pytest

from dronemule.planning.core.problem import Problem
from dronemule.planning.search import SearchParams, SearchResult, search
from dronemule.planning.core.stop import MaxIterations, MaxRuntime


def _seg_dist(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distances of the points c (N, 2) to the segment ab (plain numpy, independent of the package)."""
    ab = b - a
    l2 = float(ab @ ab)
    if l2 == 0.0:
        return np.hypot(*(c - a).T)
    t = np.clip(((c - a) @ ab) / l2, 0.0, 1.0)
    q = a + t[:, None] * ab
    return np.hypot(*(c - q).T)


def _check(problem: Problem, res: SearchResult) -> None:
    """Independent feasibility and length check."""
    assert isinstance(res, SearchResult)
    w = np.asarray(res.waypoints, float).reshape(-1, 2)
    assert len(res.order) == w.shape[0]
    path = np.vstack([problem.start, w, problem.end])
    if problem.n:
        dmin = np.full(problem.n, np.inf)
        for j in range(path.shape[0] - 1):
            dmin = np.minimum(dmin, _seg_dist(path[j], path[j + 1], problem.centers))
        r = problem.radii
        bad = np.flatnonzero(dmin > r * (1 + 1e-9))
        assert bad.size == 0, f"disks missed: {bad[:10]} by {(dmin - r)[bad[:10]]}"
        # each waypoint lies in the disk it is attributed to
        o = np.asarray(res.order, int)
        if o.size:
            dw = np.hypot(*(w - problem.centers[o]).T)
            assert np.all(dw <= r[o] * (1 + 1e-9))
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    assert res.length == pytest.approx(length, rel=1e-12, abs=1e-12)
    assert res.seconds >= 0 and res.iterations >= 0
    assert res.history and all(len(h) == 2 for h in res.history)


def _random_problem(n: int, seed: int, closed: bool = True, rmin=0.5, rmax=3.0, box=30.0):
    rng = np.random.default_rng(seed)
    c = rng.uniform(0, box, (n, 2))
    r = rng.uniform(rmin, rmax, n)
    if closed:
        return Problem.from_points(c, r, start=(box / 2, box / 2))
    return Problem.from_points(c, r, start=(0.0, 0.0), end=(box, box * 0.3), closed=False)


@pytest.mark.parametrize("seed,closed", [(1, True), (2, False), (3, True), (4, False)])
def test_random_feasible_and_length(seed, closed):
    p = _random_problem(25 + 5 * seed, seed, closed=closed)
    res = search(p, MaxIterations(40), seed=seed)
    _check(p, res)
    # a real improvement over flying to every centre in input order
    naive = np.vstack([p.start, p.centers, p.end])
    assert res.length < np.hypot(*np.diff(naive, axis=0).T).sum()


def test_determinism():
    p = _random_problem(30, 7)
    a = search(p, MaxIterations(60), seed=5)
    b = search(p, MaxIterations(60), seed=5)
    assert a.length == b.length
    assert np.array_equal(a.order, b.order)
    assert np.array_equal(a.waypoints, b.waypoints)
    assert a.iterations == b.iterations == 60


def _exact_points_length(p: Problem, order) -> float:
    cp = pytest.importorskip("cvxpy")
    o = np.asarray(order, int)
    u = cp.Variable((o.size, 2))
    pts = [p.start] + [u[i] for i in range(o.size)] + [p.end]
    obj = sum(cp.norm(pts[i + 1] - pts[i]) for i in range(len(pts) - 1))
    cons = [cp.norm(u[i] - p.centers[o[i]]) <= p.radii[o[i]] for i in range(o.size)]
    prob = cp.Problem(cp.Minimize(obj), cons)
    prob.solve(solver=cp.CLARABEL)
    return float(prob.value)


@pytest.mark.parametrize("closed", [True, False])
def test_never_longer_than_initial_order(closed):
    p = _random_problem(20, 11, closed=closed)
    order = np.arange(p.n)  # deliberately poor: input order
    exact = _exact_points_length(p, order)
    res = search(p, MaxIterations(0), seed=0, initial_order=order)
    _check(p, res)
    assert res.length <= exact * (1 + 1e-7)
    # a good order (nearest neighbour from the start): the search must not lose it either
    left = list(range(p.n))
    nn, cur = [], p.start
    while left:
        k = min(left, key=lambda i: np.hypot(*(p.centers[i] - cur)))
        nn.append(k)
        left.remove(k)
        cur = p.centers[k]
    exact = _exact_points_length(p, nn)
    res = search(p, MaxIterations(20), seed=1, initial_order=nn)
    _check(p, res)
    assert res.length <= exact * (1 + 1e-7)


def test_start_end_inside_disks_and_zero_radii():
    rng = np.random.default_rng(3)
    c = rng.uniform(0, 20, (20, 2))
    r = rng.uniform(0.5, 2.0, 20)
    r[:5] = 0.0  # fly over these sensors
    c[5] = (1.0, 1.0)
    r[5] = 3.0   # contains the start
    c[6] = (19.0, 18.0)
    r[6] = 2.5   # contains the end
    p = Problem.from_points(c, r, start=(0.5, 0.5), end=(19.5, 19.0), closed=False)
    res = search(p, MaxIterations(30), seed=0)
    _check(p, res)
    w = np.asarray(res.waypoints)
    for k in range(5):
        assert np.min(_seg_dist_path(p, w, c[k])) <= 1e-9


def _seg_dist_path(p, w, c):
    path = np.vstack([p.start, w, p.end])
    return [float(_seg_dist(path[j], path[j + 1], c[None])[0]) for j in range(len(path) - 1)]


def test_identical_sensors_and_nested_disks():
    c = np.array([[5.0, 5.0]] * 4 + [[10.0, 0.0]] * 3 + [[0.0, 10.0], [0.2, 10.1]])
    r = np.array([1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 3.0, 0.5])
    p = Problem.from_points(c, r, start=(0.0, 0.0))
    res = search(p, MaxIterations(20), seed=0)
    _check(p, res)


def test_heavy_overlap_nearly_straight():
    # all disks contain the point (5, 0.5); start and end on the x-axis: the straight line
    # through y = 0.5 is not needed, the path only has to touch the common region
    rng = np.random.default_rng(0)
    n = 40
    ang = rng.uniform(0, 2 * np.pi, n)
    rad = rng.uniform(1.0, 3.0, n)
    common = np.array([5.0, 2.0])
    c = common + (rad * rng.uniform(0.3, 0.95, n))[:, None] * np.c_[np.cos(ang), np.sin(ang)]
    p = Problem.from_points(c, rad, start=(0.0, 0.0), end=(10.0, 0.0), closed=False)
    res = search(p, MaxIterations(30), seed=0)
    _check(p, res)
    # going through the common point costs at most this
    via = np.hypot(*common) + np.hypot(*(np.array([10.0, 0.0]) - common))
    assert res.length <= via + 1e-9


@pytest.mark.parametrize("n", [1, 2])
def test_tiny(n):
    c = np.array([[3.0, 4.0], [6.0, -1.0]])[:n]
    p = Problem.from_points(c, [1.0] * n, start=(0.0, 0.0))
    res = search(p, MaxIterations(10), seed=0)
    _check(p, res)
    if n == 1:
        # exact: out to the disk and back
        assert res.length == pytest.approx(2 * (5.0 - 1.0), rel=1e-9)
    q = Problem.from_points(c, [1.0] * n, start=(0.0, 0.0), end=(8.0, 0.0), closed=False)
    _check(q, search(q, MaxIterations(10), seed=0))


def test_no_sensors_and_all_served_at_start():
    p = Problem.from_points(np.zeros((0, 2)), [], start=(0.0, 0.0), end=(3.0, 4.0), closed=False)
    res = search(p, MaxIterations(5))
    _check(p, res)
    assert res.length == pytest.approx(5.0)
    q = Problem.from_points([[0.5, 0.0], [0.0, 0.5]], [1.0, 1.0], start=(0.0, 0.0))
    res = search(q, MaxIterations(5))
    _check(q, res)
    assert res.length == 0.0


def test_time_limit_and_progress():
    p = _random_problem(40, 21)
    prm = SearchParams(neighbours=8)
    search(p, MaxIterations(1), seed=0, params=prm)  # kernels compiled before the clock runs
    calls = []
    res = search(p, MaxRuntime(3.0), seed=0, progress=lambda t, L, i: calls.append((t, L, i)),
                 params=prm)
    _check(p, res)
    assert all(b[1] <= a[1] * (1 + 1e-9) for a, b in zip(res.history, res.history[1:]))
    # progress comes about once a second while the search runs
    assert calls, "no progress reported"
    t, L, it = (np.array(v) for v in zip(*calls))
    assert t[0] > 0 and np.all(np.diff(t) > 0)
    assert np.all(np.diff(it) > 0)          # iterations go on between two reports
    assert np.all(np.diff(L) <= 0)          # the best length never grows
    assert L[-1] <= L[0]
    incumbents = {h[1] for h in res.history}
    assert all(x in incumbents for x in L)  # it reports the search's own incumbents
    assert res.length <= L[-1] * (1 + 1e-9) and res.iterations >= it[-1]


@pytest.mark.parametrize("n,seed", [(40, 1), (60, 2), (80, 3)])
def test_search_itself_beats_exact(n, seed):
    """The search's own result (called directly: ``solve`` would fall back to ``exact``) is
    shorter than ``exact`` (OR-Tools order through every centre, exact points) where disks
    overlap heavily, so that a path through fewer turning points wins."""
    from dronemule.planning.flight.solve import solve

    p = _random_problem(n, seed, closed=seed % 2 == 1, rmin=1.5, rmax=4.0)
    exact = solve(p, "exact")
    res = search(p, MaxIterations(300), seed=0)
    _check(p, res)
    assert res.length < exact.length


def test_keyboard_interrupt_returns_best():
    p = _random_problem(30, 5)

    class Interrupt:
        def __init__(self):
            self.k = 0

        def start(self):
            pass

        def remaining(self):
            return float("inf")

        def __call__(self, best):
            self.k += 1
            if self.k > 5:
                raise KeyboardInterrupt
            return False

    res = search(p, Interrupt(), seed=0)
    assert res.interrupted
    _check(p, res)


def _twin_problem(n: int = 150, seed: int = 4) -> Problem:
    rng = np.random.RandomState(seed)
    return Problem.from_points(rng.uniform(0, 1000, (n, 2)), rng.uniform(10, 60, n),
                               start=(0.0, 0.0), closed=True)


def test_a_time_limit_forks_a_twin_pool_and_keeps_a_serving_tour(monkeypatch):
    from dronemule.planning.search import ils

    forked, adopted = [], []
    orig_init, orig_adopt = ils._Twin.__init__, ils._adopt

    def init(self, target):
        forked.append(1)
        orig_init(self, target)

    def adopt(ctx, best, got):
        adopted.append(got[3])  # the twin's iterations: it ran and answered
        return orig_adopt(ctx, best, got)

    monkeypatch.setattr(ils._Twin, "__init__", init)
    monkeypatch.setattr(ils, "_adopt", adopt)
    monkeypatch.setattr(ils, "fork_allowed", lambda: True)  # (threads other tests left)
    monkeypatch.setattr(ils, "TWIN_MIN_SECONDS", 0.5)      # (short budgets for the test)
    p = _twin_problem()
    res = search(p, MaxRuntime(1.5), seed=0)
    assert forked == [1] and adopted and adopted[0] > 0
    _check(p, res)
    # an iteration budget is one stream: no twin, the same tour every run
    forked.clear()
    r1 = search(p, MaxIterations(150), seed=0)
    r2 = search(p, MaxIterations(150), seed=0)
    assert not forked and np.array_equal(r1.waypoints, r2.waypoints)
    # one worker, too few disks or too little time: no twin under a time limit either
    search(p, MaxRuntime(1.2), seed=0, params=SearchParams(workers=1))
    search(_twin_problem(40, 2), MaxRuntime(1.2), seed=0)
    search(p, MaxRuntime(0.4), seed=0)
    assert not forked


def test_the_twins_tour_is_adopted_only_when_shorter_and_serving():
    from dronemule.planning.search import ils

    p = _twin_problem(80, 5)
    ctx = ils._Ctx(p, SearchParams())
    best = ils._State(ctx.K, ctx.K, ctx.start, ctx.end)
    ctx.load_order(best, ils._centre_tour(ctx), 40)
    ctx.repair(best)
    good = search(p, MaxIterations(300), seed=1)
    t = ils._State(ctx.K, ctx.K, ctx.start, ctx.end)
    inv = {int(e): k for k, e in enumerate(ctx.E)}
    seq = np.array([inv[int(o)] for o in good.order if int(o) in inv], np.int64)
    ctx.load_order(t, seq, 200)
    ctx.repair(t)
    assert t.length() < best.length() and ctx.feasible(t)
    m = t.m
    got = (t.P[: m + 2].copy(), t.seq[: m + 2].copy(), m, 10)
    worse = best.length()
    # a tour that misses disks (its middle dropped) is refused, a repeated disk too
    cut = (np.vstack([t.P[:1], t.P[m + 1: m + 2]]), np.array([-1, -1]), 0, 1)
    assert ils._adopt(ctx, best, cut) == pytest.approx(worse)
    dup = got[1].copy()
    dup[2] = dup[1]
    assert ils._adopt(ctx, best, (got[0], dup, m, 1)) == pytest.approx(worse)
    assert ils._adopt(ctx, best, got) == pytest.approx(t.length())
    assert ctx.feasible(best) and best.m == m


def test_ctrl_c_with_a_twin_keeps_the_best_and_ends_the_twin(monkeypatch):
    import multiprocessing

    from dronemule.planning.search import ils

    forked = []
    orig_init = ils._Twin.__init__

    def init(self, target):
        forked.append(1)
        orig_init(self, target)

    monkeypatch.setattr(ils._Twin, "__init__", init)
    monkeypatch.setattr(ils, "fork_allowed", lambda: True)
    p = _twin_problem(200, 6)
    calls = []

    def progress(t, length, it):
        calls.append(it)
        if len(calls) >= 2:
            raise KeyboardInterrupt

    res = search(p, MaxRuntime(30), seed=0, progress=progress)
    assert forked and res.interrupted and res.seconds < 20
    _check(p, res)
    assert not [c for c in multiprocessing.active_children() if c.is_alive()]


def test_a_twin_whose_parent_is_killed_stops(tmp_path):
    """SIGKILL of the searching process (a killed web job): its twin notices and ends within
    a second or two, not at the 60 s deadline."""
    import os
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "parent.py"
    script.write_text(
        "import sys, numpy as np\n"
        "from dronemule.planning.core.problem import Problem\n"
        "from dronemule.planning.core.stop import MaxRuntime\n"
        "from dronemule.planning.search import ils, search\n"
        "orig = ils._Twin.__init__\n"
        "def init(self, target):\n"
        "    orig(self, target)\n"
        "    print('twin', self.proc.pid, flush=True)\n"
        "ils._Twin.__init__ = init\n"
        "rng = np.random.RandomState(4)\n"
        "p = Problem.from_points(rng.uniform(0, 1000, (150, 2)), rng.uniform(10, 60, 150),\n"
        "                        start=(0.0, 0.0), closed=True)\n"
        "search(p, MaxRuntime(60), seed=0)\n")
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("twin"), line
        twin = int(line.split()[1])
        os.kill(twin, 0)  # it runs
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        deadline = time.monotonic() + 15
        gone = False
        while time.monotonic() < deadline and not gone:
            try:
                os.kill(twin, 0)
                with open(f"/proc/{twin}/stat") as f:
                    gone = f.read().split()[2] == "Z"  # (a zombie until init reaps it)
            except (ProcessLookupError, FileNotFoundError):
                gone = True
            time.sleep(0.1)
        assert gone, "the orphaned twin kept running"
    finally:
        if proc.poll() is None:
            proc.kill()


def test_warm_start_begins_from_the_callers_order():
    """With ``warm_start`` the caller's order is the start (a window's own stretch): with no
    iterations the tour is that order's, improved, never longer; the centre tour is not."""
    p = _random_problem(160, 11, closed=False, box=60.0)
    good = search(p, MaxIterations(400), seed=1)
    _check(p, good)
    warm = search(p, MaxIterations(0), seed=0, initial_order=good.order,
                  params=SearchParams(warm_start=True))
    _check(p, warm)
    cold = search(p, MaxIterations(0), seed=0)
    _check(p, cold)
    assert warm.length <= good.length * (1 + 1e-9)
    assert cold.length > good.length * (1 + 1e-3)  # so the warm start made the difference


def test_window_search_starts_from_its_stretch():
    """A window's start order is its stretch's own disks, in the stretch's order."""
    from dronemule.planning.search import ils, windows

    p = _random_problem(700, 3, closed=False, box=120.0)
    prm = SearchParams()
    ctx = ils._Ctx(p, prm)
    s = ils._State(ctx.K, ctx.K, ctx.start, ctx.end)
    ctx.start_from(s, ils._centre_tour(ctx), 2)
    marks = windows._Marks(ctx.K)
    seen = 0
    for a in range(0, s.m - 40, 17):
        w = windows._prepare(ctx, s, a, 40, marks)
        if w is None or w.sub is None:
            continue
        stretch = [int(d) for d in s.seq[a + 1: w.b] if d in set(w.own.tolist())]
        assert w.start is not None and w.own[w.start].tolist() == stretch
        seen += len(stretch)
    assert seen > 0
