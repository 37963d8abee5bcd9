"""Geographic coordinates <-> local planar metres, and geodesic checks.

The planners work in a plane, in metres. :class:`LocalProjection` maps WGS84 latitude and
longitude of a deployment to such a plane and back, with a scale error below
:data:`SCALE_ERROR_BUDGET` (0.1 %) everywhere in (and a little around) the deployment, so
that lengths measured in the plane agree with geodesic (WGS84 ellipsoid) lengths to 0.1 %.

Choice of projection (:meth:`LocalProjection.for_points`):

1. a CRS given by the user (``crs="EPSG:XXXX"`` or anything pyproj reads), which must be
   projected with metre axes and must meet the scale budget over the deployment;
2. otherwise the standard 6-degree UTM zone (EPSG 326zz north / 327zz south) of the
   deployment centre, if it meets the budget (no Norway/Svalbard zone exceptions);
3. otherwise (deployments wider than a UTM zone, near the poles where UTM is undefined,
   |lat| > 84) a projection centred on the deployment: azimuthal equidistant or transverse
   Mercator with scale 1 on its central meridian, whichever has the smaller scale error;
4. if even that exceeds the budget (deployment larger than roughly 1000 km) an
   :class:`~dronemule.errors.InputError` explains why.

The deployment centre is the normalised mean of the points' unit vectors, so deployments
across the antimeridian (longitudes 179.9 and -179.9) are centred correctly.

Scale and communication ranges: a projection with scale factor ``k`` maps a ground distance
``d`` to ``k * d`` in the plane. Where ``k < 1`` (UTM near its central meridian,
``k = 0.9996``) a point at planar distance ``r`` from a sensor is up to ``r / k`` away on the
ground, i.e. outside the sensor's range by up to 0.04 %. Shrink the ranges with
:meth:`LocalProjection.planar_radius` before planning to stay on the safe side, and check the
final path geodesically with :func:`geodesic_distance_to_path`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyproj
from pyproj.exceptions import CRSError

from ..errors import InputError

__all__ = ["SCALE_ERROR_BUDGET", "LocalProjection", "geodesic_distance_to_path", "GEOD"]

#: Largest allowed relative scale error ``|k - 1|`` of a projection over the deployment.
SCALE_ERROR_BUDGET = 1e-3

#: Margin (metres) around the deployment's bounding box where the scale budget must hold too:
#: paths can leave the sensors' bounding box by up to a communication range.
DEFAULT_MARGIN_M = 2000.0

#: The WGS84 ellipsoid, for geodesic distances.
GEOD = pyproj.Geod(ellps="WGS84")

_WGS84 = "EPSG:4326"
_UTM_MAX_LAT = 84.0


def _as_float_arrays(a: Any, b: Any, names: tuple[str, str]) -> tuple[np.ndarray, np.ndarray]:
    try:
        x = np.asarray(a, dtype=np.float64)
        y = np.asarray(b, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{names[0]}/{names[1]} must be numbers: {exc}") from None
    if x.shape != y.shape:
        try:
            x, y = np.broadcast_arrays(x, y)
        except ValueError:
            raise InputError(f"{names[0]} and {names[1]} have different shapes "
                             f"{np.shape(a)} and {np.shape(b)}") from None
    return x, y


def _check_latlon(lat: np.ndarray, lon: np.ndarray) -> None:
    if lat.size == 0:
        raise InputError("no points: cannot choose a projection for an empty deployment")
    if not (np.all(np.isfinite(lat)) and np.all(np.isfinite(lon))):
        i = int(np.flatnonzero(~(np.isfinite(lat.ravel()) & np.isfinite(lon.ravel())))[0])
        raise InputError(f"point {i}: latitude/longitude must be finite numbers, got "
                         f"({lat.ravel()[i]}, {lon.ravel()[i]})")
    bad = np.flatnonzero(np.abs(lat.ravel()) > 90)
    if bad.size:
        raise InputError(f"point {int(bad[0])}: latitude {lat.ravel()[bad[0]]} outside [-90, 90]",
                         field="lat")
    bad = np.flatnonzero(np.abs(lon.ravel()) > 180)
    if bad.size:
        raise InputError(f"point {int(bad[0])}: longitude {lon.ravel()[bad[0]]} outside "
                         f"[-180, 180]", field="lon")


def _centre(lat: np.ndarray, lon: np.ndarray) -> tuple[float, float]:
    """Centre of the points on the sphere (mean of unit vectors), antimeridian-safe."""
    la, lo = np.radians(lat.ravel()), np.radians(lon.ravel())
    v = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)]).mean(axis=1)
    norm = float(np.linalg.norm(v))
    if norm < 0.5:  # the points are spread over a hemisphere or more
        raise InputError("the points are spread over a large part of the globe: no local "
                         "projection can represent them in metres")
    v /= norm
    clat = float(np.degrees(np.arcsin(np.clip(v[2], -1.0, 1.0))))
    clon = float(np.degrees(np.arctan2(v[1], v[0]))) if abs(clat) < 90.0 - 1e-9 else 0.0
    return clat, clon


def _utm_epsg(lat: float, lon: float) -> int:
    zone = int(np.floor((lon + 180.0) / 6.0)) % 60 + 1
    return (32600 if lat >= 0 else 32700) + zone


def _is_metric_projected(crs: pyproj.CRS) -> bool:
    if not crs.is_projected:
        return False
    units = {(ax.unit_name or "").lower() for ax in crs.axis_info[:2]}
    return bool(units) and units <= {"metre", "meter", "m"}


@dataclass(frozen=True, eq=False)
class _Candidate:
    crs: pyproj.CRS
    fwd: pyproj.Transformer
    inv: pyproj.Transformer
    label: str


def _candidate(crs: pyproj.CRS, label: str) -> _Candidate:
    fwd = pyproj.Transformer.from_crs(_WGS84, crs, always_xy=True)
    inv = pyproj.Transformer.from_crs(crs, _WGS84, always_xy=True)
    return _Candidate(crs, fwd, inv, label)


def _scale_range(cand: _Candidate, lat: np.ndarray, lon: np.ndarray,
                 margin_m: float) -> tuple[float, float]:
    """(min, max) point scale factor over the points and a grid on their padded bbox."""
    lat, lon = lat.ravel(), lon.ravel()
    with np.errstate(all="ignore"):
        x, y = cand.fwd.transform(lon, lat, errcheck=False)
    x, y = np.asarray(x, float), np.asarray(y, float)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        return float("nan"), float("nan")
    x0, x1, y0, y1 = x.min() - margin_m, x.max() + margin_m, y.min() - margin_m, y.max() + margin_m
    gx, gy = np.meshgrid(np.linspace(x0, x1, 9), np.linspace(y0, y1, 9))
    with np.errstate(all="ignore"):
        glon, glat = cand.inv.transform(gx.ravel(), gy.ravel(), errcheck=False)
    glon, glat = np.asarray(glon, float), np.asarray(glat, float)
    ok = np.isfinite(glon) & np.isfinite(glat) & (np.abs(glat) <= 90)
    if not np.all(ok):
        return float("nan"), float("nan")
    slon, slat = np.concatenate([lon, glon]), np.concatenate([lat, glat])
    # get_factors is singular exactly at a pole; nudge those samples off it.
    slat = np.clip(slat, -89.999999, 89.999999)
    proj = pyproj.Proj(cand.crs)
    with np.errstate(all="ignore"):
        f = proj.get_factors(slon, slat, errcheck=False)
    a = np.asarray(f.tissot_semimajor, float)
    b = np.asarray(f.tissot_semiminor, float)
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return float("nan"), float("nan")
    return float(b.min()), float(a.max())


def _error(scale: tuple[float, float]) -> float:
    lo, hi = scale
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return float("inf")
    return max(abs(lo - 1.0), abs(hi - 1.0))


@dataclass(frozen=True, eq=False)
class LocalProjection:
    """A metric plane for one deployment: WGS84 (lat, lon) <-> (x, y) metres.

    Build it with :meth:`for_points`. ``crs`` is a string pyproj reads back ("EPSG:32755",
    or a PROJ string for the centred projections); ``kind`` is ``"user"``, ``"utm"``,
    ``"aeqd"`` or ``"tmerc"``; ``min_scale``/``max_scale`` bound the point scale factor over
    the deployment plus :data:`DEFAULT_MARGIN_M` (or the margin asked for).
    """

    crs: str
    kind: str
    centre_lat: float
    centre_lon: float
    min_scale: float
    max_scale: float
    _fwd: pyproj.Transformer = field(repr=False, compare=False)
    _inv: pyproj.Transformer = field(repr=False, compare=False)

    @property
    def scale_error(self) -> float:
        """Largest relative scale error ``|k - 1|`` over the deployment."""
        return max(abs(self.min_scale - 1.0), abs(self.max_scale - 1.0))

    @classmethod
    def for_points(cls, lat: Any, lon: Any, crs: str | None = None, *,
                   margin_m: float = DEFAULT_MARGIN_M,
                   budget: float = SCALE_ERROR_BUDGET) -> LocalProjection:
        """Choose the projection for a deployment with these points (degrees, WGS84).

        ``crs`` forces a projected metric CRS (e.g. ``"EPSG:28355"``); otherwise the UTM zone
        of the centre, or a projection centred on the deployment where UTM would exceed the
        scale budget. Raises :class:`InputError` for bad points, a bad or unsuitable ``crs``,
        or a deployment too large for any local projection.
        """
        la, lo = _as_float_arrays(lat, lon, ("lat", "lon"))
        la, lo = la.ravel(), lo.ravel()
        _check_latlon(la, lo)
        clat, clon = _centre(la, lo)
        if crs is not None:
            try:
                c = pyproj.CRS.from_user_input(crs)
            except (CRSError, TypeError, ValueError) as exc:
                raise InputError(f"unknown CRS {crs!r}: {exc}", field="crs") from None
            if not _is_metric_projected(c):
                raise InputError(f"CRS {crs!r} ({c.name}) is not a projected CRS in metres",
                                 field="crs")
            cand = _candidate(c, "user")
            scale = _scale_range(cand, la, lo, margin_m)
            err = _error(scale)
            if not err <= budget:
                what = "undefined" if not np.isfinite(err) else f"{100 * err:.3g} %"
                raise InputError(f"CRS {crs!r} ({c.name}) distorts distances over this "
                                 f"deployment by {what}, more than the {100 * budget:g} % "
                                 f"allowed; omit the CRS to use a local projection", field="crs")
            name = crs if isinstance(crs, str) else c.to_string()
            return cls._make(name, cand, clat, clon, scale)

        tried: list[tuple[float, _Candidate, tuple[float, float]]] = []
        strings: dict[str, str] = {}
        if np.all(np.abs(la) <= _UTM_MAX_LAT):
            epsg = _utm_epsg(clat, clon)
            cand = _candidate(pyproj.CRS.from_epsg(epsg), "utm")
            scale = _scale_range(cand, la, lo, margin_m)
            if _error(scale) <= budget:
                return cls._make(f"EPSG:{epsg}", cand, clat, clon, scale)
            tried.append((_error(scale), cand, scale))
        for proj in ("aeqd", "tmerc"):
            extra = " +k_0=1" if proj == "tmerc" else ""
            s = (f"+proj={proj} +lat_0={clat:.9f} +lon_0={clon:.9f}{extra} +x_0=0 +y_0=0 "
                 f"+datum=WGS84 +units=m +no_defs +type=crs")
            cand = _candidate(pyproj.CRS.from_user_input(s), proj)
            scale = _scale_range(cand, la, lo, margin_m)
            tried.append((_error(scale), cand, scale))
            strings[proj] = s
        local = [t for t in tried if t[1].label != "utm"]
        err, cand, scale = min(local, key=lambda t: t[0])
        if not err <= budget:
            span = _span_km(la, lo)
            raise InputError(f"the deployment spans about {span:.0f} km: no local projection "
                             f"keeps distances within {100 * budget:g} % (best: {cand.label}, "
                             f"{100 * err:.3g} %); split it into smaller deployments")
        return cls._make(strings[cand.label], cand, clat, clon, scale)

    @classmethod
    def _make(cls, name: str, cand: _Candidate, clat: float, clon: float,
              scale: tuple[float, float]) -> LocalProjection:
        return cls(crs=name, kind=cand.label, centre_lat=clat, centre_lon=clon,
                   min_scale=scale[0], max_scale=scale[1], _fwd=cand.fwd, _inv=cand.inv)

    def to_xy(self, lat: Any, lon: Any) -> tuple[Any, Any]:
        """Project WGS84 degrees to planar metres; arrays in, arrays out (floats for scalars)."""
        la, lo = _as_float_arrays(lat, lon, ("lat", "lon"))
        x, y = self._fwd.transform(lo, la, errcheck=False)
        return _shape_like(x, la), _shape_like(y, la)

    def to_latlon(self, x: Any, y: Any) -> tuple[Any, Any]:
        """Planar metres back to WGS84 (lat, lon) degrees, longitudes in [-180, 180]."""
        xx, yy = _as_float_arrays(x, y, ("x", "y"))
        lon, lat = self._inv.transform(xx, yy, errcheck=False)
        lon = (np.asarray(lon, float) + 180.0) % 360.0 - 180.0
        return _shape_like(lat, xx), _shape_like(lon, xx)

    def planar_radius(self, ground_radius_m: Any) -> Any:
        """A planar radius whose disk lies inside the ground disk of ``ground_radius_m``.

        Multiplies by ``min(1, min_scale)``: a path inside the returned planar disks is inside
        the true (geodesic) ranges. Use it on the horizontal radii before planning.
        """
        return np.asarray(ground_radius_m, dtype=np.float64) * min(1.0, self.min_scale)

    def planar_slant_range(self, range_m: Any, altitude_m: float = 0.0) -> Any:
        """The slant range to plan with so that the planar horizontal radius is conservative.

        A sensor with slant range ``r`` heard at altitude ``h`` has the ground radius
        ``sqrt(r^2 - h^2)``; the returned ``r'`` gives the planar radius
        ``sqrt(r'^2 - h^2) = planar_radius(sqrt(r^2 - h^2))`` (``r' <= r``; ``r`` when
        ``r <= h``).
        """
        r = np.asarray(range_m, dtype=np.float64)
        h2 = float(altitude_m) ** 2
        ground2 = np.maximum(r * r - h2, 0.0)
        k = min(1.0, self.min_scale)
        out = np.where(r * r > h2, np.sqrt(k * k * ground2 + h2), r)
        return float(out) if out.ndim == 0 else out

    def __repr__(self) -> str:
        return (f"LocalProjection(crs={self.crs!r}, kind={self.kind!r}, "
                f"centre=({self.centre_lat:.6f}, {self.centre_lon:.6f}), "
                f"scale=[{self.min_scale:.6f}, {self.max_scale:.6f}])")


def _shape_like(v: Any, ref: np.ndarray) -> Any:
    a = np.asarray(v, dtype=np.float64).reshape(np.shape(ref))
    return float(a) if a.ndim == 0 else a


def _span_km(lat: np.ndarray, lon: np.ndarray) -> float:
    clat, clon = _centre(lat, lon)
    _, _, d = GEOD.inv(np.full(lat.size, clon), np.full(lat.size, clat), lon, lat)
    return 2.0 * float(np.max(d)) / 1000.0


def _densify(path_lat: np.ndarray, path_lon: np.ndarray, step_m: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """Points along the geodesic polyline, no more than ``step_m`` apart."""
    lats, lons = [path_lat[:1]], [path_lon[:1]]
    for i in range(path_lat.size - 1):
        lo1, la1, lo2, la2 = path_lon[i], path_lat[i], path_lon[i + 1], path_lat[i + 1]
        _, _, d = GEOD.inv(lo1, la1, lo2, la2)
        n = int(np.ceil(d / step_m))
        if n >= 2:
            r = GEOD.inv_intermediate(lo1, la1, lo2, la2, npts=n + 1, initial_idx=0,
                                      terminus_idx=0, return_back_azimuth=True)
            lons.append(np.asarray(r.lons[1:], float))
            lats.append(np.asarray(r.lats[1:], float))
        else:
            lons.append(np.array([lo2]))
            lats.append(np.array([la2]))
    return np.concatenate(lats), np.concatenate(lons)


def geodesic_distance_to_path(lat: Any, lon: Any, path_lat: Any, path_lon: Any, *,
                              step_m: float = 100.0, tol_m: float = 1e-3) -> np.ndarray:
    """Minimum WGS84 geodesic distance (metres) from each point to a polyline.

    The polyline's legs are geodesics between consecutive vertices (a single vertex is a
    point). The legs are densified to points ``step_m`` apart at most; every sub-leg that
    may hold the minimum (its nearer end is within ``step_m / 2`` of the best distance found,
    since distance is 1-Lipschitz along the path) is then searched on a grid refined by 10x
    per round down to ``tol_m``, so the result is within about ``tol_m`` of the exact minimum.
    """
    la, lo = _as_float_arrays(lat, lon, ("lat", "lon"))
    pla, plo = _as_float_arrays(path_lat, path_lon, ("path_lat", "path_lon"))
    shape = la.shape
    la, lo, pla, plo = la.ravel(), lo.ravel(), pla.ravel(), plo.ravel()
    if pla.size == 0:
        raise InputError("empty path")
    for a, b in ((la, lo), (pla, plo)):
        if a.size and not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise InputError("coordinates must be finite")
    if not (step_m > 0 and tol_m > 0):
        raise InputError(f"step_m and tol_m must be > 0, got {step_m} and {tol_m}")
    dla, dlo = _densify(pla, plo, step_m)
    m = dla.size
    out = np.empty(la.size)
    for i in range(la.size):
        _, _, d = GEOD.inv(np.full(m, lo[i]), np.full(m, la[i]), dlo, dla)
        d = np.asarray(d, float)
        best = float(d.min())
        if m > 1:
            near = np.minimum(d[:-1], d[1:])
            for j in np.flatnonzero(near - 0.5 * step_m <= best):
                best = min(best, _refine(la[i], lo[i], dla[j], dlo[j], dla[j + 1], dlo[j + 1],
                                         tol_m))
        out[i] = best
    return out.reshape(shape)


def _refine(lat: float, lon: float, a_la: float, a_lo: float, b_la: float, b_lo: float,
            tol_m: float) -> float:
    """Minimum distance from (lat, lon) to the short geodesic a-b, by shrinking grids."""
    best = float("inf")
    while True:
        _, _, length = GEOD.inv(a_lo, a_la, b_lo, b_la)
        if length == 0.0:
            _, _, dd = GEOD.inv(lon, lat, a_lo, a_la)
            return min(best, float(dd))
        r = GEOD.inv_intermediate(a_lo, a_la, b_lo, b_la, npts=21, initial_idx=0,
                                  terminus_idx=0, return_back_azimuth=True)
        plon, plat = np.asarray(r.lons, float), np.asarray(r.lats, float)
        _, _, dd = GEOD.inv(np.full(plon.size, lon), np.full(plon.size, lat), plon, plat)
        dd = np.asarray(dd, float)
        k = int(np.argmin(dd))
        best = min(best, float(dd[k]))
        if length / 20.0 <= tol_m:
            return best
        k0, k1 = max(k - 1, 0), min(k + 1, plon.size - 1)
        a_lo, a_la, b_lo, b_la = plon[k0], plat[k0], plon[k1], plat[k1]
