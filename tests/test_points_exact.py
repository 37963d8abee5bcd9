"""Tests of the exact collection-point solver (dronemule.points_exact).

cvxpy + Clarabel serve as the oracle here only; the package never imports them.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dronemule.errors import InputError
from dronemule.planning.core.geometry import polyline_length
from dronemule.planning.flight.points_exact import reflection_point, reflection_points, solve_points


def path_length(a, b, points):
    """Length of a -> points -> b."""
    return polyline_length(np.vstack([np.reshape(a, (1, 2)), np.reshape(points, (-1, 2)),
                                      np.reshape(b, (1, 2))]))


cp = pytest.importorskip("cvxpy")

REL = 1e-6


# ------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------

def oracle(a, b, c, r):
    """Optimal length by cvxpy + Clarabel (objective value, and length of its clipped points)."""
    m = len(r)
    u = cp.Variable((m, 2))
    w = cp.vstack([np.asarray(a, float)[None, :], u, np.asarray(b, float)[None, :]])
    prob = cp.Problem(cp.Minimize(cp.sum(cp.norm(w[1:] - w[:-1], axis=1))),
                      [cp.norm(u - c, axis=1) <= r])
    prob.solve(solver=cp.CLARABEL)
    pts = np.array(u.value, dtype=float)
    v = pts - c
    n = np.hypot(v[:, 0], v[:, 1])
    f = np.where(n > r, r / np.maximum(n, 1e-300), 1.0)
    clipped = c + v * f[:, None]
    return float(prob.value), path_length(a, b, clipped)


def size_of(a, b, c, r):
    pts = np.vstack([a, b, c])
    return float(max(np.ptp(pts, axis=0).max(), np.max(r, initial=0.0), 1e-300))


def check_feasible_and_length(a, b, c, r, u, length):
    """Every point inside its disk (independently checked) and the length recomputed."""
    u = np.asarray(u)
    assert u.shape == (len(r), 2)
    assert np.all(np.isfinite(u))
    for i in range(len(r)):
        d = math.hypot(u[i, 0] - c[i, 0], u[i, 1] - c[i, 1])
        assert d <= r[i] + 1e-9 * max(1.0, r[i]), (i, d, r[i])
    w = np.vstack([a, u, b])
    manual = sum(math.hypot(*(w[k + 1] - w[k])) for k in range(len(w) - 1))
    assert length == pytest.approx(manual, rel=1e-12, abs=1e-12)
    assert length == path_length(a, b, u)


def check_against_oracle(a, b, c, r, length):
    obj, clipped = oracle(a, b, c, r)
    s = size_of(a, b, c, r)
    # never meaningfully worse than the oracle's (feasible, clipped) solution ...
    assert length <= clipped * (1 + REL) + 1e-9 * s, (length, clipped)
    # ... and never below the true optimum (Clarabel's value up to its tolerances)
    assert length >= obj * (1 - REL) - 1e-7 * s, (length, obj)
    assert abs(length - obj) <= REL * max(obj, 0.0) + 1e-7 * s


def seg_dist(c, p, q):
    d = q - p
    l2 = float(d @ d)
    s = 0.0 if l2 == 0 else min(1.0, max(0.0, float((c - p) @ d) / l2))
    return math.hypot(*(p + s * d - c))


def check_lemma1(a, b, c, r, u):
    """Lemma 1 / Theorem 1: a waypoint whose neighbours' segment misses its disk is on the circle."""
    m = len(r)
    checked = 0
    # relative 1e-6, with an absolute floor at the resolution of the coordinates
    floor = 1e-13 * size_of(a, b, c, r)
    for i in range(m):
        if r[i] <= 0:
            continue
        p = a if i == 0 else u[i - 1]
        q = b if i == m - 1 else u[i + 1]
        if seg_dist(c[i], p, q) > r[i] * (1 + 1e-6) + 1e-12:
            d = math.hypot(*(u[i] - c[i]))
            assert abs(d - r[i]) <= 1e-6 * r[i] + floor, (i, d, r[i])
            checked += 1
    return checked


def random_instance(rng, m, closed, kind):
    c = rng.uniform(0, 100, (m, 2))
    r = rng.uniform(0, 15, m)
    a = rng.uniform(0, 100, 2)
    b = a.copy() if closed else rng.uniform(0, 100, 2)
    if kind == "zero":
        r[rng.random(m) < 0.3] = 0.0
    elif kind == "collinear":
        c[:, 1] = 0.5 * c[:, 0] + 3.0
    elif kind == "identical":
        c[1::2] = c[0::2][: len(c[1::2])]
    elif kind == "overlap":
        c = rng.uniform(0, 20, (m, 2))
        r = rng.uniform(3, 12, m)
    elif kind == "contains_ends":
        c[0] = a + rng.normal(0, 1, 2)
        r[0] = 5.0
        c[-1] = b + rng.normal(0, 1, 2)
        r[-1] = 5.0
    return a, b, c, r


KINDS = ["plain", "zero", "collinear", "identical", "overlap", "contains_ends"]


# ------------------------------------------------------------------------------------------
# solve_points against the oracle
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("closed", [False, True])
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("m", [1, 2, 7, 60])
def test_matches_clarabel(m, kind, closed):
    rng = np.random.default_rng([m, KINDS.index(kind), closed])
    a, b, c, r = random_instance(rng, m, closed, kind)
    u, length = solve_points(a, b, c, r)
    check_feasible_and_length(a, b, c, r, u, length)
    check_against_oracle(a, b, c, r, length)
    check_lemma1(a, b, c, r, u)


@pytest.mark.parametrize("closed", [False, True])
def test_matches_clarabel_m1000(closed):
    rng = np.random.default_rng(1000 + closed)
    a, b, c, r = random_instance(rng, 1000, closed, "plain")
    r[rng.random(1000) < 0.05] = 0.0
    u, length = solve_points(a, b, c, r)
    check_feasible_and_length(a, b, c, r, u, length)
    check_against_oracle(a, b, c, r, length)
    assert check_lemma1(a, b, c, r, u) > 100


def test_matches_clarabel_route_like_order():
    """A short route through heavily overlapping disks: many coinciding consecutive points."""
    rng = np.random.default_rng(7)
    c = rng.uniform(0, 100, (400, 2))
    r = rng.uniform(0, 20, 400)
    order = np.lexsort((c[:, 0], c[:, 1] // 10))
    c, r = c[order], r[order]
    a = np.array([50.0, 50.0])
    u, length = solve_points(a, a, c, r)
    check_feasible_and_length(a, a, c, r, u, length)
    check_against_oracle(a, a, c, r, length)
    check_lemma1(a, a, c, r, u)


@pytest.mark.parametrize("seed", [770, 659, 573])
def test_matches_clarabel_huge_overlapping_disks(seed):
    """Radii larger than the deployment, closed tour (regression: seed 770 made the
    interior-point method give up after a few short early steps, 15 % from the optimum)."""
    rng = np.random.default_rng(seed)
    c = rng.uniform(0, 1, (150, 2))
    r = rng.uniform(0.5, 2.0, 150)
    a = rng.uniform(0, 1, 2)
    u, length = solve_points(a, a, c, r)
    check_feasible_and_length(a, a, c, r, u, length)
    check_against_oracle(a, a, c, r, length)
    check_lemma1(a, a, c, r, u)


DEGENERATE = {
    "all_disks_contain_depot": (np.zeros(2), np.zeros(2),
                                np.array([[1.0, 0], [0, 1], [-1, -1]]), np.array([2.0, 2, 2])),
    "identical_centres": (np.zeros(2), np.array([10.0, 0]), np.array([[5.0, 5]] * 6),
                          np.array([1.0, 2, 0.5, 0, 3, 1])),
    "identical_at_depot": (np.zeros(2), np.zeros(2), np.zeros((4, 2)), np.array([0.0, 1, 0, 2])),
    "all_radii_zero": (np.zeros(2), np.array([1.0, 1]), np.array([[1.0, 0], [0, 1]]), np.zeros(2)),
    "collinear_on_line": (np.zeros(2), np.array([10.0, 0]),
                          np.stack([np.linspace(1, 9, 9), np.zeros(9)], 1), np.full(9, 0.5)),
    "collinear_off_line": (np.zeros(2), np.array([10.0, 0]),
                           np.stack([np.linspace(1, 9, 9), np.full(9, 2.0)], 1), np.full(9, 0.5)),
    "collinear_there_and_back": (np.zeros(2), np.zeros(2),
                                 np.stack([np.linspace(1, 9, 9), np.zeros(9)], 1),
                                 np.full(9, 0.5)),
    "one_disk_containing_both_ends": (np.zeros(2), np.array([3.0, 0]), np.array([[1.0, 1]]),
                                      np.array([5.0])),
    "one_disk": (np.zeros(2), np.array([3.0, 0]), np.array([[1.0, 5]]), np.array([1.0])),
    "one_disk_closed": (np.zeros(2), np.zeros(2), np.array([[1.0, 5]]), np.array([1.0])),
    "two_same_disks_closed": (np.zeros(2), np.zeros(2), np.array([[3.0, 4], [3, 4]]),
                              np.array([1.0, 1])),
    "a_equals_b_open_flag": (np.array([2.0, 2]), np.array([2.0, 2]),
                             np.array([[0.0, 9], [9, 9], [9, 0]]), np.array([1.0, 2, 3])),
    "touching_zigzag": (np.zeros(2), np.array([10.0, 0]),
                        np.array([[i, (-1) ** i * 1.0] for i in range(1, 10)], float),
                        np.full(9, 1.0)),
    "nested_disks": (np.zeros(2), np.array([20.0, 0]), np.array([[10.0, 5]] * 3),
                     np.array([4.0, 2, 1])),
    "far_from_origin": (np.array([5e6, 5e6]), np.array([5e6 + 1000, 5e6]),
                        5e6 + np.random.default_rng(0).uniform(0, 1000, (50, 2)),
                        np.random.default_rng(1).uniform(0, 100, 50)),
    "tiny_radii": (np.zeros(2), np.array([10.0, 0]),
                   np.random.default_rng(2).uniform(0, 10, (20, 2)), np.full(20, 1e-11)),
    "mixed_tiny_radii": (np.zeros(2), np.array([10.0, 0]),
                         np.random.default_rng(3).uniform(0, 10, (20, 2)),
                         np.random.default_rng(4).choice([0, 1e-14, 1e-8, 1e-3, 1, 3], 20)),
    "big_overlap_closed": (np.zeros(2), np.zeros(2),
                           np.random.default_rng(5).uniform(0, 10, (30, 2)), np.full(30, 8.0)),
}


@pytest.mark.parametrize("name", sorted(DEGENERATE))
def test_degenerate(name):
    a, b, c, r = DEGENERATE[name]
    u, length = solve_points(a, b, c, r)
    check_feasible_and_length(a, b, c, r, u, length)
    # the oracle is poorly scaled far from the origin: compare on the shifted instance there
    sh = a.copy() if name == "far_from_origin" else np.zeros(2)
    check_against_oracle(a - sh, b - sh, c - sh, r, length)
    check_lemma1(a, b, c, r, u)


def test_known_optima():
    a = np.zeros(2)
    # disks straddling the straight line: zero detour
    _, length = solve_points(a, np.array([10.0, 0]), np.array([[3.0, 0.5], [7, -0.5]]),
                             np.array([1.0, 1.0]))
    assert length == pytest.approx(10.0, rel=1e-12)
    # one disk above the midpoint: reflection point at the bottom of the circle
    u, length = solve_points(a, np.array([10.0, 0]), np.array([[5.0, 5]]), np.array([2.0]))
    assert u[0] == pytest.approx([5.0, 3.0], abs=1e-7)
    assert length == pytest.approx(2 * math.hypot(5, 3), rel=1e-12)
    # closed tour to one disk: out and back to its nearest point
    u, length = solve_points(a, a, np.array([[0.0, 10]]), np.array([4.0]))
    assert u[0] == pytest.approx([0.0, 6.0], abs=1e-7)
    assert length == pytest.approx(12.0, rel=1e-12)
    # every disk contains the depot: nothing to fly
    u, length = solve_points(a, a, np.array([[1.0, 1], [-1, 0]]), np.array([3.0, 2.0]))
    assert length == pytest.approx(0.0, abs=1e-7)


def test_empty_and_pinned():
    a, b = np.zeros(2), np.array([3.0, 4.0])
    u, length = solve_points(a, b, np.zeros((0, 2)), np.zeros(0))
    assert u.shape == (0, 2) and length == 5.0
    u, length = solve_points(a, b, [], [])
    assert u.shape == (0, 2) and length == 5.0
    c = np.array([[1.0, 1], [2, -3], [0, 5]])
    u, length = solve_points(a, b, c, np.zeros(3))
    assert np.array_equal(u, c)
    assert length == pytest.approx(path_length(a, b, c), rel=1e-15)
    # a pinned disk between free ones splits the problem; the pinned point stays put
    u, length = solve_points(a, b, c, np.array([1.0, 0.0, 1.0]))
    assert np.array_equal(u[1], c[1])
    check_against_oracle(a, b, c, np.array([1.0, 0.0, 1.0]), length)


# ------------------------------------------------------------------------------------------
# warm starts and monotonicity
# ------------------------------------------------------------------------------------------

def test_never_worse_than_centres_or_warm_start():
    rng = np.random.default_rng(11)
    for trial in range(12):
        m = int(rng.integers(1, 40))
        a, b, c, r = random_instance(rng, m, trial % 2 == 0, KINDS[trial % len(KINDS)])
        u, length = solve_points(a, b, c, r)
        assert length <= path_length(a, b, c)
        # feasible warm starts: random points of the disks, and the optimum itself
        ang = rng.uniform(0, 2 * np.pi, m)
        rad = r * np.sqrt(rng.uniform(0, 1, m))
        for w in (c + rad[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1), u.copy()):
            uw, lw = solve_points(a, b, c, r, x0=w)
            check_feasible_and_length(a, b, c, r, uw, lw)
            assert lw <= path_length(a, b, w)
            assert lw <= path_length(a, b, c)
            assert lw == pytest.approx(length, rel=1e-8, abs=1e-9)
        # infeasible warm start (far away) is accepted and does not hurt
        uw, lw = solve_points(a, b, c, r, x0=c + 1e3)
        check_feasible_and_length(a, b, c, r, uw, lw)
        assert lw == pytest.approx(length, rel=1e-8, abs=1e-9)


def test_deterministic():
    rng = np.random.default_rng(5)
    a, b, c, r = random_instance(rng, 300, False, "overlap")
    u1, l1 = solve_points(a, b, c, r)
    u2, l2 = solve_points(a, b, c, r)
    assert np.array_equal(u1, u2) and l1 == l2


def test_scale_and_translation_invariance():
    rng = np.random.default_rng(6)
    a, b, c, r = random_instance(rng, 80, True, "plain")
    _, length = solve_points(a, b, c, r)
    for s, t in [(1e-3, np.array([10.0, -3])), (1e4, np.array([-2e5, 7e5]))]:
        _, ls = solve_points(s * a + t, s * b + t, s * c + t, s * r)
        assert ls == pytest.approx(s * length, rel=1e-7)


def test_m1000_is_fast():
    rng = np.random.default_rng(9)
    a, b, c, r = random_instance(rng, 1000, False, "plain")
    solve_points(a, b, c[:5], r[:5])  # compiled already by other tests; make sure
    t0 = time.perf_counter()
    solve_points(a, b, c, r)
    assert time.perf_counter() - t0 < 2.0


def test_input_errors():
    a = np.zeros(2)
    with pytest.raises(InputError):
        solve_points(a, a, np.zeros((3, 3)), np.ones(3))
    with pytest.raises(InputError):
        solve_points(a, a, np.zeros((3, 2)), np.ones(2))
    with pytest.raises(InputError):
        solve_points(a, a, np.zeros((3, 2)), -np.ones(3))
    with pytest.raises(InputError):
        solve_points(np.zeros(3), a, np.zeros((3, 2)), np.ones(3))
    with pytest.raises(InputError):
        solve_points(a, a, np.full((1, 2), np.nan), np.ones(1))
    with pytest.raises(InputError):
        solve_points(a, a, np.zeros((3, 2)), np.ones(3), x0=np.zeros((2, 2)))


@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.integers(-6, 6), st.integers(-6, 6), st.integers(0, 5)),
                min_size=1, max_size=6),
       st.tuples(st.integers(-6, 6), st.integers(-6, 6)),
       st.tuples(st.integers(-6, 6), st.integers(-6, 6)),
       st.booleans())
def test_property_small_grid_instances(disks, a, b, closed):
    """Small integer-grid instances: lots of coincidences, tangencies and collinearities."""
    c = np.array([[x, y] for x, y, _ in disks], float)
    r = np.array([k / 2 for _, _, k in disks], float)
    a = np.array(a, float)
    b = a.copy() if closed else np.array(b, float)
    u, length = solve_points(a, b, c, r)
    check_feasible_and_length(a, b, c, r, u, length)
    check_against_oracle(a, b, c, r, length)
    check_lemma1(a, b, c, r, u)
    assert length <= path_length(a, b, c)


# ------------------------------------------------------------------------------------------
# path_length and reflection_point
# ------------------------------------------------------------------------------------------

def test_path_length():
    assert path_length([0, 0], [3, 4], np.zeros((0, 2))) == 5.0
    assert path_length([0, 0], [0, 0], [[3, 4]]) == 10.0
    assert path_length([0, 0], [0, 2], [[1, 0], [1, 2]]) == 4.0


def brute_reflection(p, q, c, r):
    """Best point of the disk by dense sampling of the circle plus local refinement."""
    from scipy.optimize import minimize_scalar

    if seg_dist(c, p, q) <= r:
        return math.hypot(*(p - q))

    def f(t):
        x = c + r * np.array([math.cos(t), math.sin(t)])
        return math.hypot(*(x - p)) + math.hypot(*(x - q))

    th = np.linspace(0, 2 * np.pi, 721)
    k = int(np.argmin([f(t) for t in th]))
    res = minimize_scalar(f, bounds=(th[k] - th[1], th[k] + th[1]), method="bounded",
                          options={"xatol": 1e-13})
    return min(res.fun, f(th[k]))


def test_reflection_point_against_brute_force():
    rng = np.random.default_rng(3)
    for _ in range(200):
        p, q, c = rng.normal(0, 3, (3, 2))
        r = float(rng.uniform(0, 2) ** 2)
        x = reflection_point(p, q, c, r)
        assert math.hypot(*(x - c)) <= r and np.hypot(*(x - c)) <= r
        cost = math.hypot(*(x - p)) + math.hypot(*(x - q))
        best = brute_reflection(p, q, c, r)
        assert cost <= best * (1 + 1e-10) + 1e-12


def test_reflection_point_cases():
    c = np.array([0.0, 0.0])
    # segment through the disk: the segment's point closest to the centre
    x = reflection_point(np.array([-5.0, 1.0]), np.array([5.0, 1.0]), c, 2.0)
    assert x == pytest.approx([0.0, 1.0])
    # segment missing the disk: reflection law on the circle
    x = reflection_point(np.array([-5.0, 5.0]), np.array([5.0, 5.0]), c, 2.0)
    assert x == pytest.approx([0.0, 2.0], abs=1e-12)
    # radius 0 gives the centre; p == q outside gives the projection of p
    assert np.array_equal(reflection_point([1.0, 2.0], [3.0, 4.0], c, 0.0), c)
    x = reflection_point(np.array([0.0, 10.0]), np.array([0.0, 10.0]), c, 3.0)
    assert x == pytest.approx([0.0, 3.0])
    # p inside the disk; p on the circle (rounding may put it just outside)
    x = reflection_point(np.array([0.5, 0.5]), np.array([10.0, 10.0]), c, 1.0)
    assert math.hypot(*x) <= 1.0
    assert math.hypot(*(x - [0.5, 0.5])) + math.hypot(*(x - [10, 10])) == pytest.approx(
        math.hypot(9.5, 9.5))
    t = 0.7
    p = np.array([math.cos(t), math.sin(t)]) * 1.3
    for q in (np.array([5.0, -1.0]), p.copy()):
        x = reflection_point(p, q, c, 1.3)
        assert np.all(np.isfinite(x)) and math.hypot(*x) <= 1.3
        assert math.hypot(*(x - p)) + math.hypot(*(x - q)) == pytest.approx(
            math.hypot(*(p - q)), abs=1e-12)
    # tiny disk far from the origin
    c2 = np.array([1e6, -1e6])
    x = reflection_point(c2 + [3.0, 7.0], c2 + [-2.0, 5.0], c2, 1e-6)
    assert math.hypot(*(x - c2)) <= 1e-6 and np.all(np.isfinite(x))


def test_reflection_points_vectorised():
    rng = np.random.default_rng(4)
    p, q, c = rng.normal(0, 3, (3, 50, 2))
    r = rng.uniform(0, 2, 50)
    pts, lengths = reflection_points(p, q, c, r)
    for k in range(50):
        x = reflection_point(p[k], q[k], c[k], r[k])
        assert np.array_equal(pts[k], x)
        assert lengths[k] == pytest.approx(math.hypot(*(x - p[k])) + math.hypot(*(x - q[k])))
    # broadcasting one (p, q) pair against many disks
    pts2, l2 = reflection_points(p[0], q[0], c, r)
    assert pts2.shape == (50, 2) and l2.shape == (50,)
    assert np.array_equal(pts2[0], pts[0])


# ------------------------------------------------------------------------------------------
# the fallback (log-barrier method) on its own
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["plain", "overlap", "collinear"])
def test_barrier_fallback_matches_clarabel(kind):
    from dronemule.planning.flight.points_exact.pieces import _barrier_piece

    rng = np.random.default_rng(17 + KINDS.index(kind))
    a, b, c, r = random_instance(rng, 80, kind == "overlap", kind)
    r = np.maximum(r, 0.5)
    u = _barrier_piece(a, b, c, r, c.copy(), 1e-9)
    v = u - c
    n = np.hypot(v[:, 0], v[:, 1])
    u = c + v * np.minimum(1.0, r / np.maximum(n, 1e-300))[:, None]
    check_against_oracle(a, b, c, r, path_length(a, b, u))
