"""``plan_mission``: from a deployment to a checked :class:`~dronemule.mission.mission.Mission`,
exactly as ``dronemule plan`` plans it (the command line is argparse around this function).

Upload-aware by default (``shared/reference/mission-timeline.md``): the mission comes with a
collection schedule (one upload window per sensor, at most ``channels`` at a time) and the
holds that make it feasible. ``best`` plans for the least mission energy (flight + hover) with
:func:`~dronemule.planning.upload_aware.plan_upload_aware`, which runs several searches: the
time budget is shared among them. ``exact`` and ``paper`` keep their paths and get the holds
computed afterwards. ``ideal_upload`` is the paper's assumption A1 (instant uploads).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..energy.model import Scenario
from ..errors import InputError
from ..planning.result import Result
from ..planning.stop import MaxIterations, MaxRuntime, MultipleCriteria, StoppingCriterion
from .deployment import Deployment
from .mission import Mission, UploadModel

__all__ = ["PlanOptions", "plan_mission", "MAX_SOLVES"]

#: most planner calls of the upload-aware ``best`` search (the ideal plan included); the time
#: limit is shared among them
MAX_SOLVES = 8


@dataclass(frozen=True)
class PlanOptions:
    """How to plan a mission (the options of ``dronemule plan``, dashes as underscores).

    Attributes
    ----------
    method : {'best', 'exact', 'paper'}
        Planner; ``best`` is the route search.
    seed, candidates, tsp_backend
        As :func:`~dronemule.planning.solve.solve`.
    channels : int
        Receiver channels ``K`` of the schedule.
    speed_mps, data_bits : float, optional
        Cruise speed and bits per sensor without a ``data_bits`` of its own (default the
        scenario's).
    ideal_upload : bool
        The paper's A1: no schedule, the A1 report instead.
    ensure_a1 : bool
        Plan on regions shrunk by ``V T_n / 2`` (the 'shrink' candidate), then the holds.
    home_amsl_m, firmware
        For the exports.
    """

    method: str = "best"
    seed: int = 0
    candidates: int = 16
    tsp_backend: str = "auto"
    channels: int = 1
    speed_mps: float | None = None
    data_bits: float | None = None
    ideal_upload: bool = False
    ensure_a1: bool = False
    home_amsl_m: float = 0.0
    firmware: str = "ardupilot"

    def __post_init__(self) -> None:
        if int(self.channels) != self.channels or self.channels < 1:
            raise InputError(f"channels must be an integer >= 1, got {self.channels}",
                             field="channels")


def _share(deadline: float | None, calls_left: int, max_iterations: int | None,
           overhead: float = 0.0) -> StoppingCriterion:
    """The stopping criterion of one planner call: an equal share of the time left among the
    calls still possible (less the overhead each call was seen to take beyond its budget),
    and the iteration budget (each call, so it stays deterministic)."""
    crit: list[StoppingCriterion] = []
    if deadline is not None:
        n = max(1, calls_left)
        left = max(0.0, deadline - time.perf_counter() - n * overhead)
        crit.append(MaxRuntime(left / n))
    if max_iterations is not None:
        crit.append(MaxIterations(max_iterations))
    if not crit:
        raise InputError("a time limit or an iteration budget is needed", field="time_limit")
    return crit[0] if len(crit) == 1 else MultipleCriteria(crit)


def plan_mission(dep: Deployment, options: PlanOptions = PlanOptions(), *,
                 scenario: Scenario | None = None, time_limit: float | None = None,
                 max_iterations: int | None = None, deadline: float | None = None,
                 progress: Callable[[float, float, int], None] | None = None,
                 over: Callable[[Result], bool] | None = None) -> Mission | Result:
    """Plan ``dep`` as ``dronemule plan`` does and return the (not yet written) Mission.

    Parameters
    ----------
    dep : Deployment
        From :func:`~dronemule.mission.deployment.load_deployment`.
    options : PlanOptions
        Method, seed, channels, upload model, export settings.
    scenario : Scenario, optional
        Radio and UAV parameters (default :class:`~dronemule.energy.model.Scenario`).
    time_limit, max_iterations : optional
        Budget of the searches: seconds from this call for all of them together (default
        10 s when neither is given), and iterations per search (deterministic with a seed).
    deadline : float, optional
        ``time.perf_counter()`` time to finish by, instead of ``time_limit`` (the command line
        counts its whole process this way).
    progress : callable, optional
        ``progress(elapsed_s, best_length, iteration)`` during the ``best`` searches.
    over : callable, optional
        ``over(first_result)``: when it says the first ``best`` plan is far over the battery
        budget, that :class:`~dronemule.planning.result.Result` is returned at once (the giant
        tour of the sorties, :mod:`dronemule.planning.sorties`) instead of a Mission.
    """
    from ..mission.timeline import schedule, upload_times
    from ..planning.solve import solve
    from ..planning.upload_aware import plan_upload_aware, shrunk_problem

    o = options
    sc = Scenario() if scenario is None else scenario
    upload = UploadModel.from_scenario(sc, speed_mps=o.speed_mps, data_bits=o.data_bits)
    if deadline is None and (time_limit is not None or max_iterations is None):
        deadline = time.perf_counter() + (10.0 if time_limit is None else float(time_limit))
    problem = dep.problem

    def run(pr: Any, stop: StoppingCriterion) -> Any:
        return solve(pr, o.method, stop=stop, seed=o.seed, candidates=o.candidates,
                     progress=progress, tsp_backend=o.tsp_backend)

    common = dict(scenario=sc, speed_mps=o.speed_mps, data_bits=o.data_bits,
                  ensure_a1=o.ensure_a1, home_amsl_m=o.home_amsl_m, firmware=o.firmware)
    if o.ideal_upload:
        res = run(upload.a1_problem(problem) if o.ensure_a1 else problem,
                  _share(deadline, 1, max_iterations))
        return Mission.from_result(res, dep, **common)

    bits = dep.bits(upload.data_bits)
    tt = upload_times(bits, sc.radio)
    v, k = upload.speed_mps, int(o.channels)
    uav = sc.uav if sc.uav.speed_mps == v else dataclasses.replace(sc.uav, speed_kmh=3.6 * v)
    calls = MAX_SOLVES if o.method == "best" and not o.ensure_a1 else 1
    made, interrupted, overhead = [0], [False], [0.0]

    def solve_fn(pr: Any) -> Any:
        # after a Ctrl-C, the candidates still to come get no search (construction only)
        stop = MaxIterations(0) if interrupted[0] else _share(
            deadline, calls - made[0], max_iterations, overhead[0])
        made[0] += 1
        t0 = time.perf_counter()
        budget = stop.remaining()
        r = run(pr, stop)
        if budget != float("inf"):   # what a call takes beyond its budget (set-up, checks)
            overhead[0] = max(overhead[0], time.perf_counter() - t0 - budget + 0.05)
        interrupted[0] |= bool(r.interrupted)
        return r

    candidates: list[dict[str, Any]] = []
    if o.ensure_a1:
        depth = (bits >= 0)  # every sensor: the full shrink V T_n / 2
        res = solve_fn(shrunk_problem(problem, tt, v, depth) if np.any(tt > 0) else problem)
        res = res.for_problem(problem)
        tl = schedule(res.path, problem.centers, problem.radii, tt, v, k)
    elif o.method == "best" and not (first := solve_fn(problem)).interrupted and \
            over is not None and over(first):
        return first
    elif o.method == "best" and not first.interrupted:
        more = MAX_SOLVES - 1
        if deadline is not None:   # fewer candidates when their overhead would eat the time
            left = deadline - time.perf_counter()
            while more > 2 and left / more < 2.0 * overhead[0]:
                more -= 1
            calls = 1 + more
        plan = plan_upload_aware(problem, solve_fn, tt, v, channels=k, uav=uav,
                                 hover_power_w=sc.uav.hover_power_w,
                                 max_solves=1 + more, ideal=first)
        res, tl = plan.best.result.for_problem(problem), plan.best.timeline
        candidates = plan.report()
        if interrupted[0] and not res.interrupted:   # report the Ctrl-C on the plan written
            res = res.with_path(res.path, res.order, interrupted=True)
    elif o.method == "best":   # Ctrl-C in the first search: its plan, holds afterwards
        res = first
        tl = schedule(res.path, problem.centers, problem.radii, tt, v, k)
    else:
        res = solve_fn(problem)
        tl = schedule(res.path, problem.centers, problem.radii, tt, v, k)
    if len(tl.path) != len(res.path) or not np.array_equal(tl.path, res.path):
        res = res.with_path(tl.path, res.order)
    params: dict[str, Any] = {"upload_aware": True, "channels": k,
                              "data_bits_per_sensor": bool(
                                  dep.data_bits is not None
                                  and np.any(~np.isnan(np.asarray(dep.data_bits, float)))),
                              "hover_power_w": sc.uav.hover_power_w,
                              "holds_exact": bool(tl.exact),
                              "holds_lower_bound_s": float(tl.lower_bound_s)}
    if candidates:
        params["upload_candidates"] = candidates
    mission = Mission.from_result(res, dep, parameters=params, **common)
    return mission.replace(schedule=tl)
