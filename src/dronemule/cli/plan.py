"""``dronemule plan``: plan one flight and write ``plan.json``, ``plan.png``, ``plan.html`` and
the ground-control exports.

Argparse around the library: :func:`~dronemule.mission.deployment.load_deployment`,
:func:`~dronemule.planning.solve.solve` with a stopping criterion built from ``--time-limit``
and ``--max-iterations``, :meth:`Mission.from_result <dronemule.mission.mission.Mission.from_result>`
and :meth:`Mission.write <dronemule.mission.mission.Mission.write>`.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from ..errors import InputError
from .common import add_deployment_args, load_from_args, positive, prepare_output_dir, warn


def register(sub: Any) -> None:
    """Add the ``plan`` sub-command."""
    p = sub.add_parser("plan", help="plan a collection flight",
                       description="Plan a UAV flight that comes within range of every sensor.")
    add_deployment_args(p)
    p.add_argument("--method", choices=("paper", "exact", "best"), default="best",
                   help="paper: the paper's two steps with K candidates; exact: same order, "
                        "exact points; best: route search (default)")
    p.add_argument("--candidates", "-K", type=int, default=16, metavar="K",
                   help="candidate points per boundary for --method paper (default 16)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the route search")
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="seconds for --method best, whole process (default 10, or none "
                        "when --max-iterations is given)")
    p.add_argument("--max-iterations", type=int, default=None, metavar="N",
                   help="iteration budget for --method best (deterministic; with no "
                        "--time-limit given explicitly it replaces it)")
    p.add_argument("--tsp-backend", choices=("auto", "ortools", "greedy"), default="auto",
                   help="order of visit: OR-Tools routing (the paper's), the scalable greedy + "
                        "2-opt/Or-opt backend, or auto (OR-Tools up to 300 sensors)")
    p.add_argument("--output", "-o", required=True, metavar="DIR", help="output folder")
    p.add_argument("--export", default=None, metavar="LIST",
                   help="flight-plan files beside plan.json for geographic input: "
                        "plan,waypoints,kml,geojson,csv or all")
    p.add_argument("--speed", type=float, default=None, metavar="M/S",
                   help="cruise speed (default 60 km/h = 16.67 m/s, the paper's)")
    p.add_argument("--data-bits", type=float, default=None, metavar="B",
                   help="bits each sensor uploads, for the A1 check (default 4e5)")
    p.add_argument("--scenario", default=None, metavar="FILE.toml",
                   help="radio/UAV parameters for the A1 check (see optimize-range)")
    p.add_argument("--ensure-a1", action="store_true",
                   help="plan so that each sensor is in range for the distance its upload "
                        "needs (V T_c) when the path crosses its region")
    p.add_argument("--home-amsl", type=float, default=0.0, metavar="M",
                   help="take-off point altitude above mean sea level, for exports")
    p.add_argument("--firmware", choices=("ardupilot", "px4", "generic"), default="ardupilot",
                   help="autopilot named in the .plan export (default ardupilot)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress line")
    p.set_defaults(func=run)


def _a1_params(args: argparse.Namespace) -> Any:
    """The scenario and upload model of the options (checked: exit 2 on bad values)."""
    from ..energy.model import Scenario, load_scenario
    from ..mission.mission import UploadModel

    sc = load_scenario(args.scenario) if args.scenario else Scenario()
    positive("data-bits", args.data_bits, allow_zero=True)
    positive("speed", args.speed if args.speed is not None else sc.uav.speed_mps)
    return sc, UploadModel.from_scenario(sc, speed_mps=args.speed, data_bits=args.data_bits)


def stop_from_args(time_limit: float | None, max_iterations: int | None, n: int) -> Any:
    """The stopping criterion of ``--time-limit`` / ``--max-iterations`` (None: 10 s).

    The time limit counts the whole process: reading, planning and writing; 5% is kept back
    plus what writing the outputs takes (about 2.5 s at 10,000 sensors).
    """
    from ..planning.stop import MaxIterations, MaxRuntime, MultipleCriteria
    from . import T_PROCESS

    if time_limit is None and max_iterations is None:
        time_limit = 10.0
    crit: list[Any] = []
    if time_limit is not None:
        reserve = min(0.2 * time_limit, 0.05 * time_limit + 0.3 + 2.5e-4 * n)
        crit.append(MaxRuntime(max(0.05 * time_limit,
                                   time_limit - reserve - (time.perf_counter() - T_PROCESS))))
    if max_iterations is not None:
        crit.append(MaxIterations(max_iterations))
    return crit[0] if len(crit) == 1 else MultipleCriteria(crit)


def run(args: argparse.Namespace) -> int:
    """Run ``plan``; returns the exit code."""
    from ..mission.mission import Mission, check_exportable
    from ..planning.solve import solve

    positive("time-limit", args.time_limit)
    positive("candidates", args.candidates)
    if args.max_iterations is not None and args.max_iterations < 0:
        raise InputError("--max-iterations must be >= 0", field="max-iterations")
    formats: list[str] = []
    if args.export:
        from ..mission.export import parse_export_list

        formats = parse_export_list(args.export)
    scenario, upload = _a1_params(args)
    dep = load_from_args(args)
    check_exportable(dep, formats)
    out = prepare_output_dir(args.output)
    problem = dep.problem
    plan_problem = upload.a1_problem(problem) if args.ensure_a1 else problem
    progress = None
    if args.method == "best" and not args.quiet:
        from ..progress import ProgressPrinter

        progress = ProgressPrinter(label="best")
    stop = stop_from_args(args.time_limit, args.max_iterations, problem.n)
    res = solve(plan_problem, args.method, stop=stop, seed=args.seed,
                candidates=args.candidates, progress=progress, tsp_backend=args.tsp_backend)
    if progress is not None:
        progress.close()
    mission = Mission.from_result(res, dep, scenario=scenario, speed_mps=args.speed,
                                  data_bits=args.data_bits, ensure_a1=args.ensure_a1,
                                  home_amsl_m=args.home_amsl, firmware=args.firmware)
    written = mission.write(out, formats)
    if mission.a1_flagged:
        warn(f"assumption A1: {mission.a1_flagged} of {problem.n} sensors are in range for "
             f"less than the {upload.need_m:.1f} m their upload needs (see 'a1' in plan.json; "
             f"--ensure-a1)")
    msg = (f"{res.method}: {mission.length_m:,.2f} m through {len(res.path) - 2} waypoints, "
           f"{problem.n} sensors served; wrote {written[0]}, {written[1]}")
    exports = [w for w in written[2:] if w.name != "plan.html"]
    if exports:
        msg += ", " + ", ".join(str(w) for w in exports)
    print(msg)
    if res.interrupted:
        warn("interrupted: wrote the best plan found so far")
    return 0
