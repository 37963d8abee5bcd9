"""Upload-aware planning: the path and holds of least mission energy (flight + hover).

A path that merely touches a region (assumption A1) leaves a sensor no time to upload; the
timeline (:mod:`dronemule.planning.uploads.timeline`) then holds the UAV there. Holding costs
hover power (168.5 W with the defaults), flying costs ``c`` J/m (118.6 W at 60 km/h for the
linear model), so it is usually cheaper to fly deeper into a region, so that a chord carries
the upload, than to hover; but not where sensors cluster on few channels, where the holds
come from contention.
:func:`plan_upload_aware` plans with each region shrunk by a depth ``delta_n`` (radius
``rho_n - delta_n``) and keeps the candidate of least energy:

(a) ``ideal``: no shrinking, the A1-ideal path with the least holds computed afterwards;
(b) ``shrink``: ``delta = min(rho, V T / 2)`` (the old ``--ensure-a1``): a point of the path that
    deep lies on at least ``V T`` of path in range whatever the path does, so only contention,
    the start and the end (and regions smaller than ``V T / 2``) still need holds;
(c) ``chord``: ``delta = rho - sqrt(rho^2 - (V T / 2)^2)``: a straight pass touching the
    shrunk region crosses the true one along exactly ``V T`` (a path turning there gets less);
    and ``mixed-*``: per-sensor depths proposed from a plan. Sensor ``n`` has the own deficit
    ``d_n = max(0, T_n - len_n / V)`` (``len_n`` its longest pass), of which shrinking can
    remove all but ``r_n = max(0, T_n - 2 rho_n / V)`` (a pass over the sensor). Its group of
    overlapping passes holds ``H`` and would keep about ``L = max(sum T / K - X / V, max r)``
    however deep the path went (``X`` the larger of the span and the longest chord
    ``min(V T_n, 2 rho_n)``). Where its share ``P_hover (H - L) (d_n - r_n) / sum (d - r)`` of
    the hover that shrinking could remove exceeds the flight ``c (min(V T_n, 2 rho_n) - len_n)``
    it costs (estimates), the depth grows by ``(V T_n - len_n) / 2`` (a point that much deeper
    adds at least that much path in range on either side). A second proposal sets depth 0 in
    groups whose holds are mostly kept anyway (``H - L <= H / 20`` with ``L > 0``: contention),
    a third one pulls the path through the middle of groups of several sensors that hold
    (depth ``rho_n - |s_n - centroid|``, so the passes are long together). Proposals start from
    (a), (b) and ``chord``, then from the two best candidates not yet expanded, for ``rounds``
    rounds.

Every candidate's timeline is verified by the independent check
(:mod:`dronemule.planning.uploads.timeline_check`) before it is compared. The result is never
worse in energy than (a) or (b), as both are candidates; among candidates within 1e-9 of the least
energy the one with the least hold wins (so tiny data gives no holds).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ...errors import InputError
from ..core.costs import UavModel, mission_energy
from ..core.geometry import cumulative_length
from .timeline import Timeline, chain_groups, in_range_intervals, schedule
from .timeline_check import check_or_raise

__all__ = ["Candidate", "UploadAwarePlan", "plan_upload_aware", "shrink_depths", "shrunk_problem"]


@dataclass(frozen=True, eq=False)
class Candidate:
    """One planned path with its timeline and energy.

    Attributes
    ----------
    name : str
        ``ideal``, ``shrink`` or ``mixed-k``.
    result : Any
        What ``solve_fn`` returned for the (possibly shrunk) problem; its ``path`` is the
        planned one, before hold vertices are inserted.
    timeline : Timeline
        Holds and windows for the true (unshrunk) radii.
    energy_j : dict
        ``{"flight", "hover", "total"}`` in J.
    shrunk : ndarray (N,)
        Depth ``delta_n`` (m) each region was shrunk by for planning (0: not shrunk).
    """

    name: str
    result: Any
    timeline: Timeline
    energy_j: dict[str, float]
    shrunk: np.ndarray

    def summary(self) -> dict[str, Any]:
        """Plain figures for reports and plan.json statistics."""
        tl = self.timeline
        return {"name": self.name, "length_m": tl.length_m, "holds_s": tl.hold_total_s,
                "duration_s": tl.duration_s, "energy_j": dict(self.energy_j),
                "shrunk": int(np.count_nonzero(self.shrunk > 0)), "exact_holds": bool(tl.exact)}


@dataclass(frozen=True, eq=False)
class UploadAwarePlan:
    """The chosen candidate and all candidates evaluated (in the order they were built)."""

    best: Candidate
    candidates: list[Candidate] = field(default_factory=list)
    aliases: dict[str, Candidate] = field(default_factory=dict)

    def by_name(self, name: str) -> Candidate:
        """The candidate called ``name``, or the one it coincided with (e.g. ``shrink`` is
        ``ideal`` when no sensor needs upload time)."""
        if name in self.aliases:
            return self.aliases[name]
        return next(c for c in self.candidates if c.name == name)

    def report(self) -> list[dict[str, Any]]:
        """One summary per candidate, the chosen one flagged ``best``."""
        return [dict(c.summary(), best=c is self.best) for c in self.candidates]


def shrink_depths(radii: ArrayLike, upload_s: ArrayLike, speed_mps: float,
                  kind: str = "full") -> np.ndarray:
    """Depths of candidates (b) (``kind='full'``: ``min(rho, V T / 2)``) and ``chord``
    (``rho - sqrt(rho^2 - (V T / 2)^2)``, ``rho`` where ``V T / 2 > rho``)."""
    rho = np.asarray(radii, dtype=float)
    half = float(speed_mps) * np.asarray(upload_s, dtype=float) / 2.0
    if kind == "full":
        return np.minimum(rho, half)
    if kind == "chord":
        return rho - np.sqrt(np.maximum((rho - half) * (rho + half), 0.0))
    raise ValueError(f"unknown kind {kind!r}")


def shrunk_problem(problem: Any, upload_s: ArrayLike, speed_mps: float,
                   depth: ArrayLike) -> Any:
    """The problem with region ``n`` shrunk to radius ``max(rho_n - depth_n, 0)``.

    ``depth`` may be a boolean mask: True means the full shrink ``V T_n / 2`` (candidate (b)).
    As ``--ensure-a1`` did, the slant range becomes ``sqrt(rho'^2 + h^2)``.
    """
    rho = np.asarray(problem.radii, dtype=float)
    d = np.asarray(depth)
    if d.dtype == bool:
        d = np.where(d, shrink_depths(rho, upload_s, speed_mps, "full"), 0.0)
    d = np.broadcast_to(d.astype(float), rho.shape)
    return problem.with_radii(np.where(d > 0, np.maximum(rho - d, 0.0), rho))


def _groups(path: np.ndarray, centers: np.ndarray, radii: np.ndarray, tt: np.ndarray,
            tl: Timeline, v: float, k: int):
    """Per sensor: own deficit and longest pass; per group of overlapping passes (as the
    scheduler forms them): its holds and an estimate of the holds left after shrinking."""
    iv = in_range_intervals(path, centers, radii)
    n = len(centers)
    lo, hi = np.zeros(n), np.zeros(n)
    for i, x in enumerate(iv):
        j = int(np.argmax(x[:, 1] - x[:, 0]))
        lo[i], hi[i] = x[j]
    ln = hi - lo
    deficit = np.where(tt > 0, np.maximum(0.0, tt - ln / v), 0.0)
    # even a pass over the sensor (region shrunk to 0) is in range for only 2 rho / V
    chord = np.minimum(v * tt, 2.0 * radii)
    resid = np.where(tt > 0, np.maximum(0.0, tt - chord / v), 0.0)
    gid = np.full(n, -1)
    need = np.flatnonzero(tt > 0)
    spans: list[list[float]] = []
    for members in chain_groups(lo, hi, need):
        gid[members] = len(spans)
        spans.append([lo[members[0]], max(hi[i] for i in members)])
    s_v = cumulative_length(tl.path)
    m = len(spans)
    g_hold, g_t, g_chord, g_resid = np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m)
    for gi, (a, b) in enumerate(spans):
        tol = 1e-9 * max(1.0, b)
        g_hold[gi] = float(np.sum(tl.holds_s[(s_v >= a - tol) & (s_v <= b + tol)]))
        g_chord[gi] = b - a
    for q in need:
        g = gid[q]
        g_t[g] += tt[q]
        g_chord[g] = max(g_chord[g], chord[q])
        g_resid[g] = max(g_resid[g], resid[q])
    # holds a group keeps however deep the path goes: channel contention, or a residual
    g_after = np.maximum(np.maximum(0.0, g_t / k - g_chord / v), g_resid)
    return deficit, ln, chord, resid, gid, g_hold, g_after


def _propose(cand: Candidate, centers: np.ndarray, radii: np.ndarray, tt: np.ndarray, v: float,
             k: int, p_hover: float, c_m: float) -> list[np.ndarray]:
    """The next depths to try from a candidate: deeper where it pays, and 0 in
    contention-bound groups (see the module notes)."""
    tl = cand.timeline
    deficit, ln, chord, resid, gid, g_hold, g_after = _groups(tl.path, centers, radii, tt,
                                                              tl, v, k)
    removable = np.maximum(0.0, deficit - resid)
    g_rem = np.zeros(len(g_hold))
    need = np.flatnonzero(tt > 0)
    np.add.at(g_rem, gid[need], removable[need])
    up = cand.shrunk.copy()
    for i in need:
        g = gid[i]
        if removable[i] > 0:
            gain = p_hover * max(0.0, g_hold[g] - g_after[g]) * removable[i] / g_rem[g]
            cost = c_m * max(0.0, chord[i] - ln[i])
            if gain > cost:
                up[i] = min(radii[i], up[i] + max(0.0, v * tt[i] - ln[i]) / 2.0)
    down = cand.shrunk.copy()
    bound = (g_after > 0) & (g_hold - g_after <= 0.05 * g_hold)
    members = np.bincount(gid[need], minlength=len(g_hold))
    for i in need:
        if bound[gid[i]] and members[gid[i]] > 1:
            down[i] = 0.0
    # contention: through the middle of the group, where the passes are longest together
    through = cand.shrunk.copy()
    for g in np.flatnonzero((members > 1) & (g_hold > 0)):
        mem = need[gid[need] == g]
        mid = centers[mem].mean(axis=0)
        reach = np.hypot(*(centers[mem] - mid).T) + 1e-3 * radii[mem]
        through[mem] = np.maximum(through[mem], np.maximum(radii[mem] - reach, 0.0))
    return [up, down, through]


def plan_upload_aware(problem: Any, solve_fn: Callable[[Any], Any], upload_s: ArrayLike,
                      speed_mps: float, *, uav: UavModel, channels: int = 1,
                      hover_power_w: float | None = None, rounds: int = 3,
                      max_solves: int = 12, ideal: Any = None) -> UploadAwarePlan:
    """Plan of least mission energy (flight + hover) among ideal, shrunk and mixed candidates.

    Parameters
    ----------
    problem : Problem
        The deployment (true ranges).
    solve_fn : callable
        ``solve_fn(problem) -> result`` with a ``path`` attribute (``(P, 2)``, start first and
        end last) that comes within range of every sensor of the problem it is given.
    upload_s : array_like (N,) or float
        Upload time ``T_n = B_n / R_b`` per sensor (s).
    speed_mps : float
        Cruise speed ``V``.
    channels : int
        Receiver channels ``K``.
    uav : UavModel
        UAV model pricing the flight (its speed should be ``V``), e.g.
        :class:`dronemule.energy.model.UavParams`.
    hover_power_w : float, optional
        Hover power; default ``uav.hover_power_w``.
    rounds : int
        Rounds of proposals after the first (from (a), (b) and ``chord``); each round expands
        the two best candidates not expanded yet (up to 6 solves).
    max_solves : int
        Most candidates in all, each one call of ``solve_fn`` ((a), (b) and ``chord`` always
        run).
    ideal : result, optional
        A result of ``solve_fn(problem)`` already at hand (saves one solve).

    Returns
    -------
    UploadAwarePlan
        ``best`` and every candidate, each verified by the independent timeline check.
    """
    centers = np.asarray(problem.centers, dtype=float)
    radii = np.asarray(problem.radii, dtype=float)
    n = len(centers)
    try:
        tt = np.broadcast_to(np.asarray(upload_s, dtype=float), (n,)).astype(float)
    except ValueError:
        raise InputError(f"upload times must have shape ({n},)") from None
    if not np.all(np.isfinite(tt)) or np.any(tt < 0):
        raise InputError("upload times must be finite and >= 0", field="data_bits")
    v = float(speed_mps)
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"speed must be > 0, got {speed_mps}", field="speed")
    k = int(channels)
    if k < 1 or k != channels:
        raise InputError(f"channels must be an integer >= 1, got {channels}", field="channels")
    e0 = mission_energy(0.0, 1.0, uav, hover_power_w=hover_power_w)
    p_hover = e0["hover"]
    c_m = mission_energy(1.0, 0.0, uav)["flight"] - mission_energy(0.0, 0.0, uav)["flight"]

    cands: list[Candidate] = []
    seen: dict[bytes, Candidate] = {}
    aliases: dict[str, Candidate] = {}

    def key(depth: np.ndarray) -> bytes:
        return np.where(tt > 0, depth, 0.0).astype(np.float64).tobytes()

    def build(name: str, depth: np.ndarray, res: Any = None) -> Candidate:
        depth = np.where(tt > 0, depth, 0.0).astype(np.float64)
        if key(depth) in seen:
            aliases[name] = seen[key(depth)]
            return seen[key(depth)]
        if res is None:
            res = solve_fn(shrunk_problem(problem, tt, v, depth) if depth.any() else problem)
        path = np.asarray(res.path, dtype=float)
        tl = schedule(path, centers, radii, tt, v, k)
        check_or_raise(tl.path, tl.holds_s, tl.speed_mps, centers, radii, tt, tl.windows,
                       tl.channels, tl.channel, ids=getattr(problem, "ids", None))
        en = mission_energy(tl.length_m, tl.hold_total_s, uav, hover_power_w=hover_power_w)
        cand = Candidate(name, res, tl, en, depth)
        cands.append(cand)
        seen[key(depth)] = cand
        return cand

    a = build("ideal", np.zeros(n), ideal)
    b = build("shrink", shrink_depths(radii, tt, v, "full"))
    ch = build("chord", shrink_depths(radii, tt, v, "chord"))
    frontier = [a, b, ch]
    expanded: set[int] = set()
    mixed = 0
    for _ in range(max(0, int(rounds)) + 1):
        for src in frontier:
            expanded.add(id(src))
            for depth in _propose(src, centers, radii, tt, v, k, p_hover, c_m):
                if key(depth) in seen or len(cands) >= max(3, int(max_solves)):
                    continue
                mixed += 1
                build(f"mixed-{mixed}", depth)
        # next: the two best candidates not expanded yet
        frontier = sorted((c for c in cands if id(c) not in expanded),
                          key=lambda c: c.energy_j["total"])[:2]
        if not frontier or len(cands) >= max(3, int(max_solves)):
            break
    e_min = min(c.energy_j["total"] for c in cands)
    close = [c for c in cands if c.energy_j["total"] <= e_min + 1e-9 * max(1.0, abs(e_min))]
    best = min(close, key=lambda c: (c.timeline.hold_total_s, c.energy_j["total"]))
    return UploadAwarePlan(best=best, candidates=cands, aliases=aliases)
