"""GeoJSON / lat-lon CSV sensor readers: content, and an InputError for every bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from dronemule.errors import InputError
from dronemule.io.geojson_reader import GeoSensors, read_geojson, read_latlon_csv, read_sensors


def _fc(*features, **extra):
    return {"type": "FeatureCollection", "features": list(features), **extra}


def _pt(lon, lat, props=None, **extra):
    return {"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat]},
            "properties": props, **extra}


def _write(tmp_path, doc, name="sensors.geojson"):
    p = tmp_path / name
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc), encoding="utf-8")
    return p


def test_reads_points_ids_ranges_and_extras(tmp_path):
    doc = _fc(_pt(144.36, -38.15, {"id": "gate", "range_m": 120, "data_bits": 8e6,
                                   "crop": "wheat"}),
              _pt(144.37, -38.16, None, id=42),           # Feature-level id, null properties
              _pt(144.38, -38.17, {"range_m": None}),      # default id = index
              {"type": "Feature",
               "geometry": {"type": "Point", "coordinates": [144.39, -38.18, 12.0]},
               "properties": {"id": 7}})
    p = _write(tmp_path, doc)
    s = read_geojson(p)
    assert isinstance(s, GeoSensors) and len(s) == 4
    assert s.ids == ("gate", "42", "2", "7")
    np.testing.assert_array_equal(s.lat, [-38.15, -38.16, -38.17, -38.18])
    np.testing.assert_array_equal(s.lon, [144.36, 144.37, 144.38, 144.39])
    assert s.range_m[0] == 120 and np.isnan(s.range_m[1:]).all()
    assert s.data_bits[0] == 8e6 and np.isnan(s.data_bits[1])
    assert dict(s.extra[0]) == {"crop": "wheat"} and dict(s.extra[1]) == {}
    assert np.isnan(s.elevation_m[:3]).all() and s.elevation_m[3] == 12.0  # Point's z
    with pytest.raises(ValueError):
        s.lat[0] = 0.0  # read-only
    with pytest.raises(AttributeError):
        s.ids = ()  # frozen
    assert read_sensors(p).ids == s.ids


def test_crs84_member_accepted(tmp_path):
    doc = _fc(_pt(144.36, -38.15), crs={"type": "name", "properties": {
        "name": "urn:ogc:def:crs:OGC:1.3:CRS84"}})
    assert read_geojson(_write(tmp_path, doc)).n == 1


def test_elevation_from_z_or_property(tmp_path):
    def pt(coords, props):
        return {"type": "Feature", "geometry": {"type": "Point", "coordinates": coords},
                "properties": props}

    doc = _fc(pt([144.36, -38.15, 120.5], {"id": "z"}),
              pt([144.37, -38.16], {"id": "prop", "elevation_m": -12}),
              pt([144.38, -38.17, 40], {"id": "both", "elevation_m": 40.0}),
              pt([144.39, -38.18], {"id": "none", "elevation_m": None}),
              pt([144.40, -38.19, 0], {"id": "zero"}))
    s = read_geojson(_write(tmp_path, doc))
    np.testing.assert_array_equal(s.elevation_m[[0, 1, 2, 4]], [120.5, -12.0, 40.0, 0.0])
    assert math.isnan(s.elevation_m[3])
    assert all("elevation_m" not in e for e in s.extra)
    with pytest.raises(ValueError):
        s.elevation_m[0] = 1.0  # read-only like the other arrays
    # a GeoSensors built without elevations has NaN ones
    g = GeoSensors(("a",), [1.0], [2.0], [np.nan], [np.nan], ())
    assert g.elevation_m.shape == (1,) and np.isnan(g.elevation_m).all()


BAD_GEOJSON = [
    (_fc({"type": "Feature", "geometry": {"type": "Point", "coordinates": [144.3, -38.1, "high"]},
          "properties": {}}), "feature 0: coordinate 2 \\(elevation\\) must be a finite number",
     "coordinates"),
    ('{"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": '
     '{"type": "Point", "coordinates": [1, 2, Infinity]}, "properties": {}}]}',
     "coordinate 2 \\(elevation\\) must be a finite number, got Infinity", "coordinates"),
    (_fc(_pt(144.3, -38.1, {"elevation_m": "10 m"})), "feature 0: must be a number",
     "elevation_m"),
    (_fc({"type": "Feature", "geometry": {"type": "Point", "coordinates": [144.3, -38.1, 10]},
          "properties": {"elevation_m": 12}}),
     "feature 0: two different elevations: coordinate z 10 and property elevation_m 12",
     "elevation_m"),
    ("{not json", "invalid JSON at line 1", None),
    ('{"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": '
     '{"type": "Point", "coordinates": [NaN, 1]}, "properties": {}}]}',
     "feature 0: coordinate 0 \\(lon\\) must be a finite number, got NaN", "coordinates"),
    ('{"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": '
     '{"type": "Point", "coordinates": [1, 2]}, "properties": {"range_m": Infinity}}]}',
     "feature 0: must be finite", "range_m"),
    ([1, 2], "FeatureCollection", "type"),
    ({"type": "Feature", "geometry": None, "properties": {}}, "FeatureCollection", "type"),
    ({"type": "FeatureCollection"}, "'features' must be a list", "features"),
    (_fc(), "no features", "features"),
    (_fc(_pt(144.3, -38.1), {"type": "Feature", "properties": {}, "geometry": {
        "type": "LineString", "coordinates": [[0, 0], [1, 1]]}}),
     "feature 1: geometry type \"LineString\" is not Point", "geometry"),
    (_fc({"type": "Feature", "geometry": None, "properties": {}}),
     "feature 0: geometry is null", "geometry"),
    (_fc({"type": "Feature", "properties": {}}), "feature 0: missing 'geometry'", "geometry"),
    (_fc({"type": "Feature", "geometry": {"type": "Point"}, "properties": {}}),
     "feature 0: Point coordinates",
     "coordinates"),
    (_fc({"type": "Feature", "geometry": {"type": "Point", "coordinates": [144.3]},
          "properties": {}}),
     "Point coordinates", "coordinates"),
    (_fc(_pt(144.3, -38.1), _pt("144.3", -38.1)), "feature 1: coordinate 0 \\(lon\\)",
     "coordinates"),
    (_fc(_pt(144.3, None)), "coordinate 1 \\(lat\\)", "coordinates"),
    (_fc(_pt(144.3, True)), "coordinate 1", "coordinates"),
    ('{"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": '
     '{"type": "Point", "coordinates": [1e999, 1]}, "properties": {}}]}', "finite", "coordinates"),
    (_fc(_pt(144.3, -91.0)), "feature 0: latitude -91 outside", "lat"),
    (_fc(_pt(-38.1, 144.3)), "swapped", "lat"),
    (_fc(_pt(180.5, -38.1)), "longitude 180.5 outside", "lon"),
    (_fc(_pt(144.3, -38.1, {"range_m": -5})), "feature 0: must be >= 0", "range_m"),
    (_fc(_pt(144.3, -38.1, {"range_m": "far"})), "must be a number", "range_m"),
    (_fc(_pt(144.3, -38.1, {"data_bits": -1})), "must be >= 0", "data_bits"),
    (_fc(_pt(144.3, -38.1, {"id": "a"}), _pt(144.4, -38.1, {"id": "a"})),
     "feature 1: duplicate id 'a'", "id"),
    (_fc(_pt(144.3, -38.1, {"id": "1"}), _pt(144.4, -38.1)), "duplicate id '1'", "id"),
    (_fc(_pt(144.3, -38.1, {"id": 1.5})), "string or an integer", "id"),
    (_fc(_pt(144.3, -38.1, {"id": "  "})), "empty id", "id"),
    (_fc(_pt(144.3, -38.1, [1, 2])), "properties must be an object", "properties"),
    (_fc([1, 2]), "feature 0: not a GeoJSON Feature", "type"),
    (_fc(_pt(144.3, -38.1), crs={"type": "name", "properties": {"name": "EPSG:28355"}}),
     "unsupported 'crs'",
     "crs"),
]


@pytest.mark.parametrize("doc,message,field", BAD_GEOJSON)
def test_bad_geojson_is_input_error(tmp_path, doc, message, field):
    p = _write(tmp_path, doc)
    with pytest.raises(InputError, match=message) as ei:
        read_geojson(p)
    text = str(ei.value)
    assert str(p) in text  # names the file
    if field is not None:
        assert ei.value.field == field and f"field '{field}'" in text
    if "feature " in message:
        assert isinstance(ei.value.row, int)


def test_unreadable_files(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_geojson(tmp_path / "missing.geojson")
    with pytest.raises(InputError, match="directory"):
        read_geojson(tmp_path)
    p = tmp_path / "latin1.geojson"
    p.write_bytes(b'{"type": "FeatureCollection", "features": [], "name": "\xe9"}')
    with pytest.raises(InputError, match="UTF-8"):
        read_geojson(p)
    with pytest.raises(InputError, match="no such file"):
        read_latlon_csv(tmp_path / "missing.csv")


def test_reads_latlon_csv(tmp_path):
    p = tmp_path / "sensors.csv"
    p.write_text("\ufeffID, Latitude ,lon,range_m,owner\n"
                 "n1,-38.15,144.36,100,farm A\n"
                 "\n"
                 "n2,-38.16,144.37,,farm B\n", encoding="utf-8")
    s = read_latlon_csv(p)
    assert s.ids == ("n1", "n2")
    np.testing.assert_array_equal(s.lat, [-38.15, -38.16])
    np.testing.assert_array_equal(s.lon, [144.36, 144.37])
    assert s.range_m[0] == 100 and math.isnan(s.range_m[1]) and np.isnan(s.data_bits).all()
    assert dict(s.extra[1]) == {"owner": "farm B"}
    assert read_sensors(p).ids == s.ids
    q = tmp_path / "noid.csv"
    q.write_text("lat,lon\n-38.1,144.3\n-38.2,144.4\n", encoding="utf-8")
    assert read_latlon_csv(q).ids == ("0", "1")


BAD_CSV = [
    ("", "empty file", None, None),
    ("id,lat\n", "no 'lon' column", "lon", 0),
    ("id,lat,lon\n", "no data rows", None, None),
    ("id,lat,lon,latitude\na,1,2,3\n", "two columns for 'lat'", "lat", 0),
    ("id,lat,lon\na,-38.1,144.3\nb,-38.1\n", "row 2: has 2 fields", None, 2),
    ("id,lat,lon\na,north,144.3\n", "row 1: not a number", "lat", 1),
    ("id,lat,lon\na,,144.3\n", "missing value", "lat", 1),
    ("id,lat,lon\na,nan,144.3\n", "finite", "lat", 1),
    ("id,lat,lon\na,-38.1,inf\n", "finite", "lon", 1),
    ("id,lat,lon\na,-95,144.3\n", "latitude -95 outside", "lat", 1),
    ("id,lat,lon\na,-38.1,200\n", "longitude 200 outside", "lon", 1),
    ("id,lat,lon,range_m\na,-38.1,144.3,-1\n", "must be >= 0", "range_m", 1),
    ("id,lat,lon\na,-38.1,144.3\na,-38.2,144.3\n", "row 2: duplicate id 'a' \\(also row 1\\)",
     "id", 2),
    ("id,lat,lon\n,-38.1,144.3\n", "empty id", "id", 1),
]


@pytest.mark.parametrize("text,message,field,row", BAD_CSV)
def test_bad_csv_is_input_error(tmp_path, text, message, field, row):
    p = tmp_path / "s.csv"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(InputError, match=message) as ei:
        read_latlon_csv(p)
    assert str(p) in str(ei.value)
    assert ei.value.field == field
    if row is not None:
        assert ei.value.row == row


def test_no_traceback_on_garbage(tmp_path):
    """Random junk never escapes as anything but InputError."""
    rng = np.random.default_rng(0)
    base = json.dumps(_fc(_pt(144.36, -38.15, {"id": "a", "range_m": 50}),
                          _pt(144.37, -38.16, {"id": "b"})))
    for k in range(200):
        b = bytearray(base.encode())
        for _ in range(int(rng.integers(1, 4))):
            b[int(rng.integers(0, len(b)))] = int(rng.integers(32, 127))
        p = tmp_path / f"j{k}.geojson"
        p.write_bytes(bytes(b))
        try:
            read_geojson(p)
        except InputError:
            pass
        q = tmp_path / f"c{k}.csv"
        q.write_bytes(bytes(b))
        try:
            read_latlon_csv(q)
        except InputError:
            pass
