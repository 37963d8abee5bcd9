"""Energy and time of the vertical legs: the take-off climb and the landing descent.

A flight keeps one altitude above mean sea level. It climbs from the ground at its take-off
point to that altitude, cruises, and descends to the ground at its landing point; the climb
and the descent are flown straight up and down at constant vertical speeds
(:attr:`~dronemule.energy.model.UavParams.climb_speed_mps`, 5 m/s, and
:attr:`~dronemule.energy.model.UavParams.descent_speed_mps`, 3 m/s) and constant powers
(:attr:`~dronemule.energy.model.UavParams.climb_power`,
:attr:`~dronemule.energy.model.UavParams.descent_power`). Horizontal cruise energy and holds
are counted elsewhere (``E_uav = c D - c0`` and ``P_hover`` times the holds); this module adds
what the paper's model leaves out.

Power model (defaults, a DJI Mavic 3 class quadcopter)
------------------------------------------------------
Climbing at ``v_c`` adds the rate of work against gravity, ``m g v_c``, to the hover power;
the battery supplies it through the motors and propellers at an efficiency ``eff``:

    P_climb = P_hover + m g v_c / eff

Descending at ``v_d``, gravity supplies ``m g v_d``; a rotor recovers only part of it (at
low descent rates a multirotor descends through its own wake, close to the vortex-ring
state, and needs nearly hover power), so the saving is counted at the low end, ``eff`` times
the rate of work, and never below half the hover power:

    P_descent = max(P_hover - eff m g v_d, P_hover / 2)

Both err on the side of more energy: the climb's overhead is divided by ``eff``, the
descent's saving multiplied by it. With ``P_hover`` = 168.5 W (the rotary-wing model's
``P(0)``, see ``shared/reference/energy-model.md`` section 4 and
:func:`~dronemule.energy.model.propulsion_power`), ``m`` = 0.895 kg (Mavic 3 take-off mass),
``g`` = 9.80665 m/s^2, ``eff`` = 0.7, ``v_c`` = 5 m/s and ``v_d`` = 3 m/s:

* ``P_climb`` = 168.5 + 0.895 x 9.80665 x 5 / 0.7 = 168.5 + 62.7 = **231.2 W**, i.e.
  46.2 J per metre climbed;
* ``P_descent`` = 168.5 - 0.7 x 0.895 x 9.80665 x 3 = 168.5 - 18.4 = **150.0 W**, i.e.
  50.0 J per metre descended (slower, so more per metre than the climb).

A 120 m climb and descent then cost 5.55 + 6.00 = 11.55 kJ (5.4 % of the 213,444 J battery) and
64 s. Every number can be set in the scenario's ``[uav]`` table (``climb_speed_mps``,
``descent_speed_mps``, ``climb_power_w``, ``descent_power_w``, ``takeoff_mass_kg``,
``vertical_efficiency``).

Examples
--------
>>> from dronemule.energy.model import UavParams
>>> e, t = vertical_cost(UavParams(), 100.0, 100.0)
>>> round(e), round(t, 2)
(9625, 53.33)
"""

from __future__ import annotations

import math

from .model import UavParams

__all__ = ["vertical_cost", "vertical_energy_per_m"]

#: a climb or a descent this little below 0 (metres, rounding of ground heights) counts as 0
_NEG_TOL_M = 1e-6


def _height(v: float, name: str) -> float:
    h = float(v)
    if not math.isfinite(h) or h < -_NEG_TOL_M:
        raise ValueError(f"{name} must be a finite height >= 0 m, got {v!r}")
    return max(h, 0.0)


def vertical_cost(uav: UavParams, climb_m: float, descent_m: float) -> tuple[float, float]:
    """Energy (J) and time (s) of climbing ``climb_m`` and descending ``descent_m`` metres.

    ``E = P_climb climb_m / v_climb + P_descent descent_m / v_descent`` and
    ``T = climb_m / v_climb + descent_m / v_descent``, with the UAV's vertical speeds and
    powers (:attr:`UavParams.climb_power`, :attr:`UavParams.descent_power`; see the module
    docstring for the defaults and their derivation).

    Parameters
    ----------
    uav : UavParams
        The UAV model.
    climb_m, descent_m : float
        Heights climbed (take-off ground to flight altitude) and descended (flight altitude
        to landing ground), metres, >= 0 (values down to -1e-6 m are taken as 0).

    Returns
    -------
    (float, float)
        Energy in joules and time in seconds; both 0 when both heights are 0, and both grow
        with either height.

    Raises
    ------
    ValueError
        A height that is negative or not finite.
    """
    c = _height(climb_m, "climb_m")
    d = _height(descent_m, "descent_m")
    tc, td = c / uav.climb_speed_mps, d / uav.descent_speed_mps
    return uav.climb_power * tc + uav.descent_power * td, tc + td


def vertical_energy_per_m(uav: UavParams) -> tuple[float, float]:
    """Energy per metre climbed and per metre descended (J/m): ``P / v`` of each."""
    return uav.climb_power / uav.climb_speed_mps, uav.descent_power / uav.descent_speed_mps
