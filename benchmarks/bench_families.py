"""Issue 14's hard families: `best` on spiral and random-radius instances against a reference.

The instances come from ``benchmarks/gen_instances.py`` (family, n, seed), generated into a
temporary directory (or ``--keep DIR``). Each run is a child process
``dronemule cetsp FILE --method M --time-limit T --seed S -o OUT.json``; the length is
recomputed from the written tour, the tour checked with numpy point-segment distances
(independent of the package) and ``wall s`` is the wall clock of the whole process. There is
no published best-known for these instances: the reference is the shortest tour ever measured
on the instance (long runs, kept in ``benchmarks/families_ref.json``; ``--update-ref`` folds
every feasible run of this invocation into it).

Usage::

    python benchmarks/bench_families.py [--quick] [--limits 10 60] [--seeds 0]
        [--instances spiral:250:1 randrad:400:1 ...] [--no-exact] [--update-ref]
        [--out docs/bench/families.md] [--keep /tmp/fam] [--json RUNS.json]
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_overlap import _read as read_instance  # noqa: E402  (the one numpy-only reader)

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT / "benchmarks" / "families_ref.json"
DEFAULT = ["spiral:250:1", "spiral:400:1", "spiral:600:1",
           "randrad:400:1", "randrad:700:1", "randrad:1000:1"]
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


def run(inst: Path, method: str, limit: float, seed: int, tmp: Path) -> dict:
    """One child process; returns length, wall seconds, turning points, feasibility."""
    exe = Path(sys.executable).with_name("dronemule")
    out = tmp / f"{inst.stem}_{method}_{limit:g}_{seed}.json"
    t0 = time.perf_counter()
    subprocess.run([str(exe), "cetsp", str(inst), "--method", method, "--time-limit",
                    f"{limit:g}", "--seed", str(seed), "-o", str(out), "-q"], check=True,
                   stdout=subprocess.DEVNULL, env=os.environ.copy())
    wall = time.perf_counter() - t0
    tour = np.asarray(json.loads(out.read_text())["tour"], float)
    depot, c, r = read_instance(inst)
    closed = np.vstack([tour, tour[:1]])
    length = float(np.hypot(*np.diff(closed, axis=0).T).sum())
    ok = misses(tour, c, r) == 0 and bool(np.allclose(tour[0], depot))
    return {"length": length, "wall": wall, "turns": int(tour.shape[0] - 1), "feasible": ok}


def main(argv: list[str] | None = None) -> int:
    """Generate the instances, run them, write the markdown table (and the references)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", nargs="+", default=None, help="family:n:seed ...")
    ap.add_argument("--limits", type=float, nargs="+", default=[10.0, 60.0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--quick", action="store_true", help=f"{' '.join(QUICK)} at 10 s only")
    ap.add_argument("--no-exact", action="store_true", help="skip the `exact` column")
    ap.add_argument("--update-ref", action="store_true",
                    help=f"fold every feasible tour into the references ({REF.name})")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "bench" / "families.md")
    ap.add_argument("--keep", type=Path, default=None, help="generate the instances here")
    ap.add_argument("--json", type=Path, default=None, help="also write every run's numbers here")
    a = ap.parse_args(argv)
    names = a.instances or (QUICK if a.quick else DEFAULT)
    limits = [10.0] if a.quick else a.limits
    refs = json.loads(REF.read_text()) if REF.exists() else {}
    tmp = Path(tempfile.mkdtemp(prefix="fam"))
    idir = a.keep or tmp
    idir.mkdir(parents=True, exist_ok=True)
    argv_s = " ".join(sys.argv[1:]) if argv is None else " ".join(argv)
    head = ["## Hard families: spirals and random radii", "",
            f"Command: `{('python benchmarks/bench_families.py ' + argv_s).strip()}`"
            " (2-core machine shared with other jobs). Instances from "
            "`benchmarks/gen_instances.py FAMILY N --seed S`; each run is a child process "
            "`dronemule cetsp INSTANCE --method M --time-limit T --seed S`, its length recomputed "
            "from the tour and the tour checked independently (numpy point-segment distances). "
            "Reference: the shortest tour measured on the instance (long runs of `best`, "
            f"`benchmarks/{REF.name}`); gap = length / reference - 1.", ""]
    cols = ["instance", "n"] + ([] if a.no_exact else ["exact"])
    for lim in limits:
        for s in a.seeds:
            cols += [f"best {lim:g} s" + (f" (seed {s})" if len(a.seeds) > 1 else ""), "gap %"]
    cols += ["reference", "wall s (longest)", "feasible"]
    lines = head + ["| " + " | ".join(cols) + " |",
                    "|" + "|".join(["---"] + ["---:"] * (len(cols) - 2) + ["---"]) + "|"]
    for line in lines:
        print(line, flush=True)
    all_ok = True
    raw = []
    for name in names:
        fam, n, gseed = name.split(":")
        inst = idir / f"{fam}{n}_s{gseed}.cetsp"
        if not inst.exists():
            subprocess.run([sys.executable, str(ROOT / "benchmarks" / "gen_instances.py"), fam,
                            n, "--seed", gseed, "--output", str(inst)], check=True)
        key = inst.stem
        res = []
        if not a.no_exact:
            res.append(("exact", 60.0, 0, run(inst, "exact", 60.0, 0, tmp)))
        for lim in limits:
            for s in a.seeds:
                res.append(("best", lim, s, run(inst, "best", lim, s, tmp)))
        raw += [{"instance": key, "method": meth, "limit": lim, "seed": s, **r}
                for meth, lim, s, r in res]
        feas = all(r["feasible"] for *_, r in res)
        all_ok &= feas
        if a.update_ref:
            for meth, lim, s, r in res:
                if r["feasible"] and (key not in refs or r["length"] < refs[key]["length"]):
                    refs[key] = {"length": r["length"],
                                 "made_by": f"{meth} --time-limit {lim:g} --seed {s}"}
        ref = refs.get(key, {}).get("length")
        cells = [key, n]
        for meth, lim, s, r in res:
            cells.append(f"{r['length']:.4f}")
            if meth == "best":
                cells.append(f"{100 * (r['length'] / ref - 1):+.2f}" if ref else "")
        cells += [f"{ref:.4f}" if ref else "", f"{max(r['wall'] for *_, r in res):.1f}",
                  "yes" if feas else "NO"]
        lines.append("| " + " | ".join(map(str, cells)) + " |")
        print(lines[-1], flush=True)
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
