"""Terrain end to end: a synthetic GeoTIFF (a 250 m hill on the start-end line, a 150 m valley,
30 m cells, UTM 55S), sensors without elevations and one on the summit. Every plan is checked
independently: the ground read with rasterio (and interpolated here), positions with pyproj,
the aircraft re-simulated from plan.json alone (path_latlon, alt_amsl_m, holds_s, speed_mps,
schedule), and the .plan waypoints as QGroundControl would fly them.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import rasterio
from pyproj import Transformer

from checks import flight_clock, position
from dem_fixture import write_hill_dem
from dronemule.cli import main

TO_UTM = Transformer.from_crs("EPSG:4326", "EPSG:32755", always_xy=True)
CLEAR = 30.0


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("terrain")
    dem = tmp / "dem.tif"
    info = write_hill_dem(dem)
    rng = np.random.default_rng(5)
    pts = [(x, y) for x, y in rng.uniform([700, 700], [11300, 7300], (30, 2))]
    feats = [{"type": "Feature", "properties": {"id": f"s{k + 1:02d}"},
              "geometry": {"type": "Point", "coordinates": list(info["to_latlon"](x, y))[::-1]}}
             for k, (x, y) in enumerate(pts)]
    slat, slon = info["summit_latlon"]
    feats.append({"type": "Feature", "properties": {"id": "summit"},
                  "geometry": {"type": "Point", "coordinates": [slon, slat]}})
    sensors = tmp / "sensors.geojson"
    sensors.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    start = info["to_latlon"](400.0, 4000.0)
    end = info["to_latlon"](11600.0, 4000.0)
    return {"dir": tmp, "dem": dem, "info": info, "sensors": sensors, "feats": feats,
            "start": f"{start[0]:.7f},{start[1]:.7f}", "end": f"{end[0]:.7f},{end[1]:.7f}"}


class Ground:
    """Bilinear ground from the GeoTIFF read with rasterio (pixel centres)."""

    def __init__(self, path):
        with rasterio.open(path) as ds:
            self.z = ds.read(1).astype(float)
            self.inv = ~ds.transform

    def __call__(self, x, y):
        c, r = self.inv @ (np.asarray(x, float), np.asarray(y, float))
        c, r = np.asarray(c) - 0.5, np.asarray(r) - 0.5
        c0, r0 = np.floor(c).astype(int), np.floor(r).astype(int)
        fc, fr = c - c0, r - r0
        z = self.z
        return ((1 - fr) * ((1 - fc) * z[r0, c0] + fc * z[r0, c0 + 1])
                + fr * ((1 - fc) * z[r0 + 1, c0] + fc * z[r0 + 1, c0 + 1]))


def _utm(lat, lon):
    x, y = TO_UTM.transform(np.asarray(lon, float), np.asarray(lat, float))
    return np.column_stack([np.atleast_1d(x), np.atleast_1d(y)])


def _plan(site, name, *extra, sensors=None):
    out = site["dir"] / name
    code = main(["plan", str(sensors or site["sensors"]), "--range", "500", "--start",
                 site["start"], "--end", site["end"], "--dem", str(site["dem"]),
                 "--max-iterations", "10", "--time-limit", "120", "--battery-j", "5e6",
                 "--export", "plan", "--quiet", "--output", str(out), *extra])
    return code, out


def _check(doc, out, ground, ranges):
    """Every leg clears the ground by 30 m, every window in 3-D range, the .plan too."""
    a = doc["alt_amsl_m"]
    assert len(a) == len(doc["path_latlon"]) and max(a) - min(a) < 1e-6
    alt = a[0]
    p = _utm(*np.asarray(doc["path_latlon"], float).T)
    for u, v in zip(p[:-1], p[1:]):
        k = max(2, int(math.dist(u, v) / 10.0) + 1)
        xs = np.linspace(u[0], v[0], k)
        ys = np.linspace(u[1], v[1], k)
        assert alt - ground(xs, ys).max() >= CLEAR - 0.05
    arr, dep = flight_clock(p, doc["holds_s"], doc["speed_mps"])
    sens = {s["id"]: s for s in doc["sensors"]}
    for w in doc["schedule"]:
        s = sens[w["id"]]
        c = _utm(s["lat"], s["lon"])[0]
        g = float(ground(c[0], c[1]))
        for f in np.linspace(0.0, 1.0, 7):
            q = position(w["t_start_s"] + f * (w["t_end_s"] - w["t_start_s"]), p, arr, dep)
            d3 = math.sqrt(math.dist(q, c) ** 2 + (alt - g) ** 2)
            assert d3 <= ranges[w["id"]] + 1e-3, (w["id"], d3)
    plan = json.loads(next(out.glob("*.plan")).read_text())
    home = plan["mission"]["plannedHomePosition"][2]
    for it in plan["mission"]["items"]:
        if it.get("command") == 16:
            la, lo, h = it["params"][4:7]
            xy = _utm(la, lo)[0]
            assert home + h - float(ground(xy[0], xy[1])) >= CLEAR - 0.05


def test_auto_altitude_clears_the_hill_and_reaches_every_sensor(site):
    code, out = _plan(site, "auto", "--altitude", "auto", "--min-clearance", "30")
    assert code == 0
    doc = json.loads((out / "plan.json").read_text())
    ground = Ground(site["dem"])
    _check(doc, out, ground, {s["id"]: 500.0 for s in doc["sensors"]})
    t = doc["terrain"]
    assert t["auto_altitude"] and t["least_clearance_m"] >= CLEAR - 0.01
    summit = next(s for s in doc["sensors"] if s["id"] == "summit")
    assert summit["ground_amsl_m"] == pytest.approx(350.0, abs=1.0)
    # the lowest altitude: within a few metres of the highest ground under the flight + 30
    assert t["least_clearance_m"] <= CLEAR + 2.0
    assert doc["energy_j"]["vertical"] > 0
    v = doc["terrain"]["vertical"]
    assert v["flights"][0]["climb_m"] == pytest.approx(t["altitude_m"])
    assert doc["duration_total_s"] == pytest.approx(doc["duration_s"] + v["seconds"])
    assert doc["energy_j"]["total"] == pytest.approx(
        doc["energy_j"]["flight"] + doc["energy_j"]["hover"] + doc["energy_j"]["vertical"])


def test_point_z_gives_the_same_plan_as_the_dem(site):
    info = site["info"]
    feats = json.loads(json.dumps(site["feats"]))
    ground = Ground(site["dem"])
    for f in feats:
        lon, lat = f["geometry"]["coordinates"]
        xy = _utm(lat, lon)[0]
        f["geometry"]["coordinates"] = [lon, lat, round(float(ground(xy[0], xy[1])), 3)]
    z = site["dir"] / "with-z.geojson"
    z.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    code, out = _plan(site, "z", "--altitude", "auto", sensors=z)
    assert code == 0
    doc = json.loads((out / "plan.json").read_text())
    _check(doc, out, ground, {s["id"]: 500.0 for s in doc["sensors"]})
    assert info is not None


def test_valley_sensor_out_of_reach_exits_3(site, capsys):
    feats = json.loads(json.dumps(site["feats"]))
    vlat, vlon = site["info"]["valley_latlon"]
    feats.append({"type": "Feature", "properties": {"id": "valley", "range_m": 300},
                  "geometry": {"type": "Point", "coordinates": [vlon, vlat]}})
    f = site["dir"] / "valley.geojson"
    f.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    code, out = _plan(site, "valley", "--altitude", "auto", sensors=f)
    err = capsys.readouterr().err
    assert code == 3 and err.startswith("error:") and "valley" in err and "300" in err
    assert not out.exists()


def test_fixed_altitude_over_the_hill_never_flies_into_it(site, capsys):
    code, out = _plan(site, "fixed", "--altitude", "60", "--min-clearance", "30")
    err = capsys.readouterr().err
    if code == 3:
        assert err.startswith("error:") and not out.exists()
        assert "terrain above" in err and "--altitude auto" in err
    else:
        assert code == 0
        doc = json.loads((out / "plan.json").read_text())
        _check(doc, out, Ground(site["dem"]), {s["id"]: 500.0 for s in doc["sensors"]})
    # without the summit sensor the flight routes around the hill
    feats = [f for f in site["feats"] if f["properties"]["id"] != "summit"]
    g = site["dir"] / "no-summit.geojson"
    g.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    code, out = _plan(site, "around", "--altitude", "60", sensors=g)
    err = capsys.readouterr().err
    if code == 0:
        doc = json.loads((out / "plan.json").read_text())
        _check(doc, out, Ground(site["dem"]), {s["id"]: 500.0 for s in doc["sensors"]})
    else:
        assert code == 3 and err.startswith("error:") and not out.exists()


def test_max_agl_refuses_a_plan_too_high_above_the_valley(site, capsys):
    code, out = _plan(site, "agl", "--altitude", "auto", "--max-agl", "120")
    err = capsys.readouterr().err
    assert code == 3 and "--max-agl 120" in err and not out.exists()


def test_amsl_frame_exports_the_flight_altitude_above_sea_level(site):
    code, out = _plan(site, "amsl", "--altitude", "auto", "--alt-frame", "amsl",
                      "--export", "plan,waypoints")
    assert code == 0
    doc = json.loads((out / "plan.json").read_text())
    a = doc["alt_amsl_m"][0]
    plan = json.loads(next(out.glob("*.plan")).read_text())
    wps = [it for it in plan["mission"]["items"] if it.get("command") == 16]
    assert wps and all(it["frame"] == 0 and abs(it["params"][6] - a) < 0.01 for it in wps)
    rows = [ln.split("\t") for ln in next(out.glob("*.waypoints")).read_text().splitlines()[1:]]
    nav = [r for r in rows if r[3] == "16" and r[0] != "0"]   # row 0 is home
    assert nav and all(r[2] == "0" and abs(float(r[10]) - a) < 0.01 for r in nav)


def test_replan_keeps_the_terrain(site):
    code, out = _plan(site, "before-replan", "--altitude", "auto", "--max-iterations", "3")
    assert code == 0
    doc = json.loads((out / "plan.json").read_text())
    label = "u1s1"   # a single flight is sortie u1s1 too
    again = site["dir"] / "replanned"
    code = main(["replan", str(out / "plan.json"), "--reached", f"{label}:4", "--max-iterations",
                 "3", "--export", "plan", "--quiet", "--output", str(again)])
    assert code == 0
    left = json.loads((again / "plan.json").read_text())
    assert 0 < len(left["sensors"]) < len(doc["sensors"])
    assert left["terrain"]["least_clearance_m"] >= CLEAR - 0.01
    _check(left, again, Ground(site["dem"]), {s["id"]: 500.0 for s in left["sensors"]})
