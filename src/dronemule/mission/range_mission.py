"""The files of a range optimisation: the curve (``range.json``, ``range_curve.csv``,
``range.png``) and the mission at the optimal range r* (``plan.json``, ``plan.png``,
``plan.html``), written the same way by ``dronemule optimize-range`` and the web app."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..energy.model import Scenario
from .deployment import Deployment
from .mission import Mission

__all__ = ["optimize_and_write", "write_range_curve", "write_range_mission"]


def write_range_curve(rr: Any, out: Path) -> None:
    """``range.json``, ``range_curve.csv`` and ``range.png`` of a range result (also of an
    infeasible one, whose curve says why)."""
    from ..energy.rangeopt import write_range_curve_csv
    from ..io.atomic import atomic_write, atomic_write_json
    from ..plotting.range_figure import plot_range

    atomic_write_json(out / "range.json", rr.to_dict())

    def curve(p: Path) -> None:
        write_range_curve_csv(rr, p)

    atomic_write(out / "range_curve.csv", curve)
    plot_range(rr, out / "range.png")


def write_range_mission(rr: Any, dep: Deployment, out: Path, *, scenario: Scenario,
                        parameters: Mapping[str, Any]) -> Mission:
    """Write the curve and the plan at r* (the solution kept by the running minimum is
    feasible at r*); returns that :class:`Mission`."""
    write_range_curve(rr, out)
    base = dep.problem
    problem = base.with_ranges(np.full(base.n, max(rr.r_star_m, base.altitude)))
    at_star = dataclasses.replace(dep, problem=problem, given_ranges=problem.ranges)
    mission = Mission.from_result(rr.solution, at_star, scenario=scenario,
                                  parameters={**parameters, "range_m": rr.r_star_m},
                                  check_geodesic=False)
    mission.write(out, title=f"plan at r* = {rr.r_star_m:,.0f} m: {mission.length_m:,.0f} m",
                  html_title=f"plan at r* = {rr.r_star_m:,.0f} m")
    return mission


def optimize_and_write(dep: Deployment, out: Path, *, scenario: Scenario, method: str,
                       iterations: int, candidates: int, seed: int,
                       grid: int) -> tuple[Any, Mission]:
    """Sweep the range of ``dep`` (its ranges are placeholders; the altitude is the least
    range), then write the curve and the plan at r* into ``out``; the curve is written too
    when no range is feasible (InfeasibleError, as raised). Returns ``(RangeResult,
    Mission)``."""
    from ..energy.rangeopt import optimize_range, range_planner
    from ..errors import InfeasibleError

    base = dep.problem
    planner = range_planner(base, method, max_iterations=iterations, seed=seed,
                            candidates=candidates)
    extra = {"input": dep.source, "method": method, "iterations": iterations,
             "candidates": candidates, "seed": seed, "altitude_m": base.altitude,
             "start": dep.inputs.get("start"), "end": dep.inputs.get("end")}
    try:
        rr = optimize_range(planner, base.n, scenario=scenario, n_grid=grid,
                            r_min_m=base.altitude, params_extra=extra)
    except InfeasibleError as exc:
        if getattr(exc, "result", None) is not None:
            write_range_curve(exc.result, out)
        raise
    return rr, write_range_mission(rr, dep, out, scenario=scenario, parameters=extra)
