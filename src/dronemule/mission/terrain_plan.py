"""Planning over terrain: the altitude (``--altitude auto``), the terrain to route around,
and the independent clearance check of every flight before writing.

``plan_on_terrain`` wraps the flat planner (``plan_once``: one mission at one altitude):

* ``--altitude auto``: start at the highest sensor's ground plus the clearance, plan, sample
  the ground under every flight at the DEM's resolution, and climb to the highest ground
  found plus the clearance until the plan clears it (the regions shrink as the altitude
  rises: a sensor the aircraft would pass too high above is refused, exit 3, naming it).
* A fixed ``--altitude`` with a DEM: a plan that clears the ground is kept; otherwise the
  ground higher than the altitude less the clearance becomes one more no-fly area and the
  plan is routed around it, or exit 3 naming where.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import InfeasibleError, InputError
from ..planning.core.stop import Budget, StoppingCriterion
from .terrain import clearance_along, unreachable_by_height

__all__ = ["plan_on_terrain", "flights_of", "vertical_of", "MAX_AUTO_ROUNDS"]

#: most altitude rounds of ``--altitude auto``
MAX_AUTO_ROUNDS = 6
#: ``--altitude auto`` stops lowering the flight when it has less slack than this (m)
AUTO_SLACK_M = 1.0
#: the clearance check allows this much rounding (m)
CLEARANCE_TOL_M = 0.01


def flights_of(mission: Any) -> list[tuple[str, np.ndarray]]:
    """``(label, path)`` of every flight of a mission (the sorties, or the one flight)."""
    if mission.sorties:
        return [(f"u{s.uav} s{s.index}", np.asarray(s.path, float)) for s in mission.sorties]
    return [("flight", np.asarray(mission.result.path, float))]


def vertical_of(dep: Any, altitude_m: float, uav: Any, bases: np.ndarray | None
                ) -> tuple[float, float, dict[str, Any]]:
    """Energy (J) and seconds of the costliest take-off climb plus landing descent at
    ``altitude_m`` above home, among the start/end (or the bases), and their record."""
    from ..energy.vertical import vertical_cost

    t = dep.terrain
    a = t.alt_amsl(altitude_m)
    if bases is None:
        up, down = a - t.home_amsl_m, a - float(t.end_amsl_m if t.end_amsl_m is not None
                                                 else t.home_amsl_m)
        e, s = vertical_cost(uav, max(0.0, up), max(0.0, down))
        return float(e), float(s), {"climb_m": float(up), "descent_m": float(down)}
    g = t.ground_at(np.asarray(bases, float), dep.projection, "a base")
    climbs = np.maximum(0.0, a - g)
    worst = (0.0, 0.0, 0, 0)
    for i in range(len(g)):
        for j in range(len(g)):
            e, s = vertical_cost(uav, float(climbs[i]), float(climbs[j]))
            if e > worst[0]:
                worst = (float(e), float(s), i, j)
    return worst[0], worst[1], {"bases_amsl_m": [float(v) for v in g],
                                "climb_m": float(climbs[worst[2]]),
                                "descent_m": float(climbs[worst[3]])}


def _clearance(mission: Any, dep: Any, alt_amsl: float) -> tuple[float, str, float, np.ndarray,
                                                                   float]:
    """The least clearance over all flights: (m, flight, s_m, xy, ground)."""
    worst: tuple[float, str, float, np.ndarray, float] | None = None
    for label, path in flights_of(mission):
        c, s, xy, g = clearance_along(path, alt_amsl, dep.terrain.dem, dep.projection)
        if worst is None or c < worst[0]:
            worst = (c, label, s, xy, g)
    assert worst is not None
    return worst


def _where(dep: Any, xy: np.ndarray) -> str:
    lat, lon = dep.projection.to_latlon(float(xy[0]), float(xy[1]))
    return f"({float(lat):.5f}, {float(lon):.5f})"


def plan_on_terrain(dep: Any, options: Any, stop: StoppingCriterion | None,
                    plan_once: Callable[[Any, Any, StoppingCriterion], Any]) -> Any:
    """Plan ``dep`` (with :attr:`~dronemule.mission.deployment.Deployment.terrain`) as
    described in the module notes; returns the mission with ``parameters["terrain"]``."""
    t = dep.terrain
    dem = t.dem
    clr = float(options.min_clearance_m)
    margin = float(options.margin_m)
    budget = Budget.of(stop)
    if options.auto_altitude:
        if dem is None:
            raise InputError("--altitude auto needs a DEM (--dem FILE)", field="altitude")
        h = float(np.max(t.ground_amsl_m + t.sensor_height_m)) + clr - t.home_amsl_m \
            if len(t.ground_amsl_m) else clr
        h = max(clr, math.ceil(h))
        best: tuple[Any, Any, float, float, int] | None = None
        over = 0.0      # what a round took beyond its share of the time (set-up, checks)
        for k in range(MAX_AUTO_ROUNDS):
            if best is not None and budget.seconds_left() < 2.0 * over:
                break    # no time for another plan: keep the lowest that cleared
            d = dep.at_altitude(h)
            unreachable_by_height(d.problem.ids, d.given_ranges, d.problem.dz, margin, h)
            share = budget.share(max(1, 3 - k), over)
            t0, left = time.perf_counter(), share.remaining()
            m = plan_once(d, options, share)
            if math.isfinite(left):
                over = max(over, time.perf_counter() - t0 - left)
            c, label, s, xy, g = _clearance(m, d, t.alt_amsl(h))
            if c >= clr - CLEARANCE_TOL_M:
                best = (m, d, h, c, k + 1)
                lower = max(clr, math.ceil((h - (c - clr)) * 10.0) / 10.0)
                if c - clr <= AUTO_SLACK_M or lower >= h - AUTO_SLACK_M:
                    break
                h = lower        # the plan has slack: try the altitude it leaves
            elif best is not None:
                break            # lower did not clear: keep the lowest that did
            else:
                h = max(h + 1.0, math.ceil(g + clr - t.home_amsl_m))
        if best is not None:
            m, d, h, c, rounds = best
            return _record(m, d, options, h, rounds=rounds, least=c)
        raise InfeasibleError(f"--altitude auto found no altitude clearing the ground by "
                              f"{clr:g} m within {MAX_AUTO_ROUNDS} rounds (last tried {h:g} m "
                              f"above home)")
    h = float(dep.problem.altitude)
    unreachable_by_height(dep.problem.ids, dep.given_ranges, dep.problem.dz, margin, h)
    if dem is None:
        return _record(plan_once(dep, options, budget.share(1)), dep, options, h, rounds=1,
                       least=None)
    if h < clr:
        raise InfeasibleError(f"--altitude {h:g} m is less than --min-clearance {clr:g} m "
                              f"above the take-off point itself; give a higher --altitude or "
                              f"--altitude auto")
    m = plan_once(dep, options, budget.share(2))
    c, label, s, xy, g = _clearance(m, dep, t.alt_amsl(h))
    if c >= clr - CLEARANCE_TOL_M:
        return _record(m, dep, options, h, rounds=1, least=c)
    # the ground above the altitude less the clearance: one more area to route around
    d = _with_terrain_zones(dep, t.alt_amsl(h) - clr, options)
    m = plan_once(d, options, budget.share(1))
    c2, label, s, xy, g = _clearance(m, d, t.alt_amsl(h))
    if c2 >= clr - CLEARANCE_TOL_M:
        return _record(m, d, options, h, rounds=2, least=c2)
    raise InfeasibleError(f"at --altitude {h:g} m the {label} passes {c2:,.1f} m above the "
                          f"ground ({g:,.1f} m AMSL) at {_where(d, xy)}, {s:,.0f} m along it, "
                          f"less than --min-clearance {clr:g} m; give a higher --altitude or "
                          f"--altitude auto")


def _with_terrain_zones(dep: Any, level_amsl: float, options: Any) -> Any:
    """``dep`` with the ground above ``level_amsl`` as no-fly areas (routing only: the
    exports' geofence keeps the zones of the files)."""
    import dataclasses

    from ..planning.core.zones import Zones

    pr = dep.problem
    pts = np.vstack([pr.centers, pr.start[None, :], pr.end[None, :]])
    reach = float(np.max(pr.radii)) if pr.n else 0.0
    pad = reach + 2000.0
    x0, y0 = pts.min(axis=0) - pad
    x1, y1 = pts.max(axis=0) + pad
    rings = dep.terrain.dem.obstacles(level_amsl, dep.projection, (x0, y0, x1, y1))
    if not rings:
        return dep
    names = tuple(f"terrain above {level_amsl:,.0f} m AMSL #{k + 1}" for k in range(len(rings)))
    z = pr.zones
    zones = Zones(tuple(rings), names=names) if z is None else \
        Zones(tuple(z.polygons) + tuple(rings), names=tuple(z.names) + names, fence=z.fence,
              buffer_m=z.buffer_m)
    return dataclasses.replace(dep, problem=pr.with_zones(zones))


def _record(mission: Any, dep: Any, options: Any, h: float, *, rounds: int,
            least: float | None) -> Any:
    """The mission with ``parameters["terrain"]``: the altitude, the clearance and the
    profile of every flight (the ground at the DEM's resolution, the upload windows)."""
    t = dep.terrain
    a = t.alt_amsl(h)
    rec: dict[str, Any] = {**t.to_dict(), "altitude_m": float(h), "alt_amsl_m": a,
                           "auto_altitude": bool(options.auto_altitude),
                           "altitude_rounds": int(rounds),
                           "min_clearance_m": float(options.min_clearance_m),
                           "least_clearance_m": None if least is None else float(least)}
    if t.dem is not None:
        rec["profiles"] = _profiles(mission, dep, a)
        if options.max_agl_m is not None:
            _check_max_agl(rec["profiles"], float(options.max_agl_m), a, dep)
    mission = mission.replace(deployment=dep,
                              parameters={**mission.parameters, "terrain": rec})
    return mission


def _check_max_agl(profiles: list[dict[str, Any]], max_agl: float, a: float, dep: Any) -> None:
    for p in profiles:
        g = np.asarray(p["ground_amsl_m"], float)
        k = int(np.argmin(g))
        if a - g[k] > max_agl + CLEARANCE_TOL_M:
            xy = np.asarray(p["xy"][k], float)
            raise InfeasibleError(f"the {p['label']} flies {a - g[k]:,.1f} m above the ground "
                                  f"at {_where(dep, xy)}, {p['s_m'][k]:,.0f} m along it, more "
                                  f"than --max-agl {max_agl:g} m")


def _flown(t: float, path: np.ndarray, holds: np.ndarray, arr: np.ndarray, cum: np.ndarray,
           v: float) -> float:
    """Distance flown at time ``t`` of a flight (standing still while it holds)."""
    i = min(max(int(np.searchsorted(arr, t, side="right")) - 1, 0), len(path) - 1)
    leave = arr[i] + holds[i]
    if i == len(path) - 1 or t <= leave:
        return float(cum[i])
    return float(min(cum[i + 1], cum[i] + v * (t - leave)))


def _profiles(mission: Any, dep: Any, alt_amsl: float) -> list[dict[str, Any]]:
    """Per flight: distance along it, the ground, the altitude and the upload windows as
    distances (for plan.json, plan.png and plan.html)."""
    from ..planning.core.geometry import cumulative_length
    from ..planning.uploads.timeline import arrival_times

    out = []
    v = float(mission.upload.speed_mps)
    flights: list[tuple[str, np.ndarray, np.ndarray, list[tuple[float, float, str]]]] = []
    ids = list(dep.problem.ids)
    if mission.sorties:
        for s in mission.sorties:
            w = [(float(a), float(b), i) for i, (a, b) in zip(s.sensors, s.windows)]
            flights.append((f"u{s.uav} s{s.index}", np.asarray(s.path, float),
                            np.asarray(s.holds_s, float), w))
    else:
        holds = np.asarray(mission.holds_s, float)
        win = [] if mission.schedule is None else \
            [(float(a), float(b), ids[k]) for k, (a, b) in
             enumerate(np.asarray(mission.schedule.windows, float))]
        flights.append(("flight", np.asarray(mission.result.path, float), holds, win))
    for label, path, holds, win in flights:
        s, xy, g = dep.terrain.dem.profile(path, dep.projection)
        arr = arrival_times(path, holds, v)
        cum = cumulative_length(path)

        out.append({"label": label, "s_m": [float(q) for q in s],
                    "xy": [[float(a), float(b)] for a, b in xy],
                    "ground_amsl_m": [float(q) for q in g],
                    "alt_amsl_m": [float(alt_amsl)] * len(s),
                    "windows": [[_flown(a, path, holds, arr, cum, v),
                                 _flown(b, path, holds, arr, cum, v), i] for a, b, i in win]})
    return out
