"""Independent checks of plans, written without any dronemule code (shapely + numpy)."""

from __future__ import annotations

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
