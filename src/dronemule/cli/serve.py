"""``dronemule serve``: the local web app (plan in the browser, download the mission files).

Bounds under load (see :mod:`dronemule.web.jobs`):

* ``--jobs N`` (default 1): plans that run at once, each in a child process;
* ``--max-queued N`` (default 50): jobs queued or running at once; a new plan or range job
  beyond it gets HTTP 503 with ``Retry-After`` (seconds) and a JSON error, and its upload is
  neither read nor stored;
* ``--max-upload-mb MB`` (default 20): largest request body (413 above);
* ``--max-stored-mb MB`` (default 2000): disk of the job folders (uploads and outputs). Before
  an upload is stored, ended jobs are evicted oldest first (folder removed, id then 404) until
  it fits; queued and running jobs are never evicted, and a post they leave no room for gets
  503 with ``Retry-After``.

A job whose planner process crashes (killed, or an unexpected exit code) is answered by its
status request with HTTP 200, ``"status": "failed"`` and the message; the server goes on.
"""

from __future__ import annotations

import argparse
import ipaddress
import socket
from typing import Any

from ..errors import InputError
from ..web import DEFAULT_MAX_QUEUED, DEFAULT_MAX_STORED_MB


def register(sub: Any) -> None:
    """Add the ``serve`` sub-command."""
    p = sub.add_parser("serve", help="start the local web app",
                       description="Serve a web page to load sensors, plan, watch the search, "
                                   "stop it and download the mission files (JSON API under "
                                   "/api; see the README).")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8765, help="port (default 8765; 0: a free one)")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="plans that run at once (default 1; more wait in a queue)")
    p.add_argument("--max-upload-mb", type=float, default=20.0, metavar="MB",
                   help="largest upload accepted (default 20 MB; 413 above)")
    p.add_argument("--max-queued", type=int, default=DEFAULT_MAX_QUEUED, metavar="N",
                   help=f"jobs queued or running at once (default {DEFAULT_MAX_QUEUED}); a new "
                        "job beyond it gets HTTP 503 with Retry-After and its upload is not "
                        "stored")
    p.add_argument("--max-stored-mb", type=float, default=DEFAULT_MAX_STORED_MB, metavar="MB",
                   help=f"disk for the jobs' uploads and outputs (default "
                        f"{DEFAULT_MAX_STORED_MB:g} MB): ended jobs are evicted oldest first "
                        "to make room, never a queued or running one; a post that still "
                        "does not fit gets HTTP 503 with Retry-After")
    p.set_defaults(func=run)


def is_loopback(host: str) -> bool:
    """Whether ``host`` is this machine only (a loopback address or ``localhost``)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _bind(host: str, port: int) -> socket.socket:
    try:
        infos = socket.getaddrinfo(host.strip("[]"), port, type=socket.SOCK_STREAM,
                                   flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise InputError(f"cannot resolve {host!r}: {exc.strerror}", field="host") from None
    family, kind, proto, _, addr = infos[0]
    sock = socket.socket(family, kind, proto)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(addr)
    except OSError as exc:
        sock.close()
        raise InputError(f"cannot listen on {host}:{port}: {exc.strerror}", field="port") \
            from None
    sock.listen(128)
    sock.set_inheritable(True)
    return sock


def run(args: argparse.Namespace) -> int:
    """Run the server until Ctrl-C; returns the exit code."""
    import uvicorn

    from ..web.app import LOOPBACK_HOSTS, create_app
    from .common import positive, warn

    if not 0 <= args.port <= 65535:
        raise InputError(f"--port must be in 0..65535, got {args.port}", field="port")
    if args.jobs < 1:
        raise InputError(f"--jobs must be >= 1, got {args.jobs}", field="jobs")
    positive("max-upload-mb", args.max_upload_mb)
    if args.max_queued < 1:
        raise InputError(f"--max-queued must be >= 1, got {args.max_queued}", field="max-queued")
    positive("max-stored-mb", args.max_stored_mb)
    if args.max_stored_mb < args.max_upload_mb:
        raise InputError(f"--max-stored-mb ({args.max_stored_mb:g}) must be at least "
                         f"--max-upload-mb ({args.max_upload_mb:g})", field="max-stored-mb")
    loopback = is_loopback(args.host)
    if not loopback:
        warn(f"listening on {args.host}: anyone who can reach this address can upload files "
             "and run plans (no authentication); the default 127.0.0.1 is this machine only")
    sock = _bind(args.host, args.port)
    port = sock.getsockname()[1]
    app = create_app(jobs=args.jobs, max_upload_mb=args.max_upload_mb,
                     allowed_hosts=LOOPBACK_HOSTS if loopback else None,
                     max_queued=args.max_queued, max_stored_mb=args.max_stored_mb)
    shown = f"[{args.host.strip('[]')}]" if ":" in args.host else args.host
    print(f"dronemule serve: http://{shown}:{port}/ (Ctrl-C to stop)", flush=True)
    config = uvicorn.Config(app, log_level="warning", access_log=False, lifespan="on",
                            timeout_graceful_shutdown=5)
    server = uvicorn.Server(config)
    try:
        server.run(sockets=[sock])
    except KeyboardInterrupt:  # uvicorn re-raises Ctrl-C after its graceful shutdown
        pass
    finally:
        sock.close()
    print("dronemule serve: stopped", flush=True)
    return 0
