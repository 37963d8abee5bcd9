"""A mission split into sorties (issue 12): the :class:`~dronemule.mission.mission.Mission` of a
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

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..planning.core.geometry import polyline_length
from ..planning.core.problem import Problem
from ..planning.core.result import Result

__all__ = ["GeoSortie", "joined_result", "joined_timeline", "sortie_totals", "sorties_energy"]


@dataclass(frozen=True, eq=False)
class GeoSortie:
    """A bound sortie (``to_dict()``) with ``path_latlon`` added for geographic input."""

    bound: Any
    projection: Any = None

    def to_dict(self) -> dict[str, Any]:
        """The element of ``plan.json``'s ``sorties`` (metric, plus lat/lon when geographic)."""
        d = self.bound.to_dict()
        if self.projection is not None:
            p = np.asarray(d["path"], float).reshape(-1, 2)
            lat, lon = self.projection.to_latlon(p[:, 0], p[:, 1])
            d["path_latlon"] = [[float(a), float(b)] for a, b in
                                zip(np.atleast_1d(lat), np.atleast_1d(lon))]
            for k in ("base_start", "base_end"):
                a, b = self.projection.to_latlon(*d[k])
                d[f"{k}_latlon"] = [float(a), float(b)]
        return d


def joined_timeline(plan: Any, upload_s: np.ndarray, speed_mps: float, channels: int) -> Any:
    """The :class:`~dronemule.planning.uploads.timeline.Timeline` of the sorties joined in order (the
    top-level ``path``/``holds_s``/``schedule`` of ``plan.json``)."""
    from ..planning.uploads.timeline import Timeline

    n = len(upload_s)
    paths, holds, wins = [], [], np.zeros((n, 2))
    ch = np.zeros(n, np.int64)
    t = 0.0
    prev = None
    for s in plan.sorties:
        p = np.asarray(s.path, float)
        if prev is not None:
            t += float(np.hypot(*(p[0] - prev))) / speed_mps
        for j, w, c in zip(np.asarray(s.sensors, np.int64), np.asarray(s.windows, float),
                           np.asarray(s.channel, np.int64)):
            wins[j] = (t + w[0], t + w[1])
            ch[j] = c
        paths.append(p)
        holds.append(np.asarray(s.holds_s, float))
        t += polyline_length(p) / speed_mps + float(np.sum(s.holds_s))
        prev = p[-1]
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


def sortie_docs(doc: dict[str, Any], problem: Problem
                ) -> list[tuple[int, int, dict[str, Any]]]:
    """``(uav, index, plan document)`` of every sortie, for the exporters: the sortie's path,
    holds and schedule, its own sensors (served on its path), start and end at its bases (a
    sortie back at its base is a closed tour: RTL)."""
    from ..planning.core.served import first_service

    by_id = {str(s["id"]): s for s in doc["sensors"]}
    where = {str(i): k for k, i in enumerate(problem.ids)}
    out = []
    for s in doc["sorties"]:
        p = np.asarray(s["path"], float).reshape(-1, 2)
        sens = [dict(by_id[str(i)]) for i in s["sensors"]]
        if sens:
            k = np.array([where[str(i)] for i in s["sensors"]], np.int64)
            rho = problem.radii[k]
            seg, at = first_service(p, problem.centers[k], rho)
            for e, k, a in zip(sens, seg, at):
                e["segment"] = int(k)
                e["served_at"] = None if k < 0 else [float(a[0]), float(a[1])]
        closed = bool(np.hypot(*(p[0] - p[-1])) <= 1e-6)
        sd = {"method": doc.get("method"), "closed": closed, "start": s["base_start"],
              "end": s["base_end"], "path": s["path"], "holds_s": s["holds_s"],
              "schedule": s["schedule"], "sensors": sens,
              "parameters": doc.get("parameters", {})}
        out.append((int(s["uav"]), int(s["index"]), sd))
    return out


def plan_split_mission(dep: Any, options: Any, scenario: Any, fleet: Any, single: Result,
                       stop: Any) -> Any:
    """The :class:`~dronemule.mission.mission.Mission` of the sorties (``single``: the single
    plan, the giant tour of the split; ``stop``: the split's budget)."""
    from ..experiments.runner import dask_client
    from ..planning.core.stop import MaxIterations
    from ..planning.sorties.sortie_search import plan_sorties
    from .mission import Mission

    problem = dep.problem
    kw = dict(budget_j=fleet.budget_j, bases=fleet.bases, uav=fleet.uav,
              upload_s=fleet.upload_s, speed_mps=fleet.speed_mps, channels=fleet.channels,
              uavs=int(options.uavs), swap_s=float(options.swap_s),
              objective=options.objective, seed=options.seed,
              hover_power_w=fleet.hover_power_w)
    client = None if options.dask is None else dask_client(options.dask)
    try:
        sp = plan_sorties(problem, stop=stop, single=single, client=client, **kw)
    except KeyboardInterrupt:
        # Ctrl-C during the split: the plain optimal split of the tour found so far (no
        # search; fast), so the plan written is still one that fits the battery
        single = single.with_path(single.path, single.order, interrupted=True)
        sp = plan_sorties(problem, stop=MaxIterations(0), single=single, improve=False,
                          vrp=False, **kw)
    finally:
        if client is not None:
            client.close()
    tl = joined_timeline(sp, fleet.upload_s, fleet.speed_mps, fleet.channels)
    res = joined_result(single.for_problem(problem), problem, tl.path)
    params: dict[str, Any] = {"upload_aware": not options.ideal_upload,
                              "channels": fleet.channels,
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
        schedule=tl, sorties=tuple(GeoSortie(b, proj) for b in sp.bind(list(problem.ids))),
        sortie_plan=sp, sortie_totals=totals,
        sortie_check={"budget_j": fleet.budget_j, "c_j_per_m": c, "c0_j": c0,
                      "hover_power_w": fleet.hover_power_w})
