"""``dronemule replan``: plan what is left of a mission that was cut short.

Argparse around :func:`dronemule.mission.replan.replan`: the old ``plan.json``, what was done
(``--flown``, ``--reached``, ``--collected``), the sensors file it was planned from (its
``parameters.input``, or ``--sensors``), and the options to change; the files are written as
by ``dronemule plan``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..errors import InputError
from .common import check_output_dir, parse_point, positive

#: options of ``plan`` a re-plan may change (the others are the old plan's)
OVERRIDES = ("bases", "uavs", "battery_j", "reserve", "swap_s", "objective", "margin_m",
             "seed", "channels", "firmware")


DESCRIPTION = (
    "Plan the sensors a mission has not collected yet: those of sorties not flown, whose "
    "upload window had not ended when the UAV reached the given waypoint, and not listed as "
    "collected; with the old plan's options (bases, battery, UAVs, margin) unless given. "
    "Exit 0 done (also when nothing is left), 2 bad input, 3 no solution.")


def register(sub: Any) -> None:
    """Add the ``replan`` sub-command."""
    p = sub.add_parser("replan", help="plan what is left of a mission cut short",
                       description=DESCRIPTION)
    p.add_argument("plan", metavar="PLAN_JSON", help="the plan.json of the mission")
    p.add_argument("--flown", default=None, metavar="LIST",
                   help="sorties flown whole, e.g. u1s1,u1s2 (a plan without sorties: u1s1)")
    p.add_argument("--reached", action="append", default=[], metavar="SORTIE:WP",
                   help="the UAV reached waypoint WP of SORTIE (its index in that sortie's "
                        "path, 0 the base; the exports' seq), e.g. u1s3:9; repeatable")
    p.add_argument("--collected", default=None, metavar="FILE",
                   help="sensor ids whose data arrived, one a line (e.g. the gateway's log)")
    p.add_argument("--sensors", default=None, metavar="FILE",
                   help="the sensors file the plan was made from (default its "
                        "parameters.input)")
    p.add_argument("--scenario", default=None, metavar="FILE.toml",
                   help="radio/UAV parameters, as for plan (not stored in plan.json)")
    p.add_argument("--output", "-o", required=True, metavar="DIR", help="output folder")
    p.add_argument("--export", default=None, metavar="LIST",
                   help="flight-plan files, as for plan")
    p.add_argument("--time-limit", type=float, default=None, metavar="S")
    p.add_argument("--max-iterations", type=int, default=None, metavar="N")
    p.add_argument("--bases", default=None, metavar="LIST|FILE")
    p.add_argument("--uavs", type=int, default=None, metavar="M")
    p.add_argument("--battery-j", type=float, default=None, metavar="J")
    p.add_argument("--reserve", type=float, default=None, metavar="F")
    p.add_argument("--swap-s", type=float, default=None, metavar="S")
    p.add_argument("--objective", choices=("energy", "time"), default=None)
    p.add_argument("--margin", "--margin-m", dest="margin_m", type=float, default=None,
                   metavar="M")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--channels", type=int, default=None, metavar="K")
    p.add_argument("--firmware", choices=("ardupilot", "px4", "generic"), default=None)
    p.add_argument("--quiet", "-q", action="store_true", help="no progress line")
    p.set_defaults(func=run)


def _doc(path: str) -> dict[str, Any]:
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"cannot read the plan: {exc.strerror}", file=path) from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"not a plan.json: {exc}", file=path) from None
    if not isinstance(doc, dict) or not isinstance(doc.get("sensors"), list) or \
            not isinstance(doc.get("parameters"), dict):
        raise InputError("not a dronemule plan.json (no sensors or parameters)", file=path)
    return doc


def _ids(path: str) -> list[str]:
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the collected list: {exc}", file=path,
                         field="collected") from None
    return [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]


def _here(path: str, what: str) -> str:
    """A file the plan names (its no-fly zones, its fence), which must still be there."""
    if not Path(path).is_file():
        raise InputError(f"the plan's {what} file {path!r} is not here (re-plan from the "
                         f"folder the plan was made in)", field="plan")
    return path


def run(args: argparse.Namespace) -> int:
    """Run ``replan``; returns the exit code."""
    from ..energy.model import Scenario, load_scenario
    from ..mission.deployment import load_deployment
    from ..mission.export import parse_export_list
    from ..mission.mission import check_exportable
    from ..mission.planner import PlanOptions, fleet_of, run_budget
    from ..mission.replan import replan
    from . import T_PROCESS
    from .plan import bases_of, write_and_report

    doc = _doc(args.plan)
    par = doc["parameters"]
    formats = parse_export_list(args.export) if args.export else []
    scenario = load_scenario(args.scenario) if args.scenario else Scenario()
    source = args.sensors or par.get("input")
    if not source:
        raise InputError("the plan names no sensors file: give --sensors", field="sensors")
    if not Path(source).is_file():
        raise InputError(f"the plan's sensors file {source!r} is not here: give --sensors",
                         field="sensors")
    closed = bool(par.get("closed", doc.get("closed", False)))
    dep = load_deployment(source, range_m=par.get("range_m"),
                          altitude=float(par.get("altitude_m") or 0.0),
                          start=parse_point(par.get("start"), "start"),
                          end=None if closed else parse_point(par.get("end"), "end"),
                          closed=closed, crs=doc.get("crs"),
                          no_fly=tuple(_here(f, "no-fly zones") for f in par.get("no_fly") or ()),
                          fence=None if not par.get("fence") else _here(par["fence"], "fence"),
                          dem=None if not par.get("dem") else _here(par["dem"], "DEM"),
                          home_amsl=(doc.get("terrain") or {}).get("home_amsl_m"),
                          sensor_height=float((doc.get("terrain") or {}).get("sensor_height_m")
                                              or 0.0))
    positive("time-limit", args.time_limit)
    if args.max_iterations is not None and args.max_iterations < 0:
        raise InputError("--max-iterations must be >= 0", field="max-iterations")
    overrides = {k: getattr(args, k) for k in OVERRIDES if getattr(args, k) is not None}
    if "bases" in overrides:
        overrides["bases"] = bases_of(args.bases, dep.geographic)
    flown = [s for s in (args.flown or "").split(",") if s.strip()]
    collected = _ids(args.collected) if args.collected else []
    check_exportable(dep, formats)
    out = check_output_dir(args.output)
    progress = None
    if not args.quiet:
        from ..progress import ProgressPrinter

        progress = ProgressPrinter(label="best")
    stop = run_budget(args.time_limit, args.max_iterations, dep.problem.n, T_PROCESS)
    try:
        mission = replan(doc, dep, flown=flown, reached=args.reached, collected=collected,
                         scenario=scenario, stop=stop, progress=progress, **overrides)
    finally:
        if progress is not None:
            progress.close()
    cont = mission.parameters["continues"]
    sys.stderr.write(f"replan: {len(cont['collected'])} of {len(doc['sensors'])} sensors "
                     f"collected, {len(cont['left'])} left"
                     + (": nothing is left to collect" if not cont["left"] else "") + "\n")
    fleet = fleet_of(mission.deployment,
                     PlanOptions.from_dict(mission.parameters.get("options") or {}), scenario)
    return write_and_report(mission, out, formats, fleet)
