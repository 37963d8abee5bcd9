"""LocalProjection and geodesic checks against pyproj.Geod (WGS84)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dronemule.errors import InputError
from dronemule.mission.projection import GEOD, SCALE_ERROR_BUDGET, LocalProjection, geodesic_distance_to_path

# Farmland north-west of Geelong, Victoria (UTM zone 55 south).
GEELONG = (-38.15, 144.36)


def _box(rng, lat0, lon0, size_km, n):
    """n random points in a size_km x size_km box centred at (lat0, lon0)."""
    half_lat = size_km / 2 / 111.0
    half_lon = size_km / 2 / (111.32 * np.cos(np.radians(lat0)))
    lat = lat0 + rng.uniform(-half_lat, half_lat, n)
    lon = (lon0 + rng.uniform(-half_lon, half_lon, n) + 180.0) % 360.0 - 180.0
    return lat, lon


def _ratio_error(p, lat, lon, rng, pairs=2000):
    """Worst |planar / geodesic - 1| over random pairs of the points."""
    x, y = p.to_xy(lat, lon)
    i, j = rng.integers(0, lat.size, pairs), rng.integers(0, lat.size, pairs)
    keep = i != j
    i, j = i[keep], j[keep]
    planar = np.hypot(x[i] - x[j], y[i] - y[j])
    _, _, geod = GEOD.inv(lon[i], lat[i], lon[j], lat[j])
    return float(np.max(np.abs(planar / geod - 1.0)))


def test_default_is_utm_zone_of_centre():
    p = LocalProjection.for_points([GEELONG[0]], [GEELONG[1]])
    assert p.crs == "EPSG:32755" and p.kind == "utm"
    x, y = p.to_xy(*GEELONG)
    assert isinstance(x, float) and 160e3 < x < 840e3 and 5.7e6 < y < 5.8e6
    north = LocalProjection.for_points([48.85], [2.35])  # Paris, zone 31 north
    assert north.crs == "EPSG:32631"


def test_50km_deployment_distances_match_geodesic():
    rng = np.random.default_rng(7)
    lat, lon = _box(rng, *GEELONG, 50.0, 300)
    p = LocalProjection.for_points(lat, lon)
    assert p.kind == "utm"
    assert p.scale_error <= SCALE_ERROR_BUDGET
    assert _ratio_error(p, lat, lon, rng) <= 1e-3


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lat0=st.floats(-83.5, 83.5), lon0=st.floats(-180, 180), seed=st.integers(0, 2**16))
def test_50km_anywhere_within_budget(lat0, lon0, seed):
    rng = np.random.default_rng(seed)
    lat, lon = _box(rng, lat0, lon0, 50.0, 60)
    p = LocalProjection.for_points(lat, lon)
    assert p.scale_error <= SCALE_ERROR_BUDGET
    assert _ratio_error(p, lat, lon, rng, 500) <= 1e-3
    la, lo = p.to_latlon(*p.to_xy(lat, lon))
    assert np.max(np.abs(la - lat)) < 1e-9
    assert np.max(np.abs((lo - lon + 180) % 360 - 180)) < 1e-9


def test_round_trip_and_vectorised_shapes():
    rng = np.random.default_rng(1)
    lat, lon = _box(rng, *GEELONG, 50.0, 24)
    p = LocalProjection.for_points(lat, lon)
    x, y = p.to_xy(lat.reshape(4, 6), lon.reshape(4, 6))
    assert x.shape == (4, 6) and y.shape == (4, 6)
    la, lo = p.to_latlon(x, y)
    assert la.shape == (4, 6)
    np.testing.assert_allclose(la.ravel(), lat, atol=1e-10, rtol=0)
    np.testing.assert_allclose(lo.ravel(), lon, atol=1e-10, rtol=0)
    # the crs string reads back to the same projection
    q = LocalProjection.for_points(lat, lon, crs=p.crs)
    np.testing.assert_allclose(q.to_xy(lat, lon), p.to_xy(lat, lon), atol=1e-6)


def test_ranges_respected_geodesically():
    """A path that touches each sensor's planar disk stays within its geodesic range."""
    rng = np.random.default_rng(3)
    # Near UTM zone 55's central meridian (147 E) the scale is 0.9996 < 1: the planar disk
    # of the ground radius is too big there, planar_radius() must shrink it.
    for lat0, lon0 in (GEELONG, (-37.8, 147.0)):
        lat, lon = _box(rng, lat0, lon0, 50.0, 40)
        ground_r = rng.uniform(60.0, 250.0, lat.size)
        p = LocalProjection.for_points(lat, lon)
        x, y = p.to_xy(lat, lon)
        r = p.planar_radius(ground_r)
        assert np.all(r <= ground_r)
        slant = p.planar_slant_range(np.sqrt(ground_r**2 + 30.0**2), 30.0)  # at 30 m altitude
        np.testing.assert_allclose(np.sqrt(slant**2 - 30.0**2), r, rtol=1e-12)
        order = np.argsort(x)  # a simple sweep; each vertex on its sensor's planar circle
        ang = rng.uniform(0, 2 * np.pi, lat.size)
        px, py = x[order] + r[order] * np.cos(ang), y[order] + r[order] * np.sin(ang)
        plat, plon = p.to_latlon(px, py)
        d = geodesic_distance_to_path(lat[order], lon[order], plat, plon)
        assert np.all(d <= ground_r[order] + 1e-3), np.max(d - ground_r[order])
        if lon0 == 147.0:
            # without shrinking, the ranges are missed by up to 0.04 %: the check is sharp
            qx, qy = x[order] + ground_r[order] * np.cos(ang), y[order] + ground_r[order] * np.sin(ang)
            qlat, qlon = p.to_latlon(qx, qy)
            d2 = geodesic_distance_to_path(lat[order], lon[order], qlat, qlon)
            assert np.any(d2 > ground_r[order] + 1e-3)


def test_geodesic_distance_to_path_known_values():
    # a 3-vertex path heading north then east
    plat = np.array([-38.20, -38.10, -38.10])
    plon = np.array([144.36, 144.36, 144.46])
    # 750 m due east of the middle of the first (meridian) leg: perpendicular foot
    lo, la, _ = GEOD.fwd(144.36, -38.15, 90.0, 750.0)
    d = geodesic_distance_to_path([la], [lo], plat, plon)
    assert d.shape == (1,) and abs(d[0] - 750.0) < 5e-3
    # beyond the start: distance to the first vertex
    lo2, la2, _ = GEOD.fwd(144.36, -38.20, 200.0, 420.0)
    assert abs(geodesic_distance_to_path(la2, lo2, plat, plon) - 420.0) < 5e-3
    # on the path, and on a vertex
    az, _, _ = GEOD.inv(144.36, -38.10, 144.46, -38.10)
    lo3, la3, _ = GEOD.fwd(144.36, -38.10, az, 1234.5)
    assert geodesic_distance_to_path(la3, lo3, plat, plon) < 5e-3
    assert geodesic_distance_to_path(-38.10, 144.36, plat, plon) < 1e-6
    # a one-vertex path is a point
    _, _, ref = GEOD.inv(144.36, -38.15, 144.37, -38.16)
    assert abs(geodesic_distance_to_path(-38.16, 144.37, [-38.15], [144.36]) - ref) < 1e-6
    # coarse densification gives the same answer (the refinement is exact to ~mm)
    a = geodesic_distance_to_path([la, la2], [lo, lo2], plat, plon, step_m=5.0)
    b = geodesic_distance_to_path([la, la2], [lo, lo2], plat, plon, step_m=500.0)
    np.testing.assert_allclose(a, b, atol=2e-3)


def test_wide_deployment_falls_back_to_centred_projection():
    """Three UTM zones wide (140-150 E): UTM would be off by more than 0.1 %."""
    rng = np.random.default_rng(5)
    lat = -38.0 + rng.uniform(-0.5, 0.5, 300)
    lon = rng.uniform(140.0, 150.0, 300)
    p = LocalProjection.for_points(lat, lon)
    assert p.kind in ("aeqd", "tmerc")
    assert p.scale_error <= SCALE_ERROR_BUDGET
    assert _ratio_error(p, lat, lon, rng) <= 1e-3


def test_near_pole_uses_azimuthal_projection():
    rng = np.random.default_rng(6)
    lat = rng.uniform(89.6, 89.99, 200)
    lon = rng.uniform(-180, 180, 200)
    p = LocalProjection.for_points(lat, lon)
    assert p.kind == "aeqd" and p.centre_lat > 89.5
    assert _ratio_error(p, lat, lon, rng) <= 1e-3
    la, lo = p.to_latlon(*p.to_xy(lat, lon))
    np.testing.assert_allclose(la, lat, atol=1e-9, rtol=0)
    # the exact pole is fine too
    LocalProjection.for_points([-90.0, -89.9], [0.0, 45.0])


def test_across_antimeridian():
    rng = np.random.default_rng(8)
    lat, lon = _box(rng, -17.0, 180.0, 50.0, 200)  # Fiji, both sides of 180
    assert lon.min() < -179 and lon.max() > 179
    p = LocalProjection.for_points(lat, lon)
    assert abs(abs(p.centre_lon) - 180.0) < 0.5
    assert _ratio_error(p, lat, lon, rng) <= 1e-3
    x, _ = p.to_xy(lat, lon)
    assert np.ptp(x) < 60e3  # one piece, not split at the antimeridian
    _, lo = p.to_latlon(*p.to_xy(lat, lon))
    assert np.all(np.abs(lo) <= 180.0)
    np.testing.assert_allclose((lo - lon + 180) % 360 - 180, 0.0, atol=1e-9)


def test_user_crs():
    rng = np.random.default_rng(9)
    lat, lon = _box(rng, *GEELONG, 50.0, 50)
    p = LocalProjection.for_points(lat, lon, crs="EPSG:28355")  # GDA94 / MGA zone 55
    assert p.crs == "EPSG:28355" and p.kind == "user"
    assert _ratio_error(p, lat, lon, rng) <= 1e-3
    for bad, words in (("EPSG:4326", "not a projected"), ("EPSG:3857", "distorts"),
                       ("EPSG:32631", "distorts"), ("not-a-crs", "unknown CRS"),
                       ("EPSG:2230", "not a projected CRS in metres")):  # US feet
        with pytest.raises(InputError, match=words):
            LocalProjection.for_points(lat, lon, crs=bad)


def test_bad_deployments_raise_input_error():
    with pytest.raises(InputError, match="1[0-9]{3} km"):
        LocalProjection.for_points([-38.0, -38.0], [130.0, 150.0])  # ~1750 km
    with pytest.raises(InputError, match="globe"):
        LocalProjection.for_points([0, 0, 0, 0], [-90, 0, 90, 180])
    with pytest.raises(InputError, match="empty"):
        LocalProjection.for_points([], [])
    with pytest.raises(InputError, match="finite"):
        LocalProjection.for_points([-38.1, float("nan")], [144.3, 144.4])
    with pytest.raises(InputError, match="latitude"):
        LocalProjection.for_points([-91.0], [144.3])
    with pytest.raises(InputError, match="longitude"):
        LocalProjection.for_points([-38.0], [181.0])
    with pytest.raises(InputError):
        geodesic_distance_to_path([-38.0], [144.0], [], [])
