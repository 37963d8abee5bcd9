"""plan.html in a real headless Chromium, opened from file:// with no network.

The demo's page must draw every region, sensor, waypoint and the path (SVG in Leaflet's
overlay pane, counted against plan.json, and placed where plan.json says up to one scale and
offset), log no console error and load nothing from outside; a hostile sensor id shows as text;
a geographic plan falls back to a plain background when the tiles cannot load.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from browser import (
    chromium,
    circle_centre,
    console_errors,
    overlay_paths,
    polyline_points,
    wait_for,
)
from dronemule.cli import main

pytestmark = pytest.mark.timeout(240)

XSS = "<img src=x onerror=alert(1)>"
BREAKOUT = "</script><script>window.__pwned=1</script><!--"


def _run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert code == 0, err
    return out


def _tooltips(driver) -> list[str]:
    """Text of the open tooltips (textContent: also where the box leaves the viewport)."""
    return driver.execute_script(
        "return Array.from(document.querySelectorAll('.leaflet-tooltip-pane .leaflet-tooltip'))"
        ".map(t => t.textContent);")


def _open(driver, path: Path, wait_cls: str = "dm-sensor"):
    driver.get(path.resolve().as_uri())
    wait_for(lambda: overlay_paths(driver, wait_cls), 30, f"{wait_cls} drawn")


def test_demo_plan_html_offline(tmp_path, capsys):
    out = tmp_path / "demo"
    _run(["demo", "--output", out, "--time-limit", 1], capsys)
    doc = json.loads((out / "plan.json").read_text())
    page = (out / "plan.html").read_text(encoding="utf-8")
    assert "<script src=" not in page and "<link rel=\"stylesheet\"" not in page  # inlined
    with chromium() as d:
        _open(d, out / "plan.html", "dm-track")
        sensors = overlay_paths(d, "dm-sensor")
        regions = overlay_paths(d, "dm-region")
        waypoints = overlay_paths(d, "dm-waypoint")
        tracks = overlay_paths(d, "dm-track")
        assert len(sensors) == len(doc["sensors"]) == 8
        assert len(regions) == sum(s["range_m"] > 0 for s in doc["sensors"])
        assert len(waypoints) == len(doc["path"]) - 2
        assert len(tracks) == 1
        assert len(overlay_paths(d, "dm-start")) == len(overlay_paths(d, "dm-end")) == 1
        # the drawing is plan.json up to one scale and offset (y flipped: screen y grows down)
        px = np.array(polyline_points(tracks[0]))
        xy = np.array(doc["path"], float)
        assert px.shape == xy.shape
        A = np.column_stack([xy[:, 0], np.ones(len(xy))])
        sx, *_ = np.linalg.lstsq(A, px[:, 0], rcond=None)
        sy, *_ = np.linalg.lstsq(np.column_stack([-xy[:, 1], np.ones(len(xy))]), px[:, 1],
                                 rcond=None)
        assert sx[0] > 0 and sx[0] == pytest.approx(sy[0], rel=1e-3)

        def to_px(p):
            return (sx[0] * p[0] + sx[1], sy[0] * -p[1] + sy[1])

        np.testing.assert_allclose(px, [to_px(p) for p in xy], atol=1.0)
        np.testing.assert_allclose([circle_centre(w) for w in waypoints],
                                   [to_px(p) for p in xy[1:-1]], atol=1.0)
        got = sorted(circle_centre(s) for s in sensors)
        want = sorted(to_px((s["x"], s["y"])) for s in doc["sensors"])
        np.testing.assert_allclose(got, want, atol=1.0)
        # summary box: method and length from plan.json; a scale bar in metres
        summary = d.find_element("css selector", ".dm-summary").text
        assert doc["method"] in summary and f"{doc['length_m'] / 1000:,.3f} km" in summary
        assert "8 of 8" in summary
        assert d.find_element("css selector", ".leaflet-control-scale-line").text.endswith("km")
        # offline: nothing but the page itself was loaded; no console error
        loaded = d.execute_script(
            "return performance.getEntriesByType('resource').map(e => e.name);")
        assert [u for u in loaded if not u.startswith(("data:", "file:"))] == []
        assert console_errors(d) == []


def test_tooltips_and_hostile_ids_render_as_text(tmp_path, capsys):
    from selenium.common.exceptions import NoAlertPresentException
    from selenium.webdriver.common.action_chains import ActionChains

    ids = [XSS, BREAKOUT, "plain"]
    f = tmp_path / "x.csv"
    f.write_text("id,x,y\n" + "".join(f"{i},{x},{y}\n" for i, (x, y) in
                                      zip(ids, [(2000, 3000), (6000, 500), (9000, 2500)])))
    out = tmp_path / "o"
    _run(["plan", f, "--range", 800, "--start", "0,0", "--end", "10000,0", "--method", "exact",
          "--output", out], capsys)
    doc = json.loads((out / "plan.json").read_text())
    assert [s["id"] for s in doc["sensors"]] == ids
    with chromium() as d:
        _open(d, out / "plan.html")
        assert d.execute_script("return window.__pwned === undefined")
        assert d.execute_script("return document.querySelectorAll('img').length") == 0
        markers = d.find_elements("css selector", ".leaflet-overlay-pane path.dm-sensor")
        assert len(markers) == 3
        texts = []
        for m in markers:
            ActionChains(d).move_to_element(m).perform()
            texts += wait_for(lambda: _tooltips(d), 10, "a tooltip")
            ActionChains(d).move_by_offset(0, 60).perform()
        for sid in ids:
            assert any(f"sensor {sid}" in t for t in texts), (sid, texts)
        # the tooltip rows: range, served at (a waypoint, the start or the end)
        assert all("range800 m" in t and "served atwaypoint" in t for t in texts
                   if t.startswith("sensor ")), texts
        assert d.execute_script("return document.querySelectorAll('img').length") == 0
        assert d.execute_script("return window.__pwned === undefined")
        with pytest.raises(NoAlertPresentException):
            d.switch_to.alert.text  # noqa: B018 - raises when no alert is open
        assert console_errors(d) == []


def _tooltip_box(driver) -> dict:
    """Bounding box of the open tooltip, and the viewport's size."""
    return driver.execute_script(
        "var t = document.querySelector('.leaflet-tooltip-pane .leaflet-tooltip');"
        "if (!t) { return null; }"
        "var r = t.getBoundingClientRect();"
        "return {left: r.left, top: r.top, right: r.right, bottom: r.bottom, width: r.width,"
        " height: r.height, vw: document.documentElement.clientWidth,"
        " vh: document.documentElement.clientHeight, text: t.textContent};")


def test_sensor_tooltip_is_a_readable_box(tmp_path, capsys):
    """A sensor's tooltip is a box wider than tall, on screen, whatever the id's length (Leaflet
    puts it in a pane of zero width: without a width of its own it shrank to one character)."""
    from selenium.webdriver.common.action_chains import ActionChains

    long_id = "gateway-" * 8 + "end"
    f = tmp_path / "s.csv"
    f.write_text("sensor_id,x,y,range\n" + "".join(
        f"{i},{x},{y},800\n" for i, (x, y) in zip(["a", "b", long_id],
                                                  [(2000, 3000), (6000, 500), (9000, 2500)])))
    out = tmp_path / "o"
    _run(["plan", f, "--start", "0,0", "--end", "10000,0", "--method", "exact", "--output", out],
         capsys)
    with chromium() as d:
        _open(d, out / "plan.html")
        markers = d.find_elements("css selector", ".leaflet-overlay-pane path.dm-sensor")
        assert len(markers) == 3
        boxes = []
        for k, m in enumerate(markers):
            ActionChains(d).move_to_element(m).perform()
            boxes.append(wait_for(lambda: _tooltip_box(d), 10, "a tooltip"))
            d.save_screenshot(str(tmp_path / f"tooltip-{k}.png"))
            ActionChains(d).move_by_offset(0, 80).perform()
            wait_for(lambda: _tooltip_box(d) is None, 10, "the tooltip closed")
        for b in boxes:
            assert b["text"].startswith("sensor "), b
            assert b["width"] >= 150 and b["height"] <= 200, b
            assert b["width"] <= 400, b  # a long id wraps inside a bounded box
            assert b["left"] >= 0 and b["top"] >= 0, b
            assert b["right"] <= b["vw"] and b["bottom"] <= b["vh"], b
        # the label/value rows are on one line each: label and value side by side
        assert any(long_id in b["text"] for b in boxes)
        rows = d.execute_script(
            "return Array.from(document.querySelectorAll('.dm-tip-k')).length")
        assert rows == 0  # closed
        ActionChains(d).move_to_element(markers[0]).perform()
        wait_for(lambda: _tooltip_box(d), 10, "a tooltip")
        tops = d.execute_script(
            "return Array.from(document.querySelectorAll('.leaflet-tooltip .dm-tip-row'))"
            ".map(r => [r.children[0].getBoundingClientRect().top,"
            " r.children[1].getBoundingClientRect().top,"
            " r.getBoundingClientRect().height]);")
        assert tops and all(abs(k - v) < 2 and h < 40 for k, v, h in tops), tops
        assert console_errors(d) == []


def test_waypoint_tooltip_holds_and_serves(tmp_path):
    """Fields added by other features (holds_s, schedule) appear when present."""
    from selenium.webdriver.common.action_chains import ActionChains

    from dronemule.plotting.html import write_plan_html

    doc = {"method": "best", "length_m": 2000.0, "start": [0, 0], "end": [2000, 0],
           "path": [[0, 0], [1000, 50], [2000, 0]], "holds_s": [0, 12.5, 0],
           "duration_s": 132.5, "speed_mps": 16.0,
           "schedule": [{"id": "s1", "t_start_s": 60.0, "t_end_s": 72.5, "channel": 0}],
           "sensors": [{"id": "s1", "x": 1000, "y": 100, "range_m": 80, "segment": 0,
                        "served_at": [990, 49.5]}], "parameters": {"altitude_m": 0}}
    write_plan_html(doc, tmp_path / "plan.html")
    with chromium() as d:
        _open(d, tmp_path / "plan.html", "dm-waypoint")
        wp = d.find_element("css selector", ".leaflet-overlay-pane path.dm-waypoint")
        assert "dm-hold" in wp.get_attribute("class")
        ActionChains(d).move_to_element(wp).perform()
        tip = wait_for(lambda: _tooltips(d), 10, "the waypoint tooltip")[-1]
        assert "waypoint 1" in tip and "12.5 s" in tip and "s1" in tip
        ActionChains(d).move_by_offset(0, 80).perform()
        s = d.find_element("css selector", ".leaflet-overlay-pane path.dm-sensor")
        ActionChains(d).move_to_element(s).perform()
        tip = wait_for(lambda: [t for t in _tooltips(d) if "sensor" in t], 10, "sensor tip")[-1]
        assert "waypoint 1" in tip and "60 s to 72.5 s" in tip and "channel 0" in tip
        summary = d.find_element("css selector", ".dm-summary").text
        assert "2 min 12 s" in summary and "16.00 m/s" in summary
        assert console_errors(d) == []


def test_geographic_plan_falls_back_to_plain_background(tmp_path, capsys):
    sys.path.insert(0, str(Path(__file__).parent))
    from test_geo_cli import geojson_deployment

    f = tmp_path / "farm.geojson"
    feats = geojson_deployment(f)
    out = tmp_path / "m"
    _run(["plan", f, "--range", 600, "--altitude", 60, "--start", "-38.15,144.30", "--end",
          "-38.10,144.42", "--method", "exact", "--output", out], capsys)
    page = (out / "plan.html").read_text(encoding="utf-8")
    # OSM's required attribution goes with the tile layer
    assert "https://www.openstreetmap.org/copyright" in page
    with chromium() as d:  # every host but loopback resolves to nothing: tiles fail
        _open(d, out / "plan.html", "dm-track")
        assert len(overlay_paths(d, "dm-sensor")) == len(feats)
        note = wait_for(lambda: d.execute_script(
            "var n = document.querySelector('.dm-note'); return n && n.textContent;"), 30,
            "the offline note")
        assert "plain background" in note
        assert d.execute_script("return document.querySelectorAll('.leaflet-tile').length") \
            == 0
        assert d.find_element("css selector", ".leaflet-control-scale-line").text


def test_json_block_cannot_break_out():
    from dronemule.plotting.html import json_for_script, plan_html

    nasty = {"id": "</script><!--<script>\u2028\u2029&amp;", "n": [1.5, None, True]}
    text = json_for_script(nasty)
    assert "<" not in text and ">" not in text and "&" not in text
    assert "\u2028" not in text and "\u2029" not in text
    assert json.loads(text) == nasty
    doc = {"method": "exact", "path": [[0, 0], [10, 0]], "length_m": 10.0,
           "sensors": [{"id": nasty["id"], "x": 5, "y": 1, "range_m": 2, "segment": 0}]}
    page = plan_html(doc)
    # the only </script> tags are the page's own four script blocks
    assert page.lower().count("</script") == 4 and page.count("<!--") == 0


def test_sorties_one_line_per_sortie_coloured_per_uav(tmp_path):
    """A plan with ``sorties`` (the split-plan format) draws one polyline per sortie."""
    from dronemule.plotting.html import map_data, write_plan_html

    sorties = [
        {"uav": 1, "index": 1, "path": [[0, 0], [1000, 800], [0, 0]], "holds_s": [0, 5, 0],
         "sensors": ["a"], "length_m": 2561.2, "duration_s": 160.0, "energy_j": 9000.0},
        {"uav": 1, "index": 2, "path": [[0, 0], [-900, 700], [0, 0]], "holds_s": [0, 0, 0],
         "sensors": ["b"], "length_m": 2280.4, "duration_s": 140.0, "energy_j": 8000.0},
        {"uav": 2, "index": 1, "path": [[0, 0], [200, -1200], [0, 0]], "holds_s": [0, 0, 0],
         "sensors": ["c"], "length_m": 2433.1, "duration_s": 150.0, "energy_j": 8500.0}]
    doc = {"method": "best", "path": [[0, 0]], "sorties": sorties,
           "sensors": [{"id": "a", "x": 1000, "y": 900, "range_m": 150},
                       {"id": "b", "x": -950, "y": 760, "range_m": 150},
                       {"id": "c", "x": 260, "y": -1300, "range_m": 150}],
           "parameters": {"altitude_m": 0}}
    data = map_data(doc)
    assert [t["label"] for t in data["tracks"]] == ["UAV 1, sortie 1", "UAV 1, sortie 2",
                                                    "UAV 2, sortie 1"]
    # each sensor is served by the waypoint of its own sortie
    assert [(s["waypoint"]["track"], s["waypoint"]["seq"]) for s in data["sensors"]] == \
        [(0, 1), (1, 1), (2, 1)]
    assert ["sorties", "3"] in data["summary"] and ["UAVs", "2"] in data["summary"]
    write_plan_html(doc, tmp_path / "plan.html")
    with chromium() as d:
        _open(d, tmp_path / "plan.html", "dm-track")
        assert len(overlay_paths(d, "dm-track")) == 3
        assert len(overlay_paths(d, "dm-waypoint")) == 3
        strokes = d.execute_script(
            "return Array.from(document.querySelectorAll('path.dm-track'))"
            ".map(e => e.getAttribute('stroke'));")
        assert strokes[0] == strokes[1] != strokes[2]
        legend = d.find_element("css selector", ".dm-legend").text
        assert "UAV 1" in legend and "UAV 2" in legend
        assert console_errors(d) == []


def _square(lat, lon, d):
    return [[lat - d, lon - d], [lat - d, lon + d], [lat + d, lon + d], [lat + d, lon - d]]


def test_airspace_no_fly_zones_and_fence(tmp_path, capsys):
    """plan.json's ``airspace``: red no-fly polygons named in their tooltips and the fence as a
    dashed outline, in a layer the legend toggles; the page logs no error of its own."""
    from selenium.webdriver.common.action_chains import ActionChains

    from dronemule.plotting.html import map_data, write_plan_html

    sys.path.insert(0, str(Path(__file__).parent))
    from test_geo_cli import geojson_deployment

    f = tmp_path / "farm.geojson"
    geojson_deployment(f)
    out = tmp_path / "m"
    _run(["plan", f, "--range", 600, "--altitude", 60, "--start", "-38.15,144.30", "--end",
          "-38.10,144.42", "--method", "exact", "--output", out], capsys)
    doc = json.loads((out / "plan.json").read_text())
    ll = np.array(doc["path_latlon"] + [[s["lat"], s["lon"]] for s in doc["sensors"]])
    (la0, lo0), (la1, lo1) = ll.min(axis=0) - 0.03, ll.max(axis=0) + 0.03
    # the no-fly squares lie in the fence's empty southern strip: nothing else drawn there
    doc["airspace"] = {"buffer_m": 5.0,
                       "no_fly": [{"name": "Airfield " + XSS, "polygon": _square(la0 + 0.012,
                                                                                lo0 + 0.012,
                                                                                0.006)},
                                  {"name": "Homestead", "polygon": _square(
                                      la0 + 0.012, (lo0 + lo1) / 2, 0.006)}],
                       "fence": {"name": "fence", "polygon": [[la0, lo0], [la0, lo1],
                                                              [la1, lo1], [la1, lo0]]}}
    write_plan_html(doc, tmp_path / "plan.html")
    with chromium() as d:
        _open(d, tmp_path / "plan.html", "dm-nofly")
        nofly = overlay_paths(d, "dm-nofly")
        fence = overlay_paths(d, "dm-fence")
        assert len(nofly) == 2 and len(fence) == 1
        assert all(len(polyline_points(p)) == 4 and p.rstrip().endswith("z") for p in nofly)
        styles = d.execute_script(
            "return ['dm-nofly', 'dm-fence'].map(c => { var e = document.querySelector("
            "'path.' + c); return [e.getAttribute('stroke'), e.getAttribute('fill'),"
            " e.getAttribute('stroke-dasharray')]; });")
        assert styles[0][0] == "#c62828" and styles[0][1] == "#e53935" and not styles[0][2]
        assert styles[1][1] == "none" and styles[1][2] == "8 6"
        # the rest of the plan is drawn as without airspace
        assert len(overlay_paths(d, "dm-sensor")) == len(doc["sensors"])
        assert len(overlay_paths(d, "dm-track")) == len(map_data(doc)["tracks"])
        # the fence holds every other shape: it is the outermost (the map fits it)
        fx = np.array(polyline_points(fence[0]))
        for p in nofly + overlay_paths(d, "dm-track"):
            q = np.array(polyline_points(p))
            assert np.all(q.min(axis=0) >= fx.min(axis=0) - 1)
            assert np.all(q.max(axis=0) <= fx.max(axis=0) + 1)
        # tooltips: each no-fly zone's name (as text), its kind and the buffer
        texts = []
        for el in d.find_elements("css selector", ".leaflet-overlay-pane path.dm-nofly"):
            ActionChains(d).move_to_element(el).perform()
            texts.append(wait_for(lambda: [t for t in _tooltips(d) if "no-fly" in t], 10,
                                  "a no-fly tooltip")[-1])
            ActionChains(d).move_to_element(
                d.find_element("css selector", ".dm-summary")).perform()
            wait_for(lambda: not [t for t in _tooltips(d) if "no-fly" in t], 10,
                     "the tooltip closed")
        assert any(t.startswith("Airfield " + XSS) for t in texts), texts
        assert any(t.startswith("Homestead") for t in texts), texts
        assert all("no-fly zone" in t and "5 m" in t for t in texts), texts
        assert d.execute_script("return document.querySelectorAll('img').length") == 0
        # the summary counts them; the legend's entry toggles the layer
        summary = d.find_element("css selector", ".dm-summary").text
        assert "no-fly zones" in summary and "buffer 5 m" in summary
        row = next(r for r in d.find_elements("css selector", ".dm-legend-row")
                   if "no-fly zones, fence" in r.text)
        row.find_element("css selector", "input").click()
        wait_for(lambda: not overlay_paths(d, "dm-nofly") and not overlay_paths(d, "dm-fence"),
                 10, "the airspace layer hidden")
        assert overlay_paths(d, "dm-track")
        row.find_element("css selector", "input").click()
        wait_for(lambda: len(overlay_paths(d, "dm-nofly")) == 2, 10, "the layer shown again")
        # offline, only the map tiles fail to load; nothing else is logged as an error
        errors = [e for e in console_errors(d) if "tile.openstreetmap.org" not in
                  e.get("message", "")]
        assert errors == []


def _terrain_profile(length_m, label, phase, windows):
    s = np.linspace(0.0, length_m, 90)
    ground = 120.0 + 40.0 * np.sin(s / 700.0 + phase) + 15.0 * np.sin(s / 130.0)
    alt = np.full_like(s, 260.0)
    return {"label": label, "s_m": s.tolist(), "ground_amsl_m": ground.tolist(),
            "alt_amsl_m": alt.tolist(), "windows": windows}


def test_terrain_profile_chart_under_the_map(tmp_path, capsys):
    """plan.json's ``terrain``: a profile chart under the map (ground, flight altitude, the
    required clearance, the upload windows, the least clearance), strings as text, toggled by
    the legend; the map ends where the chart begins; no console error."""
    from selenium.webdriver.common.action_chains import ActionChains

    from dronemule.plotting.html import write_plan_html

    ids = [XSS, "plain", "s3"]
    f = tmp_path / "x.csv"
    f.write_text("id,x,y\n" + "".join(f"{i},{x},{y}\n" for i, (x, y) in
                                      zip(ids, [(2000, 3000), (6000, 500), (9000, 2500)])))
    out = tmp_path / "o"
    _run(["plan", f, "--range", 800, "--start", "0,0", "--end", "10000,0", "--method", "exact",
          "--output", out], capsys)
    doc = json.loads((out / "plan.json").read_text())
    profiles = [_terrain_profile(6000.0, "UAV 1, sortie 1 " + XSS, 0.0,
                                 [[1200.0, 1300.0, XSS], [3000.0, 3080.0, "plain"]]),
                _terrain_profile(5000.0, "UAV 1, sortie 2", 1.0, [[2500.0, 2600.0, "s3"]])]
    doc["terrain"] = {"dem": "dem " + BREAKOUT, "home_amsl_m": 120.0, "min_clearance_m": 60.0,
                      "least_clearance_m": 85.2, "profiles": profiles}
    page = tmp_path / "plan.html"
    write_plan_html(doc, page)
    with chromium() as d:
        _open(d, page, "dm-track")
        wait_for(lambda: d.find_elements("css selector", "#profile svg.dm-profile-svg"), 10,
                 "the profile chart")

        def count(cls):
            return d.execute_script(f"return document.querySelectorAll('#profile .{cls}')"
                                    ".length")

        assert count("dm-prof-ground") == count("dm-prof-alt") == count("dm-prof-clear") == 2
        assert count("dm-prof-window") == 3 and count("dm-prof-least") == 1
        labels = d.execute_script("return Array.from(document.querySelectorAll("
                                  "'#profile .dm-prof-label')).map(e => e.textContent)")
        assert labels == [p["label"] for p in profiles]
        tips = d.execute_script("return Array.from(document.querySelectorAll("
                                "'#profile .dm-prof-window title')).map(e => e.textContent)")
        assert tips[0].startswith(f"sensor {XSS}: upload from 1.2 km")
        head = d.find_element("css selector", "#profile .dm-profile-head").text
        assert "least clearance 85.2 m (at least 60 m)" in head and BREAKOUT in head
        assert d.execute_script("return window.__pwned === undefined")
        assert d.execute_script("return document.querySelectorAll('img').length") == 0
        # the drawing: the flight line flat and above the ground, the ground follows the DEM
        alt = d.execute_script("return document.querySelector('#profile .dm-prof-alt')"
                               ".getAttribute('points')")
        ay = np.array([[float(v) for v in p.split(",")] for p in alt.split()])[:, 1]
        assert len(ay) == 90 and np.ptp(ay) < 0.2
        ground = d.execute_script("return document.querySelector('#profile .dm-prof-ground')"
                                  ".getAttribute('d')")
        gy = np.array([float(p.split(",")[1]) for p in ground.replace("M", "").replace(
            "Z", "").split(" L")])[1:-1]
        assert len(gy) == 90 and np.all(gy > ay.max())
        gz = np.array(profiles[0]["ground_amsl_m"])
        k = np.polyfit(gz, gy, 1)   # screen y is a linear, decreasing function of height
        assert k[0] < 0 and np.allclose(np.polyval(k, gz), gy, atol=0.2)
        # the least clearance is marked where the cruise comes nearest the ground
        line = d.execute_script("var l = document.querySelector('#profile .dm-prof-least "
                                "line'); return [l.getAttribute('y1'), l.getAttribute('y2')]")
        gmax = max(max(p["ground_amsl_m"]) for p in profiles)
        assert float(line[1]) - float(line[0]) == pytest.approx(-k[0] * (260.0 - gmax),
                                                                abs=0.5)
        # the map ends where the panel begins
        rects = d.execute_script(
            "return ['map', 'profile'].map(i => document.getElementById(i)"
            ".getBoundingClientRect().toJSON())")
        assert rects[0]["bottom"] == pytest.approx(rects[1]["top"], abs=1)
        assert rects[1]["height"] > 150
        # a cursor reads ground, flight and clearance under the pointer
        svg = d.find_element("css selector", "#profile svg.dm-profile-svg")
        ActionChains(d).move_to_element(svg).perform()
        text = wait_for(lambda: d.execute_script(
            "var t = document.querySelector('#profile .dm-prof-cursor');"
            "return t.getAttribute('visibility') === 'visible' ? t.textContent : null"), 10,
            "the cursor")
        assert "ground" in text and "clearance" in text
        # the legend hides and shows the panel; the map takes the room
        row = next(r for r in d.find_elements("css selector", ".dm-legend-row")
                   if "terrain profile" in r.text)
        row.find_element("css selector", "input").click()
        wait_for(lambda: not d.find_element("id", "profile").is_displayed(), 10,
                 "the profile hidden")
        h = d.execute_script("return [document.getElementById('map').getBoundingClientRect()"
                             ".height, window.innerHeight]")
        assert h[0] == pytest.approx(h[1], abs=1)
        row.find_element("css selector", "input").click()
        wait_for(lambda: d.find_element("id", "profile").is_displayed() and count(
            "dm-prof-ground") == 2, 10, "the profile shown again")
        # without a panel of its own (dronemule serve), the chart is a box on the map
        n = d.execute_script(
            "var c = document.createElement('div'); c.style.cssText = 'width:900px;"
            "height:600px'; document.body.appendChild(c);"
            "var v = DronemuleMap.draw(c, DronemuleMap.readData('plan-data'));"
            "var k = c.querySelectorAll('.dm-profile-box .dm-prof-ground').length;"
            "v.destroy(); c.remove(); return k;")
        assert n == 2
        assert console_errors(d) == []
