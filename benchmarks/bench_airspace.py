"""Plans in airspace with no-fly zones and an operating fence: the time limit kept at scale,
and the price of the zones on the airfield example.

    .venv/bin/python benchmarks/bench_airspace.py [--quick] [--seeds 3]
        [--limits 10,60] [--out docs/bench/airspace.md]

1. *Scale* (the requirement: 50 zones with 2,000 vertices in all and 1,000 sensors plan
   within the time limit + 10%). ``make_zones(50, 2000, 5.0, fence=True, seed=s)`` of
   benchmarks/zones_router.py (30 km x 30 km, a notched fence), 1,000 sensors uniform in the
   free space and reachable from the start (``router.allowed`` and a finite
   ``router.distances`` from it), ranges 300 m, a closed tour. For each time limit and
   instance seed: ``plan_mission`` on a ``Deployment`` (one flight: ``battery_j=1e12``; with
   ``ideal_upload`` to time the routing, and with the upload schedule), and
   ``solve(problem, "best")`` directly; then the same three without the zones. The clock is
   the CLI's: ``run_budget(limit, None, n, t0)`` with ``t0`` taken before the deployment (and
   the zones' router) is built, so the wall time of the whole call, router construction
   included, is compared with the limit. Every zoned plan is then checked with shapely
   (``Mission.verify`` / ``leg_conflicts``, outside the clock).
2. *The airfield example* (examples/airfield*) through the command line, as a subprocess
   (the wall time is the whole process): the default battery (sorties from the bases) and
   one flight (``--battery-j 2e6``), with and without ``--no-fly``/``--fence``.

The numba kernels are compiled once before any timing (``dronemule warmup``).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from zones_router import SIDE, make_zones  # noqa: E402

from dronemule import PlanOptions, plan_mission, solve  # noqa: E402
from dronemule.energy.model import Scenario  # noqa: E402
from dronemule.mission.airspace import leg_conflicts  # noqa: E402
from dronemule.mission.deployment import Deployment  # noqa: E402
from dronemule.mission.planner import run_budget  # noqa: E402
from dronemule.planning.core.costs import flight_energy  # noqa: E402
from dronemule.planning.core.problem import Problem  # noqa: E402

N_SENSORS = 1000
RANGE_M = 300.0
BUFFER_M = 5.0
#: the requirement: wall time within the limit + 10%
SLACK = 1.10
EX = ROOT / "examples"
START_LL = "-38.0910169,144.0614153"
AIRFIELD = ["examples/airfield.geojson", "--range", "500", "--altitude", "60",
            "--start", START_LL, "--bases", "examples/airfield-bases.csv"]
ZONE_ARGS = ["--no-fly", "examples/airfield-no-fly.geojson",
             "--fence", "examples/airfield-fence.geojson"]
CLI = [sys.executable, "-c", "import sys; from dronemule.cli import main; sys.exit(main())"]


def load() -> float:
    return os.getloadavg()[0]


def machine() -> str:
    cpu = platform.processor() or "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} cores (`nproc` {len(os.sched_getaffinity(0))}), {cpu}"


# ---------------------------------------------------------------------- scale instance
def instance(seed: int) -> tuple[Problem, object, int]:
    """``(problem without zones, zones, vertices)``: 1,000 sensors uniform in the free space
    of ``make_zones(50, 2000, 5, fence, seed)``, reachable from the start."""
    zones = make_zones(50, 2000, BUFFER_M, True, seed)
    router = zones.router
    rng = np.random.default_rng(1000 + seed)
    P = rng.uniform(0, SIDE, (20 * N_SENSORS, 2))
    P = P[np.asarray(router.allowed(P), bool)]
    start = P[np.argmin(np.hypot(P[:, 0] - 0.5 * SIDE, P[:, 1] - 0.1 * SIDE))]
    pts = np.zeros((0, 2))
    while len(pts) < N_SENSORS:
        Q = rng.uniform(0, SIDE, (4 * N_SENSORS, 2))
        Q = Q[np.asarray(router.allowed(Q), bool)]
        d = np.asarray(router.distances(np.broadcast_to(start, Q.shape).copy(), Q), float)
        pts = np.vstack([pts, Q[np.isfinite(d)]])
    pr = Problem.from_points(pts[:N_SENSORS], RANGE_M, start)
    return pr, zones, sum(len(p) for p in zones.polygons)


def run_plan(problem: Problem, limit: float, seed: int, ideal: bool) -> dict:
    t0 = time.perf_counter()
    dep = Deployment(problem, given_ranges=problem.ranges)
    stop = run_budget(limit, None, problem.n, t0)
    mis = plan_mission(dep, PlanOptions(seed=seed, battery_j=1e12, ideal_upload=ideal),
                       stop=stop)
    wall = time.perf_counter() - t0
    t = time.perf_counter()
    mis.verify()   # shapely check of every leg against the zones (as the CLI does)
    verify_s = time.perf_counter() - t
    routing = dict(mis.result.parameters.get("routing") or {})
    return {"wall": wall, "ratio": wall / limit, "length": mis.length_m,
            "energy": mis.energy_j()["total"], "routing_s": routing.get("routing_seconds"),
            "rounds": routing.get("routing_rounds"),
            "routed0": routing.get("routed_length_m"),
            "open": routing.get("open_airspace_length_m"), "verify_s": verify_s,
            "interrupted": bool(mis.result.interrupted)}


def run_solve(problem: Problem, limit: float, seed: int, zones) -> dict:
    t0 = time.perf_counter()
    pr = problem if zones is None else problem.with_zones(zones.with_buffer(BUFFER_M))
    stop = run_budget(limit, None, problem.n, t0)
    res = solve(pr, "best", stop=stop, seed=seed)
    wall = time.perf_counter() - t0
    t = time.perf_counter()
    bad = [] if zones is None else leg_conflicts(np.asarray(res.path, float), pr.zones,
                                                 BUFFER_M)
    verify_s = time.perf_counter() - t
    if bad:
        raise AssertionError(f"solve: {bad[0]} (and {len(bad) - 1} more)")
    if not res.feasible:
        raise AssertionError("solve: the path misses a sensor")
    routing = dict(res.parameters.get("routing") or {})
    return {"wall": wall, "ratio": wall / limit, "length": res.length,
            "energy": flight_energy(Scenario().uav, res.length),
            "routing_s": routing.get("routing_seconds"),
            "rounds": routing.get("routing_rounds"),
            "routed0": routing.get("routed_length_m"),
            "open": routing.get("open_airspace_length_m"), "verify_s": verify_s,
            "interrupted": bool(res.interrupted)}


VARIANTS = (("plan_mission, ideal_upload", "plan", True),
            ("plan_mission, upload schedule", "plan", False),
            ('solve(problem, "best")', "solve", None))


def scale(seeds: list[int], limits: list[float]) -> tuple[list[str], list[str]]:
    rows: dict[tuple[float, str], list[tuple[dict, dict]]] = {}
    info = []
    for s in seeds:
        t = time.perf_counter()
        pr, zones, nv = instance(s)
        info.append(f"seed {s}: {len(zones.polygons)} zones, {nv:,} vertices, start "
                    f"({pr.start[0]:,.0f}, {pr.start[1]:,.0f}) m, instance built in "
                    f"{time.perf_counter() - t:.1f} s")
        print(info[-1], flush=True)
        for limit in limits:
            for name, kind, ideal in VARIANTS:
                out = []
                for z in (zones, None):
                    if kind == "plan":
                        r = run_plan(pr if z is None else pr.with_zones(z), limit, s, ideal)
                    else:
                        r = run_solve(pr, limit, s, z)
                    out.append(r)
                    rs = "" if r["routing_s"] is None else \
                        f", routing {r['routing_s']:.2f} s, {r['rounds']} rounds"
                    print(f"  seed {s} limit {limit:g} {name} {'zones' if z else 'open'}: "
                          f"wall {r['wall']:.2f} s ({r['ratio']:.3f} of the limit), "
                          f"{r['length'] / 1000:.2f} km, {r['energy'] / 1e6:.3f} MJ{rs}, "
                          f"verify {r['verify_s']:.2f} s; load {load():.2f}", flush=True)
                rows.setdefault((limit, name), []).append((out[0], out[1]))
    head = ["limit s", "call", "wall / limit mean", "worst", "open wall / limit worst",
            "routing s mean", "max", "rounds mean", "min", "km zones", "km open",
            "length ratio mean", "worst", "energy ratio mean", "worst", "shapely check s"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    ok = True
    for (limit, name), rr in rows.items():
        zr = [a for a, _ in rr]
        orr = [b for _, b in rr]
        ratio = [a["ratio"] for a in zr]
        ok &= max(ratio) <= SLACK and max(b["ratio"] for b in orr) <= SLACK
        lr = [a["length"] / b["length"] for a, b in rr]
        er = [a["energy"] / b["energy"] for a, b in rr]
        rs = [a["routing_s"] for a in zr]
        ro = [a["rounds"] for a in zr]
        lines.append("| " + " | ".join([
            f"{limit:g}", name, f"{np.mean(ratio):.3f}", f"{max(ratio):.3f}",
            f"{max(b['ratio'] for b in orr):.3f}", f"{np.mean(rs):.2f}", f"{max(rs):.2f}",
            f"{np.mean(ro):.1f}", f"{min(ro)}",
            f"{np.mean([a['length'] for a in zr]) / 1000:.2f}",
            f"{np.mean([b['length'] for b in orr]) / 1000:.2f}",
            f"{np.mean(lr):.4f}", f"{max(lr):.4f}", f"{np.mean(er):.4f}", f"{max(er):.4f}",
            f"{max(a['verify_s'] for a in zr):.2f}"]) + " |")
    # the routing's own gain: routed length before the local search, after, open airspace
    lines += ["", "The routing step of the zoned plans (mean over seeds): the open-airspace "
              "length of the search's tour on the free disks, its visits routed around the "
              "zones before the local search, and the plan after it.", "",
              "| limit s | call | open-airspace km | routed km (before local search) | "
              "final km | local search gain |", "|---|---|---|---|---|---|"]
    for (limit, name), rr in rows.items():
        zr = [a for a, _ in rr]
        op = np.mean([a["open"] for a in zr]) / 1000
        r0 = np.mean([a["routed0"] for a in zr]) / 1000
        fin = np.mean([a["length"] for a in zr]) / 1000
        lines.append(f"| {limit:g} | {name} | {op:.2f} | {r0:.2f} | {fin:.2f} | "
                     f"{100 * (fin / r0 - 1):+.2f}% |")
    verdict = (f"**Within the limit + 10%: {'yes' if ok else 'NO'}** (worst wall / limit "
               f"{max(a['ratio'] for rr in rows.values() for a, _ in rr):.3f} with zones, "
               f"{max(b['ratio'] for rr in rows.values() for _, b in rr):.3f} without).")
    return info, lines + ["", verdict]


# ---------------------------------------------------------------------- airfield (CLI)
def cli_run(extra: list[str], limit: float, seed: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = CLI + ["plan", *AIRFIELD, *extra, "--time-limit", f"{limit:g}",
                     "--seed", str(seed), "--quiet", "--output", tmp]
        env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
        t = time.perf_counter()
        cp = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t
        if cp.returncode:
            raise RuntimeError(f"exit {cp.returncode}: {' '.join(cmd[3:])}\n{cp.stderr}")
        d = json.loads((Path(tmp) / "plan.json").read_text())
    sorties = int(d.get("n_sorties") or 1)
    energy = d.get("energy_j_total") or d["energy_j"]["total"]
    makespan = d.get("makespan_s") or d["duration_s"]
    return {"sorties": sorties, "length": float(d["length_m"]), "energy": float(energy),
            "makespan": float(makespan), "wall": wall}


def airfield(seeds: list[int], limits: list[float]) -> list[str]:
    rows = []
    for battery, bname in (([], "default battery (sorties)"),
                           (["--battery-j", "2e6"], "one flight (`--battery-j 2e6`)")):
        for limit in limits:
            for zones, zname in ((ZONE_ARGS, "zones + fence"), ([], "open airspace")):
                rr = []
                for s in seeds:
                    r = cli_run(zones + battery, limit, s)
                    rr.append(r)
                    print(f"  airfield {bname} {limit:g} s {zname} seed {s}: "
                          f"{r['sorties']} sorties, {r['length'] / 1000:.2f} km, "
                          f"{r['energy'] / 1000:.1f} kJ, makespan {r['makespan']:.0f} s, "
                          f"wall {r['wall']:.2f} s; load {load():.2f}", flush=True)
                rows.append((bname, limit, zname, rr))
    head = ["battery", "limit s", "airspace", "sorties mean", "max", "km mean", "max",
            "kJ mean", "max", "makespan s mean", "max", "wall s mean", "max",
            "wall / limit max"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for bname, limit, zname, rr in rows:
        def col(k, f):
            v = [r[k] for r in rr]
            return [f(np.mean(v)), f(max(v))]
        lines.append("| " + " | ".join(
            [bname, f"{limit:g}", zname, *col("sorties", lambda x: f"{x:g}"),
             *col("length", lambda x: f"{x / 1000:.2f}"),
             *col("energy", lambda x: f"{x / 1000:.1f}"),
             *col("makespan", lambda x: f"{x:,.0f}"),
             *col("wall", lambda x: f"{x:.2f}"),
             f"{max(r['wall'] for r in rr) / limit:.3f}"]) + " |")
    lines += ["", "Price of the zones (zones + fence against open airspace, the same seed and "
              "limit; mean over seeds):", ""]
    lines += ["| battery | limit s | length | energy | makespan |", "|---|---|---|---|---|"]
    by = {(b, lim, z): rr for b, lim, z, rr in rows}
    for bname, limit, zname, rr in rows:
        if zname != "zones + fence":
            continue
        oo = by[(bname, limit, "open airspace")]

        def rel(k):
            return f"{100 * (np.mean([a[k] / b[k] for a, b in zip(rr, oo)]) - 1):+.1f}%"
        lines.append(f"| {bname} | {limit:g} | {rel('length')} | {rel('energy')} | "
                     f"{rel('makespan')} |")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="one seed, 10 s only")
    ap.add_argument("--seeds", type=int, default=3, help="instance seeds of the scale runs")
    ap.add_argument("--limits", default="10,60", help="time limits, seconds")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "bench" / "airspace.md")
    args = ap.parse_args()
    limits = [10.0] if args.quick else [float(x) for x in args.limits.split(",")]
    seeds = [0] if args.quick else list(range(args.seeds))
    date = _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    t_all = time.perf_counter()
    t = time.perf_counter()
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    subprocess.run(CLI + ["warmup"], cwd=ROOT, env=env, check=True, capture_output=True)
    warm = time.perf_counter() - t
    load0 = os.getloadavg()
    print(f"warmup {warm:.1f} s; load {load0[0]:.2f}", flush=True)
    info, scale_lines = scale(seeds, limits)
    load1 = os.getloadavg()
    af_lines = airfield([0] if args.quick else [0, 1], limits)
    load2 = os.getloadavg()
    total = time.perf_counter() - t_all
    busy = max(load0[0], load1[0], load2[0]) > 1.5
    af_seeds = "0" if args.quick else "0 and 1"
    lim_txt = " and ".join(f"{x:g} s" for x in limits)
    cmd = ".venv/bin/python benchmarks/bench_airspace.py" + (" --quick" if args.quick else "")
    lines = [
        "## No-fly zones and the fence: the time limit at scale, the price of the zones", "",
        f"Command: `{cmd}` ({total / 60:.0f} min in all), {date}, on {machine()}. Load "
        f"average (1 min) {load0[0]:.2f} at the start, {load1[0]:.2f} after the scale runs, "
        f"{load2[0]:.2f} at the end" + (
            " — **the machine was shared with other work (load above 1.5)**, so the wall "
            "times include waiting for a core; compare within a table." if busy else "."),
        "The numba kernels were compiled before any timing (`dronemule warmup`, "
        f"{warm:.0f} s).", "",
        "### Scale: 50 zones, 2,000 vertices, 1,000 sensors", "",
        "`make_zones(50, 2000, 5.0, fence=True, seed=s)` of `benchmarks/zones_router.py` "
        "(circles and rectangles 100 m - 9 km across over 30 km x 30 km, a notched fence), "
        f"{N_SENSORS:,} sensors uniform in the free space and reachable from the start, "
        f"ranges {RANGE_M:g} m, a closed tour; instance seeds {', '.join(map(str, seeds))}, "
        f"time limits {lim_txt}, plan seed = instance seed. Each call is timed from before "
        "the deployment and the zones' router are built to the plan, against "
        "`run_budget(limit, None, 1000, t0)` (the CLI's clock): `plan_mission` (one flight, "
        "`battery_j=1e12`, buffer = margin = 5 m) with `ideal_upload` and with the upload "
        "schedule, and `solve(problem, \"best\")`; `open` is the same call with "
        "`problem.with_zones(None)`. Ratios are zones / open (same seed and limit); "
        "`worst` is the largest over seeds (the smallest for rounds). Routing seconds and "
        "rounds are `parameters[\"routing\"]` of the plan kept (for the schedule, of its "
        "candidate). `shapely check s`: `Mission.verify` / `leg_conflicts` afterwards "
        "(outside the clock; every plan passed).", "",
        *[f"- {x}" for x in info], "", *scale_lines, "",
        "### The airfield example (command line)", "",
        "40 probes, 6 zones, a fence, 2 bases. Command (seeds " + af_seeds + ", limits "
        f"{lim_txt}; the wall time is the whole process, as `time` would show it):", "",
        "```",
        "dronemule plan " + " ".join(AIRFIELD) + " [--no-fly examples/airfield-no-fly.geojson"
        " --fence examples/airfield-fence.geojson] [--battery-j 2e6] --time-limit L --seed S "
        "--quiet --output OUT",
        "```", "",
        "Length and energy are the totals of all sorties, makespan the mission's end "
        "(one UAV); `max` is the largest over seeds.", "",
        *af_lines, ""]
    text = "\n".join(lines)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
