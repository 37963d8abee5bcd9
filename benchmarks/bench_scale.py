"""Scale: time and peak memory of ``dronemule plan`` against the number of sensors.

    .venv/bin/python benchmarks/bench_scale.py [--sizes 1000,10000,100000] [--out docs/bench/scale.md]

Uniform random sensors in a 200 km x 200 km square, range 400 m, take-off at a corner, closed
tour (the issue's 10k scenario; larger N is denser in the same square). Each run is the CLI in
a child process (``dronemule plan ... -o DIR``, including reading, planning, plan.json and
plan.png); wall time and the child's peak RSS (``os.wait4`` rusage) are recorded, and every
plan is checked to reach every sensor with an independent scipy/numpy test. The growth rate
is the log-log slope between consecutive sizes. A per-phase profile (ordering, clustering,
exact points, served, prune, plot, JSON) at 10k and 100k runs in a child process as well.
Writes ``docs/bench/scale.md`` and ``docs/bench/scale.png``.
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

ROOT = Path(__file__).resolve().parents[1]
SIDE_M = 200_000.0
RANGE_M = 400.0
#: (method, extra CLI arguments, largest N it runs at)
RUNS = (
    ("exact", [], 10**9),
    ("paper", ["--candidates", "16"], 10**9),
    ("best", ["--time-limit", "60"], 10_000),
)


def write_deployment(path: Path, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, SIDE_M, (n, 2))
    with path.open("w") as fh:
        fh.write("id,x,y\n")
        fh.writelines(f"s{i},{x:.3f},{y:.3f}\n" for i, (x, y) in enumerate(xy))
    return xy


def independent_misses(path: np.ndarray, centers: np.ndarray, radius: float) -> int:
    """Sensors farther than ``radius`` from the polyline (scipy KD-tree + numpy only).

    The path is sampled every ``radius / 2`` metres; a sensor within ``radius`` of a segment
    is within ``radius + radius / 4`` of a sample of it, so candidate segments come from a
    ball query and the exact point-segment distance decides."""
    from scipy.spatial import cKDTree

    p = np.asarray(path, float)
    step = radius / 2 if radius > 0 else 1.0
    seg_len = np.hypot(*(p[1:] - p[:-1]).T)
    counts = np.maximum(1, np.ceil(seg_len / step).astype(int)) + 1
    seg_of = np.repeat(np.arange(len(seg_len)), counts)
    t = np.concatenate([np.linspace(0, 1, k) for k in counts])
    samples = p[seg_of] + t[:, None] * (p[seg_of + 1] - p[seg_of])
    tree = cKDTree(samples)
    cand = tree.query_ball_point(centers, radius + step / 2 + 1e-6)
    misses = 0
    for i, lst in enumerate(cand):
        if not lst:
            misses += 1
            continue
        k = np.unique(seg_of[np.asarray(lst)])
        a, b = p[k], p[k + 1]
        ab = b - a
        l2 = np.einsum("ij,ij->i", ab, ab)
        tt = np.clip(np.einsum("ij,ij->i", centers[i] - a, ab) / np.where(l2 > 0, l2, 1), 0, 1)
        q = a + tt[:, None] * ab
        if np.min(np.hypot(*(centers[i] - q).T)) > radius * (1 + 1e-9):
            misses += 1
    return misses


def run_cli(csv: Path, method: str, extra: list[str], out: Path) -> dict:
    # one flight whatever the battery (--battery-j 1e12): this measures planning at scale;
    # the sorties of large deployments are benchmarks/bench_sorties.py
    cmd = [str(ROOT / ".venv" / "bin" / "dronemule"), "plan", str(csv), "--range", str(RANGE_M),
           "--start", "0,0", "--method", method, *extra, "--battery-j", "1e12", "-q",
           "-o", str(out)]
    if not Path(cmd[0]).exists():
        cmd[:1] = [sys.executable, "-c", "import sys; from dronemule.cli import main; "
                   "sys.exit(main())"]
    t = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _, status, ru = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t
    err = proc.stderr.read().decode() if proc.stderr else ""
    proc.returncode = os.waitstatus_to_exitcode(status)
    return {"cmd": cmd, "seconds": wall, "peak_mb": ru.ru_maxrss / 1024.0,
            "cpu_s": ru.ru_utime + ru.ru_stime, "rc": proc.returncode, "stderr": err}


def _net_slope(a: dict, b: dict, key: str, base: float) -> str:
    ya, yb = a[key] - base, b[key] - base
    if a["method"] == "best" and key == "seconds":
        return "(time limit)"
    if ya <= 0 or yb <= 0:
        return "-"
    return f"{slope([a['n'], b['n']], [ya, yb]):.2f}"


def slope(xs, ys) -> float:
    x, y = np.log(np.asarray(xs, float)), np.log(np.asarray(ys, float))
    return float(np.polyfit(x, y, 1)[0]) if len(x) >= 2 else float("nan")


# --------------------------------------------------------------------------- phase profile

def profile(csv: str, method: str) -> dict:
    """Time every phase of ``plan`` in this process (called in a child by --profile)."""
    import resource

    from dronemule.energy.upload import a1_check
    from dronemule.planning.flight.clusters import Cluster, cluster_in_order, expand
    from dronemule.io.atomic import atomic_write_json
    from dronemule.mission.deployment import load_deployment
    from dronemule.planning.flight.ordering import tsp_order
    from dronemule.plotting.plan_figure import plot_plan
    from dronemule.planning.flight.points_dp import cluster_candidates, layered_dp
    from dronemule.planning.flight.points_exact import solve_points
    from dronemule.planning.core.served import prune_waypoints, simplify_path
    from dronemule.planning.core.result import Result
    from dronemule.planning.flight.solve import served_at_ends

    ph: dict[str, float] = {}

    def tick(name: str, t0: float) -> float:
        ph[name] = time.perf_counter() - t0
        return time.perf_counter()

    t = time.perf_counter()
    dep = load_deployment(csv, range_m=RANGE_M, start=(0.0, 0.0))
    pr = dep.problem
    t = tick("read", t)
    active = np.flatnonzero(~served_at_ends(pr))
    sub = tsp_order(pr.centers[active], pr.start, pr.end, pr.closed)
    t = tick("ordering", t)
    cl = cluster_in_order(pr.centers[active], pr.radii[active], sub)
    order = active[expand(cl)]
    t = tick("clustering", t)
    if method == "paper":
        clusters = [Cluster(tuple(int(active[m]) for m in c.members)) for c in cl]
        layers = cluster_candidates(pr.centers, pr.radii, clusters, 16)
        t = tick("candidates", t)
        pts = layered_dp(pr.start, pr.end, layers).points
        t = tick("points (DP)", t)
    else:
        pts, _ = solve_points(pr.start, pr.end, pr.centers[order], pr.radii[order])
        t = tick("points (exact)", t)
    path = simplify_path(np.vstack([pr.start[None], np.asarray(pts).reshape(-1, 2),
                                    pr.end[None]]))
    if method != "paper":
        path = prune_waypoints(path, pr.centers, pr.radii)
    t = tick("simplify+prune", t)
    res = Result.from_path(method, pr, path, order)
    t = tick("served", t)
    with tempfile.TemporaryDirectory() as d:
        doc = res.to_dict()
        a1_check(res.path, pr.centers, pr.radii, 16.67, 1.38)
        atomic_write_json(Path(d) / "plan.json", doc)
        t = tick("json (+A1)", t)
        plot_plan(res, Path(d) / "plan.png")
        t = tick("plot", t)
    ph["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    ph["feasible"] = float(res.feasible)
    return ph


def run_profile(csv: Path, method: str) -> dict:
    out = subprocess.run([sys.executable, __file__, "--profile", str(csv), method],
                         capture_output=True, text=True, cwd=ROOT)
    if out.returncode:
        raise RuntimeError(out.stderr[-2000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


# --------------------------------------------------------------------------- report

def plot(rows: list[dict], png: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.2))
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for method in sorted({r["method"] for r in rows}):
        rs = sorted((r for r in rows if r["method"] == method), key=lambda r: r["n"])
        n = [r["n"] for r in rs]
        ax1.loglog(n, [r["seconds"] for r in rs], "o-", label=method)
        ax2.loglog(n, [r["peak_mb"] for r in rs], "o-", label=method)
    ns = np.array(sorted({r["n"] for r in rows}), float)
    ref = min(r["seconds"] for r in rows if r["n"] == ns[0] and r["method"] == "exact")
    ax1.loglog(ns, ref * ns / ns[0], "k:", lw=1, label="slope 1")
    ax1.set_xlabel("sensors N")
    ax1.set_ylabel("wall time of `dronemule plan` (s)")
    ax2.set_xlabel("sensors N")
    ax2.set_ylabel("peak RSS (MB)")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
        ax.legend(fontsize=8)
    fig.suptitle(f"dronemule plan: uniform sensors in 200 km x 200 km, range {RANGE_M:g} m")
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def main() -> int:
    if len(sys.argv) >= 2 and sys.argv[1] == "--profile":
        print(json.dumps(profile(sys.argv[2], sys.argv[3])))
        return 0
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1000,10000,100000")
    ap.add_argument("--profile-sizes", default="10000,100000")
    ap.add_argument("--best-time-limit", type=float, default=60.0,
                    help="--time-limit of the best runs (the issue's 60 s)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "bench" / "scale.md")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",") if s]
    psizes = [int(s) for s in args.profile_sizes.split(",") if s]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    profiles: list[tuple[int, str, dict]] = []
    with tempfile.TemporaryDirectory(prefix="dronemule-scale-") as tmp:
        d = Path(tmp)
        # warm the numba caches so no run below includes JIT compilation
        warm = d / "warm.csv"
        write_deployment(warm, 900, seed=1)
        for method, extra, _ in RUNS:
            run_cli(warm, method, ["--max-iterations", "3"] if method == "best" else extra,
                    d / "warm")
        tiny = d / "tiny.csv"
        write_deployment(tiny, 10, seed=2)
        base = run_cli(tiny, "exact", [], d / "tiny")  # the fixed start-up cost
        for n in sizes:
            csv = d / f"s{n}.csv"
            write_deployment(csv, n)
            for method, extra, nmax in RUNS:
                if n > nmax:
                    continue
                if method == "best":
                    extra = ["--time-limit", f"{args.best_time_limit:g}"]
                out = d / f"out-{n}-{method}"
                r = run_cli(csv, method, extra, out)
                row = {"n": n, "method": method, "args": " ".join(extra), **r}
                if r["rc"] == 0:
                    doc = json.loads((out / "plan.json").read_text())
                    row["length_km"] = doc["length_m"] / 1000.0
                    # the sensors as read (the file rounds the generated positions to 1 mm)
                    xy = np.array([[q["x"], q["y"]] for q in doc["sensors"]])
                    row["misses"] = independent_misses(np.asarray(doc["path"]), xy, RANGE_M)
                else:
                    row["length_km"], row["misses"] = float("nan"), -1
                rows.append(row)
                print(f"N={n:>6} {method:>5}: {r['seconds']:7.1f} s  {r['peak_mb']:7.0f} MB  "
                      f"rc={r['rc']} misses={row['misses']} {r['stderr'].strip()[-200:]}",
                      flush=True)
            if n in psizes:
                for method in ("exact", "paper"):
                    ph = run_profile(csv, method)
                    profiles.append((n, method, ph))
                    print(f"profile N={n} {method}: {ph}", flush=True)
    write_report(rows, profiles, args.out, sizes, base)
    return 0 if all(r["rc"] == 0 and r["misses"] == 0 for r in rows) else 1


def write_report(rows: list[dict], profiles, out: Path, sizes: list[int], base: dict) -> None:
    png = out.with_suffix(".png")
    plot(rows, png)
    lines = ["## Scale: time and memory against N", "",
             "`.venv/bin/python benchmarks/bench_scale.py --sizes "
             f"{','.join(map(str, sizes))}` (part of `make bench`). Uniform random sensors in "
             f"200 km x 200 km, range {RANGE_M:g} m, closed tour from (0, 0). Each row is one "
             "child process `dronemule plan s.csv --range 400 --start 0,0 --method M [args] -q "
             "-o DIR` (reading, planning, plan.json and plan.png included); wall time on the "
             "shared 2-core machine, peak RSS of the child (`os.wait4`), and an independent "
             "check (scipy KD-tree + numpy) that the path reaches every sensor.", "",
             "| N | method | args | wall s | CPU s | peak MB | length km | missed | exit |",
             "|---:|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['n']:,} | {r['method']} | {r['args'] or '-'} | {r['seconds']:.1f} | "
                     f"{r['cpu_s']:.1f} | {r['peak_mb']:.0f} | {r['length_km']:,.1f} | "
                     f"{r['misses']} | {r['rc']} |")
    t0, m0 = base["seconds"], base["peak_mb"]
    lines += ["", f"Start-up (N = 10, exact; interpreter and imports of numpy, scipy, numba, "
              f"matplotlib, OR-Tools): {t0:.1f} s, {m0:.0f} MB. Growth rates are log-log slopes "
              "between consecutive N (1 = linear), of the totals and of the part above "
              "start-up:", "",
              "| method | N range | time slope | above start-up | CPU slope | memory slope | "
              "above start-up |", "|---|---|---:|---:|---:|---:|---:|"]
    for method in sorted({r["method"] for r in rows}):
        rs = sorted((r for r in rows if r["method"] == method and r["rc"] == 0),
                    key=lambda r: r["n"])
        for a, b in zip(rs, rs[1:]):
            lines.append(f"| {method} | {a['n']:,} - {b['n']:,} | "
                         f"{slope([a['n'], b['n']], [a['seconds'], b['seconds']]):.2f} | "
                         f"{_net_slope(a, b, 'seconds', t0)} | "
                         f"{slope([a['n'], b['n']], [a['cpu_s'], b['cpu_s']]):.2f} | "
                         f"{slope([a['n'], b['n']], [a['peak_mb'], b['peak_mb']]):.2f} | "
                         f"{_net_slope(a, b, 'peak_mb', m0)} |")
    if profiles:
        names = []
        for _, _, ph in profiles:
            names += [k for k in ph if k not in names and k not in ("peak_mb", "feasible")]
        lines += ["", "Phases (seconds, in one process; `bench_scale.py --profile s.csv M`):", "",
                  "| N | method | " + " | ".join(names) + " | peak MB |",
                  "|---:|---|" + "---:|" * (len(names) + 1)]
        for n, method, ph in profiles:
            cells = [f"{ph[k]:.2f}" if k in ph else "-" for k in names]
            lines.append(f"| {n:,} | {method} | " + " | ".join(cells) +
                         f" | {ph['peak_mb']:.0f} |")
    lines += ["", f"![time and memory against N]({png.name})", ""]
    out.write_text("\n".join(lines))
    print(f"wrote {out} and {png}")


if __name__ == "__main__":
    raise SystemExit(main())
