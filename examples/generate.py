"""Write the example deployments of the README into this folder (deterministic: fixed seeds).

    python examples/generate.py          # rewrites examples/*.csv, *.geojson, *.toml, *.cetsp

The files are committed; this script only documents how they were made. Needs numpy (and
shapely for the airfield).

* ``sensors.csv``: 40 sensors uniform in the paper's 20 x 20 km square (metric ``id,x,y``).
  From each of the bases (5000,5000) and (15000,15000), every sensor at a 2 km range is
  within one sortie of the default battery (the first seed that gives such a draw).
* ``field.csv``: 15 sensors in a 10 x 6 km strip (y from 2 to 8 km), every fifth with its
  own ``range_m`` (1.5 km).
* ``paper8.csv``: 8 sensors in the paper's 20 x 20 km square (its Fig. 2 setting, N = 8).
* ``clustered.csv``: 3 clusters of 8 sensors within 100 m and 8 scattered sensors along a
  10 km corridor (the collection-schedule example).
* ``uniform60.csv``: 60 sensors uniform in 10 x 10 km (the fleet example), with
  ``bases.csv``, its two bases.
* ``farm.geojson``: LoRa soil-moisture probes on four farms west of
  Geelong (Victoria, Australia), GeoJSON ``[lon, lat]``; the creek gauges have a longer range
  (``range_m``) and the weather stations upload more (``data_bits``).
* ``airfield*``: an airspace example west of Geelong: ``airfield.geojson`` (40 LoRa probes
  on a 16 x 11 km farm, the same sensors as KML Placemarks in ``airfield.kml``),
  ``airfield-no-fly.geojson`` (an airfield strip 9 km x 1.2 km across the middle and five
  smaller restricted areas: the homestead, a wind farm, a substation, a quarry, a school),
  ``airfield-fence.geojson`` (the operating area, with a notch) and ``airfield-bases.csv``.
  Four probes stand inside a zone with a range that reaches out of it.
* ``hill-dem.tif`` and ``hill.geojson``: a terrain example: a GeoTIFF DEM (UTM 55S, 30 m
  cells, 12 x 8 km, plain at 100 m AMSL, a 250 m hill in the middle, a 150 m deep valley to
  the east) and 31 probes without elevations, one of them on the summit (take-off
  -38.0641110,144.0560013 in the west, landing -38.0672384,144.1835201 in the east: the hill
  lies between).
* ``scenario.toml``: radio and UAV parameters (a ``--scenario`` file).
* ``random100.cetsp``: a 100-disk instance of the CETSP benchmark generator's random family
  (``benchmarks/gen_instances.py random 100 --seed 1`` writes the same disks).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
#: the default battery budget (213,444 J x 0.8) at c = 213,444 J / 30 km: metres of flight
SORTIE_M = 0.8 * 30_000.0


def _write(name: str, text: str) -> None:
    (HERE / name).write_text(text, encoding="utf-8", newline="\n")


def _csv(rows: list[tuple], head: str) -> str:
    return head + "\n" + "".join(",".join(str(c) for c in r) + "\n" for r in rows)


def _reachable(xy: np.ndarray, bases: list[tuple[float, float]], r: float) -> bool:
    """From every base, every sensor alone is a sortie within the budget (to its range and to
    the cheaper base, 5% margin): so any chain of sorties of a UAV can collect it."""
    d = np.array([np.hypot(xy[:, 0] - bx, xy[:, 1] - by) for bx, by in bases])
    trip = np.maximum(d[:, None, :] + d[None, :, :] - 2.0 * r, 0.0).min(axis=1)
    return bool(np.all(trip <= 0.95 * SORTIE_M))


def sensors() -> None:
    for seed in range(1000):
        xy = np.round(np.random.default_rng(seed).uniform(0, 20_000, (40, 2)), 1)
        if _reachable(xy, [(5000, 5000), (15_000, 15_000)], 2000.0):
            break
    _write("sensors.csv", _csv([(f"s{i + 1:02d}", x, y) for i, (x, y) in enumerate(xy)],
                               "id,x,y"))


def field() -> None:
    rng = np.random.default_rng(3)
    xy = np.round(rng.uniform((0, 2000), (10_000, 8000), (15, 2)), 1)
    rows = [(f"f{i + 1:02d}", x, y, 1500 if i % 5 == 0 else "") for i, (x, y) in enumerate(xy)]
    _write("field.csv", _csv(rows, "id,x,y,range_m"))


def paper8() -> None:
    xy = np.round(np.random.default_rng(8).uniform(0, 20_000, (8, 2)), 1)
    _write("paper8.csv", _csv([(f"p{i + 1}", x, y) for i, (x, y) in enumerate(xy)], "id,x,y"))


def clustered() -> None:
    rng = np.random.default_rng(7)
    rows = []
    for k, c in enumerate(((2500.0, 4200.0), (5200.0, 6300.0), (7800.0, 4700.0))):
        for j in range(8):
            x, y = np.round(np.asarray(c) + rng.uniform(-50, 50, 2), 1)
            rows.append((f"c{k + 1}-{j + 1}", x, y))
    for j, (x, y) in enumerate(np.round(rng.uniform((500, 3000), (9500, 7000), (8, 2)), 1)):
        rows.append((f"s{j + 1}", x, y))
    _write("clustered.csv", _csv(rows, "id,x,y"))


def uniform60() -> None:
    xy = np.round(np.random.default_rng(60).uniform(0, 10_000, (60, 2)), 1)
    _write("uniform60.csv", _csv([(f"u{i + 1:02d}", x, y) for i, (x, y) in enumerate(xy)],
                                 "id,x,y"))
    _write("bases.csv", _csv([("west shed", 2500, 5000), ("east shed", 7500, 5000)],
                             "name,x,y"))


def farm() -> None:
    rng = np.random.default_rng(2024)
    lat0, lon0 = -38.125, 144.36              # centre of the corridor take-off -> landing
    km_lat, km_lon = 1 / 111.0, 1 / (111.0 * math.cos(math.radians(lat0)))
    feats = []

    def add(props: dict, e_km: float, n_km: float) -> None:
        lon, lat = round(lon0 + e_km * km_lon, 6), round(lat0 + n_km * km_lat, 6)
        feats.append({"type": "Feature", "geometry": {"type": "Point",
                                                      "coordinates": [lon, lat]},
                      "properties": props})

    # soil probes in the paddocks of four farms along the corridor (east, north in km)
    farms = {"ridge": (-4.0, -1.2), "creek": (-1.2, 0.4), "hill": (1.6, -0.6),
             "vale": (4.2, 1.4)}
    for name, (e, n) in farms.items():
        for j in range(5):
            de, dn = rng.uniform(-1.0, 1.0, 2)
            add({"id": f"{name}-{j + 1}", "kind": "soil probe"}, e + de, n + dn)
    for j, (e, n) in enumerate(((-2.6, 0.9), (0.3, -1.8), (3.0, 2.4))):
        add({"id": f"gauge-{j + 1}", "kind": "creek gauge", "range_m": 900}, e, n)
    for j, (e, n) in enumerate(((-3.5, 0.8), (2.8, -1.5))):
        add({"id": f"weather-{j + 1}", "kind": "weather station", "data_bits": 2e6}, e, n)
    _write("farm.geojson", json.dumps({"type": "FeatureCollection", "features": feats},
                                      indent=1) + "\n")


AIRFIELD_LAT0, AIRFIELD_LON0 = -38.10, 144.05   # south-west corner of the farm


def _airfield_ll(x: float, y: float) -> tuple[float, float]:
    """Local metres (east, north of the farm's corner) to (lon, lat), 7 decimals."""
    lat = AIRFIELD_LAT0 + y / 111_320.0
    lon = AIRFIELD_LON0 + x / (111_320.0 * math.cos(math.radians(AIRFIELD_LAT0)))
    return round(lon, 7), round(lat, 7)


def _ring(pts: list[tuple[float, float]]) -> list[list[float]]:
    ring = [list(_airfield_ll(x, y)) for x, y in pts]
    return ring + [ring[0]]


def _circle(cx: float, cy: float, r: float, k: int, turn: float = 0.0
            ) -> list[tuple[float, float]]:
    return [(cx + r * math.cos(turn + 2 * math.pi * i / k),
             cy + r * math.sin(turn + 2 * math.pi * i / k)) for i in range(k)]


def airfield_zones() -> dict[str, list[tuple[float, float]]]:
    """The six no-fly zones in local metres."""
    a = math.radians(8.0)
    ca, sa = math.cos(a), math.sin(a)
    strip = [(8000 + ca * u - sa * v, 5500 + sa * u + ca * v)
             for u, v in ((-4500, -600), (4500, -600), (4500, 600), (-4500, 600))]
    return {"Airfield": strip,
            "Homestead": _circle(3000, 8600, 400, 32),
            "Wind farm": _circle(13000, 8500, 700, 5, 0.3),
            "Substation": [(12300, 2300), (12700, 2300), (12700, 2700), (12300, 2700)],
            "Quarry": [(4000, 1500), (5200, 1800), (4400, 2700)],
            "School": _circle(14500, 5200, 300, 24)}


AIRFIELD_FENCE = [(0, 0), (16000, 0), (16000, 11000), (9000, 11000), (8000, 9500),
                  (7000, 11000), (0, 11000)]


def airfield() -> None:
    zones = airfield_zones()
    import shapely

    polys = {k: shapely.Polygon(v) for k, v in zones.items()}
    fence = shapely.Polygon(AIRFIELD_FENCE)
    rng = np.random.default_rng(21)
    pts: list[tuple[str, float, float, float | None]] = []
    while len(pts) < 36:
        x, y = rng.uniform(600, 15400), rng.uniform(600, 10400)
        p = shapely.Point(x, y)
        if fence.buffer(-600).contains(p) and all(q.distance(p) > 100 for q in polys.values()):
            pts.append((f"probe-{len(pts) + 1:02d}", round(x, 1), round(y, 1), None))
    # inside a zone, 300 m from its edge, with a range that reaches 300 m out of it
    a = math.radians(8.0)
    for k, (u, v) in enumerate(((-2500, 300), (1000, -300), (3500, 300))):
        x, y = 8000 + math.cos(a) * u - math.sin(a) * v, 5500 + math.sin(a) * u + \
            math.cos(a) * v
        pts.append((f"strip-{k + 1}", round(x, 1), round(y, 1), 600.0))
    pts.append(("windfarm-1", 13000.0, 8500.0 - 350.0, 600.0))
    feats, marks = [], []
    for name, x, y, r in pts:
        lon, lat = _airfield_ll(x, y)
        props: dict = {"id": name}
        if r is not None:
            props["range_m"] = r
        feats.append({"type": "Feature", "geometry": {"type": "Point",
                                                      "coordinates": [lon, lat]},
                      "properties": props})
        ext = "" if r is None else (f"<ExtendedData><Data name=\"range_m\"><value>{r:g}"
                                    f"</value></Data></ExtendedData>")
        marks.append(f"  <Placemark><name>{name}</name>{ext}<Point><coordinates>{lon},{lat}"
                     f"</coordinates></Point></Placemark>\n")
    _write("airfield.geojson", json.dumps({"type": "FeatureCollection", "features": feats},
                                          indent=1) + "\n")
    _write("airfield.kml", '<?xml version="1.0" encoding="UTF-8"?>\n'
           '<kml xmlns="http://www.opengis.net/kml/2.2"><Document>\n'
           '  <name>airfield probes</name>\n' + "".join(marks) + "</Document></kml>\n")
    zf = [{"type": "Feature", "properties": {"name": k},
           "geometry": {"type": "Polygon", "coordinates": [_ring(v)]}}
          for k, v in zones.items()]
    _write("airfield-no-fly.geojson", json.dumps({"type": "FeatureCollection",
                                                  "features": zf}, indent=1) + "\n")
    ff = [{"type": "Feature", "properties": {"name": "farm"},
           "geometry": {"type": "Polygon", "coordinates": [_ring(AIRFIELD_FENCE)]}}]
    _write("airfield-fence.geojson", json.dumps({"type": "FeatureCollection",
                                                 "features": ff}, indent=1) + "\n")
    bases = [("home", 1000.0, 1000.0), ("north shed", 14500.0, 10000.0)]
    rows = []
    for name, x, y in bases:
        lon, lat = _airfield_ll(x, y)
        rows.append((name, lat, lon))
    _write("airfield-bases.csv", _csv(rows, "name,lat,lon"))


def hill() -> None:
    import pyproj
    import rasterio
    from rasterio.transform import from_origin

    to_utm = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32755", always_xy=True)
    to_ll = pyproj.Transformer.from_crs("EPSG:32755", "EPSG:4326", always_xy=True)
    x0, y0 = to_utm.transform(144.05, -38.10)
    cell, w, h = 30.0, 400, 267

    def ground(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return (100.0 + 250.0 * np.exp(-((x - 6000) ** 2 + (y - 4000) ** 2) / (2 * 1200.0 ** 2))
                - 150.0 * np.exp(-((x - 9500) ** 2 + (y - 4000) ** 2) / (2 * 900.0 ** 2)))

    xs = (np.arange(w) + 0.5) * cell
    ys = (h - np.arange(h) - 0.5) * cell
    z = ground(xs[None, :], ys[:, None]).astype(np.float32)
    with rasterio.open(HERE / "hill-dem.tif", "w", driver="GTiff", width=w, height=h, count=1,
                       dtype="float32", crs="EPSG:32755",
                       transform=from_origin(x0, y0 + h * cell, cell, cell),
                       compress="deflate", predictor=3) as ds:
        ds.write(z, 1)
    rng = np.random.default_rng(5)
    pts = [(f"probe-{k + 1:02d}", x, y) for k, (x, y) in
           enumerate(rng.uniform([700, 700], [11300, 7300], (30, 2)))]
    pts.append(("summit", 6000.0, 4000.0))
    feats = []
    for name, x, y in pts:
        lon, lat = to_ll.transform(x0 + x, y0 + y)
        feats.append({"type": "Feature", "properties": {"id": name},
                      "geometry": {"type": "Point",
                                   "coordinates": [round(lon, 7), round(lat, 7)]}})
    _write("hill.geojson", json.dumps({"type": "FeatureCollection", "features": feats},
                                      indent=1) + "\n")


def scenario() -> None:
    _write("scenario.toml", """\
# radio and UAV parameters of a deployment (dronemule plan/optimize-range --scenario FILE)
[radio]
bits = 4e5            # bits each sensor uploads
snr_target_db = 6.0   # target SNR of an upload
bandwidth_hz = 125e3  # LoRa channel

[uav]
speed_kmh = 54.0      # cruise speed
e_max_j = 213444.0    # battery (DJI Mavic 3)
p_hover_w = 170.0     # hover power of the holds
""")


def cetsp() -> None:
    n, rng = 100, np.random.default_rng(1)
    c = rng.uniform(-n, n, (n, 2))
    r = n * rng.uniform(0.01, 0.02, n)
    lines = ["//Depot: 0, 0, 0"]      # the format of benchmarks/gen_instances.py
    lines += [f"{x:.10g} {y:.10g} 0 {ri:.10g} 1" for (x, y), ri in zip(c, r)]
    _write("random100.cetsp", "\n".join(lines) + "\n")


if __name__ == "__main__":
    for make in (field, paper8, sensors, clustered, uniform60, farm, airfield, hill, scenario,
                 cetsp):
        make()
