"""A mission split into sorties: the :class:`~dronemule.mission.mission.Mission` of a
:class:`~dronemule.planning.sorties.sortie_search.SortiePlan`.

``plan.json`` of a split mission keeps every top-level field a single plan has, so existing
readers go on working, and adds ``sorties`` (authoritative: one entry per flight) and the
totals. The top level describes the sorties *joined* in (uav, sortie) order as one timeline
without the battery swaps: ``path`` and ``holds_s`` are the sorties' paths and holds one after
the other (consecutive sorties of one UAV meet at their base; between two UAVs a join from one
base to the next that nobody flies when the bases differ), the top-level ``schedule`` gives
each window in the time of that joined timeline, and ``duration_s`` is its length over the
speed plus the holds. ``energy_j`` is the sum of the sorties' energies (joins not counted),
``makespan_s`` the time the last UAV lands.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..planning.core.problem import Problem
from ..planning.core.result import Result

__all__ = ["MissionSortie", "joined_result", "joined_timeline", "plan_split_mission",
           "sortie_totals", "sorties_energy"]


@dataclass(frozen=True, eq=False)
class MissionSortie:
    """One flight of a split mission, with its sensors' ids and its bases' positions.

    Attributes
    ----------
    uav, index : int
        UAV and position among that UAV's sorties, both 1-based (the export names
        ``plan_u1_s1``).
    base_start, base_end : array (2,)
        Take-off and landing base in the planning plane.
    path : array (P, 2)
        The flight, base to base.
    holds_s : array (P,)
        Hover time at each vertex (s).
    sensors : tuple of str
        Ids of the sensors collected, in the order of their windows.
    windows : array (n, 2)
        Upload window of each sensor (s from this sortie's take-off; ``plan.json`` gives them
        on the UAV's mission clock, ``t_takeoff_s`` later).
    channel : array (n,) of int
        Receiver channel of each window.
    length_m, duration_s, t_takeoff_s : float
        Flown distance, flight time (flight + holds) and take-off time on its UAV's clock.
    energy_j : mapping
        ``flight``, ``hover`` and ``total`` (J).
    projection : LocalProjection, optional
        Geographic input: adds ``path_latlon`` and the bases' lat/lon to :meth:`to_dict`.
    """

    uav: int
    index: int
    base_start: np.ndarray
    base_end: np.ndarray
    path: np.ndarray
    holds_s: np.ndarray
    sensors: tuple[str, ...]
    windows: np.ndarray
    channel: np.ndarray
    length_m: float
    duration_s: float
    energy_j: Mapping[str, float]
    t_takeoff_s: float
    projection: Any = None

    @classmethod
    def of(cls, sortie: Any, ids: Sequence[str], bases: np.ndarray,
           projection: Any = None) -> MissionSortie:
        """The planner's :class:`~dronemule.planning.sorties.sortie_search.Sortie` bound to
        the sensors' ids and the bases."""
        return cls(int(sortie.uav) + 1, int(sortie.index) + 1,
                   np.asarray(bases[sortie.base_start], float),
                   np.asarray(bases[sortie.base_end], float),
                   np.asarray(sortie.path, float), np.asarray(sortie.holds_s, float),
                   tuple(str(ids[int(n)]) for n in sortie.sensors),
                   np.asarray(sortie.windows, float).reshape(-1, 2),
                   np.asarray(sortie.channel, np.int64), float(sortie.length_m),
                   float(sortie.duration_s),
                   {k: float(v) for k, v in sortie.energy_j.items()},
                   float(sortie.t_takeoff_s), projection)

    @property
    def t_land_s(self) -> float:
        """Landing time on its UAV's clock (s)."""
        return self.t_takeoff_s + self.duration_s

    @property
    def closed(self) -> bool:
        """Back at the base it left (a closed tour: RTL in the exports)."""
        return bool(np.hypot(*(self.path[0] - self.path[-1])) <= 1e-6)

    def to_dict(self) -> dict[str, Any]:
        """The element of ``plan.json``'s ``sorties`` (metric, plus lat/lon when geographic)."""
        d: dict[str, Any] = {
            "uav": self.uav, "index": self.index,
            "base_start": [float(v) for v in self.base_start],
            "base_end": [float(v) for v in self.base_end],
            "path": [[float(x), float(y)] for x, y in self.path],
            "holds_s": [float(h) for h in self.holds_s],
            # the windows on its UAV's mission clock (take-off + the sortie's own time)
            "schedule": [{"id": i, "t_start_s": self.t_takeoff_s + float(w[0]),
                          "t_end_s": self.t_takeoff_s + float(w[1]), "channel": int(c)}
                         for i, w, c in zip(self.sensors, self.windows, self.channel)],
            "sensors": list(self.sensors),
            "length_m": float(self.length_m), "duration_s": float(self.duration_s),
            "energy_j": {k: float(v) for k, v in self.energy_j.items()},
            "t_takeoff_s": float(self.t_takeoff_s),
            "t_land_s": float(self.t_land_s),
        }
        if self.projection is not None:
            lat, lon = self.projection.to_latlon(self.path[:, 0], self.path[:, 1])
            d["path_latlon"] = [[float(a), float(b)] for a, b in
                                zip(np.atleast_1d(lat), np.atleast_1d(lon))]
            for k in ("base_start", "base_end"):
                a, b = self.projection.to_latlon(*d[k])
                d[f"{k}_latlon"] = [float(a), float(b)]
        return d


def joined_timeline(plan: Any, upload_s: np.ndarray, speed_mps: float, channels: int) -> Any:
    """The :class:`~dronemule.planning.uploads.timeline.Timeline` of the sorties: their paths
    and holds one after the other (the top-level ``path``/``holds_s`` of ``plan.json``, for
    drawing), every window on its UAV's mission clock (take-off + its time in the sortie)."""
    from ..planning.uploads.timeline import Timeline

    n = len(upload_s)
    paths, holds, wins = [], [], np.zeros((n, 2))
    ch = np.zeros(n, np.int64)
    for s in plan.sorties:
        for j, w, c in zip(np.asarray(s.sensors, np.int64), np.asarray(s.windows, float),
                           np.asarray(s.channel, np.int64)):
            wins[j] = (s.t_takeoff_s + w[0], s.t_takeoff_s + w[1])
            ch[j] = c
        paths.append(np.asarray(s.path, float))
        holds.append(np.asarray(s.holds_s, float))
    path = np.vstack(paths)
    h = np.concatenate(holds)
    return Timeline(path, h, wins, ch, float(speed_mps), int(channels),
                    np.asarray(upload_s, float), np.zeros(len(path), bool), exact=False,
                    lower_bound_s=0.0)


def joined_result(res: Result, problem: Problem, path: np.ndarray) -> Result:
    """``res`` with the joined path (service recomputed from it; the order of first service)."""
    from ..planning.core.served import first_service

    seg, _ = first_service(np.asarray(path, float), problem.centers, problem.radii)
    order = np.lexsort((np.arange(problem.n), seg)) if problem.n else np.zeros(0, np.int64)
    return res.with_path(np.asarray(path, float), order)


def sortie_totals(plan: Any, ids: Sequence[str], reserve: float, battery_j: float
                  ) -> dict[str, Any]:
    """The plan-level fields of a split mission (``n_sorties``, ``energy_j_total``,
    ``makespan_s``, ``budget_j``, ``bases``, ...) plus the battery and its reserve."""
    d = plan.totals()
    d["battery_j"] = float(battery_j)
    d["reserve"] = float(reserve)
    return d


def sorties_energy(plan: Any) -> dict[str, float]:
    """Flight, hover and total energy summed over the sorties (J)."""
    f = float(sum(s.energy_j["flight"] for s in plan.sorties))
    h = float(sum(s.energy_j["hover"] for s in plan.sorties))
    return {"flight": f, "hover": h, "total": f + h}


def plan_split_mission(dep: Any, problem: Problem, options: Any, scenario: Any, fleet: Any,
                       single: Result, stop: Any) -> Any:
    """The :class:`~dronemule.mission.mission.Mission` of the sorties, planned on ``problem``
    (the deployment's, or its ranges less the margin; ``single``: the single plan, the giant
    tour of the split; ``stop``: the split's budget)."""
    from ..experiments.runner import dask_client
    from ..planning.core.stop import Budget, MaxIterations
    from ..planning.sorties.sortie_search import plan_sorties
    from ..planning.uploads.holds import hold_step_s, quantise_holds
    from ..planning.uploads.timeline import schedule
    from .mission import Mission

    step = hold_step_s(options.firmware)

    def holds_fn(path: Any, centers: Any, radii: Any, upload_s: Any, speed_mps: float,
                 channels: int) -> Any:   # the holds the autopilot keeps
        return quantise_holds(schedule(path, centers, radii, upload_s, speed_mps, channels),
                              step)

    kw = dict(holds_fn=holds_fn, hold_step_s=step, budget_j=fleet.budget_j, bases=fleet.bases,
              uav=fleet.uav,
              upload_s=fleet.upload_s, speed_mps=fleet.speed_mps, channels=fleet.channels,
              uavs=int(options.uavs), swap_s=float(options.swap_s),
              objective=options.objective, seed=options.seed,
              hover_power_w=fleet.hover_power_w)
    client = None if options.dask is None else dask_client(options.dask)
    if problem.zones is not None:
        # with zones the sorties are planned on the free disks (outside every zone) and
        # their legs routed; the giant tour is planned on those disks too
        from ..planning.flight.zoned import free_problem

        plan_pr, giant = free_problem(problem), None
    else:
        plan_pr, giant = problem, single
    try:
        if options.objective == "time":
            # the energy objective's plan is a candidate, so the least makespan never loses
            # to it (with an iteration budget both runs are those of the two objectives)
            budget = Budget.of(stop)
            sp_e = plan_sorties(plan_pr, stop=budget.share(2), single=giant, client=client,
                                **{**kw, "objective": "energy"})
            sp = plan_sorties(plan_pr, stop=budget.share(1), single=giant, client=client,
                              **kw)
            if (sp_e.makespan_s, sp_e.total_energy_j) < (sp.makespan_s, sp.total_energy_j):
                sp = dataclasses.replace(sp_e, objective="time",
                                         stats={**sp_e.stats, "start": "energy plan"})
        else:
            sp = plan_sorties(plan_pr, stop=stop, single=giant, client=client, **kw)
    except KeyboardInterrupt:
        # Ctrl-C during the split: the plain optimal split of the tour found so far (no
        # search; fast), so the plan written is still one that fits the battery
        single = single.with_path(single.path, single.order, interrupted=True)
        sp = plan_sorties(plan_pr, stop=MaxIterations(0),
                          single=None if problem.zones is not None else single,
                          improve=False, vrp=False, **kw)
    finally:
        if client is not None:
            client.close()
    tl = joined_timeline(sp, fleet.upload_s, fleet.speed_mps, fleet.channels)
    res = joined_result(single.for_problem(problem), problem, tl.path)
    params: dict[str, Any] = {"upload_aware": not options.ideal_upload,
                              "channels": fleet.channels, "margin_m": float(options.margin_m),
                              "hover_power_w": fleet.hover_power_w, "sorties": True}
    mission = Mission.from_result(res, dep, scenario=scenario, speed_mps=options.speed_mps,
                                  data_bits=options.data_bits, ensure_a1=options.ensure_a1,
                                  parameters=params, home_amsl_m=options.home_amsl_m,
                                  firmware=options.firmware)
    totals = sortie_totals(sp, list(problem.ids), float(options.reserve), fleet.battery_j)
    st = sp.stats
    totals["sortie_search"] = {k: (float(st[k]) if isinstance(st[k], float) else st[k])
                               for k in ("seconds", "rounds", "start") if k in st}
    c, c0 = fleet.uav.coefficients()
    proj = dep.projection if dep.geographic else None
    return mission.replace(
        schedule=tl, sorties=tuple(MissionSortie.of(s, problem.ids, sp.bases, proj)
                                  for s in sp.sorties),
        sortie_plan=sp, sortie_totals=totals,
        sortie_check={"budget_j": fleet.budget_j, "c_j_per_m": c, "c0_j": c0,
                      "hover_power_w": fleet.hover_power_w})
