"""The section V-B study: its settings, the trials each figure needs, running them, the files.

:class:`Study` holds every setting of a run (recorded in each sidecar); :func:`study_tasks`
lists the distinct trials of all figures (they share trials); :func:`reproduce` runs the ones
not cached yet (:mod:`.runner`) and :func:`write_figures` turns the results into, for every
figure ``NAME``, ``NAME.csv`` (the :mod:`.statistics` table: means over trials with 95 %
intervals), ``NAME.png`` (:mod:`.plotting`) and ``NAME.json`` (all parameters, seeds, trial
counts and keys, method settings, dronemule version, the figure's summary).
"""

from __future__ import annotations

import csv
import io
import json
import math
import platform
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, NotRequired, TypedDict

import numpy as np

from ..energy.model import Scenario
from ..io.atomic import atomic_write_text
from . import plotting, statistics
from .plotting import METHOD_LABEL
from .runner import run_trials
from .statistics import Results, suffix
from .trials import derive_seed, trial_key, trial_params

__all__ = ["Study", "FIGURES", "study_tasks", "reproduce", "write_figures"]


class _Point(TypedDict):
    """The x value of one point of a figure: the keywords of :meth:`Study.task` it sets."""

    n: int
    snr_db: float
    candidates: NotRequired[int]


FIGURES = ("fig2_energy_vs_range", "fig3a_rstar_vs_n", "fig3a_rstar_vs_n_15db",
           "fig3b_rstar_vs_snr", "fig4_baseline_vs_proposed", "fig5_cost_flops_vs_k")


@dataclass(frozen=True)
class Study:
    """All settings of a reproduction run (recorded in every sidecar)."""

    trials: int = 100
    seed: int = 0
    methods: tuple[str, ...] = ("paper", "best")
    n_values: tuple[int, ...] = (2, 3, 4, 5, 6, 7, 8, 9, 10)
    snr_values_db: tuple[float, ...] = (0.0, 3.0, 6.0, 9.0, 12.0, 15.0)
    k_values: tuple[int, ...] = (4, 8, 16, 32, 64, 128)
    fig2_n: int = 8
    fig2_snr_db: float = 6.0
    fig2_r_max_m: float = 8_000.0
    fig3a_snr_db: tuple[float, ...] = (6.0, 15.0)
    fig3b_n: int = 5
    fig4_snr_db: float = 6.0
    fig5_n: int = 8
    fig5_snr_db: float = 6.0
    candidates: int = 16
    best_iterations: int = 100
    grid_step_m: float = 250.0
    tol_m: float = 5.0
    area_m: float = 20_000.0
    start: tuple[float, float] = (0.0, 10_000.0)
    end: tuple[float, float] = (20_000.0, 10_000.0)
    scenario: Scenario = field(default_factory=Scenario)

    @classmethod
    def preset(cls, quick: bool = False, **overrides: Any) -> Study:
        """The full study, or with ``quick`` few trials (same grids and methods)."""
        base = cls(trials=4) if quick else cls()
        return replace(base, **overrides) if overrides else base

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly settings, the scenario and its derived quantities included."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "scenario"}
        d = json.loads(json.dumps(d))
        d["scenario"] = self.scenario.to_dict()
        d["derived"] = self.scenario.derived()
        return d

    def task(self, *, rep: int, n: int, snr_db: float, method: str,
             candidates: int | None = None) -> dict[str, Any]:
        """The parameter dict of one trial of this study (see :func:`.trials.trial_params`)."""
        return trial_params(seed=self.seed, rep=rep, n=n, snr_db=snr_db, method=method,
                            candidates=self.candidates if candidates is None else candidates,
                            max_iterations=self.best_iterations, scenario=self.scenario,
                            area_m=self.area_m, start=self.start, end=self.end,
                            grid_step_m=self.grid_step_m, grid_fine_max_m=self.fig2_r_max_m,
                            tol_m=self.tol_m)

    def figure_tasks(self, name: str) -> dict[str, list[list[dict[str, Any]]]]:
        """``{method: [[trial params of rep 0..T-1] for each x value]}`` of one figure."""
        reps = range(self.trials)
        out: dict[str, list[list[dict[str, Any]]]] = {}
        for m in self.methods:
            xs: list[_Point]
            if name == "fig2_energy_vs_range":
                xs = [{"n": self.fig2_n, "snr_db": self.fig2_snr_db}]
            elif name == "fig3a_rstar_vs_n":
                xs = [{"n": n, "snr_db": self.fig3a_snr_db[0]} for n in self.n_values]
            elif name == "fig3a_rstar_vs_n_15db":
                xs = [{"n": n, "snr_db": self.fig3a_snr_db[-1]} for n in self.n_values]
            elif name == "fig3b_rstar_vs_snr":
                xs = [{"n": self.fig3b_n, "snr_db": s} for s in self.snr_values_db]
            elif name == "fig4_baseline_vs_proposed":
                xs = [{"n": n, "snr_db": self.fig4_snr_db} for n in self.n_values]
            elif name == "fig5_cost_flops_vs_k":
                if m == "paper":
                    xs = [{"n": self.fig5_n, "snr_db": self.fig5_snr_db, "candidates": k}
                          for k in self.k_values]
                else:   # the best planner has no K: one reference value
                    xs = [{"n": self.fig5_n, "snr_db": self.fig5_snr_db}]
            else:
                raise KeyError(name)
            out[m] = [[self.task(rep=r, method=m, **x) for r in reps] for x in xs]
        return out


def study_tasks(study: Study) -> list[dict[str, Any]]:
    """Every distinct trial of the study, repetition-major (figures share trials: Fig. 2 is
    Fig. 3a's N = 8 point, Fig. 4 reuses Fig. 3a, Fig. 3b's 6 dB point is Fig. 3a's N = 5)."""
    seen: dict[str, dict[str, Any]] = {}
    for name in FIGURES:
        for per_x in study.figure_tasks(name).values():
            for reps in per_x:
                for t in reps:
                    seen.setdefault(trial_key(t), t)
    # repetition-major order: an interrupted run leaves complete repetitions 0..k behind,
    # which a rerun with ``trials=k`` uses without computing anything
    return sorted(seen.values(), key=lambda t: t["rep"])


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
        Run the trials on an existing Dask cluster instead of the local pool (needs the
        ``dronemule[dask]`` extra).
    progress : bool
        tqdm progress bar on stderr.
    config : mapping, optional
        Overrides of :class:`Study` fields (grids, N values, K values, iteration budget...).

    Returns
    -------
    dict
        ``{file name: path}`` of everything written (CSV, PNG and JSON of each figure). The
        run's counts (``total``, ``cached``, ``computed``, ...) are left in
        ``reproduce.last_stats``.
    """
    from .. import __version__

    over = dict(config or {})
    if trials is not None:
        over["trials"] = int(trials)
    over["seed"] = int(seed)
    study = Study.preset(quick=quick, **over)
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results, stats = run_trials(study_tasks(study), out / "cache", workers=workers,
                                dask=dask_address, progress=progress)
    wall = time.perf_counter() - t0
    meta = {"dronemule_version": __version__,
            "python": sys.version.split()[0], "platform": platform.platform(),
            "quick": bool(quick), "seed": study.seed, "trials": study.trials,
            "run": {"unique_trials": stats["total"], "cached": stats["cached"],
                    "computed": stats["computed"], "wall_seconds": wall,
                    "cpu_seconds_of_computed_trials": stats["seconds_computed"],
                    "workers": workers, "dask": None if dask_address is None else
                    str(dask_address) if isinstance(dask_address, str) else "client"}}
    written = write_figures(study, results, out, meta=meta)
    # a documented attribute of this function; mypy does not model function attributes
    reproduce.last_stats = dict(stats, wall_seconds=wall)  # type: ignore[attr-defined]
    return written


# --------------------------------------------------------------------------- files
def _fmt(v: Any) -> str:
    """A CSV cell: integers as integers, floats by repr, None and non-finite as nan."""
    if isinstance(v, (bool, np.bool_, int, np.integer)):
        return str(int(v))
    if v is None:
        return "nan"
    x = float(v)
    return repr(x) if math.isfinite(x) else "nan"


def _write_csv(path: Path, columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> Path:
    buf = io.StringIO()
    wr = csv.writer(buf)
    wr.writerow(columns)
    for row in rows:
        wr.writerow([_fmt(row.get(c)) for c in columns])
    return atomic_write_text(path, buf.getvalue())


def _json_clean(x: Any) -> Any:
    """Strict-JSON form: non-finite floats as null, numpy scalars as Python ones."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {str(k): _json_clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_clean(v) for v in x]
    if isinstance(x, np.generic):
        return _json_clean(x.item())
    return x


def _write_json(path: Path, data: Mapping[str, Any]) -> Path:
    return atomic_write_text(path, json.dumps(_json_clean(dict(data)), indent=2,
                                              sort_keys=True, allow_nan=False) + "\n")


def _figure(study: Study, name: str, R: Results, png: Path
            ) -> tuple[statistics.Table, dict[str, Any]]:
    """The table of figure ``name``, its PNG drawn, and the sidecar fields of that figure."""
    if name == "fig2_energy_vs_range":
        table = statistics.energy_table(R, study.fig2_r_max_m)
        plotting.plot_energy(study, table[1], table[2], png)
        term_note = ("e_sensors_j is the unweighted sensor term E_s(r) of ONE sensor "
                     "(sensor_term='per_sensor'); cost_j = lam * e_sensors_j + e_uav_j"
                     if study.scenario.cost.sensor_term == "per_sensor" else
                     "e_sensors_j = N E_s(r) (sensor_term='sum'); cost_j = lam*e_sensors_j"
                     "+e_uav_j")
        return table, dict(n=study.fig2_n, snr_db=study.fig2_snr_db,
                           r_max_m=study.fig2_r_max_m, columns_note=term_note)
    if name in ("fig3a_rstar_vs_n", "fig3a_rstar_vs_n_15db"):
        snr = study.fig3a_snr_db[0] if name == "fig3a_rstar_vs_n" else study.fig3a_snr_db[-1]
        table = statistics.rstar_table("n", study.n_values, R)
        low = min(min(r[f"feasible_fraction{suffix(m)}"] for r in table[1]) for m in R)
        note = ("r* averaged over the feasible draws only (a biased subset; "
                "see the feasible fraction)" if low < 1.0 else None)
        plotting.plot_rstar("n", table[1], list(R), png,
                            f"Fig. 3(a): $r^*$ vs N at target SNR {snr:g} dB "
                            f"({study.trials} deployments, 95% CI)", "number of sensors N",
                            note, show_rs=True)
        return table, dict(snr_db=snr, averaging="r* averaged over feasible draws only")
    if name == "fig3b_rstar_vs_snr":
        table = statistics.rstar_table("snr_db", study.snr_values_db, R)
        plotting.plot_rstar("snr_db", table[1], list(R), png,
                            f"Fig. 3(b): $r^*$ vs target SNR, N = {study.fig3b_n} "
                            f"({study.trials} deployments, 95% CI)", "target SNR (dB)",
                            None, show_rs=True)
        return table, dict(n=study.fig3b_n, averaging="r* averaged over feasible draws only")
    if name == "fig4_baseline_vs_proposed":
        table = statistics.saving_table(study.n_values, R, study.scenario.uav.e_max_j)
        plotting.plot_saving(study, table[1], list(R), png)
        return table, dict(snr_db=study.fig4_snr_db,
                           columns_note="e_baseline_j = c D(0) over all draws (may exceed "
                                        "E_max); e_proposed_j = E_uav(D(r*)) over feasible "
                                        "draws; saving_* paired per draw")
    if name == "fig5_cost_flops_vs_k":
        table = statistics.k_table(study.k_values, R, study.trials)
        plotting.plot_k(study, table[1], png)
        return table, dict(n=study.fig5_n, snr_db=study.fig5_snr_db,
                           columns_note="cost_j: mean C(r*) over the draws feasible for "
                                        "every K and for best (n_paired); flops: FLOPs of "
                                        "the paper's DP solve that produced the r* path")
    raise KeyError(name)


def write_figures(study: Study, results: Mapping[str, dict[str, Any]], out: Path, *,
                  meta: Mapping[str, Any]) -> dict[str, Path]:
    """Aggregate the trial results (``{trial key: result}``) into every figure's files."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    base_meta = {"study": study.to_dict(), **meta,
                 "methods": {"paper": {"candidates": study.candidates,
                                       "description": METHOD_LABEL["paper"]},
                             "best": {"max_iterations": study.best_iterations,
                                      "description": METHOD_LABEL["best"]}},
                 "ci": "Student-t 95% interval of the mean over trials; Wilson 95% for "
                       "fractions",
                 "deployment_seeds": {
                     "rule": "derive_seed('deployment', seed, rep): sha256 of the JSON list; "
                             "the N sensors are the first N points of that stream",
                     "seeds": [derive_seed("deployment", study.seed, r)
                               for r in range(study.trials)]},
                 "sensor_term": study.scenario.cost.sensor_term}
    for name in FIGURES:
        tasks = study.figure_tasks(name)
        R = {m: [[results[trial_key(t)] for t in reps] for reps in per_x]
             for m, per_x in tasks.items()}
        (cols, rows, summary), fig_meta = _figure(study, name, R, out / f"{name}.png")
        written[f"{name}.csv"] = _write_csv(out / f"{name}.csv", cols, rows)
        written[f"{name}.png"] = out / f"{name}.png"
        sidecar = {"figure": name,
                   "trial_keys": {m: [[trial_key(t) for t in reps] for reps in per_x]
                                  for m, per_x in tasks.items()},
                   **fig_meta, "summary": summary}
        written[f"{name}.json"] = _write_json(out / f"{name}.json", {**base_meta, **sidecar})
    return written
