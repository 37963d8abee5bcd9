"""Order of visit: the conventional TSP on the sensor positions (paper, step i).

Backends: OR-Tools routing (the paper's solver) bounded by a solution count so that the
order is deterministic, and a scalable space-filling-curve + 2-opt/Or-opt backend for large
deployments where a full distance matrix would not fit.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

#: above this many points OR-Tools is replaced by the scalable backend
ORTOOLS_MAX_N = 800


def tsp_order(points: np.ndarray, start: np.ndarray, end: np.ndarray, closed: bool, *,
              backend: str = "auto", solution_limit: int | None = None, seed: int = 0) -> np.ndarray:
    """Order (indices into ``points``) of a short path start -> points -> end.

    Parameters
    ----------
    points : array (N, 2)
        Points to visit.
    start, end : array (2,)
        Fixed end points of the path; for ``closed`` the tour returns to ``start``.
    backend : {"auto", "ortools", "greedy"}
        ``auto`` uses OR-Tools up to :data:`ORTOOLS_MAX_N` points, else ``greedy``.
    solution_limit : int, optional
        0 (default): OR-Tools local search run to a local optimum; > 0: guided local search
        bounded by this many solutions. Both are deterministic (no wall-clock limit).
    """
    pts = np.asarray(points, float).reshape(-1, 2)
    n = len(pts)
    if n <= 1:
        return np.arange(n)
    if backend == "auto":
        backend = "ortools" if n <= ORTOOLS_MAX_N else "greedy"
    if backend == "ortools":
        if solution_limit is None:
            solution_limit = 0
        return _ortools_order(pts, start, end, closed, solution_limit)
    if backend == "greedy":
        return _greedy_order(pts, start, end, closed)
    raise ValueError(f"unknown TSP backend {backend!r}")


def _ortools_order(pts: np.ndarray, start: np.ndarray, end: np.ndarray, closed: bool,
                   solution_limit: int) -> np.ndarray:
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    n = len(pts)
    allp = np.vstack([pts, start[None, :], end[None, :]])
    d = np.linalg.norm(allp[:, None, :] - allp[None, :, :], axis=2)
    scale = 1e7 / max(float(d.max()), 1e-300)
    dm = np.rint(d * scale).astype(np.int64)
    s_node, e_node = n, n + 1
    if closed:
        manager = pywrapcp.RoutingIndexManager(n + 1, 1, s_node)
    else:
        manager = pywrapcp.RoutingIndexManager(n + 2, 1, [s_node], [e_node])
    routing = pywrapcp.RoutingModel(manager)
    if closed:  # node ids 0..n (n = depot); drop the duplicate end row/column
        dm = dm[: n + 1, : n + 1]
    cb = routing.RegisterTransitMatrix(dm.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(cb)
    prm = pywrapcp.DefaultRoutingSearchParameters()
    prm.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    if solution_limit > 0:
        prm.local_search_metaheuristic = (
            routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH)
        prm.solution_limit = int(solution_limit)
    sol = routing.SolveWithParameters(prm)
    if sol is None:  # pragma: no cover - OR-Tools always finds a path here
        return _greedy_order(pts, start, end, closed)
    order = []
    idx = routing.Start(0)
    while not routing.IsEnd(idx):
        node = manager.IndexToNode(idx)
        if node < n:
            order.append(node)
        idx = sol.Value(routing.NextVar(idx))
    return np.asarray(order, dtype=np.int64)


def _hilbert_keys(pts: np.ndarray, bits: int = 16) -> np.ndarray:
    lo = pts.min(axis=0)
    span = max(float((pts.max(axis=0) - lo).max()), 1e-300)
    g = np.clip(((pts - lo) / span * (2**bits - 1)).astype(np.int64), 0, 2**bits - 1)
    x, y = g[:, 0].copy(), g[:, 1].copy()
    d = np.zeros(len(pts), dtype=np.int64)
    s = 2 ** (bits - 1)
    while s > 0:
        rx = (x & s) > 0
        ry = (y & s) > 0
        d += s * s * ((3 * rx) ^ ry)
        swap = ~ry
        flip = swap & rx
        x = np.where(flip, s - 1 - x, x)
        y = np.where(flip, s - 1 - y, y)
        x, y = np.where(swap, y, x), np.where(swap, x, y)
        s //= 2
    return d


def _greedy_order(pts: np.ndarray, start: np.ndarray, end: np.ndarray, closed: bool) -> np.ndarray:
    """Space-filling-curve order improved by 2-opt with neighbour lists (O(N log N) memory)."""
    from .ordering_kernels import two_opt_neighbours

    order = np.argsort(_hilbert_keys(pts), kind="stable")
    # rotate/reverse so the path begins near start and ends near end
    seq = pts[order]
    if not closed:
        if (np.linalg.norm(seq[0] - start) + np.linalg.norm(seq[-1] - end)
                > np.linalg.norm(seq[-1] - start) + np.linalg.norm(seq[0] - end)):
            order = order[::-1]
    else:
        k = int(np.argmin(np.linalg.norm(seq - start, axis=1)))
        order = np.roll(order, -k)
    allp = np.vstack([start[None, :], pts, end[None, :]])
    tour = np.concatenate([[0], order + 1, [len(pts) + 1]]).astype(np.int64)
    kn = min(10, len(pts))
    _, nb = cKDTree(allp).query(allp, k=kn + 1)
    tour = two_opt_neighbours(allp, tour, np.asarray(nb[:, 1:], dtype=np.int64))
    return tour[1:-1] - 1


def path_length_of_order(pts: np.ndarray, order: np.ndarray, start: np.ndarray,
                         end: np.ndarray) -> float:
    """Length of start -> pts[order] -> end."""
    seq = np.vstack([start[None, :], pts[order], end[None, :]])
    return float(np.linalg.norm(np.diff(seq, axis=0), axis=1).sum())
