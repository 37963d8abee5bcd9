"""The price of the position margin: energy and length of the upload-aware plan at margins
0, 2, 5 and 10 m on the rows of the upload benchmark (bench_upload.py, one channel).

    .venv/bin/python benchmarks/bench_margin.py [--max-iterations 60] [--quick]
        [--out docs/bench/margin.md]

Each row plans the deployment with ``plan_mission`` (the product's path: the margin shrinks
every horizontal range, the holds are rounded up to ArduPilot's whole seconds) with an
unbounded battery (one flight, as in bench_upload.py), ``MaxIterations`` per search
(deterministic, seed 0). The smallest upload depth of every plan (re-simulated from its path,
holds and windows) is reported: it is at least the margin.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_upload import END, START, clustered, uniform  # noqa: E402

from dronemule import MaxIterations, PlanOptions, plan_mission  # noqa: E402
from dronemule.mission.deployment import Deployment  # noqa: E402
from dronemule.planning.core.problem import Problem  # noqa: E402

MARGINS = (0.0, 2.0, 5.0, 10.0)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-iterations", type=int, default=60)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "bench" / "margin.md")
    ap.add_argument("--quick", action="store_true", help="N = 10 and 48 only")
    args = ap.parse_args()
    deps = [("uniform", n, uniform) for n in (10, 50, 200)]
    deps += [("clustered", n, clustered) for n in (48, 200)]
    if args.quick:
        deps = [d for d in deps if d[1] < 50]
    rows, extra = [], []
    t_all = time.perf_counter()
    for kind, n, gen in deps:
        centers = gen(n, seed=n)
        for rng_m in (500.0, 2000.0):
            pr = Problem.from_points(centers, rng_m, START, END)
            dep = Deployment(pr, given_ranges=pr.ranges)
            for bits in (4e5, 4e6, 4e7):
                row = [kind, str(n), f"{rng_m:.0f}", f"{bits:.0e}"]
                base = None
                for m in MARGINS:
                    t = time.perf_counter()
                    mis = plan_mission(dep, PlanOptions(seed=0, data_bits=bits, margin_m=m,
                                                        battery_j=1e12),
                                       stop=MaxIterations(args.max_iterations))
                    depth = float(np.min(mis.depths_m()))
                    assert depth >= m - 1e-6 - 1e-9 * rng_m, (kind, n, rng_m, bits, m, depth)
                    e = mis.energy_j()["total"]
                    base = e if base is None else base
                    row += [f"{e / 1000:.1f}", f"{mis.length_m / 1000:.2f}", f"{depth:.2f}"]
                    extra.append((m, 100 * (e / base - 1)))
                    print(f"{kind} {n} {rng_m:.0f} {bits:.0e} margin {m:g}: {e / 1000:.1f} kJ "
                          f"{mis.length_m / 1000:.2f} km depth {depth:.2f} m "
                          f"({time.perf_counter() - t:.1f} s)", flush=True)
                rows.append(row)
    total = time.perf_counter() - t_all
    head = ["deployment", "N", "range m", "bits"]
    for m in MARGINS:
        head += [f"{m:g} m kJ", f"{m:g} m km", f"{m:g} m min depth"]
    lines = ["## The position margin: energy and length at margins 0, 2, 5, 10 m", "",
             (f"Command: `.venv/bin/python benchmarks/bench_margin.py --max-iterations "
              f"{args.max_iterations}{' --quick' if args.quick else ''}` ({total:.0f} s in "
              "all). The rows of the upload benchmark with one channel (20 x 20 km, start "
              "(0, 10) km, end (20, 10) km, V = 60 km/h, linear UAV model, hover P(0)), "
              "planned by `plan_mission` with `--margin M` (every horizontal range less M, "
              "holds rounded up to whole seconds), one flight (unbounded battery), "
              f"`MaxIterations({args.max_iterations})` per search, seed 0. `min depth` is "
              "the smallest distance inside its range at which a sensor uploads, "
              "re-simulated from the plan (at least the margin)."), "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    lines.append("")
    for m in MARGINS[1:]:
        d = [x for mm, x in extra if mm == m]
        lines.append(f"Margin {m:g} m: energy {np.mean(d):+.2f}% on average against margin 0 "
                     f"(min {np.min(d):+.2f}%, max {np.max(d):+.2f}%; the search is a "
                     "heuristic, so a row can come out below).")
    lines.append("")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    text = "\n".join(lines)
    args.out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
