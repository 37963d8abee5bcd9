"""The ASGI app of ``dronemule serve``: the page, its static files and the JSON API.

API (every answer JSON, errors ``{"error": "..."}``):

* ``POST /api/plans`` multipart: a ``sensors`` file and fields named after ``dronemule plan``'s
  options (dashes as underscores: PlanOptions' fields, the deployment's and the budget's; see
  :mod:`.forms`) -> 202 ``{"id"}``; bad input 400 with the CLI's error line, a body over
  ``--max-upload-mb`` 413; 503 with a ``Retry-After`` header (seconds) when
  ``--max-queued`` jobs are queued or running already (the upload is then neither read nor
  stored), or when the job folders reach ``--max-stored-mb`` and evicting ended jobs (oldest
  first, never a queued or running one) cannot make room.
* ``GET /api/plans/{id}`` -> 200 ``{"status": queued|running|done|failed|stopped,
  "progress", "error", "plan", "map", "files", ...}``, also for a job whose planner process
  crashed (``"failed"``, ``"crashed": true`` and the message in ``"error"``); 404 for an
  unknown (or evicted) id.
* ``POST /api/plans/{id}/continue`` on a finished (done or stopped) plan job, form fields
  ``flown`` (sorties flown whole, ``u1s2,...``), ``reached`` (``SORTIE:WP``, comma or newline
  separated), ``collected`` (sensor ids, one a line or comma separated), ``time_limit``,
  ``max_iterations`` and the overrides of ``dronemule replan`` (:data:`.forms.OVERRIDES`)
  -> 202 ``{"id"}`` of a new plan job that plans what is left (from copies of the old job's
  upload and plan.json, the deployment built as the old job built it; its plan.json has
  ``parameters.continues``); 400 for an unknown sortie, waypoint or id, 404 for an unknown
  job, 409 for one that has not finished with a plan; the bounds as for any new job.
* ``POST /api/plans/{id}/stop``; ``GET /api/plans/{id}/files/{name}`` for the fixed names only.
* The same under ``/api/ranges`` for ``optimize-range`` (plus ``"range"``: range.json), and
  ``POST /api/preview`` (the sensors of a file, to pick start and end), ``GET /api/options``.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import tempfile
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.datastructures import UploadFile
from starlette.exceptions import HTTPException
from starlette.middleware import Middleware
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Route

from ..errors import InputError
from . import forms
from .jobs import DEFAULT_MAX_QUEUED, DEFAULT_MAX_STORED_MB, Job, JobManager

__all__ = ["LOOPBACK_HOSTS", "create_app"]

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1", "[::1]")
_STATIC_DIR = Path(__file__).resolve().parent / "static"
_MEDIA = {".json": "application/json", ".plan": "application/json",
          ".waypoints": "text/plain; charset=utf-8", ".csv": "text/csv; charset=utf-8",
          ".kml": "application/vnd.google-earth.kml+xml", ".geojson": "application/geo+json",
          ".png": "image/png", ".html": "text/html; charset=utf-8",
          ".js": "text/javascript; charset=utf-8", ".css": "text/css; charset=utf-8"}
_CSP = ("default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
        "img-src 'self' data: https://tile.openstreetmap.org; connect-src 'self'; "
        "base-uri 'none'; form-action 'self'; frame-ancestors 'none'")


def _static() -> dict[str, tuple[Path, str]]:
    from ..plotting.html import ASSETS

    files = {name: (path, _MEDIA[path.suffix]) for name, path in ASSETS.items()}
    for name in ("index.html", "app.js", "app.css"):
        p = _STATIC_DIR / name
        files[name] = (p, _MEDIA[p.suffix])
    return files


class _TooLarge(Exception):
    pass


class _BodyLimit:
    """413 for a request body over ``limit`` bytes (by Content-Length, or while reading)."""

    def __init__(self, app: Any, limit: int) -> None:
        self.app, self.limit = app, int(limit)

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope["method"] not in ("POST", "PUT", "PATCH"):
            await self.app(scope, receive, send)
            return
        mb = self.limit / 2 ** 20
        too_large = JSONResponse({"error": f"the upload is larger than the limit of {mb:g} MB "
                                           "(dronemule serve --max-upload-mb)"}, 413)
        for k, v in scope.get("headers", ()):
            if k == b"content-length":
                try:
                    if int(v) > self.limit:
                        await too_large(scope, receive, send)
                        return
                except ValueError:
                    pass
        seen = 0
        started = False

        async def limited_receive() -> Any:
            nonlocal seen
            msg = await receive()
            if msg["type"] == "http.request":
                seen += len(msg.get("body", b""))
                if seen > self.limit:
                    raise _TooLarge
            return msg

        async def watched_send(msg: Any) -> None:
            nonlocal started
            if msg["type"] == "http.response.start":
                started = True
            await send(msg)

        try:
            await self.app(scope, limited_receive, watched_send)
        except _TooLarge:
            if not started:
                await too_large(scope, receive, send)


class _Headers:
    """Security headers on every response (the page's scripts come from this server only)."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def add(msg: Any) -> None:
            if msg["type"] == "http.response.start":
                h = list(msg.get("headers", []))
                h += [(b"content-security-policy", _CSP.encode()),
                      (b"x-content-type-options", b"nosniff"),
                      (b"referrer-policy", b"no-referrer"), (b"cache-control", b"no-store")]
                msg = {**msg, "headers": h}
            await send(msg)

        await self.app(scope, receive, add)


def host_name(header: str) -> str:
    """The host of a ``Host`` header without its port (``[::1]:80`` -> ``::1``)."""
    h = header.strip().lower()
    if h.startswith("["):
        return h[1:h.find("]")] if "]" in h else h
    return h.rsplit(":", 1)[0] if h.count(":") == 1 else h


class _HostCheck:
    """400 unless the ``Host`` header names one of ``allowed`` (against DNS rebinding)."""

    def __init__(self, app: Any, allowed: tuple[str, ...]) -> None:
        self.app, self.allowed = app, {host_name(h) for h in allowed}

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] == "http":
            host = dict(scope.get("headers", ())).get(b"host", b"").decode("latin-1")
            if host_name(host) not in self.allowed:
                await _error(400, "invalid Host header")(scope, receive, send)
                return
        await self.app(scope, receive, send)


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status)


def _busy(message: str, retry_after: int) -> JSONResponse:
    """503 with ``Retry-After`` (seconds)."""
    return JSONResponse({"error": f"{message}; retry in {retry_after} s",
                         "retry_after_s": retry_after}, 503,
                        headers={"Retry-After": str(retry_after)})


class _Busy(Exception):
    pass


def create_app(*, jobs: int = 1, max_upload_mb: float = 20.0, root: str | Path | None = None,
               allowed_hosts: tuple[str, ...] | None = LOOPBACK_HOSTS,
               kill_after: float = 30.0, max_queued: int = DEFAULT_MAX_QUEUED,
               max_stored_mb: float = DEFAULT_MAX_STORED_MB) -> Starlette:
    """The Starlette app.

    Parameters
    ----------
    jobs : int
        Plans that run at once (child processes); more wait in a queue.
    max_upload_mb : float
        Largest request body accepted (413 above).
    root : path, optional
        Folder for uploads and job outputs (default: a new temporary folder, removed at exit).
    allowed_hosts : tuple of str or None
        ``Host`` header values accepted (loopback by default, against DNS rebinding); None
        accepts any host (binding to a non-loopback address).
    max_queued : int
        Jobs queued or running at once; a new job beyond it is refused with 503.
    max_stored_mb : float
        Disk of the job folders (uploads and outputs); ended jobs are evicted oldest first
        to make room, and a post that cannot get room is refused with 503.
    """
    static = _static()
    root_dir = Path(tempfile.mkdtemp(prefix="dronemule-serve-")) if root is None else Path(root)
    root_dir.mkdir(parents=True, exist_ok=True)
    manager = JobManager(root_dir, max_running=jobs, kill_after=kill_after,
                         max_queued=max_queued, max_stored_bytes=int(max_stored_mb * 2 ** 20))

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette):
        await manager.start()
        try:
            yield
        finally:
            await manager.close()

    def same_origin(request: Request) -> bool:
        origin = request.headers.get("origin")
        if not origin or origin == "null":
            return origin != "null"
        return urlsplit(origin).netloc == request.headers.get("host", "")

    async def read_upload(request: Request) -> tuple[str, str, bytes, dict[str, str]]:
        """The upload's display name, the suffix of its stored copy, its bytes and the
        other (text) fields of the form."""
        form = await request.form(max_files=1, max_fields=200, max_part_size=1024 * 1024)
        try:
            f = form.get("sensors")
            if not isinstance(f, UploadFile):
                raise InputError("a sensors file is required", field="sensors")
            display = forms.safe_display_name(f.filename)
            data = await f.read()
            fields = text_fields(form, "only the sensors field may be a file", skip="sensors")
        finally:
            await form.close()
        return display, forms.upload_suffix(display), data, fields

    def text_fields(form: Any, file_error: str, skip: str | None = None) -> dict[str, str]:
        """The text fields of a posted form, each once (InputError naming a file field or a
        field given twice)."""
        fields: dict[str, str] = {}
        for k, v in form.multi_items():
            if k == skip:
                continue
            if not isinstance(v, str):
                raise InputError(file_error, field=str(k)[:60])
            if k in fields:
                raise InputError("given twice", field=str(k)[:60])
            fields[k] = v
        return fields

    def store(data: bytes, suffix: str) -> tuple[Path, Path]:
        workdir = manager.new_workdir()
        stored = workdir / f"sensors{suffix}"
        try:
            stored.write_bytes(data)
        except OSError:
            shutil.rmtree(workdir, ignore_errors=True)
            raise
        return workdir, stored

    async def drain(request: Request) -> None:
        """Read a refused post's body to its end without keeping it (the client then reads
        the answer on a clean connection)."""
        with contextlib.suppress(Exception):
            async for _ in request.stream():
                pass

    def hold_or_busy(nbytes: int) -> None:
        if not manager.hold(nbytes):
            raise _Busy("the server's job folders are full (dronemule serve --max-stored-mb "
                        f"{max_stored_mb:g}) with queued and running jobs")

    def abandon(workdir: Path | None, held: int) -> None:
        """Undo an admitted post that did not become a job: its queue place, its held bytes,
        its folder."""
        manager.release()
        manager.unhold(held)
        if workdir is not None:
            shutil.rmtree(workdir, ignore_errors=True)

    def refusal(exc: BaseException, what: str) -> Response:
        """The answer to a post refused by ``exc``: its status, 503 when busy, else 400."""
        if isinstance(exc, HTTPException):
            return _error(exc.status_code, str(exc.detail))
        if isinstance(exc, _Busy):
            return _busy(str(exc), manager.retry_after())
        if isinstance(exc, OSError):
            return _busy(f"cannot store {what} ({exc.strerror or exc})", manager.retry_after())
        return _error(400, " ".join(str(exc).split()))

    async def queue_full(request: Request) -> Response:
        """503 for a post beyond ``--max-queued`` (its body read and dropped)."""
        await drain(request)
        return _busy(f"the server is busy: {manager.max_queued} jobs are queued or running "
                     "(dronemule serve --max-queued)", manager.retry_after())

    async def create(request: Request, kind: str) -> Response:
        if not manager.admit():
            return await queue_full(request)
        workdir, held = None, 0
        try:
            display, suffix, data, fields = await read_upload(request)
            values = forms.convert(kind, fields)
            hold_or_busy(len(data))
            held = len(data)
            workdir, stored = await run_in_threadpool(store, data, suffix)
            spec, notes = await run_in_threadpool(forms.job_spec, kind, values, stored,
                                                  display, workdir / "out")
            job = manager.submit(Job(kind, workdir, stored, display, spec,
                                     job_id=manager.job_id_of(workdir)), held=held)
        except (InputError, _Busy, OSError) as exc:
            abandon(workdir, held)
            return refusal(exc, "the upload")
        except BaseException:
            abandon(workdir, held)
            raise
        job.warnings.extend(notes)
        return JSONResponse({"id": job.id, "status": job.status}, 202)

    def previous(job: Job) -> tuple[bytes, bytes, dict[str, Any]]:
        """The upload and plan.json of a finished plan job, and that plan (read before a
        place is taken for the new job, which may evict the old one)."""
        plan = job.out / "plan.json"
        data, text = job.stored.read_bytes(), plan.read_bytes()
        doc = json.loads(text)
        if not isinstance(doc, dict) or not isinstance(doc.get("sensors"), list) or \
                not isinstance(doc.get("parameters"), dict):
            raise ValueError("not a plan")
        return data, text, doc

    async def continue_plan(request: Request, kind: str) -> Response:
        old = job_or_404(request, kind)
        if old.status not in ("done", "stopped") or old.file("plan.json") is None:
            await drain(request)
            what = "has no plan to continue" if old.finished is not None else \
                "has not finished"
            return _error(409, f"job {old.id} {what} (status {old.status})")
        if not manager.admit():
            return await queue_full(request)
        workdir, held = None, 0
        try:
            form = await request.form(max_files=0, max_fields=50, max_part_size=1024 * 1024)
            try:
                fields = text_fields(form, "no field may be a file here")
            finally:
                await form.close()
            values = forms.convert("continue", fields)
            try:
                data, text, doc = await run_in_threadpool(previous, old)
            except (OSError, ValueError):
                raise HTTPException(409, f"job {old.id} has no plan to continue") from None
            hold_or_busy(len(data) + len(text))
            held = len(data) + len(text)
            workdir, stored = await run_in_threadpool(store, data, old.stored.suffix)
            plan = workdir / "previous.json"
            await run_in_threadpool(plan.write_bytes, text)
            spec, notes = await run_in_threadpool(forms.continue_spec, old.spec, doc, values,
                                                  stored, plan, workdir / "out")
            job = manager.submit(Job("plan", workdir, stored, old.display, spec,
                                     job_id=manager.job_id_of(workdir)), held=held)
        except (InputError, _Busy, OSError, HTTPException) as exc:
            abandon(workdir, held)
            return refusal(exc, "the job")
        except BaseException:
            abandon(workdir, held)
            raise
        job.warnings.extend(notes)
        return JSONResponse({"id": job.id, "status": job.status, "continues": old.id}, 202)

    def job_or_404(request: Request, kind: str) -> Job:
        job = manager.get(request.path_params["job_id"], kind)
        if job is None:
            raise HTTPException(404, "no such job")
        return job

    async def status(request: Request, kind: str) -> Response:
        job = job_or_404(request, kind)
        body = await run_in_threadpool(job.to_api)
        return JSONResponse(body)   # also for a crashed job: this request did not fail

    async def stop(request: Request, kind: str) -> Response:
        job = job_or_404(request, kind)
        manager.stop(job)
        return JSONResponse({"id": job.id, "status": job.status})

    async def file(request: Request, kind: str) -> Response:
        job = job_or_404(request, kind)
        p = job.file(request.path_params["name"])
        if p is None:
            raise HTTPException(404, "no such file")
        return FileResponse(p, media_type=_MEDIA.get(p.suffix, "application/octet-stream"),
                            filename=p.name, content_disposition_type="attachment")

    async def preview(request: Request, kind: str | None = None) -> Response:
        workdir, held = None, 0
        try:
            display, suffix, data, fields = await read_upload(request)
            r = fields.get("range", "").strip()
            try:
                range_m = float(r) if r else None
            except ValueError:
                raise InputError(f"expected a number, got {r[:40]!r}", field="range") from None
            hold_or_busy(len(data))   # the copy lives until the answer (counted meanwhile)
            held = len(data)
            workdir, stored = await run_in_threadpool(store, data, suffix)
            body = await run_in_threadpool(forms.preview, stored, display, range_m)
        except InputError as exc:
            return _error(400, " ".join(str(exc).split()))
        except _Busy as exc:
            return _busy(str(exc), manager.retry_after())
        finally:
            manager.unhold(held)
            if workdir is not None:
                shutil.rmtree(workdir, ignore_errors=True)
        return JSONResponse(body)

    async def options(request: Request) -> Response:
        body = await run_in_threadpool(lambda: {k: forms.options(k) for k in forms.COMMANDS})
        return JSONResponse(body)

    async def static_file(request: Request) -> Response:
        entry = static.get(request.path_params["name"])
        if entry is None:
            raise HTTPException(404, "no such file")
        from ..plotting.html import ASSETS, asset_text

        p, media = entry
        name = request.path_params["name"]
        text = asset_text(name) if name in ASSETS else p.read_text("utf-8")
        return Response(text, media_type=media)

    async def index(request: Request) -> Response:
        p, media = static["index.html"]
        return Response(p.read_text("utf-8"), media_type=media)

    async def http_error(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, HTTPException)
        return _error(exc.status_code, str(exc.detail))

    def bind(fn: Any, kind: str | None, post: bool = False) -> Any:
        """The endpoint of ``fn(request, kind)``; a POST one refuses other origins."""
        async def endpoint(request: Request) -> Response:
            if post and not same_origin(request):
                return _error(403, "cross-origin request refused")
            return await fn(request, kind)
        return endpoint

    routes = [Route("/", index), Route("/static/{name}", static_file),
              Route("/api/options", options),
              Route("/api/preview", bind(preview, None, post=True), methods=["POST"])]
    for kind, base in (("plan", "/api/plans"), ("range", "/api/ranges")):
        routes += [Route(base, bind(create, kind, post=True), methods=["POST"]),
                   Route(base + "/{job_id}", bind(status, kind)),
                   Route(base + "/{job_id}/stop", bind(stop, kind, post=True),
                         methods=["POST"]),
                   Route(base + "/{job_id}/files/{name}", bind(file, kind))]
    routes.append(Route("/api/plans/{job_id}/continue", bind(continue_plan, "plan", post=True),
                        methods=["POST"]))
    middleware = [Middleware(_Headers),
                  Middleware(_BodyLimit, limit=int(max_upload_mb * 2 ** 20))]
    if allowed_hosts is not None:
        middleware.insert(0, Middleware(_HostCheck, allowed=allowed_hosts))
    app = Starlette(routes=routes, middleware=middleware, lifespan=lifespan,
                    exception_handlers={HTTPException: http_error})
    app.state.manager = manager
    app.state.root = root_dir
    return app

