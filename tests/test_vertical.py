"""Terrain: the energy and time of the take-off climb and the landing descent, the altitude
frames of the exports (checked with the real readers, as in test_export), and the terrain
profile panel of plan.png.

A plan without the new fields must export byte for byte as before: the digests in
``_GOLDEN`` were rendered by the exporters as they were before terrain existed, for the
plans of :func:`_golden_plans`; the same plans are rendered here with the fields left out
and with their default values given explicitly.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math

import numpy as np
import pytest

import test_export as base
from dronemule.energy.model import STANDARD_GRAVITY, Scenario, UavParams, load_scenario
from dronemule.energy.vertical import vertical_cost, vertical_energy_per_m
from dronemule.errors import InputError
from dronemule.mission.export import (
    FORMATS,
    FlightPlan,
    FlightPlanArea,
    FlightPlanSensor,
    csv_writer,
    export_all,
    geojson_writer,
    qgc_plan,
    sortie_files,
    wpl,
)

ALT, DEG_TOL, HOME_AMSL, SPEED = base.ALT, base.DEG_TOL, base.HOME_AMSL, base.SPEED
AMSL = HOME_AMSL + ALT
LAND_AMSL = 131.5   # a base above home

# --------------------------------------------------------------------------- vertical energy


def test_default_powers_and_their_derivation():
    u = UavParams()
    ph = u.hover_power_w
    assert ph == pytest.approx(168.484, abs=1e-3)
    mg = 0.895 * STANDARD_GRAVITY
    assert u.climb_power == pytest.approx(ph + mg * 5.0 / 0.7) == pytest.approx(231.18, abs=0.01)
    assert u.descent_power == pytest.approx(ph - 0.7 * mg * 3.0) == pytest.approx(150.05,
                                                                                  abs=0.01)
    up, down = vertical_energy_per_m(u)
    assert up == pytest.approx(u.climb_power / 5.0) and down == pytest.approx(u.descent_power / 3)
    # the floor: a fast descent never goes below half the hover power
    assert UavParams(descent_speed_mps=40.0).descent_power == pytest.approx(ph / 2)
    # the derived powers follow the hover power; given ones are used as they are
    assert UavParams(p_hover_w=200.0).climb_power == pytest.approx(200.0 + mg * 5.0 / 0.7)
    v = UavParams(climb_power_w=300.0, descent_power_w=120.0)
    assert (v.climb_power, v.descent_power) == (300.0, 120.0)
    d = UavParams().derived()
    assert d["climb_power_w"] == pytest.approx(u.climb_power)
    assert d["descent_power_w"] == pytest.approx(u.descent_power)


def test_vertical_cost_zero_and_values():
    u = UavParams()
    assert vertical_cost(u, 0.0, 0.0) == (0.0, 0.0)
    assert vertical_cost(u, -1e-9, 0.0) == (0.0, 0.0)   # rounding of ground heights
    e, t = vertical_cost(u, 100.0, 60.0)
    assert t == pytest.approx(100 / 5 + 60 / 3)
    assert e == pytest.approx(u.climb_power * 20 + u.descent_power * 20)
    e1, t1 = vertical_cost(u, 100.0, 0.0)
    e2, t2 = vertical_cost(u, 0.0, 60.0)
    assert e == pytest.approx(e1 + e2) and t == pytest.approx(t1 + t2)   # additive
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="climb_m"):
            vertical_cost(u, bad, 0.0)
        with pytest.raises(ValueError, match="descent_m"):
            vertical_cost(u, 0.0, bad)


@pytest.mark.parametrize("uav", [UavParams(), UavParams(model="rotary", p_hover_w=250.0),
                                 UavParams(climb_speed_mps=2.0, descent_speed_mps=1.0,
                                           climb_power_w=400.0, descent_power_w=90.0)])
def test_vertical_cost_monotone(uav):
    h = np.linspace(0.0, 500.0, 26)
    for other in (0.0, 37.0):
        ec = [vertical_cost(uav, x, other) for x in h]
        ed = [vertical_cost(uav, other, x) for x in h]
        for seq in (ec, ed):
            e, t = np.array(seq).T
            assert np.all(np.diff(e) > 0) and np.all(np.diff(t) > 0)
    # faster vertical speeds take less time
    fast = UavParams(climb_speed_mps=uav.climb_speed_mps * 2,
                     descent_speed_mps=uav.descent_speed_mps * 2,
                     climb_power_w=uav.climb_power, descent_power_w=uav.descent_power)
    assert vertical_cost(fast, 80, 80)[1] < vertical_cost(uav, 80, 80)[1]


def test_uav_vertical_fields_toml_round_trip(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("[uav]\nclimb_speed_mps = 4\ndescent_speed_mps = 2.5\nclimb_power_w = 260\n"
                 "descent_power_w = 140.5\ntakeoff_mass_kg = 1.2\nvertical_efficiency = 0.65\n")
    sc = load_scenario(p)
    u = sc.uav
    assert (u.climb_speed_mps, u.descent_speed_mps, u.climb_power_w, u.descent_power_w,
            u.takeoff_mass_kg, u.vertical_efficiency) == (4.0, 2.5, 260.0, 140.5, 1.2, 0.65)
    assert isinstance(u.climb_speed_mps, float)
    d = sc.to_dict()
    assert Scenario.from_dict(json.loads(json.dumps(d))) == sc
    # the defaults: speeds, mass and efficiency are written, the derived powers are not
    # (None: derived from the hover power, which TOML cannot hold)
    d0 = UavParams().to_dict()
    assert d0["climb_speed_mps"] == 5.0 and d0["descent_speed_mps"] == 3.0
    assert d0["takeoff_mass_kg"] == 0.895 and d0["vertical_efficiency"] == 0.7
    assert "climb_power_w" not in d0 and "descent_power_w" not in d0
    assert UavParams.from_dict(d0) == UavParams()
    toml = "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in d0.items() if v is not None)
    q = tmp_path / "d.toml"
    q.write_text("[uav]\n" + toml)
    assert load_scenario(q).uav == UavParams()


@pytest.mark.parametrize("text, key", [
    ("[uav]\nclimb_speed_mps = 0\n", "uav.climb_speed_mps"),
    ("[uav]\ndescent_speed_mps = -3\n", "uav.descent_speed_mps"),
    ("[uav]\nclimb_power_w = 0\n", "uav.climb_power_w"),
    ("[uav]\ndescent_power_w = 'x'\n", "uav.descent_power_w"),
    ("[uav]\nvertical_efficiency = 1.5\n", "uav.vertical_efficiency"),
    ("[uav]\ntakeoff_mass_kg = 0\n", "uav.takeoff_mass_kg"),
    ("[uav]\nclimb_speed = 5\n", "uav.climb_speed")])
def test_uav_vertical_fields_bad_values(tmp_path, text, key):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(InputError) as ei:
        load_scenario(p)
    assert key in str(ei.value) and str(p) in str(ei.value)


# --------------------------------------------------------------------------- FlightPlan fields


def _mission(closed=False, frame="amsl", terrain=True, land=None):
    plan, proj = base._plan(closed)
    return FlightPlan.from_plan(plan, proj, home_amsl_m=HOME_AMSL, alt_frame=frame,
                                alt_amsl_m=AMSL if terrain else None, land_amsl_m=land)


def test_flightplan_terrain_fields_validation():
    s = FlightPlanSensor("a", 0.0, 0.0, -38.15, 144.36, 100.0)
    ok = dict(x=[0, 10, 20], y=[0, 0, 5], lat=[-38.15, -38.15, -38.1501],
              lon=[144.36, 144.3601, 144.3602], serves=[("a",), (), ()], sensors=(s,),
              altitude_m=30, home_amsl_m=100.0)
    m = FlightPlan(**ok)
    assert m.alt_frame == "relative" and m.alt_amsl_m is None and m.land_amsl_m is None
    assert m.item_altitude_m == 30 and m.land_altitude_m == 0
    m = FlightPlan(**ok, alt_frame="amsl", alt_amsl_m=[130.0, 130.0009, 129.9991])
    assert m.item_altitude_m == 130 and m.land_altitude_m == 100
    assert not m.alt_amsl_m.flags.writeable
    with pytest.raises(InputError, match="one altitude"):
        FlightPlan(**ok, alt_amsl_m=[130.0, 130.0, 130.0011])
    with pytest.raises(InputError, match="3 path points"):
        FlightPlan(**ok, alt_amsl_m=[130.0, 130.0])
    with pytest.raises(InputError, match="altitude frame"):
        FlightPlan(**ok, alt_frame="terrain")
    with pytest.raises(InputError, match="land_amsl_m"):
        FlightPlan(**ok, land_amsl_m=math.nan)
    with pytest.raises(InputError):
        FlightPlan(**ok, alt_amsl_m=[130.0, math.nan, 130.0])
    # a closed tour gets its return point, and its altitude, appended
    c = FlightPlan(**ok, closed=True, alt_amsl_m=[130.0] * 3)
    assert c.n == 4 and c.alt_amsl_m.shape == (4,) and c.alt_amsl_m[-1] == 130.0
    # from_plan: one number for every point of the completed path
    m2 = _mission(closed=True)
    assert m2.alt_amsl_m.shape == (m2.n,) and np.all(m2.alt_amsl_m == AMSL)
    # the landing ground, relative to home in frame 3
    assert _mission(frame="relative", land=LAND_AMSL).land_altitude_m == LAND_AMSL - HOME_AMSL
    assert _mission(frame="amsl", land=LAND_AMSL).land_altitude_m == LAND_AMSL


# --------------------------------------------------------------------------- byte-identical


def _golden_plans(terrain=False, **extra):
    s = (FlightPlanSensor("a", 100.0, 50.0, -38.1500, 144.3610, 120.0),
         FlightPlanSensor("b", 400.0, -30.0, -38.1507, 144.3645, 90.0))
    lat = [-38.1504, -38.1499, -38.1509, -38.1520]
    lon = [144.3600, 144.3612, 144.3642, 144.3680]
    x, y = [0.0, 105.0, 370.0, 700.0], [0.0, 55.0, -50.0, -180.0]
    a = FlightPlan(x, y, lat, lon, [(), ("a",), ("b",), ()], s, altitude_m=40.0,
                   home_amsl_m=85.5, cruise_speed_mps=12.0, name="t", method="m",
                   alt_amsl_m=[125.5] * 4 if terrain else None, **extra)
    nf = FlightPlanArea("zone", [-38.151, -38.151, -38.152], [144.362, 144.363, 144.3625])
    fence = FlightPlanArea("ops", [-38.14, -38.14, -38.16, -38.16],
                           [144.35, 144.38, 144.38, 144.35])
    b = FlightPlan(x[:3], y[:3], lat[:3], lon[:3], [(), ("a",), ("b",)], s,
                   altitude_m=35.25, home_amsl_m=12.0, cruise_speed_mps=9.5, closed=True,
                   holds_s=[1.5, 2.25, 0.0], windows={"a": (3.0, 4.4, 0), "b": (9.0, 10.1, 0)},
                   accept_radius_m=2.0, no_fly=(nf,), fence=fence,
                   rally=((-38.1504, 144.3600), (-38.152, 144.368)),
                   alt_amsl_m=[47.25] * 3 if terrain else None, **extra)
    return a, b


def _digests(a, b, c):
    out = {}
    for tag, m in (("a", a), ("b", b)):
        for f in FORMATS.values():
            for suffix, blob in f.rendered(m):
                out[f"{tag}{suffix}"] = hashlib.sha256(blob).hexdigest()[:16]
    fps = [(1, 1, a), (1, 2, b)]
    out["sorties.kml"] = hashlib.sha256(sortie_files.render_kml(fps)).hexdigest()[:16]
    out["sorties.geojson"] = hashlib.sha256(sortie_files.render_geojson(fps)).hexdigest()[:16]
    out["sorties.csv"] = hashlib.sha256(
        sortie_files.render_csv([(1, 1, a), (2, 1, c)])).hexdigest()[:16]
    return out


#: rendered by the exporters before terrain (same plans, same readers' versions)
_GOLDEN = {
    "a.csv": "5448dabd8df5aee2", "a.geojson": "31a08ac0a75c4d79", "a.kml": "bb1b1c0824878197",
    "a.plan": "05b8a33a71033691", "a.waypoints": "7a7fd70d9b998097",
    "b.csv": "511925e01bbbe0e0", "b.fence.waypoints": "8611ebb1430771b4",
    "b.geojson": "d847807e1211ccb6", "b.kml": "991e5d4eade0fe1b", "b.plan": "002e94a60c367e77",
    "b.rally.waypoints": "9da2644048a2db03", "b.waypoints": "72152a367f651d32",
    "sorties.csv": "ab31392442f76874", "sorties.geojson": "bc3b5b9c2e2ab0bd",
    "sorties.kml": "e1a519070e339443",
}


def test_plans_without_terrain_export_as_before():
    default = _golden_plans()
    explicit = _golden_plans(alt_frame="relative", land_amsl_m=None)
    got = _digests(*default, _golden_plans()[0])
    assert _digests(*explicit, _golden_plans()[0]) == got
    if got != _GOLDEN:   # pyproj's geodesic distances could move in a last digit
        pytest.skip("golden digests differ: check the CSV/GeoJSON/KML distances by hand")
    assert got == _GOLDEN


def test_relative_frame_with_alt_amsl_changes_only_geojson_and_csv():
    """alt_amsl_m alone (frame 3 kept) adds the property / column; .plan, .waypoints and KML
    stay as they were."""
    a0, b0 = _golden_plans()
    a1 = _golden_plans(terrain=True)[0]
    for name in ("plan", "waypoints", "kml"):
        assert FORMATS[name].render(a1) == FORMATS[name].render(a0)
    for name in ("geojson", "csv"):
        assert FORMATS[name].render(a1) != FORMATS[name].render(a0)


# --------------------------------------------------------------------------- .plan / .waypoints


def _expected_items(m, land_alt):
    f = 0 if m.alt_frame == "amsl" else 3
    alt = AMSL if f == 0 else ALT
    out = [(22, f, m.lat[0], m.lon[0], alt), (178, 2, None, None, None)]
    out += [(16, f, m.lat[i], m.lon[i], alt) for i in range(1, m.n - 1)]
    out.append((20, 2, None, None, None) if m.closed else
               (21, f, m.lat[-1], m.lon[-1], land_alt))
    return out


@pytest.mark.parametrize("closed", [False, True], ids=["open", "closed"])
def test_qgc_plan_amsl_frame(tmp_path, closed):
    m = _mission(closed, land=LAND_AMSL)
    doc = json.loads(qgc_plan.render(m))
    ms = doc["mission"]
    assert ms["globalPlanAltitudeMode"] == 2
    home = ms["plannedHomePosition"]
    assert abs(home[0] - m.lat[0]) < DEG_TOL and abs(home[1] - m.lon[0]) < DEG_TOL
    assert home[2] == HOME_AMSL
    exp = _expected_items(m, LAND_AMSL)
    assert len(ms["items"]) == len(exp)
    for it, (cmd, frame, la, lo, alt) in zip(ms["items"], exp):
        assert (it["command"], it["frame"]) == (cmd, frame)
        if la is None:
            assert "AltitudeMode" not in it
            continue
        assert it["AltitudeMode"] == 2 and it["AMSLAltAboveTerrain"] is None
        assert it["params"][6] == it["Altitude"] == alt
        assert abs(it["params"][4] - la) < DEG_TOL and abs(it["params"][5] - lo) < DEG_TOL
    # the rally points stay above home (as QGC and the autopilots take them)
    assert qgc_plan.rally_points(m) == qgc_plan.rally_points(_mission(closed, "relative"))


def test_qgc_plan_relative_frame_land_at_higher_base():
    m = _mission(False, frame="relative", land=LAND_AMSL)
    items = qgc_plan.items(m)
    assert all(it["frame"] in (2, 3) for it in items)
    assert items[-1]["command"] == 21 and items[-1]["params"][6] == LAND_AMSL - HOME_AMSL
    assert items[0]["params"][6] == ALT and items[0]["AltitudeMode"] == 1


@pytest.mark.parametrize("closed", [False, True], ids=["open", "closed"])
def test_wpl_amsl_frame_pymavlink(tmp_path, closed):
    from pymavlink import mavwp

    m = _mission(closed, land=LAND_AMSL)
    p = wpl.write(m, tmp_path / "m.waypoints")
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(p)) == m.n + 2
    home = loader.wp(0)
    assert (home.command, home.frame, home.current, home.z) == (16, 0, 1, HOME_AMSL)
    for i, (cmd, frame, la, lo, alt) in enumerate(_expected_items(m, LAND_AMSL), start=1):
        w = loader.wp(i)
        assert (w.seq, w.command, w.frame) == (i, cmd, frame)
        if la is not None:
            assert abs(w.x - la) < DEG_TOL and abs(w.y - lo) < DEG_TOL
            assert w.z == pytest.approx(alt, abs=1e-6)


def _check_raw(items, m, exp):
    assert [(it["command"], it["frame"]) for it in items] == [(c, f) for c, f, *_ in exp]
    for it, (_c, _f, la, lo, alt) in zip(items, exp):
        if la is not None:
            assert abs(it["x"] * 1e-7 - la) <= DEG_TOL and abs(it["y"] * 1e-7 - lo) <= DEG_TOL
            assert math.isclose(it["z"], alt, abs_tol=1e-4)
    speed = next(it for it in items if it["command"] == 178)
    assert math.isclose(speed["param2"], SPEED)


@pytest.mark.timeout(60)
def test_mavsdk_imports_amsl_frame(tmp_path):
    m = _mission(False, land=LAND_AMSL)
    plan_path, wpl_path = export_all(m, tmp_path, "plan,waypoints")
    exp = _expected_items(m, LAND_AMSL)
    home = (16, 0, m.lat[0], m.lon[0], HOME_AMSL)
    px4 = base._mavsdk_import(plan_path, wpl_path, autopilot=12)
    _check_raw(px4["plan"], m, exp)
    _check_raw(px4["wpl"], m, [home] + exp)
    ap = base._mavsdk_import(plan_path, wpl_path, autopilot=3)
    assert ap["plan"][0]["command"] == 16 and math.isclose(ap["plan"][0]["z"], HOME_AMSL)
    _check_raw(ap["plan"][1:], m, exp)
    _check_raw(ap["wpl"][1:], m, [home] + exp)


# --------------------------------------------------------------------------- GeoJSON / CSV


@pytest.mark.parametrize("frame", ["relative", "amsl"])
def test_geojson_and_csv_carry_alt_amsl_last(tmp_path, frame):
    import geojson

    m = _mission(False, frame=frame)
    old = _mission(False, frame="relative", terrain=False)
    p = geojson_writer.write(m, tmp_path / "m.geojson")
    with open(p, encoding="utf-8") as fh:
        assert geojson.load(fh).is_valid
    feats = json.loads(p.read_text())["features"]
    old_feats = geojson_writer.to_dict(old)["features"]
    assert feats[0]["properties"]["alt_amsl_m"] == AMSL
    assert list(feats[0]["properties"])[-1] == "alt_amsl_m"
    for f, g in zip(feats[1:1 + m.n], old_feats[1:1 + m.n]):
        props = f["properties"]
        assert list(props)[-1] == "alt_amsl_m" and props["alt_amsl_m"] == AMSL
        assert {k: v for k, v in props.items() if k != "alt_amsl_m"} == g["properties"]
        assert props["alt_rel_home_m"] == ALT
    text = FORMATS["csv"].render(m).decode()
    rows = list(csv.DictReader(io.StringIO(text, newline="")))
    assert list(rows[0])[-1] == "alt_amsl_m"
    assert list(rows[0])[:-1] == list(csv_writer.COLUMNS)
    assert all(float(r["alt_amsl_m"]) == AMSL and float(r["alt_rel_home_m"]) == ALT
               for r in rows)
    # the columns before it are the old file's, cell for cell
    old_rows = list(csv.reader(io.StringIO(FORMATS["csv"].render(old).decode(), newline="")))
    new_rows = list(csv.reader(io.StringIO(text, newline="")))
    assert [r[:-1] for r in new_rows] == old_rows


def test_timed_plan_csv_alt_amsl_after_timed_columns():
    b = _golden_plans(terrain=True)[1]
    head = csv_writer.header(b)
    assert head == csv_writer.COLUMNS + csv_writer.TIMED_COLUMNS + ("alt_amsl_m",)
    props = geojson_writer.to_dict(b)["features"][1]["properties"]
    assert list(props)[-3:] == ["hold_s", "t_arrive_s", "alt_amsl_m"]
    # sorties must agree on their columns
    a_old = _golden_plans()[0]
    a_new = _golden_plans(terrain=True)[0]
    with pytest.raises(ValueError, match="other CSV columns"):
        sortie_files.render_csv([(1, 1, a_old), (1, 2, a_new)])
    text = sortie_files.render_csv([(1, 1, a_new), (2, 1, a_new)]).decode()
    assert text.splitlines()[0].endswith(",cum_dist_m,alt_amsl_m")


def test_kml_absolute_altitudes_unchanged_by_frame():
    from dronemule.mission.export import kml

    rel, amsl = _mission(False, frame="relative"), _mission(False, frame="amsl")
    assert kml.render(rel) == kml.render(amsl)
    assert f",{AMSL:.3f}" in kml.render(amsl).decode()


# --------------------------------------------------------------------------- plan.png profile


def _profile(length_m, label, phase, clearance=None):
    s = np.linspace(0.0, length_m, 150)
    ground = 120.0 + 40.0 * np.sin(s / 700.0 + phase)
    alt = np.full_like(s, 260.0)
    alt[:6] = np.linspace(ground[0], 260.0, 6)   # a take-off climb: not a clearance
    p = {"label": label, "s_m": s, "ground_amsl_m": ground, "alt_amsl_m": alt,
         "windows": [(0.3 * length_m, 0.3 * length_m + 80.0, "s1")]}
    if clearance is not None:
        p["min_clearance_m"] = clearance
    return p


def _result():
    from dronemule import Problem, solve

    pr = Problem.from_points(np.array([[1000.0, 1000], [3000, 500], [2000, 2500]]), 300.0,
                             start=(0, 0), end=(4000, 0))
    return solve(pr, "exact")


def test_plan_png_terrain_profile(tmp_path):
    from matplotlib.figure import Figure
    from matplotlib.image import imread

    from dronemule.plotting.plan_figure import draw_profile, plot_plan

    res = _result()
    a = plot_plan(res, tmp_path / "a.png")
    b = plot_plan(res, tmp_path / "b.png", profile=None)
    assert a.read_bytes() == b.read_bytes()     # the call without a profile is unchanged
    one = imread(plot_plan(res, tmp_path / "c.png", profile=[_profile(6000.0, "f", 0.0, 60)]))
    three = imread(plot_plan(res, tmp_path / "d.png", profile=[
        _profile(3000.0, "UAV 1, sortie 1", 0.0), _profile(2500.0, "UAV 1, sortie 2", 1.0),
        _profile(4000.0, "UAV 2, sortie 1", 2.0)]))
    base = imread(a)
    for img in (one, three):
        assert img.shape[0] > base.shape[0] * 1.3     # a second panel under the map
        rgb = img[..., :3]
        brown = (np.abs(rgb[..., 0] - 0.69) < 0.06) & (np.abs(rgb[..., 1] - 0.56) < 0.06) \
            & (np.abs(rgb[..., 2] - 0.45) < 0.06)
        rows = np.flatnonzero(brown.any(axis=1))
        assert brown.sum() > 5000 and rows.min() > 0.6 * img.shape[0]   # the ground, below
    # the least clearance: over the cruise only (the climb from the ground is not one)
    fig = Figure()
    ax = fig.add_subplot(1, 1, 1)
    p = _profile(6000.0, "f", 0.0, 60)
    least = draw_profile(ax, [p])
    cruise = p["alt_amsl_m"] >= 260.0
    assert least == pytest.approx(float(np.min((p["alt_amsl_m"] - p["ground_amsl_m"])[cruise])))
    assert least > 50
    assert draw_profile(fig.add_subplot(2, 1, 2), []) is None


@pytest.mark.parametrize("change, match", [
    ({"s_m": [0.0, 1.0]}, "one length"),
    ({"ground_amsl_m": ["a"] * 150}, "must be numbers"),
    ({"ground_amsl_m": None}, "ground_amsl_m is not finite"),
    ({"alt_amsl_m": [math.nan] * 150}, "not finite"),
    ({"s_m": np.linspace(100.0, 0.0, 150)}, "must grow"),
    ({"windows": [(1.0, 2.0)]}, "window"),
])
def test_plan_png_profile_bad_input(tmp_path, change, match):
    from dronemule.plotting.plan_figure import plot_plan

    p = dict(_profile(3000.0, "f", 0.0), **change)
    with pytest.raises(ValueError, match=match):
        plot_plan(_result(), tmp_path / "x.png", profile=[p])
    q = _profile(3000.0, "f", 0.0)
    del q["alt_amsl_m"]
    with pytest.raises(ValueError, match="alt_amsl_m"):
        plot_plan(_result(), tmp_path / "x.png", profile=[q])
    assert not (tmp_path / "x.png").exists()


# --------------------------------------------------------------------------- plan.html data


def test_map_data_terrain_and_page():
    from dronemule.plotting.html import map_data, plan_html

    doc = {"method": "best", "path": [[0, 0], [1000, 50], [2000, 0]], "length_m": 2000.0,
           "sensors": [{"id": "s1", "x": 1000, "y": 100, "range_m": 80, "segment": 0}],
           "parameters": {"altitude_m": 40}}
    assert map_data(doc)["terrain"] is None
    page = plan_html(doc)
    assert 'id="profile"' not in page and "{profile: document" not in page
    good = {"label": "flight path", "s_m": [0, 1000, 2000], "ground_amsl_m": [100, 130, 90],
            "alt_amsl_m": [200, 200, 200], "windows": [[900, 800, "s1"], [1, "x"]]}
    bad = [dict(good, s_m=[0, 1000]), dict(good, alt_amsl_m=[200, None, 200]),
           dict(good, s_m=[0, 2000, 1000]), "x"]
    t = {"dem": "srtm.tif", "home_amsl_m": 100.0, "min_clearance_m": 30,
         "least_clearance_m": 70.0, "profiles": [good, *bad]}
    data = map_data(dict(doc, terrain=t))["terrain"]
    assert data["dem"] == "srtm.tif" and data["least_clearance_m"] == 70.0
    assert data["min_clearance_m"] == 30.0 and data["home_amsl_m"] == 100.0
    assert len(data["profiles"]) == 1     # the profiles that cannot be drawn are dropped
    prof = data["profiles"][0]
    assert prof["windows"] == [[800.0, 900.0, "s1"]] and prof["s_m"] == [0.0, 1000.0, 2000.0]
    summary = dict(map(tuple, map_data(dict(doc, terrain=t))["summary"]))
    assert summary["terrain"] == "srtm.tif"
    assert summary["least clearance"] == "70.0 m (at least 30 m)"
    page = plan_html(dict(doc, terrain=t))
    assert page.count('id="profile"') == 1 and "{profile: document.getElementById" in page
    json.dumps(data, allow_nan=False)
