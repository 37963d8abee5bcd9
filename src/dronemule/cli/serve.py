"""``dronemule serve``: the local web app (plan in the browser, download the mission files)."""

from __future__ import annotations

import argparse
import ipaddress
import socket
from typing import Any

from ..errors import InputError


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
                   help="largest upload accepted (default 20 MB)")
    p.set_defaults(func=run)


def _is_loopback(host: str) -> bool:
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
    loopback = _is_loopback(args.host)
    if not loopback:
        warn(f"listening on {args.host}: anyone who can reach this address can upload files "
             "and run plans (no authentication); the default 127.0.0.1 is this machine only")
    sock = _bind(args.host, args.port)
    port = sock.getsockname()[1]
    app = create_app(jobs=args.jobs, max_upload_mb=args.max_upload_mb,
                     allowed_hosts=LOOPBACK_HOSTS if loopback else None)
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
