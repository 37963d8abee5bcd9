"""Reproduction of the paper's section V-B figures (``dronemule reproduce``).

>>> from dronemule.experiments import reproduce          # doctest: +SKIP
>>> files = reproduce("out/repro", quick=True)           # doctest: +SKIP
>>> sorted(files)[:2]                                    # doctest: +SKIP
['fig2_energy_vs_range.csv', 'fig2_energy_vs_range.json']

Modules: :mod:`.trials` (one random deployment -> range optimisation), :mod:`.runner`
(cache, process pool, Dask, progress bar), :mod:`.figures` (study definition, aggregation,
CSV/PNG/JSON).
"""

from __future__ import annotations

import platform
import sys
import time
from pathlib import Path
from typing import Any, Mapping

from .figures import FIGURES, Study, study_tasks, write_figures
from .runner import run_trials
from .trials import planner_impl, run_trial

__all__ = ["reproduce", "Study", "FIGURES", "run_trial"]


def reproduce(output: str | Path, quick: bool = False, trials: int | None = None,
              seed: int = 0, workers: int | None = None, dask_address: Any = None,
              progress: bool = True, config: Mapping[str, Any] | None = None
              ) -> dict[str, Path]:
    """Run (or resume) the study and write every figure into ``output``.

    Parameters
    ----------
    output : path
        Output directory; trial results are cached in ``output/cache``.
    quick : bool
        Few trials (same grids and method settings as the full study, so the cache is shared).
    trials : int, optional
        Deployments per data point (default 4 with ``quick``, else 100).
    seed : int
        Base seed; every deployment and planner seed is derived from it and the trial's
        parameters.
    workers : int, optional
        Local worker processes (default: all cores; 1 = in this process).
    dask_address : str or distributed.Client, optional
        Run the trials on an existing Dask cluster instead of the local pool.
    progress : bool
        tqdm progress bar on stderr.
    config : mapping, optional
        Overrides of :class:`Study` fields (grids, N values, K values, iteration budget...).

    Returns
    -------
    dict
        ``{file name: path}`` of everything written (CSV, PNG and JSON of each figure).
    """
    from .. import __version__

    over = dict(config or {})
    if trials is not None:
        over["trials"] = int(trials)
    over["seed"] = int(seed)
    study = Study.preset(quick=quick, **over)
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    tasks = study_tasks(study)
    t0 = time.perf_counter()
    results, stats = run_trials(tasks, out / "cache", workers=workers, dask=dask_address,
                                progress=progress)
    wall = time.perf_counter() - t0
    meta = {"dronemule_version": __version__, "planner_impl": planner_impl(),
            "python": sys.version.split()[0], "platform": platform.platform(),
            "quick": bool(quick), "seed": study.seed, "trials": study.trials,
            "run": {"unique_trials": stats["total"], "cached": stats["cached"],
                    "computed": stats["computed"], "wall_seconds": wall,
                    "cpu_seconds_of_computed_trials": stats["seconds_computed"],
                    "workers": workers, "dask": None if dask_address is None else
                    str(dask_address) if isinstance(dask_address, str) else "client"}}
    written = write_figures(study, results, out, meta=meta)
    reproduce.last_stats = dict(stats, wall_seconds=wall)  # type: ignore[attr-defined]
    return written
