"""No-fly zones and the operating fence, end to end: plans that route around zones and stay
inside the fence, checked independently (pyproj for positions, shapely in UTM for the legs,
the windows re-simulated from plan.json alone), and the input errors.

The deployment is ``examples/airfield*`` (40 probes on a farm west of Geelong, an airfield
strip 9 km x 1.2 km across the middle, five smaller zones, a fence with a notch; four probes
stand inside a zone with a range that reaches out of it).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from pyproj import Transformer

from checks import flight_clock, position
from dronemule import InfeasibleError, PlanOptions, Problem, load_deployment, plan_mission, solve
from dronemule.cli import main
from dronemule.planning.core.stop import MaxIterations
from dronemule.planning.core.zones import Zones

EX = Path(__file__).resolve().parent.parent / "examples"
SENSORS, KML = EX / "airfield.geojson", EX / "airfield.kml"
NO_FLY, FENCE, BASES = EX / "airfield-no-fly.geojson", EX / "airfield-fence.geojson", \
    EX / "airfield-bases.csv"
START = "-38.0910169,144.0614153"           # the home base of airfield-bases.csv
UTM = Transformer.from_crs("EPSG:4326", "EPSG:32755", always_xy=True)   # UTM 55S


def _utm(lat, lon):
    x, y = UTM.transform(np.asarray(lon, float), np.asarray(lat, float))
    return np.column_stack([np.atleast_1d(x), np.atleast_1d(y)])


def _areas():
    """The zones and the fence as given, in UTM (read with json, not dronemule)."""
    zones = {}
    for f in json.loads(NO_FLY.read_text())["features"]:
        ring = np.asarray(f["geometry"]["coordinates"][0], float)
        zones[f["properties"]["name"]] = shapely.Polygon(_utm(ring[:, 1], ring[:, 0]))
    ring = np.asarray(json.loads(FENCE.read_text())["features"][0]["geometry"]
                      ["coordinates"][0], float)
    return zones, shapely.Polygon(_utm(ring[:, 1], ring[:, 0]))


def _check_flight(path_latlon, zones, fence):
    """No leg meets a zone shrunk by 0.5 m; every leg inside the fence grown by 0.5 m."""
    p = _utm(*np.asarray(path_latlon, float).T)
    grown = fence.buffer(0.5)
    for k, (a, b) in enumerate(zip(p[:-1], p[1:])):
        if np.allclose(a, b):
            continue
        leg = shapely.LineString([a, b])
        for name, z in zones.items():
            assert not leg.intersects(z.buffer(-0.5)), f"leg {k} enters {name}"
        assert grown.covers(leg), f"leg {k} leaves the fence"


def _check_windows(flight, sensors_by_id, v):
    """Every window of the flight: the UAV within the sensor's range (horizontal, at the
    flight's altitude: slant range less the altitude) during the whole window."""
    path = _utm(*np.asarray(flight["path_latlon"], float).T)
    arr, dep = flight_clock(path, flight["holds_s"], v)
    t0 = float(flight.get("t_takeoff_s", 0.0))
    for w in flight["schedule"]:
        s = sensors_by_id[w["id"]]
        c = _utm(s["lat"], s["lon"])[0]
        reach = math.sqrt(s["range_m"] ** 2 - s["alt"] ** 2)
        for f in np.linspace(0.0, 1.0, 9):
            t = w["t_start_s"] + f * (w["t_end_s"] - w["t_start_s"]) - t0
            q = position(t, path, arr, dep)
            assert math.dist(q, c) <= reach + 1e-3, (w["id"], t)


def _plan(tmp_path, *extra, sensors=SENSORS, name="out"):
    out = tmp_path / name
    code = main(["plan", str(sensors), "--range", "500", "--altitude", "60", "--start", START,
                 "--no-fly", str(NO_FLY), "--fence", str(FENCE), "--max-iterations", "10",
                 "--time-limit", "120", "--quiet", "--output", str(out), *extra])
    return code, out


@pytest.fixture(scope="module")
def sortie_plan(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("airfield")
    code, out = _plan(tmp, "--bases", str(BASES), "--export", "all", "--max-iterations", "3",
                      "--time-limit", "8")
    assert code == 0
    return out


def test_airfield_sorties_avoid_zones_and_stay_in_fence(sortie_plan):
    doc = json.loads((sortie_plan / "plan.json").read_text())
    zones, fence = _areas()
    assert len(zones) == 6 and doc["airspace"]["buffer_m"] == 5.0
    assert len(doc["sorties"]) >= 2            # the default battery does not cover 40 probes
    ids = {s["id"]: {**s, "alt": 60.0} for s in doc["sensors"]}
    seen = []
    for s in doc["sorties"]:
        _check_flight(s["path_latlon"], zones, fence)
        _check_windows(s, ids, doc["speed_mps"])
        seen += [w["id"] for w in s["schedule"]]
    assert sorted(seen) == sorted(ids)
    # the probes inside a zone are collected from the part of their region outside it
    inside = [i for i, s in ids.items()
              if any(z.contains(shapely.Point(_utm(s["lat"], s["lon"])[0]))
                     for z in zones.values())]
    assert len(inside) == 4


def test_airfield_plan_files_carry_geofence_and_rally(sortie_plan):
    zones, _ = _areas()
    given = {f["properties"]["name"]: f["geometry"]["coordinates"][0][:-1]
             for f in json.loads(NO_FLY.read_text())["features"]}
    plans = sorted(sortie_plan.glob("*.plan"))
    assert plans
    for p in plans:
        gf = json.loads(p.read_text())["geoFence"]
        excl = [q["polygon"] for q in gf["polygons"] if not q["inclusion"]]
        incl = [q["polygon"] for q in gf["polygons"] if q["inclusion"]]
        assert len(excl) == 6 and len(incl) == 1
        want = sorted(tuple((round(la, 7), round(lo, 7)) for lo, la in r)
                      for r in given.values())
        got = sorted(tuple((round(la, 7), round(lo, 7)) for la, lo in r) for r in excl)
        assert got == want               # the zones' own vertices, as given
        rally = json.loads(p.read_text())["rallyPoints"]["points"]
        assert len(rally) == 2           # one per base


def test_sensor_inside_airfield_with_small_range_exits_3(tmp_path, capsys):
    doc = json.loads(SENSORS.read_text())
    # the airfield's centre in examples/generate.py: (8000, 5500) m from the farm's corner
    lat = -38.10 + 5500 / 111_320.0
    lon = 144.05 + 8000 / (111_320.0 * math.cos(math.radians(-38.10)))
    doc["features"].append({"type": "Feature", "geometry": {"type": "Point",
                                                            "coordinates": [lon, lat]},
                            "properties": {"id": "tower-probe", "range_m": 200}})
    f = tmp_path / "with-tower.geojson"
    f.write_text(json.dumps(doc))
    code, out = _plan(tmp_path, sensors=f)
    err = capsys.readouterr().err
    assert code == 3
    assert "tower-probe" in err and "Airfield" in err and err.startswith("error:")
    assert not out.exists()


def test_kml_sensors_give_the_geojson_plan(tmp_path):
    c1, o1 = _plan(tmp_path, "--battery-j", "2e6", name="geojson")   # one flight
    c2, o2 = _plan(tmp_path, "--battery-j", "2e6", sensors=KML, name="kml")
    assert c1 == c2 == 0
    d1 = json.loads((o1 / "plan.json").read_text())
    d2 = json.loads((o2 / "plan.json").read_text())
    assert d1["path_latlon"] == d2["path_latlon"]
    assert d1["holds_s"] == d2["holds_s"]
    zones, fence = _areas()
    _check_flight(d1["path_latlon"], zones, fence)


@pytest.mark.parametrize("where,field", [("-38.0505,144.1414", "start"),
                                         ("-38.2,144.1", "start")])
def test_start_inside_a_zone_or_outside_the_fence_exits_2(tmp_path, capsys, where, field):
    out = tmp_path / "o"
    code = main(["plan", str(SENSORS), "--range", "500", "--altitude", "60", "--start", where,
                 "--no-fly", str(NO_FLY), "--fence", str(FENCE), "--max-iterations", "5",
                 "--quiet", "--output", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error:") and "--start" in err
    assert ("no-fly zone 'Airfield'" in err) or ("outside the operating fence" in err)
    assert not out.exists()


def test_base_within_the_buffer_exits_2(tmp_path, capsys):
    # a base 3 m south of the substation (12300..12700 x 2300..2700 m of generate.py)
    lat = -38.10 + 2297 / 111_320.0
    lon = 144.05 + 12500 / (111_320.0 * math.cos(math.radians(-38.10)))
    code, out = _plan(tmp_path, f"--bases={START};{lat:.7f},{lon:.7f}")
    err = capsys.readouterr().err
    assert code == 2 and "Substation" in err and "--zone-buffer" in err
    assert not out.exists()


# ---------------------------------------------------------------------- library, in the plane
def _wall_problem():
    """Sensors on both sides of a wall with a gap at its top; start and end on the left."""
    wall = np.array([[400.0, -200.0], [600.0, -200.0], [600.0, 800.0], [400.0, 800.0]])
    c = np.array([[100.0, 0.0], [900.0, 0.0], [900.0, 600.0], [100.0, 600.0],
                  [500.0, 0.0]])   # the last one inside the wall, its region reaching out
    r = np.array([60.0, 60.0, 60.0, 60.0, 150.0])
    zones = Zones((wall,), names=("wall",), buffer_m=5.0)
    return Problem.from_points(c, r, (0.0, 0.0), (0.0, 300.0), ids=list("abcde")).with_zones(
        zones), wall


@pytest.mark.parametrize("method", ["paper", "exact", "best"])
def test_every_method_routes_around_a_wall(method):
    pr, wall = _wall_problem()
    res = solve(pr, method, stop=MaxIterations(20), seed=1)
    p = np.asarray(res.path)
    poly = shapely.Polygon(wall)
    for a, b in zip(p[:-1], p[1:]):
        if not np.allclose(a, b):
            assert shapely.LineString([a, b]).distance(poly) >= 5.0 - 0.02
    line = shapely.LineString(p)
    for (x, y), rr in zip(pr.centers, pr.radii):
        assert line.distance(shapely.Point(x, y)) <= rr + 1e-6
    assert res.feasible
    # routed, so longer than the same plan in open airspace
    assert res.length >= solve(pr.with_zones(None), method, stop=MaxIterations(20),
                               seed=1).length - 1e-6


def test_region_entirely_inside_zones_is_infeasible():
    wall = np.array([[400.0, -200.0], [600.0, -200.0], [600.0, 800.0], [400.0, 800.0]])
    pr = Problem.from_points([[500.0, 300.0]], [50.0], (0.0, 0.0), (0.0, 300.0),
                             ids=["deep"]).with_zones(Zones((wall,), names=("wall",)))
    with pytest.raises(InfeasibleError, match="deep.*wall"):
        solve(pr, "best", stop=MaxIterations(5))


def test_plan_mission_with_zones_is_deterministic():
    dep = load_deployment(SENSORS, range_m=500, altitude=60, start=(-38.0910169, 144.0614153),
                          no_fly=[NO_FLY], fence=FENCE)
    o = PlanOptions(seed=3, battery_j=2e6)
    m1 = plan_mission(dep, o, stop=MaxIterations(5))
    m2 = plan_mission(dep, o, stop=MaxIterations(5))
    assert np.array_equal(m1.result.path, m2.result.path)
    assert not m1.sorties
    zones, fence = _areas()
    _check_flight(m1.to_dict()["path_latlon"], zones, fence)


@pytest.mark.timeout(90)
def test_mavsdk_reads_the_airfield_geofence_and_a_rally_point_per_base(sortie_plan):
    from test_export_airspace import _mavsdk_geofence

    given = json.loads(NO_FLY.read_text())["features"]
    n_vertices = sum(len(f["geometry"]["coordinates"][0]) - 1 for f in given)
    n_fence = len(json.loads(FENCE.read_text())["features"][0]["geometry"]["coordinates"][0]) - 1
    bases = [ln.split(",") for ln in BASES.read_text().splitlines()[1:]]
    plan = sorted(sortie_plan.glob("plan_u1_s*.plan"))[0]
    out = _mavsdk_geofence(plan, 3)
    fence = out["fence"]
    assert len(fence) == n_vertices + n_fence
    assert [it["command"] for it in fence].count(5002) == n_vertices     # exclusion vertices
    assert [it["command"] for it in fence].count(5001) == n_fence        # inclusion vertices
    assert all(it["mission_type"] == 1 for it in fence)
    rally = out["rally"]
    assert len(rally) == len(bases) and all(it["command"] == 5100 for it in rally)
    for it, (_, la, lo) in zip(rally, bases):
        assert abs(it["x"] * 1e-7 - float(la)) < 1e-6 and abs(it["y"] * 1e-7 - float(lo)) < 1e-6
    assert len(out["plan"]) > 3                                        # the mission is there


@pytest.mark.parametrize("extra", [["--uavs", "2", "--objective", "time"],
                                   ["--ideal-upload", "--channels", "2"]],
                         ids=["fleet-time", "ideal-upload"])
def test_airfield_fleet_and_ideal_upload_sorties_avoid_zones(tmp_path, extra):
    # a clock, not iterations, bounds these (validity is checked, not the plan itself)
    code, out = _plan(tmp_path, "--bases", str(BASES), "--max-iterations", "2", "--time-limit",
                      "8", *extra)
    assert code == 0
    doc = json.loads((out / "plan.json").read_text())
    zones, fence = _areas()
    assert len(doc["sorties"]) >= 2
    for s in doc["sorties"]:
        _check_flight(s["path_latlon"], zones, fence)
