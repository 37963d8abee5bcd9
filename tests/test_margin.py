"""Plans that survive the aircraft: the position margin and the holds the firmware keeps.

The depth of every upload window is recomputed here from plan.json alone (``path``,
``holds_s``, ``speed_mps`` and the windows; each sortie on its own clock) with the
re-simulation of tests/checks.py: the largest UAV-sensor distance over a window is at its two
ends or at a vertex passed during it (distance to a point is convex along a leg), sampled
densely as well. A depth of at least the margin means a flight that stays within the margin
of the plan at every instant still collects every sensor.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from checks import flight_clock, position

from dronemule.cli import main

V = 60 / 3.6


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def forty_plus_cluster(path, seed=5):
    """40 sensors in 20 x 20 km plus a cluster of 8 within 400 m of one point."""
    rng = np.random.default_rng(seed)
    pts = np.round(np.vstack([rng.uniform(0, 20_000, (40, 2)),
                              rng.uniform(8000, 12000, 2) + rng.uniform(-400, 400, (8, 2))]), 2)
    path.write_text("id,x,y\n" + "".join(f"s{i},{x:.2f},{y:.2f}\n"
                                         for i, (x, y) in enumerate(pts)))
    return path, pts


def window_depth(path, holds, v, t0, t1, centre, rho):
    """Horizontal range less the farthest UAV-sensor distance during ``[t0, t1]``."""
    arr, dep = flight_clock(path, holds, v)
    p = np.asarray(path, float)
    ts = list(np.linspace(t0, t1, 41)) + [t for t in arr if t0 < t < t1]
    far = max(math.dist(position(t, p, arr, dep), centre) for t in ts)
    return rho - far


def depths(doc, pts, rho):
    """Every sensor's depth, from plan.json (a single flight or its sorties)."""
    pos = {f"s{i}": q for i, q in enumerate(pts)}
    v = doc["speed_mps"]
    flights = doc.get("sorties") or [doc]
    out = {}
    for f in flights:
        t0 = f.get("t_takeoff_s", 0.0)     # a sortie's windows are on its UAV's clock
        for w in f["schedule"]:
            out[w["id"]] = window_depth(f["path"], f["holds_s"], v, w["t_start_s"] - t0,
                                        w["t_end_s"] - t0, pos[w["id"]], rho)
    return out


RHO = math.sqrt(1500.0 ** 2 - 100.0 ** 2)   # horizontal range at 100 m altitude


@pytest.mark.parametrize("margin, battery", [(None, "1e9"), (10, "1e9"), (None, None)])
def test_every_window_is_at_least_the_margin_deep(tmp_path, capsys, margin, battery):
    f, pts = forty_plus_cluster(tmp_path / "s.csv")
    out = tmp_path / "o"
    argv = ["plan", f, "--range", 1500, "--altitude", 100, "--start", "0,10000", "--end",
            "20000,10000", "--max-iterations", 20, "-q", "--output", out]
    argv += [] if margin is None else ["--margin", margin]
    argv += [] if battery is None else ["--battery-j", battery]
    code, _, err = run(argv, capsys)
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    m = doc["parameters"]["margin_m"]
    assert m == (5.0 if margin is None else margin) and m >= 3
    assert bool(doc.get("sorties")) == (battery is None)    # the default battery: sorties
    got = depths(doc, pts, RHO)
    assert len(got) == 48
    assert min(got.values()) >= m, min(got.items(), key=lambda kv: kv[1])
    listed = {s["id"]: s["depth_m"] for s in doc["sensors"]}
    for i, d in got.items():      # plan.json's own figure agrees with the re-simulation
        assert listed[i] == pytest.approx(d, abs=0.05)
    holds = [h for fl in (doc.get("sorties") or [doc]) for h in fl["holds_s"]]
    assert all(h == int(h) for h in holds)           # ArduPilot keeps whole seconds


def test_margin_zero_is_the_ideal_plan_and_shallower(tmp_path, capsys):
    f, pts = forty_plus_cluster(tmp_path / "s.csv")
    docs = {}
    for m in (0, 5):
        out = tmp_path / f"o{m}"
        code, _, err = run(["plan", f, "--range", 1500, "--altitude", 100, "--start",
                            "0,10000", "--end", "20000,10000", "--max-iterations", 20, "-q",
                            "--battery-j", "1e9", "--margin", m, "--output", out], capsys)
        assert code == 0, err
        docs[m] = json.loads((out / "plan.json").read_text())
    d0 = depths(docs[0], pts, RHO)
    assert min(d0.values()) >= -1e-9 * RHO - 1e-6 and min(d0.values()) < 1.0   # on the edges
    assert min(depths(docs[5], pts, RHO).values()) >= 5.0


def test_a_range_within_the_margin_is_refused(tmp_path, capsys):
    f = tmp_path / "s.csv"
    f.write_text("id,x,y,range_m\na,0,1000,4\nb,1000,1000,300\n")
    code, _, err = run(["plan", f, "--start", "0,0", "--output", tmp_path / "o"], capsys)
    assert code == 2 and "margin" in err and "'a'" in err
    assert not (tmp_path / "o").exists()


def test_exports_carry_the_holds_and_the_acceptance_radius(tmp_path, capsys):
    from test_mission import geojson_deployment

    f = tmp_path / "farm.geojson"
    geojson_deployment(f, n=10, seed=4)
    out = tmp_path / "o"
    code, _, err = run(["plan", f, "--range", 600, "--altitude", 60, "--start",
                        "-38.15,144.30", "--end", "-38.10,144.42", "--max-iterations", 20,
                        "--data-bits", 4e7, "--margin", 4, "--battery-j", "1e9", "-q",
                        "--export", "plan,waypoints", "--output", out], capsys)
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    assert any(h > 0 for h in doc["holds_s"]) and all(h == int(h) for h in doc["holds_s"])
    items = json.loads((out / "plan.plan").read_text())["mission"]["items"]
    wps = [it for it in items if it["command"] == 16]
    assert all(it["params"][1] == 4 for it in wps)                     # acceptance radius
    got = sorted(it["params"][0] for it in wps if it["params"][0] > 0)
    assert got == sorted(h for h in doc["holds_s"] if h > 0)           # param1 = holds_s
    rows = [r.split("\t") for r in (out / "plan.waypoints").read_text().splitlines()[1:]]
    wpl = sorted(float(r[4]) for r in rows[1:] if r[3] == "16" and float(r[4]) > 0)
    assert wpl == got and all(float(r[5]) == 4 for r in rows[1:] if r[3] == "16")


def test_quantised_holds_keep_the_schedule_valid():
    """Rounded-up holds with the windows re-timed pass the independent timeline check on
    random schedules with fractional holds."""
    from dronemule.planning.uploads.holds import quantise_holds
    from dronemule.planning.uploads.timeline import schedule
    from dronemule.planning.uploads.timeline_check import check_timeline

    rng = np.random.default_rng(0)
    fractional = 0
    for _ in range(60):
        n = int(rng.integers(2, 10))
        c = rng.uniform(0, 2000, (n, 2))
        r = rng.uniform(50, 300, n)
        path = np.vstack([[0, 0], c + rng.uniform(-30, 30, (n, 2)), [2000, 2000]])
        up = rng.uniform(0.5, 40, n)
        k = int(rng.integers(1, 3))
        tl = schedule(path, c, r, up, V, k)
        fractional += bool(np.any(tl.holds_s != np.ceil(tl.holds_s)))
        q = quantise_holds(tl, 1.0)
        assert np.all(q.holds_s == np.ceil(q.holds_s)) and np.all(q.holds_s >= tl.holds_s)
        assert np.all(np.diff(q.windows, axis=1) >= np.diff(tl.windows, axis=1) - 1e-9)
        assert check_timeline(q.path, q.holds_s, q.speed_mps, c, r, up, q.windows,
                              q.channels, q.channel) == []
    assert fractional > 30


def test_the_a1_report_uses_each_sensors_own_data(tmp_path, capsys):
    """--ideal-upload's A1 check: the distance a sensor's upload needs is V B_n / R_b with its
    own data_bits (the scenario's bits where its cell is empty)."""
    f = tmp_path / "s.csv"
    f.write_text("id,x,y,data_bits\na,2000,1000,4e5\nb,5000,-1000,4e7\nc,8000,500,\n")
    out = tmp_path / "o"
    code, _, err = run(["plan", f, "--range", 600, "--start", "0,0", "--end", "10000,0",
                        "--ideal-upload", "--max-iterations", 5, "-q", "--output", out], capsys)
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    rate = 125e3 * math.log2(1 + 10 ** 0.6)
    need = {s["id"]: s["a1"]["needed_m"] for s in doc["sensors"]}
    assert need["a"] == pytest.approx(V * 4e5 / rate, rel=1e-9)
    assert need["b"] == pytest.approx(V * 4e7 / rate, rel=1e-9)
    assert need["c"] == pytest.approx(V * 4e5 / rate, rel=1e-9)     # the scenario's default


@pytest.mark.parametrize("opt", [["--home-amsl", "nan"], ["--margin", "-1"],
                                 ["--reserve", "1.5"], ["--uavs", "0"]])
def test_bad_options_are_refused_before_any_search(tmp_path, capsys, opt):
    """Every option is checked before planning: exit 2, one error line, no output folder."""
    f = tmp_path / "s.csv"
    f.write_text("id,x,y\na,1000,1000\nb,3000,0\n")
    out = tmp_path / "o"
    code, _, err = run(["plan", f, "--range", 500, "--start", "0,0", "--time-limit", 60,
                        *opt, "--output", out], capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error:"), err
    assert not out.exists()
