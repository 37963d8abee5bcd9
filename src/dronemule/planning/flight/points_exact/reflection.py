"""Exact one-disk moves of the exact solver: reflection points and the Gauss-Seidel sweep.

The best point of one disk between two fixed points is the core's
:func:`dronemule.planning.core.geometry.reflection_point_in_disk` (the one reflection kernel,
clipped into the disk so that the solver's points are feasible in floating point); this module
vectorises it and sweeps reflection moves along a
path (never lengthening it). Part of :mod:`dronemule.planning.flight.points_exact`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...core.geometry import clip_to_disk, reflection_point_in_disk


@njit(cache=True, nogil=True, error_model="numpy")
def _reflect_many(p: np.ndarray, q: np.ndarray, c: np.ndarray, r: np.ndarray,
                  out: np.ndarray, cost: np.ndarray) -> None:
    for k in range(r.shape[0]):
        x, y = reflection_point_in_disk(p[k, 0], p[k, 1], q[k, 0], q[k, 1], c[k, 0], c[k, 1], r[k])
        out[k, 0] = x
        out[k, 1] = y
        cost[k] = math.hypot(p[k, 0] - x, p[k, 1] - y) + math.hypot(x - q[k, 0], y - q[k, 1])


def reflection_point(p: np.ndarray, q: np.ndarray, c: np.ndarray, r: float) -> np.ndarray:
    """Point of the closed disk ``(c, r)`` minimising ``||p - x|| + ||x - q||``.

    If the segment ``pq`` meets the disk, the answer is the point of the segment closest to
    ``c`` (the detour is zero); otherwise it is the boundary point satisfying the reflection
    law (the core's :func:`~dronemule.planning.core.geometry.reflection_point`, a safeguarded
    Newton iteration on the angle between the directions of ``p`` and ``q``).

    Parameters
    ----------
    p, q : array_like, shape (2,)
        The fixed neighbours (previous and next waypoints).
    c : array_like, shape (2,)
        Disk centre.
    r : float
        Disk radius (``>= 0``; 0 returns ``c``).

    Returns
    -------
    numpy.ndarray, shape (2,)
        The optimal point, with ``||x - c|| <= r`` exactly in floating point.
    """
    x, y = reflection_point_in_disk(float(p[0]), float(p[1]), float(q[0]), float(q[1]),
                                    float(c[0]), float(c[1]), float(r))
    return np.array([x, y])


def reflection_points(p: np.ndarray, q: np.ndarray, centers: np.ndarray,
                      radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`reflection_point` with broadcasting.

    Parameters
    ----------
    p, q : array_like, shape (K, 2) or (2,)
        Previous and next points.
    centers : array_like, shape (K, 2) or (2,)
        Disk centres.
    radii : array_like, shape (K,) or scalar
        Disk radii (``>= 0``).

    Returns
    -------
    points : numpy.ndarray, shape (K, 2)
        Optimal point of each disk.
    lengths : numpy.ndarray, shape (K,)
        ``||p - x|| + ||x - q||`` at those points (subtract ``||p - q||`` for the detour).
    """
    p = np.atleast_2d(np.asarray(p, dtype=np.float64))
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    c = np.atleast_2d(np.asarray(centers, dtype=np.float64))
    r = np.atleast_1d(np.asarray(radii, dtype=np.float64))
    k = max(p.shape[0], q.shape[0], c.shape[0], r.shape[0])
    p = np.ascontiguousarray(np.broadcast_to(p, (k, 2)))
    q = np.ascontiguousarray(np.broadcast_to(q, (k, 2)))
    c = np.ascontiguousarray(np.broadcast_to(c, (k, 2)))
    r = np.ascontiguousarray(np.broadcast_to(r, (k,)))
    out = np.empty((k, 2))
    cost = np.empty(k)
    _reflect_many(p, q, c, r, out, cost)
    return out, cost


@njit(cache=True, nogil=True, error_model="numpy")
def clip_all(u: np.ndarray, c: np.ndarray, r: np.ndarray) -> None:
    for i in range(r.shape[0]):
        x, y = clip_to_disk(u[i, 0], u[i, 1], c[i, 0], c[i, 1], r[i])
        u[i, 0] = x
        u[i, 1] = y


@njit(cache=True, nogil=True, error_model="numpy")
def sweep(a: np.ndarray, b: np.ndarray, u: np.ndarray, c: np.ndarray, r: np.ndarray,
           forward: bool) -> None:
    """One Gauss-Seidel pass of exact single-point moves; never lengthens the path."""
    m = r.shape[0]
    for k in range(m):
        i = k if forward else m - 1 - k
        if i == 0:
            px, py = a[0], a[1]
        else:
            px, py = u[i - 1, 0], u[i - 1, 1]
        if i == m - 1:
            qx, qy = b[0], b[1]
        else:
            qx, qy = u[i + 1, 0], u[i + 1, 1]
        x, y = reflection_point_in_disk(px, py, qx, qy, c[i, 0], c[i, 1], r[i])
        old = math.hypot(px - u[i, 0], py - u[i, 1]) + math.hypot(u[i, 0] - qx, u[i, 1] - qy)
        new = math.hypot(px - x, py - y) + math.hypot(x - qx, y - qy)
        if new <= old:
            u[i, 0] = x
            u[i, 1] = y
