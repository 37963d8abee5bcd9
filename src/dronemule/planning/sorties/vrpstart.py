"""A vehicle-routing start for the sorties: PyVRP on disk-aware distances (optional).

Route-first cluster-second (splitting the best single tour) is weak when sorties must be
petals around a base: the single tour wanders across the area, and no split of it makes
radial flights. A distance-limited VRP gives petals. :func:`vrp_routes` solves one with PyVRP
(MIT licence; hybrid genetic search) when it is installed, on distances that know the disks:
``max(0, |c_i - c_j| - alpha (rho_i + rho_j))`` (a touching path saves part of each radius),
plus the hover an upload would cost where the path cannot carry it (half of ``T_i``, as
metres of flight), and the budget as a distance limit. The routes are only a start: the
caller evaluates them with exact collection points, re-optimises and repairs them, and
compares them with the split of the single tour.

PyVRP needs a dense matrix, so the start is skipped above :data:`MAX_N` sensors (and when
PyVRP is missing).
"""

from __future__ import annotations

import warnings

import numpy as np

__all__ = ["MAX_N", "vrp_routes", "available"]

MAX_N = 2500
"""Largest number of sensors for the VRP start (a dense (N + B)^2 int64 matrix)."""


def available() -> bool:
    """True when PyVRP can be imported."""
    try:
        import pyvrp  # noqa: F401
    except ImportError:
        return False
    return True


def vrp_routes(centers: np.ndarray, radii: np.ndarray, upload_s: np.ndarray,
               bases: np.ndarray, c_j_per_m: float, c0_j: float, p_hover_w: float,
               budget_j: float, seconds: float | None, iterations: int | None, seed: int,
               alpha: float = 0.5, limit_scale: float = 1.0
               ) -> list[tuple[np.ndarray, int]] | None:
    """Distance-limited VRP routes from the bases (closed at their base), or None.

    Parameters
    ----------
    centers, radii, upload_s : arrays (N, 2), (N,), (N,)
        Sensors, horizontal radii and upload times.
    bases : array (B, 2)
        Depots; every route starts and ends at one of them.
    c_j_per_m, c0_j, p_hover_w, budget_j : float
        Energy model and the per-sortie budget.
    seconds, iterations : optional
        PyVRP's stopping criterion (run time or iterations; iterations when both).
    seed : int
        PyVRP's seed.
    alpha : float
        Share of the radii taken off the centre distances.
    limit_scale : float
        Factor on the distance limit (the caller tightens it when routes come out over).

    Returns
    -------
    list of (sensor indices in route order, base index), or None when PyVRP is missing or
    the instance is too large.
    """
    n = len(centers)
    if n == 0 or n > MAX_N or not available():
        return None
    import pyvrp
    from pyvrp.stop import MaxIterations, MaxRuntime

    nb = len(bases)
    pts = np.vstack([bases, centers])
    rad = np.concatenate([np.zeros(nb), radii])
    d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
    d = np.maximum(0.0, d - alpha * (rad[:, None] + rad[None, :]))
    hover_m = np.concatenate([np.zeros(nb), 0.5 * p_hover_w * np.asarray(upload_s) / c_j_per_m])
    d = d + hover_m[:, None]
    np.fill_diagonal(d, 0.0)
    scale = 10.0                                       # decimetres
    dist = np.ceil(scale * d).astype(np.int64)
    dmax = limit_scale * (budget_j + c0_j) / c_j_per_m
    locs = [pyvrp.Location(float(x), float(y)) for x, y in pts]
    depots = [pyvrp.Depot(i) for i in range(nb)]
    clients = [pyvrp.Client(nb + i) for i in range(n)]
    fixed = int(scale * dmax * 4)                      # fewer routes first, then distance
    vts = [pyvrp.VehicleType(num_available=n, start_depot=i, end_depot=i,
                             max_distance=int(scale * dmax), fixed_cost=fixed)
           for i in range(nb)]
    data = pyvrp.ProblemData(locs, clients, depots, vts, [dist], [np.zeros_like(dist)])
    stop = MaxIterations(int(iterations)) if iterations is not None else \
        MaxRuntime(max(0.5, float(seconds or 1.0)))
    with warnings.catch_warnings():   # a hard start is skipped, not reported (it is one of two)
        warnings.simplefilter("ignore")
        res = pyvrp.solve(data, stop=stop, seed=int(seed), display=False)
    sol = res.best
    if not sol.is_complete():
        return None
    out = []
    for route in sol.routes():
        idx = np.array([a.idx for a in route if a.is_client()], np.int64)
        if idx.size:
            out.append((idx, int(route.start_depot())))
    return out
