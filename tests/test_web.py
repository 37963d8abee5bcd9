"""``dronemule serve``: the JSON API (Starlette's TestClient) and the page in a real headless
Chromium against a server started as ``dronemule serve --port 0`` in a child process.

Plans are checked without the code under test: exports with the export tests' readers
(MAVSDK's and pymavlink's), coverage with shapely (tests/checks.py) and pyproj's geodesics.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from browser import chromium, console_errors, overlay_paths, require_browser, wait_for
from checks import reaches_all
from dronemule.cli import main
from dronemule.errors import InputError

pytestmark = pytest.mark.timeout(300)
XSS = "<img src=x onerror=alert(1)>"
CLI = "import sys; from dronemule.cli import main; sys.exit(main())"
GEO = dict(range="600", altitude="60", start="-38.15,144.30", end="-38.10,144.42")


def _csv(path: Path, rows, header="id,x,y") -> Path:
    path.write_text(header + "\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
    return path


def _metric(path: Path, n=8, seed=1, span=8000.0) -> Path:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, span, (n, 2))
    return _csv(path, [(f"m{i}", f"{x:.1f}", f"{y:.1f}") for i, (x, y) in enumerate(pts)])


def _cli_error(argv, capsys) -> str:
    code = main([str(a) for a in argv])
    _, err = capsys.readouterr()
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    return lines[0]


# --------------------------------------------------------------------------- API


@pytest.fixture()
def client():
    from starlette.testclient import TestClient

    from dronemule.web.app import create_app

    with TestClient(create_app(jobs=1, max_upload_mb=0.05, allowed_hosts=None)) as c:
        yield c


def _post(c, base, path: Path, name=None, **fields):
    with open(path, "rb") as fh:
        return c.post(base, files={"sensors": (name or path.name, fh.read())},
                      data={k: str(v) for k, v in fields.items()})


def _wait(c, url, statuses=("done", "failed", "stopped"), timeout=120):
    def ended():
        r = c.get(url)
        return r if r.json()["status"] in statuses else None

    return wait_for(ended, timeout, f"{url} to end", step=0.2)


def test_api_plan_same_files_as_cli(client, tmp_path, capsys):
    f = _metric(tmp_path / "m.csv")
    args = dict(range=900, start="0,0", end="8000,8000", method="exact")
    r = _post(client, "/api/plans", f, **args)
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    body = _wait(client, f"/api/plans/{jid}").json()
    assert body["status"] == "done", body
    assert body["files"] == ["plan.json", "plan.png", "plan.html"]  # metric: no exports
    doc = body["plan"]
    # the same plan as the command line with the same options
    out = tmp_path / "cli"
    assert main(["plan", str(f), "--range", "900", "--start", "0,0", "--end", "8000,8000",
                 "--method", "exact", "--output", str(out)]) == 0
    capsys.readouterr()
    cli = json.loads((out / "plan.json").read_text())
    assert doc["path"] == cli["path"] and doc["order"] == cli["order"]
    assert [s["segment"] for s in doc["sensors"]] == [s["segment"] for s in cli["sensors"]]
    got = client.get(f"/api/plans/{jid}/files/plan.json")
    assert got.status_code == 200 and json.loads(got.content) == doc
    assert "attachment" in got.headers["content-disposition"]
    html = client.get(f"/api/plans/{jid}/files/plan.html")
    assert html.status_code == 200 and b"plan-data" in html.content
    centers = [(s["x"], s["y"]) for s in doc["sensors"]]
    assert reaches_all(doc["path"], centers, [900.0] * len(centers)).all()
    # names outside the fixed list, and listed names not written for this plan: 404
    for name in ("plan.plan", "plan.txt", "sensors.csv", "..%2Fsensors.csv", "out",
                 "%2Fetc%2Fpasswd", "plan.json%00"):
        assert client.get(f"/api/plans/{jid}/files/{name}").status_code == 404, name
    assert client.get(f"/api/ranges/{jid}").status_code == 404  # a plan is not a range job


def test_api_bad_input_400_with_the_cli_error(client, tmp_path, capsys):
    bad = _csv(tmp_path / "bad.csv", [("a", "1", "2"), ("b", "x", "3")])
    r = _post(client, "/api/plans", bad, range=100, start="0,0")
    assert r.status_code == 400
    cli = _cli_error(["plan", bad, "--range", 100, "--start", "0,0", "--output",
                      tmp_path / "o"], capsys)
    assert "error: " + r.json()["error"] == cli.replace(str(bad), "bad.csv")
    good = _metric(tmp_path / "g.csv")
    for fields, argv in (({"range": "abc", "start": "0,0"}, ["--range", "abc", "--start", "0,0"]),
                         ({"range": "100", "start": "0"}, ["--range", "100", "--start", "0"]),
                         ({"range": "100", "start": "0,0", "method": "magic"},
                          ["--range", "100", "--start", "0,0", "--method", "magic"]),
                         ({"range": "100", "start": "0,0", "time_limit": "-1"},
                          ["--range", "100", "--start", "0,0", "--time-limit", "-1"])):
        r = _post(client, "/api/plans", good, **fields)
        assert r.status_code == 400, fields
        cli = _cli_error(["plan", good, *argv, "--output", tmp_path / "o"], capsys)
        assert "error: " + r.json()["error"] == cli.replace(str(good), "g.csv"), fields
    for fields in ({"nonsense": "1"}, {"output": "/tmp/x"}, {"scenario": "/etc/passwd"},
                   {"closed": "maybe"}):
        r = _post(client, "/api/plans", good, range=100, start="0,0", **fields)
        assert r.status_code == 400 and r.json()["error"], fields
    r = _post(client, "/api/plans", good, name="g.exe", range=100, start="0,0")
    assert r.status_code == 400 and "unknown file type '.exe'" in r.json()["error"]
    assert client.post("/api/plans", data={"range": "100"}).status_code == 400  # no file
    assert client.get("/api/options").status_code == 200  # still serving


def test_api_413_404_and_origin(client, tmp_path):
    big = _metric(tmp_path / "big.csv", n=3000)  # about 50 kB over the 0.05 MB limit
    assert big.stat().st_size > 0.05 * 2 ** 20
    r = _post(client, "/api/plans", big, range=100, start="0,0")
    assert r.status_code == 413 and "limit" in r.json()["error"]
    for url in ("/api/plans/nope", "/api/plans/0123456789abcdef", "/api/ranges/nope",
                "/api/plans/nope/files/plan.json", "/static/app.py", "/static/..%2Fapp.py"):
        assert client.get(url).status_code == 404, url
    assert client.post("/api/plans/nope/stop").status_code == 404
    small = _metric(tmp_path / "s.csv")
    with open(small, "rb") as fh:
        r = client.post("/api/plans", files={"sensors": ("s.csv", fh.read())},
                        data={"range": "900", "start": "0,0"},
                        headers={"origin": "http://evil.example"})
    assert r.status_code == 403


def test_api_loopback_only_host_header(tmp_path):
    from starlette.testclient import TestClient

    from dronemule.web.app import create_app

    with TestClient(create_app(), base_url="http://127.0.0.1:8765") as c:
        assert c.get("/api/options").status_code == 200
        assert c.get("/api/options", headers={"host": "attacker.example"}).status_code == 400
        for host in ("localhost:8765", "[::1]:8765", "127.0.0.1"):
            assert c.get("/api/options", headers={"host": host}).status_code == 200, host
        for host in ("127.0.0.1.evil.example", "evil.example:8765", "[::2]:1", ""):
            assert c.get("/api/options", headers={"host": host}).status_code == 400, host


def test_serve_options_checked(capsys):
    from dronemule.cli.serve import is_loopback

    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.5")
    for argv in (["--port", "70000"], ["--jobs", "0"], ["--max-upload-mb", "-1"],
                 ["--max-queued", "0"], ["--max-stored-mb", "0"],
                 ["--max-stored-mb", "10", "--max-upload-mb", "20"]):
        assert main(["serve", *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: "), err


def test_api_crashed_worker_is_failed_and_server_keeps_serving(client, tmp_path, monkeypatch):
    """A planner child killed by SIGKILL, or ending with an unexpected exit code: its job is
    failed with a message, answered with 200 (the status request itself did not fail)."""
    from dronemule.web import jobs

    f = _metric(tmp_path / "m.csv")
    monkeypatch.setattr(jobs, "WORKER",
                        ("-c", "import os, signal; os.kill(os.getpid(), signal.SIGKILL)"))
    jid = _post(client, "/api/plans", f, range=900, start="0,0").json()["id"]
    r = _wait(client, f"/api/plans/{jid}")
    assert r.status_code == 200
    assert r.json()["status"] == "failed" and "crashed" in r.json()["error"]
    assert "SIGKILL" in r.json()["error"] and r.json()["crashed"] is True
    monkeypatch.setattr(jobs, "WORKER", ("-c", "import sys; print('boom', file=sys.stderr); "
                                               "sys.exit(7)"))
    jid = _post(client, "/api/plans", f, range=900, start="0,0").json()["id"]
    r = _wait(client, f"/api/plans/{jid}")
    assert r.status_code == 200 and r.json()["status"] == "failed", r.json()
    assert "exit code 7" in r.json()["error"] and "boom" in r.json()["error"]
    monkeypatch.undo()
    jid = _post(client, "/api/plans", f, range=900, start="0,0", method="exact").json()["id"]
    r = _wait(client, f"/api/plans/{jid}")
    assert r.status_code == 200 and r.json()["status"] == "done"


def test_api_queue_and_stop_before_start(client, tmp_path):
    f = _metric(tmp_path / "m.csv", n=40, span=20000)
    # battery_j: one flight (sorties: tests/test_sorties_cli.py)
    first = _post(client, "/api/plans", f, range=900, start="0,0", time_limit=60,
                  battery_j=1e9).json()["id"]
    second = _post(client, "/api/plans", f, range=900, start="0,0", method="exact").json()["id"]
    wait_for(lambda: client.get(f"/api/plans/{first}").json()["status"] == "running", 60,
             "the first job to run")
    assert client.get(f"/api/plans/{second}").json()["status"] == "queued"  # --jobs 1
    assert client.post(f"/api/plans/{second}/stop").status_code == 200
    assert client.get(f"/api/plans/{second}").json()["status"] == "stopped"
    wait_for(lambda: client.get(f"/api/plans/{first}").json()["progress"], 60, "progress")
    client.post(f"/api/plans/{first}/stop")
    body = _wait(client, f"/api/plans/{first}").json()
    assert body["status"] == "stopped" and body["plan"]["stats"]["interrupted"] is True
    s = client.get(f"/api/plans/{second}").json()
    assert s["status"] == "stopped" and s["plan"] is None and s["files"] == []


def test_api_queue_bound_is_503_with_retry_after_and_nothing_stored(tmp_path):
    """--max-queued: a post beyond the queued + running jobs is 503 with Retry-After and a
    JSON error, and no folder is made for it; once a job ends there is room again."""
    from starlette.testclient import TestClient

    from dronemule.web.app import create_app

    f = _metric(tmp_path / "m.csv", n=40, span=20000)
    with TestClient(create_app(jobs=1, max_queued=2, allowed_hosts=None)) as c:
        root = c.app.state.root
        long = _post(c, "/api/plans", f, range=900, start="0,0", time_limit=60,
                     battery_j=1e9)
        quick = _post(c, "/api/plans", f, range=900, start="0,0", method="exact",
                     battery_j=1e9)
        assert long.status_code == 202 and quick.status_code == 202
        for _ in range(3):
            r = _post(c, "/api/plans", f, range=900, start="0,0", method="exact",
                     battery_j=1e9)
            assert r.status_code == 503, r.text
            assert 1 <= int(r.headers["retry-after"]) <= 60
            assert "--max-queued" in r.json()["error"]
        r = _post(c, "/api/ranges", f, start="0,0", method="exact", grid=5)
        assert r.status_code == 503 and "retry-after" in r.headers
        assert len(list(root.iterdir())) == 2          # the refused uploads were not stored
        c.post(f"/api/plans/{long.json()['id']}/stop")
        body = _wait(c, f"/api/plans/{quick.json()['id']}").json()
        assert body["status"] == "done", body
        r = _post(c, "/api/plans", f, range=900, start="0,0", method="exact",
                     battery_j=1e9)
        assert r.status_code == 202, r.text
        assert _wait(c, f"/api/plans/{r.json()['id']}").json()["status"] == "done"


def test_api_stored_bound_evicts_ended_jobs_never_running_ones(tmp_path):
    """--max-stored-mb: an upload that only a running job's folder keeps from fitting is 503
    (the running job kept); once it has ended, its folder is evicted (oldest first, its id then
    404) to make room."""
    from starlette.testclient import TestClient

    from dronemule.web.app import create_app

    f = _metric(tmp_path / "m.csv", n=40, span=20000)
    size = f.stat().st_size
    with TestClient(create_app(jobs=2, max_stored_mb=1.5 * size / 2 ** 20,
                               allowed_hosts=None)) as c:
        first = _post(c, "/api/plans", f, range=900, start="0,0", time_limit=60,
                      battery_j=1e9).json()["id"]
        wait_for(lambda: c.get(f"/api/plans/{first}").json()["status"] == "running", 60,
                 "the first job to run")
        r = _post(c, "/api/plans", f, range=900, start="0,0", method="exact",
                  battery_j=1e9)
        assert r.status_code == 503 and "--max-stored-mb" in r.json()["error"], r.text
        assert int(r.headers["retry-after"]) >= 1
        assert c.get(f"/api/plans/{first}").json()["status"] == "running"
        assert len(list(c.app.state.root.iterdir())) == 1
        wait_for(lambda: c.get(f"/api/plans/{first}").json()["progress"], 60, "progress")
        c.post(f"/api/plans/{first}/stop")
        body = _wait(c, f"/api/plans/{first}").json()
        assert body["status"] == "stopped", body
        r = _post(c, "/api/plans", f, range=900, start="0,0", method="exact",
                     battery_j=1e9)
        assert r.status_code == 202, r.text
        assert c.get(f"/api/plans/{first}").status_code == 404      # evicted
        assert _wait(c, f"/api/plans/{r.json()['id']}").json()["status"] == "done"


def test_api_preview_and_range_job(client, tmp_path):
    f = _csv(tmp_path / "r.csv", [("a", 3000, 9000), ("b", 9000, 12000), ("c", 15000, 8000)])
    r = _post(client, "/api/preview", f)
    assert r.status_code == 200 and r.json()["n"] == 3 and not r.json()["geographic"]
    assert [s["pos"] for s in r.json()["map"]["sensors"]] == [[9000, 3000], [12000, 9000],
                                                              [8000, 15000]]
    r = _post(client, "/api/ranges", f, start="0,10000", end="20000,10000", method="exact",
              grid=9)
    assert r.status_code == 202, r.text
    body = _wait(client, f"/api/ranges/{r.json()['id']}").json()
    assert body["status"] == "done", body
    rng = body["range"]
    assert rng["r_uav_min_m"] <= rng["r_star_m"] <= rng["r_s_max_m"]
    feas = [c for c in rng["curve"] if c["feasible"] and c["cost_j"] is not None]
    assert feas and rng["cost_j"] <= min(c["cost_j"] for c in feas) + 1e-6 * rng["cost_j"]
    assert {"range.json", "range_curve.csv", "plan.json", "plan.html"} <= set(body["files"])
    doc = body["plan"]
    assert reaches_all(doc["path"], [(s["x"], s["y"]) for s in doc["sensors"]],
                       [rng["r_star_m"]] * 3).all()


def test_api_sorties_are_the_command_lines(client, tmp_path, capsys):
    """A metric deployment that needs sorties (the default scenario, a small battery), bases,
    two UAVs, a seed and an iteration budget: the web's plan.json has the sorties of
    ``dronemule plan`` with the same options, and names the upload, not the server's copy."""
    from test_sorties_cli import deployment

    f, _ = deployment(tmp_path, n=14, seed=3)
    opts = dict(range=300, start="4000,4000", bases="4000,4000;2000,6000", uavs=2, seed=1,
                max_iterations=40, battery_j=140_000)
    r = _post(client, "/api/plans", f, name="field.csv", **opts)
    assert r.status_code == 202, r.text
    url = f"/api/plans/{r.json()['id']}"
    body = _wait(client, url).json()
    assert body["status"] == "done", body
    got = client.get(f"{url}/files/plan.json")
    assert got.status_code == 200
    doc = json.loads(got.content)
    out = tmp_path / "cli"
    argv = ["plan", str(f), "--output", str(out), "-q"]
    for k, v in opts.items():
        argv += ["--" + k.replace("_", "-"), str(v)]
    assert main(argv) == 0
    capsys.readouterr()
    cli = json.loads((out / "plan.json").read_text())
    assert len(cli["sorties"]) >= 2 and doc["sorties"] == cli["sorties"]
    assert doc["makespan_s"] == cli["makespan_s"]
    assert doc["parameters"]["input"] == "field.csv"
    assert {k: v for k, v in doc["parameters"].items() if k != "input"} == \
        {k: v for k, v in cli["parameters"].items() if k != "input"}
    root = str(client.app.state.root)
    assert root not in got.text and root not in json.dumps(body)
    assert body["message"].startswith("best: ") and "; wrote plan.json" in body["message"]


def test_api_continue_plans_what_is_left(client, tmp_path):
    """Continue a plan with sorties, one sortie flown: a new plan job whose plan.json covers
    exactly the other sensors and records the collected ids; an unknown sortie is a 400
    naming it, an unknown job 404, a job that has not finished 409."""
    from test_sorties_cli import deployment

    f, _ = deployment(tmp_path, n=14, seed=3)
    opts = dict(range=300, start="4000,4000", bases="4000,4000;2000,6000", uavs=2, seed=1,
                max_iterations=40, battery_j=140_000)
    r = _post(client, "/api/plans", f, name="field.csv", **opts)
    assert r.status_code == 202, r.text
    old_id = r.json()["id"]
    old = _wait(client, f"/api/plans/{old_id}").json()
    assert old["status"] == "done", old
    doc = old["plan"]
    assert len(doc["sorties"]) >= 2
    first = doc["sorties"][0]
    name = f"u{first['uav']}s{first['index']}"
    flown = [str(w["id"]) for w in first["schedule"]]
    assert flown
    url = f"/api/plans/{old_id}/continue"
    r = client.post(url, data={"flown": name, "max_iterations": "20"})
    assert r.status_code == 202, r.text
    new = _wait(client, f"/api/plans/{r.json()['id']}").json()
    assert new["status"] == "done", new
    assert new["kind"] == "plan" and "plan.json" in new["files"] and new["map"]
    got = json.loads(client.get(f"/api/plans/{new['id']}/files/plan.json").content)
    assert got == new["plan"]
    old_ids = [str(s["id"]) for s in doc["sensors"]]
    assert [str(s["id"]) for s in got["sensors"]] == [i for i in old_ids if i not in flown]
    cont = got["parameters"]["continues"]
    assert sorted(cont["collected"]) == sorted(flown)
    assert got["parameters"]["input"] == "field.csv"
    assert str(client.app.state.root) not in json.dumps(new)
    # ids listed as collected (a textarea: one a line or comma separated) count as well
    extra = [i for i in old_ids if i not in flown][:2]
    r = client.post(url, data={"flown": name, "collected": f"{extra[0]}\n{extra[1]},",
                               "max_iterations": "20"})
    assert r.status_code == 202, r.text
    body = _wait(client, f"/api/plans/{r.json()['id']}").json()
    assert body["status"] == "done", body
    assert sorted(body["plan"]["parameters"]["continues"]["collected"]) == \
        sorted(flown + extra)
    # bad input: one error line before any job
    n_jobs = len(client.app.state.manager.jobs)
    r = client.post(url, data={"flown": f"{name},u9s9"})
    assert r.status_code == 400 and "u9s9" in r.json()["error"], r.text
    r = client.post(url, data={"reached": "u1s1:999"})
    assert r.status_code == 400 and "reached" in r.json()["error"], r.text
    r = client.post(url, data={"collected": "nosuch"})
    assert r.status_code == 400 and "nosuch" in r.json()["error"], r.text
    r = client.post(url, data={"uavs": "two"})
    assert r.status_code == 400 and "--uavs" in r.json()["error"], r.text
    r = client.post(url, data={"sensors": "/etc/passwd"})
    assert r.status_code == 400 and "sensors" in r.json()["error"], r.text
    assert len(client.app.state.manager.jobs) == n_jobs
    assert client.post("/api/plans/0123456789abcdef/continue",
                       data={"flown": name}).status_code == 404
    # a job still running is not continued
    big = _metric(tmp_path / "big.csv", n=40, span=20000)
    run = _post(client, "/api/plans", big, range=900, start="0,0", time_limit=60,
                battery_j=1e9).json()["id"]
    r = client.post(f"/api/plans/{run}/continue", data={"flown": "u1s1"})
    assert r.status_code == 409, r.text
    client.post(f"/api/plans/{run}/stop")
    _wait(client, f"/api/plans/{run}")


def test_api_no_solution_and_bad_bases_are_one_error_line(client, tmp_path):
    """A sensor that no sortie reaches fails the job with the planner's message (not a
    crash, no server path); bases that are not LAT,LON pairs of geographic input, or not a
    list of points, are a 400 before any job."""
    f = _csv(tmp_path / "far.csv", [("near", 100, 100), ("far", 90000, 0)])
    r = _post(client, "/api/plans", f, range=50, start="0,0", battery_j=50_000)
    assert r.status_code == 202, r.text
    resp = _wait(client, f"/api/plans/{r.json()['id']}")
    body = resp.json()
    assert resp.status_code == 200 and body["status"] == "failed", body
    assert "far" in body["error"] and str(client.app.state.root) not in body["error"]
    for bases in ("1,2;3", "/etc/passwd", "sensors.csv"):
        r = _post(client, "/api/plans", f, range=50, start="0,0", bases=bases)
        assert r.status_code == 400 and "bases" in r.json()["error"], bases


def test_web_fields_are_the_plan_options_and_web_imports_no_cli():
    """Every PlanOptions field but the Dask address (another host) is a form field of its
    own name; the web modules import nothing of dronemule.cli."""
    import dataclasses

    from dronemule.mission.planner import PlanOptions
    from dronemule.web import forms

    names = [o["name"] for o in forms.options("plan")]
    assert len(names) == len(set(names))
    # no airspace or DEM files are uploaded to the web app: no zone buffer or terrain options
    away = {"dask", "zone_buffer_m", "auto_altitude", "min_clearance_m", "max_agl_m",
            "alt_frame"}
    assert {f.name for f in dataclasses.fields(PlanOptions)} - away <= set(names)
    assert {"range", "altitude", "start", "end", "closed", "crs", "time_limit",
            "max_iterations", "export"} <= set(names)
    assert not {"output", "scenario", "dask", "quiet"} & set(names)
    # the command line's other spelling of an option is the same field
    assert forms.convert("plan", {"speed": "5"})["speed_mps"] == 5.0
    with pytest.raises(InputError, match="given twice"):
        forms.convert("plan", {"speed": "5", "speed_mps": "6"})
    code = ("import sys, dronemule.web.app, dronemule.web.worker; "
            "print([m for m in sys.modules if m.startswith('dronemule.cli')])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def test_speed_is_speed_mps_in_both_commands_and_on_the_web(tmp_path, capsys):
    """optimize-range takes --speed-mps (alias --speed) as plan does; the deprecated
    --speed-kmh still works, converted, with a warning; the range form has the same names."""
    from dronemule.web import forms

    f = _csv(tmp_path / "r.csv", [("a", 3000, 9000), ("b", 9000, 12000), ("c", 15000, 8000)])
    docs = []
    for opt in (["--speed-mps", "10"], ["--speed", "10"], ["--speed-kmh", "36"]):
        out = tmp_path / opt[0].strip("-")
        assert main(["optimize-range", str(f), "--start", "0,10000", "--method", "exact",
                     "--grid", "5", "--output", str(out), *opt]) == 0
        err = capsys.readouterr().err
        assert ("deprecated" in err) == (opt[0] == "--speed-kmh"), err
        docs.append(json.loads((out / "range.json").read_text()))
    assert docs[0]["r_star_m"] == docs[1]["r_star_m"] == pytest.approx(docs[2]["r_star_m"])
    assert docs[0]["cost_j"] == pytest.approx(docs[2]["cost_j"], rel=1e-12)
    _cli_error(["optimize-range", f, "--speed-mps", "10", "--speed-kmh", "36", "--output",
                tmp_path / "o"], capsys)
    _cli_error(["optimize-range", f, "--speed-mps", "-1", "--output", tmp_path / "o"], capsys)
    names = [o["name"] for o in forms.options("range")]
    assert "speed_mps" in names and "speed_kmh" not in names   # deprecated: accepted, unlisted
    assert set(names) & {o["name"] for o in forms.options("plan")} >= {"speed_mps", "data_bits"}
    assert forms.convert("range", {"speed": "10"})["speed_mps"] == 10.0
    specs = []
    for fields in ({"speed_mps": "10", "start": "0,0"}, {"speed_kmh": "36", "start": "0,0"}):
        spec, notes = forms.job_spec("range", forms.convert("range", fields), f, "r.csv",
                                     tmp_path / "w")
        specs.append(spec["scenario"]["uav"]["speed_kmh"])
        assert bool(notes) == ("speed_kmh" in fields), notes
    assert specs[0] == pytest.approx(specs[1])
    with pytest.raises(InputError, match="not both"):
        both = {"speed_mps": "1", "speed_kmh": "3", "start": "0,0"}
        forms.job_spec("range", forms.convert("range", both), f, "r.csv", tmp_path / "w")


def test_form_labels_are_words_with_units():
    """Every listed field has a label in words (not its raw name), with the unit where it has
    one; choices show their default."""
    from dronemule.web import forms

    for cmd in forms.COMMANDS:
        for o in forms.options(cmd):
            assert o["label"] and o["label"] != o["name"].replace("_", " "), o
            assert o["label"][0].isupper(), o
            if o["choices"]:
                assert o["default"] in o["choices"], o
    plan = {o["name"]: o["label"] for o in forms.options("plan")}
    assert plan["battery_j"] == "Battery per sortie (J)"
    assert plan["reserve"] == "Reserve (share of the battery)"
    assert plan["speed_mps"] == "Cruise speed (m/s)"
    assert plan["margin_m"] == "Position margin (m)"


def test_worker_writes_the_plan_of_a_spec(tmp_path):
    """The worker alone: a spec on stdin, JSON events on stdout, the files in the output
    folder; bad input is exit 2 with one error event naming the upload."""
    import io

    from dronemule.web import forms, worker

    f = _metric(tmp_path / "up.csv")
    out = tmp_path / "out"
    values = forms.convert("plan", {"range": "900", "start": "0,0", "method": "exact"})
    spec, notes = forms.job_spec("plan", values, f, "mine.csv", out)
    assert notes == []
    events = io.StringIO()
    assert worker.main(io.StringIO(json.dumps(spec)), events) == 0
    lines = [json.loads(ln) for ln in events.getvalue().splitlines()]
    assert [next(iter(e)) for e in lines] == ["message"]
    doc = json.loads((out / "plan.json").read_text())
    assert doc["parameters"]["input"] == "mine.csv" and str(f) not in json.dumps(doc)
    f.write_text("id,x,y\na,1,zz\n")
    events = io.StringIO()
    assert worker.main(io.StringIO(json.dumps(spec)), events) == 2
    (err,) = [json.loads(ln) for ln in events.getvalue().splitlines()]
    assert err["error"].startswith("mine.csv") and str(f) not in err["error"]


# --------------------------------------------------------------------------- browser


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """``dronemule serve --port 0`` in a child process; yields its base URL."""
    require_browser()
    log = tmp_path_factory.mktemp("serve") / "stderr.txt"
    with open(log, "w") as err:
        proc = subprocess.Popen([sys.executable, "-c", CLI, "serve", "--port", "0"],
                                stdout=subprocess.PIPE, stderr=err, text=True,
                                stdin=subprocess.DEVNULL)
    try:
        line = proc.stdout.readline()
        assert line.startswith("dronemule serve: http://127.0.0.1:"), (line, log.read_text())
        yield line.split()[2].rstrip("/")
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, log.read_text()


@pytest.fixture(scope="module")
def browser():
    with chromium(1280, 820) as d:
        yield d


def _http():
    import httpx

    return httpx.Client(trust_env=False, timeout=30)


def _page(d, url, sensors: Path, **fields):
    d.get(url + "/")
    d.get_log("browser")  # forget what earlier tests logged
    wait_for(lambda: d.execute_script("return document.querySelectorAll("
                                      "'#advanced-fields [data-field]').length"), 20,
             "the options")
    d.find_element("id", "sensors").send_keys(str(sensors))
    for k, v in fields.items():
        if not d.find_elements("id", f"f-{k}"):   # under "More options" (may be folded)
            box = d.find_element("css selector", f".only-plan [data-field='{k}']")
            d.execute_script("arguments[0].value = arguments[1];", box, v)
            continue
        box = d.find_element("id", f"f-{k}")
        box.clear()
        box.send_keys(v)


def _status(d):
    return d.find_element("id", "status").text


def test_serve_geojson_plan_and_download_plan_file(server, browser, tmp_path):
    from selenium.webdriver.common.action_chains import ActionChains

    import test_export
    from test_geo_cli import dist_to_path_geodesic, geojson_deployment

    f = tmp_path / "farm.geojson"
    feats = geojson_deployment(f)
    d = browser
    _page(d, server, f, range=GEO["range"], altitude=GEO["altitude"], end=GEO["end"],
          time_limit="3", battery_j="1e9")   # one flight (sorties: test_sorties_cli.py)
    wait_for(lambda: len(overlay_paths(d, "dm-sensor")) == len(feats), 30, "the preview")
    # the start by clicking the map, near the middle
    d.find_element("id", "pick-start").click()
    m = d.find_element("id", "map")
    ActionChains(d).move_to_element_with_offset(m, -40, 30).click().perform()
    start = wait_for(lambda: d.find_element("id", "f-start").get_attribute("value"), 10,
                     "the start from the click")
    lat0, lon0 = map(float, start.split(","))
    assert -38.3 < lat0 < -38.0 and 144.2 < lon0 < 144.5
    d.find_element("id", "run").click()
    wait_for(lambda: _status(d).startswith(("done", "stopped")) or
             d.find_element("id", "error").text, 120, "the plan")
    assert d.find_element("id", "error").text == ""
    assert _status(d).startswith("done")
    assert len(overlay_paths(d, "dm-track")) == 1
    links = {a.get_attribute("data-file"): a.get_attribute("href")
             for a in d.find_elements("css selector", "#downloads a")}
    assert set(links) == {"plan.json", "plan.plan", "plan.waypoints", "plan.kml",
                          "plan.geojson", "plan.csv", "plan.png", "plan.html"}
    with _http() as h:
        for name in ("plan.json", "plan.plan", "plan.waypoints"):
            r = h.get(links[name])
            assert r.status_code == 200
            (tmp_path / name).write_bytes(r.content)
    doc = json.loads((tmp_path / "plan.json").read_text())
    assert doc["start_latlon"] == pytest.approx([lat0, lon0], abs=1e-6)
    assert len(overlay_paths(d, "dm-waypoint")) == len(doc["path"]) - 2
    # MAVSDK imports the .plan (and the .waypoints): take-off, speed, one waypoint per
    # collection point at the path's coordinates, landing at the end
    out = test_export._mavsdk_import(tmp_path / "plan.plan", tmp_path / "plan.waypoints",
                                     autopilot=12)
    items = out["plan"]
    wps = [it for it in items if it["command"] == 16]
    assert items[0]["command"] == 22 and items[-1]["command"] == 21
    assert len(wps) == len(doc["path"]) - 2
    for it, (la, lo) in zip(wps, doc["path_latlon"][1:-1]):
        assert abs(it["x"] * 1e-7 - la) <= 1e-7 and abs(it["y"] * 1e-7 - lo) <= 1e-7
        assert it["z"] == pytest.approx(60.0)
    # every sensor within its range of the flown path, on the ellipsoid
    plat = [lat0] + [it["x"] * 1e-7 for it in wps] + [doc["path_latlon"][-1][0]]
    plon = [lon0] + [it["y"] * 1e-7 for it in wps] + [doc["path_latlon"][-1][1]]
    for feat in feats:
        lon, lat = feat["geometry"]["coordinates"]
        r = feat["properties"].get("range_m", 600.0)
        assert dist_to_path_geodesic(lat, lon, plat, plon) <= np.sqrt(r * r - 3600.0) + 0.05
    assert [e for e in console_errors(d) if "tile.openstreetmap.org" not in e["message"]] == []


def test_serve_bad_csv_shows_the_error_and_keeps_serving(server, browser, tmp_path, capsys):
    bad = _csv(tmp_path / "broken.csv", [("a", "1", "2"), ("b", "1e999", "3")])
    d = browser
    _page(d, server, bad, range="500", start="0,0")
    d.find_element("id", "run").click()
    err = wait_for(lambda: d.find_element("id", "error").text, 30, "the error line")
    cli = _cli_error(["plan", bad, "--range", 500, "--start", "0,0", "--output",
                      tmp_path / "o"], capsys)
    assert err == cli.replace(str(bad), "broken.csv")
    assert d.find_element("id", "f-range").get_attribute("value") == "500"  # form kept
    assert d.find_element("id", "run").is_enabled()
    with _http() as h:
        assert h.get(server + "/api/options").status_code == 200


def test_serve_stop_keeps_a_feasible_plan(server, browser, tmp_path):
    f = _metric(tmp_path / "many.csv", n=80, seed=4, span=30000)
    d = browser
    _page(d, server, f, range="1200", start="0,0", end="30000,30000", time_limit="60",
          battery_j="1e9")   # one flight (sorties: tests/test_sorties_cli.py)
    d.find_element("id", "run").click()
    wait_for(lambda: "best " in _status(d), 60, "a progress line")
    assert d.find_element("id", "stop").is_enabled()
    d.find_element("id", "stop").click()
    wait_for(lambda: _status(d).startswith(("stopped", "done")) or
             d.find_element("id", "error").text, 60, "the stopped plan")
    assert _status(d).startswith("stopped"), (_status(d), d.find_element("id", "error").text)
    href = d.find_element("css selector", "#downloads a[data-file='plan.json']") \
        .get_attribute("href")
    with _http() as h:
        doc = h.get(href).json()
    assert doc["stats"]["interrupted"] is True
    rows = [ln.split(",") for ln in f.read_text().splitlines()[1:]]
    centers = [(float(x), float(y)) for _, x, y in rows]
    assert reaches_all(doc["path"], centers, [1200.0] * len(centers)).all()
    assert doc["path"][0] == [0.0, 0.0] and doc["path"][-1] == [30000.0, 30000.0]
    assert len(overlay_paths(d, "dm-track")) == 1


def test_serve_hostile_sensor_id_renders_as_text(server, browser, tmp_path):
    from selenium.common.exceptions import NoAlertPresentException
    from selenium.webdriver.common.action_chains import ActionChains

    f = _csv(tmp_path / "xss.csv", [(XSS, 2000, 1000), ("ok", 5000, 3000)])
    d = browser
    _page(d, server, f, range="700", start="0,0", end="6000,0", time_limit="2")
    d.execute_script("window.__alerts = []; window.alert = m => window.__alerts.push(m);")
    d.find_element("id", "run").click()
    wait_for(lambda: _status(d).startswith(("done", "stopped")) or
             d.find_element("id", "error").text, 60, "the plan")
    cells = [c.text for c in d.find_elements("css selector", "#sensor-table td.sensor-id")]
    assert cells == [XSS, "ok"]
    marker = d.find_elements("css selector", ".leaflet-overlay-pane path.dm-sensor")[0]
    ActionChains(d).move_to_element(marker).perform()
    tips = wait_for(lambda: d.execute_script(
        "return Array.from(document.querySelectorAll('.leaflet-tooltip')).map(t => "
        "t.textContent);"), 10, "the tooltip")
    assert any(t.startswith("sensor " + XSS) for t in tips), tips
    assert d.execute_script("return document.querySelectorAll('img').length") == 0
    assert d.execute_script("return window.__alerts") == []
    with pytest.raises(NoAlertPresentException):
        d.switch_to.alert.text  # noqa: B018
    assert console_errors(d) == []


def test_serve_optimize_range_tab_draws_the_curve(server, browser, tmp_path):
    f = _csv(tmp_path / "r.csv", [("a", 3000, 9000), ("b", 9000, 12000), ("c", 15000, 8000)])
    d = browser
    _page(d, server, f, start="0,10000", end="20000,10000")
    d.find_element("id", "tab-range").click()
    d.find_element("id", "r-grid").send_keys("9")
    d.find_element("id", "r-method").send_keys("exact")
    d.find_element("id", "run").click()
    wait_for(lambda: _status(d).startswith(("done", "stopped")) or
             d.find_element("id", "error").text, 120, "the range job")
    assert _status(d).startswith("done"), d.find_element("id", "error").text
    svg = d.find_element("id", "curve-svg")
    assert svg.find_elements("css selector", "polyline.cost")
    assert svg.find_elements("css selector", "rect.feasible")
    assert svg.find_elements("css selector", "circle.r-star")
    assert "r* = " in d.find_element("id", "range-summary").text
    assert len(overlay_paths(d, "dm-track")) == 1


def _finished_plan(d, button: str, done: str) -> dict:
    """Click ``button``, wait until the status starts with ``done`` (or the job stops or
    fails), and return the plan.json the page offers for download."""
    d.find_element("id", button).click()
    wait_for(lambda: _status(d).startswith((done, "stopped")) or
             d.find_element("id", "error").text, 120, "the plan")
    assert _status(d).startswith(done), d.find_element("id", "error").text
    href = d.find_element("css selector", "#downloads a[data-file='plan.json']") \
        .get_attribute("href")
    with _http() as h:
        return h.get(href).json()


def test_serve_continue_a_plan_with_sorties(server, browser, tmp_path):
    """A finished plan with sorties shows the Continue section, one checkbox per sortie;
    ticking the first and continuing plans the sensors of the others."""
    from test_sorties_cli import deployment

    f, _ = deployment(tmp_path, n=14, seed=3)
    d = browser
    _page(d, server, f, range="300", start="4000,4000", battery_j="140000",
          max_iterations="20")
    doc = _finished_plan(d, "run", "done")
    assert len(doc["sorties"]) >= 2
    assert d.find_element("id", "continue").is_displayed()
    boxes = d.find_elements("css selector", "#cont-sorties input[type='checkbox']")
    assert [b.get_attribute("data-sortie") for b in boxes] == \
        [f"u{s['uav']}s{s['index']}" for s in doc["sorties"]]
    boxes[0].click()
    new = _finished_plan(d, "cont-run", "done: continued")
    gone = {str(w["id"]) for w in doc["sorties"][0]["schedule"]}
    assert [s["id"] for s in new["sensors"]] == \
        [s["id"] for s in doc["sensors"] if str(s["id"]) not in gone]
    assert [e for e in console_errors(d) if "tile.openstreetmap.org" not in e["message"]] == []


def test_serve_continue_list_marks_a_ferry_flight(server, browser, tmp_path):
    """A plan with a ferry flight (no sensor, base A to base B): its Continue checkbox says
    so, the others do not."""
    from test_sorties_cli import ferry_deployment

    f, (lat0, lon0), b = ferry_deployment(tmp_path)
    d = browser
    _page(d, server, f, range="1500", altitude="60", start=f"{lat0},{lon0}",
          bases=f"{lat0},{lon0};{b[0]:.6f},{b[1]:.6f}", max_iterations="20")
    doc = _finished_plan(d, "run", "done")
    ferry = [f"u{s['uav']}s{s['index']}" for s in doc["sorties"] if not s["sensors"]]
    assert len(ferry) == 1 and len(doc["sorties"]) >= 2
    labels = {b.get_attribute("data-sortie"): b.find_element("xpath", "..").text.strip()
              for b in d.find_elements("css selector", "#cont-sorties input[type='checkbox']")}
    assert set(labels) == {f"u{s['uav']}s{s['index']}" for s in doc["sorties"]}
    for name, text in labels.items():
        assert text == (f"{name}, ferry (no sensor)" if name in ferry else name)
    assert [e for e in console_errors(d) if "tile.openstreetmap.org" not in e["message"]] == []
