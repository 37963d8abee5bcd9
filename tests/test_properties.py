"""Property-based tests of the planners over random deployments, awkward ones included.

Every plan is checked with tests/checks.py (shapely, independent of dronemule's geometry):
the path starts and ends where it must, reaches every sensor, its reported length is the
recomputed one, ``exact`` is never longer than ``paper`` on the same order, ``best`` never
longer than ``exact``, and the same seed (with an iteration budget, never a wall clock)
gives the same plan.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from checks import polyline_length, reaches_all
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dronemule.planning.flight.ordering import path_length_of_order, tsp_order
from dronemule.planning.core.problem import Problem
from dronemule.planning.flight.solve import solve
from dronemule.planning.core.stop import MaxIterations

KINDS = ("uniform", "overlap", "one_point", "identical", "collinear", "ends_inside",
         "range0", "tiny", "huge", "mixed")

#: DRONEMULE_PROP_SCALE=10 multiplies the example counts (a longer bug hunt, not for CI)
SCALE = float(os.environ.get("DRONEMULE_PROP_SCALE", "1"))
DERANDOMIZE = SCALE == 1
SETTINGS = dict(deadline=None, derandomize=DERANDOMIZE, print_blob=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def make_problem(kind: str, n: int, seed: int, closed: bool, altitude_frac: float) -> Problem:
    """A deployment of ``kind`` with ``n`` sensors (metres), deterministic in ``seed``."""
    rng = np.random.default_rng(seed)
    side = 1000.0
    start = rng.uniform(-100, side + 100, 2)
    end = rng.uniform(-100, side + 100, 2)
    if kind == "uniform":
        c = rng.uniform(0, side, (n, 2))
        r = rng.uniform(10, 200, n)
    elif kind == "overlap":  # everything piled in a small box, regions much larger
        c = rng.uniform(400, 460, (n, 2))
        r = rng.uniform(40, 300, n)
    elif kind == "one_point":  # every region's boundary passes through one point
        p = rng.uniform(200, 800, 2)
        th = rng.uniform(0, 2 * np.pi, n)
        r = rng.uniform(20, 300, n)
        c = p + r[:, None] * np.column_stack([np.cos(th), np.sin(th)])
    elif kind == "identical":
        c = np.repeat(rng.uniform(0, side, (1, 2)), n, axis=0)
        r = np.full(n, float(rng.uniform(0, 150)))
    elif kind == "collinear":
        t = rng.uniform(0, side, n)
        ang = float(rng.choice([0.0, np.pi / 2, rng.uniform(0, np.pi)]))
        c = np.column_stack([t * np.cos(ang), t * np.sin(ang)]) + 3.0
        r = rng.choice([0.0, 25.0, float(rng.uniform(1, 400))], n)
    elif kind == "ends_inside":
        c = rng.uniform(0, side, (n, 2))
        r = rng.uniform(50, 250, n)
        start = c[0] + rng.uniform(-0.5, 0.5, 2) * r[0]
        end = c[-1] + rng.uniform(-0.5, 0.5, 2) * r[-1]
    elif kind == "range0":
        c = rng.uniform(0, side, (n, 2))
        r = np.zeros(n)
    elif kind == "tiny":
        c = rng.uniform(0, side, (n, 2))
        r = rng.uniform(0, 1e-6, n)
    elif kind == "huge":
        c = rng.uniform(0, side, (n, 2))
        r = rng.uniform(1e5, 1e7, n)
    else:  # mixed: a bit of everything, duplicates included
        c = rng.uniform(0, side, (n, 2))
        if n > 1:
            c[rng.integers(0, n)] = c[0]
        r = rng.choice([0.0, 1e-3, 30.0, 120.0, 600.0], n)
    h = float(altitude_frac * r.min()) if n else 0.0
    return Problem.from_points(c, r, start, None if closed else end, closed=closed,
                               altitude=h)


deployments = st.builds(
    make_problem,
    kind=st.sampled_from(KINDS),
    n=st.integers(1, 12),
    seed=st.integers(0, 2**31 - 1),
    closed=st.booleans(),
    altitude_frac=st.sampled_from([0.0, 0.0, 0.5, 1.0]),
)


def check_plan(res) -> None:
    pr = res.problem
    p = np.asarray(res.path)
    assert np.array_equal(p[0], pr.start) and np.array_equal(p[-1], pr.end)
    assert np.all(np.isfinite(p))
    ok = reaches_all(p, pr.centers, pr.radii)
    assert ok.all(), f"{res.method} misses sensors {np.flatnonzero(~ok).tolist()}"
    assert res.feasible
    assert res.length == pytest.approx(polyline_length(p), rel=1e-12, abs=1e-9)
    # the reported service points lie on the path, within range of their sensors
    d = np.linalg.norm(res.served_at - pr.centers, axis=1)
    assert np.all(d <= pr.radii + 1e-7 * np.maximum(1.0, pr.radii))


@settings(max_examples=int(70 * SCALE), **SETTINGS)
@given(pr=deployments, seed=st.integers(0, 3))
def test_every_method_reaches_all_and_is_ordered(pr, seed):
    paper = solve(pr, "paper", candidates=8)
    exact = solve(pr, "exact")
    for res in (paper, exact):
        check_plan(res)
    assert np.array_equal(paper.order, exact.order)
    assert exact.length <= paper.length * (1 + 1e-9) + 1e-9
    best = solve(pr, "best", seed=seed, stop=MaxIterations(30))
    check_plan(best)
    assert best.length <= exact.length * (1 + 1e-12) + 1e-12
    # every sensor is in the order exactly once, unless it is collected at the start/end
    assert len(set(exact.order.tolist())) == len(exact.order)


@settings(max_examples=int(25 * SCALE), **SETTINGS)
@given(pr=deployments, seed=st.integers(0, 1000))
def test_same_seed_same_plan(pr, seed):
    for m in ("paper", "exact"):
        assert np.array_equal(solve(pr, m).path, solve(pr, m).path)
    a = solve(pr, "best", seed=seed, stop=MaxIterations(25))
    b = solve(pr, "best", seed=seed, stop=MaxIterations(25))
    assert np.array_equal(a.path, b.path)
    assert np.array_equal(a.order, b.order)


@settings(max_examples=int(40 * SCALE), **SETTINGS)
@given(n=st.integers(2, 60), seed=st.integers(0, 2**31 - 1), closed=st.booleans(),
       dup=st.booleans())
def test_large_n_tsp_backend_is_a_permutation(n, seed, closed, dup):
    """The scalable TSP backend returns a deterministic permutation, also with duplicate
    points, and stays close to OR-Tools."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 100, (n, 2))
    if dup:
        pts[rng.integers(0, n, n // 2)] = pts[0]
    s = rng.uniform(0, 100, 2)
    e = s if closed else rng.uniform(0, 100, 2)
    o = tsp_order(pts, s, e, closed, backend="greedy")
    assert sorted(o.tolist()) == list(range(n))
    assert np.array_equal(o, tsp_order(pts, s, e, closed, backend="greedy"))
    # a 2-opt/Or-opt local optimum: not far from OR-Tools' (a generous bound for small n)
    ref = tsp_order(pts, s, e, closed, backend="ortools")
    assert path_length_of_order(pts, o, s, e) <= 1.3 * path_length_of_order(pts, ref, s, e) + 1e-9


@pytest.mark.parametrize("n", [1, 2])
@pytest.mark.parametrize("closed", [False, True])
def test_one_and_two_sensors(n, closed):
    for kind in KINDS:
        pr = make_problem(kind, n, 7, closed, 0.0)
        for m in ("paper", "exact", "best"):
            check_plan(solve(pr, m, stop=MaxIterations(10)))


_TINY = """
import sys
import numpy as np
sys.path.insert(0, {tests!r})
from checks import reaches_all
from dronemule.planning.core.problem import Problem
from dronemule.planning.flight.solve import solve
from dronemule.planning.core.stop import MaxIterations
c = np.array([[489.835, 281.032], [222.261, 192.436], [781.759, 967.291], [137.225, 379.803],
              [38.900, 391.817], [479.652, 299.718], [464.475, 186.590], [948.044, 294.650]])
r = np.array([2.2e-07, 6.4e-08, 0.0, 2.4e-07, 9.7e-07, 5.6e-07, 3.3e-07, 1.7e-07])
pr = Problem.from_points(c, r, [379.57, 895.53], [-2.87, 215.63])
exact = solve(pr, "exact")
best = solve(pr, "best", seed=0, stop=MaxIterations(30))
assert reaches_all(best.path, pr.centers, pr.radii).all()
assert best.length <= exact.length * (1 + 1e-12)
print("ok")
"""


def test_best_with_tiny_radii_in_a_subprocess():
    import subprocess
    import sys
    from pathlib import Path

    code = _TINY.format(tests=str(Path(__file__).parent))
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, f"exit {run.returncode}: {run.stderr[-500:]}"
    assert run.stdout.strip().endswith("ok")
