"""One trial of the section V-B study: a random deployment, a planner, a range optimisation.

A trial is described by a JSON-friendly ``dict`` (see :func:`trial_params`) and computed by
:func:`run_trial`, a pure function of that dict: it can run in a worker process, a thread or
on a Dask worker, and its result (also JSON) is cached on disk under the hash of the dict.

Deployments use common random numbers: the sensors of repetition ``rep`` are the first ``N``
points of one stream seeded from ``(seed, rep)``, whatever ``N``, the SNR, the method or
``K``. So every curve of a figure is a paired comparison over the same draws (the ``N``-sensor
draw is still i.i.d. uniform for each ``N``).
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..energy.model import RadioParams, Scenario, r_s_max
from ..energy.rangeopt import optimize_range
from ..planning.core.problem import Problem

__all__ = ["TRIAL_FORMAT", "derive_seed", "deployment", "trial_params", "trial_key",
           "run_trial", "PLANNER", "make_planner", "range_grid"]

TRIAL_FORMAT = 1
"""Bumped when the meaning of a cached trial result changes (invalidates the cache)."""


def derive_seed(*parts: Any) -> int:
    """A 63-bit seed from any JSON-serialisable parts (stable across runs and platforms)."""
    h = hashlib.sha256(json.dumps(parts, sort_keys=True, separators=(",", ":")).encode())
    return int.from_bytes(h.digest()[:8], "little") >> 1


def deployment(seed: int, rep: int, n: int, area_m: float = 20_000.0) -> np.ndarray:
    """Sensor positions ``(n, 2)`` of repetition ``rep``: i.i.d. uniform in the square area.

    The first ``n`` points of a stream seeded from ``(seed, rep)``, so that the draw for ``N``
    sensors extends the draw for ``N - 1`` (common random numbers across ``N``).
    """
    rng = np.random.default_rng(derive_seed("deployment", int(seed), int(rep)))
    return rng.uniform(0.0, float(area_m), size=(max(int(n), 64), 2))[: int(n)].copy()


def trial_params(*, seed: int, rep: int, n: int, snr_db: float, method: str,
                 candidates: int = 16, max_iterations: int = 200,
                 scenario: Scenario | None = None, area_m: float = 20_000.0,
                 start: tuple[float, float] = (0.0, 10_000.0),
                 end: tuple[float, float] = (20_000.0, 10_000.0),
                 grid_step_m: float = 250.0, grid_fine_max_m: float = 8_000.0,
                 tol_m: float = 1.0, planner: str | None = None) -> dict[str, Any]:
    """The canonical parameter dict of one trial (everything its result depends on).

    ``candidates`` only matters for ``method='paper'`` and ``max_iterations`` only for
    ``'best'``; the other is stored as None so that it does not split the cache.
    """
    sc = Scenario() if scenario is None else scenario
    radio = RadioParams(**{**sc.radio.to_dict(), "snr_target_db": float(snr_db)})
    sc = Scenario(radio=radio, uav=sc.uav, cost=sc.cost)
    return {
        "format": TRIAL_FORMAT, "seed": int(seed), "rep": int(rep), "n": int(n),
        "snr_db": float(snr_db), "method": str(method),
        "candidates": int(candidates) if method == "paper" else None,
        "max_iterations": int(max_iterations) if method != "paper" else None,
        "scenario": sc.to_dict(), "area_m": float(area_m),
        "start": [float(start[0]), float(start[1])], "end": [float(end[0]), float(end[1])],
        "grid_step_m": float(grid_step_m), "grid_fine_max_m": float(grid_fine_max_m),
        "tol_m": float(tol_m), "planner": PLANNER if planner is None else planner,
    }


def trial_key(params: Mapping[str, Any]) -> str:
    """Hex digest identifying a trial (the cache file name)."""
    blob = json.dumps(params, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


# --------------------------------------------------------------------------- planners
#: name of the planner recorded in every trial's key (kept so that cached trials stay valid)
PLANNER = "solve"


def make_planner(centers: np.ndarray, start: Any, end: Any, method: str, *, candidates: int,
                 max_iterations: int | None, seed: int
                 ) -> Callable[[float, Any], tuple[float, Any]]:
    """``planner(r, warm) -> (length, result)`` for
    :func:`dronemule.energy.rangeopt.optimize_range`.

    :func:`~dronemule.energy.rangeopt.range_planner` on the open path ``start -> end`` at
    altitude 0 (``max_iterations`` applies to ``best``; ``candidates`` to ``paper``).
    """
    from ..energy.rangeopt import range_planner

    prob = Problem.from_points(centers, 0.0, start, end, closed=False)
    return range_planner(prob, method, seed=seed, candidates=candidates,
                         max_iterations=None if method == "paper" else max_iterations)


# --------------------------------------------------------------------------- one trial
def range_grid(r_s_max_m: float, step_m: float, fine_max_m: float) -> np.ndarray:
    """Coarse sweep grid: ``0, step, ...`` up to ``fine_max_m``, then ``2 step`` up to ``r_s*``.

    Nothing beyond ``r_s*`` (infeasible there); :func:`optimize_range` adds ``r_s*`` itself.
    The fine part is the x axis of Fig. 2 (0..8 km), identical for every trial.
    """
    fine = np.arange(0.0, min(r_s_max_m, fine_max_m) + 1e-9, step_m)
    coarse = np.arange(fine_max_m + 2 * step_m, r_s_max_m + 1e-9, 2 * step_m)
    return np.concatenate([fine, coarse])


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def run_trial(params: Mapping[str, Any]) -> dict[str, Any]:
    """Compute one trial; returns a JSON-friendly dict (``params`` included).

    The range optimisation sweeps the fixed grid :func:`range_grid` (up to ``r_s*``)
    in increasing ``r`` with warm starts (the planner gets the best solution found below),
    takes the running minimum of ``D(r)``, bisects ``r_uav*`` and refines ``r*`` (Brent), see
    :func:`dronemule.rangeopt.optimize_range`. The returned ``grid`` holds the monotone
    curve at the fixed grid points only (the same for every trial, so curves can be averaged).
    """
    t0 = time.perf_counter()
    p = dict(params)
    sc = Scenario.from_dict(p["scenario"])
    n = int(p["n"])
    centers = deployment(p["seed"], p["rep"], n, p["area_m"])
    if p["planner"] != PLANNER:
        raise ValueError(f"unknown planner implementation {p['planner']!r}")
    pseed = derive_seed("planner", p["seed"], p["rep"], n, p["method"])
    base = make_planner(centers, p["start"], p["end"], p["method"],
                        candidates=p["candidates"] or 16, max_iterations=p["max_iterations"],
                        seed=pseed % (2 ** 31 - 1))
    flops: dict[float, int] = {}

    def planner(r: float, warm: Any) -> tuple[float, Any]:
        d, res = base(r, warm)
        flops[float(r)] = int(getattr(res, "flops", 0) or 0)
        return d, res

    rs = r_s_max(sc.radio)
    grid = range_grid(rs, float(p["grid_step_m"]), float(p["grid_fine_max_m"]))
    res = optimize_range(planner, n, scenario=sc, r_grid=grid, tol_m=float(p["tol_m"]),
                         strict=False)
    on_grid = {round(row.r_m, 6): row for row in res.curve}
    rows = [on_grid[round(float(r), 6)] for r in grid]
    c, c0 = sc.uav.coefficients()
    d0 = rows[0].distance_m
    flops_star = flops.get(float(res.solution_r_m), 0) if res.feasible else 0
    out = {
        "params": p,
        "feasible": bool(res.feasible),
        "r_star_m": _num(res.r_star_m), "r_uav_min_m": _num(res.r_uav_min_m),
        "r_s_max_m": _num(res.r_s_max_m), "cost_j": _num(res.cost_j),
        "e_uav_j": _num(res.e_uav_j), "e_sensors_j": _num(res.e_sensors_j),
        "distance_m": _num(res.distance_m),
        "d0_m": _num(d0), "e_uav0_j": _num(c * d0 - c0),
        "flops_at_star": int(flops_star),
        "flops_mean": float(np.mean(list(flops.values()))) if flops else 0.0,
        "flops_total": int(sum(flops.values())),
        "planner_calls": int(res.planner_calls),
        "grid": {"r_m": [float(r.r_m) for r in rows],
                 "distance_m": [float(r.distance_m) for r in rows],
                 "e_uav_j": [float(r.e_uav_j) for r in rows],
                 "e_sensors_j": [float(r.e_sensors_j) for r in rows],
                 "cost_j": [float(r.cost_j) for r in rows]},
        "seconds": time.perf_counter() - t0,
    }
    return out
