"""``dronemule plan`` upload-aware by default: every sensor in plan.json gets a
window that an independent check written here accepts, holds reach the exports, bad inputs
exit 2, ``--ideal-upload`` is the paper's A1 plan.

The checker below rebuilds the flight from plan.json alone (``path``, ``holds_s``,
``speed_mps``) following ``shared/reference/mission-timeline.md``; it imports nothing from
dronemule.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from checks import flight_clock, position

from dronemule.cli import main

#: rate of the reference note: W log2(1 + SNR), W = 125 kHz, SNR 6 dB
RATE = 125e3 * math.log2(1.0 + 10.0 ** 0.6)


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# --------------------------------------------------------------------------- independent check
def independent_check(doc, bits, rho):
    """Every sensor's window: in range throughout (dense samples and every vertex time in it),
    long enough for its bits, inside the flight; at most ``channels`` windows at once."""
    path, holds, v = doc["path"], doc["holds_s"], doc["speed_mps"]
    assert len(holds) == len(path) and min(holds) >= 0
    arr, dep = flight_clock(path, holds, v)
    dur = dep[-1]
    assert doc["duration_s"] == pytest.approx(dur, rel=1e-9)
    sched = {e["id"]: e for e in doc["schedule"]}
    assert set(sched) == set(bits)
    for sid, b in bits.items():
        e = sched[sid]
        a, z = e["t_start_s"], e["t_end_s"]
        assert -1e-9 <= a <= z <= dur + 1e-9
        assert z - a >= b / RATE * (1 - 1e-9) - 1e-12, sid
        s = next(x for x in doc["sensors"] if x["id"] == sid)
        ts = np.concatenate([np.linspace(a, z, 64), arr[(arr >= a) & (arr <= z)],
                             dep[(dep >= a) & (dep <= z)]])
        for t in ts:
            q = position(t, path, arr, dep)
            assert math.dist(q, (s["x"], s["y"])) <= rho[sid] * (1 + 1e-7) + 1e-6, (sid, t)
    # channel limit: sweep over half-open windows (an end at t comes before a start at t)
    ev = sorted([(e["t_start_s"], 1) for e in doc["schedule"] if e["t_end_s"] > e["t_start_s"]]
                + [(e["t_end_s"], -1) for e in doc["schedule"]
                   if e["t_end_s"] > e["t_start_s"]])
    level = peak = 0
    for _, d in ev:
        level += d
        peak = max(peak, level)
    assert peak <= doc["channels"]
    for e in doc["schedule"]:
        assert 0 <= e["channel"] < doc["channels"]


# --------------------------------------------------------------------------- deployments
def clustered_csv(path: Path, *, data_bits=None, seed=5) -> Path:
    """Two clusters of 8 sensors within 100 m (their windows cannot fit in one pass on one
    channel at 4e6 bit each) and a few scattered sensors, metric CSV."""
    rng = np.random.default_rng(seed)
    rows = []
    for c in ((2500.0, 3000.0), (6500.0, 1800.0)):
        for _ in range(8):
            rows.append(np.asarray(c) + rng.uniform(-50, 50, 2))
    rows += list(rng.uniform(500, 9500, (4, 2)))
    head = "id,x,y" + (",data_bits" if data_bits is not None else "")
    lines = [head]
    for i, (x, y) in enumerate(rows):
        cell = f",{data_bits[i]}" if data_bits is not None else ""
        lines.append(f"c{i},{x:.3f},{y:.3f}{cell}")
    path.write_text("\n".join(lines) + "\n")
    return path


BASE = ["--range", 250, "--start", "0,2500", "--end", "10000,2500", "-q"]


@pytest.mark.parametrize("channels", [1, 3])
@pytest.mark.parametrize("method", ["best", "exact", "paper"])
def test_every_sensor_has_a_checked_window(tmp_path, capsys, channels, method):
    f = clustered_csv(tmp_path / "d.csv")
    out = tmp_path / "o"
    code, _, err = run(["plan", f, *BASE, "--method", method, "--max-iterations", 60,
                        "--data-bits", 4e6, "--channels", channels, "--output", out], capsys)
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    ids = [s["id"] for s in doc["sensors"]]
    independent_check(doc, {i: 4e6 for i in ids}, {i: 250.0 for i in ids})
    assert doc["channels"] == channels and doc["speed_mps"] == pytest.approx(60 / 3.6)
    # 8 sensors within 100 m need 8 x 13.8 s; a pass through 250 m regions lasts < 31 s
    if channels == 1:
        assert sum(doc["holds_s"]) > 0
    e = doc["energy_j"]
    assert e["total"] == pytest.approx(e["flight"] + e["hover"], rel=1e-12)
    # hover at the rotary model's P(0) (168.5 W), flight at E_max / D_max J/m (linear model)
    assert e["hover"] == pytest.approx(168.484 * sum(doc["holds_s"]), rel=1e-4)
    assert e["flight"] == pytest.approx(213444.0 / 30000.0 * doc["length_m"], rel=1e-9)
    line = next(ln for ln in err.splitlines() if ln.startswith("schedule:"))
    assert "% of the battery" in line and "J" in line
    share = float(line.split("=")[-1].split("%")[0])
    assert share == pytest.approx(100 * e["total"] / 213444.0, abs=0.06)


def test_per_sensor_data_bits_column(tmp_path, capsys):
    bits = [4e5] * 20
    bits[3] = 2e7          # one sensor with 69 s of data
    bits[17] = ""          # none given: --data-bits applies
    f = clustered_csv(tmp_path / "d.csv", data_bits=bits)
    out = tmp_path / "o"
    code, _, err = run(["plan", f, *BASE, "--method", "exact", "--data-bits", 1e6,
                        "--output", out], capsys)
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    ids = [s["id"] for s in doc["sensors"]]
    want = {i: (1e6 if b == "" else b) for i, b in zip(ids, bits)}
    independent_check(doc, want, {i: 250.0 for i in ids})
    w = next(e for e in doc["schedule"] if e["id"] == "c3")
    assert w["t_end_s"] - w["t_start_s"] >= 2e7 / RATE * (1 - 1e-9)


def test_tiny_data_no_holds_and_the_ideal_length(tmp_path, capsys):
    f = clustered_csv(tmp_path / "d.csv")
    common = ["plan", f, *BASE, "--max-iterations", 80, "--seed", 3]
    code, _, err = run(common + ["--ideal-upload", "--output", tmp_path / "a"], capsys)
    assert code == 0, err
    ideal = json.loads((tmp_path / "a" / "plan.json").read_text())
    for bits in (0.0, 1e-6, 1e-3):
        out = tmp_path / f"b{bits}"
        code, _, err = run(common + ["--data-bits", bits, "--output", out], capsys)
        assert code == 0, err
        doc = json.loads((out / "plan.json").read_text())
        assert sum(doc["holds_s"]) == 0
        # the region shrink it needs: V T / 2 deeper into each of the N regions
        shrink = doc["speed_mps"] * bits / RATE / 2
        assert abs(doc["length_m"] - ideal["length_m"]) <= 2 * len(ideal["sensors"]) * shrink \
            + 1e-9 * ideal["length_m"]
        ids = [s["id"] for s in doc["sensors"]]
        independent_check(doc, {i: bits for i in ids}, {i: 250.0 for i in ids})
    assert doc["duration_s"] == pytest.approx(doc["length_m"] / doc["speed_mps"])


def test_ideal_upload_is_the_paper_plan(tmp_path, capsys):
    """--ideal-upload: the A1 plan (same path as the planner's, no schedule, the A1 report)."""
    from dronemule.mission.deployment import load_deployment
    from dronemule.mission.mission import Mission
    from dronemule.planning.flight.solve import solve
    from dronemule.planning.core.stop import MaxIterations

    f = clustered_csv(tmp_path / "d.csv")
    out = tmp_path / "o"
    code, _, err = run(["plan", f, *BASE, "--max-iterations", 50, "--seed", 2,
                        "--data-bits", 4e6, "--ideal-upload", "--margin", 0, "--output", out],
                       capsys)
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    for key in ("holds_s", "schedule", "duration_s", "energy_j", "channels"):
        assert key not in doc
    assert "assumption A1" in err and doc["a1_flagged"] > 0
    dep = load_deployment(f, range_m=250, start=(0, 2500), end=(10000, 2500))
    res = solve(dep.problem, "best", stop=MaxIterations(50), seed=2)
    lib = Mission.from_result(res, dep, data_bits=4e6).to_dict()
    assert doc["path"] == lib["path"] and doc["a1_flagged"] == lib["a1_flagged"]
    assert [s["a1"] for s in doc["sensors"]] == [s["a1"] for s in lib["sensors"]]


# --------------------------------------------------------------------------- exports
def farm_geojson(path: Path) -> tuple[Path, tuple[float, float]]:
    """A sensor at the take-off point with 1e7 bit (34.5 s: it holds there, or at the return
    of a closed tour) and two clusters of 3e6-bit sensors, in lat/lon."""
    rng = np.random.default_rng(9)
    start = (-38.150, 144.350)
    feats = [{"type": "Feature", "geometry": {"type": "Point", "coordinates": [start[1],
                                                                             start[0]]},
              "properties": {"id": "home", "data_bits": 1e7}}]
    k = 0
    for (la, lo), n in (((-38.140, 144.362), 6), ((-38.158, 144.372), 5)):
        for _ in range(n):
            feats.append({"type": "Feature", "geometry": {
                "type": "Point", "coordinates": [lo + rng.uniform(-4e-4, 4e-4),
                                                 la + rng.uniform(-4e-4, 4e-4)]},
                "properties": {"id": f"g{k}", "data_bits": 3e6}})
            k += 1
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return path, start


@pytest.mark.parametrize("closed", [False, True])
def test_exported_holds_equal_plan_json(tmp_path, capsys, closed):
    from pymavlink import mavwp

    f, start = farm_geojson(tmp_path / "farm.geojson")
    out = tmp_path / "o"
    ends = ["--closed"] if closed else ["--end", "-38.150,144.380"]
    code, _, err = run(["plan", f, "--range", 120, "--altitude", 40, "--start",
                        f"{start[0]},{start[1]}", *ends, "--method", "exact",
                        "--export", "all", "--output", out, "-q"], capsys)
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    holds = np.asarray(doc["holds_s"])
    ll = np.asarray(doc["path_latlon"])
    assert holds.sum() > 0 and (holds[0] > 0 or holds[-1] > 0)   # at take-off or landing
    h = 40.0
    rho = {s["id"]: math.sqrt(s["planning_range_m"] ** 2 - h * h) for s in doc["sensors"]}
    independent_check(doc, {s["id"]: 1e7 if s["id"] == "home" else 3e6
                            for s in doc["sensors"]}, rho)

    def match(items):
        """(vertex, hold) of every NAV_WAYPOINT with a hold, located by its position."""
        got = []
        for lat, lon, p1 in items:
            if p1 > 0:
                d = np.hypot(ll[:, 0] - lat, ll[:, 1] - lon)
                got.append((int(np.argmin(d)), p1))
                assert d.min() < 1e-7
        return sorted(got)

    want = sorted((i, float(x)) for i, x in enumerate(holds) if x > 0)
    # .plan: JSON, NAV_WAYPOINT (16) param1 is the hold time
    plan = json.loads((out / "plan.plan").read_text())
    items = [it for it in plan["mission"]["items"] if it["command"] == 16]
    got = match([(it["params"][4], it["params"][5], it["params"][0]) for it in items])
    assert [g[0] for g in got] == [w[0] for w in want]
    assert [g[1] for g in got] == pytest.approx([w[1] for w in want], rel=1e-12)
    # .waypoints: pymavlink, holds rounded up to the 6 decimals of the file
    loader = mavwp.MAVWPLoader()
    n = loader.load(str(out / "plan.waypoints"))
    wps = [loader.wp(i) for i in range(1, n) if loader.wp(i).command == 16]
    got = match([(w.x, w.y, w.param1) for w in wps])
    assert [g[0] for g in got] == [w[0] for w in want]
    for (_, a), (_, b) in zip(got, want):
        assert b <= a + 1e-6 and a - b <= 1.5e-6
    # CSV / GeoJSON / KML carry the holds and the windows
    import csv

    rows = list(csv.DictReader((out / "plan.csv").open()))
    assert sum(float(r["hold_s"]) for r in rows) == pytest.approx(holds.sum(), rel=1e-12)
    gj = json.loads((out / "plan.geojson").read_text())
    sched = {e["id"]: e for e in doc["schedule"]}
    sens = [ft["properties"] for ft in gj["features"] if ft["properties"]["kind"] == "sensor"]
    assert len(sens) == len(sched)
    for p in sens:
        assert (p["t_start_s"], p["t_end_s"]) == (sched[p["id"]]["t_start_s"],
                                                  sched[p["id"]]["t_end_s"])
    wp = [ft["properties"] for ft in gj["features"] if ft["properties"]["kind"] == "waypoint"]
    assert sum(p["hold_s"] for p in wp) == pytest.approx(holds.sum(), rel=1e-12)
    kml = (out / "plan.kml").read_text()
    assert kml.count('name="t_start_s"') == len(sched) and 'name="hold_s"' in kml


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("extra, field", [
    (["--channels", 0], "channels"),
    (["--speed", 0], "speed"),
    (["--speed", -3], "speed"),
    (["--data-bits", -1], "data-bits"),
    (["--data-bits", "nan"], "data-bits"),
    (["--data-bits", "inf"], "data-bits"),
])
def test_bad_options_exit_2(tmp_path, capsys, extra, field):
    f = clustered_csv(tmp_path / "d.csv")
    code, _, err = run(["plan", f, *BASE, "--method", "exact", "--output", tmp_path / "o",
                        *extra], capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error:")
    assert field in lines[0]
    assert not (tmp_path / "o" / "plan.json").exists()


@pytest.mark.parametrize("cell", ["-5", "inf", "nan", "abc"])
def test_bad_data_bits_in_file_exit_2(tmp_path, capsys, cell):
    bits = [4e5] * 20
    bits[6] = cell
    f = clustered_csv(tmp_path / "d.csv", data_bits=bits)
    code, _, err = run(["plan", f, *BASE, "--method", "exact", "--output", tmp_path / "o"],
                       capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error:")
    assert "data_bits" in lines[0] and "d.csv" in lines[0] and "row 7" in lines[0]


def test_bad_data_bits_in_geojson_exit_2(tmp_path, capsys):
    f, start = farm_geojson(tmp_path / "farm.geojson")
    doc = json.loads(f.read_text())
    doc["features"][4]["properties"]["data_bits"] = -2     # feature 4
    f.write_text(json.dumps(doc))
    code, _, err = run(["plan", f, "--range", 120, "--start", f"{start[0]},{start[1]}",
                        "--output", tmp_path / "o", "-q"], capsys)
    assert code == 2 and err.startswith("error:") and "data_bits" in err and "4" in err


@pytest.mark.parametrize("toml, field", [
    ("[uav]\np_hover_w = -1\n", "uav.p_hover_w"),
    ("[radio]\nbits = -4\n", "radio.bits"),
    ("[uav]\nspeed_kmh = 0\n", "uav.speed_kmh"),
])
def test_bad_scenario_exit_2(tmp_path, capsys, toml, field):
    f = clustered_csv(tmp_path / "d.csv")
    sc = tmp_path / "s.toml"
    sc.write_text(toml)
    code, _, err = run(["plan", f, *BASE, "--scenario", sc, "--output", tmp_path / "o"],
                       capsys)
    assert code == 2 and err.startswith("error:") and field in err and "s.toml" in err


def test_scenario_sets_speed_bits_and_hover_power(tmp_path, capsys):
    f = clustered_csv(tmp_path / "d.csv")
    sc = tmp_path / "s.toml"
    sc.write_text("[radio]\nbits = 5e6\n[uav]\nspeed_kmh = 36\np_hover_w = 250\n")
    out = tmp_path / "o"
    code, _, err = run(["plan", f, *BASE, "--method", "exact", "--scenario", sc,
                        "--battery-j", "1e9", "--output", out], capsys)   # one flight
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    assert doc["speed_mps"] == pytest.approx(10.0) and "sorties" not in doc
    ids = [s["id"] for s in doc["sensors"]]
    independent_check(doc, {i: 5e6 for i in ids}, {i: 250.0 for i in ids})
    assert sum(doc["holds_s"]) > 0
    assert doc["energy_j"]["hover"] == pytest.approx(250 * sum(doc["holds_s"]), rel=1e-12)


def test_a_failing_check_is_an_internal_error(tmp_path, capsys, monkeypatch):
    """A schedule that fails its re-simulation is never written: exit 1, one error line."""
    from dronemule.planning.uploads import timeline_check

    monkeypatch.setattr(timeline_check, "check_timeline",
                        lambda *a, **k: ["sensor 'c0': planted failure"])
    f = clustered_csv(tmp_path / "d.csv")
    code, _, err = run(["plan", f, *BASE, "--method", "exact", "--output", tmp_path / "o"],
                       capsys)
    assert code == 1 and err.startswith("error: internal error") and "planted" in err
    assert not (tmp_path / "o" / "plan.json").exists()


def test_cli_default_is_the_api_timeline(tmp_path, capsys):
    """The CLI's upload-aware exact plan = the library's: schedule() on the planned path, its
    holds rounded up to ArduPilot's whole seconds, the hold vertices through
    Result.with_path, Mission.replace(schedule=...) (no position margin here)."""
    from dronemule.mission.deployment import load_deployment
    from dronemule.mission.mission import Mission
    from dronemule.energy.upload import upload_times
    from dronemule.planning.flight.solve import solve
    from dronemule.planning.uploads.holds import quantise_holds
    from dronemule.planning.uploads.timeline import schedule

    f = clustered_csv(tmp_path / "d.csv")
    out = tmp_path / "o"
    code, _, err = run(["plan", f, *BASE, "--method", "exact", "--data-bits", 2e6,
                        "--channels", 2, "--margin", 0, "--output", out], capsys)
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    dep = load_deployment(f, range_m=250, start=(0, 2500), end=(10000, 2500))
    pr = dep.problem
    res = solve(pr, "exact")
    tl = quantise_holds(schedule(res.path, pr.centers, pr.radii,
                                 upload_times(np.full(pr.n, 2e6)), 60 / 3.6, 2), 1.0)
    assert np.all(np.asarray(doc["holds_s"]) == np.ceil(doc["holds_s"]))
    api = Mission.from_result(res.with_path(tl.path, res.order), dep, data_bits=2e6,
                              parameters={"margin_m": 0.0})
    api = api.replace(schedule=tl).to_dict()
    for key in ("path", "holds_s", "schedule", "duration_s", "energy_j", "speed_mps",
                "channels", "length_m"):
        assert doc[key] == api[key], key


# --------------------------------------------------------------------------- FlightPlan holds
def _timed_flight_plan(closed):
    """test_export's planner-like plan with holds at take-off, one waypoint and the end."""
    import test_export as te

    from dronemule.mission.export import FlightPlan

    plan, proj = te._plan(closed, include_return=closed)
    n = len(plan["path"])
    holds = [0.0] * n
    holds[0], holds[2], holds[-1] = 4.25, 12.5, 7.125
    plan = dict(plan, holds_s=holds,
                schedule=[{"id": s["id"], "t_start_s": 1.0 + i, "t_end_s": 2.0 + i,
                           "channel": 0} for i, s in enumerate(plan["sensors"])])
    return FlightPlan.from_plan(plan, proj, home_amsl_m=te.HOME_AMSL), plan, holds


@pytest.mark.parametrize("closed", [False, True], ids=["open", "closed"])
def test_flight_plan_holds_in_every_export(tmp_path, closed):
    from pymavlink import mavwp

    from dronemule.mission.export import export_all

    m, plan, holds = _timed_flight_plan(closed)
    assert m.timed and list(m.holds) == holds
    paths = dict(zip(["plan", "waypoints"], export_all(m, tmp_path, "plan,waypoints")))
    items = json.loads(paths["plan"].read_text())["mission"]["items"]
    cmds = [it["command"] for it in items]
    # take-off, speed, the start's hold as a waypoint on it, waypoints, end hold, land / RTL
    assert cmds[0] == 22 and cmds[1] == 178 and cmds[2] == 16
    assert cmds[-1] == (20 if closed else 21) and cmds[-2] == 16
    wps = [it for it in items if it["command"] == 16]
    assert len(wps) == (m.n - 2) + 2
    assert wps[0]["params"][0] == 4.25 and wps[-1]["params"][0] == 7.125
    assert [w["params"][0] for w in wps[1:-1]] == holds[1:-1]
    assert wps[0]["params"][4:6] == pytest.approx([m.lat[0], m.lon[0]], abs=1e-8)
    assert wps[-1]["params"][4:6] == pytest.approx([m.lat[-1], m.lon[-1]], abs=1e-8)
    loader = mavwp.MAVWPLoader()
    n = loader.load(str(paths["waypoints"]))
    got = [loader.wp(i).param1 for i in range(1, n) if loader.wp(i).command == 16]
    assert got == pytest.approx([4.25, *holds[1:-1], 7.125], abs=1e-6)


def test_flight_plan_holds_align_with_a_completed_path():
    """A plan.json path without its start: the holds shift with it (the start gets 0)."""
    import test_export as te

    from dronemule.errors import InputError
    from dronemule.mission.export import FlightPlan

    plan, proj = te._plan(False)
    plan = dict(plan, path=plan["path"][1:], holds_s=[1.5] * (len(plan["path"]) - 1))
    for s in plan["sensors"]:
        s["segment"] -= 1 if s["segment"] > 0 else 0
    m = FlightPlan.from_plan(plan, proj)
    assert list(m.holds) == [0.0] + [1.5] * (m.n - 1)
    with pytest.raises(InputError, match="holds_s"):
        FlightPlan.from_plan(dict(plan, holds_s=[1.0]), proj)
    with pytest.raises(InputError, match="hold"):
        FlightPlan.from_plan(dict(plan, holds_s=[-1.0] * len(plan["path"])), proj)


@pytest.mark.timeout(60)
def test_mavsdk_imports_holds(tmp_path):
    """MAVSDK (PX4 heartbeat) reads the hold times back from both files."""
    import test_export as te

    from dronemule.mission.export import export_all

    pytest.importorskip("mavsdk")
    m, _, holds = _timed_flight_plan(False)
    plan_path, wpl_path = export_all(m, tmp_path, "plan,waypoints")
    px4 = te._mavsdk_import(plan_path, wpl_path, autopilot=12)
    want = [4.25, *holds[1:-1], 7.125]
    for key in ("plan", "wpl"):
        got = [it["param1"] for it in px4[key] if it["command"] == 16 and it["frame"] == 3]
        assert got == pytest.approx(want, abs=1e-6), key
