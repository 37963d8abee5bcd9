"""``dronemule plan`` with a battery budget: sorties from bases, a fleet, the
unreachable sensor, the plan that fits, the per-sortie exports and bad options.

The checker below reads plan.json alone and imports nothing from dronemule (numpy only): each
sortie starts and ends at a base, its energy recomputed from its path and holds with the linear
UAV model of ``energy/model.py`` (``E = c D - c0 + P_hover sum(holds)``, c0 once per sortie)
is within ``battery (1 - reserve)``, every sensor's upload window is inside its own sortie,
long enough and within range of that sortie's flight throughout, and every sensor is collected
by exactly one sortie. The deployments are small (N <= 16, 300 m ranges in an 8 km area, a
small battery) so that several sorties are needed and each run takes a few seconds.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from checks import flight_clock, position

from dronemule.cli import main

#: the scenario of these tests: linear model with an explicit c and c0, explicit hover power
C_J_PER_M, C0_J, P_HOVER_W = 8.0, 500.0, 150.0
SCENARIO = f"[uav]\nc_j_per_m = {C_J_PER_M}\nc0_j = {C0_J}\np_hover_w = {P_HOVER_W}\n"
#: rate of the reference note: W log2(1 + SNR), W = 125 kHz, SNR 6 dB; default 4e5 bit
RATE = 125e3 * math.log2(1.0 + 10.0 ** 0.6)
T_UP = 4e5 / RATE
RANGE = 300.0
BATTERY = 140_000.0
RESERVE = 0.2


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def write_csv(path: Path, pts, ids=None) -> Path:
    ids = ids or [f"s{i}" for i in range(len(pts))]
    path.write_text("id,x,y\n" + "".join(f"{i},{x:.3f},{y:.3f}\n"
                                         for i, (x, y) in zip(ids, pts)))
    return path


def deployment(tmp_path, n=14, seed=3, span=8000.0):
    rng = np.random.default_rng(seed)
    pts = np.round(rng.uniform(0, span, (n, 2)), 3)   # as written in the CSV
    return write_csv(tmp_path / "d.csv", pts), pts


def scenario(tmp_path) -> Path:
    p = tmp_path / "sc.toml"
    p.write_text(SCENARIO)
    return p


# --------------------------------------------------------------------------- independent check
def check_sorties(doc, pts, bases, budget, ids=None):
    """Assert every property of the issue's "Done when" on plan.json's sorties."""
    ids = ids or [f"s{i}" for i in range(len(pts))]
    pos = dict(zip(ids, np.asarray(pts, float)))
    v, k = doc["speed_mps"], doc["channels"]
    bases = np.asarray(bases, float)
    seen = []
    assert doc["sorties"] and doc["n_sorties"] == len(doc["sorties"])
    for s in doc["sorties"]:
        path = np.asarray(s["path"], float)
        holds = np.asarray(s["holds_s"], float)
        assert len(holds) == len(path) and holds.min() >= 0
        for end in (path[0], path[-1]):
            assert np.min(np.hypot(*(bases - end).T)) < 1e-6, "a sortie end is not at a base"
        length = float(np.hypot(*np.diff(path, axis=0).T).sum())
        energy = C_J_PER_M * length - C0_J + P_HOVER_W * float(holds.sum())
        assert energy <= budget * (1 + 1e-9)
        assert s["energy_j"]["total"] == pytest.approx(energy, rel=1e-9)
        assert s["length_m"] == pytest.approx(length, rel=1e-9)
        arr, dep = flight_clock(path, holds, v)
        assert s["duration_s"] == pytest.approx(dep[-1], rel=1e-9)
        wins = []
        for w in s["schedule"]:     # on the UAV's mission clock: back to the sortie's own
            a, b = w["t_start_s"] - s["t_takeoff_s"], w["t_end_s"] - s["t_takeoff_s"]
            assert 0 <= a + 1e-9 and b <= dep[-1] + 1e-9 and b - a >= T_UP * (1 - 1e-9)
            c = pos[w["id"]]
            times = np.concatenate([np.linspace(a, b, 41), arr[(arr >= a) & (arr <= b)],
                                    dep[(dep >= a) & (dep <= b)]])
            d = max(math.dist(position(t, path, arr, dep), c) for t in times)
            assert d <= RANGE * (1 + 1e-8), (w["id"], d)
            wins.append((a, b))
        ev = sorted([(a, 1) for a, b in wins] + [(b, -1) for a, b in wins],
                    key=lambda e: (e[0], e[1]))
        level = 0
        for _, dl in ev:
            level += dl
            assert level <= k
        assert sorted(w["id"] for w in s["schedule"]) == sorted(s["sensors"])
        seen += s["sensors"]
    assert sorted(seen) == sorted(ids), "every sensor exactly once"
    assert doc["energy_j_total"] == pytest.approx(
        sum(s["energy_j"]["total"] for s in doc["sorties"]), rel=1e-12)
    assert doc["makespan_s"] == pytest.approx(
        max(s["t_takeoff_s"] + s["duration_s"] for s in doc["sorties"]), rel=1e-12)


def check_fleet(doc, swap):
    """Per UAV: sorties numbered 1.., each leaving from where the previous one landed, after
    it landed and the battery was swapped."""
    by = {}
    for s in doc["sorties"]:
        by.setdefault(s["uav"], []).append(s)
    for ss in by.values():
        ss.sort(key=lambda s: s["index"])
        assert [s["index"] for s in ss] == list(range(1, len(ss) + 1))
        for a, b in itertools.pairwise(ss):
            assert b["t_takeoff_s"] >= a["t_takeoff_s"] + a["duration_s"] + swap - 1e-6
            assert np.allclose(a["path"][-1], b["path"][0])
    return by


BASE = ["--range", RANGE, "--max-iterations", 30, "--battery-j", BATTERY, "-q"]


# --------------------------------------------------------------------------- tests
def test_one_uav_one_base_splits_into_checked_sorties(tmp_path, capsys):
    f, pts = deployment(tmp_path)
    code, _, err = run(["plan", f, "--start", "4000,4000", "--scenario", scenario(tmp_path),
                        *BASE, "--output", tmp_path / "o"], capsys)
    assert code == 0, err
    doc = json.loads((tmp_path / "o" / "plan.json").read_text())
    budget = BATTERY * (1 - RESERVE)
    check_sorties(doc, pts, [[4000, 4000]], budget)
    assert doc["n_sorties"] >= 2 and doc["budget_j"] == pytest.approx(budget)
    check_fleet(doc, 300.0)
    # the single flight would need more than one battery: the reference count is >= 2
    assert doc["reference"]["sorties_ref"] >= 2
    # stderr summary: sorties, UAVs, energy, makespan
    line = next(ln for ln in err.splitlines() if ln.startswith("sorties:"))
    assert f"{doc['n_sorties']} sorties" in line and "makespan" in line and "UAV" in line
    assert (tmp_path / "o" / "plan.png").stat().st_size > 0
    # the top level is the sorties joined in order (the timeline without swaps)
    joined = [p for s in doc["sorties"] for p in s["path"]]
    assert doc["path"] == joined
    assert doc["energy_j"]["total"] == pytest.approx(doc["energy_j_total"], rel=1e-12)


def test_two_bases_two_uavs_time_objective(tmp_path, capsys):
    f, pts = deployment(tmp_path, n=16, seed=5)
    bases = [[1000.0, 1000.0], [7000.0, 7000.0]]
    code, _, err = run(["plan", f, "--start", "1000,1000", "--scenario", scenario(tmp_path),
                        "--bases", "1000,1000;7000,7000", "--uavs", 2, "--swap-s", 120,
                        "--objective", "time", *BASE, "--output", tmp_path / "o"], capsys)
    assert code == 0, err
    doc = json.loads((tmp_path / "o" / "plan.json").read_text())
    check_sorties(doc, pts, bases, BATTERY * (1 - RESERVE))
    by = check_fleet(doc, 120.0)
    assert set(by) <= {1, 2} and doc["n_uavs"] == 2 and doc["objective"] == "time"
    assert np.allclose(doc["bases"], bases)


def test_max_iterations_alone_is_deterministic(tmp_path, capsys):
    f, _ = deployment(tmp_path, n=12, seed=6)
    docs = []
    for o in ("a", "b"):
        code, _, err = run(["plan", f, "--start", "4000,4000", "--uavs", 2, *BASE,
                            "--output", tmp_path / o], capsys)
        assert code == 0, err
        d = json.loads((tmp_path / o / "plan.json").read_text())
        d.pop("stats"), d.pop("sortie_search")      # clock readings
        docs.append(d)
    assert docs[0]["n_sorties"] >= 2 and docs[0] == docs[1]


def test_bases_from_a_file(tmp_path, capsys):
    f, pts = deployment(tmp_path, n=10, seed=8)
    bf = tmp_path / "bases.csv"
    bf.write_text("name,x,y\nnorth,4000,7000\nsouth,4000,1000\n")
    code, _, err = run(["plan", f, "--start", "4000,1000", "--scenario", scenario(tmp_path),
                        "--bases", bf, *BASE, "--output", tmp_path / "o"], capsys)
    assert code == 0, err
    doc = json.loads((tmp_path / "o" / "plan.json").read_text())
    check_sorties(doc, pts, [[4000, 7000], [4000, 1000]], BATTERY * (1 - RESERVE))


def test_unreachable_sensor_exits_3_naming_it(tmp_path, capsys):
    rng = np.random.default_rng(2)
    pts = np.vstack([np.round(rng.uniform(3000, 5000, (6, 2)), 3), [[40_000.0, 4000.0]]])
    ids = [f"s{i}" for i in range(6)] + ["far-away"]
    f = write_csv(tmp_path / "d.csv", pts, ids)
    out = tmp_path / "o"
    code, _, err = run(["plan", f, "--start", "4000,4000", "--scenario", scenario(tmp_path),
                        *BASE, "--output", out], capsys)
    assert code == 3
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and "far-away" in lines[0]
    # the energy it needs (a round trip of about 2 x 35.7 km) and the budget are named
    need = C_J_PER_M * 2 * (36_000 - RANGE) - C0_J
    nums = [float(x.replace(",", "")) for x in re.findall(r"(\d[\d,]*) J", lines[0])]
    assert any(abs(x - need) < 0.02 * need for x in nums)
    assert any(abs(x - BATTERY * (1 - RESERVE)) < 1 for x in nums)
    assert not out.exists() or not any(out.iterdir())


def _strip(doc):
    """The plan without its clock readings and the options it records (which differ)."""
    d = dict(doc)
    d.pop("stats")
    d["parameters"] = {k: v for k, v in d["parameters"].items() if k != "options"}
    return d


def test_a_plan_that_fits_is_todays_single_plan(tmp_path, capsys):
    f, _ = deployment(tmp_path, n=8, seed=1, span=3000.0)
    common = ["plan", f, "--range", RANGE, "--start", "1500,1500", "--max-iterations", 30, "-q"]
    code, _, err = run(common + ["--output", tmp_path / "a"], capsys)
    assert code == 0, err
    code, _, err2 = run(common + ["--battery-j", 300_000, "--reserve", 0.1, "--uavs", 3,
                                  "--bases", "0,0;3000,3000", "--objective", "time",
                                  "--output", tmp_path / "b"], capsys)
    assert code == 0, err2
    a = json.loads((tmp_path / "a" / "plan.json").read_text())
    b = json.loads((tmp_path / "b" / "plan.json").read_text())
    assert "sorties" not in a and "sorties" not in b
    assert _strip(a) == _strip(b)
    assert not list((tmp_path / "b").glob("plan_u*"))


def test_a_plan_just_over_the_budget_is_split(tmp_path, capsys):
    """The same deployment with a battery a little below its single plan's energy: sorties."""
    f, pts = deployment(tmp_path, n=8, seed=1, span=3000.0)
    common = ["plan", f, "--range", RANGE, "--start", "1500,1500", "--max-iterations", 30,
              "-q", "--scenario", scenario(tmp_path), "--reserve", 0]
    code, _, err = run(common + ["--output", tmp_path / "a"], capsys)
    assert code == 0, err
    single = json.loads((tmp_path / "a" / "plan.json").read_text())
    e = single["energy_j"]["total"]
    code, _, err = run(common + ["--battery-j", 0.9 * e, "--output", tmp_path / "b"], capsys)
    assert code == 0, err
    doc = json.loads((tmp_path / "b" / "plan.json").read_text())
    check_sorties(doc, pts, [[1500, 1500]], 0.9 * e)
    assert doc["n_sorties"] >= 2


def _geojson(path, n=10, seed=4, lat0=-38.15, lon0=144.36, span_m=4000.0):
    """Sensors in a square of ``span_m`` around (lat0, lon0) (local flat approximation)."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-span_m / 2, span_m / 2, (n, 2))
    lat = lat0 + xy[:, 1] / 111_320.0
    lon = lon0 + xy[:, 0] / (111_320.0 * math.cos(math.radians(lat0)))
    feats = [{"type": "Feature", "properties": {"id": f"g{i}"},
              "geometry": {"type": "Point", "coordinates": [float(lo), float(la)]}}
             for i, (la, lo) in enumerate(zip(lat, lon))]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))


def test_geographic_sorties_export_per_sortie_files(tmp_path, capsys):
    from pymavlink import mavwp

    g = tmp_path / "farm.geojson"
    _geojson(g)
    out = tmp_path / "o"
    code, _, err = run(["plan", g, "--range", RANGE, "--altitude", 40, "--start=-38.15,144.36",
                        "--bases=-38.15,144.36;-38.14,144.37",
                        "--uavs", 2, "--max-iterations", 30, "--battery-j", 80_000,
                        "--scenario", scenario(tmp_path), "--export", "all", "-q",
                        "--output", out], capsys)
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    assert doc["n_sorties"] >= 2
    stems = [f"plan_u{s['uav']}_s{s['index']}" for s in doc["sorties"]]
    assert sorted(p.stem for p in out.glob("*.plan")) == sorted(stems)
    assert sorted(p.stem for p in out.glob("*.waypoints")) == sorted(stems)
    for s, stem in zip(doc["sorties"], stems):
        assert len(s["path_latlon"]) == len(s["path"])
        la0, lo0 = s["path_latlon"][0]
        plan = json.loads((out / f"{stem}.plan").read_text())
        items = plan["mission"]["items"]
        home = plan["mission"]["plannedHomePosition"]
        assert abs(home[0] - la0) < 1e-7 and abs(home[1] - lo0) < 1e-7
        assert items[0]["command"] == 22          # take-off at the sortie's base
        loader = mavwp.MAVWPLoader()
        assert loader.load(str(out / f"{stem}.waypoints")) >= len(s["path"])
        assert abs(loader.wp(0).x - la0) < 1e-7 and abs(loader.wp(0).y - lo0) < 1e-7
    # MAVSDK's importers (PX4 heartbeat) read the first sortie's files back as written
    pytest.importorskip("mavsdk")
    from test_export import _mavsdk_import

    px4 = _mavsdk_import(out / f"{stems[0]}.plan", out / f"{stems[0]}.waypoints", autopilot=12)
    first = json.loads((out / f"{stems[0]}.plan").read_text())["mission"]["items"]
    assert [it["command"] for it in px4["plan"]] == [it["command"] for it in first]
    assert [it["command"] for it in px4["wpl"]][1:] == [it["command"] for it in first]
    # one KML with a Folder per sortie, valid against the KML 2.2 schema, ids unique
    import fastkml
    from lxml import etree

    xsd = Path(fastkml.__file__).parent / "schema" / "ogckml22.xsd"
    tree = etree.parse(str(out / "plan.kml"),
                       etree.XMLParser(recover=False, resolve_entities=False, no_network=True))
    etree.XMLSchema(etree.parse(str(xsd))).assertValid(tree)
    ids = tree.xpath("//@id")
    assert len(ids) == len(set(ids))
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    root = ET.parse(out / "plan.kml").getroot()
    folders = root.findall("k:Document/k:Folder", ns)
    assert [f.find("k:name", ns).text for f in folders] == \
        [f"UAV {s['uav']}, sortie {s['index']}" for s in doc["sorties"]]
    # one GeoJSON with a LineString per sortie
    gj = json.loads((out / "plan.geojson").read_text())
    lines = [f for f in gj["features"] if f["geometry"]["type"] == "LineString"]
    assert [(f["properties"]["uav"], f["properties"]["sortie"]) for f in lines] == \
        [(s["uav"], s["index"]) for s in doc["sorties"]]
    # one CSV with uav, sortie columns
    rows = list(csv.DictReader((out / "plan.csv").read_text().splitlines()))
    assert {(int(r["uav"]), int(r["sortie"])) for r in rows} == \
        {(s["uav"], s["index"]) for s in doc["sorties"]}


def ferry_deployment(tmp_path: Path) -> tuple[Path, tuple[float, float], tuple[float, float]]:
    """Two sensors (lat, lon CSV) that need a ferry flight with range 1,500 m from base A
    (returned second) and base B (third): "west" 8 km west of A, "north" 9 km north of B,
    B 20 km east of A."""
    lat0, lon0 = -38.1, 144.3
    mlon = 111_320.0 * math.cos(math.radians(lat0))

    def ll(x, y):
        return lat0 + y / 111_000.0, lon0 + x / mlon

    (w, n, b) = ll(-8000, 0), ll(20000, 9000), ll(20000, 0)
    sensors = tmp_path / "s.csv"
    sensors.write_text(f"id,lat,lon\nwest,{w[0]:.6f},{w[1]:.6f}\nnorth,{n[0]:.6f},{n[1]:.6f}\n")
    return sensors, (lat0, lon0), b


def test_a_ferry_flight_is_reported_and_exported_base_to_base(tmp_path, capsys):
    """A sensor only a round trip from base B reaches, one UAV at base A that cannot end its
    one sortie at B: the plan has a ferry A -> B (no sensor), marked in the report, and its
    .plan / .waypoints (pymavlink) fly take-off at A, land at B; the KML stays valid."""
    from pymavlink import mavwp

    sensors, (lat0, lon0), b = ferry_deployment(tmp_path)
    bases = tmp_path / "b.csv"
    bases.write_text(f"name,lat,lon\nA,{lat0},{lon0}\nB,{b[0]:.6f},{b[1]:.6f}\n")
    out = tmp_path / "o"
    code, _, err = run(["plan", sensors, "--range", 1500, "--altitude", 60,
                        f"--start={lat0},{lon0}", "--bases", bases, "--max-iterations", 20,
                        "--export", "all", "--output", out], capsys)
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    ferries = [s for s in doc["sorties"] if not s["sensors"]]
    assert len(ferries) == 1 and err.count("ferry (no sensor)") == 1
    from dronemule.plotting.html import map_data

    labels = [t["label"] for t in map_data(doc)["tracks"]]   # plan.html's tooltips
    assert [x for x in labels if x.endswith("ferry (no sensor)")] == \
        [f"UAV {ferries[0]['uav']}, sortie {ferries[0]['index']}, ferry (no sensor)"]
    assert "ferry (no sensor)" in (out / "plan.html").read_text()
    f = ferries[0]
    assert f["schedule"] == [] and len(f["path"]) == 2 and sum(f["holds_s"]) == 0
    (la0, lo0), (la1, lo1) = f["path_latlon"]
    assert math.dist((la0, lo0), (lat0, lon0)) < 1e-6 and math.dist((la1, lo1), b) < 1e-5
    stem = f"plan_u{f['uav']}_s{f['index']}"
    items = json.loads((out / f"{stem}.plan").read_text())["mission"]["items"]
    assert items[0]["command"] == 22 and items[-1]["command"] == 21   # take-off, land
    assert math.dist(items[-1]["params"][4:6], (la1, lo1)) < 1e-7
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(out / f"{stem}.waypoints")) == 4  # home, take-off, speed, land
    last = loader.wp(loader.count() - 1)
    assert last.command == 21 and math.dist((last.x, last.y), (la1, lo1)) < 1e-7
    # every sensor collected by a sortie whose path comes within its horizontal range
    xy = {s["id"]: np.array([s["x"], s["y"]], float) for s in doc["sensors"]}
    rho = math.sqrt(1500.0**2 - 60.0**2)
    for s in doc["sorties"]:
        path = np.asarray(s["path"], float)
        for sid in s["sensors"]:
            c = xy[sid]
            d = min(float(np.hypot(*(c - (a + np.clip((c - a) @ (q - a) / max((q - a) @ (q - a),
                                                                             1e-300), 0, 1)
                                         * (q - a)))))
                    for a, q in zip(path[:-1], path[1:]))
            assert d <= rho * (1 + 1e-9), (sid, d)
    assert sorted(x for s in doc["sorties"] for x in s["sensors"]) == ["north", "west"]
    import fastkml
    from lxml import etree

    xsd = Path(fastkml.__file__).parent / "schema" / "ogckml22.xsd"
    tree = etree.parse(str(out / "plan.kml"),
                       etree.XMLParser(recover=False, resolve_entities=False, no_network=True))
    etree.XMLSchema(etree.parse(str(xsd))).assertValid(tree)


def test_sorties_plan_html_in_chromium(tmp_path, capsys):
    """plan.html of a CLI sorties plan draws one line per sortie."""
    from browser import chromium, console_errors, overlay_paths, wait_for

    f, _ = deployment(tmp_path, n=10, seed=8)
    out = tmp_path / "o"
    code, _, err = run(["plan", f, "--start", "4000,4000", "--scenario", scenario(tmp_path),
                        "--uavs", 2, *BASE, "--output", out], capsys)
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    with chromium() as d:
        d.get((out / "plan.html").resolve().as_uri())
        wait_for(lambda: overlay_paths(d, "dm-track"), 30, "tracks drawn")
        assert len(overlay_paths(d, "dm-track")) == doc["n_sorties"]
        assert console_errors(d) == []


@pytest.mark.parametrize("extra,field", [
    (["--reserve", "1"], "reserve"), (["--reserve", "-0.1"], "reserve"),
    (["--uavs", "0"], "uavs"), (["--battery-j", "0"], "battery-j"),
    (["--battery-j", "-5"], "battery-j"), (["--bases", "1,2;3"], "bases"),
    (["--bases", "north"], "bases"), (["--swap-s", "-1"], "swap-s")])
def test_bad_options_exit_2(tmp_path, capsys, extra, field):
    f, _ = deployment(tmp_path, n=4)
    out = tmp_path / "o"
    code, _, err = run(["plan", f, "--range", RANGE, "--start", "0,0", "--output", out,
                        *extra], capsys)
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and field in lines[0]
    assert not (out / "plan.json").exists()


def test_web_offers_the_options_and_serves_sortie_files(tmp_path):
    """GET /api/options lists the new options; a sorties plan offers its per-sortie files
    (and only names of the fixed pattern); --bases cannot name a server file."""
    from browser import wait_for
    from starlette.testclient import TestClient

    from dronemule.web.app import create_app

    g = tmp_path / "farm.geojson"
    _geojson(g)
    with TestClient(create_app(jobs=1, allowed_hosts=None)) as c:
        names = {o["name"] for o in c.get("/api/options").json()["plan"]}
        assert {"battery_j", "reserve", "bases", "uavs", "swap_s", "objective"} <= names
        fields = {"range": RANGE, "altitude": 40, "start": "-38.15,144.36",
                  "bases": "-38.15,144.36;-38.14,144.37", "uavs": 2, "max_iterations": 30,
                  "battery_j": 80_000}
        bad = c.post("/api/plans", files={"sensors": ("farm.geojson", g.read_bytes())},
                     data={**{k: str(v) for k, v in fields.items()}, "bases": str(g)})
        assert bad.status_code == 400 and "bases" in bad.json()["error"]
        r = c.post("/api/plans", files={"sensors": ("farm.geojson", g.read_bytes())},
                   data={k: str(v) for k, v in fields.items()})
        assert r.status_code == 202, r.text
        url = f"/api/plans/{r.json()['id']}"
        body = wait_for(lambda: (b := c.get(url).json())["status"] in
                        ("done", "failed", "stopped") and b, 120, "the plan", step=0.2)
        assert body["status"] == "done", body
        stems = [f"plan_u{s['uav']}_s{s['index']}" for s in body["plan"]["sorties"]]
        assert len(stems) >= 2
        for stem in stems:
            for suffix in (".plan", ".waypoints"):
                assert stem + suffix in body["files"]
                got = c.get(f"{url}/files/{stem}{suffix}")
                assert got.status_code == 200 and len(got.content) > 0
        assert json.loads(c.get(f"{url}/files/{stems[0]}.plan").content)["fileType"] == "Plan"
        for name in ("plan_u1_s1.json", "plan_u1_s99.plan", "plan_u1_s1.plan.bak",
                     "..%2Fplan_u1_s1.plan", "plan_ux_s1.plan"):
            assert c.get(f"{url}/files/{name}").status_code == 404, name


def test_a_sortie_failing_its_check_is_an_internal_error(tmp_path, capsys, monkeypatch):
    """The independent check runs before writing: a sortie over the budget it is checked
    against (here half the real one) is exit 1 with nothing written."""
    import dronemule.mission.sortie_mission as sortie_mission

    real = sortie_mission.plan_split_mission

    def halved(*a, **kw):
        m = real(*a, **kw)
        chk = dict(m.sortie_check)
        chk["budget_j"] = 0.5 * chk["budget_j"]
        return m.replace(sortie_check=chk)

    monkeypatch.setattr(sortie_mission, "plan_split_mission", halved)
    f, _ = deployment(tmp_path, n=10, seed=8)
    out = tmp_path / "o"
    code, _, err = run(["plan", f, "--start", "4000,4000", *BASE, "--output", out], capsys)
    assert code == 1 and "internal error" in err and "budget" in err
    assert not (out / "plan.json").exists()


def test_ctrl_c_during_the_split_writes_the_plain_split(tmp_path, capsys, monkeypatch):
    """Ctrl-C while the sorties are searched keeps a plan: the plain split of the tour so far,
    still checked sortie by sortie (not a partial or over-budget plan)."""
    import dronemule.planning.sorties.sortie_search as sorties_mod

    real = sorties_mod.plan_sorties
    calls = []

    def interrupted_search(*a, **kw):
        calls.append(kw.get("improve", True))
        if kw.get("improve", True):
            raise KeyboardInterrupt
        return real(*a, **kw)

    monkeypatch.setattr(sorties_mod, "plan_sorties", interrupted_search)
    f, pts = deployment(tmp_path)
    code, _, err = run(["plan", f, "--start", "4000,4000", "--scenario", scenario(tmp_path),
                        *BASE, "--output", tmp_path / "o"], capsys)
    assert code == 130, err                 # interrupted, the best plan written
    assert calls == [True, False]           # the search, then the plain split
    assert "interrupted" in err
    doc = json.loads((tmp_path / "o" / "plan.json").read_text())
    check_sorties(doc, pts, [[4000, 4000]], BATTERY * (1 - RESERVE))
    assert doc["stats"]["interrupted"] is True and doc["interrupted"] is True


def test_sorties_reoptimised_on_a_dask_scheduler(tmp_path, capsys):
    """--dask ADDRESS: the sorties' re-optimisation runs on that scheduler (a loopback one)."""
    distributed = pytest.importorskip("distributed")
    f, pts = deployment(tmp_path)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp://", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        code, _, err = run(["plan", f, "--start", "4000,4000", "--scenario", scenario(tmp_path),
                            *BASE, "--dask", cluster.scheduler_address,
                            "--output", tmp_path / "o"], capsys)
        assert code == 0, err
        with distributed.Client(cluster.scheduler_address) as c:
            names = c.run_on_scheduler(lambda dask_scheduler: list(dask_scheduler.task_prefixes))
        assert any("reopt" in n for n in names), names    # the sorties' re-optimisation ran there
    doc = json.loads((tmp_path / "o" / "plan.json").read_text())
    check_sorties(doc, pts, [[4000, 4000]], BATTERY * (1 - RESERVE))


def test_bad_dask_address_exit_2(tmp_path, capsys):
    f, _ = deployment(tmp_path)
    code, _, err = run(["plan", f, "--start", "4000,4000", *BASE, "--dask", "not an address",
                        "--output", tmp_path / "o"], capsys)
    assert code == 2 and err.startswith("error:") and "--dask" in err


def test_python_plan_mission_gives_the_command_line_sorties(tmp_path, capsys):
    """One planning entry: ``plan_mission`` from Python with the options of the command line
    (bases, two UAVs, a seed, an iteration budget) gives the same sorties as ``dronemule
    plan``, and they pass the independent check."""
    from dronemule import MaxIterations, PlanOptions, load_deployment, plan_mission
    from dronemule.energy.model import load_scenario

    f, _ = deployment(tmp_path, n=14, seed=3)
    sc = scenario(tmp_path)
    out = tmp_path / "cli"
    code, _, err = run(["plan", f, "--start", "4000,4000", "--range", RANGE, "--bases",
                        "4000,4000;2000,6000", "--uavs", 2, "--seed", 1, "--max-iterations", 40,
                        "--scenario", sc, "--battery-j", BATTERY, "-q", "--output", out],
                       capsys)
    assert code == 0, err
    cli = json.loads((out / "plan.json").read_text())
    dep = load_deployment(f, range_m=RANGE, start=(4000, 4000))
    mission = plan_mission(dep, PlanOptions(seed=1, bases=[(4000, 4000), (2000, 6000)], uavs=2,
                                            battery_j=BATTERY),
                           scenario=load_scenario(sc), stop=MaxIterations(40))
    doc = mission.to_dict()
    assert len(cli["sorties"]) >= 2 and doc["sorties"] == cli["sorties"]
    assert doc["makespan_s"] == cli["makespan_s"]
    check_sorties(doc, dep.problem.centers, [(4000, 4000), (2000, 6000)], BATTERY * (1 - RESERVE))
