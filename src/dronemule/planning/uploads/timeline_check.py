"""Independent re-simulation of an upload timeline: does every window hold up?

Shares no code with :mod:`dronemule.planning.uploads.timeline` (it re-derives the motion from the
reference note ``shared/reference/mission-timeline.md`` alone). Given the path, the holds, the
speed and the schedule, it rebuilds ``p(t)`` and checks, for every sensor:

* its window is finite, inside ``[0, duration]`` and at least ``T_n`` long (relative tolerance
  1e-9, plus 4 units in the last place of the time stamps, which matter only for tiny ``T_n``
  late in a long flight: ``t_end - t_start >= T_n (1 - 1e-9) - 4 ulp(t_end)``);
* the UAV is within range for the whole window: positions are computed at ``samples`` evenly
  spaced times, the two end points and every time in the window at which the UAV reaches or
  leaves a vertex. Between those times the UAV moves on a straight line (or hovers), and a disk
  is convex, so checking them is exact, not a sample; the even samples cost little and guard the
  argument. Accepted distance: ``rho_n + 1e-9 max(1, rho_n) + 1e-12 max(1, X)`` (``X`` the
  largest coordinate or distance flown, so 2e-8 m on a 20 km deployment): the service slack of
  the planners and the scheduler (``1e-9 max(1, rho)`` plus 64 ulps of ``X``, 1.4e-14 ``X``)
  plus the rounding of the re-simulation;
* at most ``K`` windows overlap at any instant (a sweep over start and end times; windows are
  half-open, so one ending at ``t`` and one starting at ``t`` do not overlap, and zero-length
  windows occupy no channel); with channels given, windows on one channel do not overlap and
  every channel is in ``0 .. K-1``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ...errors import DronemuleError
from ..core.geometry import COVER_TOL, polyline_length, segment_lengths

__all__ = ["TimelineCheckError", "check_or_raise", "check_plan_dict", "check_timeline"]

REL_LEN = 1e-9
"""Relative tolerance on window lengths."""
SLACK = COVER_TOL
"""Range slack relative to ``max(1, rho)`` (the planners' service slack)."""
ROUND = 1e-12
"""Rounding allowance relative to the largest coordinate or distance flown."""


class TimelineCheckError(DronemuleError, AssertionError):
    """A written timeline failed its independent check: a bug, never bad input (exit 1)."""

    exit_code = 1


def _positions(times: np.ndarray, pts: np.ndarray, t_arr: np.ndarray, t_dep: np.ndarray
               ) -> np.ndarray:
    """Position of the UAV at each time: hovering at vertex i on [t_arr_i, t_dep_i], flying
    the segment i -> i+1 on [t_dep_i, t_arr_{i+1}]."""
    tt = np.clip(times, 0.0, t_arr[-1] if len(t_arr) else 0.0)
    # index of the last vertex whose arrival is <= t
    i = np.searchsorted(t_arr, tt, side="right") - 1
    i = np.clip(i, 0, len(pts) - 1)
    out = pts[i].copy()
    flying = (tt > t_dep[i]) & (i < len(pts) - 1)
    j = i[flying]
    span = t_arr[j + 1] - t_dep[j]
    f = np.where(span > 0, (tt[flying] - t_dep[j]) / np.where(span > 0, span, 1.0), 0.0)
    f = np.clip(f, 0.0, 1.0)
    out[flying] = pts[j] + f[:, None] * (pts[j + 1] - pts[j])
    return out


def check_timeline(path: ArrayLike, holds_s: ArrayLike, speed_mps: float, centers: ArrayLike,
                   radii: ArrayLike, upload_s: ArrayLike, windows: ArrayLike, channels: int,
                   channel: ArrayLike | None = None, ids: Sequence[str] | None = None,
                   samples: int = 32) -> list[str]:
    """All problems of a timeline, as human-readable lines (empty list: the timeline is valid).

    Parameters
    ----------
    path : array_like (P, 2)
        Flown polyline.
    holds_s : array_like (P,)
        Hover time at each vertex.
    speed_mps : float
        Cruise speed.
    centers, radii : array_like (N, 2), (N,)
        Sensor positions and horizontal radii.
    upload_s : array_like (N,)
        Upload time each sensor needs.
    windows : array_like (N, 2)
        ``[t_start, t_end]`` of each sensor.
    channels : int
        Receiver channels ``K``.
    channel : array_like (N,), optional
        Channel of each window.
    ids : sequence of str, optional
        Names used in the messages (default the indices).
    samples : int
        Evenly spaced times per window, on top of the end points and vertex times.
    """
    probs: list[str] = []
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    h = np.asarray(holds_s, dtype=float).reshape(-1)
    c = np.asarray(centers, dtype=float).reshape(-1, 2)
    n = len(c)
    rad = np.broadcast_to(np.asarray(radii, dtype=float), (n,))
    need = np.broadcast_to(np.asarray(upload_s, dtype=float), (n,))
    win = np.asarray(windows, dtype=float).reshape(-1, 2)
    names = [str(i) for i in range(n)] if ids is None else [str(x) for x in ids]
    v = float(speed_mps)
    if len(pts) == 0:
        return ["empty path"]
    if len(h) != len(pts):
        return [f"{len(h)} holds for {len(pts)} path vertices"]
    if not (math.isfinite(v) and v > 0):
        return [f"speed {speed_mps} is not > 0"]
    if not np.all(np.isfinite(pts)) or not np.all(np.isfinite(h)) or np.any(h < 0):
        return ["path and holds must be finite, holds >= 0"]
    if len(win) != n:
        return [f"{len(win)} windows for {n} sensors"]
    if int(channels) < 1:
        return [f"channels = {channels} < 1"]
    seg = segment_lengths(pts)
    t_arr = np.zeros(len(pts))
    for i in range(1, len(pts)):            # arrival at i: departure from i-1 plus flight
        t_arr[i] = t_arr[i - 1] + h[i - 1] + seg[i - 1] / v
    t_dep = t_arr + h
    duration = float(t_dep[-1])
    scale = max(1.0, float(np.max(np.abs(pts))), float(np.max(np.abs(c))) if n else 1.0,
                float(seg.sum()))
    vertex_times = np.concatenate([t_arr, t_dep])
    for i in range(n):
        a, b = float(win[i, 0]), float(win[i, 1])
        who = f"sensor '{names[i]}'"
        if not (math.isfinite(a) and math.isfinite(b)):
            probs.append(f"{who}: window [{a}, {b}] is not finite")
            continue
        if b < a:
            probs.append(f"{who}: window ends at {b} before it starts at {a}")
            continue
        if b - a < need[i] * (1.0 - REL_LEN) - 4.0 * float(np.spacing(max(abs(a), abs(b)))):
            probs.append(f"{who}: window of {b - a:.6g} s is shorter than the {need[i]:.6g} s "
                         f"its upload needs")
        tol_t = 1e-12 * max(1.0, duration)
        if a < -tol_t or b > duration + tol_t:
            probs.append(f"{who}: window [{a:.6g}, {b:.6g}] s is outside the flight "
                         f"[0, {duration:.6g}] s")
            continue
        ts = np.concatenate([np.linspace(a, b, max(2, int(samples))),
                             vertex_times[(vertex_times >= a) & (vertex_times <= b)]])
        q = _positions(ts, pts, t_arr, t_dep)
        d = np.hypot(q[:, 0] - c[i, 0], q[:, 1] - c[i, 1])
        lim = rad[i] + SLACK * max(1.0, rad[i]) + ROUND * scale
        worst = int(np.argmax(d - lim))
        if d[worst] > lim:
            probs.append(f"{who}: at t = {ts[worst]:.6g} s the UAV is {d[worst]:.6g} m away, "
                         f"beyond its {rad[i]:.6g} m range")
    # channel limit: sweep over half-open windows
    k = int(channels)
    busy = np.flatnonzero(win[:, 1] > win[:, 0])
    if busy.size:
        ev_t = np.concatenate([win[busy, 0], win[busy, 1]])
        ev_d = np.concatenate([np.ones(busy.size, int), -np.ones(busy.size, int)])
        order = np.lexsort((ev_d, ev_t))          # ends (-1) before starts at equal times
        level, worst, at = 0, 0, 0.0
        for e in order:
            level += int(ev_d[e])
            if level > worst:
                worst, at = level, float(ev_t[e])
        if worst > k:
            probs.append(f"{worst} windows overlap at t = {at:.6g} s, more than the {k} "
                         f"channel(s)")
    if channel is not None:
        ch = np.asarray(channel).reshape(-1)
        if len(ch) != n:
            probs.append(f"{len(ch)} channels for {n} sensors")
        else:
            for bad in np.flatnonzero((ch < 0) | (ch >= k)):
                probs.append(f"sensor '{names[bad]}': channel {int(ch[bad])} outside 0..{k - 1}")
            for cv in np.unique(ch):
                on = busy[ch[busy] == cv]
                on = on[np.argsort(win[on, 0], kind="stable")]
                for x, y in itertools.pairwise(on):
                    if win[y, 0] < win[x, 1]:
                        probs.append(f"sensors '{names[x]}' and '{names[y]}' overlap on "
                                     f"channel {int(cv)}")
    return probs


def raise_problems(probs: list[str], what: str) -> None:
    """Raise :class:`TimelineCheckError` naming the first of ``probs`` (if any) of ``what``."""
    if probs:
        more = f" (and {len(probs) - 1} more)" if len(probs) > 1 else ""
        raise TimelineCheckError(f"internal error: {what} fail(s) its independent check: "
                                 f"{probs[0]}{more}")


def check_or_raise(*args: Any, **kw: Any) -> None:
    """:func:`check_timeline`, raising :class:`TimelineCheckError` on the first problem."""
    raise_problems(check_timeline(*args, **kw), "the upload timeline")


def check_plan_dict(doc: dict[str, Any], centers: ArrayLike, radii: ArrayLike,
                    upload_s: ArrayLike, ids: Sequence[str]) -> list[str]:
    """Check the plan.json fields (``path``, ``holds_s``, ``speed_mps``, ``channels``,
    ``schedule``) against the sensors, as an outside checker would read them."""
    by_id = {str(e["id"]): e for e in doc.get("schedule", [])}
    missing = [i for i in ids if str(i) not in by_id]
    if missing:
        return [f"sensor '{missing[0]}' has no window in the schedule"]
    win = [[float(by_id[str(i)]["t_start_s"]), float(by_id[str(i)]["t_end_s"])] for i in ids]
    ch = [int(by_id[str(i)]["channel"]) for i in ids]
    probs = check_timeline(doc["path"], doc["holds_s"], doc["speed_mps"], centers, radii,
                           upload_s, win, doc["channels"], ch, ids)
    if "duration_s" in doc:
        pts = np.asarray(doc["path"], dtype=float).reshape(-1, 2)
        dur = polyline_length(pts) / float(doc["speed_mps"]) \
            + float(np.sum(doc["holds_s"]))
        if abs(dur - float(doc["duration_s"])) > 1e-9 * max(1.0, dur):
            probs.append(f"duration_s {doc['duration_s']} differs from length / V + holds "
                         f"= {dur}")
    return probs
