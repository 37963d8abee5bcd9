"""Terrain at scale: a DEM of 5,000 x 5,000 cells and 1,000 sensors plan within the time limit.

    .venv/bin/python benchmarks/bench_terrain.py [--limits 10,60] [--cells 5000]
        [--sensors 1000] [--out docs/bench/terrain.md]

The DEM: ``--cells`` x ``--cells`` float32 cells of 10 m in UTM 55S (50 x 50 km at the
default), a plain at 100 m AMSL with 12 Gaussian hills (30-150 m high, 1-5 km wide) and 4
valleys, written once (deflate) to a temporary folder. The sensors: uniform, no elevations
(the DEM gives them), range 800 m, a closed tour from the south-west corner, one flight
(``battery_j=1e12``). Timed like the command line: the clock starts before the deployment is
loaded (the DEM read included) and ``run_budget`` keeps back what writing takes; reported:
the whole call's wall time over the limit (at most 1.10 is the requirement), the altitude
rounds of ``--altitude auto``, the altitude and the least clearance (recomputed here from the
path with the DEM, not taken from the planner).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from dronemule import PlanOptions, load_deployment, plan_mission  # noqa: E402
from dronemule.mission.planner import run_budget  # noqa: E402

RANGE_M = 800.0
FIXED_M = 300.0


def write_dem(path: Path, cells: int, seed: int = 0) -> tuple[float, float, float]:
    """The hilly DEM; returns its south-west corner (UTM x, y) and the cell size."""
    import pyproj
    import rasterio
    from rasterio.transform import from_origin

    rng = np.random.default_rng(seed)
    cell = 10.0
    side = cells * cell
    x0, y0 = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32755",
                                         always_xy=True).transform(144.0, -38.4)
    bumps = [(rng.uniform(0, side), rng.uniform(0, side), rng.uniform(30, 150),
              rng.uniform(1000, 5000)) for _ in range(12)]
    bumps += [(rng.uniform(0, side), rng.uniform(0, side), -rng.uniform(30, 80),
               rng.uniform(800, 3000)) for _ in range(4)]
    with rasterio.open(path, "w", driver="GTiff", width=cells, height=cells, count=1,
                       dtype="float32", crs="EPSG:32755",
                       transform=from_origin(x0, y0 + side, cell, cell), compress="deflate",
                       predictor=3, tiled=True) as ds:
        xs = (np.arange(cells) + 0.5) * cell
        for r0 in range(0, cells, 500):
            rows = np.arange(r0, min(cells, r0 + 500))
            ys = side - (rows + 0.5) * cell
            z = np.full((len(rows), cells), 100.0)
            for bx, by, bh, bs in bumps:
                z += bh * np.exp(-((xs[None, :] - bx) ** 2 + (ys[:, None] - by) ** 2)
                                 / (2 * bs * bs))
            ds.write(z.astype(np.float32), 1,
                     window=rasterio.windows.Window(0, r0, cells, len(rows)))
    return x0, y0, cell


def sensors_file(path: Path, n: int, x0: float, y0: float, side: float, seed: int = 1
                 ) -> tuple[float, float]:
    """``n`` sensors uniform in the DEM (1 km from its edges); returns the start (lat, lon)."""
    import pyproj

    inv = pyproj.Transformer.from_crs("EPSG:32755", "EPSG:4326", always_xy=True)
    rng = np.random.default_rng(seed)
    xy = rng.uniform(1000.0, side - 1000.0, (n, 2))
    lon, lat = inv.transform(x0 + xy[:, 0], y0 + xy[:, 1])
    feats = [{"type": "Feature", "properties": {"id": f"s{k}"},
              "geometry": {"type": "Point", "coordinates": [float(a), float(b)]}}
             for k, (a, b) in enumerate(zip(lon, lat))]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    slon, slat = inv.transform(x0 + 600.0, y0 + 600.0)
    return float(slat), float(slon)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--limits", default="10,60")
    ap.add_argument("--cells", type=int, default=5000)
    ap.add_argument("--sensors", type=int, default=1000)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "bench" / "terrain.md")
    args = ap.parse_args()
    limits = [float(v) for v in args.limits.split(",")]
    load0 = os.getloadavg()[0]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        dem = Path(tmp) / "dem.tif"
        t = time.perf_counter()
        x0, y0, cell = write_dem(dem, args.cells)
        t_write = time.perf_counter() - t
        sens = Path(tmp) / "sensors.geojson"
        start = sensors_file(sens, args.sensors, x0, y0, args.cells * cell)
        for limit in limits:
            for auto in (True, False):
                t0 = time.perf_counter()
                try:
                    dep = load_deployment(sens, range_m=RANGE_M,
                                          altitude=None if auto else FIXED_M, start=start,
                                          dem=dem)
                    stop = run_budget(limit, None, dep.problem.n, t0)
                    m = plan_mission(dep, PlanOptions(seed=0, battery_j=1e12, ideal_upload=True,
                                                      auto_altitude=auto), stop=stop)
                    err = ""
                except Exception as exc:   # a refused plan is a row too
                    m, err = None, f"{type(exc).__name__}: {exc}"[:120]
                wall = time.perf_counter() - t0
                if m is None:
                    rows.append((limit, auto, wall, None, None, None, None, err))
                    continue
                rec = m.parameters["terrain"]
                d = m.deployment
                s, _, g = d.terrain.dem.profile(np.asarray(m.result.path), d.projection)
                least = rec["alt_amsl_m"] - float(np.max(g))
                rows.append((limit, auto, wall, rec["altitude_m"], rec["altitude_rounds"],
                             least, m.length_m, ""))
                print(rows[-1], flush=True)
    load1 = os.getloadavg()[0]
    lines = ["## Terrain at scale", "",
             f"`.venv/bin/python benchmarks/bench_terrain.py --limits {args.limits} --cells "
             f"{args.cells} --sensors {args.sensors}` ({time.strftime('%Y-%m-%d')}, "
             f"{os.cpu_count()} cores, load {load0:.1f} at the start and {load1:.1f} at the "
             f"end). DEM {args.cells:,} x {args.cells:,} cells of 10 m (written in "
             f"{t_write:.0f} s), {args.sensors:,} sensors without elevations, range "
             f"{RANGE_M:g} m, one flight, `--ideal-upload`; the wall time counts the DEM read "
             f"and the deployment (as the command line's clock does); the least clearance is "
             f"recomputed from the path with the DEM. Fixed altitude: {FIXED_M:g} m above "
             f"home.", "",
             "| limit (s) | altitude | wall (s) | wall / limit | altitude above home (m) | "
             "rounds | least clearance (m) | length (km) | note |",
             "|---|---|---|---|---|---|---|---|---|"]
    for limit, auto, wall, h, rounds, least, length, err in rows:
        lines.append(f"| {limit:g} | {'auto' if auto else 'fixed'} | {wall:.1f} | "
                     f"{wall / limit:.2f} | {'-' if h is None else f'{h:.1f}'} | "
                     f"{'-' if rounds is None else rounds} | "
                     f"{'-' if least is None else f'{least:.1f}'} | "
                     f"{'-' if length is None else f'{length / 1e3:.1f}'} | {err} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
