"""Upload-aware planning: least mission energy among ideal, shrunk and mixed candidates."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dronemule.energy.model import UavParams
from dronemule.errors import InputError
from dronemule.energy.upload import upload_times
from dronemule.planning.core.costs import mission_energy
from dronemule.planning.uploads.timeline_check import check_timeline
from dronemule.planning.core.problem import Problem
from dronemule.planning.flight.solve import solve
from dronemule.planning.uploads.upload_aware import (
    plan_upload_aware,
    shrink_depths,
    shrunk_problem,
)

V = 1000 / 60
UAV = UavParams()


def exact(p):
    return solve(p, "exact")


def deployment(seed, n=10, cluster=0, rng_m=300.0, side=6000.0, altitude=0.0):
    rng = np.random.default_rng(seed)
    c = rng.uniform(0, side, (n, 2))
    if cluster:
        c = np.vstack([c, rng.uniform(0.3, 0.7, 2) * side + rng.uniform(-50, 50, (cluster, 2))])
    return Problem.from_points(c, rng_m, (0, side / 2), (side, side / 2), altitude=altitude)


def independent_ok(problem, cand, T):
    tl = cand.timeline
    assert np.allclose(tl.path[0], problem.start) and np.allclose(tl.path[-1], problem.end)
    return check_timeline(tl.path, tl.holds_s, tl.speed_mps, problem.centers, problem.radii,
                          T, tl.windows, tl.channels, tl.channel) == []


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), bits=st.sampled_from([4e5, 4e6, 4e7]),
       K=st.sampled_from([1, 3]), cluster=st.sampled_from([0, 8]))
def test_never_worse_than_ideal_or_shrink(seed, bits, K, cluster):
    pr = deployment(seed, n=8, cluster=cluster)
    T = upload_times(np.full(pr.n, bits))
    plan = plan_upload_aware(pr, exact, T, V, channels=K, uav=UAV)
    names = [c.name for c in plan.candidates]
    assert names[:2] == ["ideal", "shrink"]
    # chord depths differ from the full shrink unless every region is smaller than V T / 2
    full = shrink_depths(pr.radii, T, V, "full")
    assert ("chord" in names) == (not np.array_equal(full, shrink_depths(pr.radii, T, V, "chord")))
    for cand in plan.candidates:
        assert independent_ok(pr, cand, T)
        # energies recomputed from the timeline with the UAV model
        e = mission_energy(cand.timeline.length_m, cand.timeline.hold_total_s, UAV)
        assert cand.energy_j == pytest.approx(e)
    best = plan.best.energy_j["total"]
    assert best <= plan.by_name("ideal").energy_j["total"] + 1e-9
    assert best <= plan.by_name("shrink").energy_j["total"] + 1e-9
    assert best == pytest.approx(min(c.energy_j["total"] for c in plan.candidates), rel=1e-9)
    rep = plan.report()
    assert sum(r["best"] for r in rep) == 1


def test_tiny_data_no_holds_and_ideal_length():
    pr = deployment(4, n=12, cluster=8)
    T = upload_times(np.full(pr.n, 1.0))          # one bit: 3.5 us
    plan = plan_upload_aware(pr, exact, T, V, channels=1, uav=UAV)
    ideal = plan.by_name("ideal")
    assert plan.best.timeline.hold_total_s == 0.0
    # the region shrink is V T / 2 = 29 um per sensor: the length moves by at most V T each
    assert abs(plan.best.timeline.length_m - ideal.timeline.length_m) <= V * T.sum() + 1e-6
    assert independent_ok(pr, plan.best, T)


def test_shrink_pays_where_sensors_are_alone():
    # isolated sensors, a crossing chord is cheaper than hovering (118.6 W vs 168.5 W)
    pr = deployment(2, n=10, rng_m=400.0)
    T = upload_times(np.full(pr.n, 4e6))
    plan = plan_upload_aware(pr, exact, T, V, uav=UAV)
    ideal = plan.by_name("ideal")
    assert ideal.timeline.hold_total_s > 0
    assert plan.best.energy_j["total"] < ideal.energy_j["total"]
    assert plan.best.timeline.hold_total_s < ideal.timeline.hold_total_s


def test_shrunk_problem_radii_and_what_solve_fn_sees():
    pr = deployment(5, n=6, rng_m=500.0, altitude=100.0)
    T = np.array([0.0, 1.0, 10.0, 30.0, 60.0, 100.0])
    mask = np.array([True, True, True, False, True, True])
    sp = shrunk_problem(pr, T, V, mask)
    want = np.where(mask, np.maximum(pr.radii - V * T / 2, 0.0), pr.radii)
    assert sp.radii == pytest.approx(want, abs=1e-9)
    assert sp.altitude == pr.altitude and np.array_equal(sp.centers, pr.centers)
    seen = []

    def spy(p):
        seen.append(np.array(p.radii))
        return solve(p, "exact")

    plan = plan_upload_aware(pr, spy, T, V, rounds=0, uav=UAV)
    assert seen[0] == pytest.approx(pr.radii)                            # (a) ideal
    assert seen[1] == pytest.approx(np.where(T > 0, np.maximum(pr.radii - V * T / 2, 0),
                                             pr.radii), abs=1e-9)         # (b) shrink
    chord = np.sqrt(np.maximum(pr.radii ** 2 - (V * T / 2) ** 2, 0))
    assert seen[2] == pytest.approx(np.where(T > 0, chord, pr.radii), abs=1e-9)  # chord
    # a straight pass tangent to the chord-shrunk disk is in range for exactly V T
    for i in np.flatnonzero((T > 0) & (chord > 0)):
        half = np.sqrt(pr.radii[i] ** 2 - chord[i] ** 2)
        assert 2 * half == pytest.approx(V * T[i], rel=1e-9)
    assert len(seen) == len(plan.candidates)
    assert [c.name for c in plan.candidates][:3] == ["ideal", "shrink", "chord"]


def test_ideal_result_reused_and_bad_input():
    pr = deployment(6, n=5)
    T = upload_times(np.full(pr.n, 4e5))
    calls = []

    def counting(p):
        calls.append(1)
        return exact(p)

    res = exact(pr)
    plan = plan_upload_aware(pr, counting, T, V, ideal=res, rounds=0, uav=UAV)
    assert plan.by_name("ideal").result is res
    assert len(calls) == len(plan.candidates) - 1
    with pytest.raises(InputError):
        plan_upload_aware(pr, exact, T, 0.0, uav=UAV)
    with pytest.raises(InputError):
        plan_upload_aware(pr, exact, T, V, channels=0, uav=UAV)
    with pytest.raises(InputError):
        plan_upload_aware(pr, exact, -T, V, uav=UAV)


def test_no_upload_time_is_the_ideal_plan():
    pr = deployment(8, n=6)
    plan = plan_upload_aware(pr, exact, 0.0, V, channels=2, uav=UAV)
    assert [c.name for c in plan.candidates] == ["ideal"]
    assert plan.by_name("shrink") is plan.by_name("ideal") is plan.best
    assert plan.best.timeline.hold_total_s == 0
    assert np.array_equal(plan.best.timeline.path, exact(pr).path)
