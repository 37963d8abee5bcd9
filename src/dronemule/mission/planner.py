"""``plan_mission``: from a deployment to a checked :class:`~dronemule.mission.mission.Mission`,
for every plan: one flight with its collection schedule, or the sorties (and the fleet) when
one battery is not enough. The command line and the web app are thin layers over it.

Upload-aware by default (``shared/reference/mission-timeline.md``): the mission comes with a
collection schedule (one upload window per sensor, at most ``channels`` at a time) and the
holds that make it feasible. ``best`` plans for the least mission energy (flight + hover) with
:func:`~dronemule.planning.uploads.upload_aware.plan_upload_aware`, which runs several
searches: the one stopping criterion ``stop`` is shared among them (its clock for all of them,
its iteration budget for each). ``exact`` and ``paper`` keep their paths and get the holds
afterwards. ``ideal_upload`` is the paper's assumption A1 (instant uploads).

Every plan's energy is compared with the budget ``battery (1 - reserve)``: a plan that fits is
one flight; one that does not is split into sorties from the bases
(:func:`~dronemule.planning.sorties.sortie_search.plan_sorties`) with the time left, after a
reachability test that raises :class:`~dronemule.errors.InfeasibleError` (the command line's
exit 3) before any search.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..energy.model import Scenario, UavParams
from ..errors import InputError
from ..planning.core.costs import flight_energy
from ..planning.core.problem import Problem
from ..planning.core.result import Result
from ..planning.core.stop import Budget, MaxIterations, StoppingCriterion, criterion_of
from ..progress import announce
from .deployment import Deployment
from .mission import FIRMWARE, Mission, UploadModel
from .terrain import DEFAULT_MIN_CLEARANCE_M

__all__ = ["PlanOptions", "plan_mission", "Fleet", "fleet_of", "check_reachable",
           "run_budget", "MAX_SOLVES", "METHODS", "OBJECTIVES", "TSP_BACKENDS", "DEFAULT_MARGIN_M",
           "margin_problem", "airspace_problem"]

#: most planner calls of the upload-aware ``best`` search (the ideal plan included)
MAX_SOLVES = 8
METHODS = ("best", "exact", "paper")
OBJECTIVES = ("energy", "time")
ALT_FRAMES = ("relative", "amsl")
TSP_BACKENDS = ("auto", "ortools", "greedy")
#: default position margin (m): standalone GNSS error (about 2-3 m horizontal, 95%) plus a
#: typical waypoint acceptance radius (2 m); an RTK receiver and a tight radius allow less
DEFAULT_MARGIN_M = 5.0
#: planned this much deeper than the margin (m), so that the rounding of the window ends
#: (computed on the reduced disks) never leaves a depth a hair under the margin
MARGIN_SLACK_M = 1e-3
#: seconds a time limit keeps back for writing the outputs (besides 5% and a share per sensor)
WRITE_RESERVE_S = 1.2
#: seconds of the split after a Ctrl-C in the single plan's search
INTERRUPTED_SPLIT_S = 1.0
#: a first (A1-ideal) plan whose flight alone needs this share of the sortie budget goes to
#: the split at once (the time of the other upload-aware candidates goes to the sorties)
OVER_MARGIN = 1.05


def _finite(name: str, value: float | None, *, low: float = 0.0, strict: bool = True,
            below: float | None = None) -> None:
    if value is None:
        return
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and \
        math.isfinite(value) and (value > low if strict else value >= low) and \
        (below is None or value < below)
    if not ok:
        rng = f"in [{low:g}, {below:g})" if below is not None else \
            f"{'>' if strict else '>='} {low:g}"
        raise InputError(f"--{name} must be a finite number {rng}, got {value}", field=name)


def _whole(name: str, value: int, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise InputError(f"--{name} must be an integer >= {low}, got {value}", field=name)


@dataclass(frozen=True)
class PlanOptions:
    """How to plan a mission: the options of ``dronemule plan``, dashes as underscores.

    The deployment's options (``--range``, ``--altitude``, ``--start``, ``--end``,
    ``--closed``, ``--crs``) are :func:`~dronemule.mission.deployment.load_deployment`'s
    arguments, the budget (``--time-limit``, ``--max-iterations``) is ``plan_mission``'s
    ``stop``, ``--scenario`` its ``scenario``, and ``--output`` / ``--export`` are
    :meth:`Mission.write <dronemule.mission.mission.Mission.write>`'s. Every value is checked
    here (InputError naming the option), before any search.

    Attributes
    ----------
    method : {'best', 'exact', 'paper'}
        Planner; ``best`` is the route search.
    seed, candidates, tsp_backend
        As :func:`~dronemule.planning.flight.solve.solve`.
    channels : int
        Receiver channels ``K`` of the schedule.
    speed_mps, data_bits : float, optional
        Cruise speed and bits per sensor without a ``data_bits`` of its own (default the
        scenario's).
    ideal_upload : bool
        The paper's A1: no schedule, the A1 report instead.
    ensure_a1 : bool
        Plan on regions shrunk by ``V T_n / 2`` (the 'shrink' candidate), then the holds.
    home_amsl_m, firmware
        For the exports.
    battery_j : float, optional
        Battery of one sortie before the reserve (default the UAV model's ``e_max_j``).
    reserve : float
        Share of the battery kept in reserve, in [0, 1).
    bases : sequence of (a, b), optional
        Where sorties take off, land and swap batteries, in the input's coordinates (LAT,LON
        for geographic input, else X,Y metres); default the start, and the end of an open path.
    uavs : int
        UAVs flying the sorties.
    swap_s : float
        Battery swap time between two sorties of a UAV.
    objective : {'energy', 'time'}
        When the plan needs sorties: least sorties then energy, or least makespan.
    dask : str, optional
        Re-optimise the sorties on this Dask scheduler (``tcp://host:8786``).
    margin_m : float
        Position margin (m): every upload happens at least this far inside its sensor's
        horizontal range, so a flight that stays within ``margin_m`` of the plan at every
        instant still collects every sensor (default :data:`DEFAULT_MARGIN_M`; 0 is the ideal
        point-mass plan on the edge of every region).
    zone_buffer_m : float, optional
        Distance every leg keeps from the no-fly zones and inside the fence (the deployment's
        ``problem.zones``); default ``margin_m``, so that a flight within the margin of the
        plan never enters a zone.
    auto_altitude : bool
        ``--altitude auto``: the lowest constant altitude that clears the ground (the
        deployment's DEM) by ``min_clearance_m`` along every leg and still reaches every
        sensor (:mod:`dronemule.mission.terrain_plan`).
    min_clearance_m : float
        Least height above the ground along every leg, with a DEM (default 30 m).
    max_agl_m : float, optional
        Refuse (exit 3) a plan higher than this above the ground anywhere (120 m is the
        common legal ceiling); off by default.
    alt_frame : {'relative', 'amsl'}
        Altitudes of the exports: above home (frame 3, default) or above mean sea level
        (frame 0).
    """

    method: str = "best"
    seed: int = 0
    candidates: int = 16
    tsp_backend: str = "auto"
    channels: int = 1
    speed_mps: float | None = None
    data_bits: float | None = None
    ideal_upload: bool = False
    ensure_a1: bool = False
    home_amsl_m: float = 0.0
    firmware: str = "ardupilot"
    battery_j: float | None = None
    reserve: float = 0.2
    bases: Sequence[tuple[float, float]] | None = None
    uavs: int = 1
    swap_s: float = 300.0
    objective: str = "energy"
    dask: str | None = None
    margin_m: float = DEFAULT_MARGIN_M
    zone_buffer_m: float | None = None
    auto_altitude: bool = False
    min_clearance_m: float = DEFAULT_MIN_CLEARANCE_M
    max_agl_m: float | None = None
    alt_frame: str = "relative"

    def __post_init__(self) -> None:
        for name, value, choices in (("method", self.method, METHODS),
                                     ("tsp-backend", self.tsp_backend, TSP_BACKENDS),
                                     ("firmware", self.firmware, tuple(FIRMWARE)),
                                     ("objective", self.objective, OBJECTIVES),
                                     ("alt-frame", self.alt_frame, ALT_FRAMES)):
            if value not in choices:
                raise InputError(f"--{name} must be one of {', '.join(choices)}, got "
                                 f"{value!r}", field=name)
        _whole("seed", self.seed, -2 ** 63)
        _whole("candidates", self.candidates, 1)
        _whole("channels", self.channels, 1)
        _whole("uavs", self.uavs, 1)
        _finite("speed", self.speed_mps)
        _finite("data-bits", self.data_bits, strict=False)
        _finite("home-amsl", self.home_amsl_m, low=-math.inf)
        _finite("battery-j", self.battery_j)
        _finite("reserve", self.reserve, strict=False, below=1.0)
        _finite("swap-s", self.swap_s, strict=False)
        _finite("margin", self.margin_m, strict=False)
        _finite("zone-buffer", self.zone_buffer_m, strict=False)
        _finite("min-clearance", self.min_clearance_m, strict=False)
        _finite("max-agl", self.max_agl_m)
        if self.bases is not None:
            pts = tuple((float(a), float(b)) for a, b in self.bases)
            if not pts or not all(math.isfinite(a) and math.isfinite(b) for a, b in pts):
                raise InputError("--bases: give at least one base, with finite coordinates",
                                 field="bases")
            object.__setattr__(self, "bases", pts)
        if self.dask is not None:
            from ..experiments.runner import check_dask_address

            check_dask_address(self.dask)

    @property
    def buffer_m(self) -> float:
        """The buffer kept from the zones: ``zone_buffer_m``, else the margin."""
        return float(self.margin_m if self.zone_buffer_m is None else self.zone_buffer_m)

    def replace(self, **changes: Any) -> PlanOptions:
        """A copy with some options changed (checked again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The options as ``plan.json``'s ``parameters.options`` records them."""
        d = dataclasses.asdict(self)
        if d["bases"] is not None:
            d["bases"] = [list(b) for b in d["bases"]]
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], **changes: Any) -> PlanOptions:
        """The options of :meth:`to_dict` (unknown keys ignored), with ``changes``."""
        known = {f.name for f in dataclasses.fields(cls)}
        values = {k: v for k, v in d.items() if k in known}
        if values.get("bases") is not None:
            values["bases"] = [tuple(b) for b in values["bases"]]
        return cls(**{**values, **changes})


@dataclass(frozen=True)
class Fleet:
    """What the split needs: battery and budget, bases, UAV model at the cruise speed, upload
    times of the schedule, channels."""

    battery_j: float
    budget_j: float
    bases: np.ndarray | None
    uav: UavParams
    upload_s: np.ndarray
    speed_mps: float
    channels: int
    hover_power_w: float

    def flight_energy(self, length_m: float) -> float:
        """``c D - c0`` of a flight of ``length_m`` (J)."""
        return flight_energy(self.uav, length_m)


def _bases_xy(options: PlanOptions, dep: Deployment) -> np.ndarray | None:
    """The bases in the planning plane (``LAT,LON`` pairs of geographic input projected)."""
    if options.bases is None:
        return None
    arr = np.asarray(options.bases, float).reshape(-1, 2)
    if dep.geographic:
        bad = np.flatnonzero((np.abs(arr[:, 0]) > 90) | (np.abs(arr[:, 1]) > 180))
        if bad.size:
            raise InputError(f"--bases: ({arr[bad[0], 0]:g}, {arr[bad[0], 1]:g}) is not a "
                             f"LAT,LON pair", field="bases")
        x, y = dep.projection.to_xy(arr[:, 0], arr[:, 1])
        arr = np.column_stack([np.atleast_1d(x), np.atleast_1d(y)]).astype(float)
    return arr


def fleet_of(dep: Deployment, options: PlanOptions = PlanOptions(),
             scenario: Scenario | None = None) -> Fleet:
    """The :class:`Fleet` of the options (bases projected, upload times of the schedule: zero
    with ``ideal_upload``)."""
    from ..energy.upload import upload_times

    sc = Scenario() if scenario is None else scenario
    upload = UploadModel.from_scenario(sc, speed_mps=options.speed_mps,
                                       data_bits=options.data_bits)
    battery = float(sc.uav.e_max_j if options.battery_j is None else options.battery_j)
    v = upload.speed_mps
    uav = sc.uav if sc.uav.speed_mps == v else dataclasses.replace(sc.uav, speed_kmh=3.6 * v)
    tt = upload_times(dep.bits(upload.data_bits), sc.radio)
    if options.ideal_upload and not options.ensure_a1:
        tt = np.zeros(dep.problem.n)     # A1: instant uploads (ensure_a1: the chords)
    bases = _bases_xy(options, dep)
    budget = battery * (1.0 - float(options.reserve))
    if dep.terrain is not None:   # the costliest take-off climb and landing descent
        from .terrain_plan import vertical_of

        budget -= vertical_of(dep, float(dep.problem.altitude), uav, bases)[0]
    return Fleet(battery, budget, bases, uav, np.asarray(tt, float), float(v),
                 int(options.channels), float(sc.uav.hover_power_w))


def margin_problem(problem: Problem, margin_m: float) -> Problem:
    """The problem to plan on for a position margin: every horizontal range less
    ``margin_m`` (InputError naming a sensor whose range is not more than the margin)."""
    if margin_m <= 0:
        return problem
    rho = problem.radii - (float(margin_m) + MARGIN_SLACK_M)
    bad = np.flatnonzero(rho <= 0)
    if bad.size:
        i = int(bad[0])
        raise InputError(f"sensor '{problem.ids[i]}': horizontal range {problem.radii[i]:g} m "
                         f"is not more than the position margin {margin_m:g} m (--margin)",
                         field="margin")
    return problem.with_radii(rho)


def check_reachable(problem: Problem, fleet: Fleet) -> None:
    """InfeasibleError naming the first sensor no sortie can collect (its round trip from the
    nearest base with its upload exceeds the budget); ``problem`` is the one planned on."""
    from ..planning.sorties.sortie_search import check_reachable as _check

    _check(problem, fleet.budget_j, fleet.bases, uav=fleet.uav, upload_s=fleet.upload_s,
           hover_power_w=fleet.hover_power_w)


def run_budget(seconds: float | None, iterations: int | None, n: int,
               t0: float) -> StoppingCriterion:
    """The one stopping criterion of a whole run (reading, planning, writing) that started at
    the ``perf_counter`` instant ``t0``: a time limit keeps back 5% plus what writing the
    outputs of ``n`` sensors takes (:data:`WRITE_RESERVE_S`, and about 2.5 s more at 10,000;
    at most a fifth of the limit), an iteration budget applies to
    each search; neither given is the default 10 s."""
    from ..planning.core.stop import DEFAULT_RUNTIME_S, Deadline, MultipleCriteria

    limit = DEFAULT_RUNTIME_S if seconds is None and iterations is None else seconds
    crit: list[StoppingCriterion] = []
    if limit is not None:
        limit = float(limit)
        # writing: plan.png (importing matplotlib, drawing), plan.html, the exports: 1.5-1.9 s
        # for 40 sensors measured on a loaded 2-core machine, plus 2.5 s per 10,000 sensors
        reserve = min(0.2 * limit, 0.05 * limit + WRITE_RESERVE_S + 2.5e-4 * n)
        crit.append(Deadline(t0 + max(0.05 * limit, limit - reserve)))
    if iterations is not None:
        crit.append(MaxIterations(int(iterations)))
    return crit[0] if len(crit) == 1 else MultipleCriteria(crit)


def plan_mission(dep: Deployment, options: PlanOptions = PlanOptions(), *,
                 scenario: Scenario | None = None, stop: StoppingCriterion | None = None,
                 progress: Callable[[float, float, int], None] | None = None) -> Mission:
    """Plan ``dep`` as ``dronemule plan`` does and return the (not yet written) Mission.

    Parameters
    ----------
    dep : Deployment
        From :func:`~dronemule.mission.deployment.load_deployment`.
    options : PlanOptions
        Method, seed, upload model, battery and fleet, export settings.
    scenario : Scenario, optional
        Radio and UAV parameters (default :class:`~dronemule.energy.model.Scenario`).
    stop : StoppingCriterion, optional
        The budget of every search of the call (default
        :func:`~dronemule.planning.core.stop.default_stop`, 10 s): a clock (``MaxRuntime``,
        ``Deadline``) counts for all of them together, ``MaxIterations`` for each (the plan is
        then deterministic for a seed).
    progress : callable, optional
        ``progress(elapsed_s, best_length, iteration)`` during the ``best`` searches.

    Raises
    ------
    InfeasibleError
        A sensor that no sortie within the battery budget can collect (before any search).
    InputError
        A bad option or deployment.
    """
    sc = Scenario() if scenario is None else scenario
    if dep.terrain is not None:
        from .terrain_plan import plan_on_terrain

        opts = options.replace(home_amsl_m=float(dep.terrain.home_amsl_m))
        return plan_on_terrain(dep, opts, stop,
                               lambda d, o, st: _plan_once(d, o, sc, st, progress))
    if options.auto_altitude:
        raise InputError("--altitude auto needs a DEM (--dem FILE)", field="altitude")
    return _plan_once(dep, options, sc, stop, progress)


def _plan_once(dep: Deployment, options: PlanOptions, sc: Scenario,
               stop: StoppingCriterion | None,
               progress: Callable[[float, float, int], None] | None) -> Mission:
    """:func:`plan_mission` at the deployment's altitude."""
    budget = Budget.of(stop)
    fleet = fleet_of(dep, options, sc)
    planned = margin_problem(airspace_problem(dep, options, fleet), options.margin_m)
    if planned.zones is not None:   # a sensor whose region lies inside zones: exit 3 now
        from ..planning.flight.zoned import free_problem

        free_problem(planned)
    check_reachable(planned, fleet)
    single = _plan_flight(dep, planned, options, sc, budget, progress,
                          over=lambda r: fleet.flight_energy(r.length)
                          > OVER_MARGIN * fleet.budget_j)
    if isinstance(single, Mission) and single.energy_j()["total"] <= fleet.budget_j:
        return _with_options(single, options)
    giant = single.result if isinstance(single, Mission) else single
    left: float | None = None
    if budget.deadline is not None:
        left = max(0.05 * float(budget.seconds or 0.0), budget.seconds_left())
    if giant.interrupted:   # Ctrl-C: split the plan found so far, without a search
        left = min(left if left is not None else INTERRUPTED_SPLIT_S, INTERRUPTED_SPLIT_S)
    from .sortie_mission import plan_split_mission

    announce(progress, "sorties", f"{dep.problem.n} sensors over a {fleet.budget_j:,.0f} J "
             f"budget per sortie: splitting into sorties from "
             f"{'the start/end' if fleet.bases is None else f'{len(fleet.bases)} base(s)'}"
             f" for {options.uavs} UAV(s)")
    return _with_options(plan_split_mission(dep, planned, options, sc, fleet, giant,
                                            criterion_of(left, None if giant.interrupted
                                                         else budget.iterations)), options)


def airspace_problem(dep: Deployment, options: PlanOptions, fleet: Fleet) -> Problem:
    """The deployment's problem with the buffer kept from its zones (unchanged in open
    airspace); InputError for a start, end or base inside a zone, outside the fence or
    within the buffer of either."""
    pr = dep.problem
    if pr.zones is None:
        return pr
    from .airspace import check_clear_of_buffer, check_outside_zones

    zones = pr.zones.with_buffer(options.buffer_m)
    pts: dict[str, np.ndarray] = {"--start": pr.start}
    if not pr.closed:
        pts["--end"] = pr.end
    if fleet.bases is not None:
        for k, b in enumerate(fleet.bases):
            pts[f"--bases #{k + 1}"] = np.asarray(b, float)
    shown: dict[str, str] = {k: f"{k} {dep.inputs[k[2:]]}" for k in ("--start", "--end")
                             if k in pts and dep.inputs.get(k[2:])}
    if options.bases is not None:
        shown.update({f"--bases #{k + 1}": f"base #{k + 1} ({a:g}, {b:g})"
                      for k, (a, b) in enumerate(options.bases)})
    check_outside_zones(zones, pts, shown)
    check_clear_of_buffer(zones, pts, shown)
    return pr.with_zones(zones)


def _with_options(mission: Mission, options: PlanOptions) -> Mission:
    """The mission with its options recorded in ``parameters.options`` (a re-plan reads
    them back), and the buffer kept from the zones."""
    params = {**mission.parameters, "options": options.to_dict()}
    if mission.problem.zones is not None:
        params["zone_buffer_m"] = options.buffer_m
    return mission.replace(parameters=params)


def _plan_flight(dep: Deployment, problem: Problem, o: PlanOptions, sc: Scenario,
                 budget: Budget,
                 progress: Callable[[float, float, int], None] | None,
                 over: Callable[[Result], bool]) -> Mission | Result:
    """One flight with its schedule, planned on ``problem`` (the deployment's, or its ranges
    less the margin); the first ``best`` result at once when ``over`` says it is far over the
    battery (the giant tour of the sorties)."""
    from ..energy.upload import upload_times
    from ..planning.flight.solve import solve
    from ..planning.uploads.holds import hold_step_s, quantise_holds
    from ..planning.uploads.timeline import schedule
    from ..planning.uploads.upload_aware import plan_upload_aware, shrunk_problem

    upload = UploadModel.from_scenario(sc, speed_mps=o.speed_mps, data_bits=o.data_bits)

    def run(pr: Any, stop: StoppingCriterion) -> Any:
        return solve(pr, o.method, stop=stop, seed=o.seed, candidates=o.candidates,
                     progress=progress, tsp_backend=o.tsp_backend)

    common = dict(scenario=sc, speed_mps=o.speed_mps, data_bits=o.data_bits,
                  ensure_a1=o.ensure_a1, home_amsl_m=o.home_amsl_m, firmware=o.firmware)
    if o.ideal_upload:
        res = run(upload.a1_problem(problem) if o.ensure_a1 else problem, budget.share(1))
        return Mission.from_result(res, dep, parameters={"margin_m": float(o.margin_m)},
                                   **common)  # type: ignore[arg-type]

    bits = dep.bits(upload.data_bits)
    tt = upload_times(bits, sc.radio)
    v, k = upload.speed_mps, int(o.channels)
    uav = sc.uav if sc.uav.speed_mps == v else dataclasses.replace(sc.uav, speed_kmh=3.6 * v)
    calls = MAX_SOLVES if o.method == "best" and not o.ensure_a1 else 1
    made, interrupted, overhead = [0], [False], [0.0]

    def solve_fn(pr: Any) -> Any:
        # after a Ctrl-C, the candidates still to come get no search (construction only)
        stop = MaxIterations(0) if interrupted[0] else budget.share(calls - made[0],
                                                                    overhead[0])
        made[0] += 1
        t0 = time.perf_counter()
        left = stop.remaining()
        r = run(pr, stop)
        if left != float("inf"):   # what a call takes beyond its budget (set-up, checks)
            overhead[0] = max(overhead[0], time.perf_counter() - t0 - left + 0.05)
        interrupted[0] |= bool(r.interrupted)
        return r

    candidates: list[dict[str, Any]] = []
    if o.ensure_a1:
        depth = (bits >= 0)  # every sensor: the full shrink V T_n / 2
        res = solve_fn(shrunk_problem(problem, tt, v, depth) if np.any(tt > 0) else problem)
        res = res.for_problem(problem)
        tl = schedule(res.path, problem.centers, problem.radii, tt, v, k)
    elif o.method == "best" and not (first := solve_fn(problem)).interrupted and over(first):
        return first
    elif o.method == "best" and not first.interrupted:
        more = MAX_SOLVES - 1
        if budget.deadline is not None:   # fewer candidates when their overhead eats the time
            left = budget.seconds_left()
            while more > 2 and left / more < 2.0 * overhead[0]:
                more -= 1
            calls = 1 + more
        announce(progress, "candidates", f"up to {more} more plans with holds and shrunk "
                 f"regions for the least energy")
        plan = plan_upload_aware(problem, solve_fn, tt, v, channels=k, uav=uav,
                                 hover_power_w=sc.uav.hover_power_w,
                                 max_solves=1 + more, ideal=first)
        res, tl = plan.best.result.for_problem(problem), plan.best.timeline
        candidates = plan.report()
        if interrupted[0] and not res.interrupted:   # report the Ctrl-C on the plan written
            res = res.with_path(res.path, res.order, interrupted=True)
    elif o.method == "best":   # Ctrl-C in the first search: its plan, holds afterwards
        res = first
        tl = schedule(res.path, problem.centers, problem.radii, tt, v, k)
    else:
        res = solve_fn(problem)
        tl = schedule(res.path, problem.centers, problem.radii, tt, v, k)
    tl = quantise_holds(tl, hold_step_s(o.firmware))   # the holds the autopilot keeps
    if len(tl.path) != len(res.path) or not np.array_equal(tl.path, res.path):
        res = res.with_path(tl.path, res.order)
    params: dict[str, Any] = {"upload_aware": True, "channels": k,
                              "margin_m": float(o.margin_m),
                              "data_bits_per_sensor": bool(
                                  dep.data_bits is not None
                                  and np.any(~np.isnan(np.asarray(dep.data_bits, float)))),
                              "hover_power_w": sc.uav.hover_power_w,
                              "holds_exact": bool(tl.exact),
                              "holds_lower_bound_s": float(tl.lower_bound_s)}
    if candidates:
        params["upload_candidates"] = candidates
    mission = Mission.from_result(res, dep, parameters=params, **common)  # type: ignore[arg-type]
    return mission.replace(schedule=tl)
