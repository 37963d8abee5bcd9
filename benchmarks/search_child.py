"""One `best` run of a CETSP instance with SearchParams overrides (the tuning runs of
``bench_families.py --set``): the same clock and output as ``dronemule cetsp``.

Usage::

    python benchmarks/search_child.py INSTANCE.cetsp --time-limit 60 --seed 0 -o OUT.json
        [--set population=6 xover_prob=0.4 ...]
"""

from __future__ import annotations

import time

T0 = time.perf_counter()

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402


def main() -> int:
    """Parse, solve with the overrides, write ``{"length", "tour"}``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("instance")
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--set", nargs="*", default=[], help="name=value of SearchParams")
    a = ap.parse_args()
    from dronemule.io.cetsp_reader import read_cetsp
    from dronemule.planning.core.stop import MaxRuntime
    from dronemule.planning.flight.solve import solve
    from dronemule.planning.search import SearchParams

    fields = {f.name: f.type for f in dataclasses.fields(SearchParams)}
    over = {}
    for kv in a.set:
        k, v = kv.split("=", 1)
        if k not in fields:
            raise SystemExit(f"error: no SearchParams field {k!r}")
        t = str(fields[k])
        over[k] = (v.lower() in ("1", "true", "yes")) if t == "bool" else \
            int(v) if t == "int" else float(v)
    problem = read_cetsp(a.instance)
    budget = max(0.05 * a.time_limit, 0.96 * a.time_limit - (time.perf_counter() - T0) - 0.2)
    res = solve(problem, "best", stop=MaxRuntime(budget), seed=a.seed,
                params=SearchParams(**over))
    tour = [[float(x), float(y)] for x, y in res.path[:-1]]
    Path(a.output).write_text(json.dumps({"length": res.length, "tour": tour}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
