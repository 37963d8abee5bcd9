"""The result of planning: the flight path, the order, who is served where, statistics."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .problem import Problem
from .served import first_service, path_length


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
    flops : int
        Floating-point operations of the paper's discrete DP (0 for other methods).
    seconds, iterations : float, int
        Wall-clock time and search iterations.
    interrupted : bool
        True when Ctrl-C stopped the search (the path is the best found until then).
    stats : dict
        Method-specific figures (e.g. lengths of the stages).
    parameters : dict
        Everything needed to rerun it.
    """

    method: str
    problem: Problem
    path: np.ndarray
    order: np.ndarray
    segment: np.ndarray
    served_at: np.ndarray
    flops: int = 0
    seconds: float = 0.0
    iterations: int = 0
    interrupted: bool = False
    stats: dict[str, Any] = field(default_factory=dict)
    parameters: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_path(cls, method: str, problem: Problem, path: np.ndarray, order: np.ndarray,
                  **kw: Any) -> "Result":
        """Build a result, computing the service of every sensor from the path itself."""
        p = np.asarray(path, float).reshape(-1, 2).copy()
        p.setflags(write=False)
        seg, at = first_service(p, problem.centers, problem.radii)
        return cls(method, problem, p, np.asarray(order, dtype=np.int64), seg, at, **kw)

    @property
    def length(self) -> float:
        """Length of the path in metres, recomputed."""
        return path_length(self.path)

    @property
    def feasible(self) -> bool:
        """Whether the path comes within range of every sensor."""
        return bool(np.all(self.segment >= 0))

    @property
    def waypoints(self) -> np.ndarray:
        """The path without its start and end."""
        return self.path[1:-1]

    def to_dict(self) -> dict[str, Any]:
        """The ``plan.json`` document (see the README for the fields)."""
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
            "stats": {"seconds": self.seconds, "iterations": self.iterations,
                      "flops": self.flops, "interrupted": self.interrupted, **self.stats},
            "parameters": dict(self.parameters),
        }
