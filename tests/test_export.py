"""Flight-plan export, checked with the real readers.

pymavlink's MAVWPLoader reads the .waypoints; MAVSDK (>= 4) MissionRaw imports the .plan and
the .waypoints (in a child process, with a pymavlink heartbeat over loopback UDP, so that a
hang is killed by a timeout); geojson validates the GeoJSON; lxml (strict) and the KML 2.2
XSD that fastkml ships validate the KML. Each test also checks the content: number and order
of the items and coordinates within 1e-7 degrees of the mission.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dronemule.errors import InputError
from dronemule.mission.export import (
    FORMATS,
    FlightPlan,
    FlightPlanSensor,
    export_all,
    geojson_writer,
    kml,
    parse_export_list,
    qgc_plan,
    wpl,
)
from dronemule.mission.projection import LocalProjection, geodesic_distance_to_path

DEG_TOL = 1e-7
ALT, HOME_AMSL, SPEED = 40.0, 85.0, 12.0

# --------------------------------------------------------------------------- deployment


def _deployment(seed=11, n=9):
    """Sensors on farmland near Geelong, Victoria, and a planner-like plan.json dict."""
    rng = np.random.default_rng(seed)
    glat, glon = np.meshgrid(np.linspace(-38.165, -38.135, 3), np.linspace(144.34, 144.38, 3))
    lat = glat.ravel()[:n] + rng.uniform(-0.002, 0.002, n)
    lon = glon.ravel()[:n] + rng.uniform(-0.002, 0.002, n)
    ranges = rng.uniform(80.0, 150.0, n)
    ids = ["1", "a b", "a_b", "pump/7", "ü-node", "s5", "s6", "s7", "s8"][:n]
    start_ll = (-38.17, 144.33)  # farm gate
    proj = LocalProjection.for_points(np.append(lat, start_ll[0]), np.append(lon, start_ll[1]))
    x, y = proj.to_xy(lat, lon)
    sx, sy = proj.to_xy(*start_ll)
    return proj, ids, lat, lon, x, y, ranges, np.array([sx, sy])


def _plan(closed, include_return=False):
    proj, ids, lat, lon, x, y, ranges, start = _deployment()
    radii = np.sqrt(ranges**2 - ALT**2)
    left = list(range(len(ids)))
    cur, path, sensors = start, [start.tolist()], []
    while left:  # nearest neighbour; one vertex inside each sensor's disk
        j = min(left, key=lambda k: np.hypot(*(np.array([x[k], y[k]]) - cur)))
        left.remove(j)
        c = np.array([x[j], y[j]])
        v = c + (cur - c) / np.hypot(*(cur - c)) * 0.5 * radii[j]
        sensors.append({"id": ids[j], "x": float(x[j]), "y": float(y[j]),
                        "range_m": float(ranges[j]), "segment": len(path) - 1,
                        "served_at": v.tolist()})
        path.append(v.tolist())
        cur = v
    end = start if closed else start + np.array([2500.0, 300.0])
    if not closed or include_return:
        path.append(end.tolist())
    plan = {"method": "test", "closed": closed, "start": start.tolist(), "end": end.tolist(),
            "path": path, "length_m": 0.0, "sensors": sensors,
            "parameters": {"altitude_m": ALT, "speed_mps": SPEED}}
    return plan, proj


def _mission(closed=False, **kw):
    plan, proj = _plan(closed, **kw)
    return FlightPlan.from_plan(plan, proj, home_amsl_m=HOME_AMSL), plan, proj


@pytest.fixture(params=[False, True], ids=["open", "closed"])
def mission(request):
    return _mission(request.param)[0]


def _expected_items(m):
    """(command, frame, lat, lon, alt) of the mission items after home, in order."""
    out = [(22, 3, m.lat[0], m.lon[0], ALT), (178, 2, None, None, None)]
    out += [(16, 3, m.lat[i], m.lon[i], ALT) for i in range(1, m.n - 1)]
    out.append((20, 2, None, None, None) if m.closed else (21, 3, m.lat[-1], m.lon[-1], 0.0))
    return out


# --------------------------------------------------------------------------- FlightPlan


def test_from_plan_attribution_and_normalisation():
    m, plan, proj = _mission(closed=False)
    assert m.n == len(plan["path"]) and m.roles[0] == "takeoff" and m.roles[-1] == "land"
    assert set(m.roles[1:-1]) == {"waypoint"}
    # each sensor's vertex is inside its disk, nearer than the leg's start: served there
    for s in plan["sensors"]:
        assert m.served_by(s["id"]) == s["segment"] + 1
    assert sum(len(v) for v in m.serves) == len(plan["sensors"])
    lat, lon = proj.to_latlon(np.array(plan["path"])[:, 0], np.array(plan["path"])[:, 1])
    np.testing.assert_allclose(m.lat, lat, atol=1e-12)
    np.testing.assert_allclose(m.lon, lon, atol=1e-12)
    assert m.altitude_m == ALT and m.cruise_speed_mps == SPEED and m.home_amsl_m == HOME_AMSL
    assert m.crs == proj.crs
    # the slant ranges are respected geodesically at altitude ALT
    sl = np.array([s.lat for s in m.sensors])
    so = np.array([s.lon for s in m.sensors])
    r = np.array([s.range_m for s in m.sensors])
    assert np.all(geodesic_distance_to_path(sl, so, m.lat, m.lon) <= np.sqrt(r**2 - ALT**2))

    # closed tour: the return to start is appended, or kept when given
    c1 = _mission(closed=True)[0]
    c2 = _mission(closed=True, include_return=True)[0]
    assert c1.n == c2.n == len(plan["path"])
    assert c1.lat[-1] == c1.lat[0] and c1.roles[-1] == "return"
    np.testing.assert_array_equal(c1.lat, c2.lat)

    # a leg whose *start* is nearer the sensor serves it at its start; no segment: nearest leg
    p0 = {"method": "t", "closed": False, "start": [0, 0], "end": [1000, 0],
          "path": [[0, 0], [400, 0], [1000, 0]],
          "sensors": [{"id": "near-start", "x": 380, "y": 50, "range_m": 100, "segment": 1},
                      {"id": "no-seg", "x": 900, "y": 30, "range_m": 100},
                      {"id": "unserved", "x": 5, "y": 900, "range_m": 100, "segment": -1}],
          "parameters": {"altitude": 30}}
    m0 = FlightPlan.from_plan(p0, proj)
    assert m0.serves == ((), ("near-start",), ("no-seg",))
    assert m0.served_by("unserved") is None
    # a path without its start gets it prepended, segment numbers shift along
    p1 = dict(p0, path=[[400, 0], [1000, 0]],
              sensors=[{"id": "q", "x": 950, "y": 10, "range_m": 100, "segment": 0}])
    m1 = FlightPlan.from_plan(p1, proj)
    assert m1.n == 3 and m1.serves == ((), (), ("q",))


@pytest.mark.parametrize("change,message", [
    ({"parameters": {}}, "no flight altitude"),
    ({"parameters": {"altitude_m": 0}}, "must be > 0"),
    ({"path": [[0, 0], [float("nan"), 1]]}, "not finite"),
    ({"path": [[0, 0, 0]]}, "list of \\[x, y\\]"),
    ({"sensors": [{"id": "a", "x": 1, "y": 1, "range_m": 50, "segment": 9}]}, "not a leg"),
    ({"sensors": [{"id": "a", "x": 1, "y": 1, "range_m": 50, "segment": "x"}]}, "integer"),
    ({"sensors": [{"id": "a", "x": 1, "y": 1, "range_m": -1, "segment": 0}]}, "range"),
    ({"sensors": [{"id": "a", "x": 1, "y": 1}, {"id": "a", "x": 2, "y": 2}]}, "duplicate"),
])
def test_from_plan_bad_input(change, message):
    base = {"method": "t", "closed": False, "start": [0, 0], "end": [100, 0],
            "path": [[0, 0], [100, 0]], "sensors": [], "parameters": {"altitude_m": 30}}
    proj = LocalProjection.for_points([-38.15], [144.36])
    base.update(change)
    with pytest.raises(InputError, match=message):
        FlightPlan.from_plan(base, proj)


# --------------------------------------------------------------------------- .plan


def _strict_json(path):
    def no_constant(tok):
        raise AssertionError(f"non-JSON token {tok}")
    return json.loads(Path(path).read_text(encoding="utf-8"), parse_constant=no_constant)


def test_qgc_plan_structure(tmp_path, mission):
    m = mission
    p = qgc_plan.write(m, tmp_path / "m.plan")
    doc = _strict_json(p)
    assert doc["fileType"] == "Plan" and doc["version"] == 1 and doc["groundStation"]
    assert doc["geoFence"] == {"circles": [], "polygons": [], "version": 2}
    assert doc["rallyPoints"] == {"points": [], "version": 2}
    ms = doc["mission"]
    assert ms["version"] == 2 and ms["firmwareType"] == 3 and ms["vehicleType"] == 2
    assert ms["cruiseSpeed"] == SPEED and ms["globalPlanAltitudeMode"] == 1
    home = ms["plannedHomePosition"]
    assert abs(home[0] - m.lat[0]) < DEG_TOL and abs(home[1] - m.lon[0]) < DEG_TOL
    assert home[2] == HOME_AMSL
    items = ms["items"]
    exp = _expected_items(m)
    assert len(items) == len(exp) == m.n + 1
    assert [it["doJumpId"] for it in items] == list(range(1, len(items) + 1))
    for it, (cmd, frame, la, lo, alt) in zip(items, exp):
        assert it["type"] == "SimpleItem" and it["autoContinue"] is True
        assert it["command"] == cmd and it["frame"] == frame
        assert len(it["params"]) == 7
        if la is None:
            assert "Altitude" not in it and "AltitudeMode" not in it
        else:
            assert abs(it["params"][4] - la) < DEG_TOL and abs(it["params"][5] - lo) < DEG_TOL
            assert it["params"][6] == alt == it["Altitude"] and it["AltitudeMode"] == 1
            assert it["params"][3] is None  # yaw: NaN written as null
            assert "AMSLAltAboveTerrain" in it
    assert items[1]["params"][:3] == [1, SPEED, -1]
    # home is not an item (MAVSDK adds it for ArduPilot)
    assert items[0]["command"] == 22
    assert all(it["command"] != 16 or it["frame"] == 3 for it in items)
    assert "NaN" not in p.read_text()


# --------------------------------------------------------------------------- .waypoints


def test_wpl_text_and_pymavlink(tmp_path, mission):
    from pymavlink import mavwp

    m = mission
    p = wpl.write(m, tmp_path / "m.waypoints")
    raw = p.read_bytes()
    assert b"\r" not in raw and raw.endswith(b"\n")
    lines = raw.decode("ascii").split("\n")[:-1]
    assert lines[0] == "QGC WPL 110"
    rows = [ln.split("\t") for ln in lines[1:]]
    assert all(len(r) == 12 for r in rows)
    assert [int(r[0]) for r in rows] == list(range(len(rows)))
    for r in rows:
        for f in (r[8], r[9]):
            assert re.fullmatch(r"-?\d+\.\d{8}", f)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(p)) == len(rows) == m.n + 2
    home = loader.wp(0)
    assert (home.command, home.frame, home.current) == (16, 0, 1)
    assert abs(home.x - m.lat[0]) < DEG_TOL and abs(home.y - m.lon[0]) < DEG_TOL
    assert home.z == HOME_AMSL
    exp = _expected_items(m)
    for i, (cmd, frame, la, lo, alt) in enumerate(exp, start=1):
        w = loader.wp(i)
        assert (w.seq, w.command, w.frame, w.autocontinue) == (i, cmd, frame, 1)
        if la is not None:
            assert abs(w.x - la) < DEG_TOL and abs(w.y - lo) < DEG_TOL and w.z == alt
    assert loader.wp(2).param2 == SPEED


# --------------------------------------------------------------------------- MAVSDK

_MAVSDK_CHILD = r'''
import json, socket, sys, threading, time
from pymavlink import mavutil
from mavsdk import ComponentType, Configuration, ConnectionResult, Mavsdk, log_subscribe
from mavsdk.plugins.mission_raw import MissionRaw

logs = []
log_subscribe(lambda level, msg, f, line: (logs.append(msg), True)[1])
autopilot, plan_path, wpl_path = int(sys.argv[1]), sys.argv[2], sys.argv[3]
out = {"logs": logs}
stop = threading.Event()

def beat(port):
    link = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1,
                                      source_component=1)
    try:
        for _ in range(300):  # bounded: 15 s at most
            if stop.is_set():
                break
            link.mav.heartbeat_send(2, autopilot, 0, 0, 4)  # quadrotor, ACTIVE
            time.sleep(0.05)
    finally:
        link.close()

def dump(data):
    keys = ("seq", "frame", "command", "current", "autocontinue", "param1", "param2",
            "param3", "param4", "x", "y", "z")
    return [{k: getattr(it, k) for k in keys} for it in data.mission_items]

sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
thread = None
try:
    for attempt in range(3):  # a free loopback port, retried if taken meanwhile
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.close()
        if sdk.add_any_connection(f"udpin://127.0.0.1:{port}") == ConnectionResult.SUCCESS:
            break
    else:
        raise SystemExit("no free loopback UDP port")
    thread = threading.Thread(target=beat, args=(port,), daemon=True)
    thread.start()
    system = sdk.first_autopilot(10.0)
    if system is None:
        raise RuntimeError("MAVSDK discovered no autopilot")
    out["autopilot"] = system.autopilot_type().name
    mr = MissionRaw(system)
    out["plan"] = dump(mr.import_qgroundcontrol_mission(plan_path))
    out["wpl"] = dump(mr.import_mission_planner_mission(wpl_path))
except Exception as exc:
    out["error"] = f"{type(exc).__name__}: {exc}"
finally:
    stop.set()
    if thread is not None:
        thread.join(2)
    sdk.destroy()
print(json.dumps(out))
'''


def _mavsdk_import(plan_path, wpl_path, autopilot):
    try:
        proc = subprocess.run([sys.executable, "-c", _MAVSDK_CHILD, str(autopilot),
                               str(plan_path), str(wpl_path)],
                              capture_output=True, text=True, timeout=40, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:  # subprocess.run has killed the child
        pytest.fail("MAVSDK import did not finish within 40 s")
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert "error" not in out, (out["error"], out["logs"][-10:])
    return out


def _check_raw(items, m, *, with_home_row):
    exp = _expected_items(m)
    if with_home_row:
        exp = [(16, 0, m.lat[0], m.lon[0], HOME_AMSL)] + exp
    assert [(it["command"], it["frame"]) for it in items] == [(c, f) for c, f, *_ in exp]
    assert [it["seq"] for it in items] == list(range(len(items)))
    for it, (_cmd, _frame, la, lo, alt) in zip(items, exp):
        assert it["autocontinue"] == 1
        if la is not None:
            assert abs(it["x"] * 1e-7 - la) <= DEG_TOL and abs(it["y"] * 1e-7 - lo) <= DEG_TOL
            assert math.isclose(it["z"], alt, abs_tol=1e-4)
    speed = next(it for it in items if it["command"] == 178)
    assert speed["param1"] == 1 and math.isclose(speed["param2"], SPEED)


@pytest.mark.timeout(60)
@pytest.mark.parametrize("closed", [False, True], ids=["open", "closed"])
def test_mavsdk_imports_plan_and_waypoints(tmp_path, closed):
    m = _mission(closed)[0]
    paths = export_all(m, tmp_path, "plan,waypoints")
    plan_path, wpl_path = paths
    # PX4 heartbeat: both files come back as written
    px4 = _mavsdk_import(plan_path, wpl_path, autopilot=12)
    assert px4["autopilot"] == "PX4"
    _check_raw(px4["plan"], m, with_home_row=False)
    assert math.isnan(px4["plan"][0]["param4"])  # null yaw -> NaN
    _check_raw(px4["wpl"], m, with_home_row=True)
    # ArduPilot heartbeat: MAVSDK puts its home item first (from plannedHomePosition for the
    # .plan; for the WPL it keeps row 0 too). Either way our items follow, unchanged.
    ap = _mavsdk_import(plan_path, wpl_path, autopilot=3)
    assert ap["autopilot"] == "ARDUPILOT"
    home, rest = ap["plan"][0], ap["plan"][1:]
    assert home["command"] == 16 and math.isclose(home["z"], HOME_AMSL)
    assert abs(home["x"] * 1e-7 - m.lat[0]) <= DEG_TOL
    for it in rest:
        it["seq"] -= 1
    _check_raw(rest, m, with_home_row=False)
    # WPL: MAVSDK's home, then all our rows (row 0 included, see the reference)
    assert len(ap["wpl"]) == m.n + 3
    assert ap["wpl"][0]["frame"] == 5 and math.isclose(ap["wpl"][0]["z"], HOME_AMSL)
    rest = ap["wpl"][1:]
    for it in rest:
        it["seq"] -= 1
    _check_raw(rest, m, with_home_row=True)


# --------------------------------------------------------------------------- GeoJSON


def test_geojson_valid_and_content(tmp_path, mission):
    import geojson

    m = mission
    p = geojson_writer.write(m, tmp_path / "m.geojson")
    with open(p, encoding="utf-8") as fh:
        obj = geojson.load(fh)
    assert obj.is_valid, obj.errors()
    doc = _strict_json(p)
    assert "crs" not in doc and doc["type"] == "FeatureCollection"
    feats = doc["features"]
    assert len(feats) == 1 + m.n + len(m.sensors)
    for f in feats:
        assert set(f) >= {"type", "geometry", "properties"} and f["type"] == "Feature"
        assert geojson.GeoJSON.to_instance(f["geometry"]).is_valid
    path = feats[0]
    assert path["geometry"]["type"] == "LineString" and path["properties"]["kind"] == "path"
    coords = np.array(path["geometry"]["coordinates"])
    assert coords.shape == (m.n, 2)  # 2D: altitudes live in properties
    np.testing.assert_allclose(coords[:, 0], m.lon, atol=DEG_TOL, rtol=0)
    np.testing.assert_allclose(coords[:, 1], m.lat, atol=DEG_TOL, rtol=0)
    wps = feats[1:1 + m.n]
    assert [f["properties"]["seq"] for f in wps] == list(range(m.n))
    assert [f["properties"]["role"] for f in wps] == list(m.roles)
    for i, f in enumerate(wps):
        lo, la = f["geometry"]["coordinates"]
        assert abs(lo - m.lon[i]) < DEG_TOL and abs(la - m.lat[i]) < DEG_TOL
        assert f["properties"]["sensors"] == list(m.serves[i])
        assert f["properties"]["alt_rel_home_m"] == ALT
    sens = feats[1 + m.n:]
    assert [f["properties"]["id"] for f in sens] == [s.id for s in m.sensors]
    for f, s in zip(sens, m.sensors):
        assert f["properties"]["kind"] == "sensor" and f["properties"]["range_m"] == s.range_m
        assert f["properties"]["served_by"] == m.served_by(s.id)
        lo, la = f["geometry"]["coordinates"]
        assert abs(lo - s.lon) < DEG_TOL and abs(la - s.lat) < DEG_TOL
    # the sensor reader refuses it (a path is not a sensor), with an InputError
    from dronemule.io.geojson_reader import read_geojson
    with pytest.raises(InputError, match="not Point"):
        read_geojson(p)


# --------------------------------------------------------------------------- KML


def _kml_schema():
    import fastkml
    from lxml import etree

    xsd = Path(fastkml.__file__).parent / "schema" / "ogckml22.xsd"
    return etree.XMLSchema(etree.parse(str(xsd))), xsd


def test_kml_valid_against_xsd_and_content(tmp_path, mission):
    from fastkml import kml as fkml
    from fastkml import validator
    from lxml import etree

    m = mission
    p = kml.write(m, tmp_path / "m.kml")
    strict = etree.XMLParser(recover=False, resolve_entities=False, no_network=True)
    tree = etree.parse(str(p), strict)  # well-formed, strictly
    schema, xsd = _kml_schema()
    schema.assertValid(tree)
    assert validator.validate(schema=xsd, file_to_validate=p) is True
    ns = {"k": kml.KML_NS}
    ids = tree.xpath("//@id")
    assert len(ids) == len(set(ids)) and all(re.fullmatch(r"[A-Za-z_][\w.-]*", i, re.ASCII)
                                             for i in ids)

    def tuples(text):
        return np.array([[float(v) for v in t.split(",")] for t in text.split()])

    line = tree.xpath("//k:Placemark[@id='path']/k:LineString", namespaces=ns)[0]
    assert line.findtext("k:altitudeMode", namespaces=ns) == "absolute"
    c = tuples(line.findtext("k:coordinates", namespaces=ns))
    assert c.shape == (m.n, 3)
    np.testing.assert_allclose(c[:, 0], m.lon, atol=DEG_TOL, rtol=0)
    np.testing.assert_allclose(c[:, 1], m.lat, atol=DEG_TOL, rtol=0)
    np.testing.assert_allclose(c[:, 2], HOME_AMSL + ALT)

    # fastkml reads the same placemarks, in order
    doc = fkml.KML.parse(str(p)).features[0]
    path_f, wp_f, sensor_f = doc.features
    assert [pm.id for pm in wp_f.features] == [f"wp-{i}" for i in range(m.n)]
    for i, pm in enumerate(wp_f.features):
        lo, la, alt = pm.geometry.coords[0]
        assert abs(lo - m.lon[i]) < DEG_TOL and abs(la - m.lat[i]) < DEG_TOL
        assert alt == pytest.approx(HOME_AMSL + ALT)
        assert pm.description == "serves: " + (", ".join(m.serves[i]) or "none")
    assert [pm.name for pm in sensor_f.features] == [s.id for s in m.sensors]
    for pm, s in zip(sensor_f.features, m.sensors):
        lo, la = pm.geometry.coords[0][:2]
        assert abs(lo - s.lon) < DEG_TOL and abs(la - s.lat) < DEG_TOL
    # awkward sensor ids ("1", "a b" and "a_b", "pump/7", "ü-node") became distinct xs:IDs
    sids = [pm.id for pm in sensor_f.features]
    assert len(set(sids)) == len(sids) and "sensor-a_b" in sids and "sensor-a_b-2" in sids


def test_kml_truncated_file_fails_strict_parse(tmp_path):
    """The strict parse the KML test relies on catches what fastkml's recover=True hides."""
    from lxml import etree

    m = _mission(False)[0]
    good = kml.render(m)
    bad = tmp_path / "bad.kml"
    bad.write_bytes(good[: len(good) // 2])
    with pytest.raises(etree.XMLSyntaxError):
        etree.parse(str(bad), etree.XMLParser(recover=False))


# --------------------------------------------------------------------------- CSV


def test_csv_content(tmp_path, mission):
    m = mission
    [p] = export_all(m, tmp_path, "csv")
    assert b"\r" not in p.read_bytes()
    with open(p, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["seq", "role", "lat", "lon", "alt_rel_home_m", "x", "y",
                             "sensors", "cum_dist_m"]
    assert len(rows) == m.n and [int(r["seq"]) for r in rows] == list(range(m.n))
    cum = [float(r["cum_dist_m"]) for r in rows]
    assert cum[0] == 0 and all(b >= a for a, b in zip(cum, cum[1:]))
    assert cum[-1] == pytest.approx(m.planar_length_m(), rel=1e-3)
    for i, r in enumerate(rows):
        assert abs(float(r["lat"]) - m.lat[i]) < DEG_TOL
        assert abs(float(r["lon"]) - m.lon[i]) < DEG_TOL
        assert abs(float(r["x"]) - m.x[i]) < 1e-3 and abs(float(r["y"]) - m.y[i]) < 1e-3
        assert r["sensors"] == ";".join(m.serves[i]) and r["role"] == m.roles[i]
        assert float(r["alt_rel_home_m"]) == ALT


# --------------------------------------------------------------------------- export_all


def test_parse_export_list():
    assert parse_export_list("all") == list(FORMATS) == ["plan", "waypoints", "kml", "geojson",
                                                         "csv"]
    assert parse_export_list(" Plan, kml ,plan,") == ["plan", "kml"]
    assert parse_export_list("wpl") == ["waypoints"]
    assert parse_export_list(["csv", "geojson"]) == ["csv", "geojson"]
    with pytest.raises(InputError, match="unknown export format 'shp'"):
        parse_export_list("plan,shp")
    with pytest.raises(InputError, match="no export format"):
        parse_export_list(" , ")


def test_export_all_writes_atomically(tmp_path, monkeypatch):
    m = _mission(False)[0]
    out = tmp_path / "new" / "dir"
    paths = export_all(m, out, "all")
    assert [q.name for q in paths] == ["mission.plan", "mission.waypoints", "mission.kml",
                                       "mission.geojson", "mission.csv"]
    assert sorted(os.listdir(out)) == sorted(q.name for q in paths)
    for q, name in zip(paths, FORMATS):
        assert q.read_bytes() == FORMATS[name].render(m)
        assert (q.stat().st_mode & 0o777) == 0o644
    # an existing file is replaced whole
    (out / "mission.csv").write_text("old")
    export_all(m, out, "csv")
    assert (out / "mission.csv").read_bytes() == FORMATS["csv"].render(m)

    # a renderer failing: nothing written, nothing left behind
    fresh = tmp_path / "fresh"

    def boom(_m):
        raise RuntimeError("renderer failed")

    monkeypatch.setitem(FORMATS, "kml", FORMATS["kml"]._replace(render=boom))
    with pytest.raises(RuntimeError):
        export_all(m, fresh, "plan,kml")
    assert list(fresh.iterdir()) == []

    # a rename failing half-way: the temporary files are removed
    monkeypatch.undo()
    real_replace = os.replace
    calls = []

    def flaky_replace(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", flaky_replace)
    with pytest.raises(InputError, match="No space left"):
        export_all(m, fresh, "plan,kml,csv")
    monkeypatch.undo()
    assert sorted(q.name for q in fresh.iterdir()) == ["mission.plan"]
    assert not [q for q in fresh.iterdir() if q.name.startswith(".")]

    # output path that is a file
    f = tmp_path / "afile"
    f.write_text("x")
    with pytest.raises(InputError):
        export_all(m, f, "csv")


def test_mission_validation():
    s = FlightPlanSensor("a", 0.0, 0.0, -38.15, 144.36, 100.0)
    ok = dict(x=[0, 10], y=[0, 0], lat=[-38.15, -38.15], lon=[144.36, 144.3601],
              serves=[("a",), ()], sensors=(s,), altitude_m=30)
    m = FlightPlan(**ok)
    assert m.n == 2 and m.roles == ("takeoff", "land")
    with pytest.raises(InputError, match="unknown sensor"):
        FlightPlan(**dict(ok, serves=[("b",), ()]))
    with pytest.raises(InputError, match="attributed to path points"):
        FlightPlan(**dict(ok, serves=[("a",), ("a",)]))
    with pytest.raises(InputError, match="WGS84"):
        FlightPlan(**dict(ok, lat=[-38.15, 95.0]))
    with pytest.raises(InputError, match="altitude"):
        FlightPlan(**dict(ok, altitude_m=float("nan")))
    with pytest.raises(InputError, match="speed"):
        FlightPlan(**dict(ok, cruise_speed_mps=0))
    with pytest.raises(InputError, match="at least"):
        FlightPlan(**dict(ok, x=[0], y=[0], lat=[-38.15], lon=[144.36], serves=[()]))
    closed = FlightPlan(**dict(ok, x=[0], y=[0], lat=[-38.15], lon=[144.36], serves=[()],
                            closed=True))
    assert closed.n == 2 and closed.roles == ("takeoff", "return")
    # a closed single-point mission still makes a valid plan: take off, RTL
    items = qgc_plan.items(closed)
    assert [it["command"] for it in items] == [22, 178, 20]


def test_csv_escapes_formula_cells():
    """Ids a spreadsheet would run as a formula get a leading quote; numbers stay numbers."""
    plan, proj = _plan(False)
    bad = ['=HYPERLINK("x")', "@SUM(A1)", "+1", "-2", "\tx", "\rx", "a=b", "'q"]
    for s, sid in zip(plan["sensors"], bad):
        s["id"] = sid
    m = FlightPlan.from_plan(plan, proj, home_amsl_m=HOME_AMSL)
    text = FORMATS["csv"].render(m).decode("utf-8")
    rows = list(csv.DictReader(io.StringIO(text, newline="")))
    assert len(rows) == m.n  # a CR in an id is quoted, it does not split the row
    served = [r["sensors"] for r in rows if r["sensors"]]
    assert served[:len(bad)] == ['\'=HYPERLINK("x")', "'@SUM(A1)", "'+1", "'-2", "'\tx",
                                 "'\rx", "a=b", "'q"]
    for r in rows:
        assert not r["sensors"].startswith(("=", "+", "-", "@", "\t", "\r"))
        # coordinates are plain numbers, negative latitudes included (no quote in front)
        assert r["lat"].startswith("-38.") and float(r["lat"]) < 0
        for k in ("lon", "x", "y", "cum_dist_m", "alt_rel_home_m"):
            float(r[k])
    from dronemule.mission.export import csv_writer

    assert csv_writer.text_cell("=1+1") == "'=1+1" and csv_writer.text_cell("s1") == "s1"
    assert csv_writer.text_cell("") == ""
