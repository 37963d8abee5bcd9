"""The job spec: what the server hands a worker, as plain JSON, and the library objects it
stands for.

The server builds a spec from a validated form (:mod:`.forms`) and the worker
(:mod:`.worker`) rebuilds the same objects from it with the functions here, so both sides
read the same fields the same way:

``{"kind": "plan" | "range", "sensors": stored upload, "display": the upload's name,
"output": job folder, "deployment": load_deployment's keyword arguments, ...}`` with, for a
plan, ``"options"`` (:class:`~dronemule.mission.planner.PlanOptions` fields), ``"budget"``
(``{"seconds", "iterations"}``), ``"export"`` (formats) and, for a job that plans what is
left of an earlier plan, ``"continue"`` (``{"plan": copy of its plan.json, "flown",
"reached", "collected"}``: lists of strings, see :func:`~dronemule.mission.replan.replan`);
for a range job ``"scenario"`` (overrides of the default scenario's ``radio``, ``uav`` and
``cost`` tables), ``"method"``,
``"candidates"``, ``"iterations"``, ``"grid"`` and ``"seed"``. The server chooses every path.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..energy.model import CostParams, RadioParams, Scenario, UavParams
from ..mission.deployment import Deployment, load_deployment
from ..mission.planner import PlanOptions
from ..planning.core.stop import (
    StoppingCriterion,
)

__all__ = ["deployment_of", "options_of", "options_spec", "plan_deployment", "public_message",
           "scenario_of", "stop_of"]


def public_message(text: str, stored: str | Path, display: str) -> str:
    """One line of text with the stored upload's path replaced by the upload's name."""
    p = Path(stored)
    for s in sorted({str(p), str(p.resolve())}, key=len, reverse=True):
        text = text.replace(s, display)
    return " ".join(text.split())


def _pair(v: Any) -> tuple[float, float] | None:
    return None if v is None else (float(v[0]), float(v[1]))


def deployment_of(spec: Mapping[str, Any]) -> Deployment:
    """The deployment of a spec, reported under the upload's name (never the server path)."""
    kw = dict(spec["deployment"])
    dep = load_deployment(Path(spec["sensors"]), range_m=kw.get("range_m"),
                          altitude=float(kw.get("altitude", 0.0)),
                          start=_pair(kw.get("start")), end=_pair(kw.get("end")),
                          closed=bool(kw.get("closed", False)), crs=kw.get("crs"))
    return dataclasses.replace(dep, source=str(spec["display"]))


def plan_deployment(spec: Mapping[str, Any], doc: Mapping[str, Any]) -> Deployment:
    """The deployment plan ``doc`` was made for: the spec's, without the sensors a chain of
    continuations has collected already (those not in ``doc``)."""
    from ..mission.replan import remaining_deployment

    dep = deployment_of(spec)
    ids = [str(s["id"]) for s in doc["sensors"]]
    if ids != [str(i) for i in dep.problem.ids]:
        keep = set(ids)
        dep = remaining_deployment(dep, [i for i in dep.problem.ids if str(i) not in keep])
    return dep


def options_spec(options: PlanOptions) -> dict[str, Any]:
    """PlanOptions as JSON-friendly fields (bases as lists)."""
    return options.to_dict()


def options_of(spec: Mapping[str, Any]) -> PlanOptions:
    """The PlanOptions of a plan spec (checked again by PlanOptions)."""
    return PlanOptions.from_dict(spec["options"])


def scenario_of(overrides: Mapping[str, Mapping[str, Any]]) -> Scenario:
    """The default scenario with ``{"radio": {...}, "uav": {...}, "cost": {...}}`` overrides
    (each table checked by its own ``from_dict``)."""
    sc = Scenario()
    radio = {**sc.radio.to_dict(), **dict(overrides.get("radio", {}))}
    uav = {**sc.uav.to_dict(), **dict(overrides.get("uav", {}))}
    cost = {**sc.cost.to_dict(), **dict(overrides.get("cost", {}))}
    return Scenario(RadioParams.from_dict(radio, table="radio"),
                    UavParams.from_dict(uav, table="uav"),
                    CostParams.from_dict(cost, table="cost"), sc.extra)


def stop_of(budget: Mapping[str, Any], n: int, t0: float) -> StoppingCriterion:
    """The one stopping criterion of a time limit and/or an iteration budget, as the command
    line's (:func:`~dronemule.mission.planner.run_budget`), the clock counting from ``t0``
    (the worker's start)."""
    from ..mission.planner import run_budget

    return run_budget(budget.get("seconds"), budget.get("iterations"), n, t0)
