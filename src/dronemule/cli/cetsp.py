"""``dronemule cetsp``: solve a Mennell CETSP benchmark instance (closed tour from the depot).

The paper's model (instant uploads, no mission annotation): ``solve`` with a time limit that
counts the whole process, then the tour as JSON.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    """Add the ``cetsp`` sub-command."""
    p = sub.add_parser("cetsp", help="solve a .cetsp benchmark instance",
                       description="Closed tour from the depot of a Mennell .cetsp instance.")
    p.add_argument("instance", metavar="INSTANCE.cetsp")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S",
                   help="wall-clock seconds for the whole process (default 60)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--method", choices=("paper", "exact", "best"), default="best")
    p.add_argument("--candidates", "-K", type=int, default=16, metavar="K")
    p.add_argument("--output", "-o", required=True, metavar="OUT.json")
    p.add_argument("--quiet", "-q", action="store_true")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``cetsp``; returns the exit code."""
    from ..errors import InfeasibleError
    from ..io.atomic import atomic_write_json
    from ..io.cetsp_reader import read_cetsp
    from ..planning.core.stop import MaxRuntime
    from ..planning.flight.solve import solve
    from . import T_PROCESS
    from .common import positive

    positive("time-limit", args.time_limit)
    positive("candidates", args.candidates)
    out = Path(args.output)
    problem = read_cetsp(args.instance)
    progress = None
    if args.method == "best" and not args.quiet:
        from ..progress import ProgressPrinter

        progress = ProgressPrinter(label=Path(args.instance).stem)
    budget = max(0.05 * args.time_limit,
                 0.96 * args.time_limit - (time.perf_counter() - T_PROCESS) - 0.2)
    res = solve(problem, args.method, stop=MaxRuntime(budget), seed=args.seed,
                candidates=args.candidates, progress=progress)
    if progress is not None:
        progress.close()
    if not res.feasible:
        raise InfeasibleError("the tour misses a target (not expected)")
    tour = [[float(x), float(y)] for x, y in res.path[:-1]]
    doc = {"instance": Path(args.instance).stem, "length": res.length, "tour": tour,
           "seconds": time.perf_counter() - T_PROCESS, "method": args.method,
           "seed": args.seed, "time_limit": args.time_limit}
    atomic_write_json(out, doc)
    print(f"{doc['instance']}: {res.length:.4f} ({args.method}, {doc['seconds']:.1f} s)")
    return 0
