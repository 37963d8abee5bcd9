"""One job of the web app, in a child process: ``python -m dronemule.web.worker`` reads a
job spec (:mod:`.spec`, JSON) on stdin, plans with the library and writes the files into the
spec's output folder.

A plan job builds the deployment, :class:`~dronemule.mission.planner.PlanOptions` and the
stopping criterion from the spec, calls :func:`~dronemule.mission.planner.plan_mission` and
writes with :meth:`Mission.write <dronemule.mission.mission.Mission.write>` (a plan job
that continues an earlier plan calls :func:`~dronemule.mission.replan.replan` on a copy of its
plan.json instead); a range job calls
:func:`~dronemule.energy.rangeopt.optimize_range` with a
:func:`~dronemule.energy.rangeopt.range_planner` and writes the curve and the plan at r*.

Events are JSON lines on stdout, each one object with one key: ``progress`` (the search's
current best, at most once a second), ``warning``, ``message`` (the summary at the end) and
``error`` (one line). Exit codes as the command line's: 0 done, 2 bad input, 3 no solution,
130 interrupted before a plan was written, 1 anything else. SIGINT during a search ends it
with the best plan found so far, which is written (exit 0). Messages name the upload by its
display name, never by the server's path.
"""

from __future__ import annotations

import json
import sys
import time
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TextIO

from ..errors import DronemuleError
from .spec import (
    deployment_of,
    options_of,
    plan_deployment,
    public_message,
    scenario_of,
    stop_of,
)

__all__ = ["Events", "main", "run_plan", "run_range"]


class Events:
    """Writes the worker's events as JSON lines (flushed), progress at most once a second."""

    def __init__(self, stream: TextIO, every: float = 1.0, label: str = "best") -> None:
        self.stream, self.every, self.label = stream, every, label
        self._last = -float("inf")

    def emit(self, kind: str, text: str) -> None:
        """One event."""
        self.stream.write(json.dumps({kind: text}) + "\n")
        self.stream.flush()

    def progress(self, elapsed: float, best: float, iteration: int) -> None:
        """``progress(elapsed_s, best_length, iteration)`` callback of the searches."""
        now = time.perf_counter()
        if now - self._last < self.every:
            return
        self._last = now
        self.emit("progress", f"{self.label}: {elapsed:7.1f} s  best {best:,.3f}  "
                              f"iteration {iteration}")


def _names(paths: list[Path]) -> list[str]:
    return [p.name for p in paths]


def run_plan(spec: Mapping[str, Any], events: Events, t0: float) -> None:
    """Plan and write a ``plan`` job."""
    from ..mission.planner import plan_mission
    from ..mission.replan import replan

    cont = spec.get("continue")
    options = options_of(spec)
    if cont:
        doc = json.loads(Path(cont["plan"]).read_text(encoding="utf-8"))
        dep = plan_deployment(spec, doc)
        stop = stop_of(spec.get("budget", {}), dep.problem.n, t0)
        mission = replan(doc, dep, flown=cont.get("flown", ()), reached=cont.get("reached", ()),
                         collected=cont.get("collected", ()), options=options, stop=stop,
                         progress=events.progress)
    else:
        dep = deployment_of(spec)
        stop = stop_of(spec.get("budget", {}), dep.problem.n, t0)
        mission = plan_mission(dep, options, stop=stop, progress=events.progress)
    sp = mission.sortie_plan
    n = mission.deployment.problem.n
    title = None
    if sp is not None:
        title = (f"{sp.n_sorties} sorties, {len({s.uav for s in sp.sorties})} UAV(s): "
                 f"{sp.total_energy_j / 1e3:,.1f} kJ, makespan {sp.makespan_s:,.0f} s, "
                 f"{n} sensors")
    written = mission.write(Path(spec["output"]), list(spec.get("export") or []), title=title)
    res = mission.result
    if options.ideal_upload and mission.a1_flagged:
        events.emit("warning", f"assumption A1: {mission.a1_flagged} of {n} sensors are in "
                               f"range for less than the {mission.upload.need_m:.1f} m their "
                               "upload needs (see 'a1' in plan.json; drop ideal upload for a "
                               "schedule with holds)")
    if sp is None:
        msg = (f"{res.method}: {mission.length_m:,.2f} m through {len(res.path) - 2} "
               f"waypoints, {n} sensors served")
    else:
        msg = (f"{res.method}: {sp.n_sorties} sorties on {len({s.uav for s in sp.sorties})} "
               f"UAV(s), makespan {sp.makespan_s:,.1f} s, "
               f"{sum(s.length_m for s in sp.sorties):,.2f} m flown, {n} sensors served")
    if cont:
        done = mission.parameters["continues"]["collected"]
        msg = (f"continued: {len(done)} of {dep.problem.n} sensors collected, {n} left"
               + ("; nothing is left to collect" if not n else f"; {msg}"))
    files = _names(written[:2]) + [w for w in _names(written[2:]) if w != "plan.html"]
    events.emit("message", f"{msg}; wrote {', '.join(files)}")
    if res.interrupted:
        events.emit("warning", "interrupted: wrote the best plan found so far")


def run_range(spec: Mapping[str, Any], events: Events) -> None:
    """Sweep the range, write ``range.json``, its curve and the plan at r* of a ``range``
    job (the curve also when no range is feasible)."""
    from ..mission.range_mission import optimize_and_write

    scenario = scenario_of(spec.get("scenario", {}))
    dep = deployment_of(spec)
    out = Path(spec["output"])
    out.mkdir(parents=True, exist_ok=True)
    method, iterations = str(spec["method"]), int(spec["iterations"])
    candidates, seed = int(spec["candidates"]), int(spec["seed"])
    rr, mission = optimize_and_write(dep, out, scenario=scenario, method=method,
                                     iterations=iterations, candidates=candidates, seed=seed,
                                     grid=int(spec["grid"]))
    problem = mission.problem
    if mission.a1_flagged:
        events.emit("warning", f"assumption A1: {mission.a1_flagged} of {problem.n} sensors "
                               f"are in range for less than {mission.upload.need_m:.1f} m at "
                               "r* (see 'a1' in plan.json)")
    events.emit("message", f"r* = {rr.r_star_m:,.1f} m in [{rr.r_uav_min_m:,.1f}, "
                           f"{rr.r_s_max_m:,.1f}] m; D = {rr.distance_m:,.1f} m, E_uav = "
                           f"{rr.e_uav_j:,.0f} J, E_s = {rr.e_sensors_j:.4g} J, cost = "
                           f"{rr.cost_j:,.0f} J; wrote range.json, range_curve.csv, "
                           "range.png, plan.json, plan.png, plan.html")


def main(stdin: TextIO | None = None, stdout: TextIO | None = None) -> int:
    """Run the job spec read from ``stdin``; returns the exit code."""
    t0 = time.perf_counter()
    events = Events(sys.stdout if stdout is None else stdout)
    spec: Mapping[str, Any] = {}
    try:
        spec = json.loads((sys.stdin if stdin is None else stdin).read())
        if spec.get("kind") == "range":
            run_range(spec, events)
        else:
            run_plan(spec, events, t0)
        return 0
    except DronemuleError as exc:
        text = str(exc)
        if spec:
            text = public_message(text, spec["sensors"], spec["display"])
        events.emit("error", " ".join(text.split()))
        return exc.exit_code
    except KeyboardInterrupt:
        events.emit("error", "interrupted")
        return 130
    except Exception as exc:  # noqa: BLE001 - one generic line; the details go to stderr
        traceback.print_exc(file=sys.stderr)
        events.emit("error", f"internal error ({type(exc).__name__})")
        return 1


if __name__ == "__main__":  # pragma: no cover - run as the child of a job
    sys.exit(main())
