"""``dronemule plan``: plan a mission and write ``plan.json``, ``plan.png``, ``plan.html`` and
the ground-control exports.

Argparse around the library, one way down: the options become a
:class:`~dronemule.mission.planner.PlanOptions` (checked there) and one stopping criterion,
:func:`~dronemule.mission.planner.plan_mission` plans one flight or the sorties, and
:meth:`Mission.write <dronemule.mission.mission.Mission.write>` writes the files after the
independent re-checks. Exit codes: 0 done, 2 bad input, 3 no solution, 1 internal error
(among them a plan that fails its independent check: a bug).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .common import add_deployment_args, check_output_dir, load_from_args, positive, warn


def register(sub: Any) -> None:
    """Add the ``plan`` sub-command."""
    p = sub.add_parser("plan", help="plan a collection flight",
                       description="Plan a UAV flight that comes within range of every sensor "
                       "and collects its data: by default with a collection schedule (one "
                       "upload window per sensor, at most --channels at a time) and the holds "
                       "it needs, verified before writing (--method best: least energy, flight "
                       "+ hover); split into sorties from --bases when one battery is not "
                       "enough. --ideal-upload: the paper's instant uploads (assumption A1). "
                       "Exit 0 done, 2 bad input, 3 no solution, 1 internal error.")
    add_deployment_args(p)
    p.add_argument("--method", choices=("paper", "exact", "best"), default="best",
                   help="paper: the paper's two steps with K candidates; exact: same order, "
                        "exact points; best: route search (default)")
    p.add_argument("--candidates", "-K", type=int, default=16, metavar="K",
                   help="candidate points per boundary for --method paper (default 16)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the route search")
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="seconds for the whole process, shared among the searches (default "
                        "10, or none when --max-iterations is given)")
    p.add_argument("--max-iterations", type=int, default=None, metavar="N",
                   help="iteration budget of each search (deterministic; with no "
                        "--time-limit given explicitly it replaces it)")
    p.add_argument("--tsp-backend", choices=("auto", "ortools", "greedy"), default="auto",
                   help="order of visit: OR-Tools routing (the paper's), the scalable greedy + "
                        "2-opt/Or-opt backend, or auto (OR-Tools up to 300 sensors)")
    p.add_argument("--output", "-o", required=True, metavar="DIR", help="output folder")
    p.add_argument("--export", default=None, metavar="LIST",
                   help="flight-plan files beside plan.json for geographic input: "
                        "plan,waypoints,kml,geojson,csv or all")
    p.add_argument("--speed-mps", "--speed", dest="speed_mps", type=float, default=None,
                   metavar="M/S",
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
    p.add_argument("--home-amsl-m", "--home-amsl", dest="home_amsl_m", type=float,
                   default=None, metavar="M",
                   help="take-off point's ground above mean sea level (default: the --dem's "
                        "there, else 0): the exports' home, and on terrain the flight's "
                        "altitude is home + --altitude")
    p.add_argument("--min-clearance", "--min-clearance-m", dest="min_clearance_m", type=float,
                   default=30.0, metavar="M",
                   help="with --dem: least height above the ground along every leg (default 30)")
    p.add_argument("--max-agl", "--max-agl-m", dest="max_agl_m", type=float, default=None,
                   metavar="M",
                   help="refuse (exit 3) a plan higher than M above the ground anywhere (off "
                        "by default; 120 m is the common legal ceiling)")
    p.add_argument("--alt-frame", choices=("relative", "amsl"), default="relative",
                   help="altitudes of the exports: above home (frame 3, default) or above "
                        "mean sea level (frame 0)")
    p.add_argument("--firmware", choices=("ardupilot", "px4", "generic"), default="ardupilot",
                   help="autopilot named in the .plan export (default ardupilot)")
    p.add_argument("--battery-j", type=float, default=None, metavar="J",
                   help="battery energy of one sortie before the reserve (default the UAV "
                        "model's e_max_j, 213,444 J); the UAV's energy per metre is unchanged")
    p.add_argument("--reserve", type=float, default=0.2, metavar="F",
                   help="share of the battery kept in reserve, in [0, 1) (default 0.2; 0 is "
                        "the paper's): a flight may use battery x (1 - reserve)")
    p.add_argument("--bases", default=None, metavar="LIST|FILE",
                   help="where sorties take off, land and swap batteries: 'X,Y;X,Y' "
                        "(LAT,LON;... for geographic input) or a CSV file with x,y or "
                        "lat,lon columns (default the start, and the end of an open path)")
    p.add_argument("--uavs", type=int, default=1, metavar="M",
                   help="UAVs flying the sorties (default 1)")
    p.add_argument("--swap-s", type=float, default=300.0, metavar="S",
                   help="battery swap time between two sorties of a UAV (default 300 s)")
    p.add_argument("--objective", choices=("energy", "time"), default="energy",
                   help="when the plan needs sorties: least sorties then total energy "
                        "(energy, default) or least makespan of the fleet (time)")
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="re-optimise the sorties on this Dask scheduler (tcp://host:8786; "
                        "optional extra: pip install 'dronemule[dask]'); default local "
                        "processes when there are many sorties")
    p.add_argument("--margin", "--margin-m", dest="margin_m", type=float, default=5.0,
                   metavar="M",
                   help="position margin in metres: every upload happens at least M inside "
                        "its sensor's range, so a flight within M of the plan at every instant "
                        "(GNSS error, waypoint radius, corner cutting) still collects every "
                        "sensor (default 5; 0: the ideal plan on the edge of every region)")
    p.add_argument("--zone-buffer", "--zone-buffer-m", dest="zone_buffer_m", type=float,
                   default=None, metavar="M",
                   help="distance every leg keeps from the no-fly zones and inside the fence "
                        "(default the --margin)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress line")
    p.set_defaults(func=run)


def bases_of(text: str | None, geographic: bool) -> list[tuple[float, float]] | None:
    """``--bases``: ``A,B;A,B`` pairs or a CSV file of them (None: the default bases)."""
    from ..io.bases import looks_like_point_list, parse_point_list, read_bases_csv

    if text is None:
        return None
    if looks_like_point_list(text):
        return parse_point_list(text, geographic=geographic)
    if Path(text).is_file():
        return read_bases_csv(text, geographic=geographic)
    raise InputError(f"--bases: expected 'A,B;A,B' ({'LAT,LON' if geographic else 'X,Y'} "
                     f"pairs) or a CSV file, got {text!r}", field="bases")


def options_of(args: argparse.Namespace, geographic: bool) -> Any:
    """The :class:`~dronemule.mission.planner.PlanOptions` of the parsed options (by name)."""
    from ..mission.planner import PlanOptions

    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(PlanOptions)
              if hasattr(args, f.name)}
    values["bases"] = bases_of(args.bases, geographic)
    values["auto_altitude"] = args.altitude == "auto"
    if values.get("home_amsl_m") is None:
        values["home_amsl_m"] = 0.0
    return PlanOptions(**values)


def stop_of(args: argparse.Namespace, n: int) -> Any:
    """The one stopping criterion of ``--time-limit`` / ``--max-iterations``: the time limit
    counts the whole process (:func:`~dronemule.mission.planner.run_budget`)."""
    from ..mission.planner import run_budget
    from . import T_PROCESS

    positive("time-limit", args.time_limit)
    if args.max_iterations is not None and args.max_iterations < 0:
        raise InputError("--max-iterations must be >= 0", field="max-iterations")
    return run_budget(args.time_limit, args.max_iterations, n, T_PROCESS)


def _base(b: dict[str, list[float]]) -> str:
    """A base as the summary prints it (lat, lon for geographic input)."""
    if "latlon" in b:
        return f"({b['latlon'][0]:.5f}, {b['latlon'][1]:.5f})"
    return f"({b['xy'][0]:,.0f}, {b['xy'][1]:,.0f})"


def run(args: argparse.Namespace) -> int:
    """Run ``plan``; returns the exit code."""
    from ..energy.model import Scenario, load_scenario
    from ..mission.export import parse_export_list
    from ..mission.mission import check_exportable
    from ..mission.planner import fleet_of, plan_mission

    formats = parse_export_list(args.export) if args.export else []
    scenario = load_scenario(args.scenario) if args.scenario else Scenario()
    dep = load_from_args(args)
    options = options_of(args, dep.geographic)
    stop = stop_of(args, dep.problem.n)
    check_exportable(dep, formats, auto_altitude=options.auto_altitude)
    out = check_output_dir(args.output)
    fleet = fleet_of(dep, options, scenario)
    progress = None
    if args.method == "best" and not args.quiet:
        from ..progress import ProgressPrinter

        progress = ProgressPrinter(label="best")
    try:
        mission = plan_mission(dep, options, scenario=scenario, stop=stop, progress=progress)
    finally:
        if progress is not None:
            progress.close()
    return write_and_report(mission, out, formats, fleet, ideal_upload=args.ideal_upload)


def write_and_report(mission: Any, out: Path, formats: list[str], fleet: Any, *,
                     ideal_upload: bool = False) -> int:
    """Write the mission's files and print the summaries (stderr) and the files written
    (stdout); returns the exit code (130 for a plan cut short by Ctrl-C)."""
    sp = mission.sortie_plan
    problem = mission.problem
    title = None
    if sp is not None:
        title = (f"{sp.n_sorties} sorties, {len({s.uav for s in sp.sorties})} UAV(s): "
                 f"{sp.total_energy_j / 1e3:,.1f} kJ, makespan {sp.makespan_s:,.0f} s, "
                 f"{problem.n} sensors")
    written = mission.write(out, formats, title=title)
    res = mission.result
    if ideal_upload and mission.a1_flagged:
        warn(f"assumption A1: {mission.a1_flagged} of {problem.n} sensors are in range for "
             f"less than the {mission.upload.need_m:.1f} m their upload needs (see 'a1' in "
             f"plan.json; drop --ideal-upload for a schedule with holds)")
    if sp is not None:
        en = mission.energy_j()   # with the climbs and descents on terrain
        e = en["total"]
        vert = f" (climbs and descents {en['vertical']:,.0f} J)" if "vertical" in en else ""
        sys.stderr.write(
            f"sorties: {sp.n_sorties} sorties on {len({s.uav for s in sp.sorties})} of "
            f"{sp.uavs} UAV(s); energy {e:,.0f} J in all{vert}, makespan "
            f"{sp.makespan_s:,.1f} s; "
            f"budget {float(mission.sortie_check.get('budget_j', fleet.budget_j)):,.0f} J per "
            f"sortie{' for the cruise (after the costliest climb and descent)' if vert else ''} "
            f"(battery {fleet.battery_j:,.0f} J), "
            f"largest sortie {max(s.energy_j['total'] for s in sp.sorties):,.0f} J\n")
        for u in mission.itinerary():
            legs = "; ".join(
                f"s{s['index']} {_base(s['base_start'])}->{_base(s['base_end'])} "
                f"{s['t_takeoff_s']:,.0f}-{s['t_land_s']:,.0f} s, {s['energy_j'] / 1e3:,.1f} kJ "
                f"({100 * s['battery_share']:.0f}%)"
                f"{', ferry (no sensor)' if not s['sensors'] else ''}" for s in u["sorties"])
            sys.stderr.write(f"  UAV {u['uav']} from {_base(u['base_start'])}: {legs}\n")
    elif mission.schedule is not None:
        tl, en = mission.schedule, mission.energy_j()
        sys.stderr.write(
            f"schedule: {tl.duration_s:,.1f} s flight ({tl.hold_total_s:,.1f} s of holds at "
            f"{int(np.count_nonzero(tl.holds_s))} points), {problem.n} uploads on "
            f"{tl.channels} channel(s); energy {en['total']:,.0f} J (flight "
            f"{en['flight']:,.0f} J, hover {en['hover']:,.0f} J"
            + (f", climb and descent {en['vertical']:,.0f} J" if "vertical" in en else "")
            + ") = "
            f"{100 * en['total'] / fleet.battery_j:.1f}% of the battery "
            f"({fleet.battery_j:,.0f} J)\n")
    msg = (f"{res.method}: {mission.length_m:,.2f} m through {len(res.path) - 2} waypoints, "
           f"{problem.n} sensors served; wrote {written[0]}, {written[1]}")
    if sp is not None:
        msg = (f"{res.method}: {sp.n_sorties} sorties, "
               f"{sum(s.length_m for s in sp.sorties):,.2f} m flown, {problem.n} sensors "
               f"served; wrote {written[0]}, {written[1]}")
    exports = [w for w in written[2:] if w.name != "plan.html"]
    if exports:
        msg += ", " + ", ".join(str(w) for w in exports)
    print(msg)
    if res.interrupted:
        warn("interrupted: wrote the best plan found so far (\"interrupted\": true in "
             "plan.json; exit 130)")
        return INTERRUPTED_EXIT
    return 0


#: exit status of a run stopped by Ctrl-C after writing its best plan (128 + SIGINT)
INTERRUPTED_EXIT = 130
