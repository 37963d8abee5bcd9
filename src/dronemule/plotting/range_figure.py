"""The paper's Fig. 2 for one deployment: UAV, weighted sensor and total energy against ``r``.

Drawn with matplotlib's Agg canvas directly (no pyplot, no global backend change), so it works
headless and in threads.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..energy.rangeopt import RangeResult

__all__ = ["plot_range"]


def plot_range(result: RangeResult, path: str | Path, *, title: str | None = None,
               dpi: int = 150) -> Path:
    """Plot ``E_uav``, ``lam e_s`` and ``C = lam e_s + E_uav`` against ``r`` (in km, kJ).

    The feasible interval ``[r_uav*, r_s*]`` is shaded, ``r*`` is marked on the total, and
    ``E_max`` is drawn as a dashed line. For an infeasible result ``r_uav*`` and ``r_s*`` are
    drawn as vertical lines instead of the shading.

    Parameters
    ----------
    result : RangeResult
        Output of :func:`dronemule.rangeopt.optimize_range`.
    path : str or Path
        Output file; the format follows the extension (png, pdf, svg...).
    title : str, optional
        Figure title; default names N, the target SNR and the sensor term.
    dpi : int
        Resolution for raster formats.

    Returns
    -------
    Path
        The file written.
    """
    rows = result.curve
    r = np.array([row.r_m for row in rows]) / 1e3
    e_uav = np.array([row.e_uav_j for row in rows]) / 1e3
    lam = result.lam
    e_s = lam * np.array([row.e_sensors_j for row in rows]) / 1e3
    total = np.array([row.cost_j for row in rows]) / 1e3
    sc = result.params["scenario"]
    term = sc["cost"]["sensor_term"]
    e_max = float(sc["uav"]["e_max_j"]) / 1e3
    s_label = r"$\lambda N E_s$" if term == "sum" else r"$\lambda E_s$"

    fig = Figure(figsize=(6.4, 4.4))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(r, e_uav, "-", color="C0", lw=1.8, label=r"UAV $E_{\rm uav}$")
    ax.plot(r, e_s, "-", color="C1", lw=1.8, label=f"sensors {s_label}")
    ax.plot(r, total, "-", color="k", lw=2.2, label=r"total $C(r)$")
    ax.axhline(e_max, color="C3", ls="--", lw=1.0, label=r"$E_{\rm uav}^{\max}$")
    rs, ru = result.r_s_max_m / 1e3, result.r_uav_min_m / 1e3
    if result.feasible:
        ax.axvspan(ru, rs, color="C2", alpha=0.15, lw=0,
                   label=f"feasible [{ru:.2f}, {rs:.2f}] km")
        rstar, cstar = result.r_star_m / 1e3, result.cost_j / 1e3
        ax.axvline(rstar, color="k", ls=":", lw=1.0)
        ax.plot([rstar], [cstar], "o", color="C3", ms=7, zorder=5,
                label=f"$r^*$ = {rstar:.2f} km, C = {cstar:.1f} kJ")
    else:
        ax.axvline(rs, color="C1", ls=":", lw=1.2, label=f"$r_s^*$ = {rs:.2f} km")
        if math.isfinite(ru):
            ax.axvline(ru, color="C0", ls=":", lw=1.2, label=rf"$r_{{\rm uav}}^*$ = {ru:.2f} km")
        ax.text(0.5, 0.95, "no feasible range", transform=ax.transAxes, ha="center", va="top",
                color="C3")
    if title is None:
        snr_db = sc["radio"]["snr_target_db"]
        title = (f"N = {result.n_sensors}, target SNR {snr_db:g} dB, $\\lambda$ = {lam:g}, "
                 f"{term.replace('_', ' ')}")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("communication range r (km)")
    ax.set_ylabel("energy (kJ)")
    finite = np.concatenate([e_uav[np.isfinite(e_uav)], [e_max]])
    top = max(float(np.max(finite)) * 1.3, float(np.nanmin(total[np.isfinite(total)]))
              * 1.3 if np.any(np.isfinite(total)) else 0.0)
    bottom = min(0.0, float(np.min(finite)) * 1.1)
    ax.set_ylim(bottom, top)
    ax.set_xlim(float(r.min()), float(r.max()))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best", framealpha=0.9)
    fig.tight_layout()
    p = Path(path)
    fig.savefig(p, dpi=dpi)
    return p
