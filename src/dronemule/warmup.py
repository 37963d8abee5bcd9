"""Compile (and cache) every numba kernel once, so no timed run pays for JIT compilation.

``make setup`` runs ``python -m dronemule.warmup`` after installing; numba keeps the machine
code in ``__pycache__`` (``cache=True``), so later processes load it in milliseconds.
"""

from __future__ import annotations

import time

import numpy as np


def warm_up() -> float:
    """Solve a few tiny problems with every method and backend; returns the seconds taken."""
    from .planning.core.problem import Problem
    from .planning.core.stop import MaxIterations
    from .planning.flight.solve import solve

    t = time.perf_counter()
    rng = np.random.default_rng(0)
    c = rng.uniform(0, 100, (40, 2))
    r = rng.uniform(0, 12, 40)
    r[:3] = 0.0
    for closed in (False, True):
        pr = Problem.from_points(c, r, (0.0, 50.0), None if closed else (100.0, 50.0),
                                 closed=closed)
        for method in ("paper", "exact", "best"):
            for backend in ("ortools", "greedy"):
                solve(pr, method, stop=MaxIterations(30), tsp_backend=backend)
    big = rng.uniform(0, 1000, (400, 2))
    solve(Problem.from_points(big, 15.0, (0.0, 0.0), None), "best", stop=MaxIterations(20))
    # the proxy reduction of heavy overlap (gated off at this size unless forced)
    from .planning.search import SearchParams
    solve(Problem.from_points(big, 40.0, (0.0, 0.0), None), "best", stop=MaxIterations(5),
          params=SearchParams(reduce_min_disks=0, reduce_min_overlap=0.0))
    # the sweep start and the windows of dense instances (gated off at this size unless forced)
    solve(Problem.from_points(big, 120.0, (0.0, 0.0), None), "best", stop=MaxIterations(5),
          params=SearchParams(reduce_min_disks=0, reduce_min_overlap=0.0, window_iterations=5))
    # the upload kernels: time in range (A1) and the collection schedule with holds
    from .energy.upload import a1_check
    from .planning.uploads.timeline import schedule

    res = solve(pr, "exact")
    a1_check(res.path, pr.centers, pr.radii, 16.7, 1.4)
    for k in (1, 3):
        schedule(res.path, pr.centers, pr.radii, np.full(pr.n, 1.4), 16.7, channels=k)
    return time.perf_counter() - t


if __name__ == "__main__":
    print(f"dronemule: numba kernels compiled and cached in {warm_up():.1f} s")
