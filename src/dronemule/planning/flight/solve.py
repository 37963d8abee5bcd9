"""``solve(problem, method, stop=..., seed=...)``: the planner's single entry point.

Methods
-------
paper
    TSP order of the sensors (OR-Tools), clusters with a common intersection, K candidate
    points on each cluster boundary and an exact dynamic program over them (the paper).
exact
    The same order, with the collection points solved exactly in the continuum (SOCP).
best
    Route search over order and points together (anytime; never longer than ``exact``); the
    default, as on the command line.

The budget of ``best`` is one stopping criterion (:mod:`dronemule.planning.core.stop`); its clock
starts when ``solve`` starts, so the visiting order and the exact start count against it.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import InputError
from ..core.geometry import polyline_length
from ..core.problem import Problem
from ..core.result import Result, SolveStats
from ..core.served import first_service, prune_waypoints, simplify_path
from ..core.stop import (
    DEFAULT_RUNTIME_S,
    MaxIterations,
    MaxRuntime,
    MultipleCriteria,
    StoppingCriterion,
    criterion_of,
)
from .clusters import cluster_in_order, expand
from .ordering import tsp_order
from .points_dp import cluster_candidates, layered_dp
from .points_exact import solve_points

if TYPE_CHECKING:  # the search (numba kernels) is imported only when ``best`` runs
    from ..search import SearchParams

__all__ = ["METHODS", "DEFAULT_SECONDS", "solve", "visiting_order", "served_at_ends",
           "budget_of"]

METHODS = ("paper", "exact", "best")

#: budget of ``best`` when no criterion is given: seconds for the whole call
DEFAULT_SECONDS = DEFAULT_RUNTIME_S

#: set-up time of ``best`` per sensor on large instances (visiting order + exact points +
#: the search's preprocessing): a base plus a share per overlapping neighbour (up to 100),
#: 20% above the measurements on the 2-core machine (pair-center generator, whole process of
#: ``exact``: 5.8e-5 s at 64k structured, 9.2e-5 at 64k random with centres in ~12 other
#: disks, 1.5e-4 at 256k (~46) and 1M (~185))
SETUP_S_PER_SENSOR = 7.3e-5
SETUP_S_PER_NEIGHBOUR = 1.6e-6
#: ... checked against a time limit from this many sensors (smaller ones always fit)
SETUP_CHECK_MIN = 50_000


def served_at_ends(problem: Problem) -> np.ndarray:
    """Mask of the sensors whose region contains the start or the end (collected there),
    by the planners' strict predicate, so the final check surely agrees."""
    from ..core.geometry import in_disks

    c, r = problem.centers, problem.radii
    return (in_disks(problem.start, c, r, search=True)
            | in_disks(problem.end, c, r, search=True))


def visiting_order(problem: Problem, *, tsp_backend: str = "auto") -> tuple[np.ndarray, list]:
    """The order both ``paper`` and ``exact`` use: TSP on the sensors, then clusters.

    Returns the sensor order (cluster members consecutive) and the clusters (as lists of
    problem-level sensor indices) in visiting order.
    """
    active = np.flatnonzero(~served_at_ends(problem))
    if active.size == 0:
        return active, []
    sub = tsp_order(problem.centers[active], problem.start, problem.end, problem.closed,
                    backend=tsp_backend)
    cl = cluster_in_order(problem.centers[active], problem.radii[active], sub)
    order = active[expand(cl)]
    clusters = [[int(active[m]) for m in c.members] for c in cl]
    return order, clusters


def budget_of(stop: StoppingCriterion | None) -> tuple[float | None, int | None]:
    """``(time_limit_s, max_iterations)`` a criterion sets, for the record in ``parameters``.

    Only reads the two budget criteria (also inside :class:`MultipleCriteria`); other
    criteria leave None.
    """
    seconds: float | None = None
    iters: int | None = None
    for c in (stop.criteria if isinstance(stop, MultipleCriteria) else [stop]):
        if isinstance(c, MaxRuntime) and seconds is None:
            seconds = c.seconds
        elif isinstance(c, MaxIterations) and iters is None:
            iters = c.iterations
    return seconds, iters


def _criterion(stop: StoppingCriterion | None, time_limit: float | None,
               max_iterations: int | None) -> StoppingCriterion | None:
    """The one criterion from ``stop`` or from the deprecated shorthands (never both)."""
    if time_limit is None and max_iterations is None:
        if stop is not None and not isinstance(stop, StoppingCriterion):
            raise InputError("stop must be a stopping criterion (start(), remaining(), "
                             "__call__(best_length)), e.g. MaxRuntime(10)", field="stop")
        return stop
    if stop is not None:
        raise InputError("give the budget either as stop=... or as time_limit / "
                         "max_iterations (deprecated), not both", field="stop")
    warnings.warn("solve(time_limit=..., max_iterations=...) is deprecated: pass "
                  "stop=MaxRuntime(s), MaxIterations(n) or MultipleCriteria([...])",
                  DeprecationWarning, stacklevel=3)
    return criterion_of(time_limit, max_iterations)


def _finish(method: str, problem: Problem, pts: np.ndarray, order: np.ndarray, t0: float,
            params: dict[str, Any], **stats: Any) -> Result:
    path = simplify_path(np.vstack([problem.start[None, :], pts.reshape(-1, 2),
                                    problem.end[None, :]]))
    if method != "paper":  # the paper's method is reported as the paper defines it
        path = prune_waypoints(path, problem.centers, problem.radii)
    return Result.from_path(method, problem, path, order,
                            stats=SolveStats(seconds=time.perf_counter() - t0, **stats),
                            parameters=params)


def _accept_warm(res: Result, warm: Result | None) -> Result:
    """Keep a warm start's path when it serves this problem and is shorter (monotone D(r))."""
    if warm is None:
        return res
    wp = np.asarray(warm.path)
    if not (np.allclose(wp[0], res.problem.start) and np.allclose(wp[-1], res.problem.end)):
        return res
    if polyline_length(wp) >= res.length:
        return res
    seg, _ = first_service(wp, res.problem.centers, res.problem.radii)
    if np.any(seg < 0):
        return res
    return res.with_path(wp, warm.order, warm_start_kept=True)


def solve(problem: Problem, method: str = "best", *, stop: StoppingCriterion | None = None,
          seed: int = 0, params: SearchParams | None = None, candidates: int = 16,
          warm: Result | None = None,
          progress: Callable[[float, float, int], None] | None = None,
          tsp_backend: str = "auto", time_limit: float | None = None,
          max_iterations: int | None = None) -> Result:
    """Plan the flight for ``problem`` with ``method`` (``best``, ``exact`` or ``paper``).

    Parameters
    ----------
    method : str
        ``best`` (default, as on the command line), ``exact`` or ``paper``.
    stop : StoppingCriterion, optional
        Budget of the ``best`` search: :class:`MaxRuntime`, :class:`MaxIterations`,
        :class:`NoImprovement` or :class:`MultipleCriteria` (default ``MaxRuntime(10)``).
        Its clock starts with this call; a criterion is stateful, so use a new one per call.
    seed : int
        Seed of the route search; the same seed and iteration budget give the same plan.
    params : SearchParams, optional
        Tuning of the route search (:class:`dronemule.planning.search.SearchParams`).
    candidates : int
        K, the candidate points per region boundary of the ``paper`` method.
    warm : Result, optional
        A plan for the same deployment with smaller ranges; kept if still shorter.
    progress : callable, optional
        ``progress(elapsed_s, best_length, iteration)`` during the ``best`` search.
    tsp_backend : str
        Visiting order: ``auto``, ``ortools`` or ``greedy``.
    time_limit, max_iterations
        Deprecated shorthands for ``stop=MaxRuntime(...)`` / ``MaxIterations(...)``;
        giving them together with ``stop`` is an :class:`InputError`.
    """
    if method not in METHODS:
        raise InputError(f"unknown method {method!r} (choose from {', '.join(METHODS)})",
                         field="method")
    if candidates < 1:
        raise InputError(f"candidates must be >= 1, got {candidates}", field="candidates")
    stop = _criterion(stop, time_limit, max_iterations)
    if params is not None:
        from ..search import SearchParams

        if not isinstance(params, SearchParams):
            raise InputError(f"params must be a SearchParams, got {type(params).__name__}",
                             field="params")
    if problem.zones is not None:
        return _solve_zoned(problem, method, stop=stop, seed=seed, params=params,
                            candidates=candidates, progress=progress, tsp_backend=tsp_backend)
    t0 = time.perf_counter()
    if stop is not None:
        stop.start()  # set-up (order, exact points) counts against a time limit
        if method == "best":
            _check_setup_fits(problem, stop.remaining())
    t_lim, n_it = budget_of(stop)
    record: dict[str, Any] = {"method": method, "candidates": int(candidates), "seed": int(seed),
                              "altitude_m": problem.altitude, "closed": problem.closed,
                              "time_limit_s": t_lim, "max_iterations": n_it,
                              "tsp_backend": tsp_backend}
    if params is not None:
        record["search_params"] = dataclasses.asdict(params)
    order, clusters = visiting_order(problem, tsp_backend=tsp_backend)
    c, r = problem.centers, problem.radii
    t_order = time.perf_counter() - t0
    if method == "paper":
        from .clusters import Cluster

        layers = cluster_candidates(c, r, [Cluster(tuple(m)) for m in clusters], candidates)
        dp = layered_dp(problem.start, problem.end, layers)
        res = _finish("paper", problem, dp.points, order, t0, record, flops=dp.flops,
                      clusters=len(clusters), order_seconds=t_order)
        return _accept_warm(res, warm)
    pts, _ = solve_points(problem.start, problem.end, c[order], r[order])
    exact = _finish("exact", problem, pts, order, t0, record, clusters=len(clusters),
                    order_seconds=t_order)
    if method == "exact":
        return _accept_warm(exact, warm)
    if stop is None:
        stop = MaxRuntime(max(0.0, DEFAULT_SECONDS - (time.perf_counter() - t0)))
    return _solve_best(problem, exact, t0, seed, stop, params, warm, progress, record)


#: share of the time left that the search in open airspace gets when there are zones (the
#: rest goes to the routing and the local search with routed distances)
ZONED_SEARCH_SHARE = 0.7


def _solve_zoned(problem: Problem, method: str, *, stop: StoppingCriterion | None, seed: int,
                 params: SearchParams | None, candidates: int,
                 progress: Callable[[float, float, int], None] | None,
                 tsp_backend: str) -> Result:
    """``solve`` with no-fly zones: the search on the free disks in open airspace, then every
    leg routed around the zones and a local search with routed distances
    (:mod:`dronemule.planning.flight.zoned`)."""
    from ..core.stop import Budget
    from .zoned import free_problem, zoned_path

    t0 = time.perf_counter()
    budget = Budget.of(MaxRuntime(DEFAULT_SECONDS) if stop is None else stop)
    free = free_problem(problem)   # InfeasibleError: a sensor with nothing left of its region
    seconds = None
    if budget.deadline is not None:
        seconds = ZONED_SEARCH_SHARE * budget.seconds_left()
    sub = criterion_of(seconds, budget.iterations)
    res = solve(free.with_zones(None), method, stop=sub, seed=seed, params=params,
                candidates=candidates, progress=progress, tsp_backend=tsp_backend)
    path, order, routing = zoned_path(problem, free, res.path,
                                      deadline=budget.deadline or math.inf,
                                      improve=method != "paper")
    stats = dataclasses.replace(res.stats, seconds=time.perf_counter() - t0)
    record = {**res.parameters, "zones": len(problem.zones.polygons) if problem.zones else 0,
              "routing": routing}
    return Result.from_path(method, problem, path, order, stats=stats, parameters=record)


def _check_setup_fits(problem: Problem, seconds: float) -> None:
    """Refuse a time limit that the set-up alone would overrun (reported, not overrun)."""
    n = problem.n
    if n < SETUP_CHECK_MIN or not math.isfinite(seconds):
        return
    from ..search.reduce import overlap_degree

    ov = min(100.0, overlap_degree(problem.centers, problem.radii))
    need = 1.2 * (SETUP_S_PER_SENSOR + SETUP_S_PER_NEIGHBOUR * ov) * n
    if need > seconds:
        raise InputError(
            f"the set-up of the search for {n:,} sensors (visiting order and exact points) "
            f"takes about {need:.0f} s, more than the {seconds:.0f} s left of the time limit; "
            f"give at least {math.ceil(1.25 * need)} s, or use the exact method",
            field="time_limit")


def _solve_best(problem: Problem, exact: Result, t0: float, seed: int,
                stop: StoppingCriterion, params: SearchParams | None, warm: Result | None,
                progress: Callable[[float, float, int], None] | None,
                record: dict[str, Any]) -> Result:
    from ..search import SearchParams, search

    init = exact.order
    if warm is not None and len(warm.order):
        init = warm.order
    sr = search(problem, stop, seed=seed, initial_order=init, progress=progress,
                params=SearchParams() if params is None else params)
    res = _finish("best", problem, sr.waypoints, np.asarray(sr.order, dtype=np.int64), t0,
                  record, iterations=int(sr.iterations), interrupted=bool(sr.interrupted),
                  exact_length_m=exact.length, history=tuple(sr.history[-50:]))
    if not res.feasible or res.length > exact.length:
        res = res.with_path(exact.path, exact.order, seconds=time.perf_counter() - t0,
                            kept_exact=True)
    return _accept_warm(res, warm)
