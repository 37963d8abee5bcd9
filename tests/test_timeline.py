"""Upload timeline of a fixed path: minimal holds against brute force, the independent check."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from dronemule.errors import InfeasibleError, InputError
from dronemule.energy.upload import upload_times
from dronemule.planning.core.costs import mission_energy
from dronemule.planning.uploads.timeline import (
    Timeline,
    in_range_intervals,
    schedule,
)
from dronemule.planning.uploads.timeline_check import (
    TimelineCheckError,
    check_or_raise,
    check_plan_dict,
    check_timeline,
)

SETTINGS = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow]}


# ----------------------------------------------------------------------------- references
def ref_intervals(path, c, r):
    """Arc-length intervals in the closed disk, by the quadratic formula on each segment."""
    path = np.asarray(path, float)
    out, s0 = [], 0.0
    for a, b in itertools.pairwise(path):
        d = b - a
        L = float(np.hypot(*d))
        if L == 0:
            continue
        # |a + t d - c|^2 = r^2, t in [0, 1]
        f = a - c
        qa, qb, qc = d @ d, 2 * f @ d, f @ f - r * r
        disc = qb * qb - 4 * qa * qc
        if disc >= 0:
            t0 = (-qb - math.sqrt(disc)) / (2 * qa)
            t1 = (-qb + math.sqrt(disc)) / (2 * qa)
            lo, hi = max(t0, 0.0), min(t1, 1.0)
            if lo <= hi:
                if out and abs(out[-1][1] - (s0 + lo * L)) < 1e-7:
                    out[-1][1] = s0 + hi * L
                else:
                    out.append([s0 + lo * L, s0 + hi * L])
        s0 += L
    return out


def brute_min_hold(path, centers, radii, T, V, K, given=None):
    """Least total hold over every arrangement of the windows into <= K chains, one LP each.

    Written independently of the scheduler: holds may sit at every vertex, every interval end
    point and the middle of every cell between them (more sites than the scheduler's), the
    times are written with explicit sums, and no arrangement is pruned (infeasible LPs fail).
    """
    path = np.asarray(path, float)
    seg = np.hypot(*np.diff(path, axis=0).T)
    sv = np.concatenate([[0.0], np.cumsum(seg)])
    iv = []
    for c, r in zip(centers, radii):
        comps = ref_intervals(path, np.asarray(c, float), r)
        assert len(comps) == 1, "brute force expects one pass through each disk"
        iv.append(comps[0])
    pts = sorted(set(sv.tolist()) | {x for ab in iv for x in ab})
    sites = sorted(set(pts) | {0.5 * (x + y) for x, y in itertools.pairwise(pts)})
    m, n = len(sites), len(centers)
    lb = np.zeros(m)
    if given is not None:
        for q, g in zip(sv, given):
            lb[sites.index(q)] += g
    need = [i for i in range(n) if T[i] > 0]
    nv = m + 2 * n  # h_j, a_i, b_i
    best = math.inf
    cost = np.concatenate([np.ones(m), np.zeros(2 * n)])
    for arrangement in _arrangements(need, K):
        rows, rhs = [], []
        for i in need:
            al, be = iv[i]
            row = np.zeros(nv)
            row[m + i] = -1
            row[:m] = [1.0 if x < al - 1e-12 else 0.0 for x in sites]
            rows.append(row)
            rhs.append(-al / V)
            row = np.zeros(nv)
            row[m + n + i] = 1
            row[:m] = [-1.0 if x <= be + 1e-12 else 0.0 for x in sites]
            rows.append(row)
            rhs.append(be / V)
            row = np.zeros(nv)
            row[m + i], row[m + n + i] = 1, -1
            rows.append(row)
            rhs.append(-T[i])
        for ch in arrangement:
            for x, y in itertools.pairwise(ch):
                row = np.zeros(nv)
                row[m + n + x], row[m + y] = 1, -1
                rows.append(row)
                rhs.append(0.0)
        bounds = [(lb[j], None) for j in range(m)] + [(None, None)] * (2 * n)
        res = linprog(cost, A_ub=np.array(rows) if rows else None,
                      b_ub=np.array(rhs) if rows else None, bounds=bounds, method="highs")
        if res.status == 0:
            best = min(best, float(res.fun))
    return best


def _arrangements(items, k):
    """Every way to put ``items`` into at most ``k`` unlabelled ordered chains."""
    def parts(rest, blocks):
        if not rest:
            yield [list(b) for b in blocks]
            return
        for b in blocks:
            b.append(rest[0])
            yield from parts(rest[1:], blocks)
            b.pop()
        if len(blocks) < k:
            blocks.append([rest[0]])
            yield from parts(rest[1:], blocks)
            blocks.pop()
    if not items:
        yield []
        return
    for part in parts(list(items), []):
        yield from itertools.product(*[list(itertools.permutations(b)) for b in part])


def assert_valid(tl: Timeline, centers, radii, T):
    probs = check_timeline(tl.path, tl.holds_s, tl.speed_mps, centers, radii, T, tl.windows,
                           tl.channels, tl.channel)
    assert probs == []


# ----------------------------------------------------------------------------- intervals
def test_intervals_match_quadratic_formula():
    rng = np.random.default_rng(3)
    path = rng.uniform(0, 1000, (7, 2))
    centers = rng.uniform(0, 1000, (30, 2))
    radii = rng.uniform(20, 300, 30)
    got = in_range_intervals(path, centers, radii)
    for c, r, g in zip(centers, radii, got):
        ref = ref_intervals(path, c, r)
        assert len(g) == len(ref)
        for (lo, hi), (rlo, rhi) in zip(g, ref):
            assert lo == pytest.approx(rlo, abs=1e-5) and hi == pytest.approx(rhi, abs=1e-5)


def test_intervals_vertex_inside_and_degenerate_path():
    # a vertex inside the disk joins the two segments' pieces into one interval
    iv = in_range_intervals([[-10, 0], [0, 0], [0, 10]], [[0, 0]], [3])[0]
    assert iv.shape == (1, 2) and iv[0] == pytest.approx([7, 13])
    # one-point path: in range at s = 0 or not at all
    assert in_range_intervals([[1, 1]], [[0, 0], [10, 0]], [2, 2])[0].tolist() == [[0, 0]]
    assert in_range_intervals([[1, 1]], [[0, 0], [10, 0]], [2, 2])[1].shape == (0, 2)
    # two passes through one disk
    iv = in_range_intervals([[-10, 0], [10, 0], [10, 1], [-10, 1]], [[0, 0]], [2])[0]
    assert iv.shape == (2, 2)


# ----------------------------------------------------------------------------- schedule
def test_no_upload_time_no_hold_and_same_path():
    path = [[0, 0], [300, 40], [600, 0]]
    centers = [[100, 10], [300, 100], [500, 0]]
    tl = schedule(path, centers, [50, 70, 40], 0.0, 10.0)
    assert tl.hold_total_s == 0 and np.array_equal(tl.path, np.asarray(path, float))
    assert np.all(tl.windows[:, 0] == tl.windows[:, 1])
    assert tl.duration_s == pytest.approx(tl.length_m / 10.0)
    assert_valid(tl, centers, [50, 70, 40], 0.0)


def test_tangent_touch_inserts_nearest_point():
    tl = schedule([[0, 0], [1000, 0]], [[400, 100]], [100], [3.0], 10.0)
    assert len(tl.path) == 3 and tl.inserted.tolist() == [False, True, False]
    assert tl.path[1] == pytest.approx([400, 0], abs=1e-6)
    assert tl.holds_s[1] == pytest.approx(3.0, abs=1e-3) and tl.hold_total_s <= 3.0
    assert_valid(tl, [[400, 100]], [100], [3.0])


def test_hold_at_an_existing_vertex_in_range():
    # the path turns inside the disk: the hold goes to that vertex, none is inserted
    path = [[0, 0], [500, 20], [1000, 0]]
    tl = schedule(path, [[500, 0]], [50], [30.0], 10.0)
    assert len(tl.path) == 3 and not tl.inserted.any() and tl.holds_s[1] > 0
    assert_valid(tl, [[500, 0]], [50], [30.0])


def test_turning_vertex_on_the_boundary_holds_there():
    # CETSP paths turn on region boundaries: the hold goes to that very vertex
    path = [[-10, 0], [0, 5], [10, 0]]
    for c, r in (([0.0, 10.0], 5.0), ([0.0, 10.0 + 4e-9], 5.0)):   # on it, within the slack
        d = float(np.hypot(*(np.asarray(path[1]) - c)))
        assert d <= r + 1e-9 * max(1, r)
        tl = schedule(path, [c], [r], [2.0], 1.0)
        assert not tl.inserted.any() and tl.holds_s[1] == pytest.approx(2.0, abs=1e-6)
        assert_valid(tl, [c], [r], [2.0])


def test_dense_cluster_needs_holds_one_and_three_channels():
    rng = np.random.default_rng(0)
    centers = 5000 + rng.uniform(-50, 50, (8, 2))
    radii = np.full(8, 500.0)
    path = [[0, 5000], [10000, 5000]]
    T = np.full(8, 13.8)                  # 4e6 bit at 289,557 bit/s
    V = 1000 / 60
    t1 = schedule(path, centers, radii, T, V, 1)
    t3 = schedule(path, centers, radii, T, V, 3)
    assert_valid(t1, centers, radii, T)
    assert_valid(t3, centers, radii, T)
    # 8 x 13.8 s cannot fit in the ~66 s spent in range on one channel, fits on three
    assert t1.hold_total_s >= t1.lower_bound_s - 1e-9 and t1.hold_total_s > 40
    assert t3.hold_total_s == pytest.approx(0.0, abs=1e-9)
    assert not t1.exact     # 8 windows: the heuristic (8! > EXACT_LIMIT)
    # no schedule can do with less than sum T - (time in the union of the ranges), and the
    # heuristic reaches that bound here (to 1%)
    lo = min(iv[0][0] for iv in in_range_intervals(path, centers, radii))
    hi = max(iv[0][1] for iv in in_range_intervals(path, centers, radii))
    bound = T.sum() - (hi - lo) / V
    assert t1.hold_total_s >= bound - 1e-9
    assert t1.hold_total_s <= 1.01 * bound


def _cases(draw, max_n):
    n = draw(st.integers(1, max_n))
    xs = sorted(draw(st.lists(st.floats(0, 1000), min_size=n, max_size=n)))
    path = [[-50.0, 0.0], [1050.0, 0.0]]
    if draw(st.booleans()):
        path.insert(1, [draw(st.floats(100, 900)), draw(st.floats(-60, 60))])
    centers = [[x, draw(st.floats(-40, 40))] for x in xs]
    radii = [draw(st.floats(45, 250)) for _ in xs]
    T = [draw(st.sampled_from([0.0, 1.0, 5.0, 20.0, 60.0])) for _ in xs]
    return path, centers, radii, T


@st.composite
def small_cases(draw):
    return _cases(draw, 4)


@settings(max_examples=25, **SETTINGS)
@given(case=small_cases(), K=st.sampled_from([1, 2, 3]))
def test_exact_against_brute_force(case, K):
    path, centers, radii, T = case
    assume(all(len(ref_intervals(np.asarray(path), np.asarray(c), r)) == 1
               for c, r in zip(centers, radii)))
    V = 10.0
    tl = schedule(path, centers, radii, T, V, K)
    assert tl.exact
    assert_valid(tl, centers, radii, T)
    ref = brute_min_hold(path, centers, radii, T, V, K)
    assert tl.hold_total_s == pytest.approx(ref, abs=1e-6)


def test_exact_five_windows_one_and_three_channels():
    rng = np.random.default_rng(7)
    for K in (1, 3):
        for _ in range(2):
            centers = np.column_stack([rng.uniform(300, 700, 5), rng.uniform(-30, 30, 5)])
            radii = rng.uniform(60, 200, 5)
            T = rng.choice([2.0, 10.0, 30.0], 5)
            path = [[0, 0], [1000, 0]]
            tl = schedule(path, centers, radii, T, 10.0, K)
            assert tl.exact
            assert_valid(tl, centers, radii, T)
            assert tl.hold_total_s == pytest.approx(
                brute_min_hold(path, centers, radii, T, 10.0, K), abs=1e-6)


def test_given_holds_are_kept_and_used():
    path = [[0, 0], [500, 0], [1000, 0]]
    centers, radii, T = [[500, 0], [520, 0]], [100, 100], [20.0, 20.0]
    given = [0.0, 8.0, 0.0]
    tl = schedule(path, centers, radii, T, 10.0, 1, holds_s=given)
    assert tl.holds_s[1] >= 8.0
    assert_valid(tl, centers, radii, T)
    ref = brute_min_hold(path, centers, radii, T, 10.0, 1, given=given)
    assert tl.hold_total_s == pytest.approx(ref, abs=1e-6)
    # the given 8 s count towards the 40 - 20 = 20 s needed (least hold without them is 20)
    assert tl.hold_total_s == pytest.approx(
        schedule(path, centers, radii, T, 10.0, 1).hold_total_s, abs=1e-6)


@st.composite
def larger_cases(draw):
    n = draw(st.integers(1, 14))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    pts = np.cumsum(rng.uniform(-300, 300, (draw(st.integers(2, 6)), 2)), axis=0)
    # sensors near the path (a random point on it plus an offset below the radius)
    k = rng.integers(0, len(pts) - 1, n)
    f = rng.uniform(0, 1, n)[:, None]
    on = pts[k] + f * (pts[k + 1] - pts[k])
    radii = rng.uniform(5, 150, n)
    ang = rng.uniform(0, 2 * np.pi, n)
    off = rng.uniform(0, 1, n) * radii
    centers = on + np.column_stack([np.cos(ang), np.sin(ang)]) * off[:, None]
    T = rng.choice([0.0, 0.5, 3.0, 15.0, 40.0], n)
    return pts, centers, radii, T


@settings(max_examples=40, **SETTINGS)
@given(case=larger_cases(), K=st.sampled_from([1, 2, 3]), V=st.sampled_from([5.0, 16.7]))
def test_properties(case, K, V):
    path, centers, radii, T = case
    tl = schedule(path, centers, radii, T, V, K)
    assert_valid(tl, centers, radii, T)
    assert tl.hold_total_s >= tl.lower_bound_s - 1e-9
    assert tl.length_m == pytest.approx(float(np.hypot(*np.diff(path, axis=0).T).sum()),
                                        rel=1e-12)
    assert tl.duration_s == pytest.approx(tl.length_m / V + tl.holds_s.sum(), rel=1e-12)
    # original vertices are kept, in order
    assert np.array_equal(tl.path[~tl.inserted], np.asarray(path, float))
    # more channels never need more hold (the exact minimum is monotone; the heuristic keeps
    # it here because the K-chain search starts from the same priority lists)
    if K < 3 and tl.exact:
        more = schedule(path, centers, radii, T, V, K + 1)
        if more.exact:
            assert more.hold_total_s <= tl.hold_total_s + 1e-9
    # tiny upload times: valid, and never more hold than the uploads themselves
    tiny = schedule(path, centers, radii, T * 1e-9, V, K)
    assert_valid(tiny, centers, radii, T * 1e-9)
    assert tiny.hold_total_s <= 1e-9 * T.sum() + 1e-15
    # no upload time: no hold, same path
    z = schedule(path, centers, radii, 0.0, V, K)
    assert z.hold_total_s == 0 and np.array_equal(z.path, np.asarray(path, float))
    # plan.json fields, read back as an outside checker would
    ids = [f"s{i}" for i in range(len(centers))]
    doc = tl.to_dict(ids)
    assert set(doc) == {"speed_mps", "channels", "holds_s", "schedule", "duration_s"}
    doc["path"] = tl.path.tolist()
    assert check_plan_dict(doc, centers, radii, T, ids) == []


def test_missed_sensor_and_bad_input():
    with pytest.raises(InfeasibleError):
        schedule([[0, 0], [10, 0]], [[5, 50]], [10], [1.0], 1.0)
    with pytest.raises(InputError):
        schedule([[0, 0], [10, 0]], [[5, 0]], [10], [1.0], 0.0)
    with pytest.raises(InputError):
        schedule([[0, 0], [10, 0]], [[5, 0]], [10], [1.0], 1.0, channels=0)
    with pytest.raises(InputError):
        schedule([[0, 0], [10, 0]], [[5, 0]], [10], [-1.0], 1.0)
    with pytest.raises(InputError):
        schedule([[0, 0], [10, 0]], [[5, 0]], [10], [math.nan], 1.0)
    with pytest.raises(InputError):
        upload_times([-1.0])


def test_served_at_start_and_end_hold_there():
    # the start and the end lie inside the disks, nothing else of the path does
    path = [[0, 0], [1000, 0]]
    centers, radii, T = [[-5, 0], [1005, 0]], [10, 10], [7.0, 9.0]
    tl = schedule(path, centers, radii, T, 10.0)
    assert_valid(tl, centers, radii, T)
    assert tl.holds_s[0] == pytest.approx(7.0 - 0.5, abs=1e-6)
    assert tl.holds_s[-1] == pytest.approx(9.0 - 0.5, abs=1e-6)


# ----------------------------------------------------------------------------- radio, energy
def test_upload_time_and_energy_numbers():
    assert upload_times([4e5])[0] == pytest.approx(1.3814, abs=1e-4)
    assert 4e5 / upload_times([4e5])[0] == pytest.approx(289_557, abs=1)
    from dronemule.energy import UavParams, propulsion_power, uav_energy

    e = mission_energy(30_000.0, 10.0, UavParams())
    assert e["hover"] == pytest.approx(1684.8, abs=0.1)   # 10 s at P(0) = 168.48 W
    assert e["hover"] == pytest.approx(10 * float(propulsion_power(0.0)))
    assert e["flight"] == pytest.approx(float(uav_energy(30_000.0)))
    assert e["total"] == pytest.approx(e["flight"] + e["hover"])
    rot = UavParams(model="rotary")
    e2 = mission_energy(1000.0, 0.0, rot, hover_power_w=100.0)
    assert e2["flight"] == pytest.approx(float(propulsion_power(rot.speed_mps)) * 1000 / rot.speed_mps)
    assert mission_energy(0.0, 2.0, UavParams(), hover_power_w=100.0)["hover"] == 200.0


# ----------------------------------------------------------------------------- the checker
@pytest.fixture()
def valid():
    path = [[0, 0], [1000, 0]]
    centers = [[300, 0], [320, 10], [700, 0], [710, 0]]
    radii = [100, 100, 80, 80]
    T = [5.0, 5.0, 4.0, 4.0]
    tl = schedule(path, centers, radii, T, 10.0, 1)
    assert_valid(tl, centers, radii, T)
    return tl, centers, radii, T


def _check(tl, centers, radii, T, windows=None, channels=None, channel=None, holds=None):
    return check_timeline(tl.path, tl.holds_s if holds is None else holds, tl.speed_mps,
                          centers, radii, T, tl.windows if windows is None else windows,
                          tl.channels if channels is None else channels,
                          tl.channel if channel is None else channel)


def test_checker_rejects_short_window(valid):
    tl, c, r, T = valid
    w = tl.windows.copy()
    w[2, 1] = w[2, 0] + T[2] * (1 - 1e-6)
    probs = _check(tl, c, r, T, windows=w)
    assert len(probs) == 1 and "sensor '2'" in probs[0] and "shorter" in probs[0]
    with pytest.raises(TimelineCheckError, match="sensor '2'"):
        check_or_raise(tl.path, tl.holds_s, tl.speed_mps, c, r, T, w, 1, tl.channel)


def test_checker_rejects_out_of_range_window(valid):
    tl, c, r, T = valid
    w = tl.windows.copy()
    w[0] += 30.0      # 300 m later: the UAV is beyond sensor 0's 100 m
    probs = _check(tl, c, r, T, windows=w)
    assert any("sensor '0'" in p and "beyond" in p for p in probs)
    # an in-range window shifted by a hair out of the disk is caught at its end points
    w = tl.windows.copy()
    t_leave = (300 + 100) / 10.0
    w[0] = [t_leave - T[0] + 1e-3, t_leave + 1e-3]
    assert any("sensor '0'" in p and "beyond" in p for p in _check(tl, c, r, T, windows=w))


def test_checker_rejects_too_many_overlapping_windows(valid):
    tl, c, r, T = valid
    w = tl.windows.copy()
    w[0] = w[1] = [27.0, 32.0]   # sensors 0 and 1 at the same time (both in range), one channel
    assert not any("beyond" in p for p in _check(tl, c, r, T, windows=w))
    probs = _check(tl, c, r, T, windows=w, channel=np.zeros(4, int))
    assert any("2 windows overlap" in p for p in probs)
    assert any("overlap on channel 0" in p for p in probs)
    # with two channels and the windows on different channels it is fine
    assert _check(tl, c, r, T, windows=w, channels=2, channel=[0, 1, 0, 0]) == []
    # touching windows do not overlap
    w = tl.windows.copy()
    w[1] = [w[0, 1], w[0, 1] + T[1]]
    assert not any("overlap" in p for p in _check(tl, c, r, T, windows=w))


def test_checker_rejects_removed_hold():
    path = [[0, 0], [1000, 0]]
    c, r, T = [[500, 0]], [50], [30.0]
    tl = schedule(path, c, r, T, 10.0)
    assert tl.hold_total_s > 0
    assert _check(tl, c, r, T) == []
    probs = _check(tl, c, r, T, holds=np.zeros(len(tl.path)))
    assert probs and "sensor '0'" in probs[0]


def test_heuristic_against_exact_on_small_groups(monkeypatch):
    """The list-scheduling + local-search path, forced on groups small enough to enumerate."""
    from dronemule.planning.uploads import timeline as tmod

    rng = np.random.default_rng(11)
    same = 0
    cases = 30
    for _ in range(cases):
        n = int(rng.integers(3, 6))
        K = int(rng.choice([1, 2, 3]))
        xs = np.sort(rng.uniform(0, 1000, n))
        c = np.column_stack([xs, rng.uniform(-40, 40, n)])
        r = rng.uniform(45, 250, n)
        T = rng.choice([1.0, 5.0, 20.0, 60.0], n)
        path = [[-50, 0], [1050, 0]]
        ex = schedule(path, c, r, T, 10.0, K)
        monkeypatch.setattr(tmod, "EXACT_LIMIT", 0)
        h = schedule(path, c, r, T, 10.0, K)
        monkeypatch.setattr(tmod, "EXACT_LIMIT", 5040)
        assert_valid(h, c, r, T)
        assert h.hold_total_s >= ex.hold_total_s - 1e-9
        same += h.hold_total_s <= ex.hold_total_s + 1e-9
    assert same >= 0.9 * cases


def test_one_point_path_and_repeated_vertices():
    # a closed tour with nothing to fly: both uploads happen while hovering at the depot
    c, r, T = [[1, 0], [0, 1]], [2, 2], [3.0, 1.0]
    tl = schedule([[0, 0]], c, r, T, 1.0, 1)
    assert tl.holds_s.tolist() == [4.0] and tl.duration_s == 4.0
    assert_valid(tl, c, r, T)
    tl = schedule([[0, 0]], c, r, T, 1.0, 2)
    assert tl.holds_s.tolist() == [3.0]
    assert_valid(tl, c, r, T)
    # a zero-length segment: the hold goes to the first of the repeated vertices
    tl = schedule([[0, 0], [0, 0], [5, 0]], [[0, 0]], [1], [3.0], 1.0)
    assert tl.holds_s == pytest.approx([2.0, 0.0, 0.0], abs=1e-8)   # 1 m at 1 m/s flown in range
    assert_valid(tl, [[0, 0]], [1], [3.0])


def test_near_miss_the_planners_accept_is_scheduled():
    # UTM-sized coordinates and a pass-over sensor (rho = 0): the planners' final check
    # accepts 64 ulps of the coordinates; so must the scheduler, and the checker after it
    x0, y0 = 500_000.0, 5_000_000.0
    path = [[x0 - 100, y0], [x0 + 100, y0]]
    c = [[x0, y0 + 32 * 2.0 ** -52 * y0]]           # 32 ulps of 5e6 m = 3.6e-8 m off the path
    tl = schedule(path, c, [0.0], [2.0], 10.0)
    assert tl.hold_total_s == pytest.approx(2.0, abs=1e-6)
    assert_valid(tl, c, [0.0], [2.0])
