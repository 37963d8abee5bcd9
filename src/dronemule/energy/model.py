"""Energy model of the paper's case study (section V): sensor radio, UAV propulsion and cost.

Equations (numbers E1-E9 refer to ``shared/reference/energy-model.md``):

* E1  ``SNR(r) = P_g beta0 r^-eta / N0`` with ``r`` the slant range in metres, ``beta0`` the
  channel gain at 1 m and ``N0`` the noise *power in the band* (W).
* E2  ``spectral_eff = log2(1 + SNR)`` (the paper calls it ``C(r)``; renamed to avoid the clash
  with the cost ``C(r)``).
* E3  ``T_c = B / (W log2(1 + SNR_target))``: evaluated at the target SNR, independent of ``r``.
* E4  ``P_g(r) = r^eta SNR_target N0 / beta0`` and ``E_s(r) = P_g(r) T_c`` (radiated energy).
* E5  ``r_s* = (P_max beta0 / (SNR_target N0))^(1/eta)``.
* E6  ``E_uav(D) = c D - c0``.
* E8  ``C(r) = lambda e_s + E_uav`` where ``e_s`` is ``E_s(r)`` (``sensor_term='per_sensor'``,
  as the equation is written) or ``N E_s(r)`` (``'sum'``).

All parameters live in frozen dataclasses with ``to_dict``/``from_dict`` so that every output
can record them; :func:`load_scenario` reads them from a TOML file with tables ``[radio]``,
``[uav]`` and ``[cost]``.

Examples
--------
>>> from dronemule.energy.model import RadioParams, r_s_max, sensor_energy
>>> round(r_s_max(RadioParams()))            # 6 dB target, defaults of the note
8207
>>> round(r_s_max(RadioParams(snr_target_db=15.0)))
3583
>>> f"{sensor_energy(1000.0):.3e}"
'5.068e-04'
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar, NoReturn, Self

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError

__all__ = [
    "SPEED_OF_LIGHT", "THERMAL_NOISE_DBM_HZ", "STANDARD_GRAVITY",
    "RadioParams", "UavParams", "CostParams", "Scenario", "load_scenario",
    "snr", "spectral_eff", "transmit_time", "tx_power", "sensor_energy", "r_s_max",
    "propulsion_power", "uav_energy", "sensor_term", "cost",
    "db_to_lin", "lin_to_db", "dbm_to_w", "w_to_dbm",
]

SPEED_OF_LIGHT = 299_792_458.0
"""Speed of light in vacuum (m/s)."""
THERMAL_NOISE_DBM_HZ = -174.0
"""Thermal noise power spectral density at room temperature (dBm/Hz)."""
STANDARD_GRAVITY = 9.80665
"""Standard acceleration of gravity (m/s^2)."""


# --------------------------------------------------------------------------- unit helpers
def db_to_lin(x_db: ArrayLike) -> np.ndarray | float:
    """Decibels to a linear power ratio, ``10^(x/10)``."""
    return _ret(10.0 ** (np.asarray(x_db, dtype=float) / 10.0), x_db)


def lin_to_db(x: ArrayLike) -> np.ndarray | float:
    """Linear power ratio to decibels, ``10 log10(x)``."""
    with np.errstate(divide="ignore"):
        return _ret(10.0 * np.log10(np.asarray(x, dtype=float)), x)


def dbm_to_w(p_dbm: ArrayLike) -> np.ndarray | float:
    """Power in dBm to watts."""
    return _ret(10.0 ** ((np.asarray(p_dbm, dtype=float) - 30.0) / 10.0), p_dbm)


def w_to_dbm(p_w: ArrayLike) -> np.ndarray | float:
    """Power in watts to dBm."""
    with np.errstate(divide="ignore"):
        return _ret(10.0 * np.log10(np.asarray(p_w, dtype=float)) + 30.0, p_w)


def _ret(a: np.ndarray, like: Any) -> np.ndarray | float:
    """Return a Python float when the input was a scalar, else the array."""
    return float(a) if np.ndim(like) == 0 else a


# --------------------------------------------------------------------------- params base
@dataclass(frozen=True)
class _Params:
    """Shared ``to_dict``/``from_dict``/validation for the frozen parameter dataclasses."""

    _choices: ClassVar[dict[str, tuple[str, ...]]] = {}
    _optional: ClassVar[tuple[str, ...]] = ()
    _positive: ClassVar[tuple[str, ...]] = ()
    _nonnegative: ClassVar[tuple[str, ...]] = ()

    def to_dict(self) -> dict[str, Any]:
        """The fields as a plain, JSON- and TOML-friendly dict (``None`` means "derived")."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None, *, source: str | Path | None = None,
                  table: str | None = None) -> Self:
        """Build from a mapping as written by :meth:`to_dict`; missing keys take defaults.

        Parameters
        ----------
        data : mapping
            Field values; unknown keys are an error.
        source : str or Path, optional
            File the mapping came from, named in error messages.
        table : str, optional
            Table name (e.g. ``"radio"``) prefixed to the key in error messages.

        Raises
        ------
        InputError
            Unknown key, wrong type or out-of-range value; the message names the file and key.
        """
        data = {} if data is None else data
        src = None if source is None else str(source)

        def key(k: str) -> str:
            return f"{table}.{k}" if table else k

        if not isinstance(data, Mapping):
            raise InputError(f"expected a table of parameters, got {type(data).__name__}",
                             file=src, field=table)
        names = {f.name for f in fields(cls)}
        for k in data:
            if k not in names:
                raise InputError(f"unknown key (allowed: {', '.join(sorted(names))})",
                                 file=src, field=key(str(k)))
        try:
            return cls(**dict(data))
        except InputError as e:
            raise InputError(e.detail if isinstance(e, _ParamError) else str(e), file=src,
                             field=key(e.field) if e.field else table) from None

    def __post_init__(self) -> None:
        self._validate()

    def _validate(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in self._choices:
                if not isinstance(v, str) or v not in self._choices[f.name]:
                    _bad(f.name, f"must be one of {', '.join(map(repr, self._choices[f.name]))}, "
                                 f"got {v!r}")
                continue
            if v is None and f.name in self._optional:
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                _bad(f.name, f"must be a number, got {v!r}")
            v = float(v)
            if not math.isfinite(v):
                _bad(f.name, f"must be finite, got {v}")
            if f.name in self._positive and not v > 0:
                _bad(f.name, f"must be > 0, got {v}")
            if f.name in self._nonnegative and not v >= 0:
                _bad(f.name, f"must be >= 0, got {v}")
            object.__setattr__(self, f.name, v)


class _ParamError(InputError):
    """A bad parameter value; ``detail`` is the message without the field's name."""

    def __init__(self, name: str, msg: str) -> None:
        super().__init__(msg, field=name)
        self.detail = msg


def _bad(name: str, msg: str) -> NoReturn:
    raise _ParamError(name, msg)


# --------------------------------------------------------------------------- radio
@dataclass(frozen=True)
class RadioParams(_Params):
    """Sensor-to-UAV radio link (defaults: RN2903 LoRa radio, note section 2).

    Parameters
    ----------
    carrier_hz : float
        Carrier frequency (915 MHz, US915 band); sets the free-space ``beta0``.
    beta0 : float or None
        Linear channel gain at 1 m, antennas included. ``None`` (default) derives it as the
        free-space (Friis) gain ``(c / (4 pi f))^2`` times the antenna gains (-31.68 dB at
        915 MHz). When given it is used as is and the antenna gains are ignored;
        ``beta0 = 1`` gives the paper's literal equation (1).
    eta : float
        Path-loss exponent (2.5).
    bandwidth_hz : float
        Signal bandwidth ``W`` (125 kHz LoRa uplink channel).
    noise_figure_db : float
        Receiver noise figure (6 dB).
    n0_w : float or None
        Noise power in the band (W). ``None`` (default) derives
        ``-174 dBm/Hz + 10 log10(W) + NF`` (= 1.981e-15 W with the defaults).
    p_max_dbm : float
        Peak transmit power ``P_g^max`` (18.5 dBm).
    snr_target_db : float
        Target SNR (6 dB).
    bits : float
        Payload ``B`` per sensor per visit (4e5 bit, a Shannon-equivalent payload).
    tx_gain_dbi, rx_gain_dbi : float
        Antenna gains, used only when ``beta0`` is derived (0 dBi).
    """

    carrier_hz: float = 915e6
    beta0: float | None = None
    eta: float = 2.5
    bandwidth_hz: float = 125e3
    noise_figure_db: float = 6.0
    n0_w: float | None = None
    p_max_dbm: float = 18.5
    snr_target_db: float = 6.0
    bits: float = 4e5
    tx_gain_dbi: float = 0.0
    rx_gain_dbi: float = 0.0

    _optional: ClassVar[tuple[str, ...]] = ("beta0", "n0_w")
    _positive: ClassVar[tuple[str, ...]] = ("carrier_hz", "beta0", "eta", "bandwidth_hz", "n0_w",
                                            "bits")

    @property
    def gain_at_1m(self) -> float:
        """Linear channel gain ``beta0`` at 1 m (given, or free space times antenna gains)."""
        if self.beta0 is not None:
            return float(self.beta0)
        fs = (SPEED_OF_LIGHT / (4.0 * math.pi * self.carrier_hz)) ** 2
        return fs * 10.0 ** ((self.tx_gain_dbi + self.rx_gain_dbi) / 10.0)

    @property
    def noise_power_w(self) -> float:
        """Noise power ``N0`` in the band (W)."""
        if self.n0_w is not None:
            return float(self.n0_w)
        return 10.0 ** ((THERMAL_NOISE_DBM_HZ + 10.0 * math.log10(self.bandwidth_hz)
                         + self.noise_figure_db - 30.0) / 10.0)

    @property
    def p_max_w(self) -> float:
        """Peak transmit power in watts."""
        return 10.0 ** ((self.p_max_dbm - 30.0) / 10.0)

    @property
    def snr_target(self) -> float:
        """Target SNR as a linear ratio."""
        return 10.0 ** (self.snr_target_db / 10.0)

    def derived(self) -> dict[str, float]:
        """Derived quantities worth recording next to the parameters."""
        return {"beta0": self.gain_at_1m, "beta0_db": 10.0 * math.log10(self.gain_at_1m),
                "n0_w": self.noise_power_w, "n0_dbm": 10.0 * math.log10(self.noise_power_w) + 30.0,
                "p_max_w": self.p_max_w, "snr_target": self.snr_target,
                "spectral_eff": float(spectral_eff(self.snr_target)),
                "t_c_s": transmit_time(self), "r_s_max_m": r_s_max(self)}


# --------------------------------------------------------------------------- UAV
@dataclass(frozen=True)
class UavParams(_Params):
    """UAV energy model ``E_uav = c D - c0`` (paper Table I; note sections 2 and 4).

    Parameters
    ----------
    speed_kmh : float
        Constant cruise speed ``V`` (60 km/h).
    e_max_j : float
        Usable battery energy ``E_uav^max`` (213,444 J).
    d_max_m : float
        Maximum flight distance ``D^max`` (30 km).
    model : {'linear', 'rotary'}
        ``'linear'``: ``c = c_j_per_m``, by default ``E_max / D_max`` (7.1148 J/m) so that
        ``E_uav <= E_max`` exactly when ``D <= D_max``. ``'rotary'``: ``c = P(V) / V`` with the
        rotary-wing propulsion power of Zeng, Xu & Zhang (IEEE TWC 2019), see
        :func:`propulsion_power` (8.92 J/m at 60 km/h).
    c_j_per_m : float or None
        Energy per metre for the linear model (``None``: ``E_max / D_max``). Must be left
        ``None`` with ``model='rotary'``.
    c0_j : float
        Offset ``c0`` (J) when ``c0_mode='fixed'`` (default 0).
    c0_mode : {'fixed', 'match_emax'}
        ``'match_emax'`` sets ``c0 = c D_max - E_max`` so that ``E_uav(D_max) = E_max``
        (54,133 J with the rotary model); ``c0_j`` must then be 0.
    profile_drag_coeff, air_density_kg_m3, rotor_solidity, rotor_disc_area_m2, \
blade_angular_velocity_rad_s, rotor_radius_m, induced_power_correction, weight_n, \
fuselage_drag_ratio : float
        Rotary-wing model constants delta, rho, s, A, Omega, R, k, W and d0 (Zeng et al.):
        0.012, 1.225 kg/m^3, 0.05, 0.503 m^2, 300 rad/s, 0.4 m, 0.1, 20 N, 0.6.
    p_hover_w : float or None
        Hover power (W) of the holds of an upload timeline, for both models (``None``: the
        rotary-wing model's ``P(0)``, 168.5 W with the defaults; see :attr:`hover_power_w`).
        Left out of :meth:`to_dict` when ``None``, so existing outputs are unchanged.
    climb_speed_mps, descent_speed_mps : float
        Vertical speeds of the take-off climb and the landing descent (5 and 3 m/s: a
        conservative pick below the DJI Mavic 3's rated 8 m/s ascent and 6 m/s descent, the
        usual automatic take-off / landing rates of ArduPilot and PX4). See
        :mod:`dronemule.energy.vertical`.
    climb_power_w, descent_power_w : float or None
        Electrical power while climbing and descending (W). ``None`` (default) derives them
        from the hover power (:attr:`climb_power` / :attr:`descent_power`): ``P_climb =
        P_hover + m g v_climb / eff`` (the work against gravity, drawn through the motors
        and propellers at efficiency ``eff``) and ``P_descent = max(P_hover - eff m g
        v_descent, P_hover / 2)`` (gravity does part of the work, counted at the low end).
        With the defaults: 168.5 + 62.7 = 231.2 W and 168.5 - 18.4 = 150.0 W. Left out of
        :meth:`to_dict` when ``None`` (like ``p_hover_w``), so a derived value follows the
        hover power it comes from.
    takeoff_mass_kg : float
        Take-off mass ``m`` in the climb and descent powers (0.895 kg, a DJI Mavic 3).
    vertical_efficiency : float
        Efficiency ``eff`` from battery power to the rate of work against gravity (0.7),
        in ``(0, 1]``.
    """

    speed_kmh: float = 60.0
    e_max_j: float = 213_444.0
    d_max_m: float = 30_000.0
    model: str = "linear"
    c_j_per_m: float | None = None
    c0_j: float = 0.0
    c0_mode: str = "fixed"
    profile_drag_coeff: float = 0.012
    air_density_kg_m3: float = 1.225
    rotor_solidity: float = 0.05
    rotor_disc_area_m2: float = 0.503
    blade_angular_velocity_rad_s: float = 300.0
    rotor_radius_m: float = 0.4
    induced_power_correction: float = 0.1
    weight_n: float = 20.0
    fuselage_drag_ratio: float = 0.6
    p_hover_w: float | None = None
    climb_speed_mps: float = 5.0
    descent_speed_mps: float = 3.0
    climb_power_w: float | None = None
    descent_power_w: float | None = None
    takeoff_mass_kg: float = 0.895
    vertical_efficiency: float = 0.7

    _choices: ClassVar[dict[str, tuple[str, ...]]] = {"model": ("linear", "rotary"),
                                                      "c0_mode": ("fixed", "match_emax")}
    _optional: ClassVar[tuple[str, ...]] = ("c_j_per_m", "p_hover_w", "climb_power_w",
                                            "descent_power_w")
    _positive: ClassVar[tuple[str, ...]] = (
        "speed_kmh", "e_max_j", "d_max_m", "c_j_per_m", "air_density_kg_m3", "rotor_solidity",
        "rotor_disc_area_m2", "blade_angular_velocity_rad_s", "rotor_radius_m", "weight_n",
        "p_hover_w", "climb_speed_mps", "descent_speed_mps", "climb_power_w",
        "descent_power_w", "takeoff_mass_kg", "vertical_efficiency")
    _nonnegative: ClassVar[tuple[str, ...]] = ("profile_drag_coeff", "induced_power_correction",
                                               "fuselage_drag_ratio")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.model == "rotary" and self.c_j_per_m is not None:
            _bad("c_j_per_m", "cannot be set with model 'rotary' (c = P(V)/V there)")
        if self.c0_mode == "match_emax" and self.c0_j != 0.0:
            _bad("c0_j", "must be 0 with c0_mode 'match_emax' (c0 is derived there)")
        if self.vertical_efficiency > 1.0:
            _bad("vertical_efficiency", f"must be <= 1, got {self.vertical_efficiency}")

    @property
    def speed_mps(self) -> float:
        """Cruise speed in m/s."""
        return self.speed_kmh / 3.6

    @property
    def hover_power_w(self) -> float:
        """Hover power of the holds (W): ``p_hover_w``, else the rotary model's ``P(0)``."""
        if self.p_hover_w is not None:
            return float(self.p_hover_w)
        return float(propulsion_power(0.0, self))

    @property
    def climb_power(self) -> float:
        """Power while climbing (W): ``climb_power_w``, else ``P_hover + m g v / eff``."""
        if self.climb_power_w is not None:
            return float(self.climb_power_w)
        return self.hover_power_w + self.takeoff_mass_kg * STANDARD_GRAVITY \
            * self.climb_speed_mps / self.vertical_efficiency

    @property
    def descent_power(self) -> float:
        """Power while descending (W): ``descent_power_w``, else
        ``max(P_hover - eff m g v, P_hover / 2)``."""
        if self.descent_power_w is not None:
            return float(self.descent_power_w)
        ph = self.hover_power_w
        return max(ph - self.vertical_efficiency * self.takeoff_mass_kg * STANDARD_GRAVITY
                   * self.descent_speed_mps, 0.5 * ph)

    def to_dict(self) -> dict[str, Any]:
        """The fields as a plain dict; ``p_hover_w``, ``climb_power_w`` and
        ``descent_power_w`` only when set (``None`` means derived, which TOML cannot hold)."""
        d = super().to_dict()
        for k in ("p_hover_w", "climb_power_w", "descent_power_w"):
            if d.get(k) is None:
                d.pop(k, None)
        return d

    def rotor_constants(self) -> dict[str, float]:
        """Zeng's derived constants ``P0`` (W), ``Pi`` (W), ``v0`` (m/s) and ``U_tip`` (m/s)."""
        rho, s, a = self.air_density_kg_m3, self.rotor_solidity, self.rotor_disc_area_m2
        om, rr, w = self.blade_angular_velocity_rad_s, self.rotor_radius_m, self.weight_n
        return {"p0_w": self.profile_drag_coeff / 8.0 * rho * s * a * om ** 3 * rr ** 3,
                "pi_w": (1.0 + self.induced_power_correction) * w ** 1.5 / math.sqrt(2.0 * rho * a),
                "v0_mps": math.sqrt(w / (2.0 * rho * a)), "u_tip_mps": om * rr}

    def coefficients(self) -> tuple[float, float]:
        """The resolved ``(c, c0)`` of ``E_uav = c D - c0`` in J/m and J."""
        if self.model == "rotary":
            c = float(propulsion_power(self.speed_mps, self)) / self.speed_mps
        else:
            c = self.e_max_j / self.d_max_m if self.c_j_per_m is None else float(self.c_j_per_m)
        c0 = c * self.d_max_m - self.e_max_j if self.c0_mode == "match_emax" else float(self.c0_j)
        return c, c0

    def derived(self) -> dict[str, float]:
        """Derived quantities worth recording next to the parameters."""
        c, c0 = self.coefficients()
        out = {"speed_mps": self.speed_mps, "c_j_per_m": c, "c0_j": c0,
               "power_w": c * self.speed_mps, "climb_power_w": self.climb_power,
               "descent_power_w": self.descent_power}
        if self.model == "rotary":
            out.update(self.rotor_constants())
        return out


# --------------------------------------------------------------------------- cost
@dataclass(frozen=True)
class CostParams(_Params):
    """Weighted cost ``C(r) = lam e_s(r) + E_uav(D(r))`` (paper, section V-A).

    Parameters
    ----------
    lam : float
        Weight ``lambda >= 0`` of the sensor energy (1e6).
    sensor_term : {'per_sensor', 'sum'}
        ``'per_sensor'``: ``e_s = E_s(r)``, as the equation is written (default);
        ``'sum'``: ``e_s = N E_s(r)``, the energy of all ``N`` sensors (Fig. 2's text).
        Only ``lam * bits * (N if 'sum')`` matters for ``r*``.
    """

    lam: float = 1e6
    sensor_term: str = "per_sensor"

    _choices: ClassVar[dict[str, tuple[str, ...]]] = {"sensor_term": ("per_sensor", "sum")}
    _nonnegative: ClassVar[tuple[str, ...]] = ("lam",)


# --------------------------------------------------------------------------- scenario
@dataclass(frozen=True)
class Scenario:
    """The three parameter sets of a run, as read by :func:`load_scenario`.

    ``extra`` holds tables that the caller allowed through ``extra_tables`` (untouched).
    """

    radio: RadioParams = field(default_factory=RadioParams)
    uav: UavParams = field(default_factory=UavParams)
    cost: CostParams = field(default_factory=CostParams)
    extra: Mapping[str, Any] = field(default_factory=dict)

    _tables: ClassVar[tuple[str, ...]] = ("radio", "uav", "cost")

    def to_dict(self) -> dict[str, Any]:
        """``{'radio': {...}, 'uav': {...}, 'cost': {...}}``, readable by :meth:`from_dict`."""
        return {k: getattr(self, k).to_dict() for k in self._tables}

    def derived(self) -> dict[str, Any]:
        """Derived quantities (``beta0``, ``N0``, ``T_c``, ``r_s*``, ``c``, ``c0``...) to record."""
        return {"radio": self.radio.derived(), "uav": self.uav.derived()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str | Path | None = None,
                  extra_tables: Iterable[str] = ()) -> Scenario:
        """Build from ``{'radio': {...}, 'uav': {...}, 'cost': {...}}`` (each optional).

        Raises
        ------
        InputError
            Unknown table or key, bad value; names the file (``source``) and the key.
        """
        src = None if source is None else str(source)
        allowed = set(extra_tables)
        extra: dict[str, Any] = {}
        for k in data:
            if k not in cls._tables and k not in allowed:
                raise InputError(f"unknown table or key (allowed tables: "
                                 f"{', '.join(sorted(set(cls._tables) | allowed))})",
                                 file=src, field=str(k))
            if k in allowed and k not in cls._tables:
                extra[k] = data[k]
        return cls(radio=RadioParams.from_dict(data.get("radio"), source=source, table="radio"),
                   uav=UavParams.from_dict(data.get("uav"), source=source, table="uav"),
                   cost=CostParams.from_dict(data.get("cost"), source=source, table="cost"),
                   extra=extra)


def load_scenario(path: str | Path, *, extra_tables: Iterable[str] = ()) -> Scenario:
    """Read radio, UAV and cost parameters from a TOML file.

    The file has up to three tables, each optional and each key optional (defaults apply)::

        [radio]
        snr_target_db = 15.0
        bits = 4e5
        [uav]
        model = "rotary"
        c0_mode = "match_emax"
        [cost]
        lam = 1e6
        sensor_term = "sum"

    Parameters
    ----------
    path : str or Path
        TOML file.
    extra_tables : iterable of str
        Other top-level tables to accept; they are returned untouched in ``Scenario.extra``.

    Returns
    -------
    Scenario

    Raises
    ------
    InputError
        Missing or unreadable file, TOML syntax error, unknown table or key, bad value. The
        message names the file and the key (``radio.eta``).
    """
    p = Path(path)
    try:
        with p.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise InputError("no such file", file=str(p)) from None
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror or e}", file=str(p)) from None
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"invalid TOML: {e}", file=str(p)) from None
    except UnicodeDecodeError:
        raise InputError("not a UTF-8 text file (TOML expected)", file=str(p)) from None
    return Scenario.from_dict(data, source=p, extra_tables=extra_tables)


# --------------------------------------------------------------------------- radio equations
def _radio(radio: RadioParams | None) -> RadioParams:
    return RadioParams() if radio is None else radio


def snr(r_m: ArrayLike, radio: RadioParams | None = None, *,
        p_g_w: ArrayLike | None = None) -> np.ndarray | float:
    """Linear SNR at the UAV at slant range ``r`` (E1): ``P_g beta0 r^-eta / N0``.

    Parameters
    ----------
    r_m : array_like
        Slant range(s) in metres (``r = 0`` gives ``inf``).
    radio : RadioParams, optional
        Link parameters (defaults of the note).
    p_g_w : array_like, optional
        Transmit power in W; default the peak power ``P_max``.

    Returns
    -------
    float or ndarray
        Linear SNR, same shape as the broadcast inputs.
    """
    rp = _radio(radio)
    p = rp.p_max_w if p_g_w is None else np.asarray(p_g_w, dtype=float)
    r = np.asarray(r_m, dtype=float)
    with np.errstate(divide="ignore", over="ignore"):
        out = p * rp.gain_at_1m * r ** (-rp.eta) / rp.noise_power_w
    return _ret(np.asarray(out, dtype=float), out)


def spectral_eff(snr_lin: ArrayLike) -> np.ndarray | float:
    """Shannon spectral efficiency ``log2(1 + SNR)`` in bit/s/Hz (E2; the paper's ``C(r)``).

    Parameters
    ----------
    snr_lin : array_like
        Linear SNR (not dB).
    """
    return _ret(np.log2(1.0 + np.asarray(snr_lin, dtype=float)), snr_lin)


def transmit_time(radio: RadioParams | None = None, *, bits: float | None = None) -> float:
    """Upload time ``T_c = B / (W log2(1 + SNR_target))`` in seconds (E3).

    Parameters
    ----------
    radio : RadioParams, optional
        Link parameters; ``bits`` defaults to ``radio.bits``.
    bits : float, optional
        Payload override in bits.
    """
    rp = _radio(radio)
    b = rp.bits if bits is None else float(bits)
    return b / (rp.bandwidth_hz * float(spectral_eff(rp.snr_target)))


def tx_power(r_m: ArrayLike, radio: RadioParams | None = None) -> np.ndarray | float:
    """Transmit power ``P_g(r) = r^eta SNR_target N0 / beta0`` (W) reaching the target at ``r``
    (E4).

    Not clipped at ``P_max``: values above it mean ``r > r_s*``.
    """
    rp = _radio(radio)
    r = np.asarray(r_m, dtype=float)
    return _ret(r ** rp.eta * rp.snr_target * rp.noise_power_w / rp.gain_at_1m, r_m)


def sensor_energy(r_m: ArrayLike, radio: RadioParams | None = None) -> np.ndarray | float:
    """Radiated energy of one sensor per upload, ``E_s(r) = P_g(r) T_c`` (J) (E4).

    Radiated energy only: no power-amplifier efficiency, circuit or receive-window energy.
    """
    rp = _radio(radio)
    return _ret(np.asarray(tx_power(r_m, rp), dtype=float) * transmit_time(rp), r_m)


def r_s_max(radio: RadioParams | None = None) -> float:
    """Largest range the peak power reaches at the target SNR, ``r_s*`` (m) (E5).

    ``r_s* = (P_max beta0 / (SNR_target N0))^(1/eta)``: 8.21 km at 6 dB with the defaults.
    """
    rp = _radio(radio)
    return (rp.p_max_w * rp.gain_at_1m / (rp.snr_target * rp.noise_power_w)) ** (1.0 / rp.eta)


# --------------------------------------------------------------------------- UAV equations
def propulsion_power(v_mps: ArrayLike, uav: UavParams | None = None) -> np.ndarray | float:
    """Rotary-wing propulsion power ``P(V)`` in W (Zeng, Xu & Zhang, IEEE TWC 2019, eq. 12).

    ``P(V) = P0 (1 + 3V^2/U_tip^2) + Pi (sqrt(1 + V^4/(4 v0^4)) - V^2/(2 v0^2))^(1/2)
    + d0 rho s A V^3 / 2``: blade profile, induced and parasite power. With the defaults
    ``P(0) = 168.5 W`` (hover) and ``P(60 km/h) = 148.65 W``.

    Parameters
    ----------
    v_mps : array_like
        Forward speed(s) in m/s.
    uav : UavParams, optional
        Rotor constants (the ``model`` field is ignored here).
    """
    u = UavParams() if uav is None else uav
    k = u.rotor_constants()
    v = np.asarray(v_mps, dtype=float)
    v2 = v * v
    v0 = k["v0_mps"]
    induced = np.sqrt(np.sqrt(1.0 + v2 * v2 / (4.0 * v0 ** 4)) - v2 / (2.0 * v0 ** 2))
    parasite = 0.5 * u.fuselage_drag_ratio * u.air_density_kg_m3 * u.rotor_solidity \
        * u.rotor_disc_area_m2 * v2 * v
    return _ret(k["p0_w"] * (1.0 + 3.0 * v2 / k["u_tip_mps"] ** 2) + k["pi_w"] * induced + parasite,
                v_mps)


def uav_energy(d_m: ArrayLike, uav: UavParams | None = None) -> np.ndarray | float:
    """UAV flight energy ``E_uav(D) = c D - c0`` (J) for a path of length ``D`` metres (E6).

    Not clipped at 0 (a positive ``c0`` makes very short flights negative, as in the model).
    """
    c, c0 = (UavParams() if uav is None else uav).coefficients()
    return _ret(c * np.asarray(d_m, dtype=float) - c0, d_m)


# --------------------------------------------------------------------------- cost
def sensor_term(r_m: ArrayLike, n_sensors: int, radio: RadioParams | None = None,
                cost_params: CostParams | None = None) -> np.ndarray | float:
    """Unweighted sensor energy entering the cost: ``E_s(r)`` or ``N E_s(r)`` (J) (E8).

    This is the ``e_sensors_j`` column of range curves, so ``cost = lam e_sensors + e_uav``.
    """
    cp = CostParams() if cost_params is None else cost_params
    es = np.asarray(sensor_energy(r_m, radio), dtype=float)
    if cp.sensor_term == "sum":
        es = es * int(n_sensors)
    return _ret(es, r_m)


def cost(r_m: ArrayLike, d_m: ArrayLike, n_sensors: int, radio: RadioParams | None = None,
         uav: UavParams | None = None, cost_params: CostParams | None = None
         ) -> np.ndarray | float:
    """Weighted total energy ``C(r) = lam e_s(r) + E_uav(D)`` (J) (E8).

    Parameters
    ----------
    r_m : array_like
        Communication range(s) in metres.
    d_m : array_like
        Path length(s) ``D(r)`` in metres, broadcast against ``r_m``.
    n_sensors : int
        Number of sensors ``N`` (used by ``sensor_term='sum'``).
    radio, uav, cost_params : optional
        Parameter sets (defaults of the note).
    """
    cp = CostParams() if cost_params is None else cost_params
    out = cp.lam * np.asarray(sensor_term(r_m, n_sensors, radio, cp), dtype=float) \
        + np.asarray(uav_energy(d_m, uav), dtype=float)
    return _ret(np.asarray(out, dtype=float), out)
