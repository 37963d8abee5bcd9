"""Terrain: the ground under the flight and under the sensors.

The flight keeps one altitude per flight, ``alt_amsl = home_amsl + altitude`` (``--altitude``
above the take-off point). A sensor's antenna stands ``sensor_height`` above its ground
(``ground_amsl``: its GeoJSON Point's z, a CSV ``elevation_m`` column, else a DEM, in that
order), so the vertical distance between the aircraft and the sensor is
``dz = alt_amsl - ground_amsl - sensor_height`` and its region is the disk of radius
``sqrt(r^2 - dz^2)`` (:attr:`~dronemule.planning.core.problem.Problem.heights`). With a DEM
every leg is checked against the ground (:func:`clearance_along`), and terrain higher than
the altitude less the clearance becomes one more no-fly area to route around.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InfeasibleError, InputError

__all__ = ["Terrain", "DEFAULT_MIN_CLEARANCE_M", "clearance_along", "unreachable_by_height",
           "terrain_of", "check_input"]

#: default least height above the ground along every leg (m)
DEFAULT_MIN_CLEARANCE_M = 30.0


@dataclass(frozen=True, eq=False)
class Terrain:
    """The ground of a deployment.

    Attributes
    ----------
    ground_amsl_m : array (N,)
        Each sensor's ground elevation above mean sea level (m).
    home_amsl_m : float
        The take-off point's ground elevation (m AMSL).
    sensor_height_m : float
        Antennas above their ground (m).
    dem : Dem or None
        The elevation model (:class:`dronemule.io.dem.Dem`), for the clearance of the legs
        and the bases' elevations; None when the sensors' elevations were given and no DEM.
    sources : tuple of str
        Where each sensor's elevation came from (``z``, ``elevation_m`` or ``dem``), once
        each, for plan.json.
    end_amsl_m : float
        The landing point's ground (m AMSL): the DEM's there, else the home's.
    """

    ground_amsl_m: np.ndarray
    home_amsl_m: float
    sensor_height_m: float = 0.0
    dem: Any = None
    sources: tuple[str, ...] = ()
    end_amsl_m: float | None = None

    def alt_amsl(self, altitude_m: float) -> float:
        """The flight's altitude above mean sea level for ``altitude_m`` above home."""
        return float(self.home_amsl_m + altitude_m)

    def heights(self, altitude_m: float) -> np.ndarray:
        """Vertical distance from the aircraft at ``altitude_m`` above home to each antenna."""
        return self.alt_amsl(altitude_m) - (np.asarray(self.ground_amsl_m, float)
                                           + float(self.sensor_height_m))

    def ground_at(self, xy: np.ndarray, projection: Any, what: str) -> np.ndarray:
        """Ground elevation (m AMSL) at plane points (the DEM's; the home's without one)."""
        pts = np.asarray(xy, float).reshape(-1, 2)
        if self.dem is None:
            return np.full(len(pts), float(self.home_amsl_m))
        return np.atleast_1d(np.asarray(self.dem.sample_xy(pts[:, 0], pts[:, 1], projection,
                                                           what=what), float))

    def to_dict(self) -> dict[str, Any]:
        """The part of ``plan.json``'s ``terrain`` that describes the ground."""
        return {"dem": None if self.dem is None else str(self.dem.path),
                "home_amsl_m": float(self.home_amsl_m),
                "sensor_height_m": float(self.sensor_height_m),
                "elevations_from": list(self.sources)}


def unreachable_by_height(ids: tuple[str, ...], ranges: np.ndarray, dz: np.ndarray,
                          margin_m: float, altitude_m: float) -> None:
    """InfeasibleError naming the first sensor the aircraft at this altitude is too far
    above (or below) to hear with the margin: ``|dz| >= range`` less the margin."""
    r = np.asarray(ranges, float)
    d = np.abs(np.asarray(dz, float))
    bad = np.flatnonzero(np.sqrt(np.maximum(r * r - d * d, 0.0)) <= float(margin_m))
    if bad.size:
        i = int(bad[0])
        more = f" (and {bad.size - 1} more sensors)" if bad.size > 1 else ""
        side = "above" if float(dz[i]) >= 0 else "below"
        raise InfeasibleError(
            f"sensor {ids[i]}: at {altitude_m:g} m above home the aircraft passes {d[i]:,.1f} "
            f"m {side} it, and its range is {r[i]:,.1f} m: no point of the flight can hear it "
            f"(with the {margin_m:g} m margin){more}")


def clearance_along(path_xy: np.ndarray, alt_amsl_m: float, dem: Any, projection: Any
                    ) -> tuple[float, float, np.ndarray, float]:
    """The least height of the flight above the ground along ``path_xy`` sampled at the
    DEM's resolution: ``(clearance_m, s_m, xy, ground_amsl_m)`` at the worst point."""
    s, xy, g = dem.profile(np.asarray(path_xy, float), projection)
    k = int(np.argmax(g))
    return float(alt_amsl_m - g[k]), float(s[k]), np.asarray(xy[k], float), float(g[k])


def check_input(sensor_height_m: float) -> None:
    """InputError for an antenna height that is not a finite number >= 0."""
    if not (np.isfinite(sensor_height_m) and sensor_height_m >= 0):
        raise InputError(f"--sensor-height must be a finite number >= 0, got "
                         f"{sensor_height_m}", field="sensor-height")


def terrain_of(elevation: np.ndarray, dem_path: Any, sensor_height_m: float,
               home_amsl_m: float | None, lat: np.ndarray | None, lon: np.ndarray | None,
               start: Any, end: Any, ids: tuple[str, ...], src: str) -> Terrain:
    """The :class:`Terrain` of a deployment: each sensor's own elevation (Point z, CSV
    ``elevation_m``), else the DEM's (geographic input: ``lat``, ``lon``); home from
    ``home_amsl_m``, else the DEM at the start (InputError naming what has no elevation)."""
    check_input(sensor_height_m)
    dem = None
    if dem_path is not None:
        from ..io.dem import Dem

        dem = Dem(dem_path)
    g = np.asarray(elevation, float).copy()
    have = ~np.isnan(g)
    sources = ["z / elevation_m"] if np.any(have) else []
    miss = np.flatnonzero(~have)
    if miss.size:
        if dem is None:
            i = int(miss[0])
            raise InputError(f"sensor '{ids[i]}' has no elevation while others have one: give "
                             f"every sensor one, or --dem", file=src, row=i + 1,
                             field="elevation_m")
        assert lat is not None and lon is not None   # a DEM needs geographic input
        try:
            g[miss] = dem.sample_latlon(lat[miss], lon[miss], what="sensors")
        except InputError:
            for k in miss.tolist():
                dem.sample_latlon(lat[k:k + 1], lon[k:k + 1], what=f"sensor '{ids[k]}'")
            raise
        sources.append("dem")
    if home_amsl_m is None:
        if dem is None:
            raise InputError("the sensors have elevations: give the take-off point's ground "
                             "with --home-amsl (m AMSL), or --dem", field="home-amsl")
        home = float(np.asarray(dem.sample_latlon([start[0]], [start[1]], what="--start"))[0])
    else:
        home = float(home_amsl_m)
    end_amsl = home
    if end is not None and dem is not None:
        end_amsl = float(np.asarray(dem.sample_latlon([end[0]], [end[1]], what="--end"))[0])
    return Terrain(g, home, float(sensor_height_m), dem, tuple(sources), end_amsl)
