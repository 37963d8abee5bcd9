"""KML/KMZ sensor reader and no-fly zone / fence reader: content, and an InputError naming file,
placemark or feature, and field for every bad input."""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest
import shapely
from fastkml import kml as fkml
from fastkml.features import Placemark

from dronemule.errors import InputError
from dronemule.io import kml_reader
from dronemule.io.geojson_reader import GeoSensors, read_geojson
from dronemule.io.kml_reader import read_kml_sensors
from dronemule.io.zones_reader import Area, read_areas, read_fence

KML_NS = 'xmlns="http://www.opengis.net/kml/2.2" xmlns:gx="http://www.google.com/kml/ext/2.2"'


def _kml(body: str, ns: str = KML_NS) -> str:
    return f'<?xml version="1.0" encoding="UTF-8"?>\n<kml {ns}><Document>{body}</Document></kml>'


def _write(tmp_path, text, name):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _kmz(tmp_path, kml_text, name="s.kmz", member="doc.kml", others=()):
    p = tmp_path / name
    with zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED) as zf:
        for n, data in others:
            zf.writestr(n, data)
        zf.writestr(member, kml_text)
    return p


def _same(a: GeoSensors, b: GeoSensors) -> None:
    assert a.ids == b.ids
    for f in ("lat", "lon", "range_m", "data_bits", "elevation_m"):
        x, y = getattr(a, f), getattr(b, f)
        assert x.dtype == y.dtype == np.float64
        np.testing.assert_array_equal(x, y, err_msg=f)  # NaN == NaN here, else bit-equal
    assert [dict(e) for e in a.extra] == [dict(e) for e in b.extra]


def _err(excinfo, file, row, field):
    e = excinfo.value
    assert e.file == str(file) and e.row == row and e.field == field, str(e)
    assert str(file) in str(e) and f"field '{field}'" in str(e)


# --- sensors: the same sensors in GeoJSON and KML give the same GeoSensors -------------------

SENSORS = [  # id, lon text, lat text, z text or None, properties
    ("gate", "144.36", "-38.15", None, {"range_m": 600, "data_bits": 8e6}),
    ("pump 2", "144.3712345678901", "-38.1600000000001", "12.5", {"range_m": 0}),
    ("42", "-0.1", "51.5", None, {"elevation_m": -3}),
    ("n", "179.99999999", "-89.9", "0", {}),
    ("bare", "1e-7", "0.30000000000000004", None, {"data_bits": 1234567}),
]


def _geojson_text():
    feats = []
    for sid, lon, lat, z, props in SENSORS:
        coords = f"[{lon}, {lat}{', ' + z if z else ''}]"
        feats.append(f'{{"type": "Feature", "geometry": {{"type": "Point", "coordinates": '
                     f'{coords}}}, "properties": {json.dumps({"id": sid, **props})}}}')
    return '{"type": "FeatureCollection", "features": [' + ",".join(feats) + "]}"


def _kml_text(style: int):
    """The SENSORS as KML; ``style`` picks how the fields are written, for each sensor in turn
    (Data, SchemaData, description lines, HTML description, HTML table)."""
    out = []
    for k, (sid, lon, lat, z, props) in enumerate(SENSORS):
        s = (style + k) % 5
        def fmt(v):
            return repr(float(v)) if isinstance(v, float) else str(v)
        if s == 0:
            fields = "".join(f'<Data name="{f}"><value>{fmt(v)}</value></Data>'
                             for f, v in props.items())
            extra = f"<ExtendedData>{fields}</ExtendedData>"
        elif s == 1:
            fields = "".join(f'<SimpleData name="{f}">{fmt(v)}</SimpleData>'
                             for f, v in props.items())
            extra = f'<ExtendedData><SchemaData schemaUrl="#s">{fields}</SchemaData>' \
                    f'</ExtendedData>'
        elif s == 2:
            lines = "\n".join(f"{f}: {fmt(v)}" if j % 2 else f"  {f} = {fmt(v)} "
                              for j, (f, v) in enumerate(props.items()))
            extra = f"<description>Sensor notes\n{lines}\nend</description>"
        elif s == 3:
            lines = "<br/>".join(f"<b>{f}</b>: {fmt(v)}" for f, v in props.items())
            extra = f"<description><![CDATA[<p>x</p>{lines}<br>]]></description>"
        else:
            rows = "".join(f"<tr><td>{f}</td><td>{fmt(v)}</td></tr>" for f, v in props.items())
            extra = f"<description>&lt;table&gt;{rows.replace('<', '&lt;').replace('>', '&gt;')}" \
                    f"&lt;/table&gt;</description>"
        coords = f"{lon},{lat}{',' + z if z else ''}"
        mode = "<altitudeMode>absolute</altitudeMode>" if z else ""
        pm = f"<Placemark><name> {sid} </name>{extra}<Point>{mode}<coordinates>{coords}" \
             f"</coordinates></Point></Placemark>"
        if k == 2:  # in a MultiGeometry, next to a polygon
            pm = pm.replace("<Point>", "<MultiGeometry><Polygon><outerBoundaryIs><LinearRing>"
                            "<coordinates>0,0 1,0 1,1 0,0</coordinates></LinearRing>"
                            "</outerBoundaryIs></Polygon><Point>").replace(
                "</Point>", "</Point></MultiGeometry>")
        out.append(pm)
    area = ("<Placemark><name>field</name><Polygon><outerBoundaryIs><LinearRing><coordinates>"
            "0,0 1,0 1,1 0,0</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>"
            "<Placemark><name>road</name><LineString><coordinates>0,0 1,1</coordinates>"
            "</LineString></Placemark>")
    return _kml(f"<Folder><name>all</name>{out[0]}{area}<Folder>{''.join(out[1:3])}</Folder>"
                f"</Folder>{''.join(out[3:])}")


@pytest.mark.parametrize("style", range(5))
def test_kml_equals_geojson(tmp_path, style):
    ref = read_geojson(_write(tmp_path, _geojson_text(), "s.geojson"))
    assert ref.ids[1] == "pump 2" and ref.elevation_m[1] == 12.5 and ref.elevation_m[3] == 0.0
    text = _kml_text(style)
    s = read_kml_sensors(_write(tmp_path, text, "s.kml"))
    assert isinstance(s, GeoSensors) and s.source == str(tmp_path / "s.kml")
    _same(s, ref)
    z = read_kml_sensors(_kmz(tmp_path, text, others=[("files/a.kml", _kml(""))]))
    _same(z, ref)
    with pytest.raises(ValueError):
        s.lat[0] = 0.0  # read-only like GeoJSON's


def test_kml_without_namespace_and_first_kml_in_kmz(tmp_path):
    body = "<Placemark><name>a</name><Point><coordinates> 2.5 , 48.8 </coordinates></Point>" \
           "</Placemark>"
    s = read_kml_sensors(_write(tmp_path, _kml(body, ns=""), "s.kml"))
    assert s.ids == ("a",) and s.lon[0] == 2.5 and s.lat[0] == 48.8
    assert np.isnan(s.range_m[0]) and np.isnan(s.elevation_m[0])
    p = _kmz(tmp_path, _kml(body), member="sub/points.KML", others=[("img/x.png", b"\x89PNG")])
    assert read_kml_sensors(p).ids == ("a",)
    # an older Google namespace, and a kml prefix
    old = '<kml xmlns="http://earth.google.com/kml/2.1"><Placemark><name>b</name><Point>' \
          '<coordinates>1,2</coordinates></Point></Placemark></kml>'
    assert read_kml_sensors(_write(tmp_path, old, "old.kml")).ids == ("b",)
    pre = '<k:kml xmlns:k="http://www.opengis.net/kml/2.2"><k:Placemark><k:name>c</k:name>' \
          '<k:Point><k:coordinates>1,2</k:coordinates></k:Point></k:Placemark></k:kml>'
    assert read_kml_sensors(_write(tmp_path, pre, "pre.kml")).ids == ("c",)


def test_kml_extras_and_google_earth_zero_altitude(tmp_path):
    body = ('<Placemark><name>a</name><ExtendedData><Data name="crop"><value>wheat</value>'
            '</Data><Data name="range_m"><value>50</value></Data></ExtendedData>'
            '<description>range_m: 99\nelevation_m: 35</description>'
            '<Point><coordinates>1,2,0</coordinates></Point></Placemark>'
            '<Placemark><name>b</name><Point><gx:altitudeMode>relativeToSeaFloor'
            '</gx:altitudeMode><coordinates>1,3,7</coordinates></Point></Placemark>'
            '<Placemark><name>c</name><gx:Track><gx:coord>1 2 3</gx:coord></gx:Track>'
            '</Placemark>')
    s = read_kml_sensors(_write(tmp_path, _kml(body), "s.kml"))
    assert s.ids == ("a", "b")
    assert s.range_m[0] == 50  # ExtendedData before the description
    assert s.elevation_m[0] == 35  # Google Earth's ",0" on a clamped Point gives way
    assert s.elevation_m[1] == 7
    assert dict(s.extra[0]) == {"crop": "wheat"} and dict(s.extra[1]) == {}


@pytest.mark.parametrize("body, row, field, match", [
    ("<Placemark><Point><coordinates>1,2</coordinates></Point></Placemark>", 0, "name",
     "needs a <name>"),
    ("<Placemark><name>x</name><LineString><coordinates>0,0 1,1</coordinates></LineString>"
     "</Placemark><Placemark><name>a</name><Point><coordinates>1,2</coordinates></Point>"
     "</Placemark><Placemark><name>a</name><Point><coordinates>1,3</coordinates></Point>"
     "</Placemark>", 2, "name", "duplicate id 'a' .also placemark 1"),
    ("<Placemark><name>a</name><Point><coordinates>1,95</coordinates></Point></Placemark>", 0,
     "lat", "latitude 95 outside"),
    ("<Placemark><name>a</name><Point><coordinates>200,5</coordinates></Point></Placemark>", 0,
     "lon", "longitude 200 outside"),
    ("<Placemark><name>a</name><Point><coordinates>1,nan</coordinates></Point></Placemark>",
     0, "coordinates", "finite number"),
    ("<Placemark><name>a</name><Point><coordinates>1,2 3,4</coordinates></Point></Placemark>",
     0, "coordinates", "one lon,lat"),
    ("<Placemark><name>a</name><Point><coordinates>1</coordinates></Point></Placemark>",
     0, "coordinates", "not lon,lat"),
    ("<Placemark><name>a</name><MultiGeometry><Point><coordinates>1,2</coordinates></Point>"
     "<Point><coordinates>1,3</coordinates></Point></MultiGeometry></Placemark>", 0,
     "geometry", "2 Points"),
    ('<Placemark><name>a</name><ExtendedData><Data name="range_m"><value>-1</value></Data>'
     '</ExtendedData><Point><coordinates>1,2</coordinates></Point></Placemark>', 0, "range_m",
     ">= 0"),
    ('<Placemark><name>a</name><description>data_bits = lots</description>'
     '<Point><coordinates>1,2</coordinates></Point></Placemark>', 0, "data_bits",
     "must be a number"),
    ('<Placemark><name>a</name><ExtendedData><Data name="elevation_m"><value>inf</value>'
     '</Data></ExtendedData><Point><coordinates>1,2</coordinates></Point></Placemark>', 0,
     "elevation_m", "finite"),
    ('<Placemark><name>a</name><ExtendedData><Data name="elevation_m"><value>5</value>'
     '</Data></ExtendedData><Point><coordinates>1,2,6</coordinates></Point></Placemark>', 0,
     "elevation_m", "two different elevations"),
])
def test_kml_sensor_errors(tmp_path, body, row, field, match):
    p = _write(tmp_path, _kml(body), "bad.kml")
    with pytest.raises(InputError, match=match) as ei:
        read_kml_sensors(p)
    _err(ei, p, row, field)
    assert f"placemark {row}" in str(ei.value)


def test_kml_file_errors(tmp_path):
    poly_only = _kml("<Placemark><name>x</name><Polygon><outerBoundaryIs><LinearRing>"
                     "<coordinates>0,0 1,0 1,1 0,0</coordinates></LinearRing></outerBoundaryIs>"
                     "</Polygon></Placemark>")
    cases = [
        (_write(tmp_path, poly_only, "a.kml"), "no sensor Points"),
        (_write(tmp_path, "<kml><Placemark>", "b.kml"), "invalid XML at line 1"),
        (_write(tmp_path, "", "c.kml"), "invalid XML"),
        (_write(tmp_path, '<?xml version="1.0" encoding="UTF-6"?><kml/>', "u.kml"),
         "cannot decode"),
        (_kmz(tmp_path, "x", member="readme.txt"), "no .kml file"),
        (tmp_path / "missing.kml", "no such file"),
    ]
    (tmp_path / "d.kmz").write_bytes(b"PK\x03\x04 broken")
    cases.append((tmp_path / "d.kmz", "not a valid KMZ"))
    for p, match in cases:
        with pytest.raises(InputError, match=match) as ei:
            read_kml_sensors(p)
        assert ei.value.file == str(p)


def test_kml_refuses_entities_and_zip_bombs(tmp_path, monkeypatch):
    laughs = ('<?xml version="1.0"?>\n<!DOCTYPE kml [<!ENTITY a "aaaaaaaaaa">'
              '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>\n<kml><Placemark><name>&b;</name>'
              '<Point><coordinates>1,2</coordinates></Point></Placemark></kml>')
    p = _write(tmp_path, laughs, "laughs.kml")
    with pytest.raises(InputError, match="DOCTYPE") as ei:
        read_kml_sensors(p)
    assert ei.value.file == str(p)
    ext = '<!DOCTYPE kml SYSTEM "http://example.invalid/x.dtd"><kml/>'
    with pytest.raises(InputError, match="DOCTYPE"):
        read_kml_sensors(_write(tmp_path, ext, "ext.kml"))
    # a member bigger than the cap once inflated (the cap lowered to keep the test small)
    monkeypatch.setattr(kml_reader, "MAX_KML_BYTES", 10_000)
    body = "<Placemark><name>a</name><Point><coordinates>1,2</coordinates></Point></Placemark>"
    big = _kml(body + " " * 20_000)
    z = _kmz(tmp_path, big, "big.kmz")
    assert z.stat().st_size < 2_000  # compresses well, as a bomb does
    with pytest.raises(InputError, match="bytes uncompressed") as ei:
        read_kml_sensors(z)
    assert ei.value.file == str(z)
    # a member whose header lies about its size is still cut at the cap
    lied = io.BytesIO()
    with zipfile.ZipFile(lied, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("doc.kml", big)
    data = lied.getvalue()
    n = len(big.encode())
    data = data.replace(n.to_bytes(4, "little"), (100).to_bytes(4, "little"))
    (tmp_path / "lie.kmz").write_bytes(data)
    with pytest.raises(InputError, match="not a valid KMZ") as ei:  # read up to its size only
        read_kml_sensors(tmp_path / "lie.kmz")
    assert ei.value.file == str(tmp_path / "lie.kmz")


# --- areas -----------------------------------------------------------------------------------

SQUARE = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]]
HOLE = [[0.25, 0.25], [0.75, 0.25], [0.75, 0.75], [0.25, 0.25]]
TRI = [[10.0, 10.0, 5.0], [10.5, 10.0, 5.0], [10.0, 10.5, 5.0], [10.0, 10.0, 5.0]]


def _poly_feature(rings, props=None, kind="Polygon"):
    return {"type": "Feature", "properties": props,
            "geometry": {"type": kind, "coordinates": rings}}


def _json(tmp_path, doc, name="zones.geojson"):
    return _write(tmp_path, json.dumps(doc), name)


def test_geojson_polygon_multipolygon_feature_collection(tmp_path):
    fc = {"type": "FeatureCollection", "features": [
        _poly_feature([SQUARE], {"name": "airport"}),
        {"type": "Feature", "properties": {"id": 3},
         "geometry": {"type": "Point", "coordinates": [0, 0]}},        # skipped
        _poly_feature([[SQUARE, HOLE], [TRI]], {"Name": "twin"}, "MultiPolygon"),
        _poly_feature([TRI], None),                                     # default name
        _poly_feature([SQUARE[::-1]], {"name": "airport"}),             # duplicate name
        {"type": "Feature", "properties": {}, "geometry": None},        # skipped
    ]}
    areas = read_areas(_json(tmp_path, fc))
    assert [a.name for a in areas] == ["airport", "twin #1", "twin #2", "no-fly zone 3",
                                       "airport (2)"]
    a = areas[0]
    assert a.ring.dtype == np.float64 and a.ring.shape == (4, 2) and not a.filled_holes
    np.testing.assert_array_equal(a.ring, np.array(SQUARE[:-1]))
    with pytest.raises(ValueError):
        a.ring[0, 0] = 5.0
    assert areas[1].filled_holes and not areas[2].filled_holes
    np.testing.assert_array_equal(areas[2].ring, np.array(TRI)[:-1, :2])  # z dropped
    np.testing.assert_array_equal(areas[4].ring, np.array(SQUARE[::-1][:-1]))  # not reoriented
    assert read_areas(_json(tmp_path, fc), what="zone")[3].name == "zone 3"
    # a bare geometry and a single Feature; an unclosed ring is taken as closed
    bare = read_areas(_json(tmp_path, {"type": "Polygon", "coordinates": [SQUARE[:-1]]}))
    assert bare == (Area("no-fly zone 0", np.array(SQUARE[:-1])),)
    one = read_fence(_json(tmp_path, _poly_feature([SQUARE], {"name": "farm"})))
    assert one.name == "farm" and one == Area("farm", SQUARE[:-1]) and hash(one) == hash(
        Area("farm", SQUARE[:-1]))
    assert one != Area("farm", SQUARE[1:])


def test_geographic_false_takes_metres(tmp_path):
    ring = [[0, 0], [5000, 0], [5000, 300], [0, 300], [0, 0]]
    p = _json(tmp_path, {"type": "Polygon", "coordinates": [ring]})
    with pytest.raises(InputError, match="longitude 5000"):
        read_areas(p)
    assert read_areas(p, geographic=False)[0].ring.shape == (4, 2)
    assert read_fence(p, geographic=False).ring[1, 0] == 5000


def _kml_poly(name, coords, holes=(), mode=""):
    inner = "".join(f"<innerBoundaryIs><LinearRing><coordinates>{h}</coordinates></LinearRing>"
                    f"</innerBoundaryIs>" for h in holes)
    nm = f"<name>{name}</name>" if name is not None else ""
    return f"<Placemark>{nm}<Polygon>{mode}<outerBoundaryIs><LinearRing><coordinates>{coords}" \
           f"</coordinates></LinearRing></outerBoundaryIs>{inner}</Polygon></Placemark>"


def _txt(ring):
    return " ".join(",".join(repr(c) for c in v) for v in ring)


def _kml_zones_text():
    a = _kml_poly("tower", _txt(TRI), mode="<altitudeMode>clampToGround</altitudeMode>")
    b = _kml_poly("lake", _txt(SQUARE), holes=[_txt(HOLE)])
    sensor = "<Placemark><name>s1</name><Point><coordinates>5,5</coordinates></Point></Placemark>"
    c = _kml_poly(None, "\n 2.0,2.0  3.5,2.0\t3.5,2.25 2.0,2.0 \n")
    multi = ("<Placemark><name>pair</name><MultiGeometry>"
             + _kml_poly("", _txt(SQUARE))[len("<Placemark><name></name>"):-len("</Placemark>")]
             + _kml_poly("", _txt(TRI))[len("<Placemark><name></name>"):-len("</Placemark>")]
             + "</MultiGeometry></Placemark>")
    return _kml(f"<Folder><name>zones</name>{a}<Folder>{sensor}{b}</Folder></Folder>{c}{multi}")


def _fastkml_rings(text):
    """The outer rings as fastkml (an independent parser) reads them, by placemark name and
    polygon number (fastkml lists a Folder's sub-folders first, so not in document order)."""
    doc = fkml.KML.parse(io.BytesIO(text.encode()), validate=False)

    def walk(f):
        for x in getattr(f, "features", None) or []:
            if isinstance(x, Placemark):
                yield x
            else:
                yield from walk(x)

    out = {}
    for pm in walk(doc):
        g = pm.geometry
        polys = [gg for gg in getattr(g, "geoms", None) or [g] if hasattr(gg, "exterior")]
        for k, gg in enumerate(polys, start=1):
            out[(pm.name or "", k)] = [c[:2] for c in gg.exterior.coords]
    return out


def test_kml_areas_match_fastkml_and_kmz(tmp_path):
    text = _kml_zones_text()
    p = _write(tmp_path, text, "zones.kml")
    areas = read_areas(p)
    assert [a.name for a in areas] == ["tower", "lake", "no-fly zone 3", "pair #1", "pair #2"]
    assert [a.filled_holes for a in areas] == [False, True, False, False, False]
    oracle = _fastkml_rings(text)
    assert len(oracle) == len(areas)
    keys = [("tower", 1), ("lake", 1), ("", 1), ("pair", 1), ("pair", 2)]
    for a, key in zip(areas, keys):
        ring = np.array(oracle[key], dtype=np.float64)
        if np.array_equal(ring[0], ring[-1]):
            ring = ring[:-1]
        np.testing.assert_array_equal(a.ring, ring)
        assert shapely.Polygon(a.ring).is_valid
    kmz = _kmz(tmp_path, text, "zones.kmz")
    assert read_areas(kmz) == areas
    # the same zones as GeoJSON: the same Areas
    fc = {"type": "FeatureCollection", "features": [
        _poly_feature([TRI], {"name": "tower"}), _poly_feature([SQUARE, HOLE], {"name": "lake"}),
        {"type": "Feature", "properties": None, "geometry": None},
        _poly_feature([[[2.0, 2.0], [3.5, 2.0], [3.5, 2.25], [2.0, 2.0]]]),
        _poly_feature([[SQUARE], [TRI]], {"name": "pair"}, "MultiPolygon")]}
    assert read_areas(_json(tmp_path, fc)) == areas


def test_fence_needs_one_polygon_without_holes(tmp_path):
    two = _json(tmp_path, _poly_feature([[SQUARE], [TRI]], {"name": "f"}, "MultiPolygon"))
    with pytest.raises(InputError, match="exactly one fence polygon, found 2") as ei:
        read_fence(two)
    assert ei.value.file == str(two)
    holed = _write(tmp_path, _kml(_kml_poly("f", _txt(SQUARE), [_txt(HOLE)])), "f.kml")
    with pytest.raises(InputError, match="holes"):
        read_fence(holed)
    assert read_areas(holed)[0].filled_holes
    kmz = _kmz(tmp_path, _kml(_kml_poly("farm", _txt(SQUARE))), "fence.kmz")
    assert read_fence(kmz) == Area("farm", SQUARE[:-1])


BOWTIE = [[0, 0], [1, 1], [1, 0], [0, 1], [0, 0]]


@pytest.mark.parametrize("ring, match", [
    ([[0, 0], [1, 1], [0, 0], [1, 1]], "at least 3 distinct vertices, got 2"),
    ([[0, 0], [1, 0]], "at least 3 distinct"),
    (BOWTIE, r"Self-intersection\[0.5 0.5\]"),
    ([[0, 0], [1, 0], [2, 0], [0, 0]], "Self-intersection"),  # no area
    ([[0, 0], [1, 95], [1, 0], [0, 0]], "latitude 95 outside"),
    ([[0, 0], [181, 1], [1, 0], [0, 0]], "longitude 181 outside"),
    ([[0, 0], [float("nan"), 1], [1, 0], [0, 0]], "finite"),
    ([[0, 0], [1e400, 1], [1, 0], [0, 0]], "finite"),
    ([[0, 0], ["1", 1], [1, 0], [0, 0]], "position must be"),
])
def test_geojson_area_errors(tmp_path, ring, match):
    fc = {"type": "FeatureCollection", "features": [
        _poly_feature([SQUARE], {"name": "ok"}), _poly_feature([ring], {"name": "bad"})]}
    text = json.dumps(fc).replace("Infinity", "1e400")
    p = _write(tmp_path, text, "z.geojson")
    with pytest.raises(InputError, match=match) as ei:
        read_areas(p)
    _err(ei, p, 1, "geometry")
    assert "feature 1" in str(ei.value)
    if "Self" in match:  # shapely, read independently, agrees
        assert not shapely.Polygon(ring).is_valid


def test_kml_area_errors_name_placemark_and_part(tmp_path):
    bad = _kml(_kml_poly("ok", _txt(SQUARE))
               + "<Placemark><name>m</name><MultiGeometry><Polygon><outerBoundaryIs><LinearRing>"
               f"<coordinates>{_txt(SQUARE)}</coordinates></LinearRing></outerBoundaryIs>"
               "</Polygon><Polygon><outerBoundaryIs><LinearRing>"
               f"<coordinates>{_txt(BOWTIE)}</coordinates></LinearRing></outerBoundaryIs>"
               "</Polygon></MultiGeometry></Placemark>")
    p = _write(tmp_path, bad, "z.kml")
    with pytest.raises(InputError, match="placemark 1: polygon #2: invalid polygon ring") as ei:
        read_areas(p)
    _err(ei, p, 1, "geometry")
    p2 = _write(tmp_path, _kml(_kml_poly("x", "0,0 1,0 1,abc 0,0")), "z2.kml")
    with pytest.raises(InputError, match="finite number") as ei:
        read_areas(p2)
    _err(ei, p2, 0, "geometry")
    p3 = _write(tmp_path, _kml("<Placemark><name>x</name><Polygon/></Placemark>"), "z3.kml")
    with pytest.raises(InputError, match="outerBoundaryIs") as ei:
        read_areas(p3)
    _err(ei, p3, 0, "geometry")


def test_area_file_errors(tmp_path):
    pts = _json(tmp_path, {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Point",
                                                          "coordinates": [0, 0]}}]})
    def js(doc):
        return _json(tmp_path, doc, f"f{len(list(tmp_path.iterdir()))}.geojson")

    cases = [
        (pts, "no polygon"),
        (_write(tmp_path, _kml(""), "e.kml"), "no polygon"),
        (_write(tmp_path, "{oops", "j.geojson"), "invalid JSON"),
        (_write(tmp_path, "[1, 2]", "l.geojson"), "expected a GeoJSON object"),
        (js({"type": "Polygonn", "coordinates": []}), "unknown geometry type"),
        (js({"type": "FeatureCollection", "features": [3]}), "not a GeoJSON"),
        (js({"type": "Polygon", "coordinates": []}), "non-empty list of rings"),
        (tmp_path / "none.geojson", "no such file"),
    ]
    for p, match in cases:
        with pytest.raises(InputError, match=match) as ei:
            read_areas(p)
        assert ei.value.file == str(p)
    with pytest.raises(InputError, match="found 0"):
        read_fence(pts)


def test_area_names_made_unique(tmp_path):
    fc = {"type": "FeatureCollection", "features": [
        _poly_feature([SQUARE], {"name": n}) for n in ("a", "a", "a (2)", "a")]}
    names = [a.name for a in read_areas(_json(tmp_path, fc))]
    assert names == ["a", "a (3)", "a (2)", "a (4)"]
