"""Run independent trials: on-disk cache, local process pool or Dask cluster, progress bar.

* Cache: one JSON file per finished trial, ``cache_dir/<trial_key>.json`` (the key hashes
  the trial's full parameter dict), written atomically (:mod:`dronemule.io.atomic`) by
  the coordinating process as soon as the trial finishes. An interrupted run resumes where it
  stopped; a changed parameter changes the key of (only) the trials it enters.
* Local: ``concurrent.futures.ProcessPoolExecutor`` with the ``spawn`` start method (safe
  with threads and numba); ``workers=1`` runs in the calling process.
* Dask: ``distributed.Client(address)`` on an existing scheduler (``tcp://host:8786``), or
  a ``distributed.Client``/``LocalCluster`` object passed in (the code path the tests use).
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..io.atomic import atomic_write_text
from .trials import run_trial, trial_key

__all__ = ["DASK_INSTALL", "TrialCache", "RunStats", "require_distributed", "run_trials"]

#: how to get the optional Dask support (``distributed`` is not a default dependency)
DASK_INSTALL = "pip install 'dronemule[dask]'"


def require_distributed() -> Any:
    """The ``distributed`` module, or an InputError naming the ``dask`` extra to install."""
    try:
        import distributed
    except ImportError:
        raise InputError(f"running trials on Dask (--dask) needs the optional Dask support, "
                         f"which is not installed: {DASK_INSTALL}") from None
    return distributed


#: a Dask scheduler address such as ``tcp://host:8786``
DASK_ADDRESS = re.compile(r"^[a-z][a-z0-9+.-]*://[^\s/]+$", re.I)


def check_dask_address(address: str) -> None:
    """InputError unless ``address`` looks like a scheduler address (or the extra is missing)."""
    require_distributed()            # the optional extra first
    if not DASK_ADDRESS.match(address.strip()):
        raise InputError(f"--dask expects a scheduler address like tcp://host:8786, "
                         f"got {address!r}", field="dask")


def dask_client(address: str) -> Any:
    """A ``distributed.Client`` on ``address``; an unreachable scheduler is an InputError."""
    distributed = require_distributed()
    try:
        return distributed.Client(address.strip(), timeout=10)
    except (OSError, TimeoutError) as exc:
        raise InputError(f"cannot reach the Dask scheduler at {address}: {exc}",
                         field="dask") from None


class TrialCache:
    """Directory of ``<key>.json`` trial results."""

    def __init__(self, directory: str | Path) -> None:
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)

    def path(self, key: str) -> Path:
        """The cache file of trial ``key``."""
        return self.dir / f"{key}.json"

    def get(self, key: str) -> dict[str, Any] | None:
        """The cached result, or None if absent or unreadable (then it is recomputed)."""
        p = self.path(key)
        try:
            with p.open("r", encoding="utf-8") as fh:
                data = json.load(fh)
        except (OSError, ValueError):
            return None
        return data if isinstance(data, dict) and data.get("key") == key else None

    def put(self, key: str, result: Mapping[str, Any]) -> Path:
        """Write ``result`` (with its key) atomically: :mod:`dronemule.io.atomic`."""
        data = dict(result)
        data["key"] = key
        return atomic_write_text(self.path(key), json.dumps(data, sort_keys=True,
                                                            allow_nan=False))


class RunStats(dict):
    """``{'total', 'cached', 'computed', 'seconds_computed'}`` of one :func:`run_trials` call."""


def _progress_bar(total: int, initial: int, enabled: bool) -> Any:
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, desc="trials", unit="trial", file=sys.stderr,
                disable=not enabled, dynamic_ncols=True, smoothing=0.1)


def run_trials(tasks: Sequence[Mapping[str, Any]], cache_dir: str | Path, *,
               workers: int | None = None, dask: Any = None, progress: bool = True,
               func: Callable[[Mapping[str, Any]], dict[str, Any]] = run_trial,
               ) -> tuple[dict[str, dict[str, Any]], RunStats]:
    """Compute every task not yet in the cache; return ``({key: result}, stats)``.

    Parameters
    ----------
    tasks : sequence of dict
        Trial parameter dicts (duplicates are computed once).
    cache_dir : path
        Cache directory (created).
    workers : int, optional
        Local worker processes (default: all cores); 1 runs in this process. Ignored with
        ``dask``.
    dask : str or distributed.Client, optional
        Scheduler address (``tcp://host:8786``) or an existing client.
    progress : bool
        tqdm bar on stderr counting finished trials (cached ones count as done).
    func : callable
        The trial function (picklable, module level); :func:`run_trial` by default.
    """
    cache = TrialCache(cache_dir)
    unique: dict[str, Mapping[str, Any]] = {}
    for t in tasks:
        unique.setdefault(trial_key(t), t)
    results: dict[str, dict[str, Any]] = {}
    todo: list[tuple[str, Mapping[str, Any]]] = []
    for k, t in unique.items():
        hit = cache.get(k)
        if hit is not None:
            results[k] = hit
        else:
            todo.append((k, t))
    stats = RunStats(total=len(unique), cached=len(results), computed=0, seconds_computed=0.0)
    bar = _progress_bar(len(unique), len(results), progress)
    try:
        def done(k: str, res: dict[str, Any]) -> None:
            cache.put(k, res)
            results[k] = cache.get(k) or dict(res, key=k)
            stats["computed"] += 1
            stats["seconds_computed"] += float(res.get("seconds", 0.0))
            bar.update(1)

        if not todo:
            pass
        elif dask is not None:
            _run_dask(todo, dask, func, done)
        elif (workers or os.cpu_count() or 1) <= 1 or len(todo) == 1:
            for k, t in todo:
                done(k, func(dict(t)))
        else:
            _run_pool(todo, int(workers or os.cpu_count() or 1), func, done)
    finally:
        bar.close()
    return results, stats


Todo = list[tuple[str, Mapping[str, Any]]]
Done = Callable[[str, dict[str, Any]], None]


def _run_pool(todo: Todo, workers: int, func: Callable[..., dict[str, Any]], done: Done
              ) -> None:
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=ctx) as ex:
        # keep a bounded number of tasks in flight so that an interrupt loses little
        pending: dict[Any, str] = {}
        it = iter(todo)
        limit = 4 * workers

        def fill() -> None:
            for k, t in it:
                pending[ex.submit(func, dict(t))] = k
                if len(pending) >= limit:
                    return

        fill()
        try:
            while pending:
                finished, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                for f in finished:
                    k = pending.pop(f)
                    done(k, f.result())
                fill()
        except BaseException:
            for f in pending:
                f.cancel()
            raise


def _run_dask(todo: Todo, dask: Any, func: Callable[..., dict[str, Any]], done: Done
              ) -> None:
    distributed = require_distributed()
    Client, as_completed = distributed.Client, distributed.as_completed

    own = isinstance(dask, str)
    client = Client(dask) if own else dask
    if not isinstance(client, Client):   # a LocalCluster or similar: wrap it
        client = Client(dask)
        own = True
    try:
        keys = [k for k, _ in todo]
        futs = client.map(func, [dict(t) for _, t in todo], key=[f"trial-{k}" for k in keys],
                          pure=False)
        by_future = dict(zip(futs, keys))
        for f in as_completed(futs):
            done(by_future[f], f.result())
    finally:
        if own:
            client.close()
