"""Sorties that never refuse a feasible mission, and an objective that never loses.

The operator's first pattern (40 metric sensors in 20 x 20 km, range 2 km, from (0, 10 km) to
(20 km, 10 km), the default battery) must plan for every search seed; the least-makespan
objective has the least-energy plan among its candidates; a sensor that no sortie can reach
is refused with what would make it reachable. Every sortie is checked from plan.json alone:
each sensor in exactly one sortie's schedule, each window inside its sortie and in range
throughout (re-simulated), the sortie within the budget by its own recomputed energy.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from checks import flight_clock, position

from dronemule.cli import main

ROOT = Path(__file__).resolve().parents[1]
C_J_PER_M = 213_444.0 / 30_000.0        # the default linear UAV model (c0 = 0)
P_HOVER = 168.48                        # its hover power P(0) (W)


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def check(doc, centers, rho, budget):
    v = doc["speed_mps"]
    seen = []
    for s in doc["sorties"]:
        path, holds = np.asarray(s["path"], float), np.asarray(s["holds_s"], float)
        energy = C_J_PER_M * float(np.hypot(*np.diff(path, axis=0).T).sum()) + \
            P_HOVER * float(holds.sum())
        assert energy <= budget * (1 + 1e-6)
        arr, dep = flight_clock(path, holds, v)
        for w in s["schedule"]:
            a, b = w["t_start_s"] - s["t_takeoff_s"], w["t_end_s"] - s["t_takeoff_s"]
            assert -1e-9 <= a <= b <= dep[-1] + 1e-9
            c = centers[w["id"]]
            far = max(math.dist(position(t, path, arr, dep), c) for t in np.linspace(a, b, 25))
            assert far <= rho * (1 + 1e-9)
            seen.append(w["id"])
    assert sorted(seen) == sorted(centers)


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_the_first_pattern_plans_for_every_seed(tmp_path, capsys, seed):
    f = ROOT / "examples" / "sensors.csv"
    out = tmp_path / "o"
    code, _, err = run(["plan", f, "--range", 2000, "--start", "0,10000", "--end",
                        "20000,10000", "--seed", seed, "--max-iterations", 20, "-q",
                        "--output", out], capsys)
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    centers = {s["id"]: (s["x"], s["y"]) for s in doc["sensors"]}
    assert len(doc["sorties"]) >= 2 and len(centers) == 40
    check(doc, centers, 2000.0, doc["budget_j"])


def test_objective_time_never_has_a_longer_makespan(tmp_path, capsys):
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 20_000, (60, 2))
    f = tmp_path / "s.csv"
    f.write_text("id,x,y\n" + "".join(f"s{i},{x:.1f},{y:.1f}\n" for i, (x, y) in
                                      enumerate(pts)))
    common = ["plan", f, "--range", 1500, "--start", "10000,10000", "--bases",
              "0,0;20000,0;0,20000;20000,20000", "--uavs", 2, "--max-iterations", 15, "-q"]
    for seed in (0, 1):
        span = {}
        for obj in ("energy", "time"):
            out = tmp_path / f"{obj}{seed}"
            code, _, err = run(common + ["--seed", seed, "--objective", obj, "--output", out],
                               capsys)
            assert code == 0, err
            span[obj] = json.loads((out / "plan.json").read_text())["makespan_s"]
        assert span["time"] <= span["energy"] + 1e-9, (seed, span)


def test_an_unreachable_sensor_says_what_would_reach_it(tmp_path, capsys):
    f = tmp_path / "s.csv"
    f.write_text("id,x,y\na,1000,1000\nfar,40000,0\n")
    code, _, err = run(["plan", f, "--range", 500, "--start", "0,0", "--max-iterations", 5,
                        "--output", tmp_path / "o"], capsys)
    assert code == 3 and "far" in err
    assert "base" in err and ("battery" in err or "reserve" in err)
    assert not (tmp_path / "o").exists()
