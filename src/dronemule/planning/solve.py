"""``solve(problem, method, ...)``: the planner's single entry point.

Methods
-------
paper
    TSP order of the sensors (OR-Tools), clusters with a common intersection, K candidate
    points on each cluster boundary and an exact dynamic program over them (the paper).
exact
    The same order, with the collection points solved exactly in the continuum (SOCP).
best
    Route search over order and points together (anytime; never longer than ``exact``).
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np

from .clusters import cluster_in_order, expand
from ..errors import InputError
from .ordering import tsp_order
from .points_dp import cluster_candidates, layered_dp
from .points_exact import solve_points
from .problem import Problem
from .served import first_service, path_length, prune_waypoints, simplify_path
from .result import Result
from .stop import MaxIterations, MaxRuntime, MultipleCriteria, StoppingCriterion

METHODS = ("paper", "exact", "best")


def served_at_ends(problem: Problem) -> np.ndarray:
    """Mask of the sensors whose region contains the start or the end (collected there)."""
    c, r = problem.centers, problem.radii
    slack = 1e-9 * np.maximum(1.0, r)
    ds = np.linalg.norm(c - problem.start, axis=1)
    de = np.linalg.norm(c - problem.end, axis=1)
    return (ds <= r + slack) | (de <= r + slack)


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


def _finish(method: str, problem: Problem, pts: np.ndarray, order: np.ndarray, t0: float,
            **kw: Any) -> Result:
    path = simplify_path(np.vstack([problem.start[None, :], pts.reshape(-1, 2),
                                    problem.end[None, :]]))
    if method != "paper":  # the paper's method is reported as the paper defines it
        path = prune_waypoints(path, problem.centers, problem.radii)
    return Result.from_path(method, problem, path, order,
                            seconds=time.perf_counter() - t0, **kw)


def _accept_warm(res: Result, warm: Result | None) -> Result:
    """Keep a warm start's path when it serves this problem and is shorter (monotone D(r))."""
    if warm is None:
        return res
    wp = np.asarray(warm.path)
    if not (np.allclose(wp[0], res.problem.start) and np.allclose(wp[-1], res.problem.end)):
        return res
    if path_length(wp) >= res.length:
        return res
    seg, _ = first_service(wp, res.problem.centers, res.problem.radii)
    if np.any(seg < 0):
        return res
    stats = dict(res.stats, warm_start_kept=True)
    return Result.from_path(res.method, res.problem, wp, warm.order, flops=res.flops,
                            seconds=res.seconds, iterations=res.iterations,
                            interrupted=res.interrupted, stats=stats,
                            parameters=res.parameters)


def solve(problem: Problem, method: str = "exact", *, candidates: int = 16, seed: int = 0,
          time_limit: float | None = None, max_iterations: int | None = None,
          stop: StoppingCriterion | None = None, warm: Result | None = None,
          progress: Callable[[float, float, int], None] | None = None,
          tsp_backend: str = "auto") -> Result:
    """Plan the flight for ``problem`` with ``method`` (``paper``, ``exact`` or ``best``).

    Parameters
    ----------
    candidates : int
        K, the candidate points per region boundary of the ``paper`` method.
    seed : int
        Seed of the route search; the same seed and iteration budget give the same plan.
    time_limit, max_iterations, stop
        Budget of the ``best`` search (a criterion from :mod:`dronemule.stop`, or the
        shorthands); with none given, 10 s.
    warm : Result, optional
        A plan for the same deployment with smaller ranges; kept if still shorter.
    progress : callable, optional
        ``progress(elapsed_s, best_length, iteration)`` during the ``best`` search.
    """
    if method not in METHODS:
        raise InputError(f"unknown method {method!r} (choose from {', '.join(METHODS)})",
                         field="method")
    if candidates < 1:
        raise InputError(f"candidates must be >= 1, got {candidates}", field="candidates")
    t0 = time.perf_counter()
    params: dict[str, Any] = {"method": method, "candidates": int(candidates), "seed": int(seed),
                              "altitude_m": problem.altitude, "closed": problem.closed,
                              "time_limit_s": time_limit, "max_iterations": max_iterations,
                              "tsp_backend": tsp_backend}
    order, clusters = visiting_order(problem, tsp_backend=tsp_backend)
    c, r = problem.centers, problem.radii
    t_order = time.perf_counter() - t0
    if method == "paper":
        from .clusters import Cluster

        layers = cluster_candidates(c, r, [Cluster(tuple(m)) for m in clusters], candidates)
        dp = layered_dp(problem.start, problem.end, layers)
        res = _finish("paper", problem, dp.points, order, t0, flops=dp.flops,
                      stats={"clusters": len(clusters), "order_seconds": t_order},
                      parameters=params)
        return _accept_warm(res, warm)
    pts, _ = solve_points(problem.start, problem.end, c[order], r[order])
    exact = _finish("exact", problem, pts, order, t0,
                    stats={"clusters": len(clusters), "order_seconds": t_order},
                    parameters=params)
    if method == "exact":
        return _accept_warm(exact, warm)
    return _solve_best(problem, exact, t0, seed, time_limit, max_iterations, stop, warm,
                       progress, params)


def _solve_best(problem: Problem, exact: Result, t0: float, seed: int,
                time_limit: float | None, max_iterations: int | None,
                stop: StoppingCriterion | None, warm: Result | None,
                progress: Callable[[float, float, int], None] | None,
                params: dict[str, Any]) -> Result:
    from .search import search

    if stop is None:
        crit: list[StoppingCriterion] = []
        if time_limit is not None:
            elapsed = time.perf_counter() - t0
            crit.append(MaxRuntime(max(0.0, time_limit - elapsed)))
        if max_iterations is not None:
            crit.append(MaxIterations(max_iterations))
        if not crit:
            crit.append(MaxRuntime(10.0))
        stop = crit[0] if len(crit) == 1 else MultipleCriteria(crit)
    init = exact.order
    if warm is not None and len(warm.order):
        init = warm.order
    sr = search(problem, stop, seed=seed, initial_order=init, progress=progress)
    res = _finish("best", problem, sr.waypoints, np.asarray(sr.order, dtype=np.int64), t0,
                  iterations=int(sr.iterations), interrupted=bool(sr.interrupted),
                  stats={"exact_length_m": exact.length, "history": sr.history[-50:]},
                  parameters=params)
    if not res.feasible or res.length > exact.length:
        res = Result.from_path("best", problem, exact.path, exact.order,
                               seconds=time.perf_counter() - t0, iterations=res.iterations,
                               interrupted=res.interrupted,
                               stats=dict(res.stats, kept_exact=True), parameters=params)
    return _accept_warm(res, warm)
