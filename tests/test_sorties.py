"""Sorties with returns to base and a fleet, checked independently.

The checker below recomputes every sortie from its path, holds and windows with numpy only:
it starts and ends at a base, its energy ``c L - c0 + P_hover sum(holds)`` (c = E_max / D_max,
the reference hover power) is within the budget, each window is long enough, inside the
sortie and in range at sampled instants of the re-simulated flight, at most K windows overlap,
and every sensor is collected in exactly one sortie. Coverage of the path is also checked with
shapely (tests/checks.py).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from checks import reaches_all
from dronemule import InfeasibleError, MaxIterations, Problem, solve
from dronemule.energy.model import UavParams
from dronemule.planning.sorties import fleet, split
from dronemule.planning.sorties.sortie_search import check_reachable, plan_sorties

C_J_PER_M = 213_444.0 / 30_000.0      # linear UAV model, defaults of the reference note
P_HOVER = 168.5                       # reference hover power (W), passed explicitly
V = 60.0 / 3.6
UAV = UavParams()                     # the model the planners price with


def _position(path, holds, t, speed=V):
    """Position at time ``t`` of a UAV flying ``path`` at V with ``holds`` (re-simulation)."""
    p = np.asarray(path, float)
    for i in range(len(p)):
        if t <= holds[i]:
            return p[i]
        t -= holds[i]
        if i + 1 == len(p):
            return p[i]
        seg = float(np.hypot(*(p[i + 1] - p[i])))
        if t <= seg / speed:
            return p[i] + (p[i + 1] - p[i]) * (t * speed / seg if seg > 0 else 0.0)
        t -= seg / speed
    return p[-1]


def check_plan(d, problem, budget, upload, channels, bases, c_j_per_m=C_J_PER_M,
               p_hover=P_HOVER, speed=V):
    """Independent check of plan.json's ``sorties`` (see the module docstring)."""
    ids = list(problem.ids)
    rho = problem.radii
    bases = np.asarray(bases, float)
    seen = []
    for s in d["sorties"]:
        path = np.asarray(s["path"], float)
        holds = np.asarray(s["holds_s"], float)
        assert holds.shape == (len(path),) and np.all(holds >= 0)
        for end in (path[0], path[-1]):
            assert np.min(np.hypot(*(bases - end).T)) <= 1e-6, "a sortie must start/end at a base"
        assert np.allclose(path[0], s["base_start"]) and np.allclose(path[-1], s["base_end"])
        length = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
        energy = c_j_per_m * length + p_hover * float(holds.sum())
        assert energy <= budget * (1 + 1e-12), f"sortie over budget: {energy} > {budget}"
        assert math.isclose(energy, s["energy_j"]["total"], rel_tol=1e-9)
        dur = length / speed + float(holds.sum())
        assert math.isclose(dur, s["duration_s"], rel_tol=1e-9, abs_tol=1e-9)
        mine = [ids.index(x) for x in s["sensors"]]
        assert np.all(reaches_all(path, problem.centers[mine], rho[mine]))
        wins = []
        for w in s["schedule"]:
            n = ids.index(w["id"])
            t0, t1 = w["t_start_s"], w["t_end_s"]
            assert t1 - t0 >= upload[n] - 1e-9 and t0 >= -1e-9 and t1 <= dur + 1e-6
            for t in np.linspace(t0, t1, 9):
                q = _position(path, holds, t, speed)
                assert np.hypot(*(q - problem.centers[n])) <= rho[n] * (1 + 1e-7) + 1e-6
            wins.append((t0, t1))
        assert sorted(w["id"] for w in s["schedule"]) == sorted(s["sensors"])
        ev = sorted([(a, 1) for a, b in wins if b > a] + [(b, -1) for a, b in wins if b > a])
        load = 0
        for _, e in ev:   # ends sort before starts at equal times: half-open windows
            load += e
            assert load <= channels
        seen += s["sensors"]
    assert sorted(seen) == sorted(ids), "every sensor exactly once"
    # the UAVs' timelines: sorties of one UAV do not overlap
    by_uav = {}
    for s in d["sorties"]:
        by_uav.setdefault(s["uav"], []).append(s)
    for ss in by_uav.values():
        ss.sort(key=lambda s: s["t_takeoff_s"])
        for a, b in zip(ss[:-1], ss[1:]):
            assert b["t_takeoff_s"] >= a["t_takeoff_s"] + a["duration_s"] - 1e-9
            assert np.allclose(a["base_end"], b["base_start"]), "a UAV leaves where it landed"
    land = max(s["t_takeoff_s"] + s["duration_s"] for s in d["sorties"])
    assert math.isclose(land, d["makespan_s"], rel_tol=1e-9)
    assert math.isclose(sum(s["energy_j"]["total"] for s in d["sorties"]), d["energy_j_total"],
                        rel_tol=1e-9)
    return d


def _deployment(n, size, seed, r=200.0, start=None):
    rng = np.random.default_rng(seed)
    c = rng.uniform(0, size, (n, 2))
    st = (size / 2, size / 2) if start is None else start
    return Problem.from_points(c, r, start=st)


# --------------------------------------------------------------------------- plans
def test_fits_in_one_flight_is_the_single_plan():
    p = _deployment(12, 3000.0, 1)
    single = solve(p, "best", stop=MaxIterations(60), seed=3)
    plan = plan_sorties(p, uav=UAV, budget_j=213_444.0, stop=MaxIterations(60), seed=3,
                        hover_power_w=P_HOVER)
    assert plan.single and plan.n_sorties == 1
    assert np.array_equal(plan.sorties[0].path, single.path)
    d = check_plan(plan.to_dict(p.ids), p, 213_444.0, np.zeros(p.n), 1, plan.bases)
    assert d["single_sortie"] and d["n_sorties"] == 1


def test_three_or_more_sorties_with_uploads():
    p = _deployment(45, 14_000.0, 2)
    budget = 0.8 * 213_444.0
    up = np.full(p.n, 1.381)
    plan = plan_sorties(p, uav=UAV, budget_j=budget, upload_s=up, stop=MaxIterations(80), seed=0,
                        hover_power_w=P_HOVER, max_rounds=2)
    base = plan_sorties(p, uav=UAV, budget_j=budget, upload_s=up, stop=MaxIterations(80), seed=0,
                        hover_power_w=P_HOVER, improve=False)
    assert plan.n_sorties >= 3 and not plan.single
    for pl in (plan, base):
        check_plan(pl.to_dict(p.ids), p, budget, up, 1, pl.bases)
    assert (plan.n_sorties, plan.total_energy_j) <= (base.n_sorties, base.total_energy_j * 1.0)
    # the reference: no split can use less than the single tour's energy in fewer sorties
    assert plan.stats["sorties_ref"] == math.ceil(plan.stats["e_single_j"] / budget)
    assert plan.n_sorties >= plan.stats["sorties_ref"]


def test_two_bases_and_two_channels():
    rng = np.random.default_rng(5)
    c = np.column_stack([rng.uniform(0, 22_000, 40), rng.uniform(0, 3000, 40)])
    p = Problem.from_points(c, 300.0, start=(0, 1500))
    bases = np.array([[0.0, 1500.0], [22_000.0, 1500.0]])
    up = rng.uniform(0.5, 6.0, p.n)
    budget = 0.8 * 213_444.0
    plan = plan_sorties(p, uav=UAV, budget_j=budget, bases=bases, upload_s=up, channels=2,
                        stop=MaxIterations(60), seed=1, hover_power_w=P_HOVER, max_rounds=2)
    check_plan(plan.to_dict(p.ids), p, budget, up, 2, bases)
    used = {s.base_start for s in plan.sorties} | {s.base_end for s in plan.sorties}
    assert used == {0, 1}, "sensors near each end are served from that end"


def test_unreachable_sensor_names_it():
    rng = np.random.default_rng(0)
    c = np.vstack([rng.uniform(0, 2000, (6, 2)), [[40_000.0, 0.0]]])
    p = Problem.from_points(c, 200.0, start=(0, 0), ids=[f"s{i}" for i in range(7)])
    with pytest.raises(InfeasibleError) as e:
        plan_sorties(p, uav=UAV, budget_j=170_000.0, stop=MaxIterations(10),
                     solve_fn=lambda *a, **k: pytest.fail("searched before the check"))
    msg = str(e.value)
    assert "s6" in msg and "170000" in msg and "\n" not in msg
    need = C_J_PER_M * 2 * (40_000.0 - 200.0)
    assert f"{need:.0f}" in msg
    with pytest.raises(InfeasibleError, match="s6"):
        check_reachable(p, 170_000.0, uav=UAV)
    check_reachable(p, 1.01 * need, uav=UAV)     # just enough for the far sensor: no error


def test_a_sensor_only_a_ferry_reaches_is_planned_not_refused():
    """Base A serves a sensor west of it; a sensor north of base B is in reach of a round trip
    from B only, and the one sortie of A cannot end at B: one UAV ferries A -> B (a flight
    that collects nothing) and collects it from there, where it was refused as unreachable."""
    c = np.array([[-8000.0, 0.0], [20000.0, 9000.0]])
    p = Problem.from_points(c, np.full(2, 1500.0), start=(0.0, 0.0), ids=["west", "north"])
    bases = np.array([[0.0, 0.0], [20000.0, 0.0]])
    budget = 25_000 * C_J_PER_M    # a 20 km ferry fits, A -> north -> B (about 28 km) not
    for uavs in (1, 2):
        plan = plan_sorties(p, uav=UAV, budget_j=budget, bases=bases, uavs=uavs,
                            stop=MaxIterations(20), seed=0, hover_power_w=P_HOVER)
        d = check_plan(plan.to_dict(p.ids), p, budget, np.zeros(p.n), 1, plan.bases)
        ferries = [s for s in d["sorties"] if not s["sensors"]]
        # (two UAVs need none: the second one starts at B)
        assert len(ferries) == (1 if uavs == 1 else 0)
        for s in ferries:
            assert s["schedule"] == [] and len(s["path"]) == 2
            assert s["base_start"] != s["base_end"]
            assert math.isclose(s["length_m"], 20000.0, rel_tol=1e-12)
        north = [s for s in d["sorties"] if s["sensors"] == ["north"]]
        assert north and north[0]["base_start"] == north[0]["base_end"] == [20000.0, 0.0]


def test_fleet_makespan_not_worse_than_one_uav():
    p = _deployment(40, 12_000.0, 7)
    budget = 0.5 * 213_444.0
    one = plan_sorties(p, uav=UAV, budget_j=budget, stop=MaxIterations(40), seed=0, objective="time",
                       swap_s=120.0, max_rounds=1, hover_power_w=P_HOVER)
    d1 = check_plan(one.to_dict(p.ids), p, budget, np.zeros(p.n), 1, one.bases)
    for m in (2, 4):
        fl = plan_sorties(p, uav=UAV, budget_j=budget, stop=MaxIterations(40), seed=0, uavs=m,
                          objective="time", swap_s=120.0, max_rounds=1,
                          hover_power_w=P_HOVER)
        d = check_plan(fl.to_dict(p.ids), p, budget, np.zeros(p.n), 1, fl.bases)
        assert d["makespan_s"] <= d1["makespan_s"]
        assert len({s["uav"] for s in d["sorties"]}) <= m
    assert fl.makespan_s < one.makespan_s / 2, "four UAVs should at least halve the time"


def test_deterministic_with_seed_and_iterations():
    p = _deployment(30, 12_000.0, 11)
    kw = dict(uav=UAV, budget_j=0.6 * 213_444.0, upload_s=1.0, stop=MaxIterations(40), seed=4, uavs=2,
              max_rounds=2, hover_power_w=P_HOVER)
    a = plan_sorties(p, **kw).to_dict(p.ids)
    b = plan_sorties(p, **kw).to_dict(p.ids)
    assert a == b


# --------------------------------------------------------------------------- the DPs
def _random_input(n, nb, seed):
    rng = np.random.default_rng(seed)
    q = np.cumsum(rng.uniform(-800, 1500, (n, 2)), axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(q, axis=0).T))])
    bases = rng.uniform(q.min(), q.max(), (nb, 2))
    hv = rng.uniform(0, 5, n)
    ex = rng.uniform(0, 2, n)
    d = np.hypot(q[:, None, 0] - bases[None, :, 0], q[:, None, 1] - bases[None, :, 1])
    se = 7.0 * (d[:, :, None] + d[:, None, :]) + 168.5 * (hv + ex)[:, None, None]
    st = (d[:, :, None] + d[:, None, :]) / V + (hv + ex)[:, None, None]
    budget = 7.0 * 0.5 * (s[-1] + d.max())
    return split.SplitInput(q, s, hv, ex, bases, 7.0, 0.0, 168.5, V, budget, se, st, n), d


def _brute_cost(inp, d, k, l, bs, be):
    """The sortie cost written out again (not the kernel)."""
    if k == l:
        return inp.single_e[k, bs, be], inp.single_t[k, bs, be]
    length = d[k, bs] + inp.s[l] - inp.s[k] + d[l, be]
    hold = float(inp.h[l + 1] - inp.h[k]) + inp.ex[l]
    return 7.0 * length + 168.5 * hold, length / V + hold


def _all_splits(n):
    for cuts in itertools.product([0, 1], repeat=n - 1):
        pieces, k = [], 0
        for i, cut in enumerate(cuts):
            if cut:
                pieces.append((k, i))
                k = i + 1
        pieces.append((k, n - 1))
        yield pieces


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_split_energy_is_optimal(seed):
    inp, d = _random_input(8, 2, seed)
    best = None
    for pieces in _all_splits(inp.n):
        for bl in itertools.product(range(2), repeat=len(pieces) + 1):
            costs = [_brute_cost(inp, d, k, l, bl[i], bl[i + 1])[0]
                     for i, (k, l) in enumerate(pieces)]
            if all(e <= inp.budget or k == l for e, (k, l) in zip(costs, pieces)):
                key = (len(pieces), sum(costs))
                best = key if best is None or key < best else best
    sp = split.split_energy(inp)
    got = (len(sp), sum(_brute_cost(inp, d, k, l, bs, be)[0] for k, l, bs, be, _ in sp))
    assert [k for k, *_ in sp][0] == 0 and sp[-1][1] == inp.n - 1
    assert all(b[0] == a[1] + 1 and b[2] == a[3] for a, b in zip(sp[:-1], sp[1:]))
    assert got[0] == best[0] and got[1] == pytest.approx(best[1], rel=1e-12)


@pytest.mark.parametrize("seed", [0, 3])
def test_makespan_split_against_brute_force(seed):
    inp, d = _random_input(7, 1, seed)
    swap, m = 60.0, 2
    best = math.inf
    for pieces in _all_splits(inp.n):
        ts = [_brute_cost(inp, d, k, l, 0, 0) for k, l in pieces]
        if any(e > inp.budget and k != l for (e, _), (k, l) in zip(ts, pieces)):
            continue
        for cut in range(1, len(pieces) + 1):   # contiguous chains of the two UAVs
            a = [t for _, t in ts[:cut]]
            b = [t for _, t in ts[cut:]]
            span = max(sum(a) + swap * (len(a) - 1), sum(b) + swap * max(0, len(b) - 1))
            best = min(best, span)
    t_hi = sum(t for _, t in (_brute_cost(inp, d, k, k, 0, 0) for k in range(inp.n))) \
        + swap * inp.n
    tmax, sp = split.min_makespan_split(inp, m, swap, t_hi, rel_tol=1e-6)
    chains = {}
    for k, l, bs, be, ch in sp:
        chains.setdefault(ch, []).append(_brute_cost(inp, d, k, l, bs, be)[1])
    span = max(sum(v) + swap * (len(v) - 1) for v in chains.values())
    assert len(chains) <= m and span <= tmax + 1e-6
    assert span <= best * (1 + 1e-5)


def test_fleet_assignment_against_brute_force():
    rng = np.random.default_rng(3)
    for _ in range(5):
        dur = rng.uniform(100, 2000, 7)
        zeros = np.zeros(7, int)
        g = fleet.assign(dur, zeros, zeros, 2, 50.0)
        assert sorted(sum(g, [])) == list(range(7))
        got = max(sum(dur[x]) + 50.0 * (len(x) - 1) for x in g if x)
        best = min(max(sum(dur[list(a)]) + 50.0 * max(0, len(a) - 1),
                       sum(dur[[j for j in range(7) if j not in a]])
                       + 50.0 * max(0, 6 - len(a)))
                   for r in range(8) for a in itertools.combinations(range(7), r))
        assert got <= best * 4 / 3 + 1e-9      # LPT's guarantee; local search only helps
    # two bases: every UAV's sequence stays connected
    bs, be = np.array([0, 1, 1, 0, 0, 1]), np.array([1, 1, 0, 0, 1, 1])
    g = fleet.assign(rng.uniform(100, 900, 6), bs, be, 3, 30.0)
    for seq in g:
        assert fleet.valid(seq, bs, be)


def test_fleet_chain_with_breaks_and_one_uav_refusal():
    # two chains (0 -> 1 -> 0 and 1 -> 1) that only a cut between them makes valid
    bs, be = np.array([0, 1, 1, 1]), np.array([1, 0, 1, 1])
    dur = np.array([500.0, 400.0, 300.0, 700.0])
    g = fleet.assign(dur, bs, be, 2, 10.0)
    assert sorted(sum(g, [])) == [0, 1, 2, 3]
    assert all(fleet.valid(x, bs, be) for x in g)
    with pytest.raises(ValueError):     # closed sorties at two bases: one UAV cannot
        fleet.assign([100.0, 200.0], [0, 1], [0, 1], 1, 10.0)
