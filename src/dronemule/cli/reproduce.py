"""``dronemule reproduce``: regenerate the figures of the paper's section V-B with confidence
intervals over random deployments (CSV + PNG + JSON sidecar per figure)."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from ..errors import InputError


def register(sub: Any) -> None:
    """Add the ``reproduce`` sub-command."""
    p = sub.add_parser(
        "reproduce", help="regenerate the paper's section V-B figures (with CIs)",
        description="Run the section V-B study over random deployments (N sensors i.i.d. "
        "uniform in 20 km x 20 km, start (0,10) km, end (20,10) km) with the paper's method "
        "and the 'best' route search, and write fig2..fig5 as NAME.csv, NAME.png and "
        "NAME.json into --output. Finished trials are cached in OUTPUT/cache, so an "
        "interrupted run resumes and a changed option recomputes only the trials it affects.")
    p.add_argument("--output", "-o", required=True, metavar="DIR", help="output directory")
    p.add_argument("--quick", action="store_true",
                   help="few trials (4 per point; a few minutes on 2 cores)")
    p.add_argument("--trials", type=int, default=None, metavar="T",
                   help="random deployments per data point (default 100, or 4 with --quick)")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="base seed; trial seeds derive from it and the trial's parameters")
    p.add_argument("--workers", type=int, default=None, metavar="W",
                   help="local worker processes (default: all cores; 1 = no pool)")
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="run the trials on an existing Dask cluster, e.g. tcp://host:8786 "
                        "(optional extra: pip install 'dronemule[dask]')")
    p.add_argument("--iterations", type=int, default=None, metavar="N",
                   help="route-search iterations per range for the 'best' method (default "
                        "100; deterministic)")
    p.add_argument("--candidates", "-K", type=int, default=None, metavar="K",
                   help="candidate points per circle of the paper's method (default 16; "
                        "Fig. 5 sweeps K anyway)")
    p.add_argument("--sensor-term", choices=("per_sensor", "sum"), default=None,
                   help="cost counts one sensor's energy (per_sensor, default, the paper's "
                        "equation) or the sum over the N sensors")
    p.add_argument("--data-bits", type=float, default=None, metavar="B",
                   help="bits per sensor upload (default 4e5)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=run)


def _config(args: argparse.Namespace) -> dict[str, Any]:
    from ..energy.model import CostParams, RadioParams, Scenario

    cfg: dict[str, Any] = {}
    if args.iterations is not None:
        if args.iterations < 0:
            raise InputError(f"--iterations must be >= 0, got {args.iterations}")
        cfg["best_iterations"] = int(args.iterations)
    if args.candidates is not None:
        if args.candidates < 1:
            raise InputError(f"--candidates must be >= 1, got {args.candidates}")
        cfg["candidates"] = int(args.candidates)
    if args.sensor_term is not None or args.data_bits is not None:
        radio = RadioParams() if args.data_bits is None else RadioParams(bits=args.data_bits)
        cost = CostParams() if args.sensor_term is None else CostParams(
            sensor_term=args.sensor_term)
        cfg["scenario"] = Scenario(radio=radio, cost=cost)
    return cfg


def run(args: argparse.Namespace) -> int:
    """Run the study; prints the files written and the runtime; returns the exit code."""
    if args.trials is not None and args.trials < 1:
        raise InputError(f"--trials must be >= 1, got {args.trials}")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    if args.dask is not None:
        from ..experiments.runner import check_dask_address

        check_dask_address(args.dask)    # the optional extra first: no trial runs without it
    cfg = _config(args)
    from ..experiments import reproduce

    t0 = time.perf_counter()
    try:
        files = reproduce(args.output, quick=args.quick, trials=args.trials, seed=args.seed,
                          workers=args.workers,
                          dask_address=None if args.dask is None else args.dask.strip(),
                          progress=not args.no_progress, config=cfg)
    except OSError as exc:
        if args.dask is not None and "connect" in str(exc).lower():
            raise InputError(f"cannot reach the Dask scheduler at {args.dask}: {exc}") from None
        raise
    stats = getattr(reproduce, "last_stats", {})
    for name in sorted(files):
        print(files[name])
    sys.stderr.write(f"reproduce: {stats.get('total', '?')} trials "
                     f"({stats.get('computed', '?')} computed, {stats.get('cached', '?')} "
                     f"cached) in {time.perf_counter() - t0:.1f} s\n")
    return 0
