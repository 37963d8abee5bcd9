"""The result of planning: the flight path, the order, who is served where, and statistics.

A :class:`Result` is immutable and never trusts a solver about coverage: the service of every
sensor (first segment within range and the first point of it) is recomputed from the path.
:class:`SolveStats` is the typed record of how the plan was found (time, iterations, FLOPs,
stages); its :meth:`SolveStats.to_dict` is the ``stats`` object of ``plan.json``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .geometry import polyline_length
from .problem import Problem
from .served import first_service

__all__ = ["Result", "SolveStats"]


@dataclass(frozen=True)
class SolveStats:
    """How a plan was found (every figure optional except the four common ones).

    Attributes
    ----------
    seconds : float
        Wall-clock time of the ``solve`` call.
    iterations : int
        Route-search iterations (``best`` only).
    flops : int
        Floating-point operations of the paper's discrete DP (``paper`` only).
    interrupted : bool
        True when Ctrl-C stopped the search (the path is the best found until then).
    clusters : int, optional
        Clusters of regions with a common intersection in the visiting order
        (``paper``, ``exact``).
    order_seconds : float, optional
        Time spent on the visiting order (``paper``, ``exact``).
    exact_length_m : float, optional
        Length of the ``exact`` plan the ``best`` search started from.
    history : tuple of (seconds, length)
        The last improvements of the ``best`` search (at most 50).
    kept_exact : bool
        The ``best`` search did not beat ``exact``, whose path was kept.
    warm_start_kept : bool
        The warm start's path was kept (still serving and shorter).
    """

    seconds: float = 0.0
    iterations: int = 0
    flops: int = 0
    interrupted: bool = False
    clusters: int | None = None
    order_seconds: float | None = None
    exact_length_m: float | None = None
    history: tuple[tuple[float, float], ...] | None = None
    kept_exact: bool = False
    warm_start_kept: bool = False

    def to_dict(self) -> dict[str, Any]:
        """The ``stats`` of ``plan.json``: the four common figures, then those that apply."""
        d: dict[str, Any] = {"seconds": float(self.seconds), "iterations": int(self.iterations),
                             "flops": int(self.flops), "interrupted": bool(self.interrupted)}
        if self.clusters is not None:
            d["clusters"] = int(self.clusters)
        if self.order_seconds is not None:
            d["order_seconds"] = float(self.order_seconds)
        if self.exact_length_m is not None:
            d["exact_length_m"] = float(self.exact_length_m)
        if self.history is not None:
            d["history"] = [[float(v) for v in h] for h in self.history]
        if self.kept_exact:
            d["kept_exact"] = True
        if self.warm_start_kept:
            d["warm_start_kept"] = True
        return d


def _stat(name: str, doc: str) -> Any:
    """A read-only property of a :class:`Result` forwarding ``stats.<name>``."""
    return property(lambda self: getattr(self.stats, name), doc=doc)


@dataclass(frozen=True, eq=False)
class Result:
    """A planned flight and how it was found.

    Attributes
    ----------
    method : str
        ``paper``, ``exact`` or ``best``.
    problem : Problem
        The problem it solves.
    path : array (P, 2)
        The whole flight, start first and end last.
    order : array
        Sensor indices in the visiting order the method used (sensors collected at the
        start or end are not in it).
    segment, served_at : arrays (N,), (N, 2)
        First segment ``path[k] -> path[k+1]`` within range of each sensor, and the first
        point of it within range (recomputed from ``path``, never taken from a solver).
    stats : SolveStats
        Time, iterations, FLOPs and method-specific figures.
    parameters : dict
        Everything needed to rerun it.
    """

    method: str
    problem: Problem
    path: np.ndarray
    order: np.ndarray
    segment: np.ndarray
    served_at: np.ndarray
    stats: SolveStats = field(default_factory=SolveStats)
    parameters: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_path(cls, method: str, problem: Problem, path: np.ndarray, order: np.ndarray, *,
                  stats: SolveStats | None = None,
                  parameters: dict[str, Any] | None = None) -> Result:
        """Build a result, computing the service of every sensor from the path itself."""
        p = np.asarray(path, float).reshape(-1, 2).copy()
        p.setflags(write=False)
        seg, at = first_service(p, problem.centers, problem.radii)
        return cls(method, problem, p, np.asarray(order, dtype=np.int64), seg, at,
                   SolveStats() if stats is None else stats, dict(parameters or {}))

    def for_problem(self, problem: Problem) -> Result:
        """The same flight judged against another problem on the same sensors.

        Used when a plan was made for modified ranges (``--ensure-a1`` shrinks them, the range
        sweep varies them): the service is recomputed for ``problem``; statistics and
        parameters are kept.
        """
        if problem is self.problem:
            return self
        return Result.from_path(self.method, problem, self.path, self.order, stats=self.stats,
                                parameters=self.parameters)

    def with_path(self, path: np.ndarray, order: np.ndarray, **stats: Any) -> Result:
        """Another flight for the same problem, with the statistics updated by ``stats``."""
        return Result.from_path(self.method, self.problem, path, order,
                                stats=dataclasses.replace(self.stats, **stats),
                                parameters=self.parameters)

    seconds = _stat("seconds", "Wall-clock time of the ``solve`` call (``stats.seconds``).")
    iterations = _stat("iterations", "Route-search iterations (``stats.iterations``).")
    flops = _stat("flops", "FLOPs of the paper's DP (``stats.flops``).")
    interrupted = _stat("interrupted",
                        "Whether Ctrl-C stopped the search (``stats.interrupted``).")

    @property
    def length(self) -> float:
        """Length of the path in metres, recomputed."""
        return polyline_length(self.path)

    @property
    def feasible(self) -> bool:
        """Whether the path comes within range of every sensor (and, with zones, no leg
        enters a buffered zone or leaves the fence)."""
        if not np.all(self.segment >= 0):
            return False
        z = self.problem.zones
        return z is None or not bool(np.any(z.router.blocked(self.path[:-1], self.path[1:])))

    @property
    def waypoints(self) -> np.ndarray:
        """The path without its start and end."""
        return self.path[1:-1]

    def to_dict(self) -> dict[str, Any]:
        """The planner's part of ``plan.json`` (the README lists the fields)."""
        pr = self.problem
        sensors = []
        for i in range(pr.n):
            k = int(self.segment[i])
            sensors.append({
                "id": pr.ids[i], "x": float(pr.centers[i, 0]), "y": float(pr.centers[i, 1]),
                "range_m": float(pr.ranges[i]), "segment": k,
                "served_at": None if k < 0 else [float(v) for v in self.served_at[i]],
            })
        return {
            "method": self.method,
            "closed": bool(pr.closed),
            "start": [float(v) for v in pr.start],
            "end": [float(v) for v in pr.end],
            "path": [[float(x), float(y)] for x, y in self.path],
            "length_m": self.length,
            "feasible": self.feasible,
            "sensors": sensors,
            "order": [pr.ids[i] for i in self.order],
            "stats": self.stats.to_dict(),
            "parameters": dict(self.parameters),
        }
