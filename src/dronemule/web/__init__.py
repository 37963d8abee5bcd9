"""``dronemule serve``: a local web app to load sensors, plan, watch the search and download
the mission files.

The app (:mod:`.app`, Starlette on uvicorn) checks a posted form in the server, as the
command line checks its options (:mod:`.forms`: the sensors read, the
:class:`~dronemule.mission.planner.PlanOptions` built), and runs every job as a child process
(:mod:`.jobs`, :mod:`.worker`) that calls :func:`~dronemule.mission.planner.plan_mission` (or
the range optimisation) from the job spec (:mod:`.spec`) and writes the files as the command
line does.
"""

from __future__ import annotations

__all__ = ["DEFAULT_MAX_QUEUED", "DEFAULT_MAX_STORED_MB", "create_app"]

#: jobs queued or running at once (``dronemule serve --max-queued``; 503 beyond)
DEFAULT_MAX_QUEUED = 50
#: megabytes of job folders kept (``dronemule serve --max-stored-mb``; see :mod:`.jobs`)
DEFAULT_MAX_STORED_MB = 2000.0


def create_app(*args, **kwargs):
    """Build the ASGI app; see :func:`dronemule.web.app.create_app`."""
    from .app import create_app as _create

    return _create(*args, **kwargs)
