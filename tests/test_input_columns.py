"""Sensor CSV columns are read as written: the id, range, data_bits and elevation_m columns
under their accepted names, in both CSV readers and in the metric / lat-lon classification;
what cannot be told apart (two range columns, both coordinate pairs, no id column) is an error,
never a silent default."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from dronemule.cli import main
from dronemule.errors import InputError
from dronemule.io.geojson_reader import CSV_COLUMNS, ID_COLUMNS, read_latlon_csv
from dronemule.io.sensors_csv import csv_kind, read_metric_csv
from dronemule.mission import deployment
from dronemule.mission.deployment import load_deployment

_file_kind = deployment._file_kind  # where load_deployment tells the formats apart

BOTH = "has both lat,lon and x,y columns: keep one pair"


def _csv(tmp_path, text, name="s.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# ----------------------------------------------------------------- sensor_id,x,y,range


SENSOR_ID_RANGE = "sensor_id,x,y,range\nn-1,0,0,900\nn-2,3000,400,900\nn-3,6000,-200,900\n"


def test_sensor_id_and_range_columns_metric(tmp_path):
    p = _csv(tmp_path, SENSOR_ID_RANGE)
    assert csv_kind(p) == "metric" and _file_kind(p) == "metric"
    ms = read_metric_csv(p)
    assert ms.ids == ("n-1", "n-2", "n-3")
    np.testing.assert_array_equal(ms.range_m, [900, 900, 900])
    assert all(dict(e) == {} for e in ms.extra)
    dep = load_deployment(p, range_m=500.0, start=(0.0, -1000.0))
    assert dep.problem.ids == ("n-1", "n-2", "n-3")
    np.testing.assert_array_equal(dep.given_ranges, [900, 900, 900])
    np.testing.assert_array_equal(dep.problem.ranges, [900, 900, 900])
    assert np.isnan(dep.elevation_m).all() and dep.warnings == ()


def test_sensor_id_and_range_columns_through_plan(tmp_path, capsys):
    p = _csv(tmp_path, SENSOR_ID_RANGE)
    out = tmp_path / "o"
    code, _, err = _run(["plan", p, "--range", 500, "--start", "0,-1000", "--method", "exact",
                         "-q", "--output", out], capsys)
    assert code == 0, err
    assert "warning:" not in err
    doc = json.loads((out / "plan.json").read_text())
    assert [s["id"] for s in doc["sensors"]] == ["n-1", "n-2", "n-3"]
    assert [s["range_m"] for s in doc["sensors"]] == [900.0, 900.0, 900.0]


def test_sensor_id_and_range_columns_latlon(tmp_path):
    p = _csv(tmp_path, "Sensor_ID,Latitude,Longitude,Range\n"
                       "g1,-38.15,144.36,900\ng2,-38.16,144.37,\n")
    assert csv_kind(p) == "geo" and _file_kind(p) == "geo"
    gs = read_latlon_csv(p)
    assert gs.ids == ("g1", "g2")
    assert gs.range_m[0] == 900 and math.isnan(gs.range_m[1])
    dep = load_deployment(p, range_m=500.0, start=(-38.155, 144.365))
    np.testing.assert_array_equal(dep.given_ranges, [900, 500])
    assert dep.problem.ids == ("g1", "g2")


# ----------------------------------------------------------------- id precedence


@pytest.mark.parametrize("header,used,kept", [
    ("id,sensor_id,name", "id", {"sensor_id", "name"}),
    ("name,sensor_id,id", "id", {"sensor_id", "name"}),
    ("name,sensor_id", "sensor_id", {"name"}),
    ("Name", "Name", set()),
    ("SENSOR_ID", "SENSOR_ID", set()),
])
@pytest.mark.parametrize("coords", ["x,y", "lat,lon"])
def test_id_column_precedence(tmp_path, header, used, kept, coords):
    cols = header.split(",")
    values = {c: f"{c.lower()}-{k}" for k, c in enumerate(cols)}
    xy = "10,20" if coords == "x,y" else "-38.1,144.3"
    p = _csv(tmp_path, f"{header},{coords},owner\n{','.join(values[c] for c in cols)},{xy},me\n")
    reader = read_metric_csv if coords == "x,y" else read_latlon_csv
    s = reader(p)
    assert s.ids == (values[used],)
    assert set(s.extra[0]) == kept | {"owner"}
    assert all(s.extra[0][c] == values[c] for c in cols if c in kept)


def test_id_columns_documented():
    assert ID_COLUMNS == ("id", "sensor_id", "name")
    assert {k for k, v in CSV_COLUMNS.items() if v == "id"} == set(ID_COLUMNS)
    assert {k for k, v in CSV_COLUMNS.items() if v == "range_m"} == {"range_m", "range"}
    for text in (read_metric_csv.__doc__, read_latlon_csv.__doc__):
        assert text is not None
        assert "``id``, else ``sensor_id``, else ``name``" in " ".join(text.split())


def test_metric_without_id_column_names_the_expected_columns(tmp_path):
    p = _csv(tmp_path, "sensor,x,y\na,0,0\n")
    with pytest.raises(InputError, match="no id column .*expected 'id', 'sensor_id' or 'name'"
                       ) as ei:
        read_metric_csv(p)
    assert ei.value.field == "id" and ei.value.row == 0 and str(p) in str(ei.value)
    with pytest.raises(InputError, match="'id', 'sensor_id' or 'name'"):
        load_deployment(p, range_m=10, start=(0, 0))


def test_latlon_without_id_column_numbers_the_sensors(tmp_path):
    """Documented: a lat/lon CSV without an id column gets the ids 0, 1, ..."""
    p = _csv(tmp_path, "lat,lon,sensor\n-38.1,144.3,a\n-38.2,144.4,b\n")
    gs = read_latlon_csv(p)
    assert gs.ids == ("0", "1") and dict(gs.extra[0]) == {"sensor": "a"}


@pytest.mark.parametrize("coords", ["x,y", "lat,lon"])
def test_two_id_columns_of_one_name(tmp_path, coords):
    p = _csv(tmp_path, f"id,{coords},ID\na,1,2,b\n")
    reader = read_metric_csv if coords == "x,y" else read_latlon_csv
    with pytest.raises(InputError, match="two 'id' columns"):
        reader(p)


# ----------------------------------------------------------------- range, data_bits


@pytest.mark.parametrize("coords,xy", [("x,y", "0,0"), ("lat,lon", "-38.1,144.3")])
def test_range_and_range_m_both_is_an_error(tmp_path, coords, xy):
    p = _csv(tmp_path, f"id,{coords},range,range_m\na,{xy},100,200\n")
    reader = read_metric_csv if coords == "x,y" else read_latlon_csv
    with pytest.raises(InputError, match="two columns for 'range_m' \\('range' and 'range_m'\\)"
                       ) as ei:
        reader(p)
    assert ei.value.field == "range_m" and ei.value.row == 0


def test_range_column_values_checked(tmp_path):
    p = _csv(tmp_path, "id,x,y,range\na,0,0,-5\n")
    with pytest.raises(InputError, match="must be >= 0") as ei:
        read_metric_csv(p)
    assert ei.value.field == "range_m" and ei.value.row == 1


def test_data_bits_and_elevation_columns(tmp_path):
    p = _csv(tmp_path, "name,x,y,data_bits,elevation_m,note\n"
                       "a,0,0,8000,12.5,x\nb,100,0,,,y\nc,200,0,1,-30,z\n")
    ms = read_metric_csv(p)
    assert ms.ids == ("a", "b", "c")
    assert ms.data_bits[0] == 8000 and math.isnan(ms.data_bits[1])
    np.testing.assert_array_equal(ms.elevation_m[[0, 2]], [12.5, -30.0])
    assert math.isnan(ms.elevation_m[1])
    assert [dict(e) for e in ms.extra] == [{"note": "x"}, {"note": "y"}, {"note": "z"}]
    # elevations are the sensors' ground: every sensor needs one (a DEM needs lat/lon input)
    with pytest.raises(InputError, match="sensor 'b' has no elevation"):
        load_deployment(p, range_m=50, start=(0, 0), home_amsl=0.0)
    p2 = _csv(tmp_path, "name,x,y,data_bits,elevation_m\na,0,0,8000,12.5\nb,100,0,,0\n"
                        "c,200,0,1,-20\n", "m2.csv")
    dep = load_deployment(p2, range_m=50, altitude=20, start=(0, 0), home_amsl=0.0)
    np.testing.assert_array_equal(dep.bits(5.0), [8000, 5.0, 1])
    np.testing.assert_allclose(dep.problem.dz, [7.5, 20.0, 40.0])
    np.testing.assert_allclose(dep.problem.radii, np.sqrt(50.0 ** 2 - np.array([7.5, 20, 40])
                                                          ** 2))
    assert dep.warnings == ()
    q = _csv(tmp_path, "id,lat,lon,elevation_m\na,-38.1,144.3,7\nb,-38.1005,144.3,\n", "g.csv")
    gs = read_latlon_csv(q)
    assert gs.elevation_m[0] == 7 and math.isnan(gs.elevation_m[1])
    # geographic input uses its elevations (terrain): every sensor needs one (or a DEM)
    with pytest.raises(InputError, match="sensor 'b' has no elevation") as ei:
        load_deployment(q, range_m=50, start=(-38.1, 144.3), home_amsl=0.0)
    assert ei.value.field == "elevation_m" and ei.value.row == 2
    q2 = _csv(tmp_path, "id,lat,lon,elevation_m\na,-38.1,144.3,7\nb,-38.1005,144.3,9\n",
              "g2.csv")
    dep = load_deployment(q2, range_m=50, altitude=20, start=(-38.1, 144.3), home_amsl=5.0)
    assert dep.elevation_m[0] == 7 and dep.warnings == ()
    np.testing.assert_allclose(dep.problem.dz, [5 + 20 - 7, 5 + 20 - 9])


@pytest.mark.parametrize("cell,message", [("high", "not a number"), ("inf", "finite")])
def test_bad_elevation_cell(tmp_path, cell, message):
    p = _csv(tmp_path, f"id,x,y,elevation_m\na,0,0,{cell}\n")
    with pytest.raises(InputError, match=message) as ei:
        read_metric_csv(p)
    assert ei.value.field == "elevation_m" and ei.value.row == 1


def test_unknown_columns_are_kept(tmp_path):
    p = _csv(tmp_path, "id,x,y,rnage_m,Owner\na,0,0,5,farm\n")
    ms = read_metric_csv(p)
    assert dict(ms.extra[0]) == {"rnage_m": "5", "Owner": "farm"} and math.isnan(ms.range_m[0])


# ----------------------------------------------------------------- lat/lon and x/y together


@pytest.mark.parametrize("header", ["id,x,y,lat,lon", "id,latitude,longitude,X,Y",
                                    "id,lng,lat,y,x,range"])
def test_both_coordinate_pairs_is_an_error(tmp_path, header, capsys):
    n = len(header.split(","))
    p = _csv(tmp_path, header + "\n" + "a," + ",".join(["1"] * (n - 1)) + "\n")
    for fn in (csv_kind, read_metric_csv, read_latlon_csv, _file_kind):
        with pytest.raises(InputError, match=BOTH) as ei:
            fn(p)
        assert str(ei.value) == f"{p}: {BOTH}"
    with pytest.raises(InputError, match=BOTH):
        load_deployment(p, range_m=10, start=(0, 0))
    code, _, err = _run(["plan", p, "--range", 10, "--start", "0,0", "-q", "--output",
                         tmp_path / "o"], capsys)
    assert code == 2
    assert err.splitlines() == [f"error: {p}: {BOTH}"]
    assert not (tmp_path / "o").exists()


def test_one_pair_and_a_lone_column_of_the_other(tmp_path):
    """A lone ``lat`` next to x,y (or ``x`` next to lat,lon) is not a pair: kept as extra."""
    p = _csv(tmp_path, "id,x,y,lat\na,1,2,3\n")
    assert csv_kind(p) == "metric" and dict(read_metric_csv(p).extra[0]) == {"lat": "3"}
    q = _csv(tmp_path, "id,lat,lon,x\na,-38,144,3\n", "g.csv")
    assert csv_kind(q) == "geo" and dict(read_latlon_csv(q).extra[0]) == {"x": "3"}


@pytest.mark.parametrize("header,kind", [("sensor_id,X,Y", "metric"), ("name,LAT,Long", "geo"),
                                         ("id,latitude,lng", "geo"), (" x , y ,id", "metric")])
def test_classification_uses_the_reader_aliases(tmp_path, header, kind):
    p = _csv(tmp_path, header + "\n")
    assert csv_kind(p) == kind


def test_neither_pair(tmp_path):
    p = _csv(tmp_path, "id,east,north\na,1,2\n")
    with pytest.raises(InputError, match="neither 'id,x,y' nor 'id,lat,lon'"):
        csv_kind(p)


# ----------------------------------------------------------------- elevation warning (CLI)


def test_cli_uses_the_elevations_of_geographic_input(tmp_path, capsys):
    doc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [144.36, -38.15, 120.0]},
         "properties": {"id": "a"}},
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [144.37, -38.151]},
         "properties": {"id": "b", "elevation_m": 95}},
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [144.365, -38.16]},
         "properties": {"id": "c"}}]}
    f = tmp_path / "s.geojson"
    f.write_text(json.dumps(doc))
    # 'c' has no elevation and there is no DEM: refused, naming it
    code, _, err = _run(["plan", f, "--range", 300, "--start", "-38.155,144.36", "--method",
                         "exact", "-q", "--home-amsl", 100, "--output", tmp_path / "o"], capsys)
    assert code == 2 and "sensor 'c' has no elevation" in err and not (tmp_path / "o").exists()
    doc["features"][2]["properties"]["elevation_m"] = 110
    f.write_text(json.dumps(doc))
    dep = load_deployment(f, range_m=300, altitude=60, start=(-38.155, 144.36), home_amsl=100)
    np.testing.assert_array_equal(dep.elevation_m, [120.0, 95.0, 110.0])
    np.testing.assert_allclose(dep.problem.dz, [40.0, 65.0, 50.0])
    # no take-off elevation: refused
    code, _, err = _run(["plan", f, "--range", 300, "--start", "-38.155,144.36", "--method",
                         "exact", "-q", "--output", tmp_path / "o"], capsys)
    assert code == 2 and "--home-amsl" in err
    code, _, err = _run(["plan", f, "--range", 300, "--altitude", 60, "--start",
                         "-38.155,144.36", "--method", "exact", "-q", "--home-amsl", 100,
                         "--output", tmp_path / "o"], capsys)
    assert code == 0, err
    assert "elevation" not in err
    plan = json.loads((tmp_path / "o" / "plan.json").read_text())
    assert plan["home_amsl_m"] == 100 and plan["alt_amsl_m"][0] == 160
    assert [s["ground_amsl_m"] for s in plan["sensors"]] == [120.0, 95.0, 110.0]
    # no elevations: no warning
    for feat in doc["features"]:
        feat["geometry"]["coordinates"] = feat["geometry"]["coordinates"][:2]
        feat["properties"].pop("elevation_m", None)
    g = tmp_path / "flat.geojson"
    g.write_text(json.dumps(doc))
    code, _, err = _run(["plan", g, "--range", 300, "--start", "-38.155,144.36", "--method",
                         "exact", "-q", "--output", tmp_path / "o2"], capsys)
    assert code == 0 and "elevation" not in err
