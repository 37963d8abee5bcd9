"""Take the README's screenshots with the test suite's headless Chromium.

    .venv/bin/python scripts/screenshots.py            # writes docs/figures/plan_html.png
                                                       # and docs/figures/web_app.png

plan_html.png is the demo's plan.html (``dronemule demo``), opened from file:// offline;
web_app.png is ``dronemule serve`` after planning a GeoJSON deployment near Geelong (the map
tiles cannot load here, so the app shows its plain background).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

CLI = "import sys; from dronemule.cli import main; sys.exit(main())"
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from browser import chromium, overlay_paths, wait_for


def _geojson(path: Path, n: int = 14, seed: int = 5) -> None:
    from pyproj import Geod

    geod = Geod(ellps="WGS84")
    rng = np.random.default_rng(seed)
    feats = []
    for i in range(n):
        lon, lat, _ = geod.fwd(144.36, -38.13, rng.uniform(0, 360), rng.uniform(500, 9000))
        feats.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat]},
                      "properties": {"id": f"farm-{i + 1}",
                                     **({"range_m": 900.0} if i % 4 == 0 else {})}})
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))


def plan_html(out_png: Path, work: Path) -> None:
    """The demo's plan.html."""
    subprocess.run([sys.executable, "-c", CLI, "demo", "--output", str(work / "demo"),
                    "--time-limit", "2"], check=True, stdout=subprocess.DEVNULL)
    with chromium(1200, 760) as d:
        d.get((work / "demo" / "plan.html").as_uri())
        wait_for(lambda: overlay_paths(d, "dm-track"), 30, "the path")
        time.sleep(0.5)
        d.save_screenshot(str(out_png))


def web_app(out_png: Path, work: Path) -> None:
    """The app after planning a geographic deployment."""
    f = work / "farm.geojson"
    _geojson(f)
    proc = subprocess.Popen([sys.executable, "-c", CLI, "serve", "--port", "0"],
                            stdout=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
    try:
        url = proc.stdout.readline().split()[2].rstrip("/")
        with chromium(1400, 940) as d:
            d.get(url + "/")
            wait_for(lambda: d.execute_script(
                "return document.querySelectorAll('#advanced-fields [data-field]').length"), 20,
                "the options")
            d.find_element("id", "sensors").send_keys(str(f))
            for k, v in (("range", "600"), ("altitude", "60"), ("start", "-38.165,144.30"),
                         ("end", "-38.09,144.43"), ("time_limit", "5")):
                d.find_element("id", f"f-{k}").send_keys(v)
            wait_for(lambda: overlay_paths(d, "dm-sensor"), 30, "the preview")
            d.find_element("id", "run").click()
            wait_for(lambda: d.find_element("id", "status").text.startswith("done"), 120,
                     "the plan")
            wait_for(lambda: overlay_paths(d, "dm-track"), 30, "the path")
            time.sleep(0.8)
            d.save_screenshot(str(out_png))
    finally:
        proc.terminate()
        proc.wait(20)


def main() -> int:
    """Write both screenshots into docs/figures/."""
    figs = ROOT / "docs" / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        plan_html(figs / "plan_html.png", Path(tmp))
        web_app(figs / "web_app.png", Path(tmp))
    print(f"wrote {figs / 'plan_html.png'} and {figs / 'web_app.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
