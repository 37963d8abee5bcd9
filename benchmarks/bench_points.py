"""Benchmark of the exact collection-point solver against cvxpy + Clarabel.

Random instances: M disks placed uniformly in a square of side 100 sqrt(M) m (the same density
for every M, so that some disks overlap), radii mixed (5 % zero, 70 % in [5, 30] m, 25 % in
[30, 80] m), an open path between two corners. Two visiting orders: a random permutation (as
asked for the benchmark) and a "route-like" boustrophedon sweep, closer to what the route
search feeds the solver (many overlapping consecutive disks, coinciding waypoints).

Our solver is timed as the best of 5 runs after a warm-up call (numba compilation excluded);
cvxpy + Clarabel once (model building included, as a user of cvxpy would pay it; Clarabel's own
solve time is reported too). Lengths are compared with Clarabel's objective value and with the
length of Clarabel's points clipped into their disks (Clarabel's points may lie slightly
outside, so its objective can undercut the feasible optimum).

Run ``.venv/bin/python benchmarks/bench_points.py``; it prints the table and writes
``docs/bench/points.md``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src"))

from dronemule.planning.flight.points_exact import path_length, solve_points  # noqa: E402

COMMAND = ".venv/bin/python benchmarks/bench_points.py"
OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "docs", "bench", "points.md")


def instance(m: int, seed: int, order: str) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                     np.ndarray]:
    rng = np.random.default_rng([m, seed])
    side = 100.0 * np.sqrt(m)
    c = rng.uniform(0.0, side, (m, 2))
    kind = rng.random(m)
    r = np.where(kind < 0.05, 0.0,
                 np.where(kind < 0.75, rng.uniform(5.0, 30.0, m), rng.uniform(30.0, 80.0, m)))
    if order == "random":
        perm = rng.permutation(m)
    else:  # boustrophedon sweep in horizontal strips of 200 m
        strip = np.floor(c[:, 1] / 200.0)
        key = np.where(strip % 2 == 0, c[:, 0], -c[:, 0])
        perm = np.lexsort((key, strip))
    a = np.array([0.0, 0.0])
    b = np.array([side, side])
    return a, b, c[perm], r[perm]


def clarabel(a, b, c, r):
    import cvxpy as cp

    t0 = time.perf_counter()
    u = cp.Variable((len(r), 2))
    w = cp.vstack([a[None, :], u, b[None, :]])
    prob = cp.Problem(cp.Minimize(cp.sum(cp.norm(w[1:] - w[:-1], axis=1))),
                      [cp.norm(u - c, axis=1) <= r])
    prob.solve(solver=cp.CLARABEL)
    total = time.perf_counter() - t0
    pts = np.array(u.value, dtype=float)
    v = pts - c
    n = np.hypot(v[:, 0], v[:, 1])
    f = np.where(n > r, r / np.maximum(n, 1e-300), 1.0)
    clipped = path_length(a, b, c + v * f[:, None])
    return total, float(prob.solver_stats.solve_time or np.nan), float(prob.value), clipped


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 5000])
    ap.add_argument("--cvxpy-max", type=int, default=5000,
                    help="skip cvxpy above this many disks (default: never skip)")
    ap.add_argument("--out", default=OUT)
    args = ap.parse_args()

    solve_points(np.zeros(2), np.ones(2), np.ones((3, 2)), np.ones(3))  # compile
    rows = []
    for order in ("random", "route-like"):
        for m in args.sizes:
            a, b, c, r = instance(m, 0, order)
            times = []
            for _ in range(5):
                t0 = time.perf_counter()
                u, length = solve_points(a, b, c, r)
                times.append(time.perf_counter() - t0)
            ours = min(times)
            assert np.all(np.hypot(*(u - c).T) <= r)
            if m <= args.cvxpy_max:
                total, csolve, obj, clipped = clarabel(a, b, c, r)
                rel_obj = (length - obj) / obj
                rel_clip = (length - clipped) / clipped
            else:
                total = csolve = obj = clipped = rel_obj = rel_clip = float("nan")
            rows.append((order, m, ours, total, csolve, total / ours, rel_obj, rel_clip, length))
            print(f"{order:10s} M={m:5d}  ours {ours:8.4f} s  cvxpy+Clarabel {total:8.3f} s "
                  f"(Clarabel solve {csolve:7.3f} s)  ratio {total / ours:6.1f}  "
                  f"rel. diff vs objective {rel_obj:+.2e}, vs clipped points {rel_clip:+.2e}",
                  flush=True)

    lines = [
        "# Collection points for a fixed order: `points_exact.solve_points` vs cvxpy + Clarabel",
        "",
        f"Command: `{COMMAND}`",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()} (a shared machine: other jobs were running, so absolute "
        "times are indicative; both solvers ran in the same process, one after the other).",
        "",
        "Instances: M disks uniform in a square of side 100 sqrt(M) m, radii 5 % zero, 70 % "
        "in [5, 30] m, 25 % in [30, 80] m; open path between opposite corners. *random* visits "
        "the disks in a random order; *route-like* in a boustrophedon sweep (overlapping "
        "consecutive disks, as in a real route). Ours: best of 5 runs after a warm-up "
        "(compilation excluded). cvxpy: one run, model building included; Clarabel's own "
        "solve time in brackets. Relative length difference = (ours - Clarabel) / Clarabel, "
        "against Clarabel's objective and against the length of Clarabel's points clipped "
        "into their disks (its points can lie slightly outside, so its objective may undercut "
        "the feasible optimum; a negative value means ours is shorter).",
        "",
        "| order | M | ours (s) | cvxpy + Clarabel (s) | ratio | rel. length diff vs objective "
        "| vs clipped points |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for order, m, ours, total, csolve, ratio, rel_obj, rel_clip, _ in rows:
        lines.append(f"| {order} | {m} | {ours:.4f} | {total:.3f} ({csolve:.3f}) | {ratio:.1f} "
                     f"| {rel_obj:+.1e} | {rel_clip:+.1e} |")
    lines.append("")
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w") as fh:
        fh.write("\n".join(lines))
    print(f"wrote {os.path.relpath(args.out)}")


if __name__ == "__main__":
    main()
