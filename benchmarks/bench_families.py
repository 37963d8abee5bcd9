"""Route search across instance families: `best` on five instances of each generated family.

The instances come from ``benchmarks/gen_instances.py`` (family, n, seed), generated into a
temporary directory (or ``--keep DIR``). Each run is a child process
``dronemule cetsp FILE --method M --time-limit T --seed S -o OUT.json``; the length is
recomputed from the written tour, the tour checked with numpy point-segment distances
(independent of the package) and ``wall s`` is the wall clock of the whole process. There is
no published best-known for these instances: the reference is the shortest tour ever measured
on the instance (long runs, kept in ``benchmarks/families_ref.json``; ``--update-ref`` folds
every feasible run of this invocation into it).

Usage::

    python benchmarks/bench_families.py [--families randrad bubbles spiral structured]
        [--limits 10 60] [--seeds 0 1] [--jobs 2] [--instances spiral:250:1 ...] [--quick]
        [--exact] [--update-ref] [--out docs/bench/families.md] [--keep /tmp/fam]
        [--json RUNS.json]

A family's table row gives the mean and the worst gap over its five instances and every search
seed; a parameter change is kept only when it improves the family, not one instance.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_overlap import read_instance  # noqa: E402  (the one numpy-only reader)

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT / "benchmarks" / "families_ref.json"
#: each family: five instances, instance seeds 1-5, the size growing with the seed
FAMILY_SETS = {
    "randrad": [f"randrad:{n}:{s}" for s, n in zip(range(1, 6), (400, 550, 700, 850, 1000))],
    "bubbles": [f"bubbles:{n}:{s}" for s, n in zip(range(1, 6), (300, 400, 500, 600, 700))],
    "spiral": [f"spiral:{n}:{s}" for s, n in zip(range(1, 6), (250, 350, 450, 550, 650))],
    "structured": [f"structured:{n}:{s}" for s, n in zip(range(1, 6), (400, 550, 700, 850, 1000))],
}
DEFAULT = ["randrad", "bubbles", "spiral", "structured"]
QUICK = ["spiral:250:1", "randrad:400:1"]


def misses(tour: np.ndarray, c: np.ndarray, r: np.ndarray, rel: float = 1e-9) -> int:
    """Disks the closed tour does not come within r (1 + rel) of (point-segment distances)."""
    p = np.vstack([tour, tour[:1]])
    d = np.full(r.size, np.inf)
    for a, b in zip(p[:-1], p[1:]):
        ab = b - a
        l2 = float(ab @ ab)
        t = np.zeros(r.size) if l2 == 0 else np.clip(((c - a) @ ab) / l2, 0.0, 1.0)
        d = np.minimum(d, np.hypot(*(c - (a + t[:, None] * ab)).T))
    return int(np.count_nonzero(d > r * (1 + rel)))


def run(inst: Path, method: str, limit: float, seed: int, tmp: Path,
        overrides: list[str] | None = None) -> dict:
    """One child process; returns length, wall seconds, turning points, feasibility.

    With ``overrides`` (``name=value`` of SearchParams) the child is ``search_child.py``."""
    exe = Path(sys.executable).with_name("dronemule")
    out = tmp / f"{inst.stem}_{method}_{limit:g}_{seed}.json"
    t0 = time.perf_counter()
    cmd = [str(exe), "cetsp", str(inst), "--method", method, "--time-limit",
           f"{limit:g}", "--seed", str(seed), "-o", str(out), "-q"]
    if overrides:
        cmd = [sys.executable, str(ROOT / "benchmarks" / "search_child.py"), str(inst),
               "--time-limit", f"{limit:g}", "--seed", str(seed), "-o", str(out),
               "--set", *overrides]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=os.environ.copy())
    wall = time.perf_counter() - t0
    tour = np.asarray(json.loads(out.read_text())["tour"], float)
    depot, c, r = read_instance(inst)
    closed = np.vstack([tour, tour[:1]])
    length = float(np.hypot(*np.diff(closed, axis=0).T).sum())
    ok = misses(tour, c, r) == 0 and bool(np.allclose(tour[0], depot))
    return {"length": length, "wall": wall, "turns": int(tour.shape[0] - 1), "feasible": ok}


def _instance(name: str, idir: Path) -> Path:
    """The instance file of ``family:n:seed`` (generated on first use)."""
    fam, n, gseed = name.split(":")
    inst = idir / f"{fam}{n}_s{gseed}.cetsp"
    if not inst.exists():
        subprocess.run([sys.executable, str(ROOT / "benchmarks" / "gen_instances.py"), fam,
                        n, "--seed", gseed, "--output", str(inst)], check=True)
    return inst


def _gap(length: float, ref: float | None) -> float | None:
    """Percent above the reference."""
    return None if not ref else 100.0 * (length / ref - 1.0)


def main(argv: list[str] | None = None) -> int:
    """Generate the instances, run them, write the markdown tables (and the references)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", nargs="+", default=None, choices=sorted(FAMILY_SETS),
                    help="families of five instances each (default: all)")
    ap.add_argument("--instances", nargs="+", default=None, help="family:n:seed ... instead")
    ap.add_argument("--limits", type=float, nargs="+", default=[10.0, 60.0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1], help="search seeds")
    ap.add_argument("--set", nargs="+", default=None, metavar="NAME=VALUE",
                    help="SearchParams overrides (tuning runs, by benchmarks/search_child.py)")
    ap.add_argument("--jobs", type=int, default=1, help="child processes at a time")
    ap.add_argument("--quick", action="store_true", help=f"{' '.join(QUICK)} at 10 s only")
    ap.add_argument("--exact", action="store_true", help="add an `exact` column")
    ap.add_argument("--update-ref", action="store_true",
                    help=f"fold every feasible tour into the references ({REF.name})")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "bench" / "families.md")
    ap.add_argument("--keep", type=Path, default=None, help="generate the instances here")
    ap.add_argument("--json", type=Path, default=None, help="also write every run's numbers here")
    ap.add_argument("--from-json", type=Path, default=None,
                    help="no runs: the tables of these runs (a --json file) against the "
                         "references as they are now")
    a = ap.parse_args(argv)
    if a.instances:
        groups = {"instances": a.instances}
    elif a.quick:
        groups = {"quick": QUICK}
    else:
        groups = {f: FAMILY_SETS[f] for f in (a.families or DEFAULT)}
    limits = [10.0] if a.quick else a.limits
    seeds = [0] if a.quick else a.seeds
    refs = json.loads(REF.read_text()) if REF.exists() else {}
    tmp = Path(tempfile.mkdtemp(prefix="fam"))
    idir = a.keep or tmp
    idir.mkdir(parents=True, exist_ok=True)
    argv_s = " ".join(sys.argv[1:]) if argv is None else " ".join(argv)
    jobs = []
    for fam, names in groups.items():
        for name in names:
            inst = _instance(name, idir)
            if a.exact:
                jobs.append((fam, inst, "exact", 60.0, 0))
            jobs += [(fam, inst, "best", lim, s) for lim in limits for s in seeds]
    # the longest runs first, so the pool ends together
    order = sorted(range(len(jobs)), key=lambda i: -jobs[i][3])
    done: dict[int, dict] = {}
    if a.from_json is not None:
        order, jobs = [], []
    with ThreadPoolExecutor(max(1, a.jobs)) as pool:
        futs = {pool.submit(run, jobs[i][1], jobs[i][2], jobs[i][3], jobs[i][4], tmp, a.set): i
                for i in order}
        for f in as_completed(futs):
            i = futs[f]
            done[i] = f.result()
            fam, inst, meth, lim, s = jobs[i]
            print(f"{inst.stem} {meth} {lim:g} s seed {s}: {done[i]['length']:.4f}"
                  f" ({done[i]['wall']:.1f} s)", file=sys.stderr, flush=True)
    raw = [{"family": j[0], "instance": j[1].stem, "method": j[2], "limit": j[3], "seed": j[4],
            **done[i]} for i, j in enumerate(jobs)]
    if a.from_json is not None:
        raw = json.loads(a.from_json.read_text())
        groups = {r["family"]: [] for r in raw}
        limits = sorted({r["limit"] for r in raw if r["method"] == "best"})
        seeds = sorted({r["seed"] for r in raw if r["method"] == "best"})
    all_ok = all(r["feasible"] for r in raw)
    if a.update_ref:
        for r in raw:
            key = r["instance"]
            if r["feasible"] and (key not in refs or r["length"] < refs[key]["length"]):
                refs[key] = {"length": r["length"],
                             "made_by": f"{r['method']} --time-limit {r['limit']:g} "
                                        f"--seed {r['seed']}"}
    lines = ["## Instance families: random radii, bubbles, spirals, lattices", "",
             f"Command: `{('.venv/bin/python benchmarks/bench_families.py ' + argv_s).strip()}`"
             " (2-core machine shared with other jobs). Each family is five instances of "
             "`benchmarks/gen_instances.py FAMILY N --seed S` (instance seeds 1-5, the size "
             "growing with the seed); each run is a child process `dronemule cetsp INSTANCE "
             "--method best --time-limit T --seed S` (search seeds "
             f"{', '.join(map(str, seeds))}), its length recomputed from the tour and the tour "
             "checked independently (numpy point-segment distances). Reference: the shortest "
             f"tour ever measured on the instance (`benchmarks/{REF.name}`, long runs included); "
             "gap = length / reference - 1.", "",
             "| family | limit s | runs | mean gap % | worst gap % | worst run | feasible |",
             "|---|---:|---:|---:|---:|---|---|"]
    for fam in groups:
        for lim in limits:
            rs = [r for r in raw if r["family"] == fam and r["method"] == "best"
                  and r["limit"] == lim]
            gaps = [(_gap(r["length"], refs.get(r["instance"], {}).get("length")), r)
                    for r in rs]
            gaps = [(g, r) for g, r in gaps if g is not None]
            if not gaps:
                continue
            g_w, r_w = max(gaps, key=lambda t: t[0])
            lines.append(f"| {fam} | {lim:g} | {len(gaps)} | "
                         f"{sum(g for g, _ in gaps) / len(gaps):+.2f} | {g_w:+.2f} | "
                         f"{r_w['instance']} seed {r_w['seed']} | "
                         f"{'yes' if all(r['feasible'] for r in rs) else 'NO'} |")
    cols = ["instance", "n"] + (["exact"] if a.exact else [])
    cols += [f"{lim:g} s seed {s}" for lim in limits for s in seeds]
    cols += ["reference", "feasible"]
    lines += ["", "Every run (length, gap %):", "",
              "| " + " | ".join(cols) + " |",
              "|" + "|".join(["---"] + ["---:"] * (len(cols) - 2) + ["---"]) + "|"]
    for key in dict.fromkeys(r["instance"] for r in raw):
        rs = [r for r in raw if r["instance"] == key]
        ref = refs.get(key, {}).get("length")
        cells = [key, key.split("_")[0].lstrip("abcdefghijklmnopqrstuvwxyz")]
        if a.exact:
            cells += [f"{r['length']:.2f}" for r in rs if r["method"] == "exact"]
        for lim in limits:
            for s in seeds:
                for r in rs:
                    if r["method"] == "best" and r["limit"] == lim and r["seed"] == s:
                        g = _gap(r["length"], ref)
                        cells.append(f"{r['length']:.2f} ({g:+.2f})" if g is not None
                                     else f"{r['length']:.2f}")
        cells += [f"{ref:.4f}" if ref else "", "yes" if all(r["feasible"] for r in rs) else "NO"]
        lines.append("| " + " | ".join(cells) + " |")
    print("\n".join(lines), flush=True)
    if a.json is not None:
        a.json.write_text(json.dumps(raw, indent=1) + "\n")
    if a.update_ref:
        REF.write_text(json.dumps(refs, indent=1, sort_keys=True) + "\n")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {a.out}")
    return 0 if all_ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
