"""Re-plan what is left of a mission that was cut short.

What was done is said three ways: sorties flown whole (``u1s2``), the waypoint a UAV reached
in a sortie (``u1s3:9``: the index in that sortie's ``path``, 0 its base, as the exports
number them), and the ids of sensors whose data arrived. A sensor counts as collected when
its sortie was flown, its upload window ended by the arrival at the reached waypoint, or it is
listed. The new mission covers exactly the others with the old plan's options (overrides
allowed), from its bases, and records what it continues (the old plan's SHA-256 and the
collected ids) so that a chain of re-plans can be audited. A plan without sorties is sortie
``u1s1``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import InputError
from .deployment import Deployment
from .mission import Mission

__all__ = ["collected_ids", "plan_sha256", "remaining_deployment", "replan"]

_SORTIE = re.compile(r"^u(\d+)s(\d+)$")


def plan_sha256(doc: Mapping[str, Any]) -> str:
    """SHA-256 of a plan document as written (``json.dumps(doc, indent=1)`` plus a newline)."""
    return hashlib.sha256((json.dumps(doc, indent=1) + "\n").encode("utf-8")).hexdigest()


def _flights(doc: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    """The plan's flights by name: its sorties, or the single flight as ``u1s1``."""
    if doc.get("sorties"):
        return {f"u{int(s['uav'])}s{int(s['index'])}": s for s in doc["sorties"]}
    return {"u1s1": {**doc, "t_takeoff_s": 0.0}}


def _arrivals(flight: Mapping[str, Any], speed: float) -> np.ndarray:
    """Arrival time at each vertex of a flight, from its own take-off (s)."""
    from ..planning.uploads.timeline import arrival_times

    p = np.asarray(flight["path"], float).reshape(-1, 2)
    return arrival_times(p, flight.get("holds_s") or np.zeros(len(p)), speed)


def collected_ids(doc: Mapping[str, Any], *, flown: Iterable[str] = (),
                  reached: Iterable[str] = (), collected: Iterable[str] = ()) -> list[str]:
    """The ids of the sensors collected, in the plan's order (InputError naming an unknown
    sortie, a waypoint that is not on it, or an id that is not in the plan)."""
    flights = _flights(doc)
    ids = [str(s["id"]) for s in doc["sensors"]]
    known = set(ids)
    done: set[str] = set()
    speed = float(doc.get("speed_mps") or doc["parameters"]["speed_mps"])
    for name in flown:
        f = flights.get(str(name).strip())
        if f is None:
            raise InputError(f"--flown: no sortie {name!r} in the plan (it has "
                             f"{', '.join(flights)})", field="flown")
        done |= _sensors_of(f, doc)
    for item in reached:
        name, _, wp = str(item).strip().partition(":")
        f = flights.get(name)
        if f is None or not wp.strip().isdigit():
            raise InputError(f"--reached: expected SORTIE:WAYPOINT such as u1s3:9 with a "
                             f"sortie of the plan ({', '.join(flights)}), got {item!r}",
                             field="reached")
        k = int(wp)
        arrive = _arrivals(f, speed)
        if k >= len(arrive):
            raise InputError(f"--reached: sortie {name} has waypoints 0..{len(arrive) - 1}, "
                             f"got {k}", field="reached")
        t0 = float(f.get("t_takeoff_s", 0.0))
        if f.get("schedule"):
            done |= {str(w["id"]) for w in f["schedule"]
                     if float(w["t_end_s"]) - t0 <= arrive[k] + 1e-9}
        else:   # no schedule (ideal uploads): served on a leg that ends by waypoint k
            done |= {str(s["id"]) for s in doc["sensors"]
                     if str(s["id"]) in _sensors_of(f, doc) and s.get("segment") is not None
                     and 0 <= int(s["segment"]) < k}
    extra = [str(i).strip() for i in collected if str(i).strip()]
    unknown = [i for i in extra if i not in known]
    if unknown:
        more = f" (and {len(unknown) - 1} more)" if len(unknown) > 1 else ""
        raise InputError(f"--collected: sensor {unknown[0]!r} is not in the plan{more}",
                         field="collected")
    done |= set(extra)
    return [i for i in ids if i in done]


def _sensors_of(flight: Mapping[str, Any], doc: Mapping[str, Any]) -> set[str]:
    if "sensors" in flight and flight is not doc and not isinstance(
            (flight.get("sensors") or [None])[0], Mapping):
        return {str(i) for i in flight["sensors"]}
    return {str(s["id"]) for s in doc["sensors"]}


def _options_of_doc(doc: Mapping[str, Any], dep: Deployment) -> dict[str, Any]:
    """The options of a plan written before they were recorded, from what it says."""
    par = doc["parameters"]
    out: dict[str, Any] = {k: par[k] for k in ("method", "seed", "candidates", "tsp_backend",
                                               "channels", "margin_m") if k in par}
    for k, key in (("uavs", "n_uavs"), ("swap_s", "swap_s"), ("objective", "objective"),
                   ("battery_j", "battery_j"), ("reserve", "reserve")):
        if doc.get(key) is not None:
            out[k] = doc[key]
    if doc.get("bases"):
        b = np.asarray(doc["bases"], float).reshape(-1, 2)
        if dep.geographic:
            lat, lon = dep.projection.to_latlon(b[:, 0], b[:, 1])
            b = np.column_stack([np.atleast_1d(lat), np.atleast_1d(lon)])
        out["bases"] = [(float(x), float(y)) for x, y in b]
    return out


def remaining_deployment(dep: Deployment, collected: Sequence[str]) -> Deployment:
    """``dep`` without the sensors ``collected`` (same start, end, altitude, projection)."""
    from ..planning.core.problem import Problem

    pr = dep.problem
    gone = set(collected)
    keep = np.array([i for i, s in enumerate(pr.ids) if s not in gone], np.int64)

    def sub(a: np.ndarray | None) -> np.ndarray | None:
        return None if a is None else np.asarray(a)[keep]

    problem = Problem(pr.centers[keep].reshape(-1, 2), pr.ranges[keep], pr.start, pr.end,
                      closed=pr.closed, altitude=pr.altitude,
                      ids=tuple(pr.ids[i] for i in keep), zones=pr.zones,
                      heights=None if pr.heights is None else pr.heights[keep])
    terrain = dep.terrain
    if terrain is not None:
        terrain = dataclasses.replace(terrain, ground_amsl_m=np.asarray(
            terrain.ground_amsl_m)[keep])
    return dataclasses.replace(dep, problem=problem, lat=sub(dep.lat), lon=sub(dep.lon),
                               given_ranges=sub(dep.given_ranges),
                               data_bits=sub(dep.data_bits),
                               elevation_m=sub(dep.elevation_m), terrain=terrain)


def replan(old: Mission | Mapping[str, Any], dep: Deployment | None = None, *,
           flown: Iterable[str] = (), reached: Iterable[str] = (),
           collected: Iterable[str] = (), options: Any = None, scenario: Any = None,
           stop: Any = None, progress: Callable[[float, float, int], None] | None = None,
           **overrides: Any) -> Mission:
    """Plan what is left of ``old`` (a :class:`Mission`, or its ``plan.json`` document with
    the deployment ``dep`` it was planned for).

    The options are ``options``, else the old plan's (``parameters.options``) with
    ``overrides`` (``PlanOptions`` fields, e.g. ``bases=``, ``uavs=``); ``scenario``,
    ``stop`` and ``progress`` are :func:`~dronemule.mission.planner.plan_mission`'s. An
    empty mission (no sensor left) has no sortie and a path from the start to the end.
    """
    from .planner import PlanOptions, plan_mission

    if isinstance(old, Mission):
        doc, dep = old.to_dict(), old.deployment
    else:
        doc = dict(old)
        if dep is None:
            raise InputError("replan needs the deployment of a plan document", field="dep")
    if len(doc["sensors"]) != dep.problem.n or \
            [str(s["id"]) for s in doc["sensors"]] != [str(i) for i in dep.problem.ids]:
        raise InputError("the plan's sensors differ from the deployment's", field="plan")
    done = collected_ids(doc, flown=flown, reached=reached, collected=collected)
    if options is None:
        options = PlanOptions.from_dict(doc["parameters"].get("options")
                                        or _options_of_doc(doc, dep), **overrides)
    elif overrides:
        options = options.replace(**overrides)
    rest = remaining_deployment(dep, done)
    mission = plan_mission(rest, options, scenario=scenario, stop=stop, progress=progress)
    cont = {"plan_sha256": plan_sha256(doc), "collected": done,
            "left": [str(i) for i in rest.problem.ids]}
    prior = doc["parameters"].get("continues")
    if prior:
        cont["after"] = prior
    return mission.replace(parameters={**mission.parameters, "continues": cont})
