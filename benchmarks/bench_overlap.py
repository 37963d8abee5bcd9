"""Issue 14's table for heavy overlap and scale: `exact` and `best` at 10 s and 60 s (and 600 s
from n = 1M) on the pair-center generator's random and structured instances, n = 1k .. 1M,
against pair-center's published lengths, with peak memory and fitted growth exponents.

Each run is a child process ``dronemule cetsp FILE --method M --time-limit T --seed 0``; the
table gives the length (recomputed from the written tour), the turning points (tour vertices
minus the depot), the wall clock and peak resident memory of the whole process (``os.wait4``)
and whether the tour serves every disk (scipy k-d tree + numpy point-segment distances,
independent of the package). A limit the set-up cannot hold is refused by the CLI (exit 2):
the row says so.

Usage::

    python benchmarks/bench_overlap.py [--family random|structured] [--sizes 1024 ... 1048576]
                                       [--seed 1] [--limits 10 60] [--long 600]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DRONEMULE = ROOT / ".venv" / "bin" / "dronemule"
#: pair-center's published lengths for the same generator
PAIR_CENTER = {"random": {16384: 1.474e6, 1048576: 1.803e8},
               "structured": {1046529: 6.898e5}}
SIZES = {"random": [1024, 4096, 16384, 65536, 262144, 1048576],
         "structured": [1024, 4096, 16384, 65536, 262144, 1046529]}


def read_instance(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Depot, centres and radii of a Mennell .cetsp file (numpy only)."""
    rows = []
    depot = None
    for line in path.read_text().splitlines():
        if line.startswith("//Depot:"):
            depot = np.array([float(v) for v in line.split(":")[1].split(",")[:2]])
        elif line.strip() and not line.startswith("//"):
            rows.append([float(v) for v in line.split()[:4]])
    a = np.asarray(rows)
    return depot, a[:, :2], a[:, 3]


def serves(tour: np.ndarray, c: np.ndarray, r: np.ndarray) -> bool:
    """Closed tour within r (1 + 1e-9) of every centre (scipy k-d tree + numpy distances,
    independent of the package: each segment is tested against the centres within half its
    length plus the largest radius of its midpoint)."""
    from scipy.spatial import cKDTree

    p = np.vstack([tour, tour[:1]])
    tree = cKDTree(c)
    rmax = float(r.max())
    ok = np.zeros(r.size, bool)
    a, b = p[:-1], p[1:]
    mid = 0.5 * (a + b)
    half = 0.5 * np.hypot(*(b - a).T)
    for lo in range(0, a.shape[0], 4096):
        hi = min(a.shape[0], lo + 4096)
        near = tree.query_ball_point(mid[lo:hi], half[lo:hi] + rmax * (1 + 1e-9))
        for k, cand in enumerate(near):
            if not cand:
                continue
            cand = np.asarray(cand, np.int64)
            cand = cand[~ok[cand]]
            if cand.size == 0:
                continue
            sa, sb = a[lo + k], b[lo + k]
            ab = sb - sa
            l2 = float(ab @ ab)
            q = c[cand]
            t = np.zeros(cand.size) if l2 == 0 else np.clip(((q - sa) @ ab) / l2, 0, 1)
            d = np.hypot(*(q - (sa + t[:, None] * ab)).T)
            ok[cand[d <= r[cand] * (1 + 1e-9)]] = True
    return bool(ok.all())


def run_child(argv: list[str]) -> tuple[int, float, float, str]:
    """Run a child; returns (exit code, wall s, peak RSS MB, stderr's last line)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    err = proc.stderr.read() if proc.stderr else ""
    _, status, ru = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - t0
    last = [ln for ln in err.splitlines() if ln.strip()][-1:] or [""]
    return proc.returncode, wall, ru.ru_maxrss / 1024.0, last[0]


def _slope(ns: list[int], ys: list[float]) -> str:
    """Least-squares exponent b of y ~ n^b (over the rows given)."""
    if len(ns) < 2:
        return ""
    b = np.polyfit(np.log(ns), np.log(ys), 1)[0]
    return f"{b:.2f}"


def main() -> int:
    """Generate, run, print and write the markdown tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", default="random", choices=sorted(SIZES))
    ap.add_argument("--sizes", type=int, nargs="+", default=None)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--limits", type=float, nargs="+", default=[10.0, 60.0])
    ap.add_argument("--long", type=float, default=600.0,
                    help="one more best run with this limit from n = 1M (0: none)")
    ap.add_argument("--out", type=Path, default=None,
                    help="markdown file (default docs/bench/overlap[_FAMILY].md)")
    a = ap.parse_args()
    sizes = a.sizes or SIZES[a.family]
    refs = PAIR_CENTER[a.family]
    tmp = Path(tempfile.mkdtemp())
    cmd = (f"`.venv/bin/python benchmarks/bench_overlap.py --family {a.family} --sizes "
           f"{' '.join(map(str, sizes))} --seed {a.seed} --limits {' '.join(f'{t:g}' for t in a.limits)}"
           f" --long {a.long:g}`")
    lines = [f"## Route search at scale and on heavy overlap: the {a.family} family", "",
             f"{cmd} (instances from `benchmarks/gen_instances.py`; pair-center's published "
             "lengths: random n = 16,384 about 1.474e6, n = 1,048,576 about 1.803e8; structured "
             "n = 1,046,529 about 6.898e5). `best` starts from a sweep on dense instances (centres "
             "in >= 4 other disks on average), from proxy reductions on overlapping ones; "
             "\"refused\": the CLI said the set-up cannot fit the limit (exit 2).", "",
             "| n | method | limit s | length | vs pair-center % | turning points | wall s | peak MB | feasible |",
             "|---:|---|---:|---:|---:|---:|---:|---:|---|"]
    for line in lines:
        print(line, flush=True)
    fits: dict[str, tuple[list[int], list[float], list[float]]] = {}
    for n in sizes:
        inst = tmp / f"{a.family}{n}.cetsp"
        subprocess.run([sys.executable, str(ROOT / "benchmarks" / "gen_instances.py"), a.family,
                        str(n), "--seed", str(a.seed), "--output", str(inst)], check=True)
        _, c, r = read_instance(inst)
        runs = [("exact", max(a.limits))] + [("best", t) for t in a.limits]
        if a.long > 0 and n >= 1_000_000:
            runs.append(("best", a.long))
        for method, lim in runs:
            out = tmp / f"{a.family}{n}_{method}_{lim:g}.json"
            code, wall, mb, last = run_child([str(DRONEMULE), "cetsp", str(inst), "--method", method,
                                         "--time-limit", f"{lim:g}", "--seed", "0",
                                         "--output", str(out), "-q"])
            if code == 2 and "set-up" in last:
                lines.append(f"| {n} | {method} | {lim:g} | refused: {last.split('takes ')[-1].split(';')[0]} "
                             f"| | | {wall:.1f} | {mb:.0f} | |")
                print(lines[-1], flush=True)
                continue
            if code != 0:
                raise SystemExit(f"{method} {lim:g} on n = {n} failed ({code}): {last}")
            tour = np.asarray(json.loads(out.read_text())["tour"], float)
            p = np.vstack([tour, tour[:1]])
            length = float(np.sum(np.hypot(*np.diff(p, axis=0).T)))
            ref = refs.get(n)
            gap = f"{100 * (length / ref - 1):+.2f}" if ref else ""
            lines.append(f"| {n} | {method} | {lim:g} | {length:.7g} | {gap} | "
                         f"{tour.shape[0] - 1} | {wall:.1f} | {mb:.0f} | "
                         f"{'yes' if serves(tour, c, r) else 'NO'} |")
            print(lines[-1], flush=True)
            key = f"{method} {lim:g} s"
            f = fits.setdefault(key, ([], [], []))
            f[0].append(n)
            f[1].append(wall)
            f[2].append(mb)
    first_growth = len(lines)
    lines += ["", "Growth against n (least-squares exponent b of y ~ n^b over the sizes from "
              "16k that ran; a time-limited run's wall clock is its limit, so only its memory "
              "grows):", "", "| run | sizes | wall exponent | peak memory exponent |",
              "|---|---|---:|---:|"]
    for key, (ns, ws, ms) in fits.items():
        sel = [i for i, v in enumerate(ns) if v >= 16384]
        if len(sel) >= 2:
            lines.append(f"| {key} | {ns[sel[0]]:,}-{ns[sel[-1]]:,} | "
                         f"{_slope([ns[i] for i in sel], [ws[i] for i in sel])} | "
                         f"{_slope([ns[i] for i in sel], [ms[i] for i in sel])} |")
    for line in lines[first_growth:]:
        print(line)
    out_md = a.out or ROOT / "docs" / "bench" / ("overlap.md" if a.family == "random"
                                                 else f"overlap_{a.family}.md")
    out_md.write_text("\n".join(lines) + "\n")
    print(f"wrote {out_md}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
