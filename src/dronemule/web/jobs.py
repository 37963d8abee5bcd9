"""Planning jobs of the web app: each one a child process of :mod:`.worker`, a bounded
number at once, a bounded number waiting and a bounded amount of disk.

A job runs ``python -m dronemule.web.worker`` in its own session with the job spec
(:mod:`.spec`) on stdin, so the server's event loop never plans and a crash of the planner
cannot take the server down. The worker's stdout gives its events as JSON lines (the
progress line ``best: T s  best L  iteration I``, warnings, the summary message and the one
error line); Stop sends SIGINT, on which the planner writes the best plan found so far (a
child that does not end within ``kill_after`` seconds is killed).

Bounds (``dronemule serve --max-queued``, ``--max-stored-mb``):

* at most ``max_queued`` jobs are queued or running at once (default
  :data:`DEFAULT_MAX_QUEUED`), counting the posts still being read; a post beyond it is
  refused (the app answers 503 with ``Retry-After``) before its upload is read or stored;
* the job folders (uploads and outputs) hold at most ``max_stored_bytes`` (default
  :data:`DEFAULT_MAX_STORED_MB` MB): before an upload is stored, ended jobs are evicted
  oldest first (their folder removed, their id then unknown) until it fits; queued and running
  jobs are never evicted, and when they alone leave no room the post is refused (503). A job
  counts its upload from the start and its whole folder once it has ended.

A child killed by a signal or ending with an unexpected exit code makes its job ``failed``
with a message (``crashed`` set); the server and the other jobs go on.
"""

from __future__ import annotations

import asyncio
import json
import math
import os
import re
import secrets
import shutil
import signal
import sys
import time
from pathlib import Path
from typing import Any

from . import DEFAULT_MAX_QUEUED, DEFAULT_MAX_STORED_MB
from .spec import public_message

__all__ = ["DEFAULT_MAX_QUEUED", "DEFAULT_MAX_STORED_MB", "PLAN_FILES", "RANGE_FILES", "WORKER",
           "Job", "JobManager"]


#: files a plan job may offer, the only names GET .../files/{name} serves
PLAN_FILES = ("plan.json", "plan.plan", "plan.waypoints", "plan.kml", "plan.geojson",
              "plan.csv", "plan.png", "plan.html")
#: per-sortie exports of a split plan, the only other names a plan job serves
SORTIE_FILE = re.compile(r"^plan_u([0-9]{1,4})_s([0-9]{1,5})\.(plan|waypoints)$")
RANGE_FILES = ("range.json", "range_curve.csv", "range.png", "plan.json", "plan.png",
               "plan.html")

#: interpreter arguments of the child (``-P``: the job folder is not on its import path)
WORKER = ("-P", "-m", "dronemule.web.worker")

_KEEP_LINES = 30


class Job:
    """One planning job: its folder, job spec, state and the child's last words."""

    def __init__(self, kind: str, workdir: Path, stored: Path, display: str,
                 spec: dict[str, Any], job_id: str | None = None) -> None:
        self.id = job_id or secrets.token_hex(8)
        self.kind = kind
        self.workdir = workdir
        self.stored = stored
        self.display = display
        self.spec = dict(spec)
        self.status = "queued"
        self.progress = ""
        self.error: str | None = None
        self.error_line: str | None = None
        self.crashed = False
        self.warnings: list[str] = []
        self.message = ""
        self.lines: list[str] = []
        self.proc: asyncio.subprocess.Process | None = None
        self.stop_requested = False
        self.killed = False
        self.created = time.time()
        self.started: float | None = None
        self.finished: float | None = None
        self.returncode: int | None = None
        #: bytes of disk the job holds: its upload, then its whole folder once ended
        self.stored_bytes = stored.stat().st_size if stored.is_file() else 0
        self._result: dict[str, Any] | None = None

    @property
    def out(self) -> Path:
        """Folder the child writes its files into."""
        return self.workdir / "out"

    @property
    def file_names(self) -> tuple[str, ...]:
        """The fixed list of files this kind of job may offer."""
        return PLAN_FILES if self.kind == "plan" else RANGE_FILES

    def spec_bytes(self) -> bytes:
        """The job spec the child reads on stdin."""
        return json.dumps(self.spec).encode("utf-8")

    def file(self, name: str) -> Path | None:
        """The file ``name`` if it is one of :attr:`file_names` and was written, else None."""
        if self.status not in ("done", "stopped"):
            return None
        if name in self.file_names:
            p = self.out / self.file_names[self.file_names.index(name)]
        elif self.kind == "plan" and SORTIE_FILE.fullmatch(name):
            p = self.out / name       # the pattern holds no separator or dot-dot
        else:
            return None
        return p if p.is_file() else None

    def sortie_files(self) -> list[str]:
        """Per-sortie exports written (``plan_u1_s1.plan``, ...), by UAV, sortie, format."""
        if self.kind != "plan" or self.status not in ("done", "stopped") or \
                not self.out.is_dir():
            return []
        found = [(m, n) for n in os.listdir(self.out) if (m := SORTIE_FILE.fullmatch(n))]
        found.sort(key=lambda mn: (int(mn[0][1]), int(mn[0][2]), mn[0][3]))
        return [n for _, n in found if (self.out / n).is_file()]

    def _text(self, line: str) -> str:
        """A line of the child's output without the server's folder names."""
        text = public_message(line, self.stored, self.display)
        return text.replace(str(self.out) + os.sep, "").replace(str(self.workdir), ".")

    def feed(self, line: str) -> None:
        """One line of the child's stdout: an event (see :mod:`.worker`), else kept as text."""
        line = line.strip()
        try:
            event = json.loads(line) if line.startswith("{") else None
        except ValueError:
            event = None
        if not isinstance(event, dict) or len(event) != 1 or \
                not isinstance(next(iter(event.values())), str):
            self.feed_text(line)
            return
        kind, text = next(iter(event.items()))
        if kind == "progress":
            self.progress = text
        elif kind == "warning":
            self.warnings.append(self._text(text))
            del self.warnings[:-20]
        elif kind == "message":
            self.message = self._text(text)
        elif kind == "error":
            self.error_line = self._text(text)
        else:
            self.feed_text(line)

    def feed_text(self, line: str) -> None:
        """One line of the child's stderr (or other output), kept for a crash report."""
        line = line.strip()
        if line:
            self.lines.append(line)
            del self.lines[:-_KEEP_LINES]

    def finish(self, rc: int, killed_on_stop: bool = False) -> None:
        """Set the final state from the child's exit code."""
        self.returncode = rc
        self.finished = time.time()
        last_error = self.error_line
        if rc == 0:
            if (self.out / "plan.json").is_file() or (self.out / "range.json").is_file():
                self.status = "stopped" if self.stop_requested else "done"
            else:
                self.status, self.error = "failed", "the planner ended without writing a plan"
        elif rc in (2, 3):
            self.status, self.error = "failed", last_error or f"the planner exited with {rc}"
        elif self.stop_requested and (rc == 130 or killed_on_stop or rc == -signal.SIGINT):
            self.status, self.error = "stopped", "stopped before a plan was written"
        else:
            how = (f"killed by signal {signal.Signals(-rc).name}" if rc < 0 else
                   f"exit code {rc}")
            tail = last_error or (self._text(self.lines[-1]) if self.lines else "")
            self.status, self.crashed = "failed", True
            self.error = f"the planner process crashed ({how})" + (f": {tail}" if tail else "")

    def result(self) -> dict[str, Any]:
        """plan.json (and range.json) with the map data, read once the job has ended."""
        if self._result is not None:
            return self._result
        res: dict[str, Any] = {"plan": None, "map": None, "range": None}
        if self.status in ("done", "stopped"):
            from ..plotting.html import map_data

            try:
                if (self.out / "range.json").is_file():
                    res["range"] = json.loads((self.out / "range.json").read_text("utf-8"))
                if (self.out / "plan.json").is_file():
                    res["plan"] = json.loads((self.out / "plan.json").read_text("utf-8"))
                    title = None
                    if res["range"] and res["range"].get("r_star_m") is not None:
                        title = f"plan at r* = {res['range']['r_star_m']:,.0f} m"
                    res["map"] = map_data(res["plan"], title=title)
            except (OSError, ValueError) as exc:
                self.status, self.crashed = "failed", True
                self.error = f"cannot read the planner's output: {exc}"
        if self.finished is not None:
            self._result = res
        return res

    def to_api(self) -> dict[str, Any]:
        """The JSON the API answers for this job."""
        res = self.result() if self.finished is not None else {"plan": None, "map": None,
                                                               "range": None}
        files = [n for n in self.file_names if self.file(n) is not None]
        files[1:1] = self.sortie_files()
        out = {"id": self.id, "kind": self.kind, "status": self.status,
               "progress": self.progress, "error": self.error, "crashed": self.crashed,
               "warnings": self.warnings,
               "message": self.message, "files": files, "input": self.display,
               "elapsed_s": None if self.started is None else
               round((self.finished or time.time()) - self.started, 1),
               "plan": res["plan"], "map": res["map"]}
        if self.kind == "range":
            out["range"] = res["range"]
        return out


class JobManager:
    """Runs at most ``max_running`` jobs at once; the others wait in a queue of at most
    ``max_queued`` queued or running jobs, in folders of at most ``max_stored_bytes``; the
    ``keep`` most recently ended jobs are kept (older ones evicted)."""

    def __init__(self, root: Path, max_running: int = 1, keep: int = 100,
                 kill_after: float = 30.0, max_queued: int = DEFAULT_MAX_QUEUED,
                 max_stored_bytes: int = int(DEFAULT_MAX_STORED_MB * 2 ** 20)) -> None:
        self.root = Path(root)
        self.max_running = max(1, int(max_running))
        self.keep = max(1, int(keep))
        self.kill_after = kill_after
        self.max_queued = max(1, int(max_queued))
        self.max_stored_bytes = max(0, int(max_stored_bytes))
        self.jobs: dict[str, Job] = {}
        self._queue: asyncio.Queue[Job] | None = None
        self._workers: list[asyncio.Task[None]] = []
        self._slots = 0          # posts admitted, still being read and checked
        self._held_bytes = 0     # disk promised to uploads being stored
        self._durations: list[float] = []

    def new_workdir(self) -> Path:
        """A fresh, server-named folder for one job (its upload and its output): ``job-ID``
        with the id the job gets (:meth:`job_id_of`)."""
        d = self.root / f"job-{secrets.token_hex(8)}"
        (d / "out").mkdir(parents=True)
        return d

    @staticmethod
    def job_id_of(workdir: Path) -> str:
        """The id of the job in folder ``workdir`` (see :meth:`new_workdir`)."""
        return workdir.name.removeprefix("job-")

    async def start(self) -> None:
        """Start the worker tasks (in the server's event loop)."""
        self._queue = asyncio.Queue()
        self._workers = [asyncio.create_task(self._worker()) for _ in range(self.max_running)]

    async def close(self) -> None:
        """Kill running children, stop the workers and remove every job folder."""
        for job in self.jobs.values():
            if job.proc is not None and job.proc.returncode is None:
                _kill(job.proc)
        for w in self._workers:
            w.cancel()
        for w in self._workers:
            try:
                await w
            except (asyncio.CancelledError, Exception):  # noqa: BLE001 - shutting down
                pass
        shutil.rmtree(self.root, ignore_errors=True)

    # ------------------------------------------------------------------ bounds

    def active(self) -> int:
        """Jobs queued or running."""
        return sum(1 for j in self.jobs.values() if j.finished is None)

    def admit(self) -> bool:
        """Take one of the ``max_queued`` places for a post about to be read (False: none
        free). Give it back with :meth:`release`, or :meth:`submit` the job."""
        if self.active() + self._slots >= self.max_queued:
            return False
        self._slots += 1
        return True

    def release(self) -> None:
        """Give back a place taken by :meth:`admit` (the post was refused)."""
        self._slots = max(0, self._slots - 1)

    def stored_bytes(self) -> int:
        """Bytes the job folders hold or were promised."""
        return sum(j.stored_bytes for j in self.jobs.values()) + self._held_bytes

    def hold(self, nbytes: int) -> bool:
        """Promise ``nbytes`` of disk to an upload about to be stored, evicting ended jobs
        oldest first as needed (False, nothing evicted: queued and running jobs alone leave
        no room). Give the promise back with :meth:`unhold`."""
        nbytes = max(0, int(nbytes))
        pinned = sum(j.stored_bytes for j in self.jobs.values() if j.finished is None)
        if pinned + self._held_bytes + nbytes > self.max_stored_bytes:
            return False
        ended = sorted((j for j in self.jobs.values() if j.finished is not None),
                       key=lambda j: j.finished or 0.0)
        while self.stored_bytes() + nbytes > self.max_stored_bytes and ended:
            self._evict(ended.pop(0))
        self._held_bytes += nbytes
        return True

    def unhold(self, nbytes: int) -> None:
        """Give back disk promised by :meth:`hold`."""
        self._held_bytes = max(0, self._held_bytes - max(0, int(nbytes)))

    def retry_after(self) -> int:
        """Seconds after which a refused post may find room: about one job's run time over
        the jobs that run at once (recent jobs' mean, 5 s before any ended), in 1..60."""
        mean = sum(self._durations) / len(self._durations) if self._durations else 5.0
        return int(min(60, max(1, math.ceil(mean / self.max_running))))

    def _evict(self, job: Job) -> None:
        self.jobs.pop(job.id, None)
        shutil.rmtree(job.workdir, ignore_errors=True)

    # ------------------------------------------------------------------ jobs

    def submit(self, job: Job, held: int = 0) -> Job:
        """Queue a job (its place taken with :meth:`admit` and ``held`` bytes promised with
        :meth:`hold` now counted as the job's)."""
        assert self._queue is not None, "JobManager.start() first"
        self.release()
        self.unhold(held)
        self.jobs[job.id] = job
        self._queue.put_nowait(job)
        self._prune()
        return job

    def get(self, job_id: str, kind: str | None = None) -> Job | None:
        """The job with this id (of this kind), or None."""
        job = self.jobs.get(job_id)
        return job if job is not None and (kind is None or job.kind == kind) else None

    def stop(self, job: Job) -> None:
        """Stop a job: a queued one never starts; a running one gets SIGINT (keeps the best)."""
        if job.finished is not None or job.stop_requested:
            return
        job.stop_requested = True
        if job.status == "queued":
            job.status, job.error, job.finished = "stopped", "stopped before it started", \
                time.time()
            return
        if job.proc is not None and job.proc.returncode is None:
            try:
                job.proc.send_signal(signal.SIGINT)
            except ProcessLookupError:
                pass

    def _prune(self) -> None:
        ended = sorted((j for j in self.jobs.values() if j.finished is not None),
                       key=lambda j: j.finished or 0.0)
        while len(ended) > self.keep:
            self._evict(ended.pop(0))

    def _ended(self, job: Job) -> None:
        """Count an ended job's whole folder and its run time."""
        job.stored_bytes = _folder_bytes(job.workdir)
        if job.started is not None and job.finished is not None:
            self._durations.append(job.finished - job.started)
            del self._durations[:-20]

    async def _worker(self) -> None:
        assert self._queue is not None
        while True:
            job = await self._queue.get()
            try:
                if job.status == "queued":
                    await self._run(job)
            except asyncio.CancelledError:
                raise
            except Exception as exc:  # noqa: BLE001 - a job's failure never ends the worker
                job.status, job.crashed = "failed", True
                job.error = f"the job could not run: {type(exc).__name__}: {exc}"
                job.finished = time.time()
            finally:
                if job.finished is not None:
                    self._ended(job)
                self._queue.task_done()

    async def _run(self, job: Job) -> None:
        job.status, job.started = "running", time.time()
        proc = await asyncio.create_subprocess_exec(
            sys.executable, *WORKER, cwd=str(job.workdir), stdin=asyncio.subprocess.PIPE,
            stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE,
            start_new_session=True, env=dict(os.environ))
        job.proc = proc
        if job.stop_requested:
            proc.send_signal(signal.SIGINT)
        killer = asyncio.create_task(self._kill_if_stuck(job))
        try:
            assert proc.stdin is not None and proc.stdout is not None and \
                proc.stderr is not None
            await asyncio.gather(_write_spec(proc.stdin, job.spec_bytes()),
                                 _read_lines(proc.stdout, job.feed),
                                 _read_lines(proc.stderr, job.feed_text))
            rc = await proc.wait()
        except asyncio.CancelledError:
            _kill(proc)
            raise
        finally:
            killer.cancel()
        job.finish(rc, killed_on_stop=job.killed)

    async def _kill_if_stuck(self, job: Job) -> None:
        while job.proc is not None and job.proc.returncode is None:
            await asyncio.sleep(0.5)
            if job.stop_requested:
                await asyncio.sleep(self.kill_after)
                if job.proc.returncode is None:
                    job.killed = True
                    _kill(job.proc)
                return


async def _write_spec(stdin: asyncio.StreamWriter, data: bytes) -> None:
    """Hand the child its spec and close its stdin (a child that died early is no error
    here: its exit code tells)."""
    try:
        stdin.write(data)
        await stdin.drain()
        stdin.close()
    except (BrokenPipeError, ConnectionResetError):
        pass


async def _read_lines(stream: asyncio.StreamReader, feed: Any) -> None:
    """Feed every line of a stream, split at CR or LF (progress lines may use either)."""
    buf = ""
    while True:
        chunk = await stream.read(4096)
        if not chunk:
            break
        buf += chunk.decode("utf-8", "replace")
        parts = re.split(r"[\r\n]", buf)
        buf = parts.pop()
        for p in parts:
            feed(p)
        if len(buf) > 65536:  # a runaway line: keep its end only
            buf = buf[-4096:]
    if buf:
        feed(buf)


def _folder_bytes(path: Path) -> int:
    """Bytes of the files under ``path`` (0 for a folder already removed)."""
    total = 0
    for dirpath, _, names in os.walk(path):
        for n in names:
            try:
                total += os.lstat(os.path.join(dirpath, n)).st_size
            except OSError:
                pass
    return total


def _kill(proc: asyncio.subprocess.Process) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        try:
            proc.kill()
        except ProcessLookupError:
            pass
