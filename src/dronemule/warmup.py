"""Compile (and cache) every numba kernel once, so no timed run pays for JIT compilation.

``make setup`` runs ``python -m dronemule.warmup`` after installing, a pip user runs
``dronemule warmup``; numba keeps the machine code in ``__pycache__`` (``cache=True``), so later
processes load it in milliseconds. Until then the first planning command of a process compiles
the kernels itself (about a minute): :func:`note_if_cold` says so on stderr, once.
"""

from __future__ import annotations

import hashlib
import os
import sys
import time
from pathlib import Path
from typing import Any, TextIO

#: the package folder as numba sees it (``os.path.abspath`` of the module files, no symlinks
#: resolved: numba derives its cache sub-folders from that path)
PACKAGE_DIR = Path(os.path.dirname(os.path.abspath(__file__)))

#: the sub-commands whose first run in a cold process compiles numba kernels
PLANNING_COMMANDS = frozenset({"plan", "demo", "cetsp", "range", "reproduce", "sorties"})

NOTE = ("note: compiling the numba kernels once (about a minute; `dronemule warmup` does it "
        "ahead)\n")

_noted = False


def _writable(folder: Path) -> bool:
    """Whether numba could write its cache in ``folder`` (or create it)."""
    target = folder if folder.exists() else folder.parent
    return os.access(target, os.W_OK | os.X_OK)


def _subpath(folder: Path) -> str:
    """numba's sub-folder of a user-wide cache for the modules of ``folder``."""
    return f"{folder.name}_{hashlib.sha1(str(folder).encode()).hexdigest()}"


def _user_cache_dir() -> Path | None:
    """numba's user-wide cache folder (where it goes when ``__pycache__`` is read-only)."""
    try:
        from numba.misc.appdirs import AppDirs
    except ImportError:
        return None
    return Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)


def cache_locations(root: Path | None = None) -> list[Path]:
    """Where numba keeps (or would keep) the cached kernels of each package folder under
    ``root``, following numba's own order: ``NUMBA_CACHE_DIR`` when set, else the folder's
    ``__pycache__`` when writable, else the user-wide cache."""
    root = PACKAGE_DIR if root is None else root
    folders = [root, *sorted(p.parent for p in root.rglob("__init__.py") if p.parent != root)]
    env = os.environ.get("NUMBA_CACHE_DIR")
    user: Path | None = None
    out: list[Path] = []
    for folder in folders:
        if env:
            out.append(Path(env) / _subpath(folder))
        elif _writable(folder / "__pycache__"):
            out.append(folder / "__pycache__")
        else:
            user = user or _user_cache_dir()
            if user is not None:
                out.append(user / _subpath(folder))
    return out


def cache_is_warm(root: Path | None = None) -> bool:
    """Whether numba has cached kernels of the package (an index file ``*.nbi``, which it
    writes with every compiled kernel): a stat and a listing per package folder, no numba
    import unless ``__pycache__`` is read-only."""
    return any(next(loc.glob("*.nbi"), None) is not None
               for loc in cache_locations(root) if loc.is_dir())


def note_if_cold(args: Any = None, stream: TextIO | None = None) -> bool:
    """Print :data:`NOTE` on stderr once per process when a planning sub-command is about to
    compile the kernels (no cached kernels yet); returns whether it printed. ``args`` is the
    CLI's namespace (its ``command``; nothing printed with ``--quiet``), ``None`` for any."""
    global _noted
    if _noted or (args is not None and (getattr(args, "command", None) not in PLANNING_COMMANDS
                                        or getattr(args, "quiet", False))):
        return False
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0") or cache_is_warm():
        return False
    _noted = True
    out = sys.stderr if stream is None else stream
    out.write(NOTE)
    out.flush()
    return True


def warm_up() -> float:
    """Solve a few tiny problems with every method and backend; returns the seconds taken."""
    import numpy as np

    from .planning.core.problem import Problem
    from .planning.core.stop import MaxIterations
    from .planning.flight.solve import solve

    t = time.perf_counter()
    rng = np.random.default_rng(0)
    c = rng.uniform(0, 100, (40, 2))
    r = rng.uniform(0, 12, 40)
    r[:3] = 0.0
    for closed in (False, True):
        pr = Problem.from_points(c, r, (0.0, 50.0), None if closed else (100.0, 50.0),
                                 closed=closed)
        for method in ("paper", "exact", "best"):
            for backend in ("ortools", "greedy"):
                solve(pr, method, stop=MaxIterations(30), tsp_backend=backend)
    big = rng.uniform(0, 1000, (400, 2))
    solve(Problem.from_points(big, 15.0, (0.0, 0.0), None), "best", stop=MaxIterations(20))
    # the proxy reduction of heavy overlap (gated off at this size unless forced)
    from .planning.search import SearchParams
    solve(Problem.from_points(big, 40.0, (0.0, 0.0), None), "best", stop=MaxIterations(5),
          params=SearchParams(reduce_min_disks=0, reduce_min_overlap=0.0))
    # the sweep start and the windows of dense instances (gated off at this size unless forced)
    solve(Problem.from_points(big, 120.0, (0.0, 0.0), None), "best", stop=MaxIterations(5),
          params=SearchParams(reduce_min_disks=0, reduce_min_overlap=0.0, window_iterations=5))
    # the upload kernels: time in range (A1) and the collection schedule with holds
    from .energy.upload import a1_check
    from .planning.uploads.timeline import schedule

    res = solve(pr, "exact")
    a1_check(res.path, pr.centers, pr.radii, 16.7, 1.4)
    for k in (1, 3):
        schedule(res.path, pr.centers, pr.radii, np.full(pr.n, 1.4), 16.7, channels=k)
    # the zone router's kernels: a wall and a notched fence, small and many queries
    from .planning.core.zones import Zones

    wall = np.array([[40.0, -20.0], [60.0, -20.0], [60.0, 80.0], [40.0, 80.0]])
    fence = np.array([[-20.0, -40.0], [120.0, -40.0], [120.0, 140.0], [50.0, 120.0],
                      [-20.0, 140.0]])
    keep = (c[:, 0] < 35) | (c[:, 0] > 65)     # no sensor in the wall (with its buffer)
    zoned = Problem.from_points(c[keep], np.maximum(r[keep], 1.0), (0.0, 50.0),
                                (100.0, 50.0)).with_zones(Zones((wall,), fence=fence,
                                                                buffer_m=1.0))
    for method in ("paper", "exact", "best"):
        solve(zoned, method, stop=MaxIterations(5))
    q = rng.uniform(-10, 110, (20_000, 2))
    rt = zoned.zones.router  # type: ignore[union-attr]
    q = q[rt.allowed(q)]
    rt.distances(q[: len(q) // 2], q[len(q) // 2: 2 * (len(q) // 2)])
    return time.perf_counter() - t


if __name__ == "__main__":
    print(f"dronemule: numba kernels compiled and cached in {warm_up():.1f} s")
