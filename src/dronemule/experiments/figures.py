"""The study of section V-B: which trials each figure needs, aggregation, CSV, PNG, sidecar.

Every figure ``NAME`` is written as ``NAME.csv`` (means over trials with 95 % confidence
intervals), ``NAME.png`` and ``NAME.json`` (all parameters, seeds, trial counts and keys,
method settings, dronemule version). Columns of the ``best`` planner carry a ``_best`` suffix.

Confidence intervals: Student-t 95 % interval of the mean over trials (nan with < 2 values);
feasible fractions get a Wilson 95 % interval.
"""

from __future__ import annotations

import csv
import json
import math
import os
import tempfile
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
from scipy import stats as sps

from ..energy.model import Scenario
from .trials import derive_seed, trial_key, trial_params

__all__ = ["Study", "FIGURES", "study_tasks", "write_figures", "mean_ci", "wilson"]

FIGURES = ("fig2_energy_vs_range", "fig3a_rstar_vs_n", "fig3a_rstar_vs_n_15db",
           "fig3b_rstar_vs_snr", "fig4_baseline_vs_proposed", "fig5_cost_flops_vs_k")
METHOD_LABEL = {"paper": "paper (TSP order + K-point DP)", "best": "best (anytime route search)"}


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
    def preset(cls, quick: bool = False, **overrides: Any) -> "Study":
        """The full study, or with ``quick`` few trials (same grids and methods)."""
        base = cls(trials=4) if quick else cls()
        return replace(base, **overrides) if overrides else base

    def to_dict(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "scenario"}
        d = json.loads(json.dumps(d))
        d["scenario"] = self.scenario.to_dict()
        d["derived"] = self.scenario.derived()
        return d

    # ------------------------------------------------------------------ tasks
    def task(self, *, rep: int, n: int, snr_db: float, method: str,
             candidates: int | None = None) -> dict[str, Any]:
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
            if name == "fig2_energy_vs_range":
                xs = [dict(n=self.fig2_n, snr_db=self.fig2_snr_db)]
            elif name == "fig3a_rstar_vs_n":
                xs = [dict(n=n, snr_db=self.fig3a_snr_db[0]) for n in self.n_values]
            elif name == "fig3a_rstar_vs_n_15db":
                xs = [dict(n=n, snr_db=self.fig3a_snr_db[-1]) for n in self.n_values]
            elif name == "fig3b_rstar_vs_snr":
                xs = [dict(n=self.fig3b_n, snr_db=s) for s in self.snr_values_db]
            elif name == "fig4_baseline_vs_proposed":
                xs = [dict(n=n, snr_db=self.fig4_snr_db) for n in self.n_values]
            elif name == "fig5_cost_flops_vs_k":
                if m == "paper":
                    xs = [dict(n=self.fig5_n, snr_db=self.fig5_snr_db, candidates=k)
                          for k in self.k_values]
                else:   # the best planner has no K: one reference value
                    xs = [dict(n=self.fig5_n, snr_db=self.fig5_snr_db)]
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


# --------------------------------------------------------------------------- statistics
def mean_ci(values: Iterable[float], level: float = 0.95) -> tuple[int, float, float, float]:
    """``(count, mean, ci_low, ci_high)``: Student-t interval of the mean (nan if < 2)."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    n = int(v.size)
    if n == 0:
        return 0, math.nan, math.nan, math.nan
    m = float(v.mean())
    if n < 2:
        return n, m, math.nan, math.nan
    half = float(sps.t.ppf(0.5 + level / 2, n - 1) * v.std(ddof=1) / math.sqrt(n))
    return n, m, m - half, m + half


def wilson(k: int, n: int, level: float = 0.95) -> tuple[float, float, float]:
    """``(fraction, low, high)``: Wilson score interval of a binomial proportion."""
    if n == 0:
        return math.nan, math.nan, math.nan
    z = float(sps.norm.ppf(0.5 + level / 2))
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return p, max(0.0, mid - half), min(1.0, mid + half)


# --------------------------------------------------------------------------- writing helpers
def _fmt(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(int(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if v is None:
        return "nan"
    x = float(v)
    return repr(x) if math.isfinite(x) else "nan"


def _atomic_write(path: Path, write) -> Path:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def _write_csv(path: Path, columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> Path:
    def w(p: Path) -> None:
        with p.open("w", newline="", encoding="utf-8") as fh:
            wr = csv.writer(fh)
            wr.writerow(columns)
            for row in rows:
                wr.writerow([_fmt(row.get(c)) for c in columns])
    return _atomic_write(path, w)


def _write_json(path: Path, data: Mapping[str, Any]) -> Path:
    def clean(x: Any) -> Any:
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {str(k): clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if isinstance(x, np.generic):
            return clean(x.item())
        return x

    def w(p: Path) -> None:
        p.write_text(json.dumps(clean(dict(data)), indent=2, sort_keys=True, allow_nan=False)
                     + "\n", encoding="utf-8")
    return _atomic_write(path, w)


def _suffix(method: str) -> str:
    return "" if method == "paper" else f"_{method}"


def _new_figure(size=(6.4, 4.4)):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    return _atomic_write(path, lambda p: fig.savefig(p, dpi=150, format="png"))


_STYLE = {"paper": dict(color="C0", marker="o", ls="-"),
          "best": dict(color="C3", marker="s", ls="--")}


def _errband(ax, x, y, lo, hi, method: str, label: str) -> None:
    st = _STYLE.get(method, dict(color="C2", marker="^", ls=":"))
    x, y, lo, hi = (np.asarray(a, float) for a in (x, y, lo, hi))
    ax.plot(x, y, color=st["color"], marker=st["marker"], ls=st["ls"], ms=4, lw=1.6,
            label=label)
    ok = np.isfinite(lo) & np.isfinite(hi)
    if ok.any():
        ax.fill_between(x[ok], lo[ok], hi[ok], color=st["color"], alpha=0.15, lw=0)


# --------------------------------------------------------------------------- aggregation
def _results(tasks: list[list[dict]], res: Mapping[str, dict]) -> list[list[dict]]:
    return [[res[trial_key(t)] for t in reps] for reps in tasks]


def _fig2(study: Study, R: Mapping[str, list[list[dict]]]):
    rows: dict[float, dict[str, Any]] = {}
    summary: dict[str, Any] = {}
    r_lim = study.fig2_r_max_m + 1e-6
    for m, per_x in R.items():
        trials = per_x[0]
        sfx = _suffix(m)
        r = np.asarray(trials[0]["grid"]["r_m"])
        sel = r <= r_lim
        r = r[sel]
        arr = {q: np.array([np.asarray(t["grid"][q])[sel] for t in trials])
               for q in ("distance_m", "e_uav_j", "e_sensors_j", "cost_j")}
        for i, ri in enumerate(r):
            row = rows.setdefault(float(ri), {"r_m": float(ri)})
            for q, name in (("distance_m", "distance"), ("e_uav_j", "e_uav"),
                            ("e_sensors_j", "e_sensors"), ("cost_j", "cost")):
                cnt, mu, lo, hi = mean_ci(arr[q][:, i])
                unit = "m" if q == "distance_m" else "j"
                row[f"{name}_{unit}{sfx}"] = mu
                row[f"{name}_ci_low_{unit}{sfx}"] = lo
                row[f"{name}_ci_high_{unit}{sfx}"] = hi
        mono_uav = bool(np.all(np.diff(arr["e_uav_j"], axis=1) <= 1e-9 * np.abs(arr["e_uav_j"][:, 1:]) + 1e-9))
        imin = np.argmin(arr["cost_j"], axis=1)
        mean_cost = arr["cost_j"].mean(axis=0)
        feas = [t for t in trials if t["feasible"]]
        summary[m] = {
            "trials": len(trials),
            "per_trial_e_uav_non_increasing": mono_uav,
            "mean_curve_argmin_r_m": float(r[int(np.argmin(mean_cost))]),
            "interior_minimum_fraction": float(np.mean((imin > 0) & (imin < r.size - 1))),
            "r_star_mean_m": mean_ci(t["r_star_m"] for t in feas)[1],
            "feasible_fraction": len(feas) / len(trials),
            "r_uav_min_mean_m": mean_ci(t["r_uav_min_m"] for t in trials)[1],
            "r_s_max_m": trials[0]["r_s_max_m"],
        }
    cols = ["r_m"]
    for m in R:
        sfx = _suffix(m)
        for name, unit in (("e_uav", "j"), ("e_sensors", "j"), ("cost", "j"), ("distance", "m")):
            cols += [f"{name}_{unit}{sfx}", f"{name}_ci_low_{unit}{sfx}",
                     f"{name}_ci_high_{unit}{sfx}"]
    return cols, [rows[k] for k in sorted(rows)], summary


def _plot_fig2(study: Study, rows, summary, path: Path) -> Path:
    lam = study.scenario.cost.lam
    term = study.scenario.cost.sensor_term
    fig = _new_figure((7.0, 4.8))
    ax = fig.add_subplot(1, 1, 1)
    r = np.array([row["r_m"] for row in rows]) / 1e3
    col = lambda k: np.array([row.get(k, math.nan) for row in rows], float) / 1e3  # noqa: E731
    for m, (cu, cs, ct) in {"paper": ("C0", "C1", "k"), "best": ("C9", "C5", "C3")}.items():
        if m not in summary:
            continue
        s = _suffix(m)
        ls = "-" if m == "paper" else "--"
        tag = f" [{m}]"
        for q, c, lab in (("e_uav", cu, r"UAV $E_{\rm uav}$"), ("cost", ct, r"total $C(r)$")):
            ax.plot(r, col(f"{q}_j{s}"), ls, color=c, lw=1.8, label=lab + tag)
            ax.fill_between(r, col(f"{q}_ci_low_j{s}"), col(f"{q}_ci_high_j{s}"), color=c,
                            alpha=0.15, lw=0)
        if m == "paper":
            s_lab = r"$\lambda N E_s$" if term == "sum" else r"$\lambda E_s$"
            ax.plot(r, lam * col(f"e_sensors_j{s}"), "-", color=cs, lw=1.8,
                    label=f"sensors {s_lab}")
        rs = summary[m]["r_star_mean_m"]
        if math.isfinite(rs):
            ax.axvline(rs / 1e3, color=ct, ls=":", lw=1.0,
                       label=f"mean per-draw $r^*$ = {rs / 1e3:.2f} km [{m}]")
    ax.axhline(study.scenario.uav.e_max_j / 1e3, color="C3", ls="-.", lw=0.9,
               label=r"$E_{\rm uav}^{\max}$")
    t = summary[next(iter(summary))]["trials"]
    ax.set_title(f"Fig. 2: N = {study.fig2_n}, SNR {study.fig2_snr_db:g} dB, "
                 f"$\\lambda$ = {lam:g}, {term.replace('_', ' ')}; mean of {t} deployments, "
                 "95% CI", fontsize=9)
    ax.set_xlabel("communication range r (km)")
    ax.set_ylabel("energy (kJ)")
    ax.set_xlim(0, study.fig2_r_max_m / 1e3)
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper right", framealpha=0.9)
    return _save(fig, path)


def _rstar_table(xname: str, xs: Sequence[float], R: Mapping[str, list[list[dict]]]):
    rows = [{xname: x} for x in xs]
    summary: dict[str, Any] = {}
    for m, per_x in R.items():
        s = _suffix(m)
        summary[m] = []
        for row, trials in zip(rows, per_x):
            feas = [t for t in trials if t["feasible"]]
            cnt, mu, lo, hi = mean_ci(t["r_star_m"] for t in feas)
            fr, flo, fhi = wilson(len(feas), len(trials))
            row.update({f"r_star_m{s}": mu, f"ci_low_m{s}": lo, f"ci_high_m{s}": hi,
                        f"feasible_fraction{s}": fr, f"feasible_ci_low{s}": flo,
                        f"feasible_ci_high{s}": fhi, f"n_feasible{s}": len(feas),
                        f"trials{s}": len(trials),
                        f"r_uav_min_m{s}": mean_ci(t["r_uav_min_m"] for t in trials)[1],
                        f"r_s_max_m{s}": trials[0]["r_s_max_m"]})
            summary[m].append({xname: row[xname], "r_star_m": mu, "feasible": len(feas),
                               "trials": len(trials)})
    cols = [xname]
    for m in R:
        s = _suffix(m)
        cols += [f"r_star_m{s}", f"ci_low_m{s}", f"ci_high_m{s}", f"feasible_fraction{s}",
                 f"feasible_ci_low{s}", f"feasible_ci_high{s}", f"n_feasible{s}", f"trials{s}",
                 f"r_uav_min_m{s}", f"r_s_max_m{s}"]
    return cols, rows, summary


def _plot_rstar(study: Study, xname: str, rows, methods, path: Path, title: str,
                xlabel: str, note: str | None, show_rs: bool) -> Path:
    fig = _new_figure((6.4, 4.6))
    ax = fig.add_subplot(1, 1, 1)
    x = np.array([row[xname] for row in rows], float)
    for m in methods:
        s = _suffix(m)
        g = lambda k: np.array([row[k] for row in rows], float)  # noqa: E731
        _errband(ax, x, g(f"r_star_m{s}") / 1e3, g(f"ci_low_m{s}") / 1e3,
                 g(f"ci_high_m{s}") / 1e3, m, f"$r^*$ {METHOD_LABEL.get(m, m)}")
    if show_rs:
        ax.plot(x, np.array([row["r_s_max_m"] for row in rows], float) / 1e3, ":", color="C7",
                lw=1.2, label=r"$r_s^*$ (peak power limit)")
    ax2 = ax.twinx()
    for m in methods:
        s = _suffix(m)
        ax2.plot(x, [row[f"feasible_fraction{s}"] for row in rows], ":",
                 color=_STYLE.get(m, {}).get("color", "C2"), marker="x", ms=4, lw=0.9,
                 alpha=0.7, label=f"feasible fraction [{m}]")
    ax2.set_ylim(0, 1.05)
    ax2.set_ylabel("fraction of draws with a feasible r", fontsize=8)
    ax.set_title(title if not note else f"{title}\n{note}", fontsize=9)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("optimal range $r^*$ (km)")
    ax.grid(True, alpha=0.3)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="best", framealpha=0.9)
    return _save(fig, path)


def _fig4(study: Study, R: Mapping[str, list[list[dict]]]):
    rows = [{"n": n} for n in study.n_values]
    summary: dict[str, Any] = {}
    for m, per_x in R.items():
        s = _suffix(m)
        summary[m] = []
        for row, trials in zip(rows, per_x):
            feas = [t for t in trials if t["feasible"]]
            _, b, blo, bhi = mean_ci(t["e_uav0_j"] for t in trials)
            _, p, plo, phi = mean_ci(t["e_uav_j"] for t in feas)
            _, sv, svlo, svhi = mean_ci(t["e_uav0_j"] - t["e_uav_j"] for t in feas)
            _, sf, sflo, sfhi = mean_ci(1.0 - t["e_uav_j"] / t["e_uav0_j"] for t in feas)
            over = float(np.mean([t["e_uav0_j"] > study.scenario.uav.e_max_j for t in trials]))
            row.update({f"e_baseline_j{s}": b, f"e_baseline_ci_low_j{s}": blo,
                        f"e_baseline_ci_high_j{s}": bhi, f"e_proposed_j{s}": p,
                        f"e_proposed_ci_low_j{s}": plo, f"e_proposed_ci_high_j{s}": phi,
                        f"saving_j{s}": sv, f"saving_ci_low_j{s}": svlo,
                        f"saving_ci_high_j{s}": svhi, f"saving_fraction{s}": sf,
                        f"saving_fraction_ci_low{s}": sflo, f"saving_fraction_ci_high{s}": sfhi,
                        f"baseline_over_emax_fraction{s}": over,
                        f"feasible_fraction{s}": len(feas) / len(trials),
                        f"trials{s}": len(trials)})
            summary[m].append({"n": row["n"], "e_baseline_j": b, "e_proposed_j": p,
                               "saving_j": sv, "saving_fraction": sf})
    cols = ["n"]
    for m in R:
        s = _suffix(m)
        cols += [f"e_baseline_j{s}", f"e_proposed_j{s}", f"e_baseline_ci_low_j{s}",
                 f"e_baseline_ci_high_j{s}", f"e_proposed_ci_low_j{s}",
                 f"e_proposed_ci_high_j{s}", f"saving_j{s}", f"saving_ci_low_j{s}",
                 f"saving_ci_high_j{s}", f"saving_fraction{s}", f"saving_fraction_ci_low{s}",
                 f"saving_fraction_ci_high{s}", f"baseline_over_emax_fraction{s}",
                 f"feasible_fraction{s}", f"trials{s}"]
    return cols, rows, summary


def _plot_fig4(study: Study, rows, methods, path: Path) -> Path:
    fig = _new_figure((6.4, 4.6))
    ax = fig.add_subplot(1, 1, 1)
    x = np.array([row["n"] for row in rows], float)
    g = lambda k: np.array([row[k] for row in rows], float) / 1e3  # noqa: E731
    nm = len(methods)
    w = 0.8 / (2 * nm)
    for i, m in enumerate(methods):
        s = _suffix(m)
        for j, (q, lab, c) in enumerate((("e_baseline", "conventional TSP (r = 0)", "C7"),
                                         ("e_proposed", "proposed, r = r*", "C2"))):
            off = (2 * i + j - (2 * nm - 1) / 2) * w
            y = g(f"{q}_j{s}")
            err = np.vstack([y - g(f"{q}_ci_low_j{s}"), g(f"{q}_ci_high_j{s}") - y])
            err = np.where(np.isfinite(err), err, 0.0)
            ax.bar(x + off, y, w, yerr=err, capsize=2, color=c,
                   alpha=1.0 if m == "paper" else 0.55, hatch=None if m == "paper" else "//",
                   edgecolor="k", lw=0.4, label=f"{lab} [{m}]")
    ax.axhline(study.scenario.uav.e_max_j / 1e3, color="C3", ls="--", lw=1.0,
               label=r"$E_{\rm uav}^{\max}$")
    ax2 = ax.twinx()
    for m in methods:
        s = _suffix(m)
        ax2.plot(x, 100 * np.array([row[f"saving_fraction{s}"] for row in rows]), marker="o",
                 color=_STYLE[m]["color"] if m in _STYLE else "C2", ms=3, lw=1.2,
                 ls=_STYLE.get(m, {}).get("ls", "-"), label=f"saving % [{m}]")
    ax2.set_ylim(0, 100)
    ax2.set_ylabel("UAV energy saved (%)", fontsize=8)
    t = rows[0].get("trials", "?")
    ax.set_title(f"Fig. 4: UAV energy, conventional TSP vs proposed (SNR "
                 f"{study.fig4_snr_db:g} dB, {t} deployments, 95% CI)", fontsize=9)
    ax.set_xlabel("number of sensors N")
    ax.set_ylabel("UAV energy (kJ)")
    ax.set_xticks(x)
    ax.grid(True, axis="y", alpha=0.3)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=6.5, loc="upper left", framealpha=0.9)
    return _save(fig, path)


def _fig5(study: Study, R: Mapping[str, list[list[dict]]]):
    paper = R["paper"]
    best = R.get("best")
    T = study.trials
    # paired comparison: the draws feasible for every K (and for best)
    ok = [all(per_k[i]["feasible"] for per_k in paper) and
          (best is None or best[0][i]["feasible"]) for i in range(T)]
    idx = [i for i in range(T) if ok[i]]
    rows = []
    for k, per_k in zip(study.k_values, paper):
        _, c, clo, chi = mean_ci(per_k[i]["cost_j"] for i in idx)
        _, f, flo, fhi = mean_ci(t["flops_at_star"] for t in per_k)
        _, rs, _, _ = mean_ci(per_k[i]["r_star_m"] for i in idx)
        rows.append({"k": k, "cost_j": c, "cost_ci_low_j": clo, "cost_ci_high_j": chi,
                     "flops": f, "flops_ci_low": flo, "flops_ci_high": fhi,
                     "flops_per_call": mean_ci(t["flops_mean"] for t in per_k)[1],
                     "flops_total": mean_ci(t["flops_total"] for t in per_k)[1],
                     "r_star_m": rs,
                     "feasible_fraction": float(np.mean([t["feasible"] for t in per_k])),
                     "n_paired": len(idx), "trials": T})
    cols = ["k", "cost_j", "flops", "cost_ci_low_j", "cost_ci_high_j", "flops_ci_low",
            "flops_ci_high", "flops_per_call", "flops_total", "r_star_m", "feasible_fraction",
            "n_paired", "trials"]
    summary: dict[str, Any] = {"n_paired": len(idx)}
    if best is not None:
        _, cb, cblo, cbhi = mean_ci(best[0][i]["cost_j"] for i in idx)
        for row, per_k in zip(rows, paper):
            _, ex, exlo, exhi = mean_ci(per_k[i]["cost_j"] - best[0][i]["cost_j"] for i in idx)
            row.update({"cost_j_best": cb, "cost_ci_low_j_best": cblo,
                        "cost_ci_high_j_best": cbhi, "cost_excess_vs_best_j": ex,
                        "cost_excess_ci_low_j": exlo, "cost_excess_ci_high_j": exhi})
        cols += ["cost_j_best", "cost_ci_low_j_best", "cost_ci_high_j_best",
                 "cost_excess_vs_best_j", "cost_excess_ci_low_j", "cost_excess_ci_high_j"]
        summary["cost_j_best"] = cb
    return cols, rows, summary


def _plot_fig5(study: Study, rows, path: Path) -> Path:
    fig = _new_figure((6.4, 4.6))
    ax = fig.add_subplot(1, 1, 1)
    k = np.array([row["k"] for row in rows], float)
    g = lambda q: np.array([row[q] for row in rows], float)  # noqa: E731
    y = g("cost_j") / 1e3
    if "cost_excess_vs_best_j" in rows[0]:
        # between-draw spread dwarfs the K effect: show the CI of the paired excess over best
        ex = g("cost_excess_vs_best_j") / 1e3
        err = np.vstack([ex - g("cost_excess_ci_low_j") / 1e3,
                         g("cost_excess_ci_high_j") / 1e3 - ex])
        lab = r"$C(r^*)$ paper (K-point DP); bars: paired 95% CI vs best"
    else:
        err = np.vstack([y - g("cost_ci_low_j") / 1e3, g("cost_ci_high_j") / 1e3 - y])
        lab = r"$C(r^*)$ paper (K-point DP), 95% CI"
    err = np.where(np.isfinite(err), err, 0.0)
    ax.errorbar(k, y, yerr=err, color="C0", marker="o", ms=4, lw=1.6, capsize=3, label=lab)
    if "cost_j_best" in rows[0]:
        cb = rows[0]["cost_j_best"] / 1e3
        ax.axhline(cb, color="C3", ls="--", lw=1.2, label=f"$C(r^*)$ best (reference) {cb:.1f} kJ")
    ax.set_xscale("log", base=2)
    ax.set_xticks(k)
    ax.set_xticklabels([str(int(v)) for v in k])
    ax.set_xlabel("candidate points per circle K")
    ax.set_ylabel("minimum cost $C(r^*)$ (kJ)")
    ax.grid(True, alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(k, g("flops"), "-^", color="C1", ms=4, lw=1.4, label="FLOPs of the DP at r*")
    ax2.set_yscale("log")
    ax2.set_ylabel("FLOPs per DP solve", color="C1")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper center", framealpha=0.9)
    ax.set_title(f"Fig. 5: N = {study.fig5_n}, SNR {study.fig5_snr_db:g} dB, mean over "
                 f"{rows[0]['n_paired']} deployments feasible for every K", fontsize=9)
    return _save(fig, path)


# --------------------------------------------------------------------------- entry point
def write_figures(study: Study, results: Mapping[str, dict], out: Path, *,
                  meta: Mapping[str, Any]) -> dict[str, Path]:
    """Aggregate the cached trial results into the CSV/PNG/JSON files of every figure."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    claims: dict[str, Any] = {}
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
    term_note = ("e_sensors_j is the unweighted sensor term E_s(r) of ONE sensor "
                 "(sensor_term='per_sensor'); cost_j = lam * e_sensors_j + e_uav_j"
                 if study.scenario.cost.sensor_term == "per_sensor" else
                 "e_sensors_j = N E_s(r) (sensor_term='sum'); cost_j = lam*e_sensors_j+e_uav_j")

    for name in FIGURES:
        tasks = study.figure_tasks(name)
        R = {m: _results(per_x, results) for m, per_x in tasks.items()}
        fig_meta: dict[str, Any] = {"figure": name,
                                    "trial_keys": {m: [[trial_key(t) for t in reps]
                                                       for reps in per_x]
                                                   for m, per_x in tasks.items()}}
        if name == "fig2_energy_vs_range":
            cols, rows, summ = _fig2(study, R)
            _plot_fig2(study, rows, summ, out / f"{name}.png")
            fig_meta.update(n=study.fig2_n, snr_db=study.fig2_snr_db,
                            r_max_m=study.fig2_r_max_m, columns_note=term_note)
        elif name in ("fig3a_rstar_vs_n", "fig3a_rstar_vs_n_15db"):
            snr = study.fig3a_snr_db[0] if name == "fig3a_rstar_vs_n" else study.fig3a_snr_db[-1]
            cols, rows, summ = _rstar_table("n", study.n_values, R)
            low = min(min(r[f"feasible_fraction{_suffix(m)}"] for r in rows) for m in R)
            note = ("r* averaged over the feasible draws only (a biased subset; "
                    "see the feasible fraction)" if low < 1.0 else None)
            _plot_rstar(study, "n", rows, list(R), out / f"{name}.png",
                        f"Fig. 3(a): $r^*$ vs N at target SNR {snr:g} dB "
                        f"({study.trials} deployments, 95% CI)", "number of sensors N",
                        note, show_rs=True)
            fig_meta.update(snr_db=snr, averaging="r* averaged over feasible draws only")
        elif name == "fig3b_rstar_vs_snr":
            cols, rows, summ = _rstar_table("snr_db", study.snr_values_db, R)
            _plot_rstar(study, "snr_db", rows, list(R), out / f"{name}.png",
                        f"Fig. 3(b): $r^*$ vs target SNR, N = {study.fig3b_n} "
                        f"({study.trials} deployments, 95% CI)", "target SNR (dB)",
                        None, show_rs=True)
            fig_meta.update(n=study.fig3b_n, averaging="r* averaged over feasible draws only")
        elif name == "fig4_baseline_vs_proposed":
            cols, rows, summ = _fig4(study, R)
            _plot_fig4(study, rows, list(R), out / f"{name}.png")
            fig_meta.update(snr_db=study.fig4_snr_db,
                            columns_note="e_baseline_j = c D(0) over all draws (may exceed "
                                         "E_max); e_proposed_j = E_uav(D(r*)) over feasible "
                                         "draws; saving_* paired per draw")
        else:
            cols, rows, summ = _fig5(study, R)
            _plot_fig5(study, rows, out / f"{name}.png")
            fig_meta.update(n=study.fig5_n, snr_db=study.fig5_snr_db,
                            columns_note="cost_j: mean C(r*) over the draws feasible for "
                                         "every K and for best (n_paired); flops: FLOPs of "
                                         "the paper's DP solve that produced the r* path")
        written[f"{name}.csv"] = _write_csv(out / f"{name}.csv", cols, rows)
        written[f"{name}.png"] = out / f"{name}.png"
        fig_meta["summary"] = summ
        written[f"{name}.json"] = _write_json(out / f"{name}.json", {**base_meta, **fig_meta})
        claims[name] = summ
    return written
