"""What planning needs of the energy model: a UAV that prices a flight ``c D - c0`` and a hold
``P_hover t``.

Planning never imports :mod:`dronemule.energy`: the planners take any object with the
:class:`UavModel` shape (:class:`dronemule.energy.model.UavParams` has it), so the energy model
sits above planning in the layers.
"""

from __future__ import annotations

from typing import Protocol

__all__ = ["UavModel", "flight_energy", "mission_energy"]


class UavModel(Protocol):
    """A UAV as the planners see it: cruise speed, hover power and ``E = c D - c0``."""

    @property
    def speed_mps(self) -> float:
        """Cruise speed (m/s)."""
        ...

    @property
    def hover_power_w(self) -> float:
        """Power drawn while holding (W)."""
        ...

    def coefficients(self) -> tuple[float, float]:
        """``(c, c0)`` of the flight energy ``c D - c0`` in J/m and J."""
        ...


def flight_energy(uav: UavModel, length_m: float) -> float:
    """Flight energy ``c D - c0`` (J) of ``length_m`` metres at the cruise speed."""
    c, c0 = uav.coefficients()
    return c * float(length_m) - c0


def mission_energy(length_m: float, holds_total_s: float, uav: UavModel, *,
                   hover_power_w: float | None = None) -> dict[str, float]:
    """Flight, hover and total energy (J) of a mission (reference note, "Energy").

    Parameters
    ----------
    length_m : float
        Flown distance ``D``.
    holds_total_s : float
        Sum of the holds.
    uav : UavModel
        UAV model (priced at its cruise speed).
    hover_power_w : float, optional
        Hover power; default ``uav.hover_power_w``.
    """
    p_h = float(uav.hover_power_w if hover_power_w is None else hover_power_w)
    flight = flight_energy(uav, length_m)
    hover = p_h * float(holds_total_s)
    return {"flight": flight, "hover": hover, "total": flight + hover}
