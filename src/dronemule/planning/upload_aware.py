"""Upload-aware planning: the path and holds of least mission energy (flight + hover).

A path that merely touches a region (assumption A1) leaves a sensor no time to upload; the
timeline (:mod:`dronemule.mission.timeline`) then holds the UAV there. Holding costs hover power
(168.5 W with the defaults), flying costs ``c`` J/m (118.6 W at 60 km/h for the linear model),
so it is often cheaper to fly deeper into a region, so that a crossing chord of length
``V T_n`` carries the upload, than to hover; but not where sensors cluster on few channels, where
the holds come from contention and shrinking only lengthens the path. :func:`plan_upload_aware`
builds candidates and keeps the one of least energy:

(a) ``ideal``: the A1-ideal path, with the least holds computed afterwards;
(b) ``shrink``: every region shrunk by ``V T_n / 2`` (a point of the path that deep in the
    region lies on a chord of at least ``V T_n``), then holds for what is left (contention,
    start and end);
(c) ``mixed-*``: only some regions shrunk. From a plan, sensor ``n`` has the own deficit
    ``d_n = max(0, T_n - len_n / V)`` (``len_n`` its longest pass), of which shrinking can remove
    all but ``r_n = max(0, T_n - 2 rho_n / V)`` (a pass over the sensor). Its group of
    overlapping passes holds ``H`` and would keep about ``L = max(sum T / K - X / V, max r)``
    however deep the path went (``X`` the larger of the span and the longest chord
    ``min(V T_n, 2 rho_n)``). ``n`` is worth shrinking when its share
    ``P_hover (H - L) (d_n - r_n) / sum (d - r)`` of the hover that shrinking could remove exceeds
    the flight ``c (min(V T_n, 2 rho_n) - len_n)`` it costs (estimates); shrunk sensors whose
    group's holds are all kept (``H <= L``) are released again. Starting from (a) and from (b),
    then from the best so far, for ``rounds`` rounds.

Every candidate's timeline is verified by the independent check
(:mod:`dronemule.mission.timeline_check`) before it is compared. The result is never worse in
energy than (a) or (b), as both are candidates; among candidates within 1e-9 of the least
energy the one with the least hold wins (so tiny data gives no holds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..mission.timeline import Timeline, in_range_intervals, mission_energy, schedule
from ..mission.timeline_check import check_or_raise

__all__ = ["Candidate", "UploadAwarePlan", "plan_upload_aware", "shrunk_problem"]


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
    shrunk : ndarray (N,) of bool
        Sensors whose region was shrunk for planning.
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
                "shrunk": int(np.count_nonzero(self.shrunk)), "exact_holds": bool(tl.exact)}


@dataclass(frozen=True, eq=False)
class UploadAwarePlan:
    """The chosen candidate and all candidates evaluated (in the order they were built)."""

    best: Candidate
    candidates: list[Candidate] = field(default_factory=list)

    def by_name(self, name: str) -> Candidate:
        """The candidate called ``name``."""
        return next(c for c in self.candidates if c.name == name)

    def report(self) -> list[dict[str, Any]]:
        """One summary per candidate, the chosen one flagged ``best``."""
        return [dict(c.summary(), best=c is self.best) for c in self.candidates]


def shrunk_problem(problem: Any, upload_s: np.ndarray, speed_mps: float,
                   mask: np.ndarray) -> Any:
    """The problem with the regions in ``mask`` shrunk by ``V T_n / 2`` (at least to 0).

    As ``--ensure-a1`` did: the slant range becomes ``sqrt(rho'^2 + h^2)``.
    """
    rho = np.asarray(problem.radii, dtype=float)
    shrink = np.where(mask, np.maximum(rho - speed_mps * upload_s / 2.0, 0.0), rho)
    h = float(problem.altitude)
    ranges = np.where(mask, np.sqrt(shrink ** 2 + h * h), np.asarray(problem.ranges, float))
    return problem.with_ranges(ranges)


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
    order = need[np.lexsort((hi[need], lo[need]))]
    spans: list[list[float]] = []
    reach = -math.inf
    for i in order:
        if lo[i] > reach:
            spans.append([lo[i], hi[i]])
        spans[-1][1] = max(spans[-1][1], hi[i])
        reach = max(reach, hi[i])
        gid[i] = len(spans) - 1
    seg = np.hypot(*np.diff(tl.path, axis=0).T) if len(tl.path) > 1 else np.zeros(0)
    s_v = np.concatenate([[0.0], np.cumsum(seg)])
    m = len(spans)
    g_hold, g_t, g_chord, g_resid = np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m)
    for gi, (a, b) in enumerate(spans):
        tol = 1e-9 * max(1.0, b)
        g_hold[gi] = float(np.sum(tl.holds_s[(s_v >= a - tol) & (s_v <= b + tol)]))
        g_chord[gi] = b - a
    for i in need:
        g = gid[i]
        g_t[g] += tt[i]
        g_chord[g] = max(g_chord[g], chord[i])
        g_resid[g] = max(g_resid[g], resid[i])
    # holds a group keeps however deep the path goes: channel contention, or a residual
    g_after = np.maximum(np.maximum(0.0, g_t / k - g_chord / v), g_resid)
    return deficit, ln, chord, resid, gid, g_hold, g_after


def _propose(cand: Candidate, centers: np.ndarray, radii: np.ndarray, tt: np.ndarray, v: float,
             k: int, p_hover: float, c_m: float) -> np.ndarray:
    """The next set of sensors to shrink, from a candidate (see the module notes)."""
    tl = cand.timeline
    deficit, ln, chord, resid, gid, g_hold, g_after = _groups(tl.path, centers, radii, tt,
                                                              tl, v, k)
    removable = np.maximum(0.0, deficit - resid)
    g_rem = np.zeros(len(g_hold))
    need = np.flatnonzero(tt > 0)
    np.add.at(g_rem, gid[need], removable[need])
    mask = cand.shrunk.copy()
    for i in need:
        g = gid[i]
        if removable[i] > 0:
            gain = p_hover * max(0.0, g_hold[g] - g_after[g]) * removable[i] / g_rem[g]
            cost = c_m * max(0.0, chord[i] - ln[i])
            if gain > cost:
                mask[i] = True
        if mask[i] and cand.shrunk[i] and g_after[g] > 0 and g_hold[g] <= g_after[g] * (1 + 1e-9):
            mask[i] = False   # its group keeps its holds anyway: shrinking buys nothing
    return mask


def plan_upload_aware(problem: Any, solve_fn: Callable[[Any], Any], upload_s: ArrayLike,
                      speed_mps: float, *, channels: int = 1, uav: Any = None,
                      hover_power_w: float | None = None, rounds: int = 2,
                      ideal: Any = None) -> UploadAwarePlan:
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
    uav : UavParams, optional
        UAV model pricing the flight (its speed should be ``V``).
    hover_power_w : float, optional
        Hover power; default the rotary model's ``P(0)``.
    rounds : int
        Rounds of the mixed search after the two seeds (0: only (a), (b) and one mixed
        candidate from each).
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

    def build(name: str, mask: np.ndarray, res: Any = None) -> Candidate:
        key = np.packbits(mask).tobytes()
        if key in seen:
            return seen[key]
        if res is None:
            res = solve_fn(shrunk_problem(problem, tt, v, mask) if mask.any() else problem)
        path = np.asarray(res.path, dtype=float)
        tl = schedule(path, centers, radii, tt, v, k)
        check_or_raise(tl.path, tl.holds_s, tl.speed_mps, centers, radii, tt, tl.windows,
                       tl.channels, tl.channel, ids=getattr(problem, "ids", None))
        en = mission_energy(tl.length_m, tl.hold_total_s, uav, hover_power_w=hover_power_w)
        cand = Candidate(name, res, tl, en, mask.copy())
        cands.append(cand)
        seen[key] = cand
        return cand

    none = np.zeros(n, dtype=bool)
    a = build("ideal", none, ideal)
    b = build("shrink", tt > 0)
    frontier = [a, b]
    mixed = 0
    for _ in range(max(0, int(rounds)) + 1):
        nxt = []
        for src in frontier:
            mask = _propose(src, centers, radii, tt, v, k, p_hover, c_m)
            if np.packbits(mask).tobytes() in seen:
                continue
            mixed += 1
            nxt.append(build(f"mixed-{mixed}", mask))
        if not nxt:
            break
        frontier = [min(cands, key=lambda c: c.energy_j["total"])]
    e_min = min(c.energy_j["total"] for c in cands)
    close = [c for c in cands if c.energy_j["total"] <= e_min + 1e-9 * max(1.0, abs(e_min))]
    best = min(close, key=lambda c: (c.timeline.hold_total_s, c.energy_j["total"]))
    return UploadAwarePlan(best=best, candidates=cands)
