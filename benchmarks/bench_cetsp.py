"""Benchmark of the route search on Mennell's CETSP instances in ../shared/cetsp/.

    python benchmarks/bench_cetsp.py [--time-limit 60] [--seed 0] [--dir DIR] [--out docs/bench/cetsp.md]
                                     [--only NAME ...]

Every tour is checked with an independent feasibility test (numpy point-segment distances);
the table (instance, N, length, best known, gap, seconds, feasible) goes to ``--out``.
``run_instance(path, time_limit, seed)`` runs one instance and returns a dict.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from dronemule.io.cetsp_reader import read_cetsp  # noqa: E402

DEFAULT_DIR = ROOT.parent / "shared" / "cetsp"
if not DEFAULT_DIR.is_dir():
    DEFAULT_DIR = Path("/work/shared/cetsp")


def independent_misses(start, waypoints, end, centers, radii, rel=1e-9) -> int:
    """Number of disks the polyline misses (plain numpy, no package code)."""
    path = np.vstack([np.asarray(start, float)[None], np.asarray(waypoints, float).reshape(-1, 2),
                      np.asarray(end, float)[None]])
    c = np.asarray(centers, float)
    dmin = np.full(c.shape[0], np.inf)
    for j in range(path.shape[0] - 1):
        a, b = path[j], path[j + 1]
        ab = b - a
        l2 = float(ab @ ab)
        t = np.zeros(c.shape[0]) if l2 == 0 else np.clip(((c - a) @ ab) / l2, 0.0, 1.0)
        q = a + t[:, None] * ab
        dmin = np.minimum(dmin, np.hypot(c[:, 0] - q[:, 0], c[:, 1] - q[:, 1]))
    return int(np.count_nonzero(dmin > np.asarray(radii, float) * (1 + rel)))


def best_known(directory: Path) -> dict[str, float]:
    f = directory / "best_known.csv"
    if not f.exists():
        return {}
    with f.open() as fh:
        return {r["instance"]: float(r["best_known_length"]) for r in csv.DictReader(fh)}


def run_instance(path: str | Path, time_limit: float = 60.0, seed: int = 0,
                 best: float | None = None, method: str = "best") -> dict:
    """Run ``dronemule cetsp`` on one .cetsp file as a child process (the time limit counts
    the whole process); returns name, n, length (recomputed), best_known, gap_pct, seconds
    (wall clock of the process), feasible (independent check)."""
    import json
    import subprocess
    import tempfile

    path = Path(path)
    problem = read_cetsp(path)
    exe = Path(sys.executable).with_name("dronemule")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.json"
        t = time.perf_counter()
        subprocess.run([str(exe), "cetsp", str(path), "--time-limit", str(time_limit),
                        "--seed", str(seed), "--method", method, "--output", str(out), "-q"],
                       check=True, stdout=subprocess.DEVNULL)
        secs = time.perf_counter() - t
        doc = json.loads(out.read_text())
    tour = np.asarray(doc["tour"], float)
    closed = np.vstack([tour, tour[:1]])
    length = float(np.hypot(*np.diff(closed, axis=0).T).sum())
    miss = independent_misses(tour[0], tour[1:], tour[0], problem.centers, problem.radii)
    depot_ok = bool(np.allclose(tour[0], problem.start))
    if best is None:
        best = best_known(path.parent).get(path.stem)
    gap = 100.0 * (length / best - 1.0) if best else float("nan")
    return {"instance": path.stem, "n": problem.n, "length": length, "best_known": best,
            "gap_pct": gap, "seconds": secs, "feasible": miss == 0 and depot_ok,
            "misses": miss, "reported_length": float(doc["length"]),
            "waypoints": int(tour.shape[0] - 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--dir", type=Path, default=DEFAULT_DIR)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "bench" / "cetsp.md")
    ap.add_argument("--only", nargs="*", default=None)
    args = ap.parse_args(argv)
    if not args.dir.is_dir():
        print(f"skipped: no CETSP instances at {args.dir}")
        return 0
    files = sorted(args.dir.glob("*.cetsp"))
    if args.only:
        files = [f for f in files if f.stem in set(args.only)]
    bk = best_known(args.dir)
    rows = []
    for f in files:
        r = run_instance(f, args.time_limit, args.seed, best=bk.get(f.stem))
        rows.append(r)
        print(f"{r['instance']:20s} n={r['n']:4d} len={r['length']:.3f} best={r['best_known']} "
              f"gap={r['gap_pct']:.3f}% t={r['seconds']:.1f}s "
              f"feasible={r['feasible']}", flush=True)
    gaps = [r["gap_pct"] for r in rows if r["best_known"]]
    cmd = ("python benchmarks/bench_cetsp.py --time-limit "
           f"{args.time_limit:g} --seed {args.seed}" + (" --only " + " ".join(args.only) if args.only else ""))
    lines = ["## CETSP benchmark of the route search (`best`)", "",
             f"Command: `{cmd}` (2-core machine shared with other jobs). Each instance runs "
             f"`dronemule cetsp INSTANCE --time-limit {args.time_limit:g} --seed {args.seed}` "
             "as a child process; `seconds` is the wall clock of that whole process, the length "
             "is recomputed from the written tour and the tour checked independently "
             "(numpy point-segment distances).", "",
             "| instance | N | length | best known | gap % | seconds | feasible |",
             "| --- | ---: | ---: | ---: | ---: | ---: | --- |"]
    for r in rows:
        lines.append(f"| {r['instance']} | {r['n']} | {r['length']:.3f} | {r['best_known']} | "
                     f"{r['gap_pct']:.3f} | {r['seconds']:.1f} | {'yes' if r['feasible'] else 'NO'} |")
    if gaps:
        lines += ["", f"Mean gap: {np.mean(gaps):.3f} %, max gap: {np.max(gaps):.3f} %, "
                  f"all feasible: {all(r['feasible'] for r in rows)}."]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    if gaps:
        print(f"mean gap {np.mean(gaps):.3f}%  max {np.max(gaps):.3f}%  -> {args.out}")
    return 0 if all(r["feasible"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
