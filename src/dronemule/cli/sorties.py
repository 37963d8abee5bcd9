"""The battery and fleet options of ``dronemule plan`` (issue 12): ``--battery-j``,
``--reserve``, ``--bases``, ``--uavs``, ``--swap-s``, ``--objective``, their checks, the bases,
and the split mission when one flight does not fit.

Every plan's energy (flight + hover, :meth:`Mission.energy_j
<dronemule.mission.mission.Mission.energy_j>`) is compared with the budget ``battery (1 -
reserve)``. A plan that fits is written exactly as before (one flight, no ``sorties``), also
with ``--uavs M`` and ``--objective time``: a flight that fits one battery is never split to
shorten the makespan (:func:`~dronemule.planning.sorties.plan_sorties` keeps it). A plan that
does not fit is split into sorties by :func:`~dronemule.planning.sorties.plan_sorties` with
the time left of ``--time-limit``, the upload times of the schedule, the channels and the
speed; every sensor must first be reachable from a base (exit 3 naming it otherwise).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = [
    "Fleet",
    "add_sortie_args",
    "budget_of",
    "check_sortie_args",
    "fleet_from_args",
    "parse_bases",
    "plan_split_mission",
]

_PAIR = re.compile(r"^\s*[-+0-9.eE]+\s*,\s*[-+0-9.eE]+\s*(;\s*[-+0-9.eE]+\s*,\s*[-+0-9.eE]+\s*)*;?\s*$")


def add_sortie_args(p: argparse.ArgumentParser) -> None:
    """Add the battery and fleet options."""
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


def check_sortie_args(args: argparse.Namespace) -> None:
    """Reject bad option values (exit 2 naming the option)."""
    if args.battery_j is not None and not (math.isfinite(args.battery_j) and args.battery_j > 0):
        raise InputError(f"--battery-j must be a finite number > 0, got {args.battery_j}",
                         field="battery-j")
    if not (math.isfinite(args.reserve) and 0 <= args.reserve < 1):
        raise InputError(f"--reserve must be in [0, 1), got {args.reserve}", field="reserve")
    if args.uavs < 1:
        raise InputError(f"--uavs must be an integer >= 1, got {args.uavs}", field="uavs")
    if not (math.isfinite(args.swap_s) and args.swap_s >= 0):
        raise InputError(f"--swap-s must be a finite number >= 0, got {args.swap_s}",
                         field="swap-s")
    if args.dask is not None:
        from ..experiments.runner import require_distributed
        from .reproduce import _ADDRESS

        require_distributed()            # the optional extra first
        if not _ADDRESS.match(args.dask.strip()):
            raise InputError(f"--dask expects a scheduler address like tcp://host:8786, "
                             f"got {args.dask!r}", field="dask")


def _dask_client(address: str | None) -> Any:
    """A ``distributed.Client`` on ``address`` (None: no Dask); unreachable -> exit 2."""
    if address is None:
        return None
    from ..experiments.runner import require_distributed

    distributed = require_distributed()
    try:
        return distributed.Client(address.strip(), timeout=10)
    except (OSError, TimeoutError) as exc:
        raise InputError(f"cannot reach the Dask scheduler at {address}: {exc}",
                         field="dask") from None


def budget_of(args: argparse.Namespace, scenario: Any) -> tuple[float, float]:
    """``(battery, budget)`` in J: ``--battery-j`` (or ``uav.e_max_j``) and ``x (1 - reserve)``."""
    battery = float(scenario.uav.e_max_j if args.battery_j is None else args.battery_j)
    return battery, battery * (1.0 - float(args.reserve))


def _point_list(text: str) -> list[tuple[float, float]]:
    pts = []
    for part in [t for t in text.split(";") if t.strip()]:
        a, b = (float(v) for v in part.split(","))
        pts.append((a, b))
    return pts


def _file_points(path: Path, geographic: bool) -> list[tuple[float, float]]:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the bases file: {exc}", file=str(path),
                         field="bases") from None
    rows = list(csv.DictReader(text.splitlines()))
    want = ("lat", "lon") if geographic else ("x", "y")
    pts = []
    for i, row in enumerate(rows, start=2):
        low = {str(k).strip().lower(): v for k, v in row.items() if k is not None}
        if any(w not in low for w in want):
            raise InputError(f"the bases file needs columns {want[0]},{want[1]}"
                             f"{' (geographic input)' if geographic else ''}",
                             file=str(path), field="bases")
        try:
            pts.append((float(low[want[0]]), float(low[want[1]])))
        except (TypeError, ValueError):
            raise InputError(f"bad {want[0]},{want[1]} {low[want[0]]!r},{low[want[1]]!r}",
                             file=str(path), row=i, field="bases") from None
    if not pts:
        raise InputError("the bases file lists no base", file=str(path), field="bases")
    return pts


def parse_bases(text: str | None, dep: Any) -> np.ndarray | None:
    """The bases of ``--bases`` in the planning plane (None: the default, the start and the
    end of an open path); ``LAT,LON`` pairs for geographic input are projected."""
    if text is None:
        return None
    geo = bool(dep.geographic)
    if _PAIR.match(text):
        try:
            pts = _point_list(text)
        except ValueError:
            pts = []
        if not pts:
            raise InputError(f"--bases: expected 'A,B;A,B' or a CSV file, got {text!r}",
                             field="bases")
    elif Path(text).is_file():
        pts = _file_points(Path(text), geo)
    else:
        raise InputError(f"--bases: expected 'A,B;A,B' ({'LAT,LON' if geo else 'X,Y'} pairs) "
                         f"or a CSV file, got {text!r}", field="bases")
    arr = np.asarray(pts, float).reshape(-1, 2)
    if not np.all(np.isfinite(arr)):
        raise InputError("--bases: coordinates must be finite", field="bases")
    if geo:
        bad = np.flatnonzero((np.abs(arr[:, 0]) > 90) | (np.abs(arr[:, 1]) > 180))
        if bad.size:
            raise InputError(f"--bases: ({arr[bad[0], 0]:g}, {arr[bad[0], 1]:g}) is not a "
                             f"LAT,LON pair", field="bases")
        x, y = dep.projection.to_xy(arr[:, 0], arr[:, 1])
        arr = np.column_stack([np.atleast_1d(x), np.atleast_1d(y)]).astype(float)
    return arr


@dataclasses.dataclass(frozen=True)
class Fleet:
    """What the split needs: budget, bases, UAV model at the cruise speed, upload times."""

    battery_j: float
    budget_j: float
    bases: np.ndarray | None
    uav: Any
    upload_s: np.ndarray
    speed_mps: float
    channels: int
    hover_power_w: float

    def flight_energy(self, length_m: float) -> float:
        """``c D - c0`` of a flight of ``length_m`` (J)."""
        c, c0 = self.uav.coefficients()
        return c * float(length_m) - c0


def fleet_from_args(args: argparse.Namespace, dep: Any, scenario: Any, upload: Any) -> Fleet:
    """The :class:`Fleet` of the options (bases parsed, upload times of the schedule: zero
    with ``--ideal-upload``)."""
    from ..mission.timeline import upload_times

    battery, budget = budget_of(args, scenario)
    bases = parse_bases(args.bases, dep)
    v = upload.speed_mps
    uav = scenario.uav
    if uav.speed_mps != v:
        uav = dataclasses.replace(uav, speed_kmh=3.6 * v)
    tt = upload_times(dep.bits(upload.data_bits), scenario.radio)
    if args.ideal_upload and not args.ensure_a1:
        tt = np.zeros(dep.problem.n)     # A1: instant uploads (--ensure-a1: the chords)
    return Fleet(battery, budget, bases, uav, np.asarray(tt, float), float(v),
                 int(args.channels), float(scenario.uav.hover_power_w))


def check_reachable(fleet: Fleet, problem: Any) -> None:
    """Exit 3 (InfeasibleError) naming the first sensor no sortie can collect (its round
    trip from the nearest base with its upload exceeds the budget)."""
    from ..planning.sorties import check_reachable as _check

    _check(problem, fleet.budget_j, fleet.bases, fleet.uav, fleet.upload_s,
           hover_power_w=fleet.hover_power_w)


def plan_split_mission(args: argparse.Namespace, dep: Any, scenario: Any, fleet: Fleet,
                       single: Any, time_limit: float | None) -> Any:
    """``(Mission, SortiePlan)`` of the sorties (``single``: the single plan, the giant tour
    of the split; ``time_limit``: seconds left, None with ``--max-iterations`` alone)."""
    from ..mission.mission import Mission
    from ..mission.sortie_mission import (
        GeoSortie,
        joined_result,
        joined_timeline,
        sortie_totals,
    )
    from ..planning.sorties import plan_sorties

    problem = dep.problem
    kw = dict(budget_j=fleet.budget_j, bases=fleet.bases, uav=fleet.uav,
              upload_s=fleet.upload_s, speed_mps=fleet.speed_mps, channels=fleet.channels,
              uavs=int(args.uavs), swap_s=float(args.swap_s), objective=args.objective,
              seed=args.seed, hover_power_w=fleet.hover_power_w)
    client = _dask_client(args.dask)
    try:
        sp = plan_sorties(problem, time_limit=time_limit, single=single,
                          max_iterations=None if single.interrupted else args.max_iterations,
                          client=client, **kw)
    except KeyboardInterrupt:
        # Ctrl-C during the split: the plain optimal split of the tour found so far (no
        # search; fast), so the plan written is still one that fits the battery
        single = single.with_path(single.path, single.order, interrupted=True)
        sp = plan_sorties(problem, time_limit=None, max_iterations=0, single=single,
                          improve=False, vrp=False, **kw)
    finally:
        if client is not None:
            client.close()
    tl = joined_timeline(sp, fleet.upload_s, fleet.speed_mps, fleet.channels)
    res = joined_result(single.for_problem(problem), problem, tl.path)
    params: dict[str, Any] = {"upload_aware": not args.ideal_upload,
                              "channels": fleet.channels,
                              "hover_power_w": fleet.hover_power_w, "sorties": True}
    mission = Mission.from_result(res, dep, scenario=scenario, speed_mps=args.speed,
                                  data_bits=args.data_bits, ensure_a1=args.ensure_a1,
                                  parameters=params, home_amsl_m=args.home_amsl,
                                  firmware=args.firmware)
    totals = sortie_totals(sp, list(problem.ids), float(args.reserve), fleet.battery_j)
    st = sp.stats
    totals["sortie_search"] = {k: (float(st[k]) if isinstance(st[k], float) else st[k])
                               for k in ("seconds", "rounds", "start") if k in st}
    c, c0 = fleet.uav.coefficients()
    proj = dep.projection if dep.geographic else None
    return mission.replace(
        schedule=tl, sorties=tuple(GeoSortie(b, proj) for b in sp.bind(list(problem.ids))),
        sortie_totals=totals,
        sortie_check={"budget_j": fleet.budget_j, "c_j_per_m": c, "c0_j": c0,
                      "hover_power_w": fleet.hover_power_w}), sp


def summary(sp: Any, fleet: Fleet) -> None:
    """The stderr summary of a split mission."""
    e = sp.total_energy_j
    sys.stderr.write(
        f"sorties: {sp.n_sorties} sorties on {len({s.uav for s in sp.sorties})} of "
        f"{sp.uavs} UAV(s); energy {e:,.0f} J in all, makespan {sp.makespan_s:,.1f} s; "
        f"budget {fleet.budget_j:,.0f} J per sortie (battery {fleet.battery_j:,.0f} J), "
        f"largest sortie {max(s.energy_j['total'] for s in sp.sorties):,.0f} J\n")
