"""The command line: outputs, their fields, and one-line errors with exit codes 2 and 3."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from checks import polyline_length, reaches_all

from dronemule.cli import main


def write_csv(path: Path, rows, header="id,x,y") -> Path:
    path.write_text(header + "\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
    return path


@pytest.fixture
def sensors(tmp_path):
    rng = np.random.default_rng(4)
    rows = [(f"n{i}", *np.round(rng.uniform(0, 5000, 2), 3)) for i in range(9)]
    return write_csv(tmp_path / "s.csv", rows)


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def check_plan(doc, radius_of):
    path = np.asarray(doc["path"])
    assert path[0].tolist() == doc["start"] and path[-1].tolist() == doc["end"]
    centers = np.array([[s["x"], s["y"]] for s in doc["sensors"]])
    radii = np.array([radius_of(s) for s in doc["sensors"]])
    assert reaches_all(path, centers, radii).all()
    assert doc["length_m"] == pytest.approx(polyline_length(path), rel=1e-12)
    for s in doc["sensors"]:
        k = s["segment"]
        a, b = path[k], path[k + 1]
        q = np.asarray(s["served_at"])
        # served_at lies on segment k, within range, and no earlier segment is within range
        assert np.hypot(*(q - [s["x"], s["y"]])) <= radius_of(s) * (1 + 1e-7) + 1e-9
        assert abs(np.hypot(*(q - a)) + np.hypot(*(q - b)) - np.hypot(*(b - a))) < 1e-6
        if k > 0:
            assert not reaches_all(path[: k + 1], centers[[0]] * 0 + [s["x"], s["y"]],
                                   [radius_of(s) * (1 - 1e-6)])[0]


@pytest.mark.parametrize("method", ["paper", "exact", "best"])
def test_plan_writes_json_and_png(tmp_path, sensors, capsys, method):
    out = tmp_path / "out"
    code, stdout, err = run(["plan", sensors, "--range", 400, "--start", "0,2500",
                             "--end", "5000,2500", "--method", method, "--max-iterations", 100,
                             "--output", out, "-q"], capsys)
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    assert doc["method"] == method and doc["closed"] is False
    assert (out / "plan.png").stat().st_size > 1000
    check_plan(doc, lambda s: s["range_m"])
    assert doc["parameters"]["method"] == method
    assert {"id", "x", "y", "range_m", "segment", "served_at"} <= set(doc["sensors"][0])


def test_plan_closed_and_per_sensor_range(tmp_path, capsys):
    rows = [("a", 0, 1000, 50), ("b", 1000, 1000, 300), ("c", 1000, 0, 0)]
    f = write_csv(tmp_path / "r.csv", rows, "id,x,y,range_m")
    out = tmp_path / "o"
    code, _, err = run(["plan", f, "--start", "0,0", "--closed", "--method", "exact",
                        "--margin", "0", "--output", out], capsys)   # a 0 m range: no margin
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    assert doc["closed"] and doc["path"][0] == doc["path"][-1] == [0.0, 0.0]
    assert [s["range_m"] for s in doc["sensors"]] == [50, 300, 0]
    check_plan(doc, lambda s: s["range_m"])


def test_plan_altitude(tmp_path, sensors, capsys):
    out = tmp_path / "o"
    code, _, err = run(["plan", sensors, "--range", 400, "--altitude", 120, "--start",
                        "0,0", "--end", "5000,0", "--method", "exact", "--output", out], capsys)
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    check_plan(doc, lambda s: np.sqrt(s["range_m"] ** 2 - 120 ** 2))


def test_cetsp_command(tmp_path, capsys):
    f = tmp_path / "tiny.cetsp"
    rng = np.random.default_rng(2)
    lines = [f"{x:.3f} {y:.3f} 0 {r:.2f} 1" for (x, y), r in
             zip(rng.uniform(0, 100, (12, 2)), rng.uniform(2, 8, 12))]
    f.write_text("\r\n".join(lines + ["//Depot: 50, 50, 0", "//comment"]) + "\r\n")
    out = tmp_path / "t.json"
    code, _, err = run(["cetsp", f, "--time-limit", 2, "--seed", 3, "--output", out, "-q"],
                       capsys)
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert set(doc) >= {"instance", "length", "tour", "seconds"}
    tour = np.asarray(doc["tour"])
    assert tour[0].tolist() == [50.0, 50.0] and not np.allclose(tour[-1], tour[0])
    closed = np.vstack([tour, tour[:1]])
    data = np.array([[float(v) for v in ln.split()[:4]] for ln in lines])
    assert reaches_all(closed, data[:, :2], data[:, 3]).all()
    assert doc["length"] == pytest.approx(polyline_length(closed), rel=1e-12)
    assert doc["seconds"] <= 2 * 1.1


def test_demo(tmp_path, capsys):
    code, out, err = run(["demo", "--output", tmp_path / "d", "--time-limit", 1], capsys)
    assert code == 0, err
    assert "paper" in out and "best" in out
    doc = json.loads((tmp_path / "d" / "plan.json").read_text())
    check_plan(doc, lambda s: s["range_m"])


BAD_CASES = [
    ("", "empty"),
    ("id,x\na,1\n", "id,x,y"),
    ("id,x,y\na,1,zz\n", "row 1"),
    ("id,x,y\na,1,2\nb,nan,2\n", "row 2"),
    ("id,x,y\na,1,2\nb,inf,2\n", "finite"),
    ("id,x,y,range_m\na,1,2,-5\n", "range_m"),
    ("id,x,y\na,1,2\na,3,4\n", "duplicate"),
    ("id,x,y\na,1,2,3\n", "fields"),
    ("\xff\xfe\x00garbage", ""),
]


@pytest.mark.parametrize("text,needle", BAD_CASES)
def test_bad_csv_one_error_line_exit_2(tmp_path, capsys, text, needle):
    f = tmp_path / "bad.csv"
    f.write_bytes(text.encode("latin-1"))
    out = tmp_path / "out"
    code, _, err = run(["plan", f, "--range", 10, "--start", "0,0", "--end", "1,1",
                        "--output", out], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:")
    assert "bad.csv" in lines[0] or text == ""
    assert needle in lines[0]
    assert not out.exists()


@pytest.mark.parametrize("extra,needle", [
    (["--start", "0;0"], "--start"), (["--start", "a,b"], "--start"),
    (["--start", "nan,0"], "finite"), (["--range", "-1", "--start", "0,0"], "--range"),
    (["--start", "0,0", "--altitude", "500"], "altitude"),
    (["--start", "0,0", "--method", "nope"], "method"),
    (["--start", "0,0", "--time-limit", "0"], "time-limit"),
    (["--start", "0,0", "--export", "kml"], "geographic"),
])
def test_bad_options_exit_2(tmp_path, sensors, capsys, extra, needle):
    argv = ["plan", sensors, "--output", tmp_path / "o"]
    if "--range" not in extra:
        argv += ["--range", "100"]
    code, _, err = run(argv + extra, capsys)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and needle in lines[0]
    assert not (tmp_path / "o" / "plan.json").exists()


def test_missing_file_and_no_range(tmp_path, sensors, capsys):
    code, _, err = run(["plan", tmp_path / "nope.csv", "--range", 1, "--start", "0,0",
                        "--output", tmp_path / "o"], capsys)
    assert code == 2 and err.startswith("error:") and "nope.csv" in err
    code, _, err = run(["plan", sensors, "--start", "0,0", "--output", tmp_path / "o"], capsys)
    assert code == 2 and "no range" in err and "row 1" in err


def test_optimize_range_interior_and_infeasible(tmp_path, capsys):
    rng = np.random.default_rng(7)
    rows = [(f"s{i}", *np.round(rng.uniform(0, 20000, 2), 3)) for i in range(6)]
    f = write_csv(tmp_path / "d.csv", rows)
    out = tmp_path / "r"
    code, stdout, err = run(["optimize-range", f, "--start", "0,10000", "--end", "20000,10000",
                             "--method", "exact", "--grid", 17, "--output", out], capsys)
    assert code == 0, err
    doc = json.loads((out / "range.json").read_text())
    assert doc["r_uav_min_m"] < doc["r_star_m"] < doc["r_s_max_m"]
    import csv as _csv

    rows = list(_csv.DictReader((out / "range_curve.csv").open()))
    d = [float(r["distance_m"]) for r in rows]
    assert all(b <= a + 1e-9 for a, b in zip(d, d[1:]))
    for name in ("range.png", "plan.json", "plan.png"):
        assert (out / name).exists()
    plan = json.loads((out / "plan.json").read_text())
    check_plan(plan, lambda s: s["range_m"])
    assert plan["sensors"][0]["range_m"] == pytest.approx(doc["r_star_m"])
    code, _, err = run(["optimize-range", f, "--start", "0,10000", "--end", "20000,10000",
                        "--method", "exact", "--grid", 9, "--snr-db", 30,
                        "--output", tmp_path / "r2"], capsys)
    assert code == 3
    lines = err.strip().splitlines()
    assert lines[-1].startswith("error:") and "r_s*" in lines[-1] and "r_uav*" in lines[-1]


def test_console_script_no_traceback(tmp_path):
    exe = Path(sys.executable).with_name("dronemule")
    f = tmp_path / "x.csv"
    f.write_text("id,x,y\n1,2\n")
    p = subprocess.run([str(exe), "plan", str(f), "--range", "1", "--start", "0,0",
                        "--output", str(tmp_path / "o")], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 2
    assert p.stderr.startswith("error:") and "Traceback" not in p.stderr
    p = subprocess.run([str(exe), "plan"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and p.stderr.startswith("error:")


def test_ensure_a1_gives_every_sensor_its_upload_distance(tmp_path, capsys):
    rng = np.random.default_rng(7)
    rows = [(f"s{i}", *np.round(rng.uniform(0, 20000, 2), 3)) for i in range(8)]
    f = write_csv(tmp_path / "d.csv", rows)
    # the paper's model (assumption A1 and its check): --ideal-upload
    base = ["plan", f, "--range", 2000, "--start", "0,10000", "--end", "20000,10000",
            "--method", "exact", "--ideal-upload",
            "--battery-j", "1e9"]   # one flight (sorties: tests/test_sorties_cli.py)
    code, _, err = run(base + ["--output", tmp_path / "a"], capsys)
    plain = json.loads((tmp_path / "a" / "plan.json").read_text())
    assert code == 0 and plain["a1_flagged"] > 0 and "A1" in err
    code, _, err = run(base + ["--ensure-a1", "--output", tmp_path / "b"], capsys)
    doc = json.loads((tmp_path / "b" / "plan.json").read_text())
    assert code == 0 and doc["a1_flagged"] == 0 and "A1" not in err
    check_plan(doc, lambda s: s["range_m"])
    # recompute the in-range length of each sensor independently (dense sampling)
    path = np.asarray(doc["path"])
    t = np.linspace(0, 1, 20001)[:, None]
    for s in doc["sensors"]:
        inside = 0.0
        for a, b in zip(path[:-1], path[1:]):
            pts = a + t * (b - a)
            d = np.hypot(pts[:, 0] - s["x"], pts[:, 1] - s["y"])
            inside += np.count_nonzero(d <= s["range_m"]) / len(t) * np.hypot(*(b - a))
        assert inside >= s["a1"]["needed_m"] * 0.97
    assert doc["length_m"] >= plain["length_m"] - 1e-6


@pytest.mark.timeout(180)
def test_ctrl_c_keeps_the_best_plan(tmp_path):
    """SIGINT during the search: the best plan so far is written, marked interrupted, exit
    130 (128 + SIGINT), a warning line."""
    import signal
    import time as _time

    rng = np.random.default_rng(11)
    rows = [(f"s{i}", *np.round(rng.uniform(0, 20000, 2), 3)) for i in range(60)]
    f = write_csv(tmp_path / "d.csv", rows)
    out = tmp_path / "o"
    exe = Path(sys.executable).with_name("dronemule")
    p = subprocess.Popen([str(exe), "plan", str(f), "--range", "700", "--start", "0,10000",
                          "--time-limit", "120", "--output", str(out),
                          "--battery-j", "1e9"],   # one flight (sorties: test_sorties_cli)
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = _time.monotonic() + 90
    line = ""
    while _time.monotonic() < deadline:  # wait for the first current-best line
        line = p.stderr.readline()
        if "best" in line:
            break
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    doc = json.loads((out / "plan.json").read_text())
    assert doc["stats"]["interrupted"] is True and doc["interrupted"] is True
    check_plan(doc, lambda s: s["range_m"])


def test_cetsp_refuses_a_time_limit_its_setup_cannot_hold(tmp_path, capsys):
    # 60,000 disks cannot be set up (order + exact points) in 2 s: reported, not overrun
    f = tmp_path / "big.cetsp"
    rng = np.random.default_rng(5)
    xy = rng.uniform(0, 1e5, (60_000, 2))
    f.write_text("//Depot: 0, 0, 0\n" + "\n".join(f"{x:.2f} {y:.2f} 0 50 1" for x, y in xy) + "\n")
    out = tmp_path / "t.json"
    code, _, err = run(["cetsp", f, "--time-limit", 2, "--output", out, "-q"], capsys)
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and "time" in lines[0]
    assert "60,000" in lines[0]
    assert not out.exists()
