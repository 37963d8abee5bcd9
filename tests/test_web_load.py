"""``dronemule serve`` under load: a real server (a child process on 127.0.0.1, a free port,
``--max-queued 20``, ``--jobs 2``), 8 small plans posted at once and then a flood of 60 more.

Checked: the posts beyond the bound get 503 with ``Retry-After`` and a JSON error; every
accepted plan ends done, but the one whose planner child the test kills with SIGKILL, which
is answered 200 ``"failed"``; status requests stay fast during the load (p99 printed and
bounded); the server still answers at the end. Traffic goes to the loopback only, to the
server this test starts; request counts and time are bounded.

The killed child is found the way any local process of the same user could: among the
server's children in /proc (its planner workers), by its working folder ``job-<id>``; the
API shows no process ids.
"""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from browser import wait_for

pytestmark = [pytest.mark.slow, pytest.mark.timeout(240)]

CLI = "import sys; from dronemule.cli import main; sys.exit(main())"
MAX_QUEUED = 20
FIRST, FLOOD = 8, 60
P99_BOUND_S = 0.25
POLL_S = 0.2          # between two status requests: a few hundred in the run
#: plans at once: one per core of a 2-core machine (the default --jobs 1 runs the ~20
#: accepted plans of about 2 s each one after the other: about 40 s)
JOBS = str(min(2, os.cpu_count() or 1))
ENDED = ("done", "failed", "stopped")
SMALL = {"range": "120", "start": "0,0", "max_iterations": "3"}


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    out = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            stat = Path(f"/proc/{d}/stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2:].split()
        if fields and int(fields[1]) == pid and fields[0] != "Z":
            out.append(int(d))
    return out


def _worker_job(pid: int) -> str | None:
    """The job id of a planner child (its working folder is ``job-<id>``), else None."""
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
        cwd = os.readlink(f"/proc/{pid}/cwd")
    except OSError:
        return None
    if b"dronemule.web.worker" not in cmd or not Path(cwd).name.startswith("job-"):
        return None
    return Path(cwd).name.removeprefix("job-")


@pytest.fixture()
def server(tmp_path):
    """``dronemule serve --port 0 --max-queued 20 --jobs 2`` in a child process; yields
    (base URL, process)."""
    log = tmp_path / "stderr.txt"
    with open(log, "w") as err:
        proc = subprocess.Popen([sys.executable, "-c", CLI, "serve", "--port", "0",
                                 "--max-queued", str(MAX_QUEUED), "--jobs", JOBS],
                                stdout=subprocess.PIPE, stderr=err, text=True,
                                stdin=subprocess.DEVNULL)
    try:
        line = proc.stdout.readline()
        assert line.startswith("dronemule serve: http://127.0.0.1:"), (line, log.read_text())
        yield line.split()[2].rstrip("/"), proc
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    text = log.read_text()
    assert proc.returncode == 0, text
    assert "Traceback" not in text, text


def test_serve_under_load_bounds_the_queue_survives_a_killed_child_and_answers_fast(
        server, tmp_path):
    import httpx

    url, proc = server
    sensors = tmp_path / "tiny.csv"
    sensors.write_text("id,x,y\na,100,100\nb,900,300\nc,500,800\nd,200,600\ne,700,700\n")
    data = sensors.read_bytes()
    t0 = time.monotonic()

    # the status poller (its own thread and connection): latencies and the last states
    states: dict[str, str] = {}
    lock = threading.Lock()
    latencies: list[float] = []
    ids: list[str] = []
    stop_polling = threading.Event()

    def poll() -> None:
        with httpx.Client(base_url=url, trust_env=False, timeout=30) as c:
            i = 0
            while not stop_polling.is_set():
                with lock:
                    todo = [j for j in ids if states.get(j) not in ENDED]
                if not todo:
                    time.sleep(0.02)
                    continue
                jid = todo[i % len(todo)]
                i += 1
                t = time.perf_counter()
                r = c.get(f"/api/plans/{jid}")
                dt = time.perf_counter() - t
                assert r.status_code == 200, r.text
                with lock:
                    latencies.append(dt)
                    states[jid] = r.json()["status"]
                time.sleep(POLL_S)

    async def post_many(n: int, extra: dict[str, str] | None = None) -> list[httpx.Response]:
        limits = httpx.Limits(max_connections=n, max_keepalive_connections=0)
        async with httpx.AsyncClient(base_url=url, trust_env=False, timeout=60,
                                     limits=limits) as c:
            return await asyncio.gather(*(
                c.post("/api/plans", files={"sensors": ("tiny.csv", data)},
                       data={**SMALL, **(extra or {})}) for _ in range(n)))

    with httpx.Client(base_url=url, trust_env=False, timeout=30) as c:
        # one long plan to kill while it runs (so the kill never races its end)
        r = c.post("/api/plans", files={"sensors": ("tiny.csv", data)},
                   data={"range": "120", "start": "0,0", "time_limit": "30"})
        assert r.status_code == 202, r.text
        victim = r.json()["id"]
        ids.append(victim)
        poller = threading.Thread(target=poll, daemon=True)
        poller.start()
        try:
            first = asyncio.run(post_many(FIRST))
            assert [r.status_code for r in first] == [202] * FIRST, [r.text for r in first]
            with lock:
                ids.extend(r.json()["id"] for r in first)
            flood = asyncio.run(post_many(FLOOD))
            accepted = [r for r in flood if r.status_code == 202]
            refused = [r for r in flood if r.status_code == 503]
            assert len(accepted) + len(refused) == FLOOD, {r.status_code for r in flood}
            # the bound: at most --max-queued queued or running (jobs ended by now may have
            # made room during the flood)
            ended = sum(1 for j in ids if c.get(f"/api/plans/{j}").json()["status"] in ENDED)
            assert 1 + FIRST + len(accepted) <= MAX_QUEUED + ended, (len(accepted), ended)
            assert refused
            for r in refused:
                assert int(r.headers["retry-after"]) >= 1, r.headers
                assert "--max-queued" in r.json()["error"]
            with lock:
                ids.extend(r.json()["id"] for r in accepted)

            # SIGKILL the long plan's planner child once it runs
            def victim_child() -> int | None:
                found = [p for p in _children(proc.pid) if _worker_job(p) == victim]
                return found[0] if found else None

            child = wait_for(victim_child, 60, "the long plan's planner child", step=0.05)
            os.kill(child, signal.SIGKILL)

            def all_ended() -> bool:
                with lock:
                    return len(ids) > 0 and all(states.get(j) in ENDED for j in ids)

            wait_for(all_ended, 150, "every accepted plan to end", step=0.2)
        finally:
            stop_polling.set()
            poller.join(30)

        failed = {j for j in ids if states[j] != "done"}
        assert failed == {victim}, {j: states[j] for j in failed}
        r = c.get(f"/api/plans/{victim}")
        body = r.json()
        assert r.status_code == 200 and body["status"] == "failed", body
        assert body["crashed"] is True and "SIGKILL" in body["error"], body
        for jid in ids[1:]:
            r = c.get(f"/api/plans/{jid}")
            assert r.status_code == 200 and r.json()["status"] == "done", r.text
            assert "plan.json" in r.json()["files"]

        lat = sorted(latencies)
        assert len(lat) >= 100, len(lat)
        p99 = lat[min(len(lat) - 1, int(0.99 * len(lat)))]
        print(f"\nload: {1 + FIRST} + {len(accepted)} of {FLOOD} flood posts accepted, "
              f"{len(refused)} refused with 503; {len(lat)} status requests: "
              f"p50 {lat[len(lat) // 2] * 1e3:.1f} ms, p99 {p99 * 1e3:.1f} ms, "
              f"max {lat[-1] * 1e3:.1f} ms; {time.monotonic() - t0:.1f} s in all")
        assert p99 < P99_BOUND_S, f"p99 status latency {p99 * 1e3:.1f} ms"

        # still serving: the options, and one more plan to the end
        assert c.get("/api/options").status_code == 200
        r = c.post("/api/plans", files={"sensors": ("tiny.csv", data)}, data=SMALL)
        assert r.status_code == 202, r.text
        last = wait_for(lambda: (b := c.get(f"/api/plans/{r.json()['id']}").json())
                        ["status"] in ENDED and b, 60, "the last plan")
        assert last["status"] == "done", last
    assert proc.poll() is None   # the server is up until the fixture stops it
