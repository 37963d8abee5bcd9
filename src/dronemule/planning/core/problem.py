"""The problem model: sensors with communication ranges, UAV altitude, start and end.

A :class:`Problem` is immutable; every solver reads it and none changes it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ...errors import InputError

if TYPE_CHECKING:
    from .zones import Zones


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64).copy()
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Problem:
    """Sensors ``v_n`` with slant communication ranges ``r_n``, flown at altitude ``h``.

    The UAV leaves ``start`` and arrives at ``end``; ``closed`` means it returns to ``start``
    (``end`` is then equal to ``start``). The horizontal region of sensor ``n`` is the disk of
    radius ``sqrt(r_n^2 - h^2)`` around ``v_n`` (paper, section II).

    Parameters
    ----------
    centers : array (N, 2)
        Sensor positions in metres.
    ranges : array (N,)
        Slant communication ranges in metres (0 means the UAV must pass over the sensor).
    start, end : array (2,)
        Take-off and landing points; ``end`` is ignored (set to ``start``) when ``closed``.
    closed : bool
        Closed tour that ends where it started.
    altitude : float
        Flight altitude ``h`` above the sensors in metres; must not exceed any range.
    ids : sequence of str
        Sensor identifiers (default ``"0"``, ``"1"``, ...).
    zones : Zones, optional
        No-fly polygons and an operating fence (with the buffer kept from them): every leg
        of a plan for this problem avoids them; None (default) is open airspace.
    heights : array (N,), optional
        Vertical distance between the aircraft and each sensor's antenna (m) when the ground
        is not flat (terrain); the region of sensor ``n`` is then the disk of radius
        ``sqrt(r_n^2 - heights_n^2)``. None (default): ``altitude`` for every sensor.
    """

    centers: np.ndarray
    ranges: np.ndarray
    start: np.ndarray
    end: np.ndarray
    closed: bool = False
    altitude: float = 0.0
    ids: tuple[str, ...] = field(default=())
    zones: Zones | None = None
    heights: np.ndarray | None = None

    def __post_init__(self) -> None:
        c = np.asarray(self.centers, dtype=np.float64)
        if c.size == 0:
            c = c.reshape(0, 2)
        if c.ndim != 2 or c.shape[1] != 2:
            raise InputError(f"centers must have shape (N, 2), got {c.shape}")
        n = c.shape[0]
        r = np.asarray(self.ranges, dtype=np.float64)
        if r.ndim == 0:
            r = np.full(n, float(r))
        if r.shape != (n,):
            raise InputError(f"ranges must have shape ({n},), got {r.shape}")
        s = np.asarray(self.start, dtype=np.float64).reshape(-1)
        e = s if self.closed or self.end is None \
            else np.asarray(self.end, dtype=np.float64).reshape(-1)
        if s.shape != (2,) or e.shape != (2,):
            raise InputError("start and end must be points (x, y)")
        h = float(self.altitude)
        ids = tuple(str(i) for i in self.ids) if len(self.ids) else tuple(str(i) for i in range(n))
        if len(ids) != n:
            raise InputError(f"got {len(ids)} ids for {n} sensors")
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(r)) and np.all(np.isfinite(s))
                and np.all(np.isfinite(e)) and np.isfinite(h)):
            raise InputError("coordinates, ranges and altitude must be finite numbers")
        if h < 0:
            raise InputError(f"altitude must be >= 0, got {h}", field="altitude")
        bad = np.flatnonzero(r < 0)
        if bad.size:
            raise InputError(f"sensor {ids[bad[0]]}: negative range {r[bad[0]]}", field="range_m")
        if self.heights is not None:
            dz = np.abs(np.broadcast_to(np.asarray(self.heights, np.float64), (n,)))
            if not np.all(np.isfinite(dz)):
                raise InputError("heights must be finite numbers", field="heights")
            bad = np.flatnonzero(r < dz)
            if bad.size:
                i = int(bad[0])
                raise InputError(f"sensor {ids[i]}: the aircraft passes {dz[i]:g} m above or "
                                 f"below it, beyond its range {r[i]:g} m, so it can never "
                                 f"hear it", field="range_m")
            object.__setattr__(self, "heights", _frozen(dz))
        else:
            dz = np.full(n, h)
            bad = np.flatnonzero(r < h)
            if bad.size:
                raise InputError(f"sensor {ids[bad[0]]}: altitude {h} m exceeds its range "
                                 f"{r[bad[0]]} m, so the UAV can never hear it",
                                 field="range_m")
        if len(set(ids)) != n:
            seen: set[str] = set()
            dup = next(i for i in ids if i in seen or seen.add(i))  # type: ignore[func-returns-value]
            raise InputError(f"duplicate sensor id '{dup}'", field="id")
        object.__setattr__(self, "centers", _frozen(c))
        object.__setattr__(self, "ranges", _frozen(r))
        object.__setattr__(self, "start", _frozen(s))
        object.__setattr__(self, "end", _frozen(s if self.closed else e))
        object.__setattr__(self, "altitude", h)
        object.__setattr__(self, "ids", ids)
        if self.zones is not None and not self.zones:
            object.__setattr__(self, "zones", None)   # no polygon and no fence: open airspace
        rad = np.sqrt(np.maximum((r - dz) * (r + dz), 0.0))  # no overflow of r * r
        object.__setattr__(self, "_radii", _frozen(rad))

    @classmethod
    def from_points(cls, centers: Sequence[Sequence[float]] | np.ndarray,
                    ranges: float | Sequence[float] | np.ndarray,
                    start: Sequence[float], end: Sequence[float] | None = None, *,
                    closed: bool | None = None, altitude: float = 0.0,
                    ids: Sequence[str] = ()) -> Problem:
        """Build a problem; ``closed`` defaults to True when ``end`` is omitted or equals
        ``start``."""
        c = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
        if closed is None:
            closed = end is None or bool(np.allclose(np.asarray(end, float),
                                                     np.asarray(start, float)))
        return cls(c, np.broadcast_to(np.asarray(ranges, float), (c.shape[0],)).copy(),
                   np.asarray(start, float), np.asarray(start if end is None else end, float),
                   closed=closed, altitude=altitude, ids=tuple(ids))

    @property
    def n(self) -> int:
        """Number of sensors."""
        return int(self.centers.shape[0])

    @property
    def dz(self) -> np.ndarray:
        """Vertical distance between the aircraft and each sensor (``heights``, else the
        altitude)."""
        if self.heights is not None:
            return self.heights
        return np.full(self.n, float(self.altitude))

    @property
    def radii(self) -> np.ndarray:
        """Horizontal radii ``sqrt(r_n^2 - h^2)`` of the communication disks."""
        return self._radii  # type: ignore[attr-defined]

    def with_radii(self, radii: np.ndarray) -> Problem:
        """The same deployment with other horizontal radii (regions shrunk for uploads or a
        position margin): slant ranges ``sqrt(rho^2 + h^2)``, a sensor whose radius is
        unchanged keeping its range exactly."""
        rho = np.broadcast_to(np.asarray(radii, float), (self.n,))
        h = self.dz
        return self.with_ranges(np.where(rho == self.radii, self.ranges,
                                         np.sqrt(rho * rho + h * h)))

    def with_disks(self, centers: np.ndarray, radii: np.ndarray) -> Problem:
        """The same problem with other regions (centres and horizontal radii): what a
        planner plans on when it replaces a region by a disk inside it."""
        c = np.asarray(centers, float).reshape(-1, 2)
        rho = np.broadcast_to(np.asarray(radii, float), (self.n,))
        h = self.dz
        same = (rho == self.radii) & np.all(c == self.centers, axis=1)
        r = np.where(same, self.ranges, np.sqrt(rho * rho + h * h))
        return Problem(c, r, self.start, self.end, closed=self.closed, altitude=self.altitude,
                       ids=self.ids, zones=self.zones, heights=self.heights)

    def with_ranges(self, ranges: float | np.ndarray) -> Problem:
        """The same deployment with other communication ranges (used by the range sweep)."""
        r = np.broadcast_to(np.asarray(ranges, float), (self.n,)).copy()
        return Problem(self.centers, r, self.start, self.end, closed=self.closed,
                       altitude=self.altitude, ids=self.ids, zones=self.zones,
                       heights=self.heights)

    def with_zones(self, zones: Zones | None) -> Problem:
        """The same deployment in other airspace (zones with another buffer, or none)."""
        return Problem(self.centers, self.ranges, self.start, self.end, closed=self.closed,
                       altitude=self.altitude, ids=self.ids, zones=zones, heights=self.heights)

    def __repr__(self) -> str:
        return (f"Problem(n={self.n}, closed={self.closed}, start={self.start.tolist()}, "
                f"end={self.end.tolist()}, altitude={self.altitude}"
                + (f", zones={len(self.zones.polygons)}" if self.zones is not None else "")
                + ")")
