"""No-fly areas, the operating fence and rally points in the exports, checked with real readers.

MAVSDK's ``MissionRaw.import_qgroundcontrol_mission`` reads the ``.plan``'s geofence and rally
items; pymavlink's ``MissionItemProtocol_Fence`` / ``_Rally`` (MAVLink 2) load the Mission
Planner ``.fence.waypoints`` / ``.rally.waypoints``; the KML 2.2 XSD and fastkml read the KML;
geojson and shapely read the GeoJSON. A plan without airspace exports exactly as before.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import test_export as base
from dronemule.errors import InputError
from dronemule.mission.export import (
    FORMATS,
    FlightPlan,
    FlightPlanArea,
    export_all,
    fence_files,
    geojson_writer,
    kml,
    qgc_plan,
    wpl,
)
from dronemule.mission.export.sortie_files import export_sorties, render_geojson, render_kml

# the deployment, readers and helpers of test_export (the same mission, the same MAVSDK child)
ALT, DEG_TOL, HOME_AMSL = base.ALT, base.DEG_TOL, base.HOME_AMSL
_plan, _strict_json, _kml_schema = base._plan, base._strict_json, base._kml_schema

# the fence around the Geelong farm of test_export, given clockwise; two no-fly areas inside
FENCE = FlightPlanArea("operating area", [-38.19, -38.11, -38.11, -38.19],
                       [144.31, 144.31, 144.42, 144.42])
AIRFIELD = FlightPlanArea("Airfield", [-38.160, -38.150, -38.155],
                          [144.395, 144.395, 144.410])
# given counter-clockwise as a closed ring (first vertex repeated): stored open
HOMESTEAD = FlightPlanArea("Homestead", [-38.180, -38.180, -38.174, -38.172, -38.176, -38.180],
                           [144.350, 144.358, 144.360, 144.354, 144.349, 144.350])
NO_FLY = (AIRFIELD, HOMESTEAD)


def _airspace_mission(closed=False, **kw):
    """The test_export mission with 2 no-fly areas, a fence and 2 rally points (its start
    and its end)."""
    plan, proj = _plan(closed)
    bare = FlightPlan.from_plan(plan, proj, home_amsl_m=HOME_AMSL)
    rally = ((bare.lat[0], bare.lon[0]), (bare.lat[-1] + 0.001, bare.lon[-1]))
    args = dict(no_fly=NO_FLY, fence=FENCE, rally=rally)
    args.update(kw)
    return FlightPlan.from_plan(plan, proj, home_amsl_m=HOME_AMSL, **args), bare


@pytest.fixture(params=[False, True], ids=["open", "closed"])
def pair(request):
    return _airspace_mission(request.param)


# --------------------------------------------------------------------------- FlightPlanArea


def test_area_validation_and_read_only():
    assert HOMESTEAD.n == 5 and HOMESTEAD.lat[-1] != HOMESTEAD.lat[0]  # closing vertex dropped
    assert AIRFIELD.n == 3 and AIRFIELD.name == "Airfield"
    with pytest.raises(ValueError):
        AIRFIELD.lat[0] = 0.0
    with pytest.raises(InputError, match="at least 3 vertices"):
        FlightPlanArea("a", [1, 2, 1], [3, 4, 3])     # a closed ring of 2 vertices
    with pytest.raises(InputError, match="WGS84"):
        FlightPlanArea("a", [1, 2, 95], [3, 4, 5])
    with pytest.raises(InputError, match="not finite"):
        FlightPlanArea("a", [1, 2, np.nan], [3, 4, 5])
    with pytest.raises(InputError, match="latitudes for"):
        FlightPlanArea("a", [1, 2, 3], [3, 4])
    assert FlightPlanArea("x", [1, 2, 3], [4, 5, 6]) == FlightPlanArea("x", [1, 2, 3, 1],
                                                                       [4, 5, 6, 4])
    plan, proj = _plan(False)
    with pytest.raises(InputError, match="FlightPlanArea"):
        FlightPlan.from_plan(plan, proj, no_fly=[([1, 2, 3], [4, 5, 6])])
    with pytest.raises(InputError, match="rally point 1"):
        FlightPlan.from_plan(plan, proj, rally=[(-38.1, 144.3), (-38.1, 200.0)])
    m = FlightPlan.from_plan(plan, proj, rally=[[-38.1, 144.3]])
    assert m.rally == ((-38.1, 144.3),) and not m.has_geofence and m.has_airspace


# --------------------------------------------------------------------------- no airspace


def test_plan_without_airspace_exports_as_before(tmp_path):
    """Empty airspace fields change no byte of any format, and add no file."""
    plan, proj = _plan(False)
    bare = FlightPlan.from_plan(plan, proj, home_amsl_m=HOME_AMSL)
    empty = FlightPlan.from_plan(plan, proj, home_amsl_m=HOME_AMSL, no_fly=(), fence=None,
                                 rally=())
    for f in FORMATS.values():
        assert f.render(empty) == f.render(bare)
        assert f.extras(bare) == []
    doc = json.loads(qgc_plan.render(bare))
    assert doc["geoFence"] == {"circles": [], "polygons": [], "version": 2}
    assert doc["rallyPoints"] == {"points": [], "version": 2}
    paths = export_all(bare, tmp_path, "all")
    assert sorted(os.listdir(tmp_path)) == sorted(p.name for p in paths) == sorted(
        f"mission{f.suffix}" for f in FORMATS.values())
    assert b"No-fly" not in kml.render(bare) and b"rally" not in kml.render(bare)


def test_airspace_leaves_the_flight_unchanged(pair):
    """The mission file, the CSV and the flight's Features do not depend on the airspace."""
    m, bare = pair
    for name in ("waypoints", "csv"):
        assert FORMATS[name].render(m) == FORMATS[name].render(bare)
    a, b = json.loads(qgc_plan.render(m)), json.loads(qgc_plan.render(bare))
    assert a["mission"] == b["mission"]
    feats = geojson_writer.to_dict(m)["features"]
    base = geojson_writer.to_dict(bare)["features"]
    assert feats[:len(base)] == base     # the existing features, in their order, first


# --------------------------------------------------------------------------- .plan


def test_plan_geofence_and_rally_points(tmp_path, pair):
    m, _ = pair
    doc = _strict_json(qgc_plan.write(m, tmp_path / "m.plan"))
    fence = doc["geoFence"]
    assert fence["version"] == 2 and fence["circles"] == [] and "breachReturn" not in fence
    polys = fence["polygons"]
    inc = [p for p in polys if p["inclusion"] is True]
    exc = [p for p in polys if p["inclusion"] is False]
    assert len(polys) == 3 and len(inc) == 1 and len(exc) == len(NO_FLY)
    assert all(p["version"] == 1 for p in polys)
    for p, area in zip(exc + inc, NO_FLY + (FENCE,)):
        v = np.array(p["polygon"])
        assert v.shape == (area.n, 2)                     # open ring, the vertices as given
        np.testing.assert_allclose(v[:, 0], area.lat, atol=DEG_TOL, rtol=0)
        np.testing.assert_allclose(v[:, 1], area.lon, atol=DEG_TOL, rtol=0)
    rally = doc["rallyPoints"]
    assert rally["version"] == 2 and len(rally["points"]) == len(m.rally) == 2
    for pt, (la, lo) in zip(rally["points"], m.rally):
        assert abs(pt[0] - la) < DEG_TOL and abs(pt[1] - lo) < DEG_TOL and pt[2] == ALT


_GEOFENCE_CHILD = base._MAVSDK_CHILD.replace(
    'out["plan"] = dump(mr.import_qgroundcontrol_mission(plan_path))',
    'data = mr.import_qgroundcontrol_mission(plan_path)\n'
    '    out["plan"] = dump(data)\n'
    '    for key, items in (("fence", data.geofence_items), ("rally", data.rally_items)):\n'
    '        out[key] = dump(type(data)(mission_items=items))\n'
    '        for d, it in zip(out[key], items):\n'
    '            d["mission_type"] = it.mission_type').replace(
    'out["wpl"] = dump(mr.import_mission_planner_mission(wpl_path))', 'pass')


def _mavsdk_geofence(plan_path, autopilot):
    assert _GEOFENCE_CHILD != base._MAVSDK_CHILD and "geofence_items" in _GEOFENCE_CHILD
    try:
        proc = subprocess.run([sys.executable, "-c", _GEOFENCE_CHILD, str(autopilot),
                               str(plan_path), "unused"], capture_output=True, text=True,
                              timeout=40, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        pytest.fail("MAVSDK import did not finish within 40 s")
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert "error" not in out, (out["error"], out["logs"][-10:])
    return out


def _check_fence_items(items, *, degE7):
    """One item per vertex: the fence's (5001) then each no-fly area's (5002), param1 = the
    polygon's vertex count."""
    areas = [(5001, FENCE)] + [(5002, a) for a in NO_FLY]
    want = [(cmd, a.n, la, lo) for cmd, a in areas for la, lo in zip(a.lat, a.lon)]
    assert len(items) == sum(a.n for _, a in areas) == len(want)
    scale = 1e-7 if degE7 else 1.0
    for it, (cmd, n, la, lo) in zip(items, want):
        assert it["command"] == cmd and it["param1"] == n
        assert abs(it["x"] * scale - la) <= DEG_TOL and abs(it["y"] * scale - lo) <= DEG_TOL


def _check_rally_items(items, m, *, degE7):
    assert len(items) == len(m.rally) == 2
    scale = 1e-7 if degE7 else 1.0
    for it, (la, lo) in zip(items, m.rally):
        assert it["command"] == 5100 and it["frame"] == 3
        assert abs(it["x"] * scale - la) <= DEG_TOL and abs(it["y"] * scale - lo) <= DEG_TOL
        assert it["z"] == pytest.approx(ALT)


@pytest.mark.timeout(60)
@pytest.mark.parametrize("autopilot", [12, 3], ids=["px4", "ardupilot"])
def test_mavsdk_reads_geofence_and_rally(tmp_path, autopilot):
    m, _ = _airspace_mission(False)
    [plan_path] = export_all(m, tmp_path, "plan")
    out = _mavsdk_geofence(plan_path, autopilot)
    _check_fence_items(out["fence"], degE7=True)
    assert all(it["mission_type"] == 1 for it in out["fence"])     # MAV_MISSION_TYPE_FENCE
    _check_rally_items(out["rally"], m, degE7=True)
    assert all(it["mission_type"] == 2 for it in out["rally"])     # MAV_MISSION_TYPE_RALLY
    assert len(out["plan"]) in (m.n + 1, m.n + 2)                  # the mission is still there


# --------------------------------------------------------------------------- Mission Planner

_PYMAVLINK_CHILD = r'''
import json, os, sys
os.environ["MAVLINK20"] = "1"
from pymavlink import mavwp
keys = ("seq", "frame", "command", "current", "autocontinue", "param1", "param2", "param3",
        "param4", "x", "y", "z", "mission_type")
out = {}
for name, cls, path in (("fence", mavwp.MissionItemProtocol_Fence, sys.argv[1]),
                        ("rally", mavwp.MissionItemProtocol_Rally, sys.argv[2]),
                        ("mission", mavwp.MAVWPLoader, sys.argv[3])):
    loader = cls()
    n = loader.load(path)
    out[name] = {"n": n, "items": [{k: getattr(loader.wp(i), k) for k in keys}
                                   for i in range(loader.count())]}
print(json.dumps(out))
'''


def _pymavlink_load(fence, rally, mission):
    env = dict(os.environ, MAVLINK20="1")
    proc = subprocess.run([sys.executable, "-c", _PYMAVLINK_CHILD, str(fence), str(rally),
                           str(mission)], capture_output=True, text=True, timeout=60, env=env,
                          stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_mission_planner_fence_and_rally_files(tmp_path, pair):
    m, bare = pair
    paths = export_all(m, tmp_path, "waypoints", stem="plan")
    assert [p.name for p in paths] == ["plan.waypoints", "plan.fence.waypoints",
                                       "plan.rally.waypoints"]
    mission, fence, rally = paths
    assert mission.read_bytes() == wpl.render(bare)
    for p in (fence, rally):
        raw = p.read_bytes()
        assert b"\r" not in raw and raw.endswith(b"\n")
        lines = raw.decode("ascii").split("\n")[:-1]
        assert lines[0] == "QGC WPL 110"
        rows = [ln.split("\t") for ln in lines[1:]]
        assert all(len(r) == 12 for r in rows)
        assert [int(r[0]) for r in rows] == list(range(len(rows)))   # no home row
        assert p.read_bytes() == dict(fence_files.extra_files(m))[
            p.name[len("plan"):]]
    out = _pymavlink_load(fence, rally, mission)
    assert out["fence"]["n"] == sum(a.n for a in NO_FLY) + FENCE.n
    _check_fence_items(out["fence"]["items"], degE7=False)
    assert all(it["mission_type"] == 1 and it["frame"] == 0 and it["z"] == 0
               for it in out["fence"]["items"])
    assert out["rally"]["n"] == 2
    _check_rally_items(out["rally"]["items"], m, degE7=False)
    assert all(it["mission_type"] == 2 for it in out["rally"]["items"])
    assert out["mission"]["n"] == m.n + 2


def test_only_the_files_there_is_something_for(tmp_path):
    m, _ = _airspace_mission(False, rally=())
    assert [p.name for p in export_all(m, tmp_path / "a", "waypoints")] == [
        "mission.waypoints", "mission.fence.waypoints"]
    m, _ = _airspace_mission(False, no_fly=(), fence=None)
    assert [p.name for p in export_all(m, tmp_path / "b", "all")] == [
        "mission.plan", "mission.waypoints", "mission.rally.waypoints", "mission.kml",
        "mission.geojson", "mission.csv"]
    m, _ = _airspace_mission(False, no_fly=(), rally=())   # a fence alone
    assert fence_files.fence_rows(m)[0].split("\t")[3] == "5001"
    assert len(fence_files.fence_rows(m)) == FENCE.n


def test_extra_files_are_written_atomically(tmp_path, monkeypatch):
    """A failing extra renderer writes nothing at all (every file is rendered first)."""
    m, _ = _airspace_mission(False)

    def boom(_m):
        raise RuntimeError("fence renderer failed")

    monkeypatch.setitem(FORMATS, "waypoints", FORMATS["waypoints"]._replace(extras=boom))
    out = tmp_path / "o"
    with pytest.raises(RuntimeError):
        export_all(m, out, "plan,waypoints")
    assert list(out.iterdir()) == []


# --------------------------------------------------------------------------- KML


def _kml_tree(path):
    from lxml import etree

    tree = etree.parse(str(path), etree.XMLParser(recover=False, resolve_entities=False,
                                                  no_network=True))
    schema, _ = _kml_schema()
    schema.assertValid(tree)
    ids = tree.xpath("//@id")
    assert len(ids) == len(set(ids))
    return tree


def _tuples(text):
    return np.array([[float(v) for v in t.split(",")] for t in text.split()])


def _check_kml_airspace(tree, m):
    ns = {"k": kml.KML_NS}
    for folder_name, areas in (("No-fly zones", NO_FLY), ("Fence", (FENCE,))):
        [folder] = tree.xpath(f"//k:Folder[k:name='{folder_name}']", namespaces=ns)
        pms = folder.findall("k:Placemark", ns)
        assert [pm.findtext("k:name", namespaces=ns) for pm in pms] == [a.name for a in areas]
        for pm, a in zip(pms, areas):
            poly = pm.find("k:Polygon", ns)
            assert poly.findtext("k:altitudeMode", namespaces=ns) == "clampToGround"
            c = _tuples(poly.findtext("k:outerBoundaryIs/k:LinearRing/k:coordinates",
                                      namespaces=ns))
            assert c.shape == (a.n + 1, 2) and np.array_equal(c[0], c[-1])   # closed ring
            np.testing.assert_allclose(c[:-1, 0], a.lon, atol=DEG_TOL, rtol=0)
            np.testing.assert_allclose(c[:-1, 1], a.lat, atol=DEG_TOL, rtol=0)
    [folder] = tree.xpath("//k:Folder[k:name='Rally points']", namespaces=ns)
    pms = folder.findall("k:Placemark", ns)
    assert len(pms) == len(m.rally)
    for pm, (la, lo) in zip(pms, m.rally):
        c = _tuples(pm.findtext("k:Point/k:coordinates", namespaces=ns))[0]
        assert abs(c[0] - lo) < DEG_TOL and abs(c[1] - la) < DEG_TOL
        assert c[2] == pytest.approx(HOME_AMSL + ALT)
    # the no-fly style: a red, semi-transparent fill; the fence: an outline only
    assert tree.xpath("//k:Style[@id='style-nofly']/k:PolyStyle/k:color/text()",
                      namespaces=ns) == ["660000ff"]
    assert tree.xpath("//k:Style[@id='style-fence']/k:PolyStyle/k:fill/text()",
                      namespaces=ns) == ["0"]


def test_kml_airspace_folders(tmp_path, pair):
    from fastkml import kml as fkml

    m, _ = pair
    p = kml.write(m, tmp_path / "m.kml")
    tree = _kml_tree(p)
    _check_kml_airspace(tree, m)
    # fastkml reads the polygons, after the flight's three folders
    doc = fkml.KML.parse(str(p)).features[0]
    names = [f.name for f in doc.features]
    assert names == ["Flight path", "Waypoints", "Sensors", "No-fly zones", "Fence",
                     "Rally points"]
    nofly, fence, rally = doc.features[3:]
    for pm, a in zip(nofly.features + fence.features, NO_FLY + (FENCE,)):
        ring = np.array(pm.geometry.exterior.coords)
        assert ring.shape[0] == a.n + 1
        np.testing.assert_allclose(ring[:-1, 0], a.lon, atol=DEG_TOL, rtol=0)
        np.testing.assert_allclose(ring[:-1, 1], a.lat, atol=DEG_TOL, rtol=0)
    assert len(rally.features) == 2


# --------------------------------------------------------------------------- GeoJSON


def test_geojson_airspace_features(tmp_path, pair):
    import geojson
    from shapely.geometry import shape

    m, bare = pair
    p = geojson_writer.write(m, tmp_path / "m.geojson")
    with open(p, encoding="utf-8") as fh:
        obj = geojson.load(fh)
    assert obj.is_valid, obj.errors()
    feats = _strict_json(p)["features"]
    k = 1 + m.n + len(m.sensors)
    assert len(feats) == k + len(NO_FLY) + 1 + len(m.rally)
    assert [f["properties"]["kind"] for f in feats[k:]] == ["no_fly", "no_fly", "fence",
                                                            "rally", "rally"]
    for f, a in zip(feats[k:k + 3], NO_FLY + (FENCE,)):
        assert f["geometry"]["type"] == "Polygon" and f["properties"]["name"] == a.name
        ring = f["geometry"]["coordinates"][0]
        assert ring[0] == ring[-1] and len(ring) == a.n + 1
        poly = shape(f["geometry"])
        assert poly.is_valid and poly.exterior.is_ccw      # RFC 7946: exterior CCW
        got = {(round(x, 7), round(y, 7)) for x, y in ring}
        assert got == {(round(x, 7), round(y, 7)) for x, y in zip(a.lon, a.lat)}
    for f, (la, lo) in zip(feats[k + 3:], m.rally):
        assert f["geometry"]["type"] == "Point"
        x, y = f["geometry"]["coordinates"]
        assert abs(x - lo) < DEG_TOL and abs(y - la) < DEG_TOL
        assert f["properties"]["alt_rel_home_m"] == ALT
    ids = [f["id"] for f in feats]
    assert len(ids) == len(set(ids))


# --------------------------------------------------------------------------- sorties


def test_sortie_exports_carry_the_airspace(tmp_path):
    a, _ = _airspace_mission(False)
    b, _ = _airspace_mission(True, rally=a.rally)   # one mission: the same bases
    fps = [(1, 1, a), (1, 2, b)]
    paths = export_sorties(fps, tmp_path, ["plan", "waypoints", "kml", "geojson", "csv"])
    assert [p.name for p in paths] == [
        "plan_u1_s1.plan", "plan_u1_s2.plan",
        "plan_u1_s1.waypoints", "plan_u1_s1.fence.waypoints", "plan_u1_s1.rally.waypoints",
        "plan_u1_s2.waypoints", "plan_u1_s2.fence.waypoints", "plan_u1_s2.rally.waypoints",
        "plan.kml", "plan.geojson", "plan.csv"]
    for name in ("plan_u1_s1.plan", "plan_u1_s2.plan"):
        doc = _strict_json(tmp_path / name)
        assert doc["geoFence"] == qgc_plan.geofence(a) and len(doc["geoFence"]["polygons"]) == 3
        assert len(doc["rallyPoints"]["points"]) == 2
    # the combined KML and GeoJSON hold the mission's airspace once, after the sorties
    tree = _kml_tree(tmp_path / "plan.kml")
    _check_kml_airspace(tree, a)
    ns = {"k": kml.KML_NS}
    assert len(tree.xpath("//k:Folder[k:name='No-fly zones']", namespaces=ns)) == 1
    assert render_kml(fps) == (tmp_path / "plan.kml").read_bytes()
    feats = json.loads(render_geojson(fps))["features"]
    kinds = [f["properties"]["kind"] for f in feats]
    assert kinds.count("no_fly") == 2 and kinds.count("fence") == 1 and kinds.count("rally") == 2
    assert kinds[-5:] == ["no_fly", "no_fly", "fence", "rally", "rally"]
    # without airspace the sortie files are those of the single-flight renderers, as before
    bare = [(1, 1, _airspace_mission(False)[1])]
    out = tmp_path / "bare"
    out.mkdir()
    names = [p.name for p in export_sorties(bare, out, ["waypoints", "kml"])]
    assert names == ["plan_u1_s1.waypoints", "plan.kml"]
    assert b"No-fly" not in (out / "plan.kml").read_bytes()


def test_combined_kml_without_airspace_unchanged():
    bare = [(1, 1, _airspace_mission(False)[1]), (2, 1, _airspace_mission(True)[1])]
    text = render_kml(bare)
    assert b"style-nofly" not in text and b"Rally" not in text


# --------------------------------------------------------------------------- plan.png, plan.html


def test_plan_png_draws_no_fly_and_fence(tmp_path):
    from matplotlib.image import imread

    from dronemule import Problem, solve
    from dronemule.plotting.plan_figure import plot_plan

    pr = Problem.from_points(np.array([[1000.0, 1000], [3000, 500], [2000, 2500]]), 300.0,
                             start=(0, 0), end=(4000, 0))
    res = solve(pr, "exact")
    box = np.array([[1500.0, 1200], [2500, 1200], [2500, 2000], [1500, 2000]])
    fence = np.array([[-500.0, -800], [4500, -800], [4500, 3200], [-500, 3200]])
    a = plot_plan(res, tmp_path / "a.png")
    b = plot_plan(res, tmp_path / "b.png", no_fly=(), fence=None)
    assert a.read_bytes() == b.read_bytes()     # the call without airspace is unchanged
    c = plot_plan(res, tmp_path / "c.png", geographic=True, no_fly=[box], fence=fence)
    img = imread(c)[..., :3]
    red = (img[..., 0] > 0.7) & (img[..., 1] < 0.3) & (img[..., 2] < 0.3)
    assert red.sum() > 200                       # the hatch and the outline of the no-fly area
    with pytest.raises(ValueError, match="no-fly area 0"):
        plot_plan(res, tmp_path / "d.png", no_fly=[box[:2]])


def test_map_data_airspace():
    from dronemule.plotting.html import map_data

    doc = {"method": "best", "path": [[0, 0], [1000, 50], [2000, 0]], "length_m": 2000.0,
           "sensors": [{"id": "s1", "x": 1000, "y": 100, "range_m": 80, "segment": 0}],
           "parameters": {"altitude_m": 0}}
    assert map_data(doc)["airspace"] is None
    assert map_data(dict(doc, airspace=None))["airspace"] is None
    air = {"buffer_m": 5.0,
           "no_fly": [{"name": "A", "polygon": [[1, 2], [1, 3], [2, 3]],
                       "polygon_xy": [[100, 0], [200, 0], [200, 100]]},
                      {"name": "bad", "polygon": [[1, 2], [1, 3]]},            # 2 vertices
                      {"name": "off", "polygon": [[1, 2], [95, 3], [2, 3]]}],  # not WGS84
           "fence": {"name": "fence", "polygon": [[0, 0], [0, 4], [4, 4], [4, 0]],
                     "polygon_xy": [[-10, -10], [3000, -10], [3000, 500], [-10, 500]]}}
    data = map_data(dict(doc, airspace=air))
    a = data["airspace"]
    assert [z["name"] for z in a["no_fly"]] == ["A"] and a["buffer_m"] == 5.0
    assert a["no_fly"][0]["points"] == [[0, 100], [0, 200], [100, 200]]   # metric: [y, x]
    assert a["fence"]["points"][0] == [-10, -10]
    assert ["no-fly zones", "1 (buffer 5 m)"] in data["summary"]
    assert ["fence", "fence"] in data["summary"]
    geo = map_data(dict(doc, airspace=air), geographic=True)["airspace"]
    assert geo["no_fly"][0]["points"] == [[1, 2], [1, 3], [2, 3]]           # [lat, lon]
    # a metric plan with a CRS projects degrees; without one (and no polygon_xy) it drops them
    proj_doc = dict(doc, crs="EPSG:32755", airspace={"no_fly": [
        {"name": "B", "polygon": [[-38.15, 144.36], [-38.15, 144.37], [-38.14, 144.37]]}]})
    pts = np.array(map_data(proj_doc)["airspace"]["no_fly"][0]["points"])
    assert pts.shape == (3, 2) and np.all(pts[:, 0] > 5e6) and np.all(pts[:, 1] > 2e5)
    assert map_data(dict(proj_doc, crs=None))["airspace"] is None
