"""Development planners used when :mod:`dronemule.solve` is not available.

* ``paper``: the paper's two steps. (i) the visiting order is the conventional (r = 0) TSP
  path ``u0 -> sensors -> u_{N+1}``, exact by Held-Karp up to 13 sensors (nearest neighbour +
  2-opt above); (ii) K equidistant candidate points on each circle (angles ``2 pi k / K``) and
  a shortest path through the layered graph (DP, ``O(N K^2)``). Sensors whose disk contains
  ``u0`` or ``u_{N+1}`` are collected there. FLOPs are counted as 8 per DP edge (2 sub, 2 mul,
  1 add, 1 sqrt for the distance, 1 add, 1 compare).
* ``best``: :func:`dronemule.search.search` with :class:`dronemule.stop.MaxIterations`,
  warm-started from the previous order.
"""

from __future__ import annotations

import itertools
from typing import Any, Callable

import numpy as np

from ..problem import Problem

FLOPS_PER_EDGE = 8


class Plan:
    __slots__ = ("length", "path", "flops", "order")

    def __init__(self, length: float, path: np.ndarray, flops: int, order=None) -> None:
        self.length, self.path, self.flops, self.order = float(length), path, int(flops), order


def tsp_path_order(centers: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Order of the shortest open path ``start -> all centres -> end`` (Held-Karp, N <= 13)."""
    n = centers.shape[0]
    if n == 0:
        return np.zeros(0, np.int64)
    if n > 13:
        return _nn_two_opt(centers, start, end)
    d = np.hypot(*(centers[:, None, :] - centers[None, :, :]).transpose(2, 0, 1))
    ds = np.hypot(*(centers - start).T)
    de = np.hypot(*(centers - end).T)
    full = 1 << n
    cost = np.full((full, n), np.inf)
    parent = np.full((full, n), -1, np.int64)
    for j in range(n):
        cost[1 << j, j] = ds[j]
    for mask in range(1, full):
        row = cost[mask]
        if not np.isfinite(row).any():
            continue
        for j in range(n):
            cj = row[j]
            if not np.isfinite(cj):
                continue
            nxt = ~mask & (full - 1)
            k = nxt
            while k:
                b = k & -k
                i = b.bit_length() - 1
                m2 = mask | b
                v = cj + d[j, i]
                if v < cost[m2, i]:
                    cost[m2, i] = v
                    parent[m2, i] = j
                k ^= b
    last = int(np.argmin(cost[full - 1] + de))
    order = []
    mask = full - 1
    while last >= 0:
        order.append(last)
        prev = int(parent[mask, last])
        mask ^= 1 << last
        last = prev
    return np.array(order[::-1], np.int64)


def _nn_two_opt(centers, start, end) -> np.ndarray:
    n = centers.shape[0]
    left = set(range(n))
    cur = start
    order = []
    while left:
        j = min(left, key=lambda i: float(np.hypot(*(centers[i] - cur))))
        order.append(j)
        left.remove(j)
        cur = centers[j]
    pts = lambda o: np.vstack([start, centers[o], end])  # noqa: E731
    length = lambda o: float(np.hypot(*np.diff(pts(o), axis=0).T).sum())  # noqa: E731
    best = length(order)
    improved = True
    while improved:
        improved = False
        for i, k in itertools.combinations(range(n), 2):
            cand = order[:i] + order[i:k + 1][::-1] + order[k + 1:]
            lc = length(cand)
            if lc < best - 1e-9:
                order, best, improved = cand, lc, True
    return np.array(order, np.int64)


def candidate_dp(centers: np.ndarray, radii: np.ndarray, start: np.ndarray, end: np.ndarray,
                 k: int) -> tuple[float, np.ndarray, int]:
    """Shortest path through one of ``k`` boundary points per disk, in the given order."""
    m = centers.shape[0]
    if m == 0:
        return float(np.hypot(*(end - start))), np.vstack([start, end]), 0
    ang = 2.0 * np.pi * np.arange(k) / k
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    layers = [c + r * ring for c, r in zip(centers, radii)]
    cost = np.hypot(*(layers[0] - start).T)
    back = []
    flops = FLOPS_PER_EDGE * k
    for a, b in zip(layers[:-1], layers[1:]):
        tot = cost[:, None] + np.hypot(*(a[:, None, :] - b[None, :, :]).transpose(2, 0, 1))
        arg = np.argmin(tot, axis=0)
        back.append(arg)
        cost = tot[arg, np.arange(k)]
        flops += FLOPS_PER_EDGE * k * k
    tot = cost + np.hypot(*(layers[-1] - end).T)
    flops += FLOPS_PER_EDGE * k
    j = int(np.argmin(tot))
    idx = [j]
    for arg in reversed(back):
        j = int(arg[j])
        idx.append(j)
    idx = idx[::-1]
    pts = np.vstack([start] + [layers[i][idx[i]] for i in range(m)] + [end])
    return float(np.hypot(*np.diff(pts, axis=0).T).sum()), pts, int(flops)


def make(centers: np.ndarray, start: np.ndarray, end: np.ndarray, method: str, *,
         candidates: int, max_iterations: int | None, seed: int
         ) -> Callable[[float, Any], tuple[float, Any]]:
    centers = np.asarray(centers, float).reshape(-1, 2)
    if method == "paper":
        order = tsp_path_order(centers, start, end)

        def planner(r: float, warm: Any) -> tuple[float, Any]:
            c = centers[order]
            keep = (np.hypot(*(c - start).T) > r) & (np.hypot(*(c - end).T) > r)
            length, path, fl = candidate_dp(c[keep], np.full(int(keep.sum()), float(r)),
                                            start, end, int(candidates))
            return length, Plan(length, path, fl, order[keep])
        return planner
    if method == "best":
        from ..search import search
        from ..stop import MaxIterations

        def planner(r: float, warm: Any) -> tuple[float, Any]:
            prob = Problem.from_points(centers, r, start, end, closed=False)
            init = None if warm is None or getattr(warm, "order", None) is None else warm.order
            res = search(prob, MaxIterations(int(max_iterations or 0)), seed=int(seed),
                         initial_order=init)
            path = np.vstack([start, res.waypoints, end])
            return float(res.length), Plan(res.length, path, 0, res.order)
        return planner
    raise ValueError(f"fallback planner has no method {method!r}")
