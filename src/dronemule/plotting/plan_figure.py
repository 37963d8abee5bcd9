"""Map of a plan (``plan.png``): regions, sensors, waypoints, path, start and end.

With an upload schedule the holds are circles at their path points (area proportional to the
seconds held, the longest one labelled) and the sensors are coloured by the start of their
upload window (colour bar in seconds from take-off).

No-fly areas are red hatched polygons and the operating fence a dashed outline, both under the
path, in the figure's plane coordinates (the planner's metres); the map's extent takes them in.

Kept apart from solving; uses matplotlib's Agg canvas directly (no pyplot global state).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from numpy.typing import ArrayLike

from ..io.atomic import atomic_write
from ..planning.core.result import Result


def _nice_length(span: float) -> float:
    raw = span / 5.0
    if raw <= 0:
        return 1.0
    e = 10 ** np.floor(np.log10(raw))
    for m in (1, 2, 5, 10):
        if m * e >= raw:
            return float(m * e)
    return float(10 * e)


def _ring(a: ArrayLike, what: str) -> np.ndarray:
    """A polygon as a (k, 2) float array with k >= 3 finite vertices, else a ValueError."""
    v = np.asarray(a, float)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3 or not np.all(np.isfinite(v)):
        raise ValueError(f"{what} must be (k, 2) finite plane coordinates with k >= 3, "
                         f"got shape {v.shape}")
    return v


def plot_plan(result: Result, path: str | Path, *, title: str | None = None,
              geographic: bool = False, dpi: int = 130, holds_s: ArrayLike | None = None,
              upload_start_s: ArrayLike | None = None,
              sorties: Sequence[tuple[int, np.ndarray]] | None = None,
              bases: ArrayLike | None = None, no_fly: Sequence[ArrayLike] = (),
              fence: ArrayLike | None = None) -> Path:
    """Draw the plan and write it as a PNG (atomically).

    With ``geographic`` the axes are metres of the local projection and the map gets a scale
    bar and a north arrow (grid north of the projection). ``holds_s`` (one per vertex of
    ``result.path``) marks the holds, ``upload_start_s`` (one per sensor) colours the sensors
    by the time their upload starts. ``sorties`` (``(uav, path)`` per sortie of a
    multi-sortie plan) draws each sortie instead of ``result.path``, coloured per UAV, and
    ``bases`` marks the bases. ``no_fly`` (one (k, 2) array of vertices per no-fly area) and
    ``fence`` (a (k, 2) array: the operating area) are in the same plane coordinates as
    ``result`` (open or closed rings); they are drawn under everything else.
    """
    pr = result.problem
    fig = Figure(figsize=(7.5, 7.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    c, r = pr.centers, pr.radii
    served = result.segment >= 0
    areas = [_ring(a, f"no-fly area {k}") for k, a in enumerate(no_fly)]
    outline = None if fence is None else _ring(fence, "fence")
    for k, a in enumerate(areas):
        ax.add_patch(Polygon(a, closed=True, facecolor=(0.85, 0.1, 0.1, 0.12),
                             edgecolor=(0.8, 0.05, 0.05, 0.85), hatch="///", lw=0.9,
                             zorder=0.8, label="no-fly zone" if k == 0 else None))
    if outline is not None:
        ax.add_patch(Polygon(outline, closed=True, fill=False, edgecolor="0.25", ls="--",
                             lw=1.2, zorder=0.9, label="fence"))
    if pr.n:
        d = 2 * r
        ax.add_collection(EllipseCollection(d, d, np.zeros(pr.n), units="xy", offsets=c,
                                            offset_transform=ax.transData,
                                            facecolors=(0.3, 0.6, 1.0, 0.12),
                                            edgecolors=(0.2, 0.4, 0.9, 0.6), linewidths=0.6))
        ms = 9 if pr.n <= 200 else 2
        if upload_start_s is not None:
            t = np.asarray(upload_start_s, float)
            sc = ax.scatter(c[served, 0], c[served, 1], s=ms * 1.6, c=t[served],
                            cmap="viridis", edgecolors="k", linewidths=0.2, zorder=3,
                            label="sensor (colour: upload start)")
            cb = fig.colorbar(sc, ax=ax, shrink=0.75, pad=0.02)
            cb.set_label("upload starts at (s from take-off)", fontsize=8)
        else:
            ax.scatter(c[served, 0], c[served, 1], s=ms, c="tab:blue", zorder=3,
                       label="sensor")
        if np.any(~served):
            ax.scatter(c[~served, 0], c[~served, 1], s=ms * 2, c="red", marker="x", zorder=4,
                       label="not reached")
    p = result.path
    if sorties:
        cmap = ["tab:orange", "tab:purple", "tab:cyan", "tab:brown", "tab:pink", "tab:olive",
                "tab:gray", "tab:blue"]
        uavs = sorted({int(u) for u, _ in sorties})
        labelled: set[int] = set()
        for u, sp in sorties:
            sp = np.asarray(sp, float)
            col = cmap[uavs.index(int(u)) % len(cmap)]
            lab = None if int(u) in labelled else (f"UAV {u}" if len(uavs) > 1
                                                   else "sorties")
            labelled.add(int(u))
            ax.plot(sp[:, 0], sp[:, 1], "-", color=col, lw=1.3, zorder=5, label=lab)
        p_draw = np.vstack([np.asarray(sp, float) for _, sp in sorties])
    else:
        ax.plot(p[:, 0], p[:, 1], "-", color="tab:orange", lw=1.4, zorder=5,
                label="flight path")
        p_draw = p
    if sorties:
        inner = np.vstack([np.asarray(sp, float)[1:-1] for _, sp in sorties])
        if len(inner):
            ax.scatter(inner[:, 0], inner[:, 1], s=10 if len(inner) < 500 else 2, c="w",
                       edgecolors="k", linewidths=0.4, zorder=6, label="waypoint")
    elif len(p) > 2:
        ax.scatter(p[1:-1, 0], p[1:-1, 1], s=14 if len(p) < 500 else 2, c="tab:orange",
                   edgecolors="k", linewidths=0.4, zorder=6, label="waypoint")
    if holds_s is not None and len(p):
        h = np.asarray(holds_s, float)
        on = np.flatnonzero(h > 0)
        if on.size:
            hmax = float(h[on].max())
            ax.scatter(p[on, 0], p[on, 1], s=20.0 + 300.0 * h[on] / hmax,
                       facecolors="none", edgecolors="tab:red", linewidths=1.2,
                       zorder=6, label=f"hold (area ~ s; {h.sum():,.1f} s in all)")
            j = int(on[np.argmax(h[on])])
            ax.annotate(f"{hmax:.1f} s", xy=(p[j, 0], p[j, 1]), xytext=(6, 6),
                        textcoords="offset points", fontsize=7, color="tab:red", zorder=8)
    if bases is not None and len(np.asarray(bases)):
        b = np.asarray(bases, float).reshape(-1, 2)
        ax.scatter(b[:, 0], b[:, 1], marker="P", s=110, c="gold", edgecolors="k", zorder=7,
                   label="base")
    ax.scatter([pr.start[0]], [pr.start[1]], marker="^", s=90, c="tab:green", edgecolors="k",
               zorder=7, label="start")
    if not pr.closed and not sorties:
        ax.scatter([pr.end[0]], [pr.end[1]], marker="s", s=70, c="tab:red", edgecolors="k",
                   zorder=7, label="end")
    pts = np.vstack([c - r[:, None], c + r[:, None], p_draw]) if pr.n else p_draw
    pts = np.vstack([pts, *areas] + ([outline] if outline is not None else []))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.04 * max(float((hi - lo).max()), 1.0)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)" if not geographic else "easting (m)")
    ax.set_ylabel("y (m)" if not geographic else "northing (m)")
    ax.set_title(title or f"{result.method}: {result.length:,.1f} m, {pr.n} sensors")
    if len(areas) or outline is not None:   # a busy map: the legend goes below it
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=4, fontsize=7,
                  framealpha=0.8)
    else:
        ax.legend(loc="best" if sorties else "upper right", fontsize=7, framealpha=0.8)
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.ticklabel_format(useOffset=False, style="plain")
    if geographic:
        span = float(hi[0] - lo[0])
        L = _nice_length(span)
        x0, y0 = lo[0] + pad * 0.5, lo[1] - pad * 0.5
        ax.plot([x0, x0 + L], [y0, y0], "-k", lw=3, zorder=8)
        label = f"{L / 1000:g} km" if L >= 1000 else f"{L:g} m"
        ax.text(x0 + L / 2, y0 + pad * 0.25, label, ha="center", va="bottom", fontsize=8)
        ax.annotate("N", xy=(0.05, 0.95), xytext=(0.05, 0.85), xycoords="axes fraction",
                    ha="center", va="center", fontsize=11, fontweight="bold",
                    arrowprops=dict(arrowstyle="-|>", color="k", lw=1.5))
    fig.tight_layout()
    return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"))
