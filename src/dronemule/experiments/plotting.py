"""The PNG figures of the section V-B study, drawn from the rows of :mod:`.statistics`.

Each ``plot_*`` function draws one figure with matplotlib's object API (no pyplot, so no
global state and no display needed), shades the 95 % intervals and writes the PNG
atomically (:mod:`dronemule.io.atomic`). The ``paper`` method is drawn solid and ``best``
dashed, in the same colours in every figure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..io.atomic import atomic_write
from .statistics import suffix

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .study import Study

__all__ = ["METHOD_LABEL", "plot_energy", "plot_rstar", "plot_saving", "plot_k"]

METHOD_LABEL = {"paper": "paper (TSP order + K-point DP)", "best": "best (anytime route search)"}
_STYLE = {"paper": dict(color="C0", marker="o", ls="-"),
          "best": dict(color="C3", marker="s", ls="--")}
Rows = Sequence[dict[str, Any]]


def _new_figure(size: tuple[float, float] = (6.4, 4.4)) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    return atomic_write(path, lambda p: fig.savefig(p, dpi=150, format="png"))


def _column(rows: Rows, key: str, scale: float = 1.0) -> np.ndarray:
    """One CSV column as a float array (nan where a row lacks it), divided by ``scale``."""
    return np.array([row.get(key, math.nan) for row in rows], float) / scale


def _errband(ax: Axes, x: np.ndarray, y: np.ndarray, lo: np.ndarray, hi: np.ndarray,
             method: str, label: str) -> None:
    st = _STYLE.get(method, dict(color="C2", marker="^", ls=":"))
    ax.plot(x, y, color=st["color"], marker=st["marker"], ls=st["ls"], ms=4, lw=1.6,
            label=label)
    ok = np.isfinite(lo) & np.isfinite(hi)
    if ok.any():
        ax.fill_between(x[ok], lo[ok], hi[ok], color=st["color"], alpha=0.15, lw=0)


def _legend(ax: Axes, ax2: Axes, **kw: Any) -> None:
    """One legend for a plot and its twin axis."""
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, framealpha=0.9, **kw)


def plot_energy(study: Study, rows: Rows, summary: dict[str, Any], path: Path) -> Path:
    """Fig. 2: E_uav, the weighted sensor term and the cost C(r) against r, with r*."""
    lam = study.scenario.cost.lam
    term = study.scenario.cost.sensor_term
    fig = _new_figure((7.0, 4.8))
    ax = fig.add_subplot(1, 1, 1)
    r = _column(rows, "r_m", 1e3)
    for m, (cu, cs, ct) in {"paper": ("C0", "C1", "k"), "best": ("C9", "C5", "C3")}.items():
        if m not in summary:
            continue
        s = suffix(m)
        ls = "-" if m == "paper" else "--"
        tag = f" [{m}]"
        for q, c, lab in (("e_uav", cu, r"UAV $E_{\rm uav}$"), ("cost", ct, r"total $C(r)$")):
            ax.plot(r, _column(rows, f"{q}_j{s}", 1e3), ls, color=c, lw=1.8, label=lab + tag)
            ax.fill_between(r, _column(rows, f"{q}_ci_low_j{s}", 1e3),
                            _column(rows, f"{q}_ci_high_j{s}", 1e3), color=c, alpha=0.15,
                            lw=0)
        if m == "paper":
            s_lab = r"$\lambda N E_s$" if term == "sum" else r"$\lambda E_s$"
            ax.plot(r, lam * _column(rows, f"e_sensors_j{s}", 1e3), "-", color=cs, lw=1.8,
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


def plot_rstar(xname: str, rows: Rows, methods: Sequence[str], path: Path, title: str,
               xlabel: str, note: str | None, show_rs: bool) -> Path:
    """Fig. 3: r* (with its interval) and the feasible fraction against ``xname``."""
    fig = _new_figure((6.4, 4.6))
    ax = fig.add_subplot(1, 1, 1)
    x = _column(rows, xname)
    for m in methods:
        s = suffix(m)
        _errband(ax, x, _column(rows, f"r_star_m{s}", 1e3), _column(rows, f"ci_low_m{s}", 1e3),
                 _column(rows, f"ci_high_m{s}", 1e3), m, f"$r^*$ {METHOD_LABEL.get(m, m)}")
    if show_rs:
        ax.plot(x, _column(rows, "r_s_max_m", 1e3), ":", color="C7", lw=1.2,
                label=r"$r_s^*$ (peak power limit)")
    ax2 = ax.twinx()
    for m in methods:
        ax2.plot(x, _column(rows, f"feasible_fraction{suffix(m)}"), ":",
                 color=_STYLE.get(m, {}).get("color", "C2"), marker="x", ms=4, lw=0.9,
                 alpha=0.7, label=f"feasible fraction [{m}]")
    ax2.set_ylim(0, 1.05)
    ax2.set_ylabel("fraction of draws with a feasible r", fontsize=8)
    ax.set_title(title if not note else f"{title}\n{note}", fontsize=9)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("optimal range $r^*$ (km)")
    ax.grid(True, alpha=0.3)
    _legend(ax, ax2, fontsize=7, loc="best")
    return _save(fig, path)


def plot_saving(study: Study, rows: Rows, methods: Sequence[str], path: Path) -> Path:
    """Fig. 4: bars of the UAV energy at r = 0 and r = r*, and the saving in per cent."""
    fig = _new_figure((6.4, 4.6))
    ax = fig.add_subplot(1, 1, 1)
    x = _column(rows, "n")
    nm = len(methods)
    w = 0.8 / (2 * nm)
    for i, m in enumerate(methods):
        s = suffix(m)
        for j, (q, lab, c) in enumerate((("e_baseline", "conventional TSP (r = 0)", "C7"),
                                         ("e_proposed", "proposed, r = r*", "C2"))):
            off = (2 * i + j - (2 * nm - 1) / 2) * w
            y = _column(rows, f"{q}_j{s}", 1e3)
            err = np.vstack([y - _column(rows, f"{q}_ci_low_j{s}", 1e3),
                             _column(rows, f"{q}_ci_high_j{s}", 1e3) - y])
            err = np.where(np.isfinite(err), err, 0.0)
            ax.bar(x + off, y, w, yerr=err, capsize=2, color=c,
                   alpha=1.0 if m == "paper" else 0.55, hatch=None if m == "paper" else "//",
                   edgecolor="k", lw=0.4, label=f"{lab} [{m}]")
    ax.axhline(study.scenario.uav.e_max_j / 1e3, color="C3", ls="--", lw=1.0,
               label=r"$E_{\rm uav}^{\max}$")
    ax2 = ax.twinx()
    for m in methods:
        ax2.plot(x, 100 * _column(rows, f"saving_fraction{suffix(m)}"), marker="o",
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
    _legend(ax, ax2, fontsize=6.5, loc="upper left")
    return _save(fig, path)


def plot_k(study: Study, rows: Rows, path: Path) -> Path:
    """Fig. 5: C(r*) of the paper's method against K (log 2), and the DP's FLOPs."""
    fig = _new_figure((6.4, 4.6))
    ax = fig.add_subplot(1, 1, 1)
    k = _column(rows, "k")
    y = _column(rows, "cost_j", 1e3)
    if "cost_excess_vs_best_j" in rows[0]:
        # between-draw spread dwarfs the K effect: show the CI of the paired excess over best
        ex = _column(rows, "cost_excess_vs_best_j", 1e3)
        err = np.vstack([ex - _column(rows, "cost_excess_ci_low_j", 1e3),
                         _column(rows, "cost_excess_ci_high_j", 1e3) - ex])
        lab = r"$C(r^*)$ paper (K-point DP); bars: paired 95% CI vs best"
    else:
        err = np.vstack([y - _column(rows, "cost_ci_low_j", 1e3),
                         _column(rows, "cost_ci_high_j", 1e3) - y])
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
    ax2.plot(k, _column(rows, "flops"), "-^", color="C1", ms=4, lw=1.4,
             label="FLOPs of the DP at r*")
    ax2.set_yscale("log")
    ax2.set_ylabel("FLOPs per DP solve", color="C1")
    _legend(ax, ax2, fontsize=7, loc="upper center")
    ax.set_title(f"Fig. 5: N = {study.fig5_n}, SNR {study.fig5_snr_db:g} dB, mean over "
                 f"{rows[0]['n_paired']} deployments feasible for every K", fontsize=9)
    return _save(fig, path)
