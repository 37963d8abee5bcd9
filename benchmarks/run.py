"""``make bench``: run every benchmark and assemble docs/benchmarks.md from docs/bench/*.md.

    .venv/bin/python benchmarks/run.py [--only points,methods,cetsp,scale,overlap,draws,families,
        upload,margin,sorties,airspace,terrain]
        [--time-limit 60]

Each ``benchmarks/bench_NAME.py`` writes its own section ``docs/bench/NAME.md``; a benchmark
that needs the shared CETSP instances skips cleanly when ``../shared/cetsp`` is absent.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ORDER = ("points", "methods", "cetsp", "scale", "overlap", "draws", "families", "upload",
         "margin", "sorties", "airspace", "terrain")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default=",".join(ORDER))
    ap.add_argument("--time-limit", type=float, default=60.0, help="seconds per CETSP instance")
    args = ap.parse_args()
    names = [n.strip() for n in args.only.split(",") if n.strip()]
    failed = []
    for name in names:
        script = ROOT / "benchmarks" / f"bench_{name}.py"
        if not script.exists():
            print(f"skip {name}: {script} missing")
            continue
        cmd = [sys.executable, str(script)]
        if name == "cetsp":
            cmd += ["--time-limit", str(args.time_limit)]
        if name == "sorties":   # N = 200 only (about 9 min); the N = 1,000 rows take 15 min
            cmd += ["--quick"]
        cmds = [cmd]
        # one run at a time: `best` uses both cores (window workers, the twin pool)
        if name == "families":  # four families of five instances, 10 s and 60 s (about 50 min)
            cmd += ["--jobs", "1"]
        if name == "draws":     # five draws of 16k, 60 s and 600 s (about 55 min)
            cmd += ["--jobs", "1"]
        if name == "overlap":   # n = 1k .. 1M, random then structured (about 35 + 25 min)
            cmds = [cmd + ["--family", "random"], cmd + ["--family", "structured"]]
        for c in cmds:
            print(f"== {name}: {' '.join(c)}", flush=True)
            t = time.perf_counter()
            rc = subprocess.call(c, cwd=ROOT)
            print(f"== {name}: exit {rc} after {time.perf_counter() - t:.0f} s", flush=True)
            if rc:
                failed.append(name)
    parts = ["# Benchmarks", "",
             "Made by `make bench` (`.venv/bin/python benchmarks/run.py`) on the project's 2-core "
             "machine; each section names the command that made it. Timings on a shared machine "
             "are noisy: compare within a table.", ""]
    for name in ORDER:
        for f in [ROOT / "docs" / "bench" / f"{name}.md",
                  *sorted((ROOT / "docs" / "bench").glob(f"{name}_*.md"))]:
            if f.exists():
                parts += [f.read_text().strip(), ""]
    (ROOT / "docs" / "benchmarks.md").write_text("\n".join(parts))
    print(f"wrote {ROOT / 'docs' / 'benchmarks.md'}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
