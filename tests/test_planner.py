"""The planner foundation: paper, exact and best on small random deployments, each checked
geometrically by tests/checks.py (independent of the solvers)."""

from __future__ import annotations

import numpy as np
import pytest
from checks import polyline_length, reaches_all

from dronemule.planning.flight.clusters import cluster_in_order
from dronemule.planning.flight.boundaries import boundary_candidates, common_point, intersection_boundary
from dronemule.planning.flight.points_dp import layered_dp
from dronemule.planning.core.problem import Problem
from dronemule.planning.flight.solve import solve, visiting_order
from dronemule.planning.core.stop import MaxIterations


def random_problem(seed: int, n: int = 10, closed: bool = False, r: float | None = None):
    rng = np.random.default_rng(seed)
    c = rng.uniform(0, 1000, (n, 2))
    rad = rng.uniform(20, 150, n) if r is None else r
    return Problem.from_points(c, rad, (-50, 500), None if closed else (1050, 500),
                               closed=closed)


def check(res):
    pr = res.problem
    assert np.allclose(res.path[0], pr.start) and np.allclose(res.path[-1], pr.end)
    assert reaches_all(res.path, pr.centers, pr.radii).all()
    assert res.length == pytest.approx(polyline_length(res.path), rel=1e-12)
    assert res.feasible


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("closed", [False, True])
def test_methods_feasible_and_ordered(seed, closed):
    pr = random_problem(seed, n=12, closed=closed)
    paper = solve(pr, "paper", candidates=16)
    exact = solve(pr, "exact")
    best = solve(pr, "best", stop=MaxIterations(200), seed=1)
    for res in (paper, exact, best):
        check(res)
    # exact solves the same order in the continuum: never longer than the K-point DP
    assert exact.length <= paper.length * (1 + 1e-9)
    assert best.length <= exact.length * (1 + 1e-12)
    assert np.array_equal(paper.order, exact.order)


def test_more_candidates_never_worse_on_nested_grids():
    pr = random_problem(3, n=15)
    lengths = [solve(pr, "paper", candidates=k).length for k in (4, 8, 16, 32, 64)]
    # K points equally spaced from angle 0: the K grid is contained in the 2K grid
    assert all(b <= a * (1 + 1e-12) for a, b in zip(lengths, lengths[1:]))
    assert lengths[-1] >= solve(pr, "exact").length * (1 - 1e-9)


def test_same_seed_same_plan():
    pr = random_problem(5, n=15)
    a = solve(pr, "best", stop=MaxIterations(150), seed=4)
    b = solve(pr, "best", stop=MaxIterations(150), seed=4)
    assert np.array_equal(a.path, b.path)
    assert np.array_equal(solve(pr, "paper").path, solve(pr, "paper").path)


def test_range_zero_is_conventional_tsp():
    pr = random_problem(2, n=7, r=0.0)
    for m in ("paper", "exact"):
        res = solve(pr, m)
        check(res)
        # every sensor is on the path: the path visits the centres themselves
        for c in pr.centers:
            assert np.min(np.linalg.norm(res.path - c, axis=1)) < 1e-6
    assert solve(pr, "paper").length == pytest.approx(solve(pr, "exact").length, rel=1e-9)


def test_start_and_end_inside_regions():
    c = np.array([[0.0, 0.0], [500.0, 300.0], [1000.0, 0.0]])
    pr = Problem.from_points(c, 100.0, (10.0, 5.0), (990.0, -20.0))
    for m in ("paper", "exact", "best"):
        res = solve(pr, m, stop=MaxIterations(50))
        check(res)
        assert res.segment[0] == 0 and res.segment[2] == len(res.path) - 2


def test_one_sensor_reflection_closed_form():
    # sensor at (0, H) between (-L, 0) and (L, 0): D = 2 sqrt(L^2 + (H - r)^2)
    L, H, r = 1000.0, 800.0, 300.0
    pr = Problem.from_points([[0.0, H]], r, (-L, 0.0), (L, 0.0))
    exact = solve(pr, "exact")
    assert exact.length == pytest.approx(2 * np.hypot(L, H - r), rel=1e-9)
    check(exact)
    paper = solve(pr, "paper", candidates=4)  # 4 points include the bottom one (angle -pi/2)
    assert paper.length == pytest.approx(2 * np.hypot(L, H - r), rel=1e-9)


def test_segment_crossing_needs_no_waypoint():
    # three sensors on the straight line start -> end: the straight line is optimal
    c = np.array([[200.0, 30.0], [500.0, -40.0], [800.0, 10.0]])
    pr = Problem.from_points(c, 50.0, (0.0, 0.0), (1000.0, 0.0))
    res = solve(pr, "exact")
    check(res)
    assert res.length == pytest.approx(1000.0, rel=1e-9)
    assert len(res.path) == 2


def test_theorem1_waypoints_on_boundary():
    # at the exact optimum, a waypoint whose neighbours' segment misses its disk is on it
    for seed in range(4):
        pr = random_problem(seed + 10, n=12, r=40.0)
        res = solve(pr, "exact")
        p = res.path
        for i in range(1, len(p) - 1):
            a, b, u = p[i - 1], p[i + 1], p[i]
            d_centre = np.linalg.norm(pr.centers - u, axis=1)
            k = int(np.argmin(np.abs(d_centre - pr.radii)))
            ab = b - a
            t = np.clip((pr.centers[k] - a) @ ab / max(ab @ ab, 1e-300), 0, 1)
            if np.linalg.norm(a + t * ab - pr.centers[k]) > pr.radii[k] * (1 + 1e-6):
                assert d_centre[k] == pytest.approx(pr.radii[k], rel=1e-6)


def test_common_point_is_exact_not_pairwise():
    # three disks overlapping pairwise with no common point (a "triangle" of lenses)
    c = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, np.sqrt(3.0)]])
    assert common_point(c, np.full(3, 1.05)) is None
    p = common_point(c, np.full(3, 1.2))
    assert p is not None and np.all(np.linalg.norm(c - p, axis=1) <= 1.2 + 1e-9)
    # a disk inside another
    assert common_point(np.array([[0.0, 0.0], [0.1, 0.0]]), np.array([5.0, 1.0])) is not None


def test_clusters_have_common_intersection():
    rng = np.random.default_rng(0)
    c = rng.uniform(0, 300, (40, 2))
    r = rng.uniform(20, 60, 40)
    order = np.arange(40)
    cl = cluster_in_order(c, r, order)
    assert sorted(m for x in cl for m in x.members) == list(range(40))
    assert any(len(x.members) > 1 for x in cl)
    for x in cl:
        idx = list(x.members)
        assert common_point(c[idx], r[idx]) is not None
        pts = boundary_candidates(c[idx], r[idx], 16)
        assert len(pts) >= 1
        # every candidate is in every member's disk and on the boundary of one of them
        d = np.linalg.norm(pts[:, None, :] - c[idx][None, :, :], axis=2)
        assert np.all(d <= r[idx] * (1 + 1e-9))
        assert np.all(np.min(np.abs(d - r[idx]), axis=1) <= 1e-6 * r[idx].max())


def test_lens_boundary_arcs():
    c = np.array([[0.0, 0.0], [1.0, 0.0]])
    arcs = intersection_boundary(c, np.array([1.0, 1.0]))
    assert len(arcs) == 2
    assert sum(a.span for a in arcs) == pytest.approx(2 * (2 * np.pi / 3), rel=1e-9)


def test_dp_flops_grow_with_k():
    pr = random_problem(1, n=10)
    f = [solve(pr, "paper", candidates=k).flops for k in (4, 8, 16)]
    assert f[0] < f[1] < f[2]


def test_layered_dp_matches_brute_force():
    rng = np.random.default_rng(3)
    layers = [rng.uniform(0, 10, (3, 2)) for _ in range(4)]
    s, e = np.array([0.0, 0.0]), np.array([10.0, 10.0])
    dp = layered_dp(s, e, layers)
    import itertools

    best = min(polyline_length(np.vstack([s, *[layers[i][j] for i, j in enumerate(ch)], e]))
               for ch in itertools.product(range(3), repeat=4))
    assert dp.length == pytest.approx(best, rel=1e-12)
    assert dp.flops == 8 * (3 + 3 * 9 + 3)


def test_visiting_order_deterministic_and_complete():
    pr = random_problem(8, n=30)
    o1, _ = visiting_order(pr)
    o2, _ = visiting_order(pr)
    assert np.array_equal(o1, o2)
    assert sorted(o1.tolist()) == list(range(30))


def test_altitude_shrinks_regions():
    pr = Problem.from_points([[0.0, 500.0]], 300.0, (-1000, 0), (1000, 0), altitude=180.0)
    assert pr.radii[0] == pytest.approx(240.0)
    res = solve(pr, "exact")
    assert res.length == pytest.approx(2 * np.hypot(1000, 500 - 240), rel=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_small_radii_reached_to_1e9_relative(seed):
    # radii far below 1 (as in d493rdmRad): the path must reach each disk to 1e-9 of its
    # radius, not merely to an absolute slack of 1e-9
    rng = np.random.default_rng(seed)
    c = rng.uniform(0, 100, (120, 2))
    r = rng.uniform(0.01, 0.8, 120)
    pr = Problem.from_points(c, r, (0.0, 0.0), None)
    for m in ("paper", "exact", "best"):
        res = solve(pr, m, stop=MaxIterations(40))
        assert reaches_all(res.path, pr.centers, pr.radii, rel=1e-9).all(), m


def test_prune_never_turns_a_waypoint_into_a_near_miss():
    from dronemule.planning.core.served import prune_waypoints

    r = 0.3
    # sensor 5e-10 m beyond the straight segment a -> b; the waypoint u sits on the sensor
    c = np.array([[50.0, r + 5e-10]])
    path = np.array([[0.0, 0.0], [50.0, r + 5e-10], [100.0, 0.0]])
    kept = prune_waypoints(path, c, np.array([r]))
    assert len(kept) == 3 and reaches_all(kept, c, [r], rel=1e-12).all()
    # well inside: the waypoint is not needed and goes
    c2 = np.array([[50.0, r / 2]])
    assert len(prune_waypoints(np.array([[0.0, 0], [50.0, r / 2], [100.0, 0]]), c2,
                               np.array([r]))) == 2
