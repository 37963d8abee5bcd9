"""Independent checks of plans, written without any dronemule code (shapely + numpy)."""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry import LineString, Point


def reaches_all(path, centers, radii, rel: float = 1e-7) -> np.ndarray:
    """Mask of the sensors the polyline comes within range of (shapely distances)."""
    p = np.asarray(path, float)
    geom = LineString(p) if len(p) >= 2 and np.ptp(p, axis=0).max() > 0 else Point(p[0])
    out = []
    for (x, y), r in zip(np.asarray(centers, float), np.asarray(radii, float)):
        out.append(geom.distance(Point(x, y)) <= r + rel * max(1.0, r))
    return np.asarray(out, dtype=bool)


def polyline_length(path) -> float:
    """Length of a polyline by summing segment lengths."""
    p = np.asarray(path, float)
    return float(sum(np.hypot(*(b - a)) for a, b in zip(p[:-1], p[1:])))


def flight_clock(path, holds, v):
    """Arrival and departure time at each vertex: fly at ``v``, hover ``holds[i]`` at ``i``
    (the timeline of ``shared/reference/mission-timeline.md``, rebuilt from plan.json alone)."""
    path = np.asarray(path, float)
    arr, dep = [0.0], [float(holds[0])]
    for i in range(1, len(path)):
        arr.append(dep[-1] + math.dist(path[i - 1], path[i]) / v)
        dep.append(arr[-1] + float(holds[i]))
    return np.array(arr), np.array(dep)


def position(t, path, arr, dep):
    """Where the UAV is at time ``t`` (``arr``, ``dep`` from :func:`flight_clock`)."""
    path = np.asarray(path, float)
    for i in range(len(path)):
        if t <= dep[i]:
            if t >= arr[i]:
                return path[i]
            f = (t - dep[i - 1]) / (arr[i] - dep[i - 1])
            return path[i - 1] + f * (path[i] - path[i - 1])
    return path[-1]
