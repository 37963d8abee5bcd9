"""``dronemule plan``: plan one flight and write ``plan.json``, ``plan.png``, ``plan.html`` and
the ground-control exports.

Argparse around the library: :func:`~dronemule.mission.deployment.load_deployment`,
:func:`~dronemule.mission.planner.plan_mission` (the searches within ``--time-limit`` /
``--max-iterations``), the sortie split of :mod:`.sorties` when the plan exceeds the battery,
and :meth:`Mission.write <dronemule.mission.mission.Mission.write>`.

Upload-aware by default (issue 11, ``shared/reference/mission-timeline.md``): every written plan
comes with a collection schedule (one upload window per sensor, at most ``--channels`` at a
time) and the holds that make it feasible, verified by an independent re-simulation before
anything is written. ``--method best`` plans for the least mission energy (flight + hover,
:func:`~dronemule.planning.upload_aware.plan_upload_aware`); ``exact`` and ``paper`` keep their
paths and get the holds computed afterwards. ``--ideal-upload`` is the paper's assumption A1
(instant uploads), today's behaviour with its A1 report. Exit codes: 0 done, 2 bad input,
3 no solution, 1 internal error (among them a schedule that fails its check: a bug).
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import numpy as np

from ..errors import InputError
from .common import add_deployment_args, load_from_args, positive, prepare_output_dir, warn


def register(sub: Any) -> None:
    """Add the ``plan`` sub-command."""
    p = sub.add_parser("plan", help="plan a collection flight",
                       description="Plan a UAV flight that comes within range of every sensor "
                       "and collects its data: by default with a collection schedule (one "
                       "upload window per sensor, at most --channels at a time) and the holds "
                       "it needs, verified before writing (--method best: least energy, flight "
                       "+ hover). --ideal-upload: the paper's instant uploads (assumption A1). "
                       "Exit 0 done, 2 bad input, 3 no solution, 1 internal error.")
    add_deployment_args(p)
    p.add_argument("--method", choices=("paper", "exact", "best"), default="best",
                   help="paper: the paper's two steps with K candidates; exact: same order, "
                        "exact points; best: route search (default)")
    p.add_argument("--candidates", "-K", type=int, default=16, metavar="K",
                   help="candidate points per boundary for --method paper (default 16)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the route search")
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="seconds for --method best, whole process, shared among the "
                        "candidates of the upload-aware search (default 10, or none when "
                        "--max-iterations is given)")
    p.add_argument("--max-iterations", type=int, default=None, metavar="N",
                   help="iteration budget for --method best, per candidate of the "
                        "upload-aware search (deterministic; with no --time-limit given "
                        "explicitly it replaces it)")
    p.add_argument("--tsp-backend", choices=("auto", "ortools", "greedy"), default="auto",
                   help="order of visit: OR-Tools routing (the paper's), the scalable greedy + "
                        "2-opt/Or-opt backend, or auto (OR-Tools up to 300 sensors)")
    p.add_argument("--output", "-o", required=True, metavar="DIR", help="output folder")
    p.add_argument("--export", default=None, metavar="LIST",
                   help="flight-plan files beside plan.json for geographic input: "
                        "plan,waypoints,kml,geojson,csv or all")
    p.add_argument("--speed", type=float, default=None, metavar="M/S",
                   help="cruise speed (default the scenario's, 60 km/h = 16.67 m/s)")
    p.add_argument("--data-bits", type=float, default=None, metavar="B",
                   help="bits each sensor uploads where its data_bits column/property gives "
                        "none (default the scenario's radio.bits, 4e5)")
    p.add_argument("--channels", type=int, default=1, metavar="K",
                   help="receiver channels: uploads at the same time (default 1)")
    p.add_argument("--scenario", default=None, metavar="FILE.toml",
                   help="radio/UAV parameters ([radio] bits, bandwidth, SNR; [uav] speed, "
                        "model, e_max_j, p_hover_w): see the README")
    p.add_argument("--ideal-upload", action="store_true",
                   help="the paper's assumption A1: uploads take no time, no schedule or holds "
                        "(the A1 report flags sensors in range too briefly)")
    p.add_argument("--ensure-a1", action="store_true",
                   help="plan on regions shrunk by V T_n / 2 (the 'shrink' candidate of the "
                        "upload-aware search) and compute the holds on that path; with "
                        "--ideal-upload: the old A1 check on that path, no schedule")
    p.add_argument("--home-amsl", type=float, default=0.0, metavar="M",
                   help="take-off point altitude above mean sea level, for exports")
    p.add_argument("--firmware", choices=("ardupilot", "px4", "generic"), default="ardupilot",
                   help="autopilot named in the .plan export (default ardupilot)")
    from .sorties import add_sortie_args

    add_sortie_args(p)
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


def run(args: argparse.Namespace) -> int:
    """Run ``plan``; returns the exit code."""
    from ..mission.mission import Mission, check_exportable
    from . import sorties as fleet_cli

    positive("time-limit", args.time_limit)
    fleet_cli.check_sortie_args(args)
    positive("candidates", args.candidates)
    if args.max_iterations is not None and args.max_iterations < 0:
        raise InputError("--max-iterations must be >= 0", field="max-iterations")
    if args.channels < 1:
        raise InputError(f"--channels must be an integer >= 1, got {args.channels}",
                         field="channels")
    formats: list[str] = []
    if args.export:
        from ..mission.export import parse_export_list

        formats = parse_export_list(args.export)
    scenario, upload = _a1_params(args)
    dep = load_from_args(args)
    check_exportable(dep, formats)
    fleet = fleet_cli.fleet_from_args(args, dep, scenario, upload)
    fleet_cli.check_reachable(fleet, dep.problem)   # exit 3 before anything is written
    out = prepare_output_dir(args.output)
    problem = dep.problem
    progress = None
    if args.method == "best" and not args.quiet:
        from ..progress import ProgressPrinter

        progress = ProgressPrinter(label="best")
    from ..mission.planner import PlanOptions, plan_mission

    options = PlanOptions(method=args.method, seed=args.seed, candidates=args.candidates,
                          tsp_backend=args.tsp_backend, channels=args.channels,
                          speed_mps=args.speed, data_bits=args.data_bits,
                          ideal_upload=args.ideal_upload, ensure_a1=args.ensure_a1,
                          home_amsl_m=args.home_amsl, firmware=args.firmware)
    mission = plan_mission(dep, options, scenario=scenario, max_iterations=args.max_iterations,
                           deadline=_deadline(args.time_limit, args.max_iterations, problem.n),
                           progress=progress,
                           over=lambda r: fleet.flight_energy(r.length)
                           > OVER_MARGIN * fleet.budget_j)
    split = None
    if not isinstance(mission, Mission) or mission.energy_j()["total"] > fleet.budget_j:
        single = mission if not isinstance(mission, Mission) else mission.result
        deadline = _deadline(args.time_limit, args.max_iterations, problem.n)
        left = None if deadline is None else max(0.05 * (args.time_limit or 10.0),
                                                 deadline - time.perf_counter())
        if single.interrupted:   # Ctrl-C: split the plan found so far, without a search
            left = min(left if left is not None else INTERRUPTED_SPLIT_S, INTERRUPTED_SPLIT_S)
        mission, split = fleet_cli.plan_split_mission(args, dep, scenario, fleet, single,
                                                      left)
    if progress is not None:
        progress.close()
    title = None
    if split is not None:
        title = (f"{split.n_sorties} sorties, {len({s.uav for s in split.sorties})} UAV(s): "
                 f"{split.total_energy_j / 1e3:,.1f} kJ, makespan {split.makespan_s:,.0f} s, "
                 f"{problem.n} sensors")
    written = mission.write(out, formats, title=title)
    res = mission.result
    if args.ideal_upload and mission.a1_flagged:
        warn(f"assumption A1: {mission.a1_flagged} of {problem.n} sensors are in range for "
             f"less than the {upload.need_m:.1f} m their upload needs (see 'a1' in plan.json; "
             f"drop --ideal-upload for a schedule with holds)")
    if split is not None:
        fleet_cli.summary(split, fleet)
    elif mission.schedule is not None:
        tl, en = mission.schedule, mission.energy_j()
        sys.stderr.write(
            f"schedule: {tl.duration_s:,.1f} s flight ({tl.hold_total_s:,.1f} s of holds at "
            f"{int(np.count_nonzero(tl.holds_s))} points), {problem.n} uploads on "
            f"{tl.channels} channel(s); energy {en['total']:,.0f} J (flight "
            f"{en['flight']:,.0f} J, hover {en['hover']:,.0f} J) = "
            f"{100 * en['total'] / fleet.battery_j:.1f}% of the battery "
            f"({fleet.battery_j:,.0f} J)\n")
    msg = (f"{res.method}: {mission.length_m:,.2f} m through {len(res.path) - 2} waypoints, "
           f"{problem.n} sensors served; wrote {written[0]}, {written[1]}")
    if split is not None:
        msg = (f"{res.method}: {split.n_sorties} sorties, "
               f"{sum(s.length_m for s in split.sorties):,.2f} m flown, {problem.n} sensors "
               f"served; wrote {written[0]}, {written[1]}")
    exports = [w for w in written[2:] if w.name != "plan.html"]
    if exports:
        msg += ", " + ", ".join(str(w) for w in exports)
    print(msg)
    if res.interrupted:
        warn("interrupted: wrote the best plan found so far")
    return 0


#: seconds of the split after a Ctrl-C in the single plan's search
INTERRUPTED_SPLIT_S = 1.0

#: a first (A1-ideal) plan whose flight alone needs this share of the sortie budget goes to
#: the split at once (the time of the other upload-aware candidates goes to the sorties)
OVER_MARGIN = 1.05


def _deadline(time_limit: float | None, max_iterations: int | None, n: int) -> float | None:
    """The ``perf_counter`` time planning must end by (None: iterations only): the time limit
    counts the whole process (reading, planning, writing), so 5% is kept back plus what
    writing the outputs takes (about 2.5 s at 10,000 sensors)."""
    from . import T_PROCESS

    if time_limit is None and max_iterations is None:
        time_limit = 10.0
    if time_limit is None:
        return None
    reserve = min(0.2 * time_limit, 0.05 * time_limit + 0.3 + 2.5e-4 * n)
    return T_PROCESS + max(0.05 * time_limit, time_limit - reserve)
