"""Sweep (boustrophedon) start tours for densely overlapping instances.

When the disks cover the area many times over (the pair-center generator at n >= 256k covers
its square 46-185 times), a good tour is a lawn-mower pattern whose track spacing exploits the
radii, not a TSP through scattered turning points: the reduction of :mod:`.reduce` ends 34%
above pair-center at n = 1M, a sweep 0.5% below it. The sweep here cuts the bounding box of the
centres into an even number of parallel strips plus one return column, orders the disks strip
by strip (alternating direction, the column last, so the cycle closes without an empty return
leg), opens the cycle at the cheapest place for the start and the end, and solves the collection
points exactly (:func:`..points_exact.solve_points`). The track spacing is chosen by a golden
section search over a range of multiples of the median radius (the length is unimodal in it on
the families measured), for strips in x and in y.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..core.geometry import polyline_length, seg_d2
from ..flight.points_exact import solve_points

#: track spacing searched, in multiples of the median essential radius (measured optimum:
#: 2.2 at n = 1M, 2.4 at n = 256k of the pair-center generator)
WIDTH_RANGE = (1.5, 3.2)
#: golden-section evaluations of the spacing per orientation
WIDTH_EVALS = 6


@dataclass(frozen=True)
class SweepTour:
    """A sweep start: disk order (indices into the disks given), exact points, length."""

    order: np.ndarray
    points: np.ndarray
    length: float
    width: float
    axis: int


def sweep_cycle(centers: np.ndarray, width: float, axis: int = 0) -> np.ndarray:
    """Cyclic order of the disks by strips of ``width`` across ``axis`` (0: strips run along x).

    The strips tile the bounding box of the centres (their number is made even so that the last
    strip ends on the side of the return column); the column, one strip wide along the low edge
    of the other axis, is swept back to the first strip, so the cycle has no empty leg.
    """
    c = np.asarray(centers, float).reshape(-1, 2)
    n = c.shape[0]
    if n <= 2:
        return np.arange(n, dtype=np.int64)
    u = c[:, axis]          # along the strips
    v = c[:, 1 - axis]      # across the strips
    u0, u1 = float(u.min()), float(u.max())
    v0, v1 = float(v.min()), float(v.max())
    span = max(v1 - v0, 1e-300)
    S = max(2, 2 * round(span / max(width, 1e-300) / 2.0))
    h = span / S
    col = u < u0 + min(h, 0.5 * (u1 - u0))
    strip = np.minimum(((v - v0) / h).astype(np.int64), S - 1)
    main = np.flatnonzero(~col)
    key_u = np.where(strip[main] % 2 == 0, u[main], -u[main])
    main = main[np.lexsort((key_u, strip[main]))]
    back = np.flatnonzero(col)
    back = back[np.argsort(-v[back], kind="stable")]
    return np.concatenate([main, back]).astype(np.int64)


def open_cycle(order: np.ndarray, centers: np.ndarray, start: np.ndarray,
               end: np.ndarray) -> np.ndarray:
    """The cycle ``order`` cut at the edge where start -> ... -> end costs least (by centres)."""
    o = np.asarray(order, np.int64)
    if o.size <= 1:
        return o
    p = np.asarray(centers, float)[o]
    q = np.roll(p, -1, axis=0)  # q[i] follows p[i] in the cycle
    cut = (np.hypot(*(np.asarray(start, float) - q).T) + np.hypot(*(p - np.asarray(end, float)).T)
           - np.hypot(*(q - p).T))
    i = int(np.argmin(cut))
    return np.roll(o, -(i + 1))


def sweep_tour(centers: np.ndarray, radii: np.ndarray, start: np.ndarray, end: np.ndarray,
               width: float, axis: int = 0) -> SweepTour:
    """The sweep of ``width`` across ``axis`` as a path start -> end with exact points."""
    c = np.ascontiguousarray(centers, float).reshape(-1, 2)
    r = np.ascontiguousarray(radii, float).reshape(-1)
    s = np.asarray(start, float)
    e = np.asarray(end, float)
    order = open_cycle(sweep_cycle(c, width, axis), c, s, e)
    pts, _ = solve_points(s, e, c[order], r[order])
    pts = np.asarray(pts, float).reshape(-1, 2)
    length = polyline_length(np.vstack([s[None], pts, e[None]]))
    return SweepTour(order, pts, float(length), float(width), int(axis))


def best_sweep(centers: np.ndarray, radii: np.ndarray, start: np.ndarray, end: np.ndarray,
               out_of_time: Callable[[float], bool] = lambda seconds: False,
               evals: int = WIDTH_EVALS,
               report: Callable[[float], None] | None = None) -> SweepTour | None:
    """The shortest sweep over both orientations, the spacing by golden-section search.

    ``out_of_time(seconds)`` is asked before each evaluation but the first, with the duration
    of the last one (an exact point solve, ~7 s at 310k disks); the best sweep so far is
    returned; ``report(best_length)`` after each.
    """
    r = np.asarray(radii, float).reshape(-1)
    if r.size < 3:
        return None
    med = float(np.median(r))
    best: SweepTour | None = None
    last = [0.0]  # duration of the last evaluation
    g = (math.sqrt(5.0) - 1.0) / 2.0
    for axis in (0, 1):
        cache: dict[float, float] = {}

        def f(x: float, cache: dict[float, float] = cache, axis: int = axis) -> float:
            nonlocal best
            if x not in cache:
                if best is not None and out_of_time(last[0]):
                    raise TimeoutError
                t0 = time.perf_counter()
                t = sweep_tour(centers, r, start, end, x * med, axis)
                last[0] = time.perf_counter() - t0
                cache[x] = t.length
                if best is None or t.length < best.length:
                    best = t
                if report is not None:
                    report(best.length)
            return cache[x]

        a, b = WIDTH_RANGE
        x1 = b - g * (b - a)
        x2 = a + g * (b - a)
        try:
            f1, f2 = f(x1), f(x2)
            for _ in range(max(0, evals - 2)):
                if f1 <= f2:
                    b, x2, f2 = x2, x1, f1
                    x1 = b - g * (b - a)
                    f1 = f(x1)
                else:
                    a, x1, f1 = x1, x2, f2
                    x2 = a + g * (b - a)
                    f2 = f(x2)
        except TimeoutError:
            break
    return best


def turning_only(start: np.ndarray, points: np.ndarray, end: np.ndarray,
                 tol: float) -> np.ndarray:
    """Indices of the waypoints to keep: a waypoint is dropped when it lies within ``tol`` of
    the segment from the last kept waypoint to the next one (the path moves by at most ``tol``,
    so with ``tol`` far below the coverage tolerance every disk stays served)."""
    P = np.vstack([np.asarray(start, float)[None], np.asarray(points, float).reshape(-1, 2),
                   np.asarray(end, float)[None]])
    return _turning_kernel(P, float(tol))


@njit(cache=True)
def _turning_kernel(P: np.ndarray, tol: float) -> np.ndarray:
    """The scan of :func:`turning_only` (indices into the waypoints, i.e. P[1:-1]): waypoint i
    is dropped when it and every waypoint dropped since the last kept one lie within ``tol``
    of the segment last kept -> i + 1 (runs of at most 64, so the scan stays linear)."""
    m = P.shape[0] - 2
    keep = np.empty(m, np.int64)
    k = 0
    last = 0
    tol2 = tol * tol
    for i in range(1, m + 1):
        ok = i - last <= 64
        j = last + 1
        while ok and j <= i:
            ok = seg_d2(P[last, 0], P[last, 1], P[i + 1, 0], P[i + 1, 1], P[j, 0], P[j, 1]) <= tol2
            j += 1
        if not ok:
            keep[k] = i - 1
            k += 1
            last = i
    return keep[:k]
