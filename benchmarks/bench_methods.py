"""The paper's method (K = 16, 64) and exact collection points on the CETSP instances.

    .venv/bin/python benchmarks/bench_methods.py [--dir ../shared/cetsp] [--out docs/bench/methods.md]

Closed tours from each depot; every tour is checked with the independent numpy test of
bench_cetsp.py and its length recomputed. Skips cleanly when the folder is absent.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_cetsp import DEFAULT_DIR, best_known, independent_misses  # noqa: E402

from dronemule.io.cetsp_reader import read_cetsp  # noqa: E402
from dronemule.planning.flight.solve import solve  # noqa: E402

CONFIGS = (("paper", 16), ("paper", 64), ("exact", 0))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dir", type=Path, default=DEFAULT_DIR)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "bench" / "methods.md")
    args = ap.parse_args()
    if not args.dir.is_dir():
        print(f"skip: no CETSP folder at {args.dir}")
        return 0
    bk = best_known(args.dir)
    # compile the numba kernels first so that no timing below includes JIT compilation
    from dronemule.planning.core.problem import Problem

    warm = Problem.from_points([[0, 5], [3, 0], [6, 5], [9, 0]], [1, 0, 2, 0.5], (0, 0), None)
    for method, k in CONFIGS:
        solve(warm, method, candidates=max(k, 1))
    rows = []
    for f in sorted(args.dir.glob("*.cetsp")):
        pr = read_cetsp(f)
        row = [f.stem, str(pr.n), f"{bk.get(f.stem, float('nan')):.3f}", ""]
        for method, k in CONFIGS:
            t = time.perf_counter()
            res = solve(pr, method, candidates=max(k, 1))
            sec = time.perf_counter() - t
            miss = independent_misses(pr.start, res.path[1:-1], pr.end, pr.centers, pr.radii)
            length = float(np.linalg.norm(np.diff(res.path, axis=0), axis=1).sum())
            gap = 100 * (length / bk[f.stem] - 1) if f.stem in bk else float("nan")
            t_order = float(res.stats.order_seconds or 0.0)
            row[3] = f"{t_order:.2f}"
            row += [f"{length:.3f}", f"{gap:.2f}",
                    f"{sec - t_order:.3f}" + ("" if miss == 0 else " MISS")]
            print(f"{f.stem} {method} K={k}: {length:.3f} gap {gap:.2f}% {sec:.2f}s misses={miss}",
                  flush=True)
        rows.append(row)
    head = ["instance", "N", "best known", "order s"]
    for method, k in CONFIGS:
        tag = f"paper K={k}" if method == "paper" else "exact"
        head += [f"{tag} length", f"{tag} gap %", f"{tag} points s"]
    gaps = {i: [float(r[5 + 3 * i]) for r in rows] for i in range(len(CONFIGS))}
    lines = ["## The paper's method and exact collection points (same order)", "",
             "Command: `.venv/bin/python benchmarks/bench_methods.py` (closed tours from the "
             "depot; the order is the OR-Tools TSP of the centres, clustered; every tour "
             "passed the independent feasibility check unless marked MISS). `order s` is the "
             "shared OR-Tools ordering + clustering time; `points s` the collection-point "
             "solve of each method after it.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    lines += ["", "Mean gap: " + ", ".join(
        f"{'paper K=%d' % k if m == 'paper' else 'exact'} {np.mean(gaps[i]):.2f}%"
        for i, (m, k) in enumerate(CONFIGS)), ""]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
