"""``dronemule replan``: what is left of a mission cut short, checked from the old plan alone.

The collected sensors are recomputed here from the old plan.json (the flown sorties' schedules;
for the reached waypoint, the arrival time rebuilt from the sortie's path, holds and speed,
against each window's end on its own clock), and the new plan must cover exactly the others,
each in one sortie, every window in range (the checker of tests/test_sortie_robust.py).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from checks import flight_clock
from test_sortie_robust import check

from dronemule.cli import main

ROOT = Path(__file__).resolve().parents[1]
SENSORS = ROOT / "examples" / "sensors.csv"
PLAN = ["--range", 2000, "--start", "5000,5000", "--bases", "5000,5000;15000,15000",
        "--uavs", 2, "--seed", 1]


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def old(tmp_path_factory):
    out = tmp_path_factory.mktemp("old")
    assert main([str(a) for a in ["plan", SENSORS, *PLAN, "--max-iterations", 30, "-q",
                                  "--output", out]]) == 0
    return out / "plan.json"


def expected_left(doc, flown, reached):
    """The sensors not collected, from the old plan alone."""
    done = set()
    by = {f"u{s['uav']}s{s['index']}": s for s in doc["sorties"]}
    for name in flown:
        done |= {w["id"] for w in by[name]["schedule"]}
    for name, k in reached:
        s = by[name]
        arr, _ = flight_clock(s["path"], s["holds_s"], doc["speed_mps"])
        done |= {w["id"] for w in s["schedule"] if w["t_end_s"] - s["t_takeoff_s"] <= arr[k]}
    return [x["id"] for x in doc["sensors"] if x["id"] not in done]


def test_replan_covers_exactly_what_is_left(old, tmp_path, capsys):
    doc = json.loads(old.read_text())
    assert len(doc["sorties"]) >= 3
    second = sorted(by for by in {f"u{s['uav']}s{s['index']}" for s in doc["sorties"]}
                    if by.startswith("u2"))[0]
    out = tmp_path / "new"
    code, _, err = run(["replan", old, "--flown", "u1s1", "--reached", f"{second}:3",
                        "--max-iterations", 20, "-q", "--output", out], capsys)
    assert code == 0, err
    new = json.loads((out / "plan.json").read_text())
    left = expected_left(doc, ["u1s1"], [(second, 3)])
    assert 0 < len(left) < len(doc["sensors"])
    assert [s["id"] for s in new["sensors"]] == left
    assert f"{len(doc['sensors']) - len(left)} of {len(doc['sensors'])} sensors collected" in err
    cont = new["parameters"]["continues"]
    assert cont["plan_sha256"] == hashlib.sha256(old.read_bytes()).hexdigest()
    assert sorted(cont["collected"] + cont["left"]) == sorted(s["id"] for s in doc["sensors"])
    centers = {s["id"]: (s["x"], s["y"]) for s in new["sensors"]}
    if new.get("sorties"):
        check(new, centers, 2000.0, new["budget_j"])
    assert new["parameters"]["options"]["uavs"] == 2     # the old plan's options


def test_replan_from_python_equals_the_command_line(old, tmp_path, capsys):
    from dronemule import MaxIterations, load_deployment
    from dronemule.mission.replan import replan

    out = tmp_path / "cli"
    code, _, err = run(["replan", old, "--flown", "u1s1", "--max-iterations", 15, "-q",
                        "--output", out], capsys)
    assert code == 0, err
    cli = json.loads((out / "plan.json").read_text())
    dep = load_deployment(SENSORS, range_m=2000, start=(5000, 5000))
    m = replan(json.loads(old.read_text()), dep, flown=["u1s1"], stop=MaxIterations(15))
    assert [s["id"] for s in m.to_dict()["sensors"]] == [s["id"] for s in cli["sensors"]]
    assert m.to_dict().get("sorties") == cli.get("sorties")


def test_everything_collected_is_an_empty_mission(old, tmp_path, capsys):
    doc = json.loads(old.read_text())
    ids = tmp_path / "ids.txt"
    ids.write_text("\n".join(s["id"] for s in doc["sensors"]) + "\n")
    out = tmp_path / "none"
    code, _, err = run(["replan", old, "--collected", ids, "-q", "--output", out], capsys)
    assert code == 0, err
    assert "nothing is left" in err
    new = json.loads((out / "plan.json").read_text())
    assert new["sensors"] == [] and not new.get("sorties")


@pytest.mark.parametrize("bad, word", [(["--flown", "u9s9"], "u9s9"),
                                       (["--reached", "u1s1:999"], "999"),
                                       (["--reached", "u1s1"], "u1s1")])
def test_bad_sorties_and_waypoints_are_refused(old, tmp_path, capsys, bad, word):
    code, _, err = run(["replan", old, *bad, "--output", tmp_path / "o"], capsys)
    assert code == 2 and word in err and err.startswith("error:")
    assert not (tmp_path / "o").exists()


def test_unknown_collected_ids_are_refused(old, tmp_path, capsys):
    first = json.loads(old.read_text())["sensors"][0]["id"]
    ids = tmp_path / "ids.txt"
    ids.write_text(f"{first}\nnot-a-sensor\n")
    code, _, err = run(["replan", old, "--collected", ids, "--output", tmp_path / "o"],
                       capsys)
    assert code == 2 and "not-a-sensor" in err


def test_overrides_change_the_options(old, tmp_path, capsys):
    out = tmp_path / "one"
    code, _, err = run(["replan", old, "--flown", "u1s1", "--uavs", 1, "--max-iterations",
                        10, "-q", "--output", out], capsys)
    assert code == 0, err
    new = json.loads((out / "plan.json").read_text())
    assert new["parameters"]["options"]["uavs"] == 1
    assert np.all([s["uav"] == 1 for s in new.get("sorties", [])])
