"""Optimal communication range ``r*`` (paper, section V-A, eqs. (12)-(13)), planner-agnostic.

The planner is any callable ``planner(r, warm) -> (distance_m, solution)`` that plans the
``u0 -> sensors -> u_{N+1}`` flight for a common slant range ``r`` (metres). ``warm`` is
``None`` or the best solution found at a smaller range; since the disks only grow with
``r``, a solution feasible at a smaller range is feasible at ``r``, so the planner may return
it unchanged when it cannot do better.

What :func:`optimize_range` does:

1. sweeps ``r`` over a grid in increasing order (by default ``r_min .. 1.25 r_s*``, i.e. also
   beyond the feasible interval so that a plot shows it), warm-starting each call;
2. makes ``D(r)`` non-increasing with a running minimum over every evaluated range, keeping
   the solution that achieved it (so a noisy heuristic cannot make ``D`` rise);
3. finds ``r_uav* = min{r : E_uav(D(r)) <= E_max}`` by bisection on that monotone ``D(r)``
   (``r_min``, normally 0, when ``D(r_min)`` already fits);
4. takes ``r_s*`` in closed form (:func:`dronemule.energy.r_s_max`);
5. minimises ``C(r) = lam e_s(r) + E_uav(D(r))`` over ``[r_uav*, r_s*]``: coarse grid, then
   bounded Brent (golden section + parabolic steps) on the bracket around the best grid point;
6. raises :class:`dronemule.errors.InfeasibleError` when ``r_uav* > r_s*`` (never clips).

Example
-------
A planner for one sensor at ``(0, H)`` between ``(-L, 0)`` and ``(L, 0)``, where the shortest
path has the closed form ``D(r) = 2 sqrt(L^2 + max(H - r, 0)^2)``:

>>> import math
>>> from dronemule.energy.rangeopt import optimize_range
>>> def planner(r, warm):
...     return 2 * math.hypot(10_000.0, max(15_000.0 - r, 0.0)), None
>>> res = optimize_range(planner, n_sensors=1)
>>> round(res.r_uav_min_m), round(res.r_s_max_m), res.r_uav_min_m <= res.r_star_m <= res.r_s_max_m
(3820, 8207, True)

With the real planner, :func:`range_planner` builds it from a problem (each range gets a
fresh iteration budget, so the sweep is deterministic)::

    from dronemule.energy.rangeopt import optimize_range, range_planner, write_range_curve_csv

    rr = optimize_range(range_planner(problem, "exact"), problem.n, scenario=scenario,
                        r_min_m=problem.altitude)
    write_range_curve_csv(rr, "range_curve.csv")
    rr.r_star_m, rr.solution  # the plan at r*: a Result, feasible at r*
"""

from __future__ import annotations

import bisect
import csv
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from scipy.optimize import minimize_scalar

from ..errors import InfeasibleError, InputError
from .model import CostParams, RadioParams, Scenario, UavParams, r_s_max, sensor_term, uav_energy

if TYPE_CHECKING:
    from ..planning.core.problem import Problem
    from ..planning.search import SearchParams

__all__ = ["Planner", "CurveRow", "RangeResult", "optimize_range", "range_planner",
           "write_range_curve_csv", "CURVE_COLUMNS"]

Planner = Callable[[float, Any], tuple[float, Any]]
"""``planner(r_m, warm) -> (distance_m, solution)``; see the module docstring."""

CURVE_COLUMNS = ("r_m", "distance_m", "e_uav_j", "e_sensors_j", "cost_j", "planner_distance_m",
                 "feasible")
"""Columns of :func:`write_range_curve_csv`, in order."""


def range_planner(problem: Problem, method: str = "best", *, max_iterations: int | None = 300,
                  seed: int = 0, candidates: int = 16, params: SearchParams | None = None,
                  tsp_backend: str = "auto") -> Planner:
    """A :data:`Planner` that solves ``problem`` with every sensor's range set to ``r``.

    Parameters
    ----------
    problem : Problem
        The deployment; its own ranges are ignored. Ranges below the flight altitude are
        raised to it (a slant range cannot be shorter).
    method : str
        ``best`` (default), ``exact`` or ``paper`` (see
        :func:`dronemule.planning.flight.solve.solve`).
    max_iterations : int or None
        Route-search iterations per range for ``best`` (a new
        :class:`~dronemule.planning.core.stop.MaxIterations` each call, so the sweep is
        deterministic); None gives ``solve``'s default time budget.
    seed, candidates, params, tsp_backend
        Passed to ``solve``.

    Returns
    -------
    callable
        ``planner(r_m, warm) -> (length_m, Result)``, warm-started with ``warm``.
    """
    from ..planning.core.stop import MaxIterations
    from ..planning.flight.solve import solve

    def planner(r: float, warm: Any) -> tuple[float, Any]:
        pr = problem.with_ranges(np.full(problem.n, max(float(r), problem.altitude)))
        stop = MaxIterations(max_iterations) if max_iterations is not None else None
        res = solve(pr, method, stop=stop, seed=seed, params=params, candidates=candidates,
                    warm=warm, tsp_backend=tsp_backend)
        return res.length, res

    return planner


class CurveRow(NamedTuple):
    """One evaluated range of the sweep.

    ``distance_m`` is the running minimum of the planner's lengths over all evaluated ranges
    ``<= r_m`` (non-increasing along the curve); ``planner_distance_m`` is what the planner
    returned at ``r_m`` itself. ``e_sensors_j`` is the unweighted sensor term, so
    ``cost_j = lam * e_sensors_j + e_uav_j``. ``feasible``: ``r_uav* <= r_m <= r_s*``.
    """

    r_m: float
    distance_m: float
    e_uav_j: float
    e_sensors_j: float
    cost_j: float
    planner_distance_m: float
    feasible: bool


@dataclass(frozen=True)
class RangeResult:
    """Outcome of :func:`optimize_range`.

    Attributes
    ----------
    r_star_m : float
        Optimal range ``r*`` (nan when infeasible).
    r_uav_min_m : float
        ``r_uav*``, the least range whose flight fits the battery (within ``tol_m``; the
        value found is one that fits). ``inf`` if no swept range fits.
    r_s_max_m : float
        ``r_s*``, the largest range the peak transmit power reaches at the target SNR.
    cost_j, e_uav_j, e_sensors_j, distance_m : float
        ``C(r*)``, ``E_uav(D(r*))``, the unweighted sensor term and ``D(r*)`` (nan when
        infeasible); ``cost_j = lam * e_sensors_j + e_uav_j``.
    feasible : bool
        Whether ``r_uav* <= r_s*``.
    curve : tuple of CurveRow
        Every evaluated range (grid, bisection and refinement points), sorted by ``r``.
    solution : Any
        The planner's solution achieving ``D(r*)`` (computed at ``solution_r_m <= r*``, hence
        feasible at ``r*``); None when infeasible.
    solution_r_m : float
        Range at which the planner produced ``solution``.
    params : dict
        Parameters (``scenario``), derived values (``derived``), ``n_sensors``, the sweep
        settings (``sweep``) and the caller's ``params_extra``; JSON-serialisable.
    n_sensors : int
        ``N`` used by the cost.
    planner_calls : int
        Number of planner evaluations.
    """

    r_star_m: float
    r_uav_min_m: float
    r_s_max_m: float
    cost_j: float
    e_uav_j: float
    e_sensors_j: float
    distance_m: float
    feasible: bool
    curve: tuple[CurveRow, ...]
    solution: Any = field(repr=False, compare=False)
    solution_r_m: float
    params: Mapping[str, Any] = field(repr=False, compare=False)
    n_sensors: int = 0
    planner_calls: int = 0

    @property
    def lam(self) -> float:
        """The weight ``lambda`` used."""
        return float(self.params["scenario"]["cost"]["lam"])

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (everything except ``solution``; infinities become None)."""
        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {"r_star_m": num(self.r_star_m), "r_uav_min_m": num(self.r_uav_min_m),
                "r_s_max_m": num(self.r_s_max_m), "cost_j": num(self.cost_j),
                "e_uav_j": num(self.e_uav_j), "e_sensors_j": num(self.e_sensors_j),
                "distance_m": num(self.distance_m), "feasible": self.feasible,
                "solution_r_m": num(self.solution_r_m), "n_sensors": self.n_sensors,
                "planner_calls": self.planner_calls,
                "curve": [dict(zip(CURVE_COLUMNS, (num(v) if not isinstance(v, bool) else v
                                                   for v in row))) for row in self.curve],
                "params": dict(self.params)}


class _Sweep:
    """Cache of planner evaluations with the running-minimum envelope of ``D(r)``."""

    def __init__(self, planner: Planner) -> None:
        self.planner = planner
        self.r: list[float] = []      # sorted ranges
        self.d: list[float] = []      # planner distances at those ranges
        self.sol: list[Any] = []
        self.calls = 0

    def best_below(self, r: float, inclusive: bool) -> tuple[float, Any, float]:
        """``(D, solution, r_sol)``: the shortest path among ranges ``< r`` (``<= r``)."""
        k = bisect.bisect_right(self.r, r) if inclusive else bisect.bisect_left(self.r, r)
        if k == 0:
            return math.inf, None, math.nan
        i = int(np.argmin(self.d[:k]))   # first minimum: the smallest range achieving it
        return self.d[i], self.sol[i], self.r[i]

    def distance(self, r: float) -> float:
        """Monotone ``D(r)``, evaluating the planner at ``r`` first if needed."""
        k = bisect.bisect_left(self.r, r)
        if k == len(self.r) or self.r[k] != r:
            d_warm, warm, _ = self.best_below(r, inclusive=False)
            out = self.planner(float(r), warm if math.isfinite(d_warm) else None)
            try:
                d, sol = out
                d = float(d)
            except (TypeError, ValueError):
                raise TypeError("planner must return (distance_m: float, solution), got "
                                f"{type(out).__name__}") from None
            if math.isnan(d) or d < 0:
                raise ValueError(f"planner returned distance {d} at r = {r} m")
            self.calls += 1
            self.r.insert(k, float(r))
            self.d.insert(k, d)
            self.sol.insert(k, sol)
        return self.best_below(r, inclusive=True)[0]


def _fmt_km(x: float) -> str:
    return f"{x / 1000.0:.3f} km" if math.isfinite(x) else str(x)


def optimize_range(planner: Planner, n_sensors: int, *, scenario: Scenario | None = None,
                   radio: RadioParams | None = None, uav: UavParams | None = None,
                   cost_params: CostParams | None = None,
                   r_grid: Sequence[float] | np.ndarray | None = None, r_max_m: float | None = None,
                   n_grid: int = 41, r_min_m: float = 0.0, tol_m: float = 1.0,
                   strict: bool = True, params_extra: Mapping[str, Any] | None = None
                   ) -> RangeResult:
    """Find ``r* = argmin C(r)`` over ``[r_uav*, r_s*]`` for a given path planner.

    Parameters
    ----------
    planner : callable
        ``planner(r_m, warm) -> (distance_m, solution)``. ``warm`` is None or the solution
        with the shortest path among the ranges already evaluated below ``r_m`` (feasible at
        ``r_m``). ``distance_m`` may be ``inf`` (no path at that range) but not nan/negative.
    n_sensors : int
        Number of sensors ``N`` (enters the cost with ``sensor_term='sum'``).
    scenario : Scenario, optional
        Radio, UAV and cost parameters (defaults of the note).
    radio, uav, cost_params : optional
        Override the corresponding part of ``scenario``.
    r_grid : sequence or array of float, optional
        Coarse grid of ranges (m). Default: ``n_grid`` evenly spaced ranges from ``r_min_m``
        to ``r_max_m``. ``r_min_m`` and ``r_s*`` are always added.
    r_max_m : float, optional
        End of the default grid; default ``1.25 r_s*`` (at least ``r_min_m + 1 m``).
    n_grid : int
        Size of the default grid (>= 3).
    r_min_m : float
        Smallest range considered (0; use the flight altitude when ``h > 0``, since ``r`` is
        a slant range).
    tol_m : float
        Tolerance (m) on ``r_uav*`` (bisection) and on ``r*`` (refinement).
    strict : bool
        If True (default) an empty interval raises :class:`InfeasibleError`; if False a
        result with ``feasible=False`` and nan optimum is returned instead.
    params_extra : mapping, optional
        Extra JSON-serialisable entries merged into ``result.params`` (input file, seed...).

    Returns
    -------
    RangeResult

    Raises
    ------
    InfeasibleError
        ``r_uav* > r_s*`` (only with ``strict``); one line giving both values. The
        ``feasible=False`` result is attached as the exception's ``result`` attribute.
    InputError
        Bad grid or settings.
    """
    sc = Scenario() if scenario is None else scenario
    rp = sc.radio if radio is None else radio
    up = sc.uav if uav is None else uav
    cp = sc.cost if cost_params is None else cost_params
    sc = Scenario(radio=rp, uav=up, cost=cp)
    n = int(n_sensors)
    if n < 0:
        raise InputError(f"n_sensors must be >= 0, got {n_sensors}")
    if not (math.isfinite(r_min_m) and r_min_m >= 0):
        raise InputError(f"r_min_m must be a finite number >= 0, got {r_min_m}")
    if not (math.isfinite(tol_m) and tol_m > 0):
        raise InputError(f"tol_m must be > 0, got {tol_m}")
    rs = r_s_max(rp)
    c, c0 = up.coefficients()

    if r_grid is None:
        if n_grid < 3:
            raise InputError(f"n_grid must be >= 3, got {n_grid}")
        r_hi = max(1.25 * rs, r_min_m + 1.0) if r_max_m is None else float(r_max_m)
        if not (math.isfinite(r_hi) and r_hi > r_min_m):
            raise InputError(f"r_max_m must exceed r_min_m = {r_min_m}, got {r_max_m}")
        grid = np.linspace(r_min_m, r_hi, int(n_grid))
    else:
        grid = np.asarray(r_grid, dtype=float).reshape(-1)
        if grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(grid < r_min_m):
            raise InputError(f"r_grid must be finite ranges >= r_min_m = {r_min_m} m")
    pts = {float(x) for x in grid} | {float(r_min_m)}
    if rs >= r_min_m:
        pts.add(float(rs))
    grid_pts = sorted(pts)

    sweep = _Sweep(planner)

    def fits(r: float) -> bool:
        return float(uav_energy(sweep.distance(r), up)) <= up.e_max_j

    def cost_at(r: float) -> float:
        d = sweep.distance(r)
        return cp.lam * float(sensor_term(r, n, rp, cp)) + (c * d - c0)

    # 1-2. the sweep in increasing r (warm starts, running minimum)
    for r in grid_pts:
        sweep.distance(r)
    # 3. r_uav*: bisection on the monotone D(r)
    first = next((i for i, r in enumerate(grid_pts) if fits(r)), None)
    if first is None:
        r_uav = math.inf
    elif first == 0:
        r_uav = grid_pts[0]
    else:
        lo, hi = grid_pts[first - 1], grid_pts[first]
        while hi - lo > tol_m:
            mid = 0.5 * (lo + hi)
            if fits(mid):
                hi = mid
            else:
                lo = mid
        r_uav = hi
    feasible = r_uav <= rs and rs >= r_min_m

    # 5. coarse grid, then bounded Brent on the bracket around the best grid point
    if feasible:
        cand = [r for r in sweep.r if r_uav <= r <= rs]
        costs = [cost_at(r) for r in cand]
        i = int(np.argmin(costs))
        a, b = cand[max(i - 1, 0)], cand[min(i + 1, len(cand) - 1)]
        if b - a > tol_m:
            minimize_scalar(cost_at, bounds=(a, b), method="bounded",
                            options={"xatol": tol_m, "maxiter": 200})

    # final envelope over every evaluation; r* = argmin of the written curve in the interval
    rows: list[CurveRow] = []
    best_d = math.inf
    for r, d in zip(sweep.r, sweep.d):
        best_d = min(best_d, d)
        es = float(sensor_term(r, n, rp, cp))
        e_uav = c * best_d - c0
        rows.append(CurveRow(r, best_d, e_uav, es, cp.lam * es + e_uav, d,
                             bool(feasible and r_uav <= r <= rs)))
    params: dict[str, Any] = {
        "scenario": sc.to_dict(), "derived": sc.derived(), "n_sensors": n,
        "sweep": {"r_min_m": float(r_min_m), "r_max_m": float(grid_pts[-1]),
                  "n_grid": len(grid_pts), "tol_m": float(tol_m),
                  "grid": "user" if r_grid is not None else "linspace"}}
    if params_extra:
        params.update(dict(params_extra))

    if feasible:
        inside = [row for row in rows if row.feasible]
        star = min(inside, key=lambda row: row.cost_j)
        _, sol, sol_r = sweep.best_below(star.r_m, inclusive=True)
        return RangeResult(star.r_m, r_uav, rs, star.cost_j, star.e_uav_j, star.e_sensors_j,
                           star.distance_m, True, tuple(rows), sol, sol_r, params, n,
                           sweep.calls)
    nan = math.nan
    res = RangeResult(nan, r_uav, rs, nan, nan, nan, nan, False, tuple(rows), None, nan,
                      params, n, sweep.calls)
    if strict:
        if not math.isfinite(r_uav):
            why = (f"r_uav* > {_fmt_km(grid_pts[-1])} (no swept range fits E_max = "
                   f"{up.e_max_j:.0f} J), r_s* = {_fmt_km(rs)}")
        elif rs < r_min_m:
            why = f"r_s* = {_fmt_km(rs)} < r_min = {_fmt_km(r_min_m)}, r_uav* = {_fmt_km(r_uav)}"
        else:
            why = f"r_uav* = {_fmt_km(r_uav)} > r_s* = {_fmt_km(rs)}"
        err = InfeasibleError(f"no feasible communication range: {why}")
        err.result = res
        raise err
    return res


def write_range_curve_csv(result: RangeResult, path: str | Path) -> Path:
    """Write the sweep curve as CSV with columns :data:`CURVE_COLUMNS`.

    ``e_sensors_j`` is the unweighted sensor term (``cost_j = lam e_sensors_j + e_uav_j``);
    ``feasible`` is 1 inside ``[r_uav*, r_s*]``. Floats use ``repr`` precision.

    Returns
    -------
    Path
        The file written.
    """
    p = Path(path)
    with p.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(CURVE_COLUMNS)
        for row in result.curve:
            w.writerow([repr(float(v)) for v in row[:-1]] + [int(row.feasible)])
    return p
