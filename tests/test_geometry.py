"""The disk-geometry core against independent references.

Each kernel of :mod:`dronemule.planning.core.geometry` is checked against something that does not
share its code: dense scans and sampling in plain numpy, closed forms, and shapely for the
coverage predicate, on random and degenerate cases (zero-length segments, tangents, tiny and
huge radii, coordinates far from the origin).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar
from shapely.geometry import LineString, Point

from dronemule.planning.core import geometry as g

# whole numbers give exact ties (collinear, tangent, equal points); others are kept away from
# subnormal magnitudes, where shapely itself breaks down
coord = st.one_of(st.integers(-50, 50).map(float),
                  st.floats(-50.0, 50.0).filter(lambda v: abs(v) > 1e-6))
radius = st.floats(0.01, 30.0, allow_nan=False)
offset = st.sampled_from([0.0, 1e3, -4e5, 6e6])     # far from the origin, like UTM metres
scale = st.sampled_from([1e-6, 1e-3, 1.0, 1e3, 1e5])  # tiny to huge instances


def _case(pts, r, off, sc):
    """Scale and shift a case; returns floats (ax, ay, bx, by, cx, cy, r)."""
    v = np.asarray(pts, float) * sc + off
    return (*map(float, v), float(r * sc))


def _mag(*v):
    """Magnitude of the coordinates (what rounding errors are relative to)."""
    return max(abs(x) for x in v)


def _shapely_dist(ax, ay, bx, by, cx, cy):
    geom = Point(ax, ay) if (ax, ay) == (bx, by) else LineString([(ax, ay), (bx, by)])
    return geom.distance(Point(cx, cy))


# --- point-segment distance ------------------------------------------------------------------

@settings(max_examples=300, deadline=None)
@given(st.lists(coord, min_size=6, max_size=6), offset, scale)
def test_seg_d2_against_dense_sampling(pts, off, sc):
    ax, ay, bx, by, cx, cy, _ = _case(pts, 1.0, off, sc)
    d = math.sqrt(g.seg_d2(ax, ay, bx, by, cx, cy))
    t = np.linspace(0.0, 1.0, 20001)
    x = ax + t * (bx - ax)
    y = ay + t * (by - ay)
    sampled = float(np.hypot(x - cx, y - cy).min())
    step = math.hypot(bx - ax, by - ay) / 20000
    rnd = 1e-14 * _mag(ax, ay, bx, by, cx, cy)
    # the true distance is below every sample, and a sample lies within half a step of it
    assert d <= sampled + rnd
    assert sampled <= math.hypot(d, step / 2) + rnd
    assert g.seg_dist(ax, ay, bx, by, cx, cy) == pytest.approx(d, rel=1e-15, abs=0.0)


def test_seg_d2_zero_length_and_endpoints():
    assert g.seg_d2(3.0, 4.0, 3.0, 4.0, 0.0, 0.0) == 25.0
    assert g.seg_d2(0.0, 0.0, 10.0, 0.0, -3.0, 4.0) == 25.0      # beyond a
    assert g.seg_d2(0.0, 0.0, 10.0, 0.0, 13.0, -4.0) == 25.0     # beyond b
    assert g.seg_d2(0.0, 0.0, 10.0, 0.0, 5.0, 2.0) == 4.0        # interior


# --- the coverage predicate --------------------------------------------------------------------

@settings(max_examples=400, deadline=None)
@given(st.lists(coord, min_size=6, max_size=6), radius, offset, scale,
       st.booleans())
def test_serves_against_shapely(pts, r, off, sc, point_segment):
    if point_segment:
        pts = pts[:2] + pts[:2] + pts[4:]
    ax, ay, bx, by, cx, cy, rr = _case(pts, r, off, sc)
    d = _shapely_dist(ax, ay, bx, by, cx, cy)
    # shapely's own rounding: away from the boundary the answer is unambiguous
    margin = 1e-7 * rr + 1e-12 * _mag(ax, ay, bx, by, cx, cy)
    assume(abs(d - rr) > margin)
    assert g.serves(ax, ay, bx, by, cx, cy, rr) == (d < rr)
    assert g.seg_covers(ax, ay, bx, by, cx, cy, rr) == (d < rr)
    t0, t1 = g.segment_disk_interval(ax, ay, bx, by, cx, cy, rr)
    assert (t0 <= t1) == (d < rr)


@pytest.mark.parametrize("off", [0.0, 1e3, -4e5, 6e6])
@pytest.mark.parametrize("r", [1e-6, 1e-2, 1.0, 100.0, 1e5])
@pytest.mark.parametrize("horizontal", [True, False])
def test_serves_tangent_segments(off, r, horizontal):
    """A segment (or a point) at distance r, to the rounding of its coordinates, is served;
    one 1e-8 r plus 200 ulps of the coordinates further is not (shapely agrees it is out)."""
    far = 1e-8 * r + 200 * 2.0 ** -52 * (abs(off) + r + 1.0)
    cx, cy = off + 0.25, off - 0.5
    for gap, expect in ((0.0, True), (far, False)):
        y = cy + r + gap
        a, b, c = (cx - 3 * r, y), (cx + 2 * r, y), (cx, cy)
        if not horizontal:
            a, b, c = a[::-1], b[::-1], c[::-1]
        if not expect:
            assert _shapely_dist(*a, *b, *c) > r
        assert g.serves(*a, *b, *c, r) == expect
        top = (cx, y)[::1 if horizontal else -1]
        assert g.serves(*top, *top, *c, r) == expect


@settings(max_examples=300, deadline=None)
@given(st.lists(coord, min_size=6, max_size=6), radius, offset,
       st.floats(-3e-9, 3e-9))
def test_search_predicate_implies_final_one(pts, r, off, rel):
    """Near the boundary (distance r (1 + rel)): whatever the search accepts, serves accepts."""
    ax, ay, bx, by, cx, cy, rr = _case(pts, r, off, 1.0)
    d = math.sqrt(g.seg_d2(ax, ay, bx, by, cx, cy))
    assume(d > 0.0)
    # move the centre along the normal so that the distance becomes rr (1 + rel)
    t = g.seg_param(ax, ay, bx, by, cx, cy)
    px, py = ax + t * (bx - ax), ay + t * (by - ay)
    f = rr * (1 + rel) / d
    qx, qy = px + (cx - px) * f, py + (cy - py) * f
    if g.seg_covers(ax, ay, bx, by, qx, qy, rr):
        assert g.serves(ax, ay, bx, by, qx, qy, rr)
        assert _shapely_dist(ax, ay, bx, by, qx, qy) <= rr * (1 + g.COVER_TOL) + 1e-13 * abs(off)


def test_zero_radius_is_served_only_on_the_segment():
    assert g.serves(0.0, 0.0, 4.0, 0.0, 1.0, 0.0, 0.0)
    assert g.serves(1.0, 2.0, 1.0, 2.0, 1.0, 2.0, 0.0)
    assert not g.serves(0.0, 0.0, 4.0, 0.0, 1.0, 1e-6, 0.0)


def test_in_disks_agrees_with_serves():
    rng = np.random.default_rng(3)
    c = rng.normal(size=(200, 2)) * 10
    r = rng.uniform(0, 10, 200)
    x = np.array([1.5, -2.0])
    mask = g.in_disks(x, c, r)
    assert mask.tolist() == [g.serves(1.5, -2.0, 1.5, -2.0, *ci, ri) for ci, ri in zip(c, r)]
    assert mask.tolist() == (np.hypot(*(c - x).T) <= r).tolist()   # no case within the slack
    strict = g.in_disks(x, c, r, search=True)
    assert not np.any(strict & ~mask)


# --- segment-disk intersection ----------------------------------------------------------------

@settings(max_examples=300, deadline=None)
@given(st.lists(coord, min_size=6, max_size=6), radius, offset, scale)
def test_segment_disk_interval_against_sampling(pts, r, off, sc):
    ax, ay, bx, by, cx, cy, rr = _case(pts, r, off, sc)
    t0, t1 = g.segment_disk_interval(ax, ay, bx, by, cx, cy, rr)
    n = 20001
    step = 1.0 / (n - 1)
    t = np.linspace(0.0, 1.0, n)
    dist = np.hypot(ax + t * (bx - ax) - cx, ay + t * (by - ay) - cy)
    e = 1e-12 * _mag(ax, ay, bx, by, cx, cy, rr)        # rounding of a sampled distance
    surely_in = t[dist <= rr - e]
    maybe_in = t[dist <= rr + e]
    if t0 > t1:
        assert surely_in.size == 0, f"samples inside at t={surely_in[:3]}, interval empty"
        return
    assert 0.0 <= t0 <= t1 <= 1.0
    length = math.hypot(bx - ax, by - ay)
    slack_t = e / max(length, 1e-300)                   # the same rounding along the segment
    if surely_in.size:
        assert t0 <= surely_in[0] + slack_t and surely_in[-1] <= t1 + slack_t
    if maybe_in.size:
        assert maybe_in[0] - step - slack_t <= t0 and t1 <= maybe_in[-1] + step + slack_t
    else:
        assert t1 - t0 <= step + 2 * slack_t            # a chord between two samples
    # the ends and the middle of the interval are in the disk (to rounding)
    for tt in (t0, 0.5 * (t0 + t1), t1):
        x, y = ax + tt * (bx - ax), ay + tt * (by - ay)
        assert math.hypot(x - cx, y - cy) <= rr * (1 + 1e-9) + e


def test_segment_disk_interval_closed_forms():
    # horizontal chord through a unit disk at height 0.6: half chord 0.8
    t0, t1 = g.segment_disk_interval(-2.0, 0.6, 2.0, 0.6, 0.0, 0.0, 1.0)
    assert (t0, t1) == pytest.approx((0.3, 0.7), abs=1e-15)
    assert g.segment_disk_interval(-2.0, 1.0, 2.0, 1.0, 0.0, 0.0, 1.0) == pytest.approx((0.5, 0.5))
    assert g.segment_disk_interval(-2.0, 1.5, 2.0, 1.5, 0.0, 0.0, 1.0) == (1.0, 0.0)
    assert g.segment_disk_interval(0.1, 0.1, 0.1, 0.1, 0.0, 0.0, 1.0) == (0.0, 1.0)
    assert g.segment_disk_interval(0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0) == (0.0, 1.0)
    # tiny radius far from the origin: the chord is 2 r (no cancellation)
    off, r = 6e6, 1e-4
    t0, t1 = g.segment_disk_interval(off - 1.0, off, off + 1.0, off, off, off, r)
    assert (t1 - t0) * 2.0 == pytest.approx(2 * r, rel=1e-6)


def test_segment_disk_intervals_lengths_against_sampling():
    rng = np.random.default_rng(7)
    a = rng.uniform(-10, 10, (300, 2))
    b = rng.uniform(-10, 10, (300, 2))
    c = rng.uniform(-10, 10, (300, 2))
    r = rng.uniform(0.0, 8.0, 300)
    t0, t1 = g.segment_disk_intervals(a, b, c, r)
    got = np.maximum(t1 - t0, 0.0) * np.hypot(*(b - a).T)
    for i in range(300):
        assert (t0[i], t1[i]) == g.segment_disk_interval(*a[i], *b[i], *c[i], r[i])
    s0, s1 = g.segment_disk_intervals(a, b, c, r, slack=True)
    for i in range(300):
        assert (s0[i], s1[i]) == g.segment_disk_interval(
            *a[i], *b[i], *c[i], g.serve_radius(*a[i], *b[i], *c[i], r[i]))
    t = np.linspace(0, 1, 200001)[:, None]
    for i in range(300):
        p = a[i] + t * (b[i] - a[i])
        inside = np.hypot(*(p - c[i]).T) <= r[i]
        ref = inside.mean() * np.hypot(*(b[i] - a[i]))
        assert got[i] == pytest.approx(ref, abs=2e-4)


# --- reflection point ---------------------------------------------------------------------------

def _scan_reflection(p, q, c, r):
    """Least |p - x| + |x - q| over the disk: the segment when it meets it, else a dense scan
    of the circle refined by a bounded 1-D minimisation around the best sample."""
    f = lambda th: (np.hypot(c[0] + r * np.cos(th) - p[0], c[1] + r * np.sin(th) - p[1])
                    + np.hypot(c[0] + r * np.cos(th) - q[0], c[1] + r * np.sin(th) - q[1]))
    th = np.linspace(0, 2 * np.pi, 8192, endpoint=False)
    k = int(np.argmin(f(th)))
    h = 2 * np.pi / 8192
    res = minimize_scalar(f, bounds=(th[k] - h, th[k] + h), method="bounded",
                          options={"xatol": 1e-13})
    return min(float(f(th[k])), float(res.fun))


@settings(max_examples=300, deadline=None)
@given(st.lists(coord, min_size=6, max_size=6), radius, offset, scale)
def test_reflection_point_against_dense_scan(pts, r, off, sc):
    ax, ay, bx, by, cx, cy, rr = _case(pts, r, off, sc)
    p, q, c = np.array([ax, ay]), np.array([bx, by]), np.array([cx, cy])
    cost = lambda x: float(np.hypot(*(p - x)) + np.hypot(*(x - q)))
    rnd = 1e-13 * _mag(ax, ay, bx, by, cx, cy)
    for kernel in (g.reflection_point, g.reflection_point_in_disk):
        x = np.array(kernel(ax, ay, bx, by, cx, cy, rr))
        if _shapely_dist(ax, ay, bx, by, cx, cy) <= rr:
            # the segment crosses the disk: the best point is on it, no detour
            assert cost(x) <= np.hypot(*(q - p)) * (1 + 1e-14) + rnd
            ref = float(np.hypot(*(q - p)))
        else:
            ref = _scan_reflection(p, q, c, rr)
            assert cost(x) <= ref * (1 + 1e-12) + rnd
        assert ref <= cost(x) * (1 + 1e-9) + rnd       # the reference is not worse either
        if kernel is g.reflection_point_in_disk:
            assert math.hypot(x[0] - cx, x[1] - cy) <= rr
            assert np.hypot(*(x - c)) <= rr
        else:
            assert math.hypot(x[0] - cx, x[1] - cy) <= rr * (1 + 1e-14) + rnd


def test_reflection_point_degenerate():
    # radius 0: the centre
    assert g.reflection_point(0.0, 0.0, 1.0, 0.0, 5.0, 5.0, 0.0) == (5.0, 5.0)
    # symmetric: the point of the circle on the axis of symmetry
    x, y = g.reflection_point(-3.0, 4.0, 3.0, 4.0, 0.0, 0.0, 1.0)
    assert (x, y) == pytest.approx((0.0, 1.0), abs=1e-15)
    # p == q outside: the point of the circle nearest to it
    x, y = g.reflection_point(0.0, 5.0, 0.0, 5.0, 0.0, 0.0, 2.0)
    assert (x, y) == pytest.approx((0.0, 2.0), abs=1e-15)
    # p on the circle: p itself
    x, y = g.reflection_point(1.0, 0.0, 5.0, 7.0, 0.0, 0.0, 1.0)
    assert math.hypot(x - 1.0, y) < 1e-7


# --- polyline length, circle crossings, clipping ------------------------------------------------

def test_polyline_length_against_shapely():
    rng = np.random.default_rng(5)
    for k in (2, 3, 17, 500):
        p = rng.normal(size=(k, 2)) * 1e3 + 4e5
        assert g.polyline_length(p) == pytest.approx(LineString(p).length, rel=1e-13)
        assert g.path_length(p, k - 2) == g.polyline_length(p)
    assert g.polyline_length(np.zeros((1, 2))) == 0.0
    assert g.polyline_length(np.zeros((0, 2))) == 0.0


@settings(max_examples=300, deadline=None)
@given(st.lists(coord, min_size=4, max_size=4), radius, radius)
def test_circle_crossings_lie_on_both_circles(pts, r1, r2):
    x1, y1, x2, y2 = pts
    k, ax, ay, bx, by = g.circle_crossings(x1, y1, r1, x2, y2, r2)
    d = math.hypot(x2 - x1, y2 - y1)
    if d == 0.0 or d > r1 + r2 or d < abs(r1 - r2):
        assert k == 0
        return
    assert k in (1, 2)
    for x, y in ((ax, ay), (bx, by)):
        assert math.hypot(x - x1, y - y1) == pytest.approx(r1, rel=1e-6, abs=1e-6)
        assert math.hypot(x - x2, y - y2) == pytest.approx(r2, rel=1e-6, abs=1e-6)
    # shapely agrees that the circles meet (their buffers' boundaries intersect)
    assert Point(x1, y1).buffer(r1, 256).boundary.distance(Point(ax, ay)) < 1e-2 * r1


@settings(max_examples=300, deadline=None)
@given(coord, coord, radius, offset, st.floats(0.0, 1e-12))
def test_clip_to_disk(x, y, r, off, excess):
    cx, cy = off, off
    n = math.hypot(x, y)
    assume(n > 0.0)
    # a point a tiny relative distance outside the circle
    px, py = cx + x / n * r * (1 + excess), cy + y / n * r * (1 + excess)
    qx, qy = g.clip_to_disk(px, py, cx, cy, r)
    assert math.hypot(qx - cx, qy - cy) <= r
    assert math.hypot(qx - px, qy - py) <= r * (excess + 1e-14) + 1e-15 * abs(off)
    inside = (cx + x / n * r * 0.5, cy + y / n * r * 0.5)
    assert g.clip_to_disk(*inside, cx, cy, r) == inside


def test_cover_slack_is_the_one_tolerance():
    """The slack is COVER_TOL r plus the rounding term, and the search's margin is inside it."""
    assert g.cover_slack(2.0, 0.0) == 2.0 * g.COVER_TOL
    assert g.cover_slack(0.0, 1e6) == pytest.approx(1e6 * 64 * 2.0 ** -52)
    assert g.SEARCH_TOL < g.COVER_TOL
    np.testing.assert_allclose(g.cover_slack(np.array([1.0, 3.0]), 0.0), [1e-9, 3e-9])


# --- the modules that use the core decide as it does ------------------------------------------

@pytest.mark.parametrize("off", [0.0, 6e6])
def test_first_service_is_the_core_predicate(off):
    """served.first_service: a sensor is served iff some segment serves it (core predicate,
    and shapely away from the boundary); served_at is the first such point of that segment."""
    from dronemule.planning.core.served import first_service

    rng = np.random.default_rng(11)
    path = rng.uniform(-20, 20, (9, 2)) + off
    path[4] = path[3]                                      # a zero-length segment
    c = rng.uniform(-25, 25, (400, 2)) + off
    r = rng.uniform(0.0, 4.0, 400)
    seg, at = first_service(path, c, r)
    line = LineString(path)
    for j in range(400):
        k = [i for i in range(8) if g.serves(*path[i], *path[i + 1], *c[j], r[j])]
        assert seg[j] == (k[0] if k else -1)
        d = line.distance(Point(*c[j]))
        if abs(d - r[j]) > 1e-7 * max(1.0, r[j]) + 1e-9 * abs(off):
            assert (seg[j] >= 0) == (d < r[j])
        if k:
            a, b = path[k[0]], path[k[0] + 1]
            t0, _ = g.segment_disk_interval(*a, *b, *c[j], g.serve_radius(*a, *b, *c[j], r[j]))
            assert at[j] == pytest.approx(a + t0 * (b - a), abs=1e-12 * max(1.0, off))
            assert np.hypot(*(at[j] - c[j])) <= r[j] * (1 + 2e-9) + 1e-12 * max(1.0, off)


def test_clusters_and_boundaries_agree_on_common_points():
    """clusters' compiled emptiness test and boundaries.common_point share the core's crossings
    and predicate, so they agree; a found common point is in every disk (shapely)."""
    from dronemule.planning.flight.boundaries import common_point
    from dronemule.planning.flight.clusters import _has_common_point

    rng = np.random.default_rng(13)
    for trial in range(300):
        k = int(rng.integers(1, 6))
        c = rng.uniform(-3, 3, (k, 2))
        r = rng.uniform(0.5, 4.0, k)
        if trial % 3 == 0:                                 # tangent pairs: exact ties
            c[:, 1] = 0.0
            c[:, 0] = np.arange(k) * 2.0
            r[:] = 1.0
        p = common_point(c, r)
        got = _has_common_point(np.ascontiguousarray(c[:, 0]), np.ascontiguousarray(c[:, 1]),
                                r, np.arange(k), k)
        assert got == (p is not None)
        if p is not None:
            for ci, ri in zip(c, r):
                assert Point(*p).distance(Point(*ci)) <= ri * (1 + 1e-9) + 1e-13


def test_point_segment_distances_against_dense_sampling():
    from dronemule.planning.core.geometry import point_segment_distances

    rng = np.random.default_rng(11)
    a = rng.uniform(-50, 50, (40, 2))
    b = a + rng.uniform(-20, 20, (40, 2))
    b[:3] = a[:3]  # zero-length segments
    p = np.array([3.0, -7.0])
    t = np.linspace(0.0, 1.0, 20001)
    ref = np.array([np.min(np.hypot(*(ai + t[:, None] * (bi - ai) - p).T)) for ai, bi in zip(a, b)])
    got = point_segment_distances(p, a, b)
    assert np.all(got <= ref + 1e-12) and np.all(ref - got <= 1e-3)


# ------------------------------------------------------------------ lengths, spatial query
@pytest.mark.parametrize("seed", range(6))
def test_the_numpy_lengths_agree_with_the_numba_one_exactly(seed):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(int(rng.integers(2, 200)), 2)) * 10.0 ** rng.uniform(-3, 6)
    cum = g.cumulative_length(p)
    assert cum[0] == 0.0 and np.all(np.diff(cum) >= 0)
    assert cum[-1] == g.polyline_length(p) == g.path_length(np.ascontiguousarray(p), len(p) - 2)
    assert np.allclose(np.diff(cum), g.segment_lengths(p), rtol=1e-9, atol=1e-12 * cum[-1])
    assert g.polyline_length(p[:1]) == 0.0 and g.cumulative_length(p[:1]).tolist() == [0.0]


@pytest.mark.parametrize("seed", range(8))
def test_segment_disk_candidates_hold_every_reaching_pair(seed):
    from dronemule.planning.core.spatial import segment_disk_candidates

    rng = np.random.default_rng(seed)
    n, k = int(rng.integers(1, 120)), int(rng.integers(1, 40))
    c = rng.uniform(-50, 50, (n, 2))
    r = rng.uniform(0, 8, n) * (rng.random(n) < 0.9)
    a = rng.uniform(-60, 60, (k, 2))
    b = a + rng.normal(size=(k, 2)) * rng.choice([0.0, 1.0, 40.0], size=(k, 1))
    seg, disk = segment_disk_candidates(a, b, c, r)
    got = set(zip(seg.tolist(), disk.tolist()))
    assert len(got) == seg.size  # no duplicates
    assert np.all(np.diff(seg * n + disk) > 0)  # sorted by segment, then disk
    for i in range(k):
        for j in range(n):
            if g.seg_dist(*a[i], *b[i], *c[j]) <= r[j]:
                assert (i, j) in got


@pytest.mark.parametrize("seed", range(6))
def test_nearest_overlapping_is_each_disks_k_nearest_overlapping_ones(seed):
    from dronemule.planning.core.spatial import nearest_overlapping

    rng = np.random.default_rng(seed)
    n, k = int(rng.integers(1, 300)), int(rng.integers(1, 30))
    c = rng.uniform(-50, 50, (n, 2))
    r = rng.uniform(0.5, 15, n) * rng.choice([1.0, 3.0], n)
    indptr, idx = nearest_overlapping(c, r, k, block=int(rng.integers(1, 64)))
    assert indptr.shape == (n + 1,) and indptr[-1] == idx.size
    for i in range(n):
        d = np.hypot(*(c - c[i]).T)
        near = [j for j in np.lexsort((np.arange(n), d)) if j != i][:k]
        want = [int(j) for j in near if d[j] <= r[i] + r[j]]
        assert idx[indptr[i]: indptr[i + 1]].tolist() == want


def test_nearest_overlapping_memory_stays_linear_where_every_disk_overlaps():
    """4,000 disks that all overlap: all pairs within reach would be 16e6 (128 MB of keys
    alone); the k-nearest query holds a few MB."""
    import tracemalloc

    from dronemule.planning.core.spatial import nearest_overlapping

    rng = np.random.default_rng(3)
    n, k = 4000, 96
    c = rng.uniform(0, 10, (n, 2))
    r = np.full(n, 20.0)
    tracemalloc.start()
    indptr, idx = nearest_overlapping(c, r, k)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert idx.size == n * k and np.all(np.diff(indptr) == k)
    assert peak < 40e6, peak


@pytest.mark.parametrize("seed", range(6))
def test_segment_disk_candidates_on_grid_lines_steep_and_tangent_segments(seed):
    """Adversarial layouts for the grid walk: integer coordinates on cell boundaries,
    vertical, horizontal and nearly vertical segments, disks touching a segment exactly,
    far-off coordinates, segments that leave the disks' area."""
    from dronemule.planning.core.spatial import segment_disk_candidates

    rng = np.random.default_rng(100 + seed)
    off = rng.choice([0.0, 1e6, -3.7e7])
    n = 150
    c = rng.integers(0, 40, (n, 2)).astype(float) * 2.5
    r = rng.choice([0.5, 1.25, 2.5, 5.0], n)
    a = rng.integers(-10, 50, (60, 2)).astype(float) * 2.5
    b = a.copy()
    kind = rng.integers(0, 4, 60)
    b[kind == 0, 1] += rng.integers(1, 40, (kind == 0).sum()) * 2.5          # vertical
    b[kind == 1, 0] += rng.integers(1, 40, (kind == 1).sum()) * 2.5          # horizontal
    b[kind == 2] += np.c_[np.full((kind == 2).sum(), 1e-9), rng.uniform(20, 90, (kind == 2).sum())]
    b[kind == 3] = rng.uniform(-200, 300, ((kind == 3).sum(), 2))            # anything
    # disks touching segments exactly: centres at distance r from a segment end
    t = rng.integers(0, 60, 30)
    c[:30] = a[t] + np.c_[r[:30], np.zeros(30)]
    seg, disk = segment_disk_candidates(a + off, b + off, c + off, r)
    got = set(zip(seg.tolist(), disk.tolist()))
    for i in range(a.shape[0]):
        for j in range(n):
            if g.seg_dist(*a[i], *b[i], *c[j]) <= r[j]:
                assert (i, j) in got, (i, j)
