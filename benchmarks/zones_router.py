"""Timing of the no-fly zone router (:class:`dronemule.planning.core.router.ZoneRouter`).

    python benchmarks/zones_router.py [--zones 50] [--vertices 2000] [--pairs 100000]
                                      [--buffer 5] [--fence] [--seed 0]

The instance: circles (10-200 vertices) and rotated rectangles, 100 m to 9 km across, spread
over 30 km x 30 km, about ``--vertices`` vertices in all. Timed: construction (visibility graph
and all-pairs distances), ``distances`` for ``--pairs`` pairs of random free points (all
distinct, the worst case) and for as many pairs among 1,000 points (a planner's cost matrix),
and ``route`` of blocked legs. The numba kernels are compiled (and cached) before timing.

Measured on the 2-core development machine (shared with other jobs, load ~3), defaults
(50 zones, 2,003 vertices, buffer 5 m; 1,601 corners, 2,019 graph edges, 415 hubs):
construction 0.07 s; ``blocked`` for 100,000 pairs 0.08 s (80 % blocked); ``distances`` for
100,000 pairs of distinct random points 2.6-3.0 s, for 100,000 pairs among 1,000 points 0.31 s;
``route`` of a blocked leg 0.14 ms. With ``--fence``: construction 0.06 s, distances 2.6 s and
0.32 s, route 0.15 ms. The cost grows with the number of separate obstacles: 150 disjoint
64-gons (9,600 vertices) give 7,858 hubs and a 16 s construction (740 MB of matrices).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from dronemule.planning.core.zones import Zones  # noqa: E402

SIDE = 30_000.0


def make_zones(n_zones: int, n_vertices: int, buffer_m: float, fence: bool,
               seed: int) -> Zones:
    """Half circles with 10-200 vertices (about ``n_vertices`` in all), half rectangles, sizes
    log-uniform in 100 m - 9 km, centres uniform in the square; with a notched fence."""
    rng = np.random.default_rng(seed)
    n_circ = n_zones // 2
    n_rect = n_zones - n_circ
    k = rng.uniform(10, 200, n_circ)
    k = np.clip(np.round(k * (n_vertices - 4 * n_rect) / k.sum()), 10, 200).astype(int)
    polys = []
    for i in range(n_zones):
        c = rng.uniform(0, SIDE, 2)
        s = float(np.exp(rng.uniform(np.log(100.0), np.log(9000.0))))
        if i < n_circ:
            t = np.linspace(0, 2 * np.pi, k[i], endpoint=False) + rng.uniform(0, 1)
            polys.append(c + 0.5 * s * np.c_[np.cos(t), np.sin(t)])
        else:
            a = rng.uniform(0, np.pi)
            w, h = 0.5 * s, 0.5 * s * rng.uniform(0.1, 1.0)
            rot = np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
            polys.append(c + np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) @ rot)
    ring = None
    if fence:
        ring = np.array([[-500, -500], [SIDE + 500, -500], [SIDE + 500, SIDE + 500],
                         [0.6 * SIDE, SIDE + 500], [0.5 * SIDE, 0.6 * SIDE],
                         [0.4 * SIDE, SIDE + 500], [-500, SIDE + 500]])
    return Zones(polygons=tuple(polys), fence=ring, buffer_m=buffer_m)


def free_points(router, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` random allowed points with a finite path to a fixed free point."""
    out = np.zeros((0, 2))
    ref = None
    while len(out) < n:
        P = rng.uniform(0, SIDE, (2 * n, 2))
        P = P[router.allowed(P)]
        if ref is None:
            ref = P[0]
        P = P[np.isfinite(router.distances(np.broadcast_to(ref, P.shape), P))]
        out = np.vstack([out, P])
    return out[:n]


def main() -> None:
    """Build the instance, time the router, print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--zones", type=int, default=50)
    ap.add_argument("--vertices", type=int, default=2000)
    ap.add_argument("--pairs", type=int, default=100_000)
    ap.add_argument("--buffer", type=float, default=5.0)
    ap.add_argument("--fence", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    # compile the kernels on a small instance
    Zones(polygons=(np.array([[0, 0], [1, 0], [1, 1.0]]),), buffer_m=0.1).router.distances(
        np.array([[-1.0, 0.5]]), np.array([[2.0, 0.5]]))

    zones = make_zones(args.zones, args.vertices, args.buffer, args.fence, args.seed)
    nv = sum(len(p) for p in zones.polygons)
    t = time.perf_counter()
    router = zones.router
    t_build = time.perf_counter() - t
    print(f"{len(zones.polygons)} zones, {nv} vertices, buffer {args.buffer} m"
          f"{', fence' if args.fence else ''}: graph {len(router.vertices)} corners, "
          f"{router.n_edges} edges; construction {t_build:.2f} s")

    rng = np.random.default_rng(args.seed + 1)
    P = free_points(router, rng, 2 * args.pairs)
    A, B = P[: args.pairs], P[args.pairs:]
    t = time.perf_counter()
    blk = router.blocked(A, B)
    t_blk = time.perf_counter() - t
    t = time.perf_counter()
    d = router.distances(A, B)
    t_all = time.perf_counter() - t
    print(f"blocked, {args.pairs} pairs: {t_blk:.2f} s ({blk.mean():.0%} blocked)")
    print(f"distances, {args.pairs} pairs of distinct points: {t_all:.2f} s "
          f"(mean detour {np.mean(d[blk] / np.hypot(*(B - A)[blk].T)):.3f})")

    S = P[:1000]
    i, j = rng.integers(0, len(S), (2, args.pairs))
    t = time.perf_counter()
    d2 = router.distances(S[i], S[j])
    t_mat = time.perf_counter() - t
    print(f"distances, {args.pairs} pairs among 1000 points: {t_mat:.2f} s "
          f"({router.blocked(S[i], S[j]).mean():.0%} blocked, {np.isinf(d2).sum()} inf)")

    legs = np.flatnonzero(blk)[:200]
    t = time.perf_counter()
    for k in legs:
        router.route(A[k], B[k])
    t_route = (time.perf_counter() - t) / max(1, len(legs))
    print(f"route of a blocked leg: {1e3 * t_route:.2f} ms (mean of {len(legs)})")

    C = rng.uniform(0, SIDE, (10_000, 2))
    R = rng.uniform(20.0, 300.0, 10_000)
    t = time.perf_counter()
    hit = router.disk_blocked(C, R)
    t_disk = time.perf_counter() - t
    sel = np.flatnonzero(hit)[:200]
    t = time.perf_counter()
    for k in sel:
        router.inscribed_disk(C[k], R[k])
        router.boundary_points(C[k], R[k], 16)
    t_ins = (time.perf_counter() - t) / max(1, len(sel))
    print(f"disk_blocked, 10000 disks: {t_disk:.3f} s ({hit.mean():.0%} blocked); "
          f"inscribed_disk + boundary_points of a blocked disk: {1e3 * t_ins:.2f} ms")


if __name__ == "__main__":
    main()
