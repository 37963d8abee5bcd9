"""``dronemule serve``: a local web app to load sensors, plan, watch the search and download
the mission files.

The app (:mod:`.app`, Starlette on uvicorn) validates an upload with the same readers and
option parser as the command line (:mod:`.forms`) and runs every plan as a child process
``dronemule plan ... --output JOBDIR`` (:mod:`.jobs`), so its files are exactly the CLI's.
"""

from __future__ import annotations

__all__ = ["create_app"]


def create_app(*args, **kwargs):
    """Build the ASGI app; see :func:`dronemule.web.app.create_app`."""
    from .app import create_app as _create

    return _create(*args, **kwargs)
