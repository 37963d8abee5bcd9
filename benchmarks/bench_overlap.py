"""Issue 14's table for heavy overlap: `exact` and `best` at 10 s and 60 s on the generator's
random instances (n = 1k .. 16k by default), against pair-center's published length.

Each run is a child process ``dronemule cetsp FILE --method M --time-limit T --seed 0``; the
table gives the length (recomputed from the written tour), the turning points (tour vertices
minus the depot), the wall clock of the whole process and whether the tour serves every disk
(numpy point-segment distances, independent of the package).

Usage::

    python benchmarks/bench_overlap.py [--sizes 1024 4096 16384] [--seed 1] [--limits 10 60]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DRONEMULE = ROOT / ".venv" / "bin" / "dronemule"
#: pair-center's published lengths for the same generator (issue 14)
PAIR_CENTER = {16384: 1.474e6, 1048576: 1.803e8}


def _read(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


def _serves(tour: np.ndarray, c: np.ndarray, r: np.ndarray) -> bool:
    """Closed tour within r (1 + 1e-9) of every centre."""
    p = np.vstack([tour, tour[:1]])
    d = np.full(r.size, np.inf)
    for a, b in zip(p[:-1], p[1:]):
        ab = b - a
        l2 = float(ab @ ab)
        t = np.zeros(r.size) if l2 == 0 else np.clip(((c - a) @ ab) / l2, 0, 1)
        d = np.minimum(d, np.hypot(*(c - (a + t[:, None] * ab)).T))
    return bool(np.all(d <= r * (1 + 1e-9)))


def main() -> int:
    """Generate, run, print the markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1024, 4096, 16384])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--limits", type=float, nargs="+", default=[10.0, 60.0])
    ap.add_argument("--family", default="random")
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    lines = ["## Route search on heavy overlap (issue 14): the pair-center generator", "",
             f"`.venv/bin/python benchmarks/bench_overlap.py --sizes "
             f"{' '.join(map(str, a.sizes))} --seed {a.seed} --family {a.family}` "
             "(instances from `benchmarks/gen_instances.py`; pair-center's published length at "
             "n = 16,384 is about 1.474e6; `best` reduces the instance to proxy disks when more "
             "than 2,000 essential disks overlap heavily).", "",
             "| n | method | limit s | length | vs pair-center % | turning points | wall s | feasible |",
             "|---:|---|---:|---:|---:|---:|---:|---|"]
    for line in lines:
        print(line)
    for n in a.sizes:
        inst = tmp / f"{a.family}{n}.cetsp"
        subprocess.run([sys.executable, str(ROOT / "benchmarks" / "gen_instances.py"), a.family,
                        str(n), "--seed", str(a.seed), "--output", str(inst)], check=True)
        _, c, r = _read(inst)
        for method, lim in [("exact", max(a.limits))] + [("best", t) for t in a.limits]:
            out = tmp / f"{a.family}{n}_{method}_{lim:g}.json"
            t0 = time.perf_counter()
            subprocess.run([str(DRONEMULE), "cetsp", str(inst), "--method", method,
                            "--time-limit", f"{lim:g}", "--seed", "0", "--output", str(out),
                            "-q"], check=True)
            wall = time.perf_counter() - t0
            tour = np.asarray(json.loads(out.read_text())["tour"], float)
            p = np.vstack([tour, tour[:1]])
            length = float(np.sum(np.hypot(*np.diff(p, axis=0).T)))
            ref = PAIR_CENTER.get(n) if a.family == "random" else None
            gap = f"{100 * (length / ref - 1):+.2f}" if ref else ""
            lines.append(f"| {n} | {method} | {lim:g} | {length:.7g} | {gap} | "
                         f"{tour.shape[0] - 1} | {wall:.1f} | "
                         f"{'yes' if _serves(tour, c, r) else 'NO'} |")
            print(lines[-1], flush=True)
    out_md = ROOT / "docs" / "bench" / ("overlap.md" if a.family == "random" else f"overlap_{a.family}.md")
    out_md.write_text("\n".join(lines) + "\n")
    print(f"wrote {out_md}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
