"""Order of visit: the conventional TSP on the sensor positions (paper, step i).

Backends: OR-Tools routing (the paper's solver) bounded by a solution count so that the
order is deterministic, and a scalable backend for large deployments where a full distance
matrix would not fit: greedy matching on neighbour lists, then 2-opt + Or-opt with neighbour
lists and don't-look bits (numba), O(N k) memory. The same Hilbert curve and 2-opt + Or-opt
(:func:`hilbert_keys`, :func:`improve_order`) give the route search its start tour.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..core.geometry import polyline_length

#: above this many points OR-Tools is replaced by the scalable backend: OR-Tools' local search
#: took 30 s at 800 points on the 2-core machine, the scalable backend 0.01 s for an order
#: within 1% of it (tests/test_scale_small.py, docs/bench/scale.md)
ORTOOLS_MAX_N = 300


def tsp_order(points: np.ndarray, start: np.ndarray, end: np.ndarray, closed: bool, *,
              backend: str = "auto", solution_limit: int | None = None,
              seed: int = 0) -> np.ndarray:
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
    """OR-Tools routing on the rounded distance matrix (path with fixed ends, or a cycle)."""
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


def hilbert_keys(pts: np.ndarray, bits: int = 16) -> np.ndarray:
    """Position of each point along a Hilbert curve over the bounding square of ``pts``.

    The points are snapped to a ``2**bits`` grid; sorting by the key gives a space-filling
    order (near points close in the order), the cheap start of both TSP backends here and of
    the route search. ``pts`` (N, 2) with N >= 1.
    """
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


def _candidate_edges(p: np.ndarray, nodes: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Edges from each of ``nodes`` to its ``k`` nearest others, shortest first (no repeats)."""
    m = len(nodes)
    k = min(k, m - 1)
    if k < 1:
        return np.empty(0, np.int64), np.empty(0, np.int64)
    dist, nb = cKDTree(p[nodes]).query(p[nodes], k=k + 1)
    i = np.repeat(np.arange(m), k)
    j = nb[:, 1:].reshape(-1)
    dd = dist[:, 1:].reshape(-1)
    ok = j < m
    i, j, dd = i[ok], j[ok], dd[ok]
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    key = lo.astype(np.int64) * m + hi
    _, first = np.unique(key, return_index=True)
    lo, hi, dd = lo[first], hi[first], dd[first]
    o = np.lexsort((hi, lo, dd))
    return nodes[lo[o]], nodes[hi[o]]


def _greedy_cycle(p: np.ndarray, s: int, e: int) -> np.ndarray:
    """A cycle through all nodes of ``p`` containing the edge ``{s, e}``: greedy matching on
    neighbour lists (repeated on the fragment ends), fragments joined along a Hilbert curve."""
    from .ordering_kernels import fragments, greedy_edges

    n = len(p)
    adj = np.full((n, 2), -1, dtype=np.int64)
    deg = np.zeros(n, dtype=np.int64)
    uf = np.arange(n, dtype=np.int64)
    greedy_edges(n, np.array([s], np.int64), np.array([e], np.int64), adj, deg, uf)
    ei, ej = _candidate_edges(p, np.arange(n), 10)
    greedy_edges(n, ei, ej, adj, deg, uf)
    for _ in range(4):  # match the fragment ends among themselves
        free = np.flatnonzero(deg < 2)
        if len(free) <= 2:
            break
        ei, ej = _candidate_edges(p, free, 8)
        if greedy_edges(n, ei, ej, adj, deg, uf) == 0:
            break
    seq, starts, ends = fragments(n, adj, deg)
    nf = len(ends)
    if nf == 0:  # already one cycle is impossible (no cycles are closed), keep it safe
        raise AssertionError("greedy construction closed a cycle")
    # join fragments in Hilbert order of their midpoints, each oriented to its predecessor
    mid = 0.5 * (p[ends[:, 0]] + p[ends[:, 1]])
    forder = np.argsort(hilbert_keys(mid), kind="stable") if nf > 1 else np.zeros(1, np.int64)
    out = np.empty(n, dtype=np.int64)
    k = 0
    last = -1
    for f in forder:
        run = seq[starts[f]:starts[f + 1]]
        if last >= 0 and len(run) > 1:
            if (np.hypot(*(p[last] - p[run[-1]])) < np.hypot(*(p[last] - p[run[0]]))):
                run = run[::-1]
        out[k:k + len(run)] = run
        k += len(run)
        last = int(run[-1])
    return out


def _greedy_order(pts: np.ndarray, start: np.ndarray, end: np.ndarray, closed: bool) -> np.ndarray:
    """Greedy matching + 2-opt/Or-opt with neighbour lists and don't-look bits (numba).

    The path start -> pts -> end is the cycle start, pts..., end with the edge end-start held
    fixed. Memory O(N k); typically within a few per cent of OR-Tools' local optimum.
    """
    n = len(pts)
    if n <= 1:
        return np.arange(n)
    allp = np.ascontiguousarray(np.vstack([start[None, :], pts, end[None, :]]), dtype=np.float64)
    return _improve_cycle(allp, _greedy_cycle(allp, 0, n + 1))


def improve_order(pts: np.ndarray, start: np.ndarray, end: np.ndarray,
                  order: np.ndarray) -> np.ndarray:
    """The path start -> pts[order] -> end improved by 2-opt + Or-opt (segments of 1-3 points,
    neighbour lists, don't-look bits); returns the new order (indices into ``pts``)."""
    n = len(pts)
    if n <= 1:
        return np.arange(n)
    allp = np.ascontiguousarray(np.vstack([start[None, :], pts, end[None, :]]), dtype=np.float64)
    tour = np.concatenate([[0], np.asarray(order, np.int64) + 1, [n + 1]]).astype(np.int64)
    return _improve_cycle(allp, tour)


def _improve_cycle(allp: np.ndarray, tour: np.ndarray) -> np.ndarray:
    """Local search on the cycle ``tour`` over ``allp`` = start, points, end, the edge
    end-start fixed; returns the order of the points (without start and end)."""
    from .ordering_kernels import local_search

    m = len(allp)
    s, e = 0, m - 1
    kn = min(10, m - 1)
    _, nb = cKDTree(allp).query(allp, k=kn + 1)
    nb = np.ascontiguousarray(nb[:, 1:], dtype=np.int64)
    span = float(np.ptp(allp, axis=0).max())
    eps = 1e-12 * max(span, 1e-300) + 1e-300
    local_search(allp, tour, nb, s, e, eps, 200 * m)
    # read the cycle as the path s -> ... -> e
    i = int(np.flatnonzero(tour == s)[0])
    tour = np.roll(tour, -i)
    if tour[-1] != e:
        tour = np.concatenate([tour[:1], tour[1:][::-1]])
    if tour[-1] != e:  # pragma: no cover - the fixed edge is never removed
        raise AssertionError("TSP local search lost the start-end edge")
    return tour[1:-1] - 1


def path_length_of_order(pts: np.ndarray, order: np.ndarray, start: np.ndarray,
                         end: np.ndarray) -> float:
    """Length of start -> pts[order] -> end."""
    return polyline_length(np.vstack([start[None, :], pts[order], end[None, :]]))
