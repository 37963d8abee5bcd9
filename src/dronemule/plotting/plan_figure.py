"""Map of a plan (``plan.png``): regions, sensors, waypoints, path, start and end.

With an upload schedule the holds are circles at their path points (area proportional to the
seconds held, the longest one labelled) and the sensors are coloured by the start of their
upload window (colour bar in seconds from take-off).

No-fly areas are red hatched polygons and the operating fence a dashed outline, both under the
path, in the figure's plane coordinates (the planner's metres); the map's extent takes them in.

A terrain-aware plan adds a profile panel under the map (:func:`draw_profile`): the ground
under each flight (filled brown), the flight's altitude (a line), the least clearance the plan
must keep above the ground (dashed) and each sensor's upload window as a thick span on the
flight line; the flights (one, or one per sortie) follow one another along the axis.

Kept apart from solving; uses matplotlib's Agg canvas directly (no pyplot global state).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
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


GROUND_COLOUR = "#a0785a"
"""Fill colour of the ground in the terrain profile (brown)."""
#: points this close below a flight's highest altitude (m) are at its cruise altitude
_CRUISE_TOL_M = 1e-3


def _profile_array(prof: Mapping[str, Any], key: str, k: int) -> np.ndarray:
    try:
        v = np.asarray(prof[key], float).reshape(-1)
    except KeyError:
        raise ValueError(f"terrain profile {k} has no {key!r}") from None
    except (TypeError, ValueError):
        raise ValueError(f"terrain profile {k}: {key} must be numbers") from None
    if not np.all(np.isfinite(v)):
        raise ValueError(f"terrain profile {k}: {key} is not finite everywhere")
    return v


def check_profile(profile: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The flights of a terrain profile, checked: ``s_m``, ``ground_amsl_m`` and
    ``alt_amsl_m`` as float arrays of one length >= 2 with ``s_m`` non-decreasing from 0 or
    more, ``windows`` as ``(s0, s1, id)`` tuples, ``label`` a string and
    ``min_clearance_m`` a float or None.

    Raises
    ------
    ValueError
        A flight that lacks a key, has arrays of different lengths, a decreasing distance, a
        value that is not finite or a window that is not three items.
    """
    out = []
    for k, prof in enumerate(profile):
        if not isinstance(prof, Mapping):
            raise ValueError(f"terrain profile {k} must be a mapping")
        s = _profile_array(prof, "s_m", k)
        g = _profile_array(prof, "ground_amsl_m", k)
        a = _profile_array(prof, "alt_amsl_m", k)
        if not (s.size == g.size == a.size) or s.size < 2:
            raise ValueError(f"terrain profile {k}: s_m, ground_amsl_m and alt_amsl_m need "
                             f"one length >= 2, got {s.size}, {g.size}, {a.size}")
        if np.any(np.diff(s) < 0) or s[0] < 0:
            raise ValueError(f"terrain profile {k}: s_m must grow from 0 or more")
        wins = []
        for w in prof.get("windows") or ():
            try:
                s0, s1, sid = w
                s0, s1 = float(s0), float(s1)
            except (TypeError, ValueError):
                raise ValueError(f"terrain profile {k}: a window must be (s0_m, s1_m, id), "
                                 f"got {w!r}") from None
            if not (np.isfinite(s0) and np.isfinite(s1)):
                raise ValueError(f"terrain profile {k}: window of {sid} is not finite")
            wins.append((min(s0, s1), max(s0, s1), str(sid)))
        mc = prof.get("min_clearance_m")
        out.append({"label": str(prof.get("label", f"flight {k + 1}")), "s_m": s,
                    "ground_amsl_m": g, "alt_amsl_m": a, "windows": wins,
                    "min_clearance_m": None if mc is None else float(mc)})
    return out


def draw_profile(ax: Axes, profile: Sequence[Mapping[str, Any]]) -> float | None:
    """Draw the terrain profile of one or more flights on ``ax``; return the least clearance.

    The flights follow one another along the horizontal axis (distance flown, km when the
    flights are longer than 2 km together), each labelled at the top and separated by a
    dotted line. Ground: filled brown; flight altitude: a line; ``min_clearance_m`` (when the
    flight's dict has it): the ground raised by it, dashed; upload windows: thick green
    spans on the flight line (ids written when there are 25 or fewer). The least clearance
    (flight altitude minus ground where the flight is at its altitude, i.e. not on the
    take-off climb or the landing descent a profile may include, over all flights) is marked
    and returned (None for no flight).
    """
    flights = check_profile(profile)
    if not flights:
        return None
    total = sum(float(f["s_m"][-1]) for f in flights)
    gap = 0.015 * total if len(flights) > 1 else 0.0
    km = total > 2000.0
    unit = 1000.0 if km else 1.0
    lo = min(float(f["ground_amsl_m"].min()) for f in flights)
    hi = max(max(float(f["alt_amsl_m"].max()), float(f["ground_amsl_m"].max())
                 + (f["min_clearance_m"] or 0.0)) for f in flights)
    span = max(hi - lo, 1.0)
    base = lo - 0.15 * span
    nwin = sum(len(f["windows"]) for f in flights)
    least: tuple[float, float, float] | None = None   # (clearance, x, altitude)
    off = 0.0
    labelled: set[str] = set()

    def lab(name: str) -> str | None:
        if name in labelled:
            return None
        labelled.add(name)
        return name

    for j, f in enumerate(flights):
        s, g, a = f["s_m"], f["ground_amsl_m"], f["alt_amsl_m"]
        x = (off + s) / unit
        ax.fill_between(x, base, g, color=GROUND_COLOUR, alpha=0.85, lw=0, zorder=1,
                        label=lab("ground"))
        ax.plot(x, g, "-", color="#6d4c33", lw=0.7, zorder=2)
        ax.plot(x, a, "-", color="tab:blue", lw=1.4, zorder=4, label=lab("flight altitude"))
        if f["min_clearance_m"] is not None:
            ax.plot(x, g + f["min_clearance_m"], "--", color="tab:red", lw=0.9, zorder=3,
                    label=lab(f"min. clearance ({f['min_clearance_m']:g} m)"))
        for s0, s1, sid in f["windows"]:
            ss = np.linspace(s0, s1, 12)
            ax.plot((off + ss) / unit, np.interp(ss, s, a), "-", color="tab:green", lw=6,
                    alpha=0.7, solid_capstyle="butt", zorder=5, label=lab("upload window"))
            if nwin <= 25:
                ax.annotate(sid, xy=((off + 0.5 * (s0 + s1)) / unit,
                                     float(np.interp(0.5 * (s0 + s1), s, a))),
                            xytext=(0, 4), textcoords="offset points", ha="center",
                            fontsize=6, color="tab:green", zorder=6)
        cruise = a >= float(a.max()) - _CRUISE_TOL_M   # not the climb or the descent
        c = np.where(cruise, a - g, np.inf)
        i = int(np.argmin(c))
        if least is None or c[i] < least[0]:
            least = (float(c[i]), float(x[i]), float(a[i]))
        if len(flights) > 1:
            ax.text(float(x[0]), hi + 0.1 * span, f["label"], fontsize=6.5, ha="left",
                    va="bottom", color="0.25")
            if j:
                ax.axvline(float(x[0]) - 0.5 * gap / unit, color="0.5", ls=":", lw=0.8)
        off += float(s[-1]) + gap
    assert least is not None
    x_end = max(off - gap, 1e-9) / unit
    ax.annotate("", xy=(least[1], least[2] - least[0]), xytext=(least[1], least[2]),
                arrowprops=dict(arrowstyle="<->", color="tab:red", lw=0.9,
                                shrinkA=0, shrinkB=0), zorder=7)
    left = least[1] < 0.6 * x_end
    ax.annotate(f"least clearance {least[0]:,.1f} m",
                xy=(least[1], least[2] - 0.5 * least[0]), xytext=(4 if left else -4, 0),
                textcoords="offset points", ha="left" if left else "right", va="center",
                fontsize=7, color="tab:red", zorder=7,
                bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
    ax.set_xlim(0.0, x_end)
    ax.set_ylim(base, hi + 0.3 * span)
    ax.set_xlabel("distance flown (km)" if km else "distance flown (m)")
    ax.set_ylabel("m AMSL")
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=4, fontsize=6.5,
              framealpha=0.8)
    ax.set_title("terrain profile", fontsize=9)
    return least[0]


def plot_plan(result: Result, path: str | Path, *, title: str | None = None,
              geographic: bool = False, dpi: int = 130, holds_s: ArrayLike | None = None,
              upload_start_s: ArrayLike | None = None,
              sorties: Sequence[tuple[int, np.ndarray]] | None = None,
              bases: ArrayLike | None = None, no_fly: Sequence[ArrayLike] = (),
              fence: ArrayLike | None = None,
              profile: Sequence[Mapping[str, Any]] | None = None) -> Path:
    """Draw the plan and write it as a PNG (atomically).

    With ``geographic`` the axes are metres of the local projection and the map gets a scale
    bar and a north arrow (grid north of the projection). ``holds_s`` (one per vertex of
    ``result.path``) marks the holds, ``upload_start_s`` (one per sensor) colours the sensors
    by the time their upload starts. ``sorties`` (``(uav, path)`` per sortie of a
    multi-sortie plan) draws each sortie instead of ``result.path``, coloured per UAV, and
    ``bases`` marks the bases. ``no_fly`` (one (k, 2) array of vertices per no-fly area) and
    ``fence`` (a (k, 2) array: the operating area) are in the same plane coordinates as
    ``result`` (open or closed rings); they are drawn under everything else.

    ``profile`` (one dict per flight: the single flight, or each sortie in order; keys
    ``label``, ``s_m``, ``ground_amsl_m``, ``alt_amsl_m``, ``windows`` = ``[(s0_m, s1_m,
    sensor_id), ...]`` and optionally ``min_clearance_m``) adds the terrain profile panel
    under the map (:func:`draw_profile`). It is checked before anything is drawn (a
    ValueError names the flight and the key).
    """
    pr = result.problem
    if profile is not None:
        check_profile(profile)
    fig = Figure(figsize=(7.5, 7.0) if profile is None else (7.5, 9.8))
    FigureCanvasAgg(fig)
    if profile is None:
        ax = fig.add_subplot(1, 1, 1)
    else:
        grid = fig.add_gridspec(2, 1, height_ratios=(3.0, 1.0))
        ax = fig.add_subplot(grid[0])
        draw_profile(fig.add_subplot(grid[1]), profile)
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
