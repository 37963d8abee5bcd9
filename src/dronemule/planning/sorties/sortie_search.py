"""Plans that fit the battery: sorties with returns to base, for one UAV or a fleet.

:func:`plan_sorties` takes a :class:`~dronemule.planning.core.problem.Problem`, the bases where a
UAV may take off, land and swap its battery, the energy a sortie may use (``E_max (1 -
reserve)``), the upload time of every sensor and the fleet, and returns a :class:`SortiePlan`:
sorties that each start and end at a base, each within the budget by its own energy (flight
``c D - c0`` plus hover ``P_hover sum(holds)``, ``shared/reference/mission-timeline.md``),
with every sensor's upload window inside exactly one sortie.

Algorithm
---------
0. *Reachability* (before any search): a sensor needs at least
   ``c (2 d + 2 x) - c0 + P_hover max(0, T - 2 x / V)`` joules, with ``d`` the distance from
   the nearest base to its disk and ``x = min(rho, V T / 2)`` how far the UAV flies into the disk
   when flying is cheaper than hovering (``c V < P_hover``; else ``x = 0``). That is what the
   one-sensor sortie ``base -> point at depth x -> base`` uses, so a sensor passing the test can
   always be collected alone; one failing it raises :class:`~dronemule.errors.InfeasibleError`.
1. *One flight when it fits.* The single best tour (``solve(problem, "best")``, or the caller's
   plan) with its upload holds; if its energy is within the budget it is the plan, unchanged.
2. *Split.* Otherwise the tour is a giant tour, split optimally into a chain of sorties by
   dynamic programming (:mod:`dronemule.planning.sorties.split`, Prins' split with the bases as a
   state): least number of sorties, then least energy; or, for ``objective="time"``, the least
   makespan the M UAVs reach (binary search over a makespan bound). Each sortie is then
   evaluated with the exact collection points of its own sub-sequence
   (:func:`~dronemule.planning.flight.points_exact.solve_points`, base to base), and adjacent
   sorties are merged or trade boundary sensors while that lowers the objective.
   A second start, when PyVRP is installed and N <= 2,500, is a distance-limited VRP on
   disk-aware distances (:mod:`dronemule.planning.sorties.vrpstart`; the limit is tightened
   until the routes fit): its routes as sorties (one base, or at least one UAV per base), and
   the routes flown one after the other as a giant tour for the same split. Each start gets a
   share of the time; the best plan by the objective wins.
3. *Re-optimisation.* Every sortie is re-planned as its own close-enough tour from its start
   base to its end base (``solve(sub_problem, "best")``, warm-started with its order; in
   parallel on local processes, or on a Dask cluster), kept when it is better.
4. *Iterate.* The sorties, flown one after the other, form a new giant tour (a sensor first
   reached by another sortie now belongs there); 2-3 are repeated while the objective improves.
5. *Upload schedule and check.* Each sortie's holds and windows come from ``holds_fn``
   (default :func:`dronemule.planning.uploads.timeline.schedule`); a sortie whose scheduled energy
   exceeds the budget hands a boundary sensor to a neighbour or is split. The UAVs get their
   sorties by :func:`dronemule.planning.sorties.fleet.assign` (least makespan).

With uploads, sorties are planned with each disk shrunk to ``sqrt(rho^2 - (V T / 2)^2)``, so
that a path touching the shrunk disk crosses the real one on a chord long enough for the
upload: flying costs less than hovering with both UAV models, and the schedule adds holds only
where windows collide.

Cost: the split DPs are O(N cap B^2) (``cap`` sensors a sortie at most, B bases), the local
moves and re-optimisations are bounded by the time limit, and the final schedules get a
reserve of the limit that grows with N, so 10,000 sensors plan within the limit plus ~10%.

Model of the fleet: a UAV swaps its battery where it landed (``swap_s``) and leaves from there
(no ferry flights); its first sortie may leave from any base. The chain of sorties of step 2
connects (each sortie leaves from the base where the previous one landed), so any contiguous
piece of it is a valid UAV schedule.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...errors import InfeasibleError, InputError
from ..core.costs import UavModel
from ..core.geometry import cumulative_length, polyline_length
from ..core.problem import Problem
from ..core.result import Result
from ..core.served import first_service, in_range_lengths, prune_waypoints, simplify_path
from ..core.stop import (
    Budget,
    StoppingCriterion,
    criterion_of,
)
from ..flight.points_exact import solve_points
from . import fleet as _fleet
from . import split as _split

__all__ = ["Sortie", "SortiePlan", "BoundSortie", "plan_sorties", "check_reachable",
           "planning_radii", "required_energy", "OBJECTIVES"]

OBJECTIVES = ("energy", "time")
VRP_SHARE = 0.4
"""Share of the search time the VRP start gets (up to three PyVRP runs) when it is used."""
LIGHT_MARGIN = 2e-3
"""Share of the budget kept free when a sortie's hold is only estimated (fewer repairs)."""
SCHEDULE_S_PER_SENSOR = 1.5e-3
"""Time kept for the final schedules and repairs, per sensor (s; at least 10% of the limit)."""
CHORD_MARGIN = 1e-6
ROUND_SHARE = 0.5
"""Share of the hold resolution each sensor with a hold is expected to add when rounded up."""
"""Relative margin on the chord length the shrunk disks leave for an upload (rounding)."""


# --------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class Sortie:
    """One flight from a base to a base, with its upload holds and windows.

    Attributes
    ----------
    sensors : array of int
        Problem indices of the sensors collected, in the order of their windows.
    base_start, base_end : int
        Indices into :attr:`SortiePlan.bases`.
    path : array (P, 2)
        The flight, ``path[0]`` the start base and ``path[-1]`` the end base.
    holds_s : array (P,)
        Hover time at each vertex (s).
    windows : array (n, 2)
        Upload window of each sensor of :attr:`sensors` (s from this sortie's take-off).
    channel : array (n,) of int
        Receiver channel of each window.
    length_m, duration_s : float
        Flown distance and ``length / V + sum(holds)``.
    energy_j : dict
        ``flight``, ``hover`` and ``total`` (J).
    uav, index : int
        UAV (0-based) and position among that UAV's sorties (0-based).
    t_takeoff_s : float
        Take-off time from the mission's start (s).
    """

    sensors: np.ndarray
    base_start: int
    base_end: int
    path: np.ndarray
    holds_s: np.ndarray
    windows: np.ndarray
    channel: np.ndarray
    length_m: float
    duration_s: float
    energy_j: dict[str, float]
    uav: int = 0
    index: int = 0
    t_takeoff_s: float = 0.0

    def to_dict(self, ids: Sequence[str], bases: np.ndarray) -> dict[str, Any]:
        """The sortie as an element of plan.json's ``sorties`` (1-based ``uav`` and ``index``,
        as in the export names ``plan_u1_s1``)."""
        return {
            "uav": int(self.uav) + 1, "index": int(self.index) + 1,
            "base_start": [float(v) for v in bases[self.base_start]],
            "base_end": [float(v) for v in bases[self.base_end]],
            "path": [[float(x), float(y)] for x, y in self.path],
            "holds_s": [float(h) for h in self.holds_s],
            "schedule": [{"id": str(ids[int(n)]), "t_start_s": float(w[0]),
                          "t_end_s": float(w[1]), "channel": int(ch)}
                         for n, w, ch in zip(self.sensors, self.windows, self.channel)],
            "sensors": [str(ids[int(n)]) for n in self.sensors],
            "length_m": float(self.length_m), "duration_s": float(self.duration_s),
            "energy_j": {k: float(v) for k, v in self.energy_j.items()},
            "t_takeoff_s": float(self.t_takeoff_s),
        }


@dataclass(frozen=True, eq=False)
class SortiePlan:
    """Sorties of one or more UAVs that together collect every sensor.

    Attributes
    ----------
    sorties : tuple of Sortie
        Ordered by UAV, then by take-off.
    bases : array (B, 2)
        Places to take off from and land at (the start / end of a single plan that fits are
        among them).
    budget_j : float
        Energy a sortie may use.
    uavs : int
        Size of the fleet.
    swap_s : float
        Battery swap time between two sorties of a UAV.
    objective : str
        ``energy`` or ``time``.
    single : bool
        True when the single best tour fits the budget and is the plan, unchanged.
    stats : dict
        ``e_single_j`` (energy of the single best tour), ``sorties_ref`` (``ceil(e_single /
        budget)``), rounds, times.
    """

    sorties: tuple[Sortie, ...]
    bases: np.ndarray
    budget_j: float
    uavs: int
    swap_s: float
    objective: str
    single: bool
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def n_sorties(self) -> int:
        """Number of sorties."""
        return len(self.sorties)

    @property
    def total_energy_j(self) -> float:
        """Energy of all sorties (J)."""
        return float(sum(s.energy_j["total"] for s in self.sorties))

    @property
    def makespan_s(self) -> float:
        """Time at which the last UAV lands (s from the mission's start)."""
        return float(max((s.t_takeoff_s + s.duration_s for s in self.sorties), default=0.0))

    def bind(self, ids: Sequence[str]) -> tuple[BoundSortie, ...]:
        """The sorties with the sensor ids and bases attached, each with a no-argument
        ``to_dict()`` (what :attr:`dronemule.mission.mission.Mission.sorties` expects)."""
        return tuple(BoundSortie(s, tuple(ids), self.bases) for s in self.sorties)

    def totals(self) -> dict[str, Any]:
        """The plan-level fields of :meth:`to_dict` without the ``sorties`` list."""
        d = self.to_dict(())
        d.pop("sorties")
        return d

    def to_dict(self, ids: Sequence[str]) -> dict[str, Any]:
        """plan.json's ``sorties`` list and the totals.

        Parameters
        ----------
        ids : sequence of str
            Sensor identifiers (the problem's ``ids``).
        """
        return {
            "sorties": [s.to_dict(ids, self.bases) for s in self.sorties] if len(ids) else [],
            "n_sorties": self.n_sorties,
            "n_uavs": int(self.uavs),
            "uavs_used": len({s.uav for s in self.sorties}),
            "energy_j_total": self.total_energy_j,
            "makespan_s": self.makespan_s,
            "budget_j": float(self.budget_j),
            "bases": [[float(x), float(y)] for x, y in self.bases],
            "swap_s": float(self.swap_s),
            "objective": self.objective,
            "single_sortie": bool(self.single),
            "reference": {"e_single_j": float(self.stats.get("e_single_j", math.nan)),
                          "sorties_ref": int(self.stats.get("sorties_ref", 0))},
        }


@dataclass(frozen=True, eq=False)
class BoundSortie:
    """A :class:`Sortie` with what its ``to_dict`` needs (sensor ids and the bases)."""

    sortie: Sortie
    ids: tuple[str, ...]
    bases: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """The element of plan.json's ``sorties`` (see :meth:`Sortie.to_dict`)."""
        return self.sortie.to_dict(self.ids, self.bases)


# --------------------------------------------------------------------------- model
@dataclass
class _Cand:
    """A sortie under construction: its sensors, bases, path and (estimated) energy."""

    idx: np.ndarray
    bs: int
    be: int
    path: np.ndarray
    length: float
    hold: float
    energy: float
    duration: float
    tl: Any = None           # the schedule (holds_fn's result) once computed


def default_holds(path, centers, radii, upload_s, speed_mps, channels):
    """The upload schedule of :mod:`dronemule.planning.uploads.timeline` (path, holds, windows)."""
    from ..uploads.timeline import schedule

    return schedule(path, centers, radii, upload_s, speed_mps, channels)


class _Model:
    """Energy, evaluation and construction of sorties for one problem."""

    def __init__(self, problem: Problem, bases: np.ndarray, budget: float, uav: UavModel,
                 upload: np.ndarray, speed: float, channels: int, p_hover: float,
                 holds_fn: Callable, shrink: bool) -> None:
        self.problem = problem
        self.c = problem.centers
        self.r = problem.radii
        self.T = upload
        self.V = speed
        self.K = channels
        self.bases = bases
        self.budget = budget
        self.cj, self.c0 = uav.coefficients()
        self.ph = p_hover
        self.holds_fn = holds_fn
        # no-fly zones: every sortie flies through its service points with routed legs
        self.router = None if problem.zones is None else problem.zones.router
        self.step = 0.0            # the hold resolution of the autopilot (s; 0: exact holds)
        half = 0.5 * self.V * self.T * (1.0 + CHORD_MARGIN)
        self.rp = planning_radii(self.r, self.T, self.V) if shrink else self.r.copy()
        # depth a one-sensor sortie flies into the disk (flying cheaper than hovering)
        self.x = np.minimum(self.r, half) if self.cj * self.V < self.ph else np.zeros_like(self.r)

    # ------------------------------------------------------------------ energy
    def energy(self, length: float, hold: float) -> float:
        """Flight plus hover energy (J)."""
        return self.cj * length - self.c0 + self.ph * hold

    def single_costs(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Energy and duration of the one-sensor sortie of each sensor between every pair of
        bases, ``(n, B, B)`` (the round trip ``b -> depth x -> b`` reaches it exactly)."""
        c, r, x, t = self.c[idx], self.r[idx], self.x[idx], self.T[idx]
        dist = np.hypot(c[:, None, 0] - self.bases[None, :, 0],
                        c[:, None, 1] - self.bases[None, :, 1])
        d = np.maximum(0.0, dist - r[:, None])
        fly = d[:, :, None] + d[:, None, :] + 2.0 * x[:, None, None]
        hold = self.rounded(np.maximum(0.0, t - 2.0 * x / self.V))[:, None, None]
        return self.cj * fly - self.c0 + self.ph * hold, fly / self.V + hold

    def rounded(self, hold: np.ndarray) -> np.ndarray:
        """Holds rounded up to the autopilot's resolution (one hold vertex each)."""
        if self.step <= 0:
            return hold
        return np.ceil(hold / self.step - 1e-9).clip(min=0.0) * self.step

    def check_reachable(self, ids: Sequence[str]) -> None:
        """Raise :class:`InfeasibleError` naming the first sensor no sortie can collect."""
        n = len(self.c)
        if n == 0:
            return
        bad = []
        for lo in range(0, n, 4096):
            idx = np.arange(lo, min(n, lo + 4096))
            e, _ = self.single_costs(idx)
            need = np.min(np.diagonal(e, axis1=1, axis2=2), axis=1)
            for j in np.flatnonzero(need > self.budget):
                bad.append((int(idx[j]), float(need[j])))
        if bad:
            k, need_k = bad[0]
            more = f" (and {len(bad) - 1} more sensors)" if len(bad) > 1 else ""
            # how near a base must be: the round trip's flight 2 c d fits what the budget
            # leaves after the upload (an estimate; the hover part depends on the depth)
            d_now = float(np.min(np.hypot(*(self.bases - self.c[k]).T)) - self.r[k])
            spare = self.budget - (need_k - 2 * self.cj * max(d_now, 0.0))
            reach = max(0.0, spare / (2 * self.cj)) if self.cj > 0 else float("inf")
            raise InfeasibleError(
                f"sensor {ids[k]} needs {need_k:.0f} J for a round trip from the nearest base "
                f"with its upload, more than the budget of {self.budget:.0f} J per sortie"
                f"{more}; to reach it: a base within about {reach:,.0f} m of its range (the "
                f"nearest is {max(d_now, 0.0):,.0f} m away), or a usable battery of at least "
                f"{need_k:.0f} J (a larger --battery-j or a smaller --reserve)")

    # ------------------------------------------------------------------ sorties
    def hold_estimate(self, path: np.ndarray, idx: np.ndarray) -> float:
        """Hold seconds a path needs, estimated as the sum of the sensors' deficits (time in
        range shorter than the upload) over the channels (a lower bound for one channel)."""
        t = self.T[idx]
        if not np.any(t > 0):
            return 0.0
        inr = in_range_lengths(path, self.c[idx], self.r[idx])
        deficit = np.maximum(0.0, t - inr / self.V)
        # each sensor short of its upload adds a hold the autopilot rounds up (on average by
        # half its resolution)
        return (float(np.sum(deficit)) + ROUND_SHARE * self.step
                * int(np.count_nonzero(deficit > 0))) / self.K

    def make(self, idx: np.ndarray, bs: int, be: int, path: np.ndarray) -> _Cand:
        """A candidate with the estimated hold of ``path`` (with zones: ``path`` through its
        service points, every leg routed around them)."""
        if self.router is not None:
            path = self.routed(path, idx)
        length = polyline_length(path)
        hold = self.hold_estimate(path, idx)
        return _Cand(np.asarray(idx, np.int64), int(bs), int(be), path, length, hold,
                     self.energy(length, hold), length / self.V + hold)

    def routed(self, path: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """``path`` as the flight through its service points of the sensors ``idx`` (planning
        radii, else real: points of the free disks, so outside every zone) with every leg
        routed around the zones."""
        from ..flight.zoned import route_visits, visits_of

        p = np.asarray(path, float)
        idx = np.asarray(idx, np.int64)
        _, at = visits_of(p, self.c[idx], self.rp[idx], fallback=self.r[idx])
        return route_visits(self.router, p[0], at, p[-1])

    def service(self, path: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Where ``path`` first serves each of ``idx`` (segment, point): on the planning
        radii, else on the real ones."""
        seg, at = first_service(path, self.c[idx], self.rp[idx])
        miss = seg < 0
        if np.any(miss):
            s2, a2 = first_service(path, self.c[idx][miss], self.r[idx][miss])
            seg[miss], at[miss] = s2, a2
        if np.any(seg < 0):
            raise RuntimeError("a sortie path misses one of its sensors")  # pragma: no cover
        return seg, at

    def points(self, idx: np.ndarray, bs: int, be: int) -> _Cand:
        """The sortie through the sensors ``idx`` in this order with exact collection points."""
        a, b = self.bases[bs], self.bases[be]
        if len(idx) == 1:
            return self.single(int(idx[0]), bs, be)
        pts, _ = solve_points(a, b, self.c[idx], self.rp[idx])
        path = simplify_path(np.vstack([a[None, :], pts, b[None, :]]))
        path = prune_waypoints(path, self.c[idx], self.rp[idx])
        return self.make(idx, bs, be, path)

    def ferry(self, bs: int, be: int) -> _Cand:
        """A flight from base ``bs`` to base ``be`` that collects nothing (it moves the UAV to
        where the next sortie can reach its sensor)."""
        path = np.vstack([self.bases[bs][None, :], self.bases[be][None, :]])
        return self.make(np.zeros(0, np.int64), bs, be, path)

    def single(self, n: int, bs: int, be: int) -> _Cand:
        """The cheaper of the exact-points and the fly-into-the-disk one-sensor sortie."""
        a, b = self.bases[bs], self.bases[be]
        idx = np.array([n], np.int64)
        pts, _ = solve_points(a, b, self.c[idx], self.rp[idx])
        p1 = simplify_path(np.vstack([a[None, :], pts, b[None, :]]))
        m = 0.5 * (a + b) - self.c[n]
        nm = math.hypot(*m)
        u = m / nm if nm > 0 else np.array([1.0, 0.0])
        deep = self.c[n] + max(0.0, float(self.r[n] - self.x[n])) * u
        if nm <= self.r[n] - self.x[n]:
            deep = 0.5 * (a + b)        # the bases' midpoint is deep enough already
        p2 = np.vstack([a[None, :], deep[None, :], b[None, :]])
        c1, c2 = self.make(idx, bs, be, p1), self.make(idx, bs, be, p2)
        return c1 if c1.energy <= c2.energy else c2

    def order_on(self, path: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """``idx`` sorted by where ``path`` first serves each (planning radii, else real)."""
        seg, at = self.service(path, np.asarray(idx, np.int64))
        s = _arc_of(path, seg, at)
        return np.asarray(idx)[np.lexsort((np.arange(len(idx)), s))]

    def schedule(self, cand: _Cand) -> _Cand:
        """The candidate with the holds and windows of ``holds_fn`` and its true energy."""
        idx = cand.idx
        tl = self.holds_fn(cand.path, self.c[idx], self.r[idx], self.T[idx], self.V, self.K)
        path = np.asarray(tl.path, float)
        hold = float(np.sum(tl.holds_s))
        length = polyline_length(path)
        return _Cand(idx, cand.bs, cand.be, path, length, hold, self.energy(length, hold),
                     length / self.V + hold, tl)


def planning_radii(radii: np.ndarray, upload_s: float | np.ndarray, speed_mps: float
                   ) -> np.ndarray:
    """Disk radii to plan on so that touching a disk crosses the real one on a chord that
    carries the upload: ``sqrt(rho^2 - (V T / 2)^2)`` (0 when the disk is too small)."""
    r = np.asarray(radii, float)
    half = 0.5 * float(speed_mps) * np.broadcast_to(np.asarray(upload_s, float), r.shape) \
        * (1.0 + CHORD_MARGIN)
    return np.where(half > 0, np.sqrt(np.maximum(r * r - half * half, 0.0)), r)


def _arc_of(path: np.ndarray, seg: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Arc length along ``path`` of the points ``at`` lying on segments ``seg``."""
    p = np.asarray(path, float)
    cum = cumulative_length(p) if len(p) else np.zeros(1)
    seg = np.minimum(seg, len(p) - 1)
    return cum[seg] + np.hypot(*(at - p[seg]).T)


def required_energy(problem: Problem, bases: np.ndarray, uav: UavModel,
                    upload_s: float | np.ndarray | None = None, *,
                    hover_power_w: float | None = None) -> np.ndarray:
    """Least energy of a one-sensor sortie for each sensor (J; the reachability test).

    Parameters
    ----------
    problem : Problem
        Sensors and radii.
    bases : array (B, 2)
        Places to take off from and land at.
    uav : UavModel
        UAV model (flight ``c D - c0``; speed ``V``).
    upload_s : float or array, optional
        Upload time of each sensor (s); default 0.
    hover_power_w : float, optional
        Hover power; default ``uav.hover_power_w``.
    """
    u = uav
    ph = float(u.hover_power_w if hover_power_w is None else hover_power_w)
    t = np.broadcast_to(np.asarray(0.0 if upload_s is None else upload_s, float),
                        (problem.n,)).copy()
    m = _Model(problem, np.asarray(bases, float).reshape(-1, 2), math.inf, u, t, u.speed_mps,
               1, ph, default_holds, True)
    e, _ = m.single_costs(np.arange(problem.n))
    return np.min(np.diagonal(e, axis1=1, axis2=2), axis=1) if problem.n else np.zeros(0)


def check_reachable(problem: Problem, budget_j: float, bases: np.ndarray | None = None, *,
                    uav: UavModel, upload_s: float | np.ndarray | None = None,
                    hover_power_w: float | None = None) -> None:
    """Raise :class:`InfeasibleError` (one line: the sensor, the energy it needs, the budget)
    when a sensor cannot be collected by any sortie; the test :func:`plan_sorties` makes
    first, for callers that plan the single tour before calling it.

    Parameters are those of :func:`plan_sorties` (``bases`` default: the start, and the end
    of an open problem).
    """
    u = uav
    ph = float(u.hover_power_w if hover_power_w is None else hover_power_w)
    t = np.broadcast_to(np.asarray(0.0 if upload_s is None else upload_s, float),
                        (problem.n,)).copy()
    m = _Model(problem, _default_bases(problem, bases), float(budget_j), u, t, u.speed_mps, 1,
               ph, default_holds, True)
    m.check_reachable(problem.ids)


def _default_bases(problem: Problem, bases: np.ndarray | None) -> np.ndarray:
    if bases is None:
        bl = [problem.start] + ([problem.end] if not problem.closed and
                                not np.allclose(problem.end, problem.start) else [])
        return np.array(bl, float)
    b = np.asarray(bases, float)
    if b.ndim != 2 or b.shape[1] != 2 or len(b) == 0 or not np.all(np.isfinite(b)):
        raise InputError("bases must be a non-empty list of finite points (x, y)",
                         field="bases")
    return b


# --------------------------------------------------------------------------- re-optimisation
def _default_solve(problem: Problem, *, stop: StoppingCriterion, seed: int,
                   warm: Result | None = None) -> Result:
    from ..flight.solve import solve

    return solve(problem, "best", stop=stop, seed=seed, warm=warm, tsp_backend="greedy")


def _reopt_task(payload: tuple) -> np.ndarray:
    """Re-plan one sortie as its own close-enough tour; returns the path (picklable)."""
    centers, radii, a, b, warm_path, seconds, iterations, seed, solve_fn = payload
    sub = Problem.from_points(centers, radii, start=a, end=b)
    warm = Result.from_path("exact", sub, warm_path, np.arange(len(centers)))
    fn = _default_solve if solve_fn is None else solve_fn
    res = fn(sub, stop=criterion_of(seconds, iterations), seed=seed, warm=warm)
    return np.asarray(res.path, float)


# --------------------------------------------------------------------------- the planner
class _Planner:
    def __init__(self, model: _Model, *, objective: str, uavs: int, swap_s: float, cap: int,
                 seed: int, solve_fn: Callable | None, workers: int, client: Any,
                 deadline: float, max_iterations: int | None, timed: bool,
                 improve: bool) -> None:
        self.m = model
        self.objective = objective
        self.uavs = uavs
        self.swap = swap_s
        self.cap = cap
        self.seed = seed
        self.solve_fn = solve_fn
        self.workers = workers
        self.client = client
        self.deadline = deadline
        self.max_iterations = max_iterations
        self.timed = timed
        self.improve = improve
        self.n = len(model.c)

    def left(self) -> float:
        return self.deadline - time.perf_counter() if self.timed else math.inf

    # ------------------------------------------------------------------ keys
    def key(self, cands: list[_Cand], chunks: list[int] | None = None) -> tuple:
        e = float(sum(c.energy for c in cands))
        if self.objective == "energy":
            return (len(cands), e)
        groups = _fleet.assign([c.duration for c in cands], [c.bs for c in cands],
                               [c.be for c in cands], self.uavs, self.swap, chunks)
        return (float(_fleet.loads(groups, np.array([c.duration for c in cands]),
                                   self.swap).max()), e)

    # ------------------------------------------------------------------ split
    def split(self, path: np.ndarray) -> tuple[list[_Cand], list[int]]:
        """DP split of the giant tour ``path``; sorties with exact points."""
        m = self.m
        allidx = np.arange(self.n)
        order = m.order_on(path, allidx)
        seg, at = first_service(path, m.c[order], m.rp[order])
        miss = seg < 0
        if np.any(miss):
            s2, a2 = first_service(path, m.c[order][miss], m.r[order][miss])
            seg[miss], at[miss] = s2, a2
        s = _arc_of(path, seg, at)
        s = np.maximum.accumulate(s)
        if np.any(m.T > 0):
            inr = in_range_lengths(path, m.c[order], m.r[order])
            deficit = np.maximum(0.0, m.T[order] - inr / m.V)
            hv = (deficit + ROUND_SHARE * m.step * (deficit > 0)) / m.K
            ex = (m.T[order] - deficit) / m.K   # the last sensor may lose its exit chord
        else:
            hv = ex = np.zeros(self.n)
        se, st = m.single_costs(order)
        inp = _split.SplitInput(at, s, hv, ex, m.bases, m.cj, m.c0, m.ph, m.V, m.budget, se, st,
                                self.cap)
        sp = _split.split_energy(inp)
        if self.objective == "time" and self.uavs > 1:
            t_hi = sum(_split.sortie_estimate(inp, k, l, bs, be)[1]
                       for k, l, bs, be, _ in sp) + self.swap * (len(sp) - 1)
            _, sp_t = _split.min_makespan_split(inp, self.uavs, self.swap, t_hi * (1 + 1e-9))
            if sp_t:
                sp = sp_t
        cands = [m.points(order[k:l + 1], bs, be) for k, l, bs, be, _ in sp]
        return cands, [ch for *_, ch in sp]

    # ------------------------------------------------------------------ local moves
    def _ok(self, c: _Cand) -> bool:
        """Within the budget: exactly once scheduled, with :data:`LIGHT_MARGIN` on estimates
        (the schedule may need a little more hold than the estimate)."""
        if c.tl is not None or not np.any(self.m.T[c.idx] > 0):
            return c.energy <= self.m.budget
        return c.energy <= self.m.budget * (1.0 - LIGHT_MARGIN)

    def local(self, cands: list[_Cand], chunks: list[int] | None = None
              ) -> tuple[list[_Cand], list[int] | None]:
        """Merge adjacent sorties (energy objective) and move boundary sensors while it pays.

        For ``objective="time"`` the UAVs keep the assignment they have at the start (their
        sorties in ``chunks``, else :func:`fleet.assign`), and a move must lower (makespan, sum
        of squared UAV loads) under it; the assignment is returned with the sorties."""
        m = self.m
        cands = list(cands)
        if self.objective == "energy":
            j = 0
            while j + 1 < len(cands) and self.left() > 0:
                a, b = cands[j], cands[j + 1]
                if a.be != b.bs:        # not consecutive in a chain (e.g. two depots' routes)
                    j += 1
                    continue
                merged = m.points(np.concatenate([a.idx, b.idx]), a.bs, b.be)
                if self._ok(merged):
                    cands[j:j + 2] = [merged]
                else:
                    j += 1
            chunks = None
        else:
            groups = _fleet.assign([c.duration for c in cands], [c.bs for c in cands],
                                   [c.be for c in cands], self.uavs, self.swap, chunks)
            chunks = [0] * len(cands)
            for u, g in enumerate(groups):
                for x in g:
                    chunks[x] = u
        for _ in range(2):
            changed = False
            for j in range(len(cands) - 1):
                if self.left() <= 0:
                    return cands, chunks
                a, b = cands[j], cands[j + 1]
                if a.be != b.bs:
                    continue
                if chunks is not None:
                    ld = np.zeros(self.uavs)
                    cnt = np.zeros(self.uavs)
                    for x, c in enumerate(cands):
                        ld[chunks[x]] += c.duration
                        cnt[chunks[x]] += 1
                    ld += self.swap * np.maximum(cnt - 1, 0)
                best = None
                best_key: tuple[float, ...]
                if chunks is not None:
                    best_key = (float(ld.max()), float(np.sum(ld * ld)), a.energy + b.energy)
                else:
                    best_key = (a.energy + b.energy,)
                for w in (1, 2, 3, -1, -2, -3):
                    if w > 0 and len(a.idx) > w:        # a's last w sensors to b
                        ia, ib = a.idx[:-w], np.concatenate([a.idx[-w:], b.idx])
                    elif w < 0 and len(b.idx) > -w:     # b's first -w sensors to a
                        ia, ib = np.concatenate([a.idx, b.idx[:-w]]), b.idx[-w:]
                    else:
                        continue
                    na, nb = m.points(ia, a.bs, a.be), m.points(ib, b.bs, b.be)
                    if not (self._ok(na) and self._ok(nb)):
                        continue
                    if chunks is not None:
                        l2 = ld.copy()
                        l2[chunks[j]] += na.duration - a.duration
                        l2[chunks[j + 1]] += nb.duration - b.duration
                        k2: tuple[float, ...] = (float(l2.max()), float(np.sum(l2 * l2)),
                                                 na.energy + nb.energy)
                        better = k2[0] < best_key[0] - 1e-9 or (
                            k2[0] <= best_key[0] + 1e-9 and (k2[1], k2[2]) < best_key[1:])
                    else:
                        k2 = (na.energy + nb.energy,)
                        better = k2[0] < best_key[0] - 1e-6
                    if better:
                        best, best_key = (na, nb), k2
                if best is not None:
                    cands[j], cands[j + 1] = best
                    changed = True
            if not changed:
                break
        return cands, chunks

    # ------------------------------------------------------------------ re-optimisation
    def reopt(self, cands: list[_Cand], seconds: float | None) -> list[_Cand]:
        """Re-plan every sortie with more than two sensors as its own tour; keep the better."""
        m = self.m
        todo = [j for j, c in enumerate(cands) if len(c.idx) >= 3]
        if not todo:
            return cands
        sizes = np.array([len(cands[j].idx) for j in todo], float)
        share = sizes / sizes.sum()
        par = self.workers if (self.client is None and len(todo) >= 2 * self.workers
                               and self.workers > 1) else 1
        payloads = []
        for j, f in zip(todo, share):
            c = cands[j]
            secs = None if seconds is None else max(0.05, seconds * f * (par if self.client is
                                                                         None else 1))
            its = None if self.max_iterations is None else max(20, int(self.max_iterations * f))
            payloads.append((m.c[c.idx], m.rp[c.idx], m.bases[c.bs], m.bases[c.be], c.path,
                             secs, its, self.seed + j, self.solve_fn))
        if self.client is not None:
            paths = self.client.gather(self.client.map(_reopt_task, payloads, pure=False))
        elif par > 1:
            with ProcessPoolExecutor(max_workers=par) as ex:
                paths = list(ex.map(_reopt_task, payloads))
        else:
            paths = [_reopt_task(p) for p in payloads]
        out = list(cands)
        for j, p in zip(todo, paths):
            c = cands[j]
            if not (np.allclose(p[0], m.bases[c.bs]) and np.allclose(p[-1], m.bases[c.be])):
                continue
            p = np.asarray(p, float).copy()
            p[0], p[-1] = m.bases[c.bs], m.bases[c.be]
            try:
                idx = m.order_on(p, c.idx)
            except RuntimeError:
                continue
            nc = m.make(idx, c.bs, c.be, p)
            better = (nc.duration < c.duration - 1e-9) if self.objective == "time" \
                else (nc.energy < c.energy - 1e-6)
            if self._ok(nc) and better:
                out[j] = nc
        return out

    # ------------------------------------------------------------------ schedule and repair
    def finalise(self, cands: list[_Cand], heavy: bool = True) -> list[_Cand]:
        """Schedule every sortie; hand boundary sensors on or split where the budget breaks.

        With ``heavy=False`` the same repair runs on the estimated holds (no schedule)."""
        m = self.m
        sch = m.schedule if heavy else (lambda c: c)
        out = [sch(c) for c in cands]
        j = 0
        guard = 0
        while j < len(out):
            guard += 1
            if guard > 20 * self.n + 100:  # pragma: no cover - defensive
                raise RuntimeError("sortie repair does not converge")
            c = out[j]
            if self._ok(c):
                j += 1
                continue
            fixed = False
            # hand the last sensor to the next sortie, or the first to the previous one
            if j + 1 < len(out) and len(c.idx) > 1 and c.be == out[j + 1].bs:
                na = sch(m.points(c.idx[:-1], c.bs, c.be))
                nb = sch(m.points(np.concatenate([c.idx[-1:], out[j + 1].idx]),
                                         out[j + 1].bs, out[j + 1].be))
                if self._ok(na) and self._ok(nb):
                    out[j], out[j + 1] = na, nb
                    fixed = True
            if not fixed and j > 0 and len(c.idx) > 1 and out[j - 1].be == c.bs:
                na = sch(m.points(c.idx[1:], c.bs, c.be))
                nb = sch(m.points(np.concatenate([out[j - 1].idx, c.idx[:1]]),
                                         out[j - 1].bs, out[j - 1].be))
                if self._ok(na) and self._ok(nb):
                    out[j - 1], out[j] = nb, na
                    fixed = True
            if not fixed and len(c.idx) == 1:
                j = self._place_single(out, j, sch)
                continue
            if not fixed:
                out[j:j + 1] = self._split_exact(c, sch)
            # re-check from j (the current sortie may still be over)
        return out

    def _place_single(self, out: list[_Cand], j: int, sch: Callable) -> int:
        """Collect the one sensor of the over-budget sortie ``out[j]`` another way, keeping
        the chain of bases: from its start base to any base (the next sortie then leaves from
        there), merged into the previous or the next sortie, or after the previous sortie
        re-planned to end at another base. The option with the fewest sorties, then the least
        energy, wins; returns where the repair goes on. InfeasibleError when none fits."""
        m = self.m
        c = out[j]
        n = int(c.idx[0])
        nb = len(m.bases)
        last = j == len(out) - 1
        prev = out[j - 1] if j > 0 else None
        nxt = None if last else out[j + 1]
        opts: list[tuple[int, float, int, list[_Cand], int]] = []   # (sorties, J, at, new, cut)

        def add(at: int, new: list[_Cand], cut: int) -> None:
            if all(self._ok(x) for x in new):
                opts.append((len(out) - cut + len(new), float(sum(x.energy for x in new)),
                             at, new, cut))

        # the previous sortie re-planned to end at base a (or, first of the chain, leave from
        # any base), the sensor alone from a to b, the next sortie re-planned to leave from b
        starts: dict[int, list[_Cand]] = {c.bs: []}
        for a in range(nb):
            if a == c.bs:
                continue
            if prev is None:
                starts[a] = []
            else:
                pe = sch(m.points(prev.idx, prev.bs, a))
                if self._ok(pe):
                    starts[a] = [pe]
        ends: dict[int, list[_Cand] | None] = {}
        for b in range(nb):
            if b == c.be or last:
                ends[b] = []
            else:
                assert nxt is not None
                ne = sch(m.points(nxt.idx, b, nxt.be))
                ends[b] = [ne] if self._ok(ne) else None
        for a, before in starts.items():
            for b, after in ends.items():
                if after is None:
                    continue
                alone = sch(m.single(n, a, b))
                if self._ok(alone):
                    add(j - len(before), before + [alone] + after,
                        1 + len(before) + len(after))
        if prev is not None:          # into the previous sortie, which then ends where c did
            add(j - 1, [sch(m.points(np.concatenate([prev.idx, c.idx]), prev.bs, c.be))], 2)
        if nxt is not None:           # into the next sortie, which then leaves from c's base
            add(j, [sch(m.points(np.concatenate([c.idx, nxt.idx]), c.bs, nxt.be))], 2)
        if not opts:
            # last: ferry flights (no sensor) between bases, each within the budget, move the
            # UAV from c's base to a base the sensor can be reached from, and from where it
            # lands to where the chain goes on (the next sortie as it is, or re-planned to
            # leave from the ferries' last base)
            hops = self._ferries(sch)
            for a in range(nb):
                first = hops[c.bs][a]
                if first is None:
                    continue
                for b in range(nb):
                    alone = sch(m.single(n, a, b))
                    if not self._ok(alone):
                        continue
                    for x in range(nb):
                        hop = hops[b][x]
                        goes_on = ends[x]
                        if hop is None or goes_on is None:
                            continue
                        add(j, first + [alone] + hop + goes_on, 1 + len(goes_on))
        if not opts:
            raise InfeasibleError(self._unreachable(n, c.bs))
        _, _, at, new, cut = min(opts, key=lambda o: (o[0], o[1]))
        out[at:at + cut] = new
        return max(at, 0)

    def _ferries(self, sch: Callable) -> list[list[list[_Cand] | None]]:
        """For each pair of bases (u, v), the ferry flights (no sensor, each within the budget)
        that take a UAV from u to v in the fewest hops, then the least energy ([] for u = v,
        None when no chain of them does)."""
        m = self.m
        nb = len(m.bases)
        leg = [[sch(m.ferry(u, v)) if u != v else None for v in range(nb)] for u in range(nb)]
        best: list[list[list[_Cand] | None]] = [[[] if u == v else None for v in range(nb)]
                                                for u in range(nb)]

        def cost(p: list[_Cand] | None) -> tuple[float, float]:
            return (math.inf, math.inf) if p is None else \
                (float(len(p)), float(sum(x.energy for x in p)))

        for u in range(nb):
            for v in range(nb):
                x = leg[u][v]
                if x is not None and self._ok(x):
                    best[u][v] = [x]
        for w in range(nb):           # Floyd-Warshall on (hops, energy)
            for u in range(nb):
                for v in range(nb):
                    a, b = best[u][w], best[w][v]
                    if a is not None and b is not None and cost(a + b) < cost(best[u][v]):
                        best[u][v] = a + b
        return best

    def _unreachable(self, n: int, base: int) -> str:
        """Why sensor ``n`` fits no sortie of the chain, and what would make it fit."""
        m = self.m
        need = min(m.single(n, b, b).energy for b in range(len(m.bases)))
        return (f"sensor {m.problem.ids[n]} fits no sortie of the chain from base {base}: its "
                f"cheapest round trip from a base needs {need:,.0f} J of the {m.budget:,.0f} J "
                f"budget per sortie with the bases given; add a base nearer to it, or give a "
                f"larger battery or a smaller reserve")

    def _split_exact(self, c: _Cand, sch: Callable) -> list[_Cand]:
        """Split an over-budget sortie into scheduled pieces that fit (longest prefix first)."""
        m = self.m
        if len(c.idx) == 1:   # over budget: finalise places it (_place_single)
            return [sch(m.single(int(c.idx[0]), c.bs, c.be))]
        lo, hi = 1, len(c.idx) - 1           # the prefix length that fits, by bisection
        best = None
        while lo <= hi:
            mid = (lo + hi) // 2
            pre = min((m.points(c.idx[:mid], c.bs, b) for b in range(len(m.bases))),
                      key=lambda x: x.energy)
            pre = sch(pre)
            if self._ok(pre):
                best, lo = pre, mid + 1
            else:
                hi = mid - 1
        if best is None:
            best = sch(m.single(int(c.idx[0]), c.bs, c.bs))
        rest = sch(m.points(c.idx[len(best.idx):], best.be, c.be))
        return [best] + ([rest] if self._ok(rest) else self._split_exact(rest, sch))


def _chain_routes(model: _Model, pl: _Planner, routes: list[_Cand]) -> list[_Cand] | None:
    """Closed routes at several bases made one chain: the bases visited in nearest-neighbour
    order, and at each change the route of the current base that costs least to end at the
    next base instead (within the budget) flown last. None when no route can make a change."""
    by: dict[Any, list[Any]] = {}
    for c in routes:
        by.setdefault(c.bs, []).append(c)
    order = [routes[0].bs]
    left = set(by) - {order[0]}
    while left:
        cur = model.bases[order[-1]]
        nxt = min(left, key=lambda q: (float(np.hypot(*(model.bases[q] - cur))), q))
        order.append(nxt)
        left.discard(nxt)
    out: list[_Cand] = []
    for a, nb in zip(order, order[1:] + [None]):
        group = list(by[a])
        if nb is not None:
            best, bi, best_fit = None, -1, False
            for i, c in enumerate(group):
                moved = model.points(c.idx, a, nb)
                fit = pl._ok(moved)
                if best is None or (fit, c.energy - moved.energy) \
                        > (best_fit, group[bi].energy - best.energy):
                    best, bi, best_fit = moved, i, fit
            assert best is not None
            tail = [best] if best_fit else pl._split_exact(best, lambda x: x)
            group = group[:bi] + group[bi + 1:] + tail
        out += group
    return out


def _tour_of(cands: list[_Cand]) -> np.ndarray:
    """The sorties flown one after the other, as a giant tour for the next split."""
    return simplify_path(np.vstack([c.path for c in cands]))


# --------------------------------------------------------------------------- public entry
def plan_sorties(problem: Problem, *, budget_j: float, bases: np.ndarray | None = None,
                 uav: UavModel, upload_s: float | np.ndarray | None = None,
                 speed_mps: float | None = None, channels: int = 1, uavs: int = 1,
                 swap_s: float = 300.0, objective: str = "energy",
                 stop: StoppingCriterion | None = None,
                 seed: int = 0, solve_fn: Callable | None = None, single: Result | None = None,
                 holds_fn: Callable | None = None, hover_power_w: float | None = None,
                 hold_step_s: float = 0.0,
                 workers: int | None = None, client: Any = None, max_rounds: int = 4,
                 cap: int = 4096, shrink: bool = True, improve: bool = True,
                 vrp: bool | None = None) -> SortiePlan:
    """Split a mission into battery-feasible sorties from bases, for one or M UAVs.

    Parameters
    ----------
    problem : Problem
        Sensors, radii, start and end (the single plan flies start -> end).
    budget_j : float
        Energy one sortie may use, ``E_max (1 - reserve)`` (J).
    bases : array (B, 2), optional
        Places to take off from, land at and swap batteries; default the start (and the end
        of an open problem).
    uav : UavModel
        UAV model: flight energy ``c D - c0`` of each sortie (the c0 counts once per sortie).
    upload_s : float or array (N,), optional
        Upload time ``T_n`` of each sensor (s); default 0 (the paper's A1: no holds).
    speed_mps : float, optional
        Cruise speed ``V``; default the UAV model's.
    channels : int
        Receiver channels ``K``.
    uavs : int
        Number of UAVs M.
    swap_s : float
        Battery swap time between two sorties of a UAV (s).
    objective : {'energy', 'time'}
        Least (number of sorties, total energy), or least (makespan, total energy).
    stop : StoppingCriterion, optional
        The budget of the whole split (default :func:`~dronemule.planning.core.stop.default_stop`):
        its clock counts for all the searches together, its :class:`MaxIterations` for each
        search; with an iteration budget alone the plan is deterministic for a seed.
    seed : int
        Seed of the searches.
    solve_fn : callable, optional
        ``solve_fn(problem, stop=..., seed=..., warm=...) -> Result`` used for the giant tour
        and every sortie's re-optimisation (default ``solve(..., "best")``); must be picklable
        to run on processes.
    single : Result, optional
        The caller's single plan for ``problem`` (kept unchanged when it fits; the giant tour
        otherwise). Default: planned here.
    holds_fn : callable, optional
        ``holds_fn(path, centers, radii, upload_s, speed_mps, channels)`` returning an object
        with ``path``, ``holds_s``, ``windows``, ``channel`` (default
        :func:`dronemule.planning.uploads.timeline.schedule`).
    hold_step_s : float
        Resolution the autopilot keeps holds at (``holds_fn`` rounds up to it): the estimates
        of the search add :data:`ROUND_SHARE` of it per sensor with a hold, so sorties are
        packed with the rounded holds in mind (0: exact holds).
    hover_power_w : float, optional
        Hover power; default ``uav.hover_power_w``.
    workers : int, optional
        Local processes for the re-optimisation (default: the CPU count, used when there are
        at least twice as many sorties and 20 s or more to spend).
    client : dask.distributed.Client, optional
        Run the re-optimisations on this Dask cluster instead.
    max_rounds : int
        Most split + re-optimisation rounds.
    cap : int
        Most sensors in one sortie in the split DP (bounds it to O(N cap)).
    shrink : bool
        Plan on disks shrunk so that a crossing carries the upload (see the module notes).
    vrp : bool, optional
        Also start from PyVRP's distance-limited VRP on disk-aware distances
        (:mod:`dronemule.planning.sorties.vrpstart`; default: when PyVRP is installed and
        N <= 2,500).
    improve : bool
        False gives the plain optimal split of the single tour (exact points per sortie, no
        local moves, no re-optimisation, one round): the benchmark's baseline.

    Returns
    -------
    SortiePlan

    Raises
    ------
    InputError
        Bad arguments (budget <= 0, uavs < 1, unknown objective, bad bases).
    InfeasibleError
        A sensor that no sortie can collect within the budget (checked before any search).
    """
    t0 = time.perf_counter()
    if objective not in OBJECTIVES:
        raise InputError(f"unknown objective {objective!r} (choose from energy, time)",
                         field="objective")
    if not (isinstance(budget_j, (int, float, np.floating)) and math.isfinite(budget_j)
            and budget_j > 0):
        raise InputError(f"battery budget must be > 0, got {budget_j}", field="battery_j")
    if isinstance(uavs, bool) or int(uavs) != uavs or uavs < 1:
        raise InputError(f"uavs must be an integer >= 1, got {uavs}", field="uavs")
    if not (math.isfinite(swap_s) and swap_s >= 0):
        raise InputError(f"swap time must be >= 0, got {swap_s}", field="swap_s")
    if isinstance(channels, bool) or int(channels) != channels or channels < 1:
        raise InputError(f"channels must be an integer >= 1, got {channels}", field="channels")
    u = uav
    v = u.speed_mps if speed_mps is None else float(speed_mps)
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"speed must be > 0, got {speed_mps}", field="speed")
    b = _default_bases(problem, bases)
    t = np.broadcast_to(np.asarray(0.0 if upload_s is None else upload_s, float),
                        (problem.n,)).copy()
    if not np.all(np.isfinite(t)) or np.any(t < 0):
        raise InputError("upload times must be finite and >= 0", field="upload_s")
    ph = float(u.hover_power_w if hover_power_w is None else hover_power_w)
    model = _Model(problem, b, float(budget_j), u, t, v, int(channels), ph,
                   default_holds if holds_fn is None else holds_fn, shrink)
    model.step = max(0.0, float(hold_step_s))
    model.check_reachable(problem.ids)

    budget = Budget.of(stop)
    max_iterations = budget.iterations
    timed = budget.deadline is not None
    tl_total = budget.seconds_left() if timed else math.inf
    deadline = t0 + tl_total
    nw = int(workers) if workers is not None else (os.cpu_count() or 1)
    stats: dict[str, Any] = {"rounds": 0}

    # 1. the single best tour, and whether it fits
    plan_problem = problem if np.array_equal(model.rp, model.r) else \
        Problem(problem.centers, model.rp, problem.start, problem.end, closed=problem.closed,
                altitude=0.0, ids=problem.ids, zones=problem.zones)
    if single is None:
        fn = _giant_solve if solve_fn is None else solve_fn
        secs = 0.4 * tl_total if timed else None
        single = fn(plan_problem, stop=criterion_of(secs, max_iterations), seed=seed, warm=None)
    spath = np.asarray(single.path, float)
    one = model.make(np.arange(problem.n), 0, 0, spath)
    # the estimated hold is a lower bound: a tour already over the budget skips the schedule
    # (slow on very large tours), and E_single is then flight + estimated hover
    if one.energy <= budget_j or problem.n <= 2000:
        one = model.schedule(one)
    stats["e_single_j"] = one.energy
    stats["e_single_scheduled"] = one.tl is not None
    stats["sorties_ref"] = int(math.ceil(one.energy / budget_j))
    stats["seconds_single"] = time.perf_counter() - t0
    if one.energy <= budget_j:
        bb = b
        ends = []
        for pt in (spath[0], spath[-1]):
            hit = [i for i, x in enumerate(bb) if np.allclose(x, pt, rtol=0, atol=1e-9)]
            if hit:
                ends.append(hit[0])
            else:
                bb = np.vstack([bb, pt[None, :]])
                ends.append(len(bb) - 1)
        one.bs, one.be = ends
        order = np.lexsort((np.arange(problem.n), one.tl.windows[:, 0])) if problem.n else \
            np.zeros(0, np.int64)
        s = _sortie_of(one, order, 0, 0, 0.0, model)
        return SortiePlan((s,), bb, float(budget_j), int(uavs), float(swap_s), objective, True,
                          stats)

    # 2-4. split, local moves, re-optimisation, rounds; from the single tour and a VRP start
    pl = _Planner(model, objective=objective, uavs=int(uavs), swap_s=float(swap_s),
                  cap=int(cap), seed=seed, solve_fn=solve_fn, workers=nw, client=client,
                  deadline=deadline - min(0.4 * tl_total, max(0.1 * tl_total,
                                                               SCHEDULE_S_PER_SENSOR * problem.n))
                  if timed else math.inf,
                  max_iterations=max_iterations, timed=timed, improve=improve)
    best, best_key, best_chunks = None, None, None

    def improve_cands(cands: list[_Cand], chunks: list[int] | None
                      ) -> tuple[list[_Cand], list[int] | None]:
        cands, chunks = pl.local(cands, chunks)
        secs = max(0.0, 0.5 * pl.left()) if timed else None
        if secs is None or secs > 0.2:
            big = (secs is not None and secs >= 20.0) or (secs is None and problem.n >= 2000)
            pl.workers = nw if (workers is not None or big) else 1
            cands = pl.reopt(cands, secs)
        return cands, chunks

    def flyable(cands: list[_Cand], chunks: list[int] | None) -> bool:
        """The fleet can fly these sorties without ferry flights (one chain per UAV)."""
        try:
            _fleet.assign([c.duration for c in cands], [c.bs for c in cands],
                          [c.be for c in cands], int(uavs), float(swap_s),
                          chunks if len(chunks or []) == len(cands) else None)
        except ValueError:
            return False
        return True

    starts: list[tuple[str, Any]] = [("tour", spath)]
    use_vrp = improve and (vrp if vrp is not None else True)
    if timed and VRP_SHARE * pl.left() < 1.0:   # PyVRP runs at least 0.5 s an attempt
        use_vrp = False
    if use_vrp:
        from . import vrpstart

        vrp_total = VRP_SHARE * max(0.0, pl.left()) if timed else None
        its = None if timed else max(300, 5 * int(max_iterations or 0))
        scale, vc, vkey = 1.0, None, None
        for share in (0.5, 0.3, 0.2):  # tighten the distance limit until the routes fit
            secs = None if vrp_total is None else share * vrp_total
            routes = vrpstart.vrp_routes(model.c, model.rp, model.T, b, model.cj, model.c0,
                                         ph, float(budget_j), secs, its, seed,
                                         limit_scale=scale)
            if not routes:
                break
            routes.sort(key=lambda rb: (rb[1], math.atan2(*(model.c[rb[0]].mean(axis=0)
                                                            - b[rb[1]])[::-1])))
            raw = [model.points(idx, bb, bb) for idx, bb in routes]
            ratio = max(c.energy for c in raw) / float(budget_j)
            try:
                fixed = pl.finalise(raw, heavy=False)
            except InfeasibleError:   # a route at a base its sensor is too far from: this
                scale /= max(ratio, 1.0 + 1e-3)   # start is skipped, the tour's remains
                continue
            k = (len(fixed), sum(c.energy for c in fixed))
            if vkey is None or k < vkey:
                vc, vkey = fixed, k
            if ratio <= 1.0:
                break
            scale /= ratio
        if vc:
            stats["vrp_routes"] = len(vc)
            if len(b) == 1 or int(uavs) >= len({c.bs for c in vc}):  # a UAV per base
                starts.append(("vrp", vc))
            else:
                chained = _chain_routes(model, pl, vc)
                if chained is not None:
                    starts.append(("vrp", chained))
            starts.append(("vrp-tour", _tour_of(vc)))
    rounds = 1 if not improve else max(1, int(max_rounds))
    for si, (kind, start) in enumerate(starts):
        if timed:
            share = max(0.0, pl.left()) / (len(starts) - si)
            end_of_start = time.perf_counter() + share
            saved_deadline = pl.deadline
            pl.deadline = min(saved_deadline, end_of_start)
        if kind == "vrp" and flyable(start, None):   # else routes the fleet cannot fly
            cands, chunks = improve_cands(start, None)   # without ferries: the start is skipped
            key = pl.key(cands, chunks)
            stats.setdefault("starts", []).append((kind, key))
            if flyable(cands, chunks) and (best_key is None or key < best_key):
                best, best_key, best_chunks = cands, key, chunks
                stats["start"] = kind
        elif kind == "vrp":
            stats.setdefault("starts", []).append((kind, None))
        else:
            giant = start
            local_key = None
            for _rnd in range(rounds):
                cands, chunks = pl.split(giant)
                if improve:
                    cands, chunks = improve_cands(cands, chunks)
                key = pl.key(cands, chunks)
                stats["rounds"] = stats["rounds"] + 1
                stats.setdefault("starts", []).append((kind, key))
                if flyable(cands, chunks) and (best_key is None or key < best_key):
                    best, best_key, best_chunks = cands, key, chunks
                    stats["start"] = kind
                if local_key is not None and not key < local_key:
                    break
                local_key = key
                if timed and pl.left() <= 0:
                    break
                giant = _tour_of(cands)
        if timed:
            pl.deadline = saved_deadline
    if best is None:   # no improved start the fleet can fly: the tour's plain split (a chain)
        best, best_chunks = pl.split(spath)
        stats["start"] = "tour-split"
    stats["seconds_search"] = time.perf_counter() - t0

    # 5. schedule, repair, fleet
    final = pl.finalise(best)
    chunks = best_chunks if len(best_chunks or []) == len(final) else None
    groups = _fleet.assign([c.duration for c in final], [c.bs for c in final],
                           [c.be for c in final], int(uavs), float(swap_s), chunks)
    sorties = []
    for uid, g in enumerate(groups):
        tnow = 0.0
        for idx, j in enumerate(g):
            c = final[j]
            order = np.lexsort((np.arange(len(c.idx)), np.asarray(c.tl.windows)[:, 0]))
            sorties.append(_sortie_of(c, order, uid, idx, tnow, model))
            tnow += c.duration + float(swap_s)
    stats["seconds"] = time.perf_counter() - t0
    return SortiePlan(tuple(sorties), b, float(budget_j), int(uavs), float(swap_s), objective,
                      False, stats)


def _giant_solve(problem: Problem, *, stop: StoppingCriterion, seed: int,
                 warm: Result | None = None) -> Result:
    from ..flight.solve import solve

    return solve(problem, "best", stop=stop, seed=seed)


def _sortie_of(c: _Cand, order: np.ndarray, uav: int, index: int, t_takeoff: float,
               model: _Model) -> Sortie:
    """The public sortie of a scheduled candidate (sensors in the order of their windows)."""
    tl = c.tl
    w = np.asarray(tl.windows, float).reshape(-1, 2)
    ch = np.asarray(tl.channel, np.int64)
    flight = model.cj * c.length - model.c0
    hover = model.ph * c.hold
    return Sortie(sensors=np.asarray(c.idx)[order], base_start=int(c.bs), base_end=int(c.be),
                  path=np.asarray(tl.path, float), holds_s=np.asarray(tl.holds_s, float),
                  windows=w[order], channel=ch[order], length_m=float(c.length),
                  duration_s=float(c.duration),
                  energy_j={"flight": flight, "hover": hover, "total": flight + hover},
                  uav=uav, index=index, t_takeoff_s=float(t_takeoff))
