"""The mission: a plan tied to its deployment, checked, annotated and ready to write.

:meth:`Mission.from_result` takes a :class:`~dronemule.planning.core.result.Result` and the
:class:`~dronemule.mission.deployment.Deployment` it was planned for, re-judges the path
against the deployment's own ranges (a plan made on shrunk ranges, ``--ensure-a1``, is checked
on the true ones), checks geographic plans geodesically on the WGS84 ellipsoid (an
:class:`~dronemule.errors.InfeasibleError` before anything is written), annotates every sensor
with the assumption-A1 upload check, and prices the flight with the UAV model.
:meth:`Mission.to_dict` is ``plan.json`` exactly as ``dronemule plan`` writes it,
:meth:`Mission.write` writes ``plan.json``, ``plan.png``, ``plan.html`` and the chosen
ground-control exports, each file atomically. The command line is argparse around these calls.

Extension points: :attr:`Mission.schedule` (an upload timeline: holds and one window per
sensor; its fields join ``plan.json`` and its holds the energy) and
:attr:`Mission.sorties` (the flights of a mission split to fit the battery; listed
under ``sorties`` in ``plan.json``). Both are empty for a plan under assumption A1.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..energy.model import Scenario, transmit_time
from ..errors import InfeasibleError, InputError
from ..planning.core.problem import Problem
from ..planning.core.result import Result
from .deployment import Deployment

if TYPE_CHECKING:
    from .export.flightplan import FlightPlan
    from .sortie_mission import MissionSortie

__all__ = ["Mission", "UploadModel", "A1Check", "GeodesicCheck", "FIRMWARE",
           "check_exportable"]

#: autopilot names of the ``.plan`` export and their MAV_AUTOPILOT numbers
FIRMWARE = {"ardupilot": 3, "px4": 12, "generic": 0}

#: a sensor may be this much (metres) beyond its ground range on the ellipsoid (the plan is
#: made in a projection whose scale error was taken off the ranges; this is rounding only)
GEODESIC_SLACK_M = 1e-3


@dataclass(frozen=True)
class UploadModel:
    """How long an upload takes and how far the UAV flies meanwhile (assumption A1's check).

    Attributes
    ----------
    speed_mps : float
        Cruise speed ``V`` (also the cruise speed of the exports).
    t_c_s : float
        Upload time ``T_c = B / (W log2(1 + SNR))`` of one sensor.
    data_bits : float
        ``B``, the bits each sensor uploads.
    """

    speed_mps: float
    t_c_s: float
    data_bits: float

    @classmethod
    def from_scenario(cls, scenario: Scenario | None = None, *, speed_mps: float | None = None,
                      data_bits: float | None = None) -> UploadModel:
        """The scenario's radio and UAV (default :class:`Scenario`), with optional overrides."""
        sc = Scenario() if scenario is None else scenario
        bits = sc.radio.bits
        if data_bits is not None:
            if not (math.isfinite(data_bits) and data_bits >= 0):
                raise InputError(f"data_bits must be a finite number >= 0, got {data_bits}",
                                 field="data_bits")
            bits = float(data_bits)     # 0 allowed here (T_c = 0), unlike radio.bits
        speed = sc.uav.speed_mps if speed_mps is None else speed_mps
        if not (math.isfinite(speed) and speed > 0):
            raise InputError(f"speed must be a finite number > 0, got {speed}", field="speed")
        return cls(float(speed), float(transmit_time(sc.radio, bits=bits)), float(bits))

    @property
    def need_m(self) -> float:
        """Distance ``V T_c`` flown during one upload."""
        return self.speed_mps * self.t_c_s

    def a1_problem(self, problem: Problem) -> Problem:
        """The problem to plan on so that every sensor is in range for ``V T_c`` (``--ensure-a1``).

        A point of the path at most ``r - V T_c / 2`` from the sensor lies on two pieces of
        path that each fly at least ``V T_c / 2`` before leaving the region.
        """
        return problem.with_radii(np.maximum(problem.radii - self.need_m / 2, 0.0))

    def to_dict(self) -> dict[str, float]:
        """The ``parameters`` entries of ``plan.json``."""
        return {"speed_mps": self.speed_mps, "t_c_s": self.t_c_s, "data_bits": self.data_bits}


@dataclass(frozen=True)
class A1Check:
    """Assumption A1 for one sensor: path length in range against the length its upload needs."""

    in_range_m: float
    needed_m: float
    ok: bool

    def to_dict(self) -> dict[str, Any]:
        """The sensor's ``a1`` entry of ``plan.json``."""
        return {"in_range_m": self.in_range_m, "needed_m": self.needed_m, "ok": self.ok}


@dataclass(frozen=True)
class GeodesicCheck:
    """Largest excess of a sensor's geodesic distance to the path over its ground range."""

    max_excess_m: float
    ok: bool

    def to_dict(self) -> dict[str, Any]:
        """``geodesic_check`` of ``plan.json``."""
        return {"max_excess_m": self.max_excess_m, "ok": self.ok}


def check_exportable(deployment: Deployment, formats: Sequence[str], *,
                     auto_altitude: bool = False) -> None:
    """Refuse exports a deployment cannot have (InputError): planar input, or altitude 0
    (not yet known with ``auto_altitude``)."""
    if formats and not deployment.geographic:
        raise InputError("--export needs geographic input (GeoJSON, or CSV with lat,lon)",
                         field="export")
    if formats and not auto_altitude and deployment.problem.altitude <= 0:
        raise InputError("--export needs a flight --altitude above 0 m", field="altitude")


def _geodesic(result: Result, dep: Deployment) -> GeodesicCheck:
    """Every sensor within its ground range of the path measured on the WGS84 ellipsoid."""
    from .projection import geodesic_distance_to_path

    path = np.asarray(result.path)
    lat, lon = dep.projection.to_latlon(path[:, 0], path[:, 1])
    d = geodesic_distance_to_path(dep.lat, dep.lon, np.atleast_1d(np.asarray(lat, float)),
                                  np.atleast_1d(np.asarray(lon, float)))
    h = result.problem.dz
    ground = np.sqrt(np.maximum(np.asarray(dep.given_ranges) ** 2 - h * h, 0.0))
    miss = np.flatnonzero(d > ground + GEODESIC_SLACK_M)
    if miss.size:
        i = int(miss[0])
        raise InfeasibleError(f"sensor '{result.problem.ids[i]}' is {d[i]:.3f} m from the path "
                              f"on the ellipsoid, beyond its {ground[i]:.3f} m range")
    return GeodesicCheck(float(np.max(d - ground)) if len(d) else 0.0, True)


@dataclass(frozen=True, eq=False)
class Mission:
    """A checked plan for a deployment, with its upload check, energy and output files.

    Build it with :meth:`from_result`. Attributes
    ----------
    result : Result
        The plan, judged against ``deployment.problem`` (the true ranges).
    deployment : Deployment
        The sensors as read (projection, lat/lon, given ranges).
    upload : UploadModel
        Speed and upload time of the A1 check (and cruise speed of the exports).
    scenario : Scenario
        Radio and UAV model (energy).
    a1 : tuple of A1Check
        Per sensor, in the deployment's order.
    geodesic : GeodesicCheck or None
        Geographic plans only.
    parameters : dict
        What ``plan.json`` records beside the planner's parameters (input, ranges, start,
        end, upload model ...).
    home_amsl_m : float
        Take-off altitude above mean sea level, for the exports.
    firmware : str
        Autopilot named in the ``.plan`` export (``ardupilot``, ``px4`` or ``generic``).
    schedule : optional
        Extension point: an upload timeline (e.g.
        :class:`dronemule.planning.uploads.timeline.Timeline`) with ``holds_s`` (one per vertex of
        ``result.path``: a timeline that inserts hold vertices comes with
        ``result.with_path(timeline.path, ...)``) and ``to_dict(ids)`` giving the ``plan.json``
        fields (``speed_mps``, ``channels``, ``holds_s``, ``schedule``, ``duration_s``);
        ``energy_j`` is added from :meth:`energy_j`. Set it with
        ``mission.replace(schedule=...)``; None under assumption A1.
    sorties : tuple of MissionSortie
        The flights of a split mission (:class:`~dronemule.mission.sortie_mission.MissionSortie`);
        empty for a single flight, whose fields stay at the top level of ``plan.json``.
        With sorties, :attr:`schedule` is their joined timeline and ``result.path`` their
        joined path (:mod:`dronemule.mission.sortie_mission`).
    sortie_totals : dict
        Plan-level fields of a split mission (``n_sorties``, ``energy_j_total``,
        ``makespan_s``, ``bases``, ``budget_j``, ...), written at the top of ``plan.json``.
    sortie_check : dict
        ``budget_j``, ``c_j_per_m``, ``c0_j`` and ``hover_power_w`` of the independent check
        of the sorties (:func:`dronemule.mission.sortie_check.check_sorties`) before writing.
    sortie_plan : SortiePlan, optional
        The planner's :class:`~dronemule.planning.sorties.sortie_search.SortiePlan` of a split
        mission (makespan, sorties by UAV), None for a single flight.
    """

    result: Result
    deployment: Deployment
    upload: UploadModel
    scenario: Scenario
    a1: tuple[A1Check, ...]
    geodesic: GeodesicCheck | None = None
    parameters: Mapping[str, Any] = field(default_factory=dict)
    home_amsl_m: float = 0.0
    firmware: str = "ardupilot"
    schedule: Any = None
    sorties: tuple[MissionSortie, ...] = ()
    sortie_totals: Mapping[str, Any] = field(default_factory=dict)
    sortie_check: Mapping[str, float] = field(default_factory=dict)
    sortie_plan: Any = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_result(cls, result: Result, deployment: Deployment, *,
                    scenario: Scenario | None = None, speed_mps: float | None = None,
                    data_bits: float | None = None, ensure_a1: bool = False,
                    parameters: Mapping[str, Any] | None = None, home_amsl_m: float = 0.0,
                    firmware: str = "ardupilot", check_geodesic: bool = True) -> Mission:
        """Check and annotate a plan for ``deployment``.

        Parameters
        ----------
        result : Result
            A plan for ``deployment.problem`` or for the same sensors with other ranges (it is
            judged against the deployment's ranges).
        scenario, speed_mps, data_bits
            Radio and UAV model of the upload check and the energy (default
            :class:`~dronemule.energy.model.Scenario`), with overrides of the cruise speed
            and the bits per sensor.
        ensure_a1 : bool
            Recorded in ``parameters``: ``result`` was planned on
            ``UploadModel.a1_problem(deployment.problem)``.
        parameters : mapping, optional
            More entries for ``plan.json``'s ``parameters`` (they win over the defaults).
        home_amsl_m, firmware
            For the exports (``.plan`` home altitude and autopilot).
        check_geodesic : bool
            Check geographic plans on the ellipsoid (the range sweep, whose ranges are not the
            deployment's, turns it off).

        Raises
        ------
        InfeasibleError
            The path misses a sensor (never expected from the planners), in the plane or on
            the ellipsoid.
        InputError
            Bad speed, bits, home altitude or firmware.
        """
        if firmware not in FIRMWARE:
            raise InputError(f"unknown firmware {firmware!r} (choose from "
                             f"{', '.join(FIRMWARE)})", field="firmware")
        if not math.isfinite(home_amsl_m):
            raise InputError(f"home altitude must be finite, got {home_amsl_m}",
                             field="home-amsl")
        problem = deployment.problem
        if result.problem is not problem:
            if result.problem.n != problem.n or not np.array_equal(result.problem.centers,
                                                                   problem.centers):
                raise InputError("the result is for other sensors than the deployment",
                                 field="result")
            result = result.for_problem(problem)
        if np.any(result.segment < 0):   # the legs and the zones: verify(), per flight
            bad = problem.ids[int(np.flatnonzero(result.segment < 0)[0])]
            raise InfeasibleError(f"the planned path misses sensor '{bad}'")
        sc = Scenario() if scenario is None else scenario
        upload = UploadModel.from_scenario(sc, speed_mps=speed_mps, data_bits=data_bits)
        from ..energy.upload import a1_check, upload_times

        # each sensor's own upload (its data_bits), the scenario's where it gives none
        t_c = upload_times(deployment.bits(upload.data_bits), sc.radio)
        chk = a1_check(result.path, problem.centers, problem.radii, upload.speed_mps, t_c)
        a1 = tuple(A1Check(float(c["in_range_m"]), float(c["needed_m"]), bool(c["ok"]))
                   for c in chk)
        geo = None
        if deployment.geographic and check_geodesic:
            geo = _geodesic(result, deployment)
        params: dict[str, Any] = {"input": deployment.source, **deployment.inputs,
                                  "ensure_a1": bool(ensure_a1), **upload.to_dict(),
                                  "margin_m": 0.0,
                                  **dict(parameters or {})}
        return cls(result, deployment, upload, sc, a1, geo, params, float(home_amsl_m),
                   firmware)

    def replace(self, **changes: Any) -> Mission:
        """A copy with some fields changed (e.g. ``schedule=...`` once computed)."""
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------ derived values
    @property
    def problem(self) -> Problem:
        """The deployment's problem (true ranges)."""
        return self.deployment.problem

    @property
    def length_m(self) -> float:
        """Length of the flight in the planning plane (metres)."""
        return self.result.length

    @property
    def a1_flagged(self) -> int:
        """Number of sensors in range for less than their upload needs."""
        return sum(not c.ok for c in self.a1)

    @property
    def holds_s(self) -> np.ndarray:
        """Hover time at each path vertex (zeros without a :attr:`schedule`)."""
        if self.schedule is not None:
            return np.asarray(self.schedule.holds_s, float)
        return np.zeros(len(self.result.path))

    @property
    def duration_s(self) -> float:
        """Flight time ``length / V + sum(holds)`` (s); with sorties the makespan, when the
        last UAV lands."""
        if self.sorties:
            return max(s.t_land_s for s in self.sorties)
        return self.length_m / self.upload.speed_mps + float(np.sum(self.holds_s))

    def itinerary(self) -> list[dict[str, Any]]:
        """Per UAV of a split mission: the base it departs from, its sorties in order with
        their bases, take-off and landing times, energy and share of the battery (empty for
        a single flight)."""
        battery = float(self.sortie_totals.get("battery_j") or self.scenario.uav.e_max_j)
        proj = self.deployment.projection if self.deployment.geographic else None

        def base(xy: np.ndarray) -> dict[str, list[float]]:
            d = {"xy": [float(v) for v in xy]}
            if proj is not None:
                a, b = proj.to_latlon(float(xy[0]), float(xy[1]))
                d["latlon"] = [float(a), float(b)]
            return d

        out: dict[int, dict[str, Any]] = {}
        for s in sorted(self.sorties, key=lambda s: (s.uav, s.t_takeoff_s)):
            u = out.setdefault(s.uav, {"uav": s.uav, "base_start": base(s.base_start),
                                       "sorties": []})
            u["sorties"].append({
                "index": s.index, "base_start": base(s.base_start),
                "base_end": base(s.base_end),
                "t_takeoff_s": float(s.t_takeoff_s), "t_land_s": float(s.t_land_s),
                "sensors": len(s.sensors), "energy_j": float(s.energy_j["total"]),
                "battery_share": float(s.energy_j["total"]) / battery})
            u["t_land_s"] = float(s.t_land_s)
        return list(out.values())

    def energy_j(self) -> dict[str, float]:
        """Flight, hover and total energy (J): the UAV model for the length at the cruise speed
        ``upload.speed_mps``, its hover power (``uav.p_hover_w``, default ``P(0)``) for holds."""
        from ..planning.core.costs import mission_energy

        vert = self.vertical()
        if self.sorties:   # the sum of the sorties (c0 counts once per sortie)
            e = [s.energy_j for s in self.sorties]
            f, h = float(sum(x["flight"] for x in e)), float(sum(x["hover"] for x in e))
            out = {"flight": f, "hover": h, "total": f + h}
        else:
            uav = self.scenario.uav
            if uav.speed_mps != self.upload.speed_mps:
                uav = dataclasses.replace(uav, speed_kmh=3.6 * self.upload.speed_mps)
            out = mission_energy(self.length_m, float(np.sum(self.holds_s)), uav,
                                 hover_power_w=self.scenario.uav.hover_power_w)
        if vert is not None:   # on terrain: the take-off climbs and landing descents
            out["vertical"] = float(vert["energy_j"])
            out["total"] = float(out["total"]) + out["vertical"]
        return out

    def vertical(self) -> dict[str, Any] | None:
        """On terrain: the take-off climb and landing descent of every flight, their energy
        and time (``energy_j``, ``seconds``, ``flights``); None on flat ground."""
        t = self.deployment.terrain
        rec = self.parameters.get("terrain")
        if t is None or rec is None:
            return None
        from ..energy.vertical import vertical_cost

        a = float(rec["alt_amsl_m"])
        proj = self.deployment.projection
        legs = [(s.base_start, s.base_end, f"u{s.uav} s{s.index}") for s in self.sorties] or \
            [(self.problem.start, self.problem.end, "flight")]
        flights, e_all, s_all = [], 0.0, 0.0
        for b0, b1, label in legs:
            g = t.ground_at(np.vstack([b0, b1]), proj, "a base")
            up, down = max(0.0, a - float(g[0])), max(0.0, a - float(g[1]))
            e, sec = vertical_cost(self.scenario.uav, up, down)
            flights.append({"flight": label, "climb_m": up, "descent_m": down,
                            "energy_j": float(e), "seconds": float(sec)})
            e_all += float(e)
            s_all += float(sec)
        return {"energy_j": e_all, "seconds": s_all, "flights": flights}

    @property
    def battery_share(self) -> float:
        """Total energy over the battery's usable energy ``E_max``."""
        return self.energy_j()["total"] / float(self.scenario.uav.e_max_j)

    @property
    def margin_m(self) -> float:
        """The position margin the plan was made with (m; 0 for an ideal plan)."""
        return float(self.parameters.get("margin_m", 0.0))

    def depths_m(self) -> np.ndarray:
        """Per sensor, how far inside its horizontal range its upload happens (m): the range
        less the largest UAV-sensor distance during its window (re-simulated from the path,
        holds, speed and windows; each sortie on its own clock), or less the closest approach
        for a plan without a schedule."""
        return self._depths.copy()

    @functools.cached_property
    def _depths(self) -> np.ndarray:
        """:meth:`depths_m`, computed once per mission (plan.json, the check, the report)."""
        from .uploads import path_depths, window_depths

        pr = self.problem
        windows = getattr(self.schedule, "windows", None)
        if windows is None:
            return path_depths(self.result.path, pr.centers, pr.radii)
        if not self.sorties:
            return window_depths(self.result.path, self.holds_s, self.upload.speed_mps,
                                 np.asarray(windows, float), pr.centers, pr.radii)
        where = {str(i): k for k, i in enumerate(pr.ids)}
        out = np.full(pr.n, np.nan)
        for s in self.sorties:
            idx = np.array([where[i] for i in s.sensors], np.int64)
            if idx.size:
                out[idx] = window_depths(s.path, s.holds_s, self.upload.speed_mps, s.windows,
                                         pr.centers[idx], pr.radii[idx])
        return out

    def verify(self, doc: Mapping[str, Any] | None = None) -> None:
        """Re-check the written schedule from ``plan.json`` alone (independent re-simulation).

        Raises
        ------
        TimelineCheckError
            A window out of range, too short, or over the channel limit: a bug, never bad
            input (exit 1, an internal error; nothing is written).
        """
        from ..planning.uploads.timeline_check import TimelineCheckError, check_plan_dict

        d = self.to_dict() if doc is None else doc
        depth = np.array([s.get("depth_m", np.nan) for s in d["sensors"]], float)
        # the ideal plan (margin 0) touches the boundaries: rounding may leave -1e-9 r
        tol = 1e-6 + 1e-9 * self.problem.radii
        shallow = np.flatnonzero(~(depth >= self.margin_m - tol))
        if shallow.size:
            i = int(shallow[0])
            raise TimelineCheckError(f"internal error: sensor '{self.problem.ids[i]}' uploads "
                                     f"{depth[i]:.3f} m inside its range, less than the "
                                     f"{self.margin_m:g} m margin")
        self._verify_airspace()
        if self.schedule is None:
            return
        pr = self.problem
        if self.sorties:   # each sortie on its own path and clock; the top level only joins
            from .sortie_check import check_sorties_or_raise

            check_sorties_or_raise(d, pr.centers, pr.radii, self.schedule.upload_s,
                                   list(pr.ids), **dict(self.sortie_check))
            return
        probs = check_plan_dict(dict(d), pr.centers, pr.radii, self.schedule.upload_s,
                                list(pr.ids))
        if probs:
            more = f" (and {len(probs) - 1} more)" if len(probs) > 1 else ""
            raise TimelineCheckError(f"internal error: the plan's upload schedule fails its "
                                     f"independent check: {probs[0]}{more}")

    @property
    def zone_buffer_m(self) -> float:
        """The distance every leg keeps from the no-fly zones and inside the fence (m)."""
        return float(self.parameters.get("zone_buffer_m", 0.0))

    def _verify_airspace(self) -> None:
        """Every leg of every flight checked against the zones as given, independently of the
        router (shapely): it keeps :attr:`zone_buffer_m` from every zone and stays inside the
        fence (TimelineCheckError, an internal error, otherwise)."""
        zones = self.problem.zones
        if zones is None:
            return
        from ..planning.uploads.timeline_check import TimelineCheckError
        from .airspace import leg_conflicts

        flights = [("the flight", self.result.path)] if not self.sorties else \
            [(f"sortie u{s.uav} s{s.index}", s.path) for s in self.sorties]
        for name, path in flights:
            bad = leg_conflicts(np.asarray(path, float), zones, self.zone_buffer_m)
            if bad:
                more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
                raise TimelineCheckError(f"internal error: {name}: {bad[0]}{more}")

    def served_at(self) -> tuple[np.ndarray, np.ndarray]:
        """Per sensor, where its upload happens and the path vertex it is attributed to:
        the UAV's position in the middle of its window (the hold vertex when it uploads
        while holding); without a schedule, the first point in range and the nearer end of
        that leg. For a split mission the vertex is on the sensor's own sortie's path."""
        at, vertex = self._served
        return at.copy(), vertex.copy()

    @functools.cached_property
    def _served(self) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`served_at`, computed once per mission (plan.json and the exports)."""
        from .export.flightplan import nearer_end
        from .uploads import upload_points

        res, pr = self.result, self.problem
        windows = getattr(self.schedule, "windows", None)
        if windows is None:
            path = np.asarray(res.path, float)
            vertex = np.array([nearer_end(path, int(k), pr.centers[i])
                               for i, k in enumerate(res.segment)], np.int64)
            return np.asarray(res.served_at, float).reshape(-1, 2), vertex
        if not self.sorties:
            return upload_points(res.path, self.holds_s, self.upload.speed_mps,
                                 np.asarray(windows, float))
        where = {str(i): k for k, i in enumerate(pr.ids)}
        pts, vertex = np.zeros((pr.n, 2)), np.zeros(pr.n, np.int64)
        for s in self.sorties:
            idx = np.array([where[i] for i in s.sensors], np.int64)
            if idx.size:
                pts[idx], vertex[idx] = upload_points(s.path, s.holds_s,
                                                      self.upload.speed_mps, s.windows)
        return pts, vertex

    def serves(self) -> tuple[tuple[str, ...], ...]:
        """Sensor ids served at each path point (a single flight): where each upload happens
        (:meth:`served_at`), the attribution of the exports."""
        _, vertex = self.served_at()
        out: list[list[str]] = [[] for _ in range(len(self.result.path))]
        for i, v in enumerate(vertex):
            out[int(v)].append(self.problem.ids[i])
        return tuple(tuple(v) for v in out)

    # ------------------------------------------------------------------ plan.json
    def to_dict(self) -> dict[str, Any]:
        """``plan.json``, exactly as ``dronemule plan`` writes it (the README lists the fields)."""
        res, dep = self.result, self.deployment
        doc = res.to_dict()
        doc["parameters"].update(self.parameters)
        at, vertex = self.served_at()
        own = {i: (s.uav, s.index) for s in self.sorties for i in s.sensors}
        for s, a, v in zip(doc["sensors"], at, vertex):   # where the upload happens
            if s["served_at"] is not None:
                s["served_at"] = [float(a[0]), float(a[1])]
                s["waypoint"] = int(v)         # of the sortie's path with sorties
                if str(s["id"]) in own:
                    s["sortie"] = {"uav": own[str(s["id"])][0], "index": own[str(s["id"])][1]}
        if dep.geographic:
            proj = dep.projection
            doc["crs"] = proj.crs
            path = np.asarray(res.path)
            lat, lon = proj.to_latlon(path[:, 0], path[:, 1])
            doc["path_latlon"] = [[float(a), float(b)] for a, b in zip(np.atleast_1d(lat),
                                                                       np.atleast_1d(lon))]
            slat, slon = proj.to_latlon(res.problem.start[0], res.problem.start[1])
            elat, elon = proj.to_latlon(res.problem.end[0], res.problem.end[1])
            doc["start_latlon"] = [float(slat), float(slon)]
            doc["end_latlon"] = [float(elat), float(elon)]
            for i, s in enumerate(doc["sensors"]):
                s["lat"], s["lon"] = float(dep.lat[i]), float(dep.lon[i])  # type: ignore[index]
                s["range_m"] = float(dep.given_ranges[i])  # type: ignore[index]
                s["planning_range_m"] = float(res.problem.ranges[i])
                if s["served_at"] is not None:
                    a, b = proj.to_latlon(*s["served_at"])
                    s["served_at_latlon"] = [float(a), float(b)]
        for s, chk, dm in zip(doc["sensors"], self.a1, self.depths_m()):
            s["a1"] = chk.to_dict()
            s["depth_m"] = float(dm)
        doc["a1_flagged"] = int(self.a1_flagged)
        doc["interrupted"] = bool(res.interrupted)   # Ctrl-C: the best plan found so far
        if self.geodesic is not None:
            doc["geodesic_check"] = self.geodesic.to_dict()
        if self.schedule is not None:
            doc.update(self.schedule.to_dict(list(self.problem.ids)))
            doc["energy_j"] = self.energy_j()
        if dep.airspace is not None:
            doc["airspace"] = dep.airspace.to_dict(self.zone_buffer_m)
        terrain = doc["parameters"].pop("terrain", None)
        if terrain is not None and dep.terrain is not None:
            a = float(terrain["alt_amsl_m"])
            doc["terrain"] = {**terrain, "vertical": self.vertical()}
            doc["home_amsl_m"] = float(dep.terrain.home_amsl_m)
            doc["alt_amsl_m"] = [a] * len(doc["path"])
            for s, g in zip(doc["sensors"], dep.terrain.ground_amsl_m):
                s["ground_amsl_m"] = float(g)
                s["dz_m"] = float(a - g - dep.terrain.sensor_height_m)
        if self.sorties:
            doc.update(self.sortie_totals)
            doc["duration_s"] = self.duration_s    # the makespan, not the flights' sum
            doc["itinerary"] = self.itinerary()
            doc["sorties"] = [s.to_dict() for s in self.sorties]
            if "terrain" in doc:
                for sd in doc["sorties"]:
                    sd["alt_amsl_m"] = [doc["terrain"]["alt_amsl_m"]] * len(sd["path"])
        if "terrain" in doc and "duration_s" in doc:
            doc["duration_total_s"] = self.duration_total_s()
        return doc

    def duration_total_s(self) -> float:
        """:attr:`duration_s` with the take-off climbs and landing descents (on terrain; the
        schedule's clock starts at the cruise altitude): with sorties, the UAV that lands
        last with its sorties' vertical seconds added one after the other."""
        vert = self.vertical()
        if vert is None:
            return self.duration_s
        if not self.sorties:
            return self.duration_s + float(vert["seconds"])
        by_label = {f["flight"]: float(f["seconds"]) for f in vert["flights"]}
        ends = []
        for u in {s.uav for s in self.sorties}:
            mine = [s for s in self.sorties if s.uav == u]
            ends.append(max(s.t_land_s for s in mine)
                        + sum(by_label[f"u{s.uav} s{s.index}"] for s in mine))
        return float(max(ends))

    # ------------------------------------------------------------------ files
    def _plot_schedule(self) -> dict[str, Any]:
        """Holds and upload start times for ``plan.png`` (none under assumption A1)."""
        if self.schedule is None:
            return {}
        return {"holds_s": self.holds_s,
                "upload_start_s": np.asarray(self.schedule.windows, float)[:, 0]}

    def _flight_plan(self, path: np.ndarray, holds: np.ndarray | None, idx: np.ndarray,
                     vertex: np.ndarray, windows: Mapping[str, tuple[float, float, int]],
                     closed: bool, bases: np.ndarray | None = None) -> FlightPlan:
        """The :class:`~dronemule.mission.export.flightplan.FlightPlan` of one flight: ``path``
        with its ``holds``, the sensors ``idx`` (deployment indices) served at the path
        vertices ``vertex`` (where their uploads happen), their windows."""
        from .export.flightplan import FlightPlan, FlightPlanSensor

        check_exportable(self.deployment, ["export"])
        dep, pr = self.deployment, self.problem
        proj = dep.projection
        path = np.asarray(path, float)
        lat, lon = proj.to_latlon(path[:, 0], path[:, 1])
        c = pr.centers
        sensors = tuple(FlightPlanSensor(str(pr.ids[i]), float(c[i, 0]), float(c[i, 1]),
                                         float(dep.lat[i]), float(dep.lon[i]),  # type: ignore[index]
                                         float(dep.given_ranges[i]))  # type: ignore[index]
                        for i in idx)
        serves: list[list[str]] = [[] for _ in range(len(path))]
        for i, v in zip(idx, vertex):
            serves[int(v)].append(str(pr.ids[i]))
        method = str(self.result.method)
        no_fly, fence = self._areas()
        ends = [path[0]] if closed or np.allclose(path[0], path[-1]) else [path[0], path[-1]]
        if bases is not None:   # a split mission: a rally point at every base
            ends = list(np.asarray(bases, float).reshape(-1, 2))
        rl = [proj.to_latlon(float(q[0]), float(q[1])) for q in ends]
        rally = tuple((float(a), float(b)) for a, b in rl) if dep.airspace is not None else ()
        tk = self._terrain_kw(path)
        return FlightPlan(path[:, 0], path[:, 1], np.atleast_1d(np.asarray(lat, float)),
                          np.atleast_1d(np.asarray(lon, float)),
                          tuple(tuple(v) for v in serves), sensors,
                          altitude_m=tk.pop("altitude_m", pr.altitude),
                          home_amsl_m=tk.pop("home_amsl_m", self.home_amsl_m),
                          cruise_speed_mps=self.upload.speed_mps, closed=closed,
                          crs=str(getattr(proj, "crs", "")), name=f"dronemule {method}",
                          method=method, firmware_type=FIRMWARE[self.firmware],
                          holds_s=None if holds is None else np.asarray(holds, float),
                          windows=windows, accept_radius_m=self.margin_m,
                          no_fly=no_fly, fence=fence, rally=rally, **tk)

    def _terrain_kw(self, path: np.ndarray) -> dict[str, Any]:
        """The altitude frame, and on terrain the AMSL altitude of every point and the
        landing point's ground, for a flight's FlightPlan."""
        frame = str(self.parameters.get("options", {}).get("alt_frame", "relative"))
        t, rec = self.deployment.terrain, self.parameters.get("terrain")
        if t is None or rec is None:
            return {"alt_frame": frame}
        ends = np.asarray(path, float)[[0, -1]]
        g = t.ground_at(ends, self.deployment.projection, "a take-off or landing point")
        home = float(t.home_amsl_m) if np.allclose(ends[0], self.problem.start) else float(g[0])
        a = float(rec["alt_amsl_m"])
        return {"alt_frame": frame, "alt_amsl_m": np.full(len(path), a),
                "land_amsl_m": float(g[1]), "home_amsl_m": home, "altitude_m": a - home}

    def _areas(self) -> tuple[tuple[Any, ...], Any]:
        """The no-fly areas and the fence as the exports write them (WGS84, as given)."""
        air = self.deployment.airspace
        if air is None or not air.geographic:
            return (), None
        from .export.flightplan import FlightPlanArea

        def area(a: Any) -> Any:
            r = np.asarray(a.ring, float)
            return FlightPlanArea(a.name, r[:, 1].copy(), r[:, 0].copy())

        return (tuple(area(a) for a in air.no_fly),
                None if air.fence is None else area(air.fence))

    def plane_areas(self) -> dict[str, Any]:
        """``no_fly`` (rings) and ``fence`` in the planning plane, for ``plan.png``."""
        z = self.problem.zones
        if z is None:
            return {}
        return {"no_fly": [np.asarray(p, float) for p in z.polygons], "fence": z.fence}

    def flight_plan(self) -> FlightPlan:
        """The :class:`~dronemule.mission.export.flightplan.FlightPlan` of a single flight,
        what the exporters write."""
        res, pr = self.result, self.problem
        windows: dict[str, tuple[float, float, int]] = {}
        holds = None
        if self.schedule is not None:
            holds = self.holds_s
            w, ch = np.asarray(self.schedule.windows, float), self.schedule.channel
            windows = {str(pr.ids[i]): (float(w[i, 0]), float(w[i, 1]), int(ch[i]))
                       for i in range(pr.n)}
        _, vertex = self.served_at()
        return self._flight_plan(res.path, holds, np.arange(pr.n), vertex, windows,
                                 bool(pr.closed))

    def sortie_flight_plans(self) -> list[tuple[int, int, FlightPlan]]:
        """``(uav, index, FlightPlan)`` of every sortie (1-based), each base to base with its
        own sensors served where their uploads happen on its own path."""
        pr = self.problem
        where = {str(i): k for k, i in enumerate(pr.ids)}
        _, vertex = self.served_at()
        out = []
        for s in self.sorties:
            idx = np.array([where[i] for i in s.sensors], np.int64)
            windows = {i: (float(w[0]), float(w[1]), int(c))
                       for i, w, c in zip(s.sensors, s.windows, s.channel)}
            bases = None if self.sortie_plan is None else np.asarray(self.sortie_plan.bases)
            out.append((s.uav, s.index, self._flight_plan(s.path, s.holds_s, idx, vertex[idx],
                                                          windows, s.closed, bases)))
        return out

    def write(self, out_dir: str | Path, formats: str | Iterable[str] = (), *,
              title: str | None = None, html: bool = True,
              html_title: str | None = None) -> list[Path]:
        """Write ``plan.json``, ``plan.png``, the exports ``formats`` and ``plan.html``.

        Parameters
        ----------
        out_dir : path
            Folder (created if missing).
        formats : str or list of str
            Ground-control exports beside ``plan.json`` (``plan``, ``waypoints``, ``kml``,
            ``geojson``, ``csv`` or ``all``; geographic input only). Default none.
        title : str, optional
            Title of ``plan.png`` (default: method, length, sensors).
        html : bool
            Also write the interactive map ``plan.html``.
        html_title : str, optional
            Title of ``plan.html``.

        Returns
        -------
        list of Path
            ``plan.json``, ``plan.png``, the exports in ``formats`` order, then ``plan.html``.
            Every file is written atomically (temporary file, then rename); the exports are
            all rendered before the first is written, and a plan with a :attr:`schedule` is
            verified first (:meth:`verify`).
        """
        from ..io.atomic import atomic_write_json
        from ..plotting.plan_figure import plot_plan
        from .export import export_all, parse_export_list

        names = parse_export_list(formats) if formats else []
        check_exportable(self.deployment, names)
        out = Path(out_dir)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"cannot create the output folder: {exc.strerror}",
                             file=str(out), field="output") from None
        doc = self.to_dict()
        self.verify(doc)
        exports: list[Path] = []
        plot_kw = {**self._plot_schedule(), **self.plane_areas()}
        terrain = doc.get("terrain")
        if terrain and terrain.get("profiles"):
            plot_kw["profile"] = [{**p, "min_clearance_m": terrain["min_clearance_m"]}
                                  for p in terrain["profiles"]]
        if self.sorties:
            if "upload_start_s" in plot_kw:   # colour by mission time (take-off + window)
                at = {i: s.t_takeoff_s + float(w[0]) for s in self.sorties
                      for i, w in zip(s.sensors, s.windows)}
                plot_kw["upload_start_s"] = np.array([at.get(str(i), np.nan)
                                                      for i in self.problem.ids], float)
            plot_kw.update(sorties=[(s.uav, s.path) for s in self.sorties],
                           bases=np.asarray(doc.get("bases") or [], float).reshape(-1, 2))
            if names:
                from .export.sortie_files import export_sorties

                exports = export_sorties(self.sortie_flight_plans(), out, names)
        elif names:
            exports = export_all(self.flight_plan(), out, names, stem="plan")
        written = [atomic_write_json(out / "plan.json", doc),
                   plot_plan(self.result, out / "plan.png", title=title,
                             geographic=self.deployment.geographic, **plot_kw)]
        written += exports
        if html:
            from ..plotting.html import write_plan_html

            written.append(write_plan_html(doc, out / "plan.html", title=html_title))
        return written
