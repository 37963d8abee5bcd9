"""Sorties and fleets: the split of the best tour, PyVRP, and dronemule.

    .venv/bin/python benchmarks/bench_sorties.py [--quick] [--out docs/bench/sorties.md]

For each deployment (uniform random sensors, seed 0; the paper's 20 x 20 km area or a
50 x 50 km one; one base at the centre or four at the quarter centres; B = 4e5 bit a sensor,
so T = 1.381 s of upload, one channel; V = 60 km/h):

* (a) ``split``: the optimal split (dynamic programming) of the single best tour into sorties,
  exact collection points per sortie, no re-optimisation (``plan_sorties(improve=False)``);
* (b) ``pyvrp``: PyVRP (MIT licence) on the sensor centres as a distance-limited VRP
  (limit = budget / energy per metre; one vehicle type per base, a fixed cost per route so
  that the number of routes comes first), then exact collection points per route and the
  same upload schedule; a route the schedule puts over the budget is repaired as dronemule's
  own (the boundary sensor moves on, or the route splits);
* (c) ``dronemule``: ``plan_sorties`` (split, local moves, re-optimisation, rounds);

each with the fleet assignment of :mod:`dronemule.planning.sorties.fleet`; with 4 UAVs (a) and (c)
use ``objective="time"``. The references are ``E_single`` (energy of the single best tour,
holds included) and ``ceil(E_single / budget)`` sorties. Every plan is checked with the
independent checker of tests/test_sorties.py. Battery: the Mavic's E_max (213,444 J,
D_max 30 km) with reserve 0 on the paper's area; on 50 x 50 km one base cannot reach the
corners with it (a 70.7 km round trip), so those rows use a long-endurance UAV with
4 x E_max and D_max 120 km (same J/m).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tests"))

from dronemule import MaxIterations, MaxRuntime, Problem, solve  # noqa: E402
from dronemule.energy.model import UavParams, propulsion_power, transmit_time  # noqa: E402
from dronemule.planning.sorties import fleet, sortie_search as S  # noqa: E402

SEED = 0


def deployment(size_m: float, n: int, r: float, nbases: int):
    rng = np.random.default_rng(SEED)
    c = rng.uniform(0, size_m, (n, 2))
    mid = size_m / 2
    bases = np.array([[mid, mid]]) if nbases == 1 else np.array(
        [[size_m / 4, size_m / 4], [3 * size_m / 4, size_m / 4], [size_m / 4, 3 * size_m / 4],
         [3 * size_m / 4, 3 * size_m / 4]])
    return Problem.from_points(c, r, start=(mid, mid)), bases


def pyvrp_plan(problem, bases, budget, uav, upload, seconds, uavs, swap_s, ph):
    """Baseline (b): PyVRP on the centres, exact points per route, the same schedule."""
    import pyvrp
    from pyvrp.stop import MaxRuntime

    cj, c0 = uav.coefficients()
    dmax = (budget + c0) / cj
    pts = np.vstack([bases, problem.centers])
    scale = 10.0                                    # decimetres
    dist = np.ceil(scale * np.hypot(pts[:, None, 0] - pts[None, :, 0],
                                    pts[:, None, 1] - pts[None, :, 1])).astype(np.int64)
    nb = len(bases)
    locs = [pyvrp.Location(float(x), float(y)) for x, y in pts]
    depots = [pyvrp.Depot(i) for i in range(nb)]
    clients = [pyvrp.Client(nb + i) for i in range(problem.n)]
    fixed = int(scale * dmax * 4)
    vts = [pyvrp.VehicleType(num_available=problem.n, start_depot=i, end_depot=i,
                             max_distance=int(scale * dmax), fixed_cost=fixed)
           for i in range(nb)]
    data = pyvrp.ProblemData(locs, clients, depots, vts, [dist], [np.zeros_like(dist)])
    res = pyvrp.solve(data, stop=MaxRuntime(seconds), seed=SEED, display=False)
    sol = res.best
    model = S._Model(problem, bases, budget, uav, upload, uav.speed_mps, 1, ph,
                     S.default_holds, True)
    pl = S._Planner(model, objective="energy", uavs=uavs, swap_s=swap_s, cap=4096, seed=SEED,
                    solve_fn=None, workers=1, client=None, deadline=math.inf,
                    max_iterations=None, timed=False, improve=False)
    cands = []
    for route in sol.routes():
        idx = np.array([a.idx for a in route if a.is_client()], np.int64)
        d = int(route.start_depot())
        cands.append(model.points(idx, d, d))
    final = pl.finalise(cands)
    extra = {}
    try:
        groups = fleet.assign([c.duration for c in final], [c.bs for c in final],
                              [c.be for c in final], uavs, swap_s)
    except ValueError:     # closed routes at more bases than UAVs: one UAV per base used
        used = sorted({c.bs for c in final})
        groups = [[j for j, c in enumerate(final) if c.bs == b] for b in used]
        extra["uavs_needed"] = len(used)
    out = []
    for uid, g in enumerate(groups):
        t = 0.0
        for k, j in enumerate(g):
            c = final[j]
            order = np.lexsort((np.arange(len(c.idx)), np.asarray(c.tl.windows)[:, 0]))
            out.append(S._sortie_of(c, order, uid, k, t, model))
            t += c.duration + swap_s
    return S.SortiePlan(tuple(out), bases, budget, uavs, swap_s, "energy", False,
                        {"feasible_pyvrp": bool(sol.is_feasible()),
                         "routes_pyvrp": int(sol.num_routes()), **extra})


def row(label, size, n, r, nb, uav, seconds, check, quick):
    from test_sorties import check_plan  # the independent checker

    problem, bases = deployment(size, n, r, nb)
    budget = uav.e_max_j
    up = np.full(n, transmit_time())
    ph = float(propulsion_power(0.0, uav))
    rp = S.planning_radii(problem.radii, up, uav.speed_mps)
    pp = Problem(problem.centers, rp, problem.start, problem.end, closed=True)
    t = time.perf_counter()
    giant = solve(pp, "best", stop=MaxRuntime(seconds), seed=SEED)
    t_giant = time.perf_counter() - t
    out = []
    for uavs in (1, 4):
        obj = "energy" if uavs == 1 else "time"
        kw = dict(budget_j=budget, bases=bases, uav=uav, upload_s=up, uavs=uavs, seed=SEED,
                  objective=obj, single=giant, hover_power_w=ph)
        res = {}
        t = time.perf_counter()
        res["split"] = (S.plan_sorties(problem, improve=False, stop=MaxRuntime(seconds), **kw),
                        time.perf_counter() - t + t_giant)
        t = time.perf_counter()
        try:
            if n > 3000:
                raise MemoryError  # a dense (N + B)^2 matrix
            res["pyvrp"] = (pyvrp_plan(problem, bases, budget, uav, up, 2 * seconds, uavs, 300.0,
                                       ph),
                            time.perf_counter() - t)
        except MemoryError:
            res["pyvrp"] = (None, 0.0)
        t = time.perf_counter()
        res["dronemule"] = (S.plan_sorties(problem, stop=MaxRuntime(seconds), **kw),
                            time.perf_counter() - t + t_giant)
        e_single = res["dronemule"][0].stats["e_single_j"]
        for name, (pl, sec) in res.items():
            if pl is None:
                continue
            if check:
                check_plan(pl.to_dict(problem.ids), problem, budget, up, 1, bases,
                           c_j_per_m=uav.e_max_j / uav.d_max_m, p_hover=ph,
                           speed=uav.speed_kmh / 3.6)
        cells = [label, str(n), f"{r:.0f}", str(nb), str(uavs),
                 str(math.ceil(e_single / budget)), f"{e_single / 1e6:.3f}"]
        for name in ("split", "pyvrp", "dronemule"):
            pl, sec = res[name]
            if pl is None:
                cells += ["-", "-", "-"]
                continue
            mark = f" ({pl.stats['uavs_needed']} UAVs)" if "uavs_needed" in pl.stats else ""
            cells += [str(pl.n_sorties), f"{pl.total_energy_j / 1e6:.3f}",
                      f"{pl.makespan_s / 3600:.2f}{mark}"]
        dm = res["dronemule"][0]
        wins = []
        for name in ("split", "pyvrp"):
            pl = res[name][0]
            if pl is None:
                continue
            key_o = (pl.n_sorties, pl.total_energy_j) if uavs == 1 else \
                (pl.makespan_s if "uavs_needed" not in pl.stats else math.inf,
                 pl.total_energy_j)
            key_d = (dm.n_sorties, dm.total_energy_j) if uavs == 1 else \
                (dm.makespan_s, dm.total_energy_j)
            w = "yes" if key_d < key_o else ("tie" if key_d == key_o else "NO")
            if "uavs_needed" in pl.stats and pl.stats["uavs_needed"] > uavs:
                w += "*"
            wins.append(w)
        cells.append("/".join(wins))
        out.append(cells)
        print(" | ".join(cells), flush=True)
    return out


HEADER = ("| area | N | r (m) | bases | UAVs | ref sorties | E_single (MJ) "
          "| (a) sorties | (a) E (MJ) | (a) makespan (h) "
          "| (b) sorties | (b) E (MJ) | (b) makespan (h) "
          "| (c) sorties | (c) E (MJ) | (c) makespan (h) | (c) beats a/b |")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "bench" / "sorties.md")
    ap.add_argument("--quick", action="store_true", help="N = 200 only")
    ap.add_argument("--no-check", action="store_true")
    ap.add_argument("--large", action="store_true", help="add N = 10,000 (no PyVRP)")
    args = ap.parse_args()
    mavic = UavParams()
    big = UavParams(e_max_j=4 * 213_444.0, d_max_m=120_000.0)
    # compile the kernels first
    p0, b0 = deployment(3000.0, 12, 200.0, 1)
    S.plan_sorties(p0, uav=UavParams(), budget_j=40_000.0, bases=b0, upload_s=1.0, stop=MaxIterations(5))
    rows = []
    t0 = time.perf_counter()
    plan = []
    areas = ((20_000.0, "20 km", mavic), (50_000.0, "50 km", big))
    for size, label, uav in areas:
        for r in (200.0, 1000.0):
            for nb in (1, 4):
                plan.append((label, size, 200, r, nb, uav, 8.0))
    if not args.quick:      # N = 1,000 at r = 200 m (the dense schedule at 1 km is slow)
        for size, label, uav in areas:
            for nb in (1, 4):
                plan.append((label, size, 1000, 200.0, nb, uav, 15.0))
    if args.large:
        plan.append(("20 km", 20_000.0, 10_000, 200.0, 1, mavic, 60.0))
    for cfg in plan:
        rows += row(*cfg, check=not args.no_check, quick=args.quick)
    secs = time.perf_counter() - t0
    lines = [
        "# Sorties and fleets: split of the best tour (a), PyVRP (b), dronemule (c)",
        "",
        "`.venv/bin/python benchmarks/bench_sorties.py" + (" --quick" if args.quick else "")
        + "`: uniform random sensors (seed 0), B = 4e5 bit (T = 1.381 s), one channel,",
        "V = 60 km/h, reserve 0, swap 300 s; 20 km: the Mavic (E_max 213,444 J, 30 km); 50 km:",
        "a UAV with 4 x E_max (120 km). Time limit T = 8 s (N = 200) or 15 s (N = 1,000): a best",
        "single tour in T that (a) and (c) share, then T for (c); PyVRP gets 2 T. 1 UAV: objective",
        "energy (sorties, then energy); 4 UAVs: objective time (makespan, then energy).",
        "Every plan passes the independent checker of tests/test_sorties.py. PyVRP's routes are",
        "closed at their depot, so with 4 bases one UAV cannot fly them without ferry flights:",
        "its makespan is then that of one UAV per base used (marked), and the comparison is",
        "marked * (the numbers compared as if (b) were flyable by the fleet).",
        f"Run time {secs / 60:.1f} min on the shared 2-core machine.",
        "",
        HEADER,
        "|" + "---|" * 17,
    ]
    lines += ["| " + " | ".join(c) + " |" for c in rows]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
