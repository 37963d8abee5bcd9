"""Geographic workflow end to end: GeoJSON near Geelong -> plan -> all five exports, and
every sensor within range of the exported path measured on the WGS84 ellipsoid."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pyproj import Geod

from dronemule.cli import main

GEOD = Geod(ellps="WGS84")


def geojson_deployment(path, n=12, seed=3, lat0=-38.15, lon0=144.36, span_km=20.0):
    rng = np.random.default_rng(seed)
    feats = []
    for i in range(n):
        az, dist = rng.uniform(0, 360), rng.uniform(0, span_km * 500)
        lon, lat, _ = GEOD.fwd(lon0, lat0, az, dist)
        props = {"id": f"farm-{i}"}
        if i % 3 == 0:
            props["range_m"] = 900.0
        feats.append({"type": "Feature", "geometry": {"type": "Point",
                                                       "coordinates": [lon, lat]},
                      "properties": props})
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return feats


def dist_to_path_geodesic(lat, lon, plat, plon, step=20.0):
    """Minimum geodesic distance from a point to a polyline (densified, independent)."""
    best = np.inf
    for a in range(len(plat) - 1):
        pts = GEOD.npts(plon[a], plat[a], plon[a + 1], plat[a + 1],
                        max(1, int(GEOD.inv(plon[a], plat[a], plon[a + 1], plat[a + 1])[2]
                                   / step)))
        lons = [plon[a]] + [p[0] for p in pts] + [plon[a + 1]]
        lats = [plat[a]] + [p[1] for p in pts] + [plat[a + 1]]
        d = GEOD.inv(np.full(len(lons), lon), np.full(len(lons), lat), lons, lats)[2]
        best = min(best, float(np.min(d)))
    return best


@pytest.mark.timeout(300)
def test_geojson_plan_exports_all(tmp_path, capsys):
    f = tmp_path / "farm.geojson"
    feats = geojson_deployment(f)
    out = tmp_path / "mission"
    code = main(["plan", str(f), "--range", "600", "--altitude", "60", "--start",
                 "-38.15,144.30", "--end", "-38.10,144.42", "--method", "exact",
                 "--export", "all", "--output", str(out),
                 "--battery-j", "1e9"])   # one flight (sorties: tests/test_sorties_cli.py)
    _, err = capsys.readouterr()
    assert code == 0, err
    for name in ("plan.json", "plan.png", "plan.plan", "plan.waypoints", "plan.kml",
                 "plan.geojson", "plan.csv"):
        assert (out / name).stat().st_size > 0, name
    doc = json.loads((out / "plan.json").read_text())
    assert doc["crs"].startswith("EPSG:327")  # UTM south
    plat = [p[0] for p in doc["path_latlon"]]
    plon = [p[1] for p in doc["path_latlon"]]
    assert plat[0] == pytest.approx(-38.15, abs=1e-9) and plon[-1] == pytest.approx(144.42)
    # independent geodesic check against the waypoints of the exported QGC plan
    plan = json.loads((out / "plan.plan").read_text())
    items = plan["mission"]["items"]
    wps = [(it["params"][4], it["params"][5]) for it in items if it["command"] == 16]
    home = plan["mission"]["plannedHomePosition"]
    flown_lat = [home[0]] + [w[0] for w in wps] + [plat[-1]]
    flown_lon = [home[1]] + [w[1] for w in wps] + [plon[-1]]
    for feat, s in zip(feats, doc["sensors"]):
        lon, lat = feat["geometry"]["coordinates"]
        assert s["lat"] == pytest.approx(lat) and s["lon"] == pytest.approx(lon)
        r = feat["properties"].get("range_m", 600.0)
        ground = np.sqrt(r * r - 60.0 ** 2)
        assert dist_to_path_geodesic(lat, lon, flown_lat, flown_lon) <= ground + 0.05


def test_geographic_bad_input(tmp_path, capsys):
    f = tmp_path / "bad.geojson"
    f.write_text('{"type": "FeatureCollection", "features": [{"type": "Feature", '
                 '"geometry": {"type": "Point", "coordinates": [144.3, -95.0]}, '
                 '"properties": {}}]}')
    code = main(["plan", str(f), "--range", "100", "--start", "-38,144", "--output",
                 str(tmp_path / "o")])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("error:") and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()
    g = tmp_path / "ok.geojson"
    geojson_deployment(g, n=3)
    for extra, needle in ((["--start", "144.3,-38.1"], "latitude"),
                          (["--start", "-38.1,144.3", "--export", "kmz"], "kmz")):
        code = main(["plan", str(g), "--range", "100", "--output", str(tmp_path / "o2")] + extra)
        _, err = capsys.readouterr()
        assert code == 2 and err.startswith("error:") and needle in err, err
        assert not (tmp_path / "o2").exists()
