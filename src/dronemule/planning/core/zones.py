"""No-fly zones and an operating fence: the polygons every leg of a plan must keep clear of.

:class:`Zones` holds the polygons as given (validated, read-only) and the buffer the flight
keeps from them; its :attr:`Zones.router` (a :class:`~dronemule.planning.core.router.ZoneRouter`,
built on first use) answers the geometric questions: is this point or leg free, how long is the
shortest free path, where can a sensor's disk still be reached.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
import shapely
from shapely.geometry import Polygon

from dronemule.errors import InputError

if TYPE_CHECKING:
    from .router import ZoneRouter

__all__ = ["Zones", "ring_array"]


def ring_array(ring: object, what: str, fld: str) -> np.ndarray:
    """A validated read-only (k, 2) float64 open ring from ``ring`` (a closing repeat of the
    first vertex is dropped); InputError naming ``what`` when it is not a valid simple polygon."""
    try:
        a = np.array(ring, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{what}: vertices must be numbers ({exc})", field=fld) from None
    if a.ndim != 2 or a.shape[1] != 2:
        raise InputError(f"{what}: vertices must be a (k, 2) array, got shape {a.shape}",
                         field=fld)
    if not np.isfinite(a).all():
        raise InputError(f"{what}: vertices must be finite", field=fld)
    if len(a) > 1 and np.array_equal(a[0], a[-1]):
        a = a[:-1]
    if len(np.unique(a, axis=0)) < 3:
        raise InputError(f"{what}: a polygon needs at least 3 distinct vertices", field=fld)
    poly = Polygon(a)
    if not poly.is_valid or poly.area <= 0.0:
        reason = shapely.is_valid_reason(poly) if not poly.is_valid else "zero area"
        raise InputError(f"{what} is not a valid simple polygon ({reason})", field=fld)
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Zones:
    """No-fly polygons and an optional inclusion fence in the problem's metres, and the buffer
    the plan keeps from them.

    Attributes
    ----------
    polygons : tuple of (k, 2) float arrays
        Each zone's open exterior ring as given (first vertex not repeated, k >= 3, either
        orientation); zones have no holes.
    names : tuple of str
        One name per polygon (default ``"zone 1"``, ``"zone 2"``, ...), used in messages.
    fence : (k, 2) float array or None
        The inclusion polygon's open ring: the flight stays inside it.
    buffer_m : float
        Distance the flight keeps from every zone and inside the fence.
    """

    polygons: tuple[np.ndarray, ...]
    names: tuple[str, ...] = ()
    fence: np.ndarray | None = None
    buffer_m: float = 0.0
    _router: ZoneRouter | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        polys = tuple(self.polygons)
        names = tuple(str(n) for n in self.names)
        if not names:
            names = tuple(f"zone {i + 1}" for i in range(len(polys)))
        elif len(names) != len(polys):
            raise InputError(f"{len(names)} names for {len(polys)} zones", field="names")
        arrays = tuple(ring_array(p, f"zone '{n}'", "polygons") for p, n in zip(polys, names))
        fence = None if self.fence is None else ring_array(self.fence, "the fence", "fence")
        try:
            buffer_m = float(self.buffer_m)
        except (TypeError, ValueError):
            raise InputError(f"buffer must be a number, got {self.buffer_m!r}",
                             field="buffer_m") from None
        if not np.isfinite(buffer_m) or buffer_m < 0.0:
            raise InputError(f"buffer must be finite and >= 0, got {buffer_m}", field="buffer_m")
        object.__setattr__(self, "polygons", arrays)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "fence", fence)
        object.__setattr__(self, "buffer_m", buffer_m)

    def with_buffer(self, buffer_m: float) -> Zones:
        """The same zones and fence with another buffer (a new object with its own router;
        ``self`` when the buffer is the same)."""
        if float(buffer_m) == self.buffer_m:
            return self
        return replace(self, buffer_m=buffer_m)

    def __getstate__(self) -> dict[str, object]:
        """Pickle without the cached router (rebuilt on first use where it is unpickled)."""
        state = dict(self.__dict__)
        state["_router"] = None
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore a pickled Zones (frozen: set the fields directly)."""
        for k, v in state.items():
            object.__setattr__(self, k, v)

    @property
    def router(self) -> ZoneRouter:
        """The :class:`~dronemule.planning.core.router.ZoneRouter` of these zones, built once
        on first use (construction costs a visibility graph) and cached."""
        if self._router is None:
            from .router import ZoneRouter
            object.__setattr__(self, "_router", ZoneRouter(self))
        assert self._router is not None
        return self._router

    def __bool__(self) -> bool:
        """True when there is any polygon or a fence (something to route around)."""
        return bool(self.polygons) or self.fence is not None
