"""The DEM reader: bilinear samples against the analytic hill, rasterio and scipy; errors
naming the file and what was sampled; profiles, the highest ground, obstacle polygons."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pyproj
import pytest
import rasterio
import shapely
from rasterio.transform import from_origin
from scipy.interpolate import RegularGridInterpolator

from dem_fixture import write_hill_dem
from dronemule.errors import InputError
from dronemule.io.dem import Dem
from dronemule.mission.projection import LocalProjection

HILL = (6000.0, 4000.0, 250.0, 1200.0)
VALLEY = (9500.0, 4000.0, -150.0, 900.0)


@pytest.fixture(scope="module")
def utm(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    f = write_hill_dem(tmp_path_factory.mktemp("dem") / "hill utm.tif")
    f["dem"] = Dem(f["path"])
    return f


@pytest.fixture(scope="module")
def geo(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    f = write_hill_dem(tmp_path_factory.mktemp("dem") / "hill_4326.tif", epsg=4326)
    f["dem"] = Dem(f["path"])
    return f


@pytest.fixture(scope="module")
def holed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    f = write_hill_dem(tmp_path_factory.mktemp("dem") / "holed.tif", nodata=-32768.0,
                       nodata_block=(2000.0, 2000.0, 2600.0, 2600.0))
    f["dem"] = Dem(f["path"])
    return f


@pytest.fixture(scope="module")
def proj(utm: dict[str, Any]) -> LocalProjection:
    lat, lon = utm["to_latlon"](np.array([0.0, 12000.0]), np.array([0.0, 8000.0]))
    p = LocalProjection.for_points(lat, lon)
    assert p.crs == "EPSG:32755"
    return p


class AeqdPlane:
    """A duck-typed projection: azimuthal equidistant on the hill (WGS84 datum)."""

    def __init__(self, lat: float, lon: float, *, readable: bool = True) -> None:
        s = f"+proj=aeqd +lat_0={lat} +lon_0={lon} +datum=WGS84 +units=m +no_defs +type=crs"
        self._fwd = pyproj.Transformer.from_crs("EPSG:4326", s, always_xy=True)
        self._inv = pyproj.Transformer.from_crs(s, "EPSG:4326", always_xy=True)
        self.crs = s if readable else "my own plane"

    def to_xy(self, lat: Any, lon: Any) -> tuple[Any, Any]:
        return self._fwd.transform(lon, lat)

    def to_latlon(self, x: Any, y: Any) -> tuple[Any, Any]:
        lon, lat = self._inv.transform(x, y)
        return lat, lon


def bilinear_bound(cell_x: float, cell_y: float) -> float:
    """The bilinear interpolation error bound of the hill + valley function.

    f - I_x I_y f = (f - I_x f) + I_x (f - I_y f), and linear interpolation over a step h
    errs by at most h^2/8 max|f''|; a Gaussian's second derivative in any direction is at
    most |A| / sigma^2. The float32 storage adds ~2e-5 m.
    """
    k = sum(abs(b[2]) / b[3] ** 2 for b in (HILL, VALLEY))
    return (cell_x ** 2 + cell_y ** 2) / 8.0 * k + 1e-4


def interior_points(f: dict[str, Any], n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random local points well inside the DEM (between the outermost cell centres)."""
    rng = np.random.default_rng(seed)
    return rng.uniform(100.0, 11900.0, n), rng.uniform(100.0, 7900.0, n)


def centres_in_crs(f: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    h, w = f["shape"]
    t = f["transform"]
    cols, rows = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    return t.c + cols * t.a, t.f + rows * t.e


# -- reading -------------------------------------------------------------------------------

def test_reads_crs_resolution_and_extent(utm: dict[str, Any], geo: dict[str, Any]) -> None:
    d = utm["dem"]
    assert d.crs == "EPSG:32755" and d.resolution_m == 30.0 and d.shape == utm["shape"]
    assert d.path == utm["path"]
    s, w, n, e = d.bounds_latlon
    lat, lon = utm["summit_latlon"]
    assert s < lat < n and w < lon < e
    g = geo["dem"]
    assert g.crs == "EPSG:4326"
    assert g.resolution_m == pytest.approx(30.0, rel=2e-3)  # the cell is 30 m at the corner


# -- samples -------------------------------------------------------------------------------

def test_cell_centres_are_the_cell_values(utm: dict[str, Any], proj: LocalProjection) -> None:
    d = utm["dem"]
    X, Y = centres_in_crs(utm)
    data = utm["data"].astype(np.float64)
    # the same CRS: no transformation, bit for bit
    assert np.array_equal(d.sample_xy(X, Y, proj), data)
    # rasterio's own sample at the centres is the oracle for which cell is which
    pts = list(zip(X[::37, ::23].ravel(), Y[::37, ::23].ravel()))
    with rasterio.open(utm["path"]) as ds:
        ref = np.array([v[0] for v in ds.sample(pts)], dtype=np.float64)
    assert np.array_equal(d.sample_xy(*np.array(pts).T, proj), ref)
    # through WGS84 the centres come back to within micrometres
    lon, lat = pyproj.Transformer.from_crs("EPSG:32755", "EPSG:4326",
                                           always_xy=True).transform(X, Y)
    assert np.max(np.abs(d.sample_latlon(lat, lon) - data)) < 1e-5


def test_between_centres_within_the_bilinear_bound(utm: dict[str, Any]) -> None:
    x, y = interior_points(utm, 20000, 1)
    err = utm["dem"].sample_latlon(*utm["to_latlon"](x, y)) - utm["ground"](x, y)
    bound = bilinear_bound(30.0, 30.0)
    assert np.max(np.abs(err)) <= bound
    assert np.max(np.abs(err)) > bound / 20  # the check is not vacuous


def test_bilinear_matches_scipy(utm: dict[str, Any], geo: dict[str, Any],
                                proj: LocalProjection) -> None:
    for f in (utm, geo):
        t, (h, w) = f["transform"], f["shape"]
        xs = t.c + (np.arange(w) + 0.5) * t.a
        ys = t.f + (np.arange(h) + 0.5) * t.e
        ref = RegularGridInterpolator((ys[::-1], xs), f["data"][::-1].astype(np.float64))
        rng = np.random.default_rng(2)
        X = rng.uniform(xs[0], xs[-1], 5000)
        Y = rng.uniform(ys[-1], ys[0], 5000)
        plane = proj if f is utm else AeqdPlane(-38.0, 144.1)
        if f is utm:
            got = f["dem"].sample_xy(X, Y, plane)
        else:
            got = f["dem"].sample_latlon(Y, X)
        assert np.max(np.abs(got - ref(np.column_stack([Y, X])))) < 1e-6


def test_geographic_dem_agrees_with_utm(utm: dict[str, Any], geo: dict[str, Any]) -> None:
    x, y = interior_points(utm, 20000, 3)
    lat, lon = utm["to_latlon"](x, y)
    a, b = utm["dem"].sample_latlon(lat, lon), geo["dem"].sample_latlon(lat, lon)
    dx, dy = geo["cell"]
    gx = dx * 111320.0 * math.cos(math.radians(38.07))
    gy = dy * 111000.0
    geo_bound = bilinear_bound(gx, gy) * 1.02
    assert np.max(np.abs(b - utm["ground"](x, y))) <= geo_bound
    assert np.max(np.abs(a - b)) <= bilinear_bound(30.0, 30.0) + geo_bound


def test_other_planes(utm: dict[str, Any], proj: LocalProjection) -> None:
    d = utm["dem"]
    x, y = interior_points(utm, 2000, 4)
    lat, lon = utm["to_latlon"](x, y)
    ref = d.sample_latlon(lat, lon)
    for plane in (AeqdPlane(-38.06, 144.12), AeqdPlane(-38.06, 144.12, readable=False)):
        px, py = plane.to_xy(lat, lon)
        assert np.max(np.abs(d.sample_xy(px, py, plane) - ref)) < 1e-6
    px, py = proj.to_xy(lat, lon)
    assert np.max(np.abs(d.sample_xy(px, py, proj) - ref)) < 1e-6
    assert d.sample_xy(px[0], py[0], proj).shape == ()


# -- sampling errors -----------------------------------------------------------------------

def test_outside_names_what_and_the_file(utm: dict[str, Any], proj: LocalProjection) -> None:
    d = utm["dem"]
    lat, lon = utm["to_latlon"](-500.0, 4000.0)
    with pytest.raises(InputError, match="outside the DEM") as e:
        d.sample_latlon(lat, lon, what="sensor 's12'")
    assert str(e.value).startswith(utm["path"] + ": sensor 's12' (")
    x, y = proj.to_xy(lat, lon)
    with pytest.raises(InputError, match=r"--start \(-38\.\d+, 144\.\d+\) is outside"):
        d.sample_xy(x, y, proj, what="--start")
    ok_lat, ok_lon = utm["to_latlon"](100.0, 100.0)
    with pytest.raises(InputError, match="sensor 'b' .* outside"):
        d.sample_latlon([ok_lat, lat], [ok_lon, lon], what=["sensor 'a'", "sensor 'b'"])
    with pytest.raises(InputError, match=r"sensors \(point 1\) .* outside"):
        d.sample_latlon([ok_lat, lat], [ok_lon, lon], what="sensors")
    with pytest.raises(InputError, match="finite"):
        d.sample_latlon(float("nan"), ok_lon)


def test_the_raster_extent_is_inside(utm: dict[str, Any], proj: LocalProjection) -> None:
    d, t = utm["dem"], utm["transform"]
    h, w = utm["shape"]
    corners = np.array([[t.c, t.f], [t.c + w * t.a, t.f + h * t.e]])
    got = d.sample_xy(corners[:, 0], corners[:, 1], proj)
    assert np.array_equal(got, utm["data"][[0, -1], [0, -1]].astype(np.float64))
    with pytest.raises(InputError, match="outside"):
        d.sample_xy(t.c - 0.01, t.f, proj)


def test_nodata_and_its_stencil(holed: dict[str, Any]) -> None:
    d, to_ll = holed["dem"], holed["to_latlon"]
    assert np.any(holed["data"] == -32768.0)
    with pytest.raises(InputError, match="sensor 'n1' .* nodata") as e:
        d.sample_latlon(*to_ll(2300.0, 2300.0), what="sensor 'n1'")
    assert holed["path"] in str(e.value)
    lx, ly = holed["cell_centres_local"]
    nd = holed["data"] == -32768.0
    edge_x = float(lx[nd].max())  # the centre of the easternmost nodata column
    y = float(np.median(ly[nd]))
    for off, bad in ((0.7, True), (0.99, True), (1.01, False), (1.5, False)):
        pt = to_ll(edge_x + off * 30.0, y)
        if bad:
            with pytest.raises(InputError, match="nodata"):
                d.sample_latlon(*pt)
        else:
            assert np.isfinite(d.sample_latlon(*pt))


# -- opening errors ------------------------------------------------------------------------

def _write(path: Path, data: np.ndarray, crs: str | None, **kw: Any) -> str:
    count = data.shape[0]
    with rasterio.open(path, "w", driver="GTiff", width=data.shape[2], height=data.shape[1],
                       count=count, dtype=str(data.dtype), crs=crs,
                       transform=from_origin(300000, 5800000, 30, 30), **kw) as ds:
        ds.write(data)
    return str(path)


def test_bad_files(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot read the DEM") as e:
        Dem(tmp_path / "missing.tif")
    assert str(tmp_path / "missing.tif") in str(e.value)
    text = tmp_path / "dem.tif"
    text.write_text("not a raster\n")
    with pytest.raises(InputError, match=f"{text}: cannot read the DEM"):
        Dem(text)
    z = np.ones((1, 4, 5), np.float32)
    with pytest.raises(InputError, match="no CRS"):
        Dem(_write(tmp_path / "nocrs.tif", z, None))
    with pytest.raises(InputError, match="one band .* has 2"):
        Dem(_write(tmp_path / "two.tif", np.ones((2, 4, 5), np.float32), "EPSG:32755"))
    with pytest.raises(InputError, match="US survey foot|foot"):
        Dem(_write(tmp_path / "feet.tif", z, "EPSG:2227"))
    with pytest.raises(InputError, match="all nodata"):
        Dem(_write(tmp_path / "void.tif", np.full((1, 4, 5), -9999, np.float32),
                   "EPSG:32755", nodata=-9999))
    ft = tmp_path / "ftunit.tif"
    _write(ft, z, "EPSG:32755")
    with rasterio.open(ft, "r+") as ds:
        ds.set_band_unit(1, "ft")
    with pytest.raises(InputError, match="heights are in 'ft'"):
        Dem(ft)
    metre = tmp_path / "munit.tif"
    _write(metre, z, "EPSG:32755")
    with rasterio.open(metre, "r+") as ds:
        ds.set_band_unit(1, "metre")
    assert Dem(metre).resolution_m == 30.0


def test_integer_dem_with_nodata(tmp_path: Path) -> None:
    z = np.arange(20, dtype=np.int16).reshape(1, 4, 5)
    z[0, 0, 0] = -32768
    d = Dem(_write(tmp_path / "int.tif", z, "EPSG:32755", nodata=-32768))

    class Plane:
        crs = "EPSG:32755"

        def to_latlon(self, x: Any, y: Any) -> tuple[Any, Any]:
            return 0.0, 0.0

    p = Plane()
    assert float(d.sample_xy(300000 + 75, 5800000 - 45, p)) == 7.0  # the centre of (1, 2)
    assert float(d.sample_xy(300000 + 60, 5800000 - 60, p)) == (6 + 7 + 11 + 12) / 4
    with pytest.raises(InputError, match="nodata"):
        d.sample_xy(300000 + 40, 5800000 - 40, p)


@pytest.mark.parametrize("nodata", [float("nan"), -3.4028234663852886e38, 0.1])
def test_float_nodata_values(tmp_path: Path, nodata: float) -> None:
    z = np.full((1, 4, 5), 50.0, np.float32)
    z[0, 3, 4] = nodata
    d = Dem(_write(tmp_path / "f.tif", z, "EPSG:32755", nodata=nodata))

    class Plane:
        crs = "EPSG:32755"

        def to_latlon(self, x: Any, y: Any) -> tuple[Any, Any]:
            return 0.0, 0.0

    assert float(d.sample_xy(300000 + 45, 5800000 - 45, Plane())) == 50.0
    with pytest.raises(InputError, match="nodata"):
        d.sample_xy(300000 + 140, 5800000 - 110, Plane())


# -- profiles ------------------------------------------------------------------------------

def test_profile_spacing_vertices_and_values(utm: dict[str, Any], proj: LocalProjection) -> None:
    d = utm["dem"]
    lat, lon = utm["to_latlon"](np.array([500.0, 6000.0, 6000.0, 11000.0, 11000.0]),
                                np.array([500.0, 7000.0, 7000.0, 1000.0, 7500.0]))
    path = np.column_stack(proj.to_xy(lat, lon))
    s, xy, g = d.profile(path, proj)
    assert xy.shape == (s.size, 2) and g.shape == s.shape
    assert np.all(np.diff(s) >= 0) and np.max(np.diff(s)) <= d.resolution_m / 2
    legs = np.hypot(*np.diff(path, axis=0).T)
    assert s[0] == 0.0 and s[-1] == pytest.approx(legs.sum(), abs=1e-9)
    for v in path:  # every vertex, exactly
        assert np.any(np.all(xy == v, axis=1))
    # the points are on the path at their distance, and the ground is the sampled one
    along = np.concatenate([[0.0], np.cumsum(legs)])
    for k in range(0, s.size, 97):
        i = min(int(np.searchsorted(along, s[k], side="right")) - 1, legs.size - 1)
        while legs[i] == 0.0:
            i -= 1
        u = (s[k] - along[i]) / legs[i]
        assert np.allclose(xy[k], path[i] + u * (path[i + 1] - path[i]), atol=1e-6)
    assert np.array_equal(g, d.sample_xy(xy[:, 0], xy[:, 1], proj))
    s1, xy1, g1 = d.profile(path[:1], proj)
    assert s1.tolist() == [0.0] and np.array_equal(xy1, path[:1])


def test_profile_errors_name_the_distance(utm: dict[str, Any], holed: dict[str, Any],
                                          proj: LocalProjection) -> None:
    lat, lon = utm["to_latlon"](np.array([1000.0, 13000.0]), np.array([4000.0, 4000.0]))
    path = np.column_stack(proj.to_xy(lat, lon))
    with pytest.raises(InputError, match=r"the flight path at 110\d\d m .* outside the DEM"):
        utm["dem"].profile(path, proj)
    lat, lon = holed["to_latlon"](np.array([1000.0, 4000.0]), np.array([2300.0, 2300.0]))
    path = np.column_stack(proj.to_xy(lat, lon))
    with pytest.raises(InputError, match=r"the flight path at (99\d|100\d) m .* nodata"):
        holed["dem"].profile(path, proj)
    with pytest.raises(InputError, match="shape"):
        utm["dem"].profile(np.zeros((0, 2)), proj)


def test_max_ground_finds_the_summit(utm: dict[str, Any], proj: LocalProjection) -> None:
    d = utm["dem"]
    sx, sy = utm["summit_local"]
    lat, lon = utm["to_latlon"](np.array([sx - 3000.0, sx + 2500.0]),
                                np.array([sy - 1111.0, sy + 930.0]))
    path = np.column_stack(proj.to_xy(lat, lon))
    g, s, xy = d.max_ground(path, proj)
    summit_xy = np.array(proj.to_xy(*utm["summit_latlon"]))
    # the path passes 12 m from the summit: the highest ground is there, within the bound
    assert abs(g - utm["summit_m"]) <= bilinear_bound(30.0, 30.0) + 0.01
    assert np.hypot(*(xy - summit_xy)) < 60.0
    assert s == pytest.approx(np.hypot(*(xy - path[0])), abs=1e-6)
    # exact for the bilinear ground: no denser sampling finds higher ground
    t = np.linspace(0.0, 1.0, 400001)
    dense = d.sample_xy(path[0, 0] + t * (path[1, 0] - path[0, 0]),
                        path[0, 1] + t * (path[1, 1] - path[0, 1]), proj)
    assert dense.max() <= g + 1e-9
    assert g - dense.max() < 1e-4


def test_max_ground_between_samples(tmp_path: Path) -> None:
    # a ridge of one cell: along a diagonal the bilinear ground peaks between the samples
    z = np.zeros((1, 6, 6), np.float32)
    z[0, :, 2] = 100.0
    path_file = _write(tmp_path / "ridge.tif", z, "EPSG:32755")
    d = Dem(path_file)

    class Plane:
        crs = "EPSG:32755"

        def to_latlon(self, x: Any, y: Any) -> tuple[Any, Any]:
            return 0.0, 0.0

    p = Plane()
    x0, y0 = 300000.0, 5800000.0
    path = np.array([[x0 + 45.0, y0 - 50.0], [x0 + 135.0, y0 - 130.0]])
    g, s, xy = d.max_ground(path, p)
    t = np.linspace(0, 1, 100001)
    dense = d.sample_xy(path[0, 0] + t * 90.0, path[0, 1] - t * 80.0, p)
    assert dense.max() <= g == pytest.approx(100.0) and g - dense.max() < 1e-2
    assert xy[0] == pytest.approx(x0 + 75.0)
    # a saddle: along the diagonal of a stencil the ground is 100 (2t - 2t^2), highest at
    # t = 1/2 (50 m) where no sample of a half-cell step falls
    z = np.zeros((1, 4, 4), np.float32)
    z[0, 1, 2] = z[0, 2, 1] = 100.0
    d = Dem(_write(tmp_path / "saddle.tif", z, "EPSG:32755"))
    path = np.array([[x0 + 45.0, y0 - 45.0], [x0 + 75.0, y0 - 75.0]])
    prof = d.profile(path, p)[2]
    assert prof.max() == pytest.approx(50.0, abs=1e-9)
    assert d.max_ground(path, p)[2] == pytest.approx([x0 + 60.0, y0 - 60.0])
    assert np.sort(prof)[-2] < 49.0  # the regular samples alone would miss it


# -- obstacles -----------------------------------------------------------------------------

def _check_obstacles(f: dict[str, Any], plane: Any, level: float, n: int = 10000) -> None:
    d = f["dem"]
    lat, lon = f["to_latlon"](np.array([500.0, 11500.0]), np.array([500.0, 7500.0]))
    bx, by = plane.to_xy(lat, lon)
    bounds = (float(bx[0]), float(by[0]), float(bx[1]), float(by[1]))
    rings = d.obstacles(level, plane, bounds)
    assert rings and all(r.ndim == 2 and r.shape[1] == 2 and r.shape[0] >= 3 for r in rings)
    polys = [shapely.Polygon(r) for r in rings]
    assert all(q.is_valid and q.exterior.is_ccw and not q.interiors for q in polys)
    union = shapely.union_all(polys)
    assert union.area == pytest.approx(sum(q.area for q in polys))  # disjoint
    box = shapely.box(*bounds)
    assert box.buffer(1e-6).covers(union)
    # random points over the bounds and in a band around the contour of the hill
    rng = np.random.default_rng(5)
    px = rng.uniform(bounds[0], bounds[2], n)
    py = rng.uniform(bounds[1], bounds[3], n)
    boundary = union.boundary
    near = shapely.line_interpolate_point(boundary, rng.uniform(0, boundary.length, n))
    jitter = rng.normal(0.0, 40.0, (n, 2))
    qx = shapely.get_x(near) + jitter[:, 0]
    qy = shapely.get_y(near) + jitter[:, 1]
    inb = (qx > bounds[0]) & (qx < bounds[2]) & (qy > bounds[1]) & (qy < bounds[3])
    px, py = np.concatenate([px, qx[inb]]), np.concatenate([py, qy[inb]])
    g = d.sample_xy(px, py, plane)
    above = g > level
    assert above.sum() > 500 and (~above).sum() > 500
    assert np.all(shapely.intersects_xy(union, px[above], py[above]))
    # not absurdly large: within 2x of the analytic area above the level in the bounds
    gx, gy = np.meshgrid(np.arange(500.0, 11500.0, 5.0) + 2.5, np.arange(500.0, 7500.0, 5.0) + 2.5)
    analytic = np.count_nonzero(f["ground"](gx, gy) > level) * 25.0
    assert analytic < union.area < 2.0 * analytic


def test_obstacles_are_conservative_utm(utm: dict[str, Any], proj: LocalProjection) -> None:
    _check_obstacles(utm, proj, 250.0)
    _check_obstacles(utm, proj, 330.0)


def test_obstacles_are_conservative_geographic(geo: dict[str, Any],
                                               proj: LocalProjection) -> None:
    _check_obstacles(geo, proj, 250.0)
    _check_obstacles(geo, AeqdPlane(-38.06, 144.12), 150.0)


@pytest.mark.parametrize("epsg", [32755, 4326])
def test_obstacles_on_rough_ground(tmp_path: Path, epsg: int) -> None:
    # white noise: many small areas with ragged edges, the hardest case for the growth
    rng = np.random.default_rng(epsg)
    z = rng.uniform(0.0, 100.0, (1, 50, 60)).astype(np.float32)
    if epsg == 4326:
        t = from_origin(144.05, -38.05, 0.0004, 0.0003)
    else:
        t = from_origin(300000, 5800000, 30, 30)
    path = tmp_path / "rough.tif"
    with rasterio.open(path, "w", driver="GTiff", width=60, height=50, count=1,
                       dtype="float32", crs=f"EPSG:{epsg}", transform=t) as ds:
        ds.write(z)
    d = Dem(path)
    plane = AeqdPlane(-38.06, 144.06) if epsg == 4326 else LocalProjection.for_points(
        [-38.05, -38.07], [144.6, 144.63])
    corners = np.array([[t.c + 2 * t.a, t.f + 2 * t.e], [t.c + 58 * t.a, t.f + 48 * t.e]])
    if epsg == 4326:
        cx, cy = plane.to_xy(corners[:, 1], corners[:, 0])
    else:
        cx, cy = corners[:, 0], corners[:, 1]
    bounds = (float(min(cx)), float(min(cy)), float(max(cx)), float(max(cy)))
    for level in (60.0, 90.0, 98.0):
        union = shapely.union_all([shapely.Polygon(r) for r in d.obstacles(level, plane,
                                                                            bounds)])
        px = rng.uniform(bounds[0], bounds[2], 20000)
        py = rng.uniform(bounds[1], bounds[3], 20000)
        g = d.sample_xy(px, py, plane)
        assert np.all(shapely.intersects_xy(union, px[g > level], py[g > level]))
        assert union.area <= shapely.box(*bounds).area * (1 + 1e-9)


@pytest.mark.parametrize("epsg", [32755, 4326])
def test_obstacles_reach_the_stencil_corners(tmp_path: Path, epsg: int) -> None:
    # scattered cells above a plain, the level just above it: the ground is above the level
    # up to (almost) a whole cell from each such cell's centre, in x and y at once
    rng = np.random.default_rng(7 + epsg)
    z = np.where(rng.random((1, 60, 70)) < 0.06, 100.0, 0.0).astype(np.float32)
    if epsg == 4326:
        t = from_origin(144.05, -38.05, 0.0004, 0.0003)
        plane: Any = AeqdPlane(-38.06, 144.06)
    else:
        t = from_origin(300000, 5800000, 30, 30)
        plane = LocalProjection.for_points([-38.05, -38.07], [144.6, 144.63])
        assert plane.crs == "EPSG:32755"
    path = tmp_path / "scatter.tif"
    with rasterio.open(path, "w", driver="GTiff", width=70, height=60, count=1,
                       dtype="float32", crs=f"EPSG:{epsg}", transform=t) as ds:
        ds.write(z)
    d = Dem(path)
    rows, cols = np.nonzero(z[0])
    inner = (rows > 2) & (rows < 57) & (cols > 2) & (cols < 67)
    rows, cols = rows[inner], cols[inner]
    off = np.array([[-1, -1], [-1, 1], [1, -1], [1, 1], [0, 1], [1, 0], [0, -1], [-1, 0]])
    c = (cols[:, None] + 0.5 + 0.999 * off[None, :, 0]).ravel()
    r = (rows[:, None] + 0.5 + 0.999 * off[None, :, 1]).ravel()
    X, Y = t.c + c * t.a, t.f + r * t.e
    if epsg == 4326:
        px, py = plane.to_xy(Y, X)
    else:
        px, py = X, Y
    level = 1e-5
    assert np.all(d.sample_xy(px, py, plane) > level)
    corners = np.array([[t.c + 3 * t.a, t.f + 3 * t.e], [t.c + 67 * t.a, t.f + 57 * t.e]])
    if epsg == 4326:
        cx, cy = plane.to_xy(corners[:, 1], corners[:, 0])
    else:
        cx, cy = corners[:, 0], corners[:, 1]
    bounds = (float(min(cx)) - 100, float(min(cy)) - 100, float(max(cx)) + 100,
              float(max(cy)) + 100)
    union = shapely.union_all([shapely.Polygon(q) for q in d.obstacles(level, plane, bounds)])
    assert np.all(shapely.intersects_xy(union, px, py))
    assert union.area < 0.95 * shapely.box(*bounds).area


def test_obstacles_edge_cases(utm: dict[str, Any], holed: dict[str, Any],
                              proj: LocalProjection) -> None:
    d = utm["dem"]
    lat, lon = utm["to_latlon"](np.array([1000.0, 3000.0]), np.array([1000.0, 3000.0]))
    bx, by = proj.to_xy(lat, lon)
    bounds = (float(bx[0]), float(by[0]), float(bx[1]), float(by[1]))
    assert d.obstacles(400.0, proj, bounds) == []
    everything = d.obstacles(0.0, proj, bounds)
    assert len(everything) == 1
    assert shapely.Polygon(everything[0]).area == pytest.approx(shapely.box(*bounds).area)
    far = (bounds[0] + 1e6, bounds[1], bounds[2] + 1e6, bounds[3])
    assert d.obstacles(0.0, proj, far) == []
    with pytest.raises(InputError, match="bounds"):
        d.obstacles(0.0, proj, (bounds[2], bounds[1], bounds[0], bounds[3]))
    # a nodata block in the bounds is an obstacle (sampling there fails), unless told not
    lat, lon = holed["to_latlon"](np.array([1500.0, 3000.0]), np.array([1500.0, 3000.0]))
    bx, by = proj.to_xy(lat, lon)
    bounds = (float(bx[0]), float(by[0]), float(bx[1]), float(by[1]))
    rings = holed["dem"].obstacles(400.0, proj, bounds)
    assert len(rings) == 1
    block = shapely.Polygon(rings[0])
    c = proj.to_xy(*holed["to_latlon"](2300.0, 2300.0))
    assert block.contains(shapely.Point(c)) and block.area < 1000.0 ** 2
    assert holed["dem"].obstacles(400.0, proj, bounds, nodata_is_obstacle=False) == []
