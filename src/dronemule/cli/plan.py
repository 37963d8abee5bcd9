"""``dronemule plan``: plan one flight and write ``plan.json``, ``plan.png`` and exports."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InfeasibleError, InputError
from .common import (add_deployment_args, load_from_args, plan_document, positive,
                     prepare_output_dir, warn)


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


def _a1_params(args: argparse.Namespace) -> tuple[float, float, dict[str, Any]]:
    from ..energy.model import RadioParams, Scenario, load_scenario, transmit_time

    sc = load_scenario(args.scenario) if args.scenario else Scenario()
    radio = sc.radio
    if args.data_bits is not None:
        positive("data-bits", args.data_bits, allow_zero=True)
        radio = RadioParams.from_dict({**radio.to_dict(), "bits": args.data_bits})
    speed = args.speed if args.speed is not None else sc.uav.speed_mps
    positive("speed", speed)
    t_c = float(transmit_time(radio))
    return float(speed), t_c, {"speed_mps": float(speed), "t_c_s": t_c,
                               "data_bits": float(radio.bits)}


def run(args: argparse.Namespace) -> int:
    """Run ``plan``; returns the exit code."""
    from ..planning.solve import solve
    from . import T_PROCESS

    positive("time-limit", args.time_limit)
    positive("candidates", args.candidates)
    if args.max_iterations is not None and args.max_iterations < 0:
        raise InputError("--max-iterations must be >= 0", field="max-iterations")
    formats: list[str] = []
    if args.export:
        from ..mission.export import parse_export_list

        formats = parse_export_list(args.export)
    speed, t_c, a1_par = _a1_params(args)
    dep = load_from_args(args)
    if formats and not dep.geographic:
        raise InputError("--export needs geographic input (GeoJSON, or CSV with lat,lon)",
                         field="export")
    if formats and args.altitude <= 0:
        raise InputError("--export needs a flight --altitude above 0 m", field="altitude")
    out = prepare_output_dir(args.output)
    problem = dep.problem
    plan_problem = problem
    if args.ensure_a1:
        # a point of the path at most r - need/2 from the sensor lies on two pieces of path
        # that each fly at least need/2 before leaving the region: in range for >= need
        need = speed * t_c
        r = problem.radii
        shrink = np.maximum(r - need / 2, 0.0)
        h = problem.altitude
        plan_problem = problem.with_ranges(np.sqrt(shrink ** 2 + h * h))
    progress = None
    if args.method == "best" and not args.quiet:
        from ..progress import ProgressPrinter

        progress = ProgressPrinter(label="best")
    time_limit = args.time_limit
    if time_limit is None and args.max_iterations is None:
        time_limit = 10.0
    remaining = None
    if time_limit is not None:
        # the limit counts the whole process: reading, planning and writing; keep back 5%
        # plus what writing the outputs takes (about 2.5 s at 10,000 sensors)
        reserve = min(0.2 * time_limit, 0.05 * time_limit + 0.3 + 2.5e-4 * problem.n)
        remaining = max(0.05 * time_limit,
                        time_limit - reserve - (time.perf_counter() - T_PROCESS))
    res = solve(plan_problem, args.method, candidates=args.candidates, seed=args.seed,
                time_limit=remaining, max_iterations=args.max_iterations, progress=progress,
                tsp_backend=args.tsp_backend)
    if progress is not None:
        progress.close()
    if plan_problem is not problem:
        from ..planning.result import Result

        res = Result.from_path(res.method, problem, res.path, res.order, flops=res.flops,
                               seconds=res.seconds, iterations=res.iterations,
                               interrupted=res.interrupted, stats=res.stats,
                               parameters=res.parameters)
    if not res.feasible:  # never expected: the planners only return covering paths
        bad = problem.ids[int(np.flatnonzero(res.segment < 0)[0])]
        raise InfeasibleError(f"the planned path misses sensor '{bad}'")
    write_plan(res, dep, out, args, formats, speed, t_c, a1_par)
    if res.interrupted:
        warn("interrupted: wrote the best plan found so far")
    return 0


def write_plan(res: Any, dep: Any, out: Path, args: argparse.Namespace, formats: list[str],
               speed: float, t_c: float, a1_par: dict[str, Any]) -> None:
    """Write plan.json, plan.png and the exports (each file atomically)."""
    from ..energy.upload import a1_check
    from ..io.atomic import atomic_write_json
    from ..plotting.plan import plot_plan

    problem = res.problem
    extra = {"range_m": args.range, "start": args.start, "end": args.end,
             "ensure_a1": bool(args.ensure_a1), **a1_par}
    doc = plan_document(res, dep, extra)
    a1 = a1_check(res.path, problem.centers, problem.radii, speed, t_c)
    short = 0
    for s, chk in zip(doc["sensors"], a1):
        s["a1"] = {"in_range_m": float(chk["in_range_m"]), "needed_m": float(chk["needed_m"]),
                   "ok": bool(chk["ok"])}
        short += not chk["ok"]
    doc["a1_flagged"] = int(short)
    if dep.geographic:
        from ..mission.projection import geodesic_distance_to_path

        lat = np.asarray([q[0] for q in doc["path_latlon"]])
        lon = np.asarray([q[1] for q in doc["path_latlon"]])
        d = geodesic_distance_to_path(dep.lat, dep.lon, lat, lon)
        h = problem.altitude
        ground = np.sqrt(np.maximum(dep.given_ranges ** 2 - h * h, 0.0))
        miss = np.flatnonzero(d > ground + 1e-3)
        doc["geodesic_check"] = {"max_excess_m": float(np.max(d - ground)) if len(d) else 0.0,
                                 "ok": bool(miss.size == 0)}
        if miss.size:
            raise InfeasibleError(f"sensor '{problem.ids[int(miss[0])]}' is "
                                  f"{d[miss[0]]:.3f} m from the path on the ellipsoid, beyond "
                                  f"its {ground[miss[0]]:.3f} m range")
    written = []
    if formats:
        from ..mission.export import export_all
        from ..mission.export.flightplan import FlightPlan as Mission

        fw = {"ardupilot": 3, "px4": 12, "generic": 0}[args.firmware]
        mission = Mission.from_plan(doc, dep.projection, altitude_m=args.altitude,
                                    home_amsl_m=args.home_amsl, cruise_speed_mps=speed,
                                    firmware_type=fw)
        written = export_all(mission, out, formats, stem="plan")
    atomic_write_json(out / "plan.json", doc)
    plot_plan(res, out / "plan.png", geographic=dep.geographic)
    from ..plotting.html import write_plan_html
    write_plan_html(doc, out / "plan.html")
    if short:
        warn(f"assumption A1: {short} of {problem.n} sensors are in range for less than the "
             f"{speed * t_c:.1f} m their upload needs (see 'a1' in plan.json; --ensure-a1)")
    msg = (f"{res.method}: {res.length:,.2f} m through {len(res.path) - 2} waypoints, "
           f"{problem.n} sensors served; wrote {out / 'plan.json'}, {out / 'plan.png'}")
    if written:
        msg += ", " + ", ".join(str(w) for w in written)
    print(msg)
