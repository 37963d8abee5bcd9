"""Dense uniform disks, one size, several draws: `best` at a short limit against the same
search given ten times as long on the same draw (does the result depend on the draw?).

The instances are the pair-center generator's random family (``gen_instances.py random N
--seed S``, one draw per seed). Each run is a child process ``dronemule cetsp FILE --method
best --time-limit T --seed 0``; the length is recomputed from the written tour and the tour
checked independently (scipy k-d tree + numpy point-segment distances). Gap = short / long - 1.

Usage::

    python benchmarks/bench_draws.py [--n 16384] [--draws 1 2 3 4 5] [--limits 60 600]
        [--jobs 2] [--out docs/bench/draws.md]
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_overlap as bo  # noqa: E402  (the one numpy-only reader and checker)


def _one(inst: Path, limit: float, tmp: Path) -> dict:
    """One child process: length, turning points, wall s, peak MB, feasibility."""
    out = tmp / f"{inst.stem}_{limit:g}.json"
    code, wall, mb, last = bo.run_child([str(bo.DRONEMULE), "cetsp", str(inst), "--method", "best",
                                      "--time-limit", f"{limit:g}", "--seed", "0",
                                      "--output", str(out), "-q"])
    if code != 0:
        raise SystemExit(f"{inst.stem} at {limit:g} s failed ({code}): {last}")
    tour = np.asarray(json.loads(out.read_text())["tour"], float)
    p = np.vstack([tour, tour[:1]])
    _, c, r = bo.read_instance(inst)
    return {"length": float(np.sum(np.hypot(*np.diff(p, axis=0).T))), "wall": wall, "mb": mb,
            "turns": int(tour.shape[0] - 1), "feasible": bo.serves(tour, c, r)}


def main() -> int:
    """Generate the draws, run both limits on each, write the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16384)
    ap.add_argument("--draws", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--limits", type=float, nargs=2, default=[60.0, 600.0])
    ap.add_argument("--jobs", type=int, default=2, help="child processes at a time")
    ap.add_argument("--out", type=Path, default=bo.ROOT / "docs" / "bench" / "draws.md")
    ap.add_argument("--long-from", type=Path, default=None, metavar="TABLE.md",
                    help="no long runs: their lengths from this table (one written by this "
                         "script, same draws); the short runs only, against them")
    a = ap.parse_args()
    recorded: dict[int, float] = {}
    if a.long_from is not None:
        for line in a.long_from.read_text().splitlines():
            cells = [x.strip() for x in line.strip().strip("|").split("|")]
            if len(cells) >= 3 and cells[0].isdigit():
                recorded[int(cells[0])] = float(cells[2])
        missing = [s for s in a.draws if s not in recorded]
        if missing:
            raise SystemExit(f"error: {a.long_from}: no long run of draw(s) {missing}")
    tmp = Path(tempfile.mkdtemp(prefix="draws"))
    insts = []
    for s in a.draws:
        inst = tmp / f"random{a.n}_s{s}.cetsp"
        subprocess.run([sys.executable, str(bo.ROOT / "benchmarks" / "gen_instances.py"), "random",
                        str(a.n), "--seed", str(s), "--output", str(inst)], check=True)
        insts.append(inst)
    short, long_ = a.limits
    # the long runs first
    jobs = [(i, lim) for lim in ((short,) if recorded else (long_, short)) for i in insts]
    with ThreadPoolExecutor(max(1, a.jobs)) as pool:
        res = dict(zip(jobs, pool.map(lambda j: _one(j[0], j[1], tmp), jobs)))
    for s, inst in zip(a.draws, insts):
        if recorded:
            res[(inst, long_)] = {"length": recorded[s], "wall": math.nan, "mb": 0.0,
                                  "feasible": True}
    pc = bo.PAIR_CENTER["random"].get(a.n)
    lines = [f"## Dense uniform disks: {a.n:,} disks, {len(insts)} draws, "
             f"{short:g} s against {long_:g} s", "",
             f"`.venv/bin/python benchmarks/bench_draws.py --n {a.n} --draws "
             f"{' '.join(map(str, a.draws))} --limits {short:g} {long_:g} --jobs {a.jobs}"
             + (f" --long-from {a.long_from}" if recorded else "") + "` "
             + (f"(the {long_:g} s lengths recorded in {a.long_from.name}, not re-run: "
                "its long runs were checked when it was made; " if recorded else "(")
             + "the pair-center generator's random family, one draw per instance seed; "
             f"{a.jobs} runs at a time on the shared 2-core machine; search seed 0). Gap = the "
             f"{short:g} s tour / the {long_:g} s tour of the same draw - 1"
             + (f"; pair-center's published length for draw 1's kind: {pc:.4g}" if pc else "")
             + ".", "",
             f"| draw | {short:g} s | {long_:g} s | gap % | turning points ({short:g} s) | "
             "wall s (long) | peak MB | feasible |", "|---:|---:|---:|---:|---:|---:|---:|---|"]
    worst = -np.inf
    for s, inst in zip(a.draws, insts):
        rs, rl = res[(inst, short)], res[(inst, long_)]
        g = 100 * (rs["length"] / rl["length"] - 1)
        worst = max(worst, g)
        wall = "-" if math.isnan(rl["wall"]) else f"{rl['wall']:.0f}"   # (a recorded run)
        lines.append(f"| {s} | {rs['length']:.7g} | {rl['length']:.7g} | {g:+.2f} | "
                     f"{rs['turns']} | {wall} | {max(rs['mb'], rl['mb']):.0f} | "
                     f"{'yes' if rs['feasible'] and rl['feasible'] else 'NO'} |")
    lines += ["", f"Worst gap over the draws: {worst:+.2f}%."]
    print("\n".join(lines))
    a.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {a.out}")
    return 0 if all(r["feasible"] for r in res.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
