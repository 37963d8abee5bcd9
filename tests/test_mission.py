"""The library mission: the README's Python snippet, the CLI's files byte for byte, the
checks and annotations of Mission.from_result, the solve budget API and range_planner."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import warnings

import numpy as np
import pytest
from checks import polyline_length, reaches_all
from test_geo_cli import geojson_deployment

from dronemule import (InfeasibleError, InputError, MaxIterations, MaxRuntime, Mission,
                       MultipleCriteria, Problem, Result, SolveStats,
                       PlanOptions, load_deployment, solve)
from dronemule.cli import main

START, END = (-38.15, 144.30), (-38.10, 144.42)
TEXT_EXPORTS = ("plan.plan", "plan.waypoints", "plan.kml", "plan.geojson", "plan.csv")


@pytest.fixture(scope="module")
def farm(tmp_path_factory):
    f = tmp_path_factory.mktemp("farm") / "farm.geojson"
    geojson_deployment(f, n=10, seed=4)
    return f


def _timeless(doc: dict) -> dict:
    """The plan document without wall-clock measurements (the only run-to-run difference)."""
    st = doc["stats"]
    st["seconds"] = 0.0
    if "order_seconds" in st:
        st["order_seconds"] = 0.0
    if "history" in st:
        st["history"] = [[0.0, h[1]] for h in st["history"]]
    return doc


def test_readme_snippet_runs_as_written(farm, tmp_path):
    out = tmp_path / "out"
    # --- the README's snippet, with the test's file and folder
    from dronemule import load_deployment, solve, Mission, MaxRuntime
    dep = load_deployment(farm, range_m=600, altitude=60,
                          start=(-38.15, 144.30), end=(-38.10, 144.42))
    res = solve(dep.problem, "best", stop=MaxRuntime(5), seed=1)
    mission = Mission.from_result(res, dep)
    doc = mission.to_dict()
    mission.write(out, formats=["plan", "waypoints", "kml", "geojson", "csv"])
    # ---
    for name in ("plan.json", "plan.png", "plan.html") + TEXT_EXPORTS:
        assert (out / name).stat().st_size > 0, name
    assert json.loads((out / "plan.json").read_text()) == doc
    assert doc["method"] == "best" and doc["feasible"] and doc["geodesic_check"]["ok"]
    assert doc["parameters"]["time_limit_s"] == 5 and doc["parameters"]["seed"] == 1
    path = np.asarray(doc["path"])
    centers = np.array([[s["x"], s["y"]] for s in doc["sensors"]])
    assert reaches_all(path, centers, dep.problem.radii).all()
    assert doc["length_m"] == pytest.approx(polyline_length(path), rel=1e-12)


@pytest.mark.timeout(600)
def test_api_writes_the_cli_files(farm, tmp_path, capsys):
    cli_out, api_out = tmp_path / "cli", tmp_path / "api"
    code = main(["plan", str(farm), "--range", "600", "--altitude", "60", "--start",
                 "-38.15,144.30", "--end", "-38.10,144.42", "--max-iterations", "40",
                 "--seed", "1", "--export", "all", "-q", "--ideal-upload", "--margin", "0",
                 "--battery-j", "1e9",    # one flight, as the API's Mission.from_result
                 "--output", str(cli_out)])
    _, err = capsys.readouterr()
    assert code == 0, err
    # the A1 plan (--ideal-upload) is Mission.from_result(...) without a schedule; the
    # upload-aware default against the API: tests/test_upload_cli.py
    dep = load_deployment(farm, range_m=600, altitude=60, start=START, end=END)
    res = solve(dep.problem, "best", stop=MaxIterations(40), seed=1)
    # plan_mission records the options it planned with (a re-plan reads them back)
    opts = PlanOptions(seed=1, ideal_upload=True, margin_m=0.0, battery_j=1e9).to_dict()
    written = Mission.from_result(res, dep, parameters={"options": opts}).write(
        api_out, formats="all")
    assert [p.name for p in written] == ["plan.json", "plan.png", *TEXT_EXPORTS, "plan.html"]
    names = sorted(p.name for p in cli_out.iterdir())
    assert names == sorted(p.name for p in api_out.iterdir())
    for name in TEXT_EXPORTS + ("plan.png",):
        assert (cli_out / name).read_bytes() == (api_out / name).read_bytes(), name
    raw_cli = (cli_out / "plan.json").read_text()
    raw_api = (api_out / "plan.json").read_text()
    cli_doc, api_doc = json.loads(raw_cli), json.loads(raw_api)
    # the files are exactly the documents (so comparing documents compares the bytes)
    assert raw_cli == json.dumps(cli_doc, indent=1) + "\n"
    assert raw_api == json.dumps(api_doc, indent=1) + "\n"
    assert cli_doc["stats"]["iterations"] == api_doc["stats"]["iterations"] > 0
    assert json.dumps(_timeless(cli_doc), indent=1) == json.dumps(_timeless(api_doc), indent=1)
    # plan.html embeds the plan; only its "search time" entry is a clock reading
    strip = re.compile(r'\["search time","[^"]*"\]')
    h_cli = strip.sub("", (cli_out / "plan.html").read_text())
    h_api = strip.sub("", (api_out / "plan.html").read_text())
    assert h_cli == h_api


@pytest.mark.timeout(600)
def test_plan_mission_writes_the_cli_files_upload_aware(farm, tmp_path, capsys):
    """The README's first snippet: plan_mission is what `dronemule plan` runs by default."""
    from dronemule import PlanOptions, plan_mission

    cli_out, api_out = tmp_path / "cli", tmp_path / "api"
    code = main(["plan", str(farm), "--range", "600", "--altitude", "60", "--start",
                 "-38.15,144.30", "--end", "-38.10,144.42", "--max-iterations", "30",
                 "--seed", "1", "--data-bits", "4e6", "--export", "all", "-q",
                 "--battery-j", "1e9", "--output", str(cli_out)])
    _, err = capsys.readouterr()
    assert code == 0, err
    dep = load_deployment(farm, range_m=600, altitude=60, start=START, end=END)
    mission = plan_mission(dep, PlanOptions(method="best", seed=1, data_bits=4e6,
                                            battery_j=1e9), stop=MaxIterations(30))
    mission.write(api_out, formats="all")
    assert sum(mission.to_dict()["holds_s"]) >= 0 and mission.schedule is not None
    for name in TEXT_EXPORTS + ("plan.png",):
        assert (cli_out / name).read_bytes() == (api_out / name).read_bytes(), name
    cli_doc = json.loads((cli_out / "plan.json").read_text())
    api_doc = json.loads((api_out / "plan.json").read_text())
    assert cli_doc["schedule"] == api_doc["schedule"] and cli_doc["holds_s"] == api_doc["holds_s"]
    assert json.dumps(_timeless(cli_doc), indent=1) == json.dumps(_timeless(api_doc), indent=1)


def test_from_result_judges_the_deployment_ranges(farm):
    dep = load_deployment(farm, range_m=600, altitude=60, start=START, end=END)
    mission0 = Mission.from_result(solve(dep.problem, "exact"), dep)
    up = mission0.upload
    assert up.need_m == pytest.approx(up.speed_mps * up.t_c_s)
    shrunk = up.a1_problem(dep.problem)
    assert np.all(shrunk.radii <= dep.problem.radii) and np.any(shrunk.radii < dep.problem.radii)
    res = solve(shrunk, "exact")
    mission = Mission.from_result(res, dep, ensure_a1=True)
    assert mission.result.problem is dep.problem
    doc = mission.to_dict()
    assert doc["parameters"]["ensure_a1"] is True
    for s, r_true in zip(doc["sensors"], dep.problem.ranges):
        assert s["planning_range_m"] == r_true
    # every sensor is in range of the shrunk plan for at least V T_c (what --ensure-a1 buys)
    assert doc["a1_flagged"] == 0 and all(s["a1"]["ok"] for s in doc["sensors"])
    # the A1 numbers: in-range length found by dense sampling of the path
    path = np.asarray(res.path)
    c, r = dep.problem.centers, dep.problem.radii
    t = np.linspace(0.0, 1.0, 20001)
    for i, s in enumerate(doc["sensors"]):
        inside = 0.0
        for a, b in zip(path[:-1], path[1:]):
            p = a + t[:, None] * (b - a)
            frac = np.mean(np.linalg.norm(p - c[i], axis=1) <= r[i])
            inside += frac * np.linalg.norm(b - a)
        assert s["a1"]["in_range_m"] == pytest.approx(inside, abs=2.0)
        assert s["a1"]["needed_m"] == pytest.approx(up.need_m)


def test_from_result_refuses_a_path_that_misses_a_sensor():
    pr = Problem.from_points([[0.0, 500.0], [300.0, 0.0]], 50.0, (0, 0), (600, 0))
    bad = Result.from_path("exact", pr, np.array([[0.0, 0.0], [600.0, 0.0]]), [0, 1])
    from dronemule import Deployment

    dep = Deployment(pr, source="t", given_ranges=pr.ranges)
    with pytest.raises(InfeasibleError, match="misses sensor '0'"):
        Mission.from_result(bad, dep)
    other = Problem.from_points([[1.0, 500.0], [300.0, 0.0]], 50.0, (0, 0), (600, 0))
    with pytest.raises(InputError, match="other sensors"):
        Mission.from_result(solve(other, "exact"), dep)


def test_mission_serving_energy_and_planar_outputs(tmp_path):
    rng = np.random.default_rng(2)
    pr = Problem.from_points(rng.uniform(0, 20_000, (9, 2)), 1500.0, (0, 10_000),
                             (20_000, 10_000))
    from dronemule import Deployment

    dep = Deployment(pr, source="planar", given_ranges=pr.ranges)
    m = Mission.from_result(solve(pr, "exact"), dep)
    serves = m.serves()
    assert len(serves) == len(m.result.path)
    flat = [sid for ids in serves for sid in ids]
    assert sorted(flat) == sorted(pr.ids)  # every sensor attributed exactly once
    path = m.result.path
    for k, ids in enumerate(serves):
        for sid in ids:
            i = pr.ids.index(sid)
            seg = int(m.result.segment[i])
            assert k in (seg, seg + 1)  # an end of its first leg in range ...
            ends = path[[seg, seg + 1]]
            d = np.linalg.norm(ends - pr.centers[i], axis=1)
            assert np.linalg.norm(path[k] - pr.centers[i]) == d.min()  # ... the nearer one
    # linear UAV model, defaults: E = (E_max / D_max) D, nothing for hover without holds
    e = m.energy_j()
    assert e["flight"] == pytest.approx(213_444.0 / 30_000.0 * m.length_m, rel=1e-12)
    assert e["hover"] == 0.0 and e["total"] == e["flight"]
    assert m.duration_s == pytest.approx(m.length_m / (60 / 3.6))
    assert np.all(m.holds_s == 0) and m.schedule is None and m.sorties == ()
    assert "energy_j" not in m.to_dict() and "sorties" not in m.to_dict()
    with pytest.raises(InputError, match="geographic"):
        m.write(tmp_path / "o", formats=["kml"])
    assert not (tmp_path / "o").exists()
    written = m.write(tmp_path / "o", html=False)
    assert [p.name for p in written] == ["plan.json", "plan.png"]
    with pytest.raises(InputError, match="firmware"):
        Mission.from_result(m.result, dep, firmware="betaflight")
    with pytest.raises(InputError, match="speed"):
        Mission.from_result(m.result, dep, speed_mps=0.0)


def test_solve_budget_is_one_criterion():
    pr = Problem.from_points([[0.0, 50.0], [60.0, -40.0], [120.0, 30.0]], 10.0, (0, 0), (150, 0))
    with pytest.raises(InputError, match="not both"):
        solve(pr, "best", stop=MaxIterations(5), max_iterations=5)
    with pytest.raises(InputError, match="not both"):
        solve(pr, "best", stop=MaxIterations(5), time_limit=1.0)
    with pytest.raises(InputError, match="stopping criterion"):
        solve(pr, "best", stop=5)
    with pytest.warns(DeprecationWarning):
        old = solve(pr, "best", max_iterations=7, seed=3)
    new = solve(pr, "best", stop=MaxIterations(7), seed=3)
    assert np.array_equal(old.path, new.path)
    assert new.parameters["max_iterations"] == 7 and new.parameters["time_limit_s"] is None
    both = solve(pr, "best", stop=MultipleCriteria([MaxRuntime(30.0), MaxIterations(4)]))
    assert both.parameters["time_limit_s"] == 30.0 and both.parameters["max_iterations"] == 4
    # the default method is the CLI's (one iteration: the default budget is 10 s)
    assert solve(pr, stop=MaxIterations(1)).method == "best"


def test_solve_starts_the_criterion_before_the_set_up():
    events: list[str] = []

    class Recorder:
        def __init__(self) -> None:
            self.inner = MaxIterations(3)

        def start(self) -> None:
            events.append("start")

        def remaining(self) -> float:
            return math.inf

        def __call__(self, best: float) -> bool:
            events.append("call")
            return self.inner(best)

    rng = np.random.default_rng(1)
    pr = Problem.from_points(rng.uniform(0, 1000, (12, 2)), 60.0, (0, 0), (1000, 0))
    res = solve(pr, "best", stop=Recorder(), seed=0)
    assert res.feasible and events and events[0] == "start" and "call" in events
    events.clear()
    solve(pr, "exact", stop=Recorder())
    assert events == ["start"]


def test_search_params_and_typed_stats():
    from dronemule import SearchParams

    rng = np.random.default_rng(3)
    pr = Problem.from_points(rng.uniform(0, 1000, (15, 2)), 70.0, (0, 0), (1000, 0))
    res = solve(pr, "best", stop=MaxIterations(20), seed=2, params=SearchParams(population=1))
    assert res.parameters["search_params"]["population"] == 1
    assert isinstance(res.stats, SolveStats) and res.iterations == res.stats.iterations
    with pytest.raises(InputError, match="SearchParams"):
        solve(pr, "best", stop=MaxIterations(2), params={"population": 1})
    with pytest.raises(Exception):
        res.stats.iterations = 3  # frozen
    d = res.stats.to_dict()
    assert list(d)[:4] == ["seconds", "iterations", "flops", "interrupted"]
    assert d["exact_length_m"] >= res.length - 1e-9 and "history" in d
    ex = solve(pr, "exact").stats.to_dict()
    assert set(ex) == {"seconds", "iterations", "flops", "interrupted", "clusters",
                       "order_seconds"}
    assert solve(pr, "paper", candidates=4).flops > 0
    # a plan judged against larger ranges keeps its statistics
    bigger = pr.with_ranges(np.full(pr.n, 90.0))
    again = res.for_problem(bigger)
    assert again.problem is bigger and again.stats is res.stats and again.feasible


def test_range_planner_drives_optimize_range():
    from dronemule import optimize_range, range_planner

    rng = np.random.default_rng(6)
    pr = Problem.from_points(rng.uniform(0, 20_000, (5, 2)), 0.0, (0, 10_000), (20_000, 10_000))
    planner = range_planner(pr, "exact")
    d1, r1 = planner(1500.0, None)
    assert isinstance(r1, Result) and d1 == r1.length and r1.method == "exact"
    assert np.all(r1.problem.ranges == 1500.0) and r1.feasible
    d2, _ = planner(1500.0, None)
    assert d2 == d1
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        rr = optimize_range(range_planner(pr, "best", max_iterations=10), pr.n, n_grid=7)
    star = rr.solution
    assert rr.feasible and rr.r_uav_min_m <= rr.r_star_m <= rr.r_s_max_m
    assert star.parameters["max_iterations"] == 10
    # the plan at r* serves every sensor at r* and has the curve's length there
    at_star = pr.with_ranges(np.full(pr.n, rr.r_star_m))
    assert star.for_problem(at_star).feasible
    assert rr.distance_m == pytest.approx(star.length, rel=1e-12)


def test_deployment_records_its_inputs_canonically(farm, tmp_path):
    a = load_deployment(farm, range_m=600, altitude=60, start=START, end=END)
    assert a.inputs == {"range_m": 600.0, "start": "-38.15,144.3", "end": "-38.1,144.42"}
    f = tmp_path / "s.csv"
    f.write_text("id,x,y\na,100,200\nb,900.5,-30\n")
    b = load_deployment(f, range_m=80, start=(0, 10_000))
    assert b.inputs == {"range_m": 80.0, "start": "0,10000", "end": None}


def test_schedule_extension_point_joins_plan_json():
    """Issue 11's timeline plugs in through Mission.schedule (a stand-in timeline here)."""
    from dronemule import Deployment

    pr = Problem.from_points([[0.0, 300.0], [500.0, -200.0]], 250.0, (0, 0), (900, 0))
    m = Mission.from_result(solve(pr, "exact"), Deployment(pr, given_ranges=pr.ranges))
    holds = np.zeros(len(m.result.path))
    holds[1] = 12.5

    class Stand:
        holds_s = holds

        def to_dict(self, ids):
            return {"holds_s": [float(h) for h in holds], "schedule": [{"id": i} for i in ids]}

    s = m.replace(schedule=Stand())
    doc = s.to_dict()
    assert doc["holds_s"][1] == 12.5 and [w["id"] for w in doc["schedule"]] == list(pr.ids)
    e = doc["energy_j"]
    assert e["hover"] == pytest.approx(168.5 * 12.5, rel=1e-3)  # P(0) of the reference note
    assert e["total"] == pytest.approx(e["flight"] + e["hover"])
    assert s.duration_s == pytest.approx(m.duration_s + 12.5)
    assert "holds_s" not in m.to_dict()  # the original is unchanged
