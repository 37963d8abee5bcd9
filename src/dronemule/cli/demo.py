"""``dronemule demo``: the paper's default case, planned with all three methods.

Eight sensors placed with a fixed seed in 20 km x 20 km, range 2 km; prints the three lengths
and writes the ``best`` plan (``plan.json``, ``plan.png``, ``plan.html``) through
:class:`~dronemule.mission.mission.Mission`.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np


def demo_problem(seed: int = 7, n: int = 8, range_m: float = 2000.0) -> Any:
    """The paper's case: 20 km x 20 km, ``n`` sensors placed with a fixed seed, range 2 km,
    start (0, 10) km and end (20, 10) km."""
    from ..planning.core.problem import Problem

    rng = np.random.default_rng(seed)
    centers = rng.uniform(0.0, 20000.0, size=(n, 2))
    return Problem.from_points(centers, range_m, (0.0, 10000.0), (20000.0, 10000.0),
                               ids=[f"s{i + 1}" for i in range(n)])


def register(sub: Any) -> None:
    """Add the ``demo`` sub-command."""
    p = sub.add_parser("demo", help="plan the embedded default deployment",
                       description="Plan the paper's default case (8 sensors in 20 km x 20 km, "
                                   "range 2 km) with paper, exact and best; write out/demo/.")
    p.add_argument("--output", "-o", default="out/demo", metavar="DIR")
    p.add_argument("--time-limit", type=float, default=5.0, metavar="S")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the demo; returns the exit code."""
    from ..mission.deployment import Deployment
    from ..mission.mission import Mission
    from ..planning.core.stop import MaxRuntime
    from ..planning.flight.solve import solve
    from .common import positive, prepare_output_dir

    positive("time-limit", args.time_limit)
    out = prepare_output_dir(args.output)
    problem = demo_problem()
    dep = Deployment(problem, source="embedded demo (seed 7)", given_ranges=problem.ranges)
    print(f"demo: {problem.n} sensors in 20 km x 20 km, range 2 km, "
          f"start (0, 10) km -> end (20, 10) km")
    results = {}
    for m in ("paper", "exact", "best"):
        results[m] = solve(problem, m, stop=MaxRuntime(args.time_limit), candidates=16, seed=0)
        r = results[m]
        print(f"  {m:6s} {r.length / 1000:8.3f} km  {len(r.path) - 2:3d} waypoints  "
              f"{r.seconds:6.2f} s  all sensors reached: {r.feasible}")
    straight = float(np.linalg.norm(problem.end - problem.start))
    best = results["best"]
    print(f"  straight line {straight / 1000:.3f} km; best saves "
          f"{100 * (1 - best.length / results['paper'].length):.1f}% against the paper's method")
    written = Mission.from_result(best, dep).write(out)  # plan.json, plan.png, plan.html
    print(f"wrote {written[0]} and {written[1]}")
    return 0
