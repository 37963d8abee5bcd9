"""Where and how deep inside its range each sensor's upload happens, re-simulated from the
path, the holds, the speed and the windows alone.

The serving point of a sensor is where the UAV is in the middle of its upload window (the
hold vertex when it uploads while holding); reports and exports name that point, not the
first point of the path in range.

The depth of a window is the sensor's horizontal range minus the largest distance between the
UAV and the sensor during the window. A plan whose every depth is at least ``M`` collects every
sensor along any trajectory that stays within ``M`` of the planned position at every instant
(GNSS error, corner cutting, an autopilot stopping within its waypoint radius): by the
triangle inequality that trajectory is within range throughout each window.

Along a straight leg the distance to a point is convex, so its largest value over a window is
at the window's two ends or at a vertex the UAV passes during it; that is what is evaluated.
"""

from __future__ import annotations

import numpy as np

__all__ = ["window_depths", "path_depths", "upload_points"]


def _clock(path: np.ndarray, holds: np.ndarray, speed_mps: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """Arrival and departure time at each vertex."""
    from ..planning.uploads.timeline import arrival_times

    arrive = arrival_times(path, holds, speed_mps)
    return arrive, arrive + holds


def _where(t: float, path: np.ndarray, arrive: np.ndarray, leave: np.ndarray) -> np.ndarray:
    """The UAV's position at time ``t``."""
    i = int(np.searchsorted(arrive, t, side="right")) - 1
    if i < 0:
        return path[0]
    if t <= leave[i] or i == len(path) - 1:
        return path[i]
    f = (t - leave[i]) / (arrive[i + 1] - leave[i])
    return path[i] + f * (path[i + 1] - path[i])


def window_depths(path: np.ndarray, holds_s: np.ndarray, speed_mps: float,
                  windows: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Depth (m) of each sensor's window ``windows[i] = (t_start, t_end)`` (s from take-off)
    for the sensor at ``centers[i]`` with horizontal range ``radii[i]``."""
    p = np.asarray(path, float).reshape(-1, 2)
    h = np.asarray(holds_s, float)
    arrive, leave = _clock(p, h, float(speed_mps))
    out = np.empty(len(centers))
    for i, ((t0, t1), c, r) in enumerate(zip(np.asarray(windows, float),
                                             np.asarray(centers, float), radii)):
        pts = [_where(t0, p, arrive, leave), _where(t1, p, arrive, leave)]
        inside = np.flatnonzero((arrive > t0) & (arrive < t1))
        far = max(float(np.hypot(*(q - c))) for q in pts)
        if inside.size:
            far = max(far, float(np.max(np.hypot(*(p[inside] - c).T))))
        out[i] = float(r) - far
    return out


def path_depths(path: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Depth (m) of the path's closest approach to each sensor (plans without windows)."""
    from ..planning.core.geometry import point_segment_distances

    p = np.asarray(path, float).reshape(-1, 2)
    if len(p) < 2:
        p = np.vstack([p, p])
    c = np.asarray(centers, float).reshape(-1, 2)
    return np.array([float(r) - float(np.min(point_segment_distances(q, p[:-1], p[1:])))
                     for q, r in zip(c, radii)])


def upload_points(path: np.ndarray, holds_s: np.ndarray, speed_mps: float,
                  windows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per window, the UAV's position in its middle and the path vertex it is attributed to:
    the vertex it holds at then, else the nearer end of the leg it flies (ties: the later)."""
    p = np.asarray(path, float).reshape(-1, 2)
    arrive, leave = _clock(p, np.asarray(holds_s, float), float(speed_mps))
    w = np.asarray(windows, float).reshape(-1, 2)
    pts = np.empty((len(w), 2))
    vertex = np.empty(len(w), np.int64)
    for k, (t0, t1) in enumerate(w):
        t = 0.5 * (t0 + t1)
        i = max(int(np.searchsorted(arrive, t, side="right")) - 1, 0)
        pts[k] = _where(t, p, arrive, leave)
        if t <= leave[i] or i == len(p) - 1:
            vertex[k] = i
        else:
            da = float(np.hypot(*(pts[k] - p[i])))
            db = float(np.hypot(*(pts[k] - p[i + 1])))
            vertex[k] = i if da < db else i + 1
    return pts, vertex
