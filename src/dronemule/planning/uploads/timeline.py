"""Upload timeline of a fixed path: when each sensor uploads and where the UAV must hold.

The model is ``shared/reference/mission-timeline.md``: the UAV flies the polyline at speed
``V``, may hover ``holds_s[i]`` at vertex ``i``, sensor ``n`` needs one contiguous window of
``T_n`` seconds while the UAV is within its horizontal radius, and at most ``K`` windows overlap.
:func:`schedule` returns the windows and the least hold time it can find; :func:`in_range_intervals`
gives the exact arc-length intervals in range; the energy is priced by
:func:`dronemule.planning.core.costs.mission_energy`.

Algorithm and what is proven
----------------------------
1. *Intervals.* Each sensor's in-range set along the path is a union of closed arc-length
   intervals (closed-form segment/disk intersection with the service radius of the planners'
   final coverage check, :func:`dronemule.planning.core.geometry.segment_disk_intervals`).
   Each sensor uses its longest interval (a path may enter a disk more than once; this choice
   is a heuristic).
2. *Hold sites suffice (proven).* Call ``S(x)`` the set of sensors whose chosen interval contains
   arc position ``x``. It is constant between consecutive interval end points, and at an end
   point it contains the sets of both neighbouring open cells (the intervals are closed). A hold
   can slide along a stretch of constant ``S`` without changing which sensors are in range at
   any instant, and from a cell onto an adjacent end point (whose set is a superset). Hence
   restricting holds to interval end points loses nothing; an optimal hold at an end point is moved
   onto an existing vertex, or an inserted one, with the same in-range set (the middle of an
   adjacent cell with an equal set, or the point itself for a tangent touch or touching disks),
   which leaves every window valid.
3. *Groups (proven).* Intervals whose union is connected form a group; windows of different
   groups never interact (a window ends before the UAV leaves its interval, and the next group's
   intervals start later), so the minimal hold is the sum over groups.
4. *Fixed chains: exact (proven).* "At most K windows at any instant" holds iff the windows split
   into at most K chains of pairwise disjoint windows (interval graphs are perfect). For fixed
   chains (an order on each channel), with ``C_j`` the cumulative hold up to site ``j``, every
   constraint is a difference constraint: ``a_i >= alpha_i/V + C_{lo_i - 1}``,
   ``b_i = a_i + T_i``, ``b_i <= beta_i/V + C_{hi_i}``, ``a_i >= b_pred(i)``,
   ``C_j >= C_{j-1} + g_j`` (``g`` the given minimum holds). The least solution (longest paths
   from the origin in a DAG, computed in O(sites + windows)) minimises every ``C_j`` at once,
   so ``C_last`` is the exact minimal hold for those chains. A chain is consistent iff no window
   comes after one whose interval starts after its own ends; otherwise it is infeasible.
5. *Chains: exact for small groups, heuristic above.* Deciding whether a path needs no hold at
   all is strongly NP-hard already for K = 1 (it contains single-machine sequencing with release
   times and deadlines, Garey & Johnson SS1: a job ``[r, d]`` of length ``p`` is a disk of radius
   ``(d - r) / 2`` centred on a straight path at ``(r + d) / 2``, V = 1, T = p). A lone window
   needs exactly its deficit ``max(0, T - len / V)``. For a group with at most
   :data:`EXACT_LIMIT` chain structures (K = 1: up to 7 windows; K = 2 and 3: up to 6) every
   consistent structure is evaluated, so the hold is the exact minimum (for the chosen
   intervals). Larger groups get list scheduling under four priority rules (deadline, release,
   midpoint, latest start), each window appended to the chain that adds least hold, then local
   search (move one window to its best position in any chain) within a fixed evaluation budget:
   a heuristic, never worse than its start, with no proven bound. :attr:`Timeline.exact` says
   which case applied, :attr:`Timeline.lower_bound_s` gives a proven lower bound on the hold for
   the chosen intervals (per group ``max(sum T / K - span / V, max_n (T_n - len_n / V))``,
   clipped at 0 and at least the given holds in it, plus the given holds outside groups).
   Tests: brute force (every arrangement into <= K chains, one LP each over more hold sites
   than the scheduler uses) on up to 5 windows for K = 1, 2, 3, and the heuristic forced on
   small groups against the exact minimum.

Sensors with ``T_n = 0`` get a zero-length window at their first in-range time and no channel
time. Windows are half-open for the channel count: one ending at ``t`` and one starting at ``t``
do not overlap.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from ...errors import InfeasibleError, InputError
from ..core.geometry import (
    cumulative_length,
    polyline_length,
    segment_disk_intervals,
    segment_lengths,
    service_reach,
)
from ..core.spatial import segment_disk_candidates

__all__ = [
    "EXACT_LIMIT",
    "Timeline",
    "arrival_times",
    "in_range_intervals",
    "schedule",
]

EXACT_LIMIT = 5040
"""Largest number of chain structures of a group that :func:`schedule` enumerates exhaustively."""
SEARCH_EVALS = 20000
"""Evaluation budget of the local search in one large group (deterministic)."""


def arrival_times(path: ArrayLike, holds_s: ArrayLike, speed_mps: float) -> np.ndarray:
    """When a UAV flying ``path`` at ``speed_mps`` and holding ``holds_s[i]`` at vertex ``i``
    arrives at each vertex (s from take-off); it leaves vertex ``i`` at ``arrival + hold``."""
    h = np.asarray(holds_s, dtype=float).reshape(-1)
    out = np.zeros(h.shape[0])
    legs = segment_lengths(np.asarray(path, dtype=float)) / float(speed_mps)
    np.cumsum(legs + h[:-1], out=out[1:])
    return out


# --------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class Timeline:
    """A path with holds and an upload window per sensor.

    Attributes
    ----------
    path : array (P, 2)
        The flown polyline, possibly with vertices inserted to hold at.
    holds_s : array (P,)
        Hover time at each vertex (s).
    windows : array (N, 2)
        Start and end time of each sensor's upload (s from take-off).
    channel : array (N,) of int
        Receiver channel of each window (0 .. K-1).
    speed_mps : float
        Cruise speed ``V``.
    channels : int
        Number of receiver channels ``K``.
    upload_s : array (N,)
        Upload time ``T_n`` each sensor needs.
    inserted : array (P,) of bool
        True for the vertices :func:`schedule` inserted.
    exact : bool
        True when every group was solved by exhaustive enumeration (the hold is then the
        minimum for the chosen intervals, see the module notes).
    lower_bound_s : float
        A proven lower bound on the total hold for this path.
    """

    path: np.ndarray
    holds_s: np.ndarray
    windows: np.ndarray
    channel: np.ndarray
    speed_mps: float
    channels: int
    upload_s: np.ndarray
    inserted: np.ndarray
    exact: bool = True
    lower_bound_s: float = 0.0

    @property
    def length_m(self) -> float:
        """Length of :attr:`path` in metres."""
        return polyline_length(self.path)

    @property
    def hold_total_s(self) -> float:
        """Sum of the holds (s)."""
        return float(np.sum(self.holds_s))

    @property
    def duration_s(self) -> float:
        """Mission duration ``length / V + sum(holds)`` (s)."""
        return self.length_m / self.speed_mps + self.hold_total_s

    def to_dict(self, ids: Sequence[str]) -> dict[str, Any]:
        """The plan.json fields of the reference note (``energy_j`` is the caller's).

        Parameters
        ----------
        ids : sequence of str
            Sensor identifiers, in the order of the sensors given to :func:`schedule`.
        """
        if len(ids) != len(self.windows):
            raise InputError(f"got {len(ids)} ids for {len(self.windows)} windows")
        order = np.lexsort((np.arange(len(ids)), self.windows[:, 0]))
        return {"speed_mps": float(self.speed_mps), "channels": int(self.channels),
                "holds_s": [float(h) for h in self.holds_s],
                "schedule": [{"id": str(ids[i]), "t_start_s": float(self.windows[i, 0]),
                              "t_end_s": float(self.windows[i, 1]),
                              "channel": int(self.channel[i])} for i in order],
                "duration_s": float(self.duration_s)}


# --------------------------------------------------------------------------- inputs
def _as_points(a: ArrayLike, name: str) -> np.ndarray:
    p = np.asarray(a, dtype=float)
    if p.size == 0:
        p = p.reshape(0, 2)
    if p.ndim != 2 or p.shape[1] != 2:
        raise InputError(f"{name} must have shape (n, 2), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InputError(f"{name} must be finite")
    return np.ascontiguousarray(p)


def _per_sensor(v: ArrayLike, n: int, name: str) -> np.ndarray:
    try:
        out = np.broadcast_to(np.asarray(v, dtype=float), (n,)).astype(float)
    except ValueError:
        raise InputError(f"{name} must have shape ({n},), got {np.shape(v)}") from None
    if not np.all(np.isfinite(out)) or np.any(out < 0):
        raise InputError(f"{name} must be finite and >= 0", field=name)
    return out


# --------------------------------------------------------------------------- intervals
def chain_groups(lo: np.ndarray, hi: np.ndarray, members: np.ndarray) -> list[list[int]]:
    """The connected unions of the closed intervals ``[lo[i], hi[i]]`` of ``members``: groups
    of members, each in order of (lo, hi), the groups in order along the path."""
    groups: list[list[int]] = []
    reach = -math.inf
    for i in members[np.lexsort((hi[members], lo[members]))]:
        if lo[i] > reach:
            groups.append([int(i)])
        else:
            groups[-1].append(int(i))
        reach = max(reach, hi[i])
    return groups


@njit(cache=True)
def _merge(sensor: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                          np.ndarray]:
    """Merge sorted (by sensor, lo) closed intervals that touch or overlap."""
    m = len(sensor)
    out_s = np.empty(m, dtype=np.int64)
    out_lo = np.empty(m)
    out_hi = np.empty(m)
    k = -1
    for t in range(m):
        if k >= 0 and out_s[k] == sensor[t] and lo[t] <= out_hi[k]:
            out_hi[k] = max(out_hi[k], hi[t])
        else:
            k += 1
            out_s[k] = sensor[t]
            out_lo[k] = lo[t]
            out_hi[k] = hi[t]
    return out_s[:k + 1], out_lo[:k + 1], out_hi[:k + 1]


def _intervals_flat(path: np.ndarray, centers: np.ndarray, radii: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All in-range components as flat arrays ``(sensor, lo, hi)`` sorted by sensor and lo."""
    n = len(centers)
    empty = (np.zeros(0, np.int64), np.zeros(0), np.zeros(0))
    if n == 0 or len(path) == 0:
        return empty
    p = path if len(path) > 1 else np.vstack([path, path])
    seg = segment_lengths(p)
    s = cumulative_length(p)
    scale = max(1.0, float(np.max(np.abs(p))), float(np.max(np.abs(centers))))
    rr = service_reach(radii, scale)  # a bound of the per-pair slack, for the candidates only
    a, b = p[:-1], p[1:]
    k, j = segment_disk_candidates(a, b, centers, rr)
    if k.size == 0:
        return empty
    # the chord of every candidate pair with the final check's own service radius, so a path
    # that check accepts has an interval for every sensor it serves
    t0, t1 = segment_disk_intervals(a[k], b[k], centers[j], radii[j], slack=True)
    keep = t0 <= t1
    ln = seg[k]
    glo = s[k] + t0 * ln
    ghi = np.where(t1 >= 1.0, s[k + 1], s[k] + t1 * ln)
    glo = np.where(t0 <= 0.0, s[k], np.minimum(glo, ghi))
    j, glo, ghi = j[keep], glo[keep], ghi[keep]
    order = np.lexsort((glo, j))
    return _merge(j[order], glo[order], ghi[order])


def in_range_intervals(path: ArrayLike, centers: ArrayLike, radii: ArrayLike) -> list[np.ndarray]:
    """Per sensor, the closed arc-length intervals of the path within its horizontal radius.

    Parameters
    ----------
    path : array_like (P, 2)
        The polyline (metres).
    centers : array_like (N, 2)
        Sensor positions.
    radii : array_like (N,) or float
        Horizontal radii ``rho_n`` (the final check's service slack is added).

    Returns
    -------
    list of ndarray (k_n, 2)
        For each sensor, the disjoint intervals ``[s_in, s_out]`` (arc length from ``path[0]``),
        sorted; empty when the path never comes within range.
    """
    p = _as_points(path, "path")
    c = _as_points(centers, "centers")
    r = _per_sensor(radii, len(c), "radii")
    sn, lo, hi = _intervals_flat(p, c, r)
    out = [np.zeros((0, 2)) for _ in range(len(c))]
    if len(sn):
        cuts = np.flatnonzero(np.diff(sn)) + 1
        for grp in np.split(np.arange(len(sn)), cuts):
            out[int(sn[grp[0]])] = np.column_stack([lo[grp], hi[grp]])
    return out


# --------------------------------------------------------------------------- exact chains
@njit(cache=True)
def _least(m: int, g: np.ndarray, lo: np.ndarray, hi: np.ndarray, rel: np.ndarray,
           dl: np.ndarray, tt: np.ndarray, pred: np.ndarray, active: np.ndarray
           ) -> tuple[float, np.ndarray, np.ndarray]:
    """Least solution of the difference constraints of fixed chains (module notes, 4).

    Nodes: ``C_0..C_{m-1}``, ``a_i`` (m + i), ``b_i`` (m + n + i). Returns ``(C_last, C, a)``;
    ``C_last = inf`` when the chains are inconsistent (a cycle).
    """
    n = len(lo)
    nv = m + 2 * n
    # edges u -> v with weight w: x_v >= x_u + w
    ne = (m - 1) + 4 * n
    eu = np.empty(ne, np.int64)
    ev = np.empty(ne, np.int64)
    ew = np.empty(ne)
    e = 0
    for j in range(1, m):
        eu[e] = j - 1
        ev[e] = j
        ew[e] = g[j]
        e += 1
    val = np.full(nv, -np.inf)
    val[0] = g[0]
    for i in range(n):
        if not active[i]:
            continue
        if lo[i] > 0:
            eu[e] = lo[i] - 1
            ev[e] = m + i
            ew[e] = rel[i]
            e += 1
        else:
            val[m + i] = rel[i]
        if pred[i] >= 0:
            eu[e] = m + n + pred[i]
            ev[e] = m + i
            ew[e] = 0.0
            e += 1
        eu[e] = m + i
        ev[e] = m + n + i
        ew[e] = tt[i]
        e += 1
        eu[e] = m + n + i
        ev[e] = hi[i]
        ew[e] = -dl[i]
        e += 1
    indeg = np.zeros(nv, np.int64)
    cnt = np.zeros(nv + 1, np.int64)
    for t in range(e):
        indeg[ev[t]] += 1
        cnt[eu[t] + 1] += 1
    for v in range(nv):
        cnt[v + 1] += cnt[v]
    adj = np.empty(e, np.int64)
    fill = cnt[:-1].copy()
    for t in range(e):
        adj[fill[eu[t]]] = t
        fill[eu[t]] += 1
    queue = np.empty(nv, np.int64)
    qh = 0
    qt = 0
    nodes = 0
    for v in range(nv):
        if v >= m and v < m + n and not active[v - m]:
            continue
        if v >= m + n and not active[v - m - n]:
            continue
        nodes += 1
        if indeg[v] == 0:
            queue[qt] = v
            qt += 1
    while qh < qt:
        u = queue[qh]
        qh += 1
        for q in range(cnt[u], cnt[u + 1]):
            t = adj[q]
            v = ev[t]
            val[v] = max(val[v], val[u] + ew[t])
            indeg[v] -= 1
            if indeg[v] == 0:
                queue[qt] = v
                qt += 1
    if qt < nodes:
        return np.inf, val[:m], val[m:m + n]
    c = val[:m].copy()
    for j in range(1, m):          # C_j is never below C_{j-1} + g_j (already), nor -inf
        c[j] = max(c[j], c[j - 1] + g[j])
    return c[m - 1], c, val[m:m + n].copy()


def _lah_total(n: int, k: int) -> int:
    """Number of ways to arrange n labelled windows into at most k unlabelled chains."""
    tot = 0
    for j in range(1, min(n, k) + 1):
        tot += math.comb(n - 1, j - 1) * math.factorial(n) // math.factorial(j)
    return tot


class _Group:
    """One connected group of windows with its sites and the chain evaluator."""

    def __init__(self, lo_s: np.ndarray, hi_s: np.ndarray, tt: np.ndarray, v: float,
                 extra_sites: np.ndarray, extra_g: np.ndarray, k: int) -> None:
        self.lo_s, self.hi_s, self.tt, self.k = lo_s, hi_s, tt, k
        sites = np.unique(np.concatenate([lo_s, hi_s, extra_sites]))
        self.sites = sites
        g = np.zeros(len(sites))
        if len(extra_sites):
            np.add.at(g, np.searchsorted(sites, extra_sites), extra_g)
        self.g = g
        self.lo = np.searchsorted(sites, lo_s).astype(np.int64)
        self.hi = np.searchsorted(sites, hi_s).astype(np.int64)
        self.rel = lo_s / v
        self.dl = hi_s / v
        self.n = len(lo_s)
        self._all = np.ones(self.n, np.bool_)
        self.evals = 0

    def _pred(self, chains: list[list[int]]) -> np.ndarray | None:
        """Predecessor of each window in its chain (-1 first), None if a chain is inconsistent."""
        pred = np.full(self.n, -1, np.int64)
        for ch in chains:
            if len(ch) < 2:
                continue
            a = np.asarray(ch, np.int64)
            if np.any(np.maximum.accumulate(self.lo[a])[:-1] > self.hi[a[1:]]):
                return None
            pred[a[1:]] = a[:-1]
        return pred

    def cost(self, chains: list[list[int]], active: np.ndarray | None = None) -> float:
        """Exact least total hold of the group for these chains (inf if inconsistent)."""
        pred = self._pred(chains)
        if pred is None:
            return math.inf
        act = self._all if active is None else active
        self.evals += 1
        return float(_least(len(self.sites), self.g, self.lo, self.hi, self.rel, self.dl,
                            self.tt, pred, act)[0])

    def solve_chains(self, chains: list[list[int]]) -> tuple[np.ndarray, np.ndarray]:
        """``(C, a)``: cumulative holds per site and window starts (group-local clock)."""
        pred = self._pred(chains)
        assert pred is not None
        tot, c, a = _least(len(self.sites), self.g, self.lo, self.hi, self.rel, self.dl,
                           self.tt, pred, self._all)
        assert math.isfinite(tot)
        return c, a

    # ---------------------------------------------------------------- exhaustive
    def exhaustive(self) -> tuple[float, list[list[int]]]:
        """Every consistent arrangement into at most K chains (exact)."""
        best = (math.inf, [list(range(self.n))])
        lo, hi = self.lo, self.hi

        def perms(block: list[int]):
            # consistent orders of one block, pruned as they are built
            def rec(prefix: list[int], rest: list[int], mx: int):
                if not rest:
                    yield list(prefix)
                    return
                for idx, w in enumerate(rest):
                    if mx > hi[w]:
                        continue
                    prefix.append(w)
                    yield from rec(prefix, rest[:idx] + rest[idx + 1:], max(mx, int(lo[w])))
                    prefix.pop()
            yield from rec([], block, -1)

        def partitions(items: list[int], blocks: list[list[int]]):
            if not items:
                yield [list(b) for b in blocks]
                return
            x = items[0]
            for b in blocks:
                b.append(x)
                yield from partitions(items[1:], blocks)
                b.pop()
            if len(blocks) < self.k:
                blocks.append([x])
                yield from partitions(items[1:], blocks)
                blocks.pop()

        for part in partitions(list(range(self.n)), []):
            for combo in itertools.product(*[list(perms(b)) for b in part]):
                c = self.cost(list(combo))
                if c < best[0] - 1e-12:
                    best = (c, [list(ch) for ch in combo])
        return best

    # ---------------------------------------------------------------- heuristic
    def heuristic(self) -> tuple[float, list[list[int]]]:
        """List scheduling under four priorities, then one-window moves (budgeted)."""
        n, k = self.n, self.k
        keys = [np.lexsort((self.lo_s, self.hi_s)),                      # deadline
                np.lexsort((self.hi_s, self.lo_s)),                      # release
                np.lexsort((self.lo_s, self.lo_s + self.hi_s)),          # midpoint
                np.lexsort((self.lo_s, self.dl - self.tt))]              # latest start
        best: tuple[float, list[list[int]]] = (math.inf, [])
        for order in keys:
            chains: list[list[int]] = [[] for _ in range(min(k, n))]
            active = np.zeros(n, np.bool_)
            for w in order:
                active[w] = True
                choice, cbest = 0, math.inf
                for ci in range(len(chains)):
                    chains[ci].append(int(w))
                    c = self.cost([ch for ch in chains if ch], active)
                    chains[ci].pop()
                    if c < cbest - 1e-12:
                        choice, cbest = ci, c
                    if not chains[ci]:
                        break       # empty chains are interchangeable
                chains[choice].append(int(w))
            c = self.cost([ch for ch in chains if ch])
            if c < best[0]:
                best = (c, [list(ch) for ch in chains if ch])
        return self._local_search(*best)

    def _local_search(self, cur: float, chains: list[list[int]]) -> tuple[float, list[list[int]]]:
        n, budget = self.n, self.evals + SEARCH_EVALS
        improved = True
        while improved and self.evals < budget and cur > 1e-12:
            improved = False
            for w in range(n):
                if self.evals >= budget:
                    break
                src = next(ci for ci, ch in enumerate(chains) if w in ch)
                pos = chains[src].index(w)
                base = [list(ch) for ch in chains]
                base[src].pop(pos)
                targets = [ci for ci, ch in enumerate(base) if ch]
                if len(targets) < self.k:
                    base.append([])
                    targets.append(len(base) - 1)
                mv = None
                for ci in targets:
                    ch = base[ci]
                    for p in self._positions(ch, w):
                        if ci == src and p == pos:
                            continue
                        ch.insert(p, w)
                        c = self.cost([x for x in base if x])
                        ch.pop(p)
                        if c < cur - 1e-9 * max(1.0, cur):
                            cur, mv = c, (ci, p)
                if mv is not None:
                    base[mv[0]].insert(mv[1], w)
                    chains = [x for x in base if x]
                    improved = True
        return cur, chains

    def _positions(self, ch: list[int], w: int) -> list[int]:
        """Insertion positions of ``w`` into ``ch`` that keep the chain consistent."""
        if not ch:
            return [0]
        los = self.lo[np.asarray(ch)]
        his = self.hi[np.asarray(ch)]
        pre = np.concatenate([[-1], np.maximum.accumulate(los)])           # max lo before p
        suf = np.concatenate([np.minimum.accumulate(his[::-1])[::-1], [np.iinfo(np.int64).max]])
        ok = (pre <= self.hi[w]) & (self.lo[w] <= suf)
        return np.flatnonzero(ok).tolist()


# --------------------------------------------------------------------------- schedule
def schedule(path: ArrayLike, centers: ArrayLike, radii: ArrayLike, upload_s: ArrayLike,
             speed_mps: float, channels: int = 1, holds_s: ArrayLike | None = None) -> Timeline:
    """Upload windows of every sensor along a fixed path, with the least hold time found.

    Parameters
    ----------
    path : array_like (P, 2)
        The polyline the UAV flies (metres), ``P >= 1``.
    centers : array_like (N, 2)
        Sensor positions.
    radii : array_like (N,) or float
        Horizontal radii ``rho_n = sqrt(R_n^2 - h^2)``.
    upload_s : array_like (N,) or float
        Upload time ``T_n = B_n / R_b`` of each sensor (s).
    speed_mps : float
        Cruise speed ``V`` (> 0).
    channels : int
        Receiver channels ``K`` (>= 1).
    holds_s : array_like (P,), optional
        Holds already required at the vertices (kept as minimums; default none).

    Returns
    -------
    Timeline
        Path (with inserted hold vertices), holds, windows, channels; see the module notes for
        what is exact.

    Raises
    ------
    InputError
        Bad shapes or values (speed <= 0, channels < 1, negative or non-finite times).
    InfeasibleError
        A sensor the path never comes within range of.
    """
    p = _as_points(path, "path")
    if len(p) == 0:
        raise InputError("path must have at least one point")
    c = _as_points(centers, "centers")
    n = len(c)
    r = _per_sensor(radii, n, "radii")
    tt = _per_sensor(upload_s, n, "upload_s")
    v = float(speed_mps)
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"speed must be > 0, got {speed_mps}", field="speed")
    if isinstance(channels, bool) or int(channels) != channels or int(channels) < 1:
        raise InputError(f"channels must be an integer >= 1, got {channels}", field="channels")
    k = int(channels)
    g0 = np.zeros(len(p)) if holds_s is None else _per_sensor(holds_s, len(p), "holds_s")
    s_v = cumulative_length(p)

    sn, lo, hi = _intervals_flat(p, c, r)
    cnt = np.bincount(sn, minlength=n)
    if np.any(cnt == 0):
        bad = int(np.flatnonzero(cnt == 0)[0])
        raise InfeasibleError(f"the path never comes within range of sensor {bad}")
    starts = np.concatenate([[0], np.cumsum(cnt)[:-1]])
    # chosen interval: the longest (first among equals); T = 0: the first
    choose = np.empty(n, np.int64)
    length = hi - lo
    for i in range(n):
        a0, a1 = starts[i], starts[i] + cnt[i]
        choose[i] = a0 if tt[i] == 0 else a0 + int(np.argmax(length[a0:a1]))
    alpha, beta = lo[choose], hi[choose]

    # groups: connected unions of the chosen intervals of the sensors that need time
    need = np.flatnonzero(tt > 0)
    groups = chain_groups(alpha, beta, need)

    vert_hold = np.flatnonzero(g0 > 0)
    add_pos: list[float] = []          # arc positions of the added holds and their seconds
    add_h: list[float] = []
    win_local = np.zeros(n)
    chan = np.zeros(n, np.int64)
    exact = True
    lb_total = float(np.sum(g0))
    gdata = []
    for members in groups:
        mem = np.asarray(members)
        a_s, b_s = alpha[mem], beta[mem]
        span_lo, span_hi = float(a_s.min()), float(b_s.max())
        inside = vert_hold[(s_v[vert_hold] >= span_lo) & (s_v[vert_hold] <= span_hi)] \
            if vert_hold.size else vert_hold
        g_in = float(np.sum(g0[inside]))
        if len(mem) == 1 and inside.size == 0:
            # one window, no given hold: the deficit, held inside its interval (fast path)
            i = int(mem[0])
            win_local[i] = a_s[0] / v
            deficit = tt[i] - (b_s[0] - a_s[0]) / v
            lb_total += max(0.0, deficit)
            gdata.append((mem, span_lo))
            if deficit > 0:
                add_pos.append(_place_in(float(a_s[0]), float(b_s[0]), s_v))
                add_h.append(float(deficit))
            continue
        grp = _Group(a_s, b_s, tt[mem], v, s_v[inside], g0[inside], k)
        if _lah_total(len(mem), k) <= EXACT_LIMIT:
            cost, chains = grp.exhaustive()
        else:
            cost, chains = grp.heuristic()
            exact = False
        if not math.isfinite(cost):  # pragma: no cover - a single chain by start is consistent
            raise RuntimeError("no consistent chain arrangement")
        cc, a_loc = grp.solve_chains(chains)
        lb_total += max(0.0, float(np.sum(tt[mem])) / k - (span_hi - span_lo) / v,
                        float(np.max(tt[mem] - (b_s - a_s) / v)), g_in) - g_in
        for ci, ch in enumerate(chains):
            for w in ch:
                chan[mem[w]] = ci
        win_local[mem] = a_loc
        inc = np.diff(np.concatenate([[0.0], cc])) - grp.g
        for j in np.flatnonzero(inc > 0):
            add_pos.append(_hold_place(grp, int(j), s_v))
            add_h.append(float(inc[j]))
        gdata.append((mem, span_lo))

    # each added hold sits on a vertex (existing or inserted) with the same in-range set
    new_p, new_s, new_g, inserted, idx_of = _insert_vertices(p, s_v, g0, add_pos)
    for q, h in zip(idx_of, add_h):
        new_g[q] += h

    # absolute clock: all holds at positions strictly before a group's span shift it
    hold_pos = new_s[new_g > 0]
    hold_val = new_g[new_g > 0]
    csum = np.concatenate([[0.0], np.cumsum(hold_val)])
    win = np.zeros((n, 2))
    for mem, span_lo in gdata:
        off = csum[np.searchsorted(hold_pos, span_lo, side="left")]
        # b = a + T on the group's clock first, exactly as the chains were solved, so that a
        # window that starts when its predecessor ends does so to the last bit
        win[mem, 1] = (win_local[mem] + tt[mem]) + off
        win[mem, 0] = win_local[mem] + off
    zero = np.flatnonzero(tt == 0)
    if zero.size:
        off = csum[np.searchsorted(hold_pos, alpha[zero], side="left")]
        win[zero, 0] = alpha[zero] / v + off
        win[zero, 1] = win[zero, 0]
    return Timeline(path=_ro(new_p), holds_s=_ro(new_g), windows=_ro(win), channel=_ro(chan),
                    speed_mps=v, channels=k, upload_s=_ro(tt), inserted=_ro(inserted),
                    exact=exact, lower_bound_s=lb_total)


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


def _label(grp: _Group, x_lo: int, x_hi: int) -> frozenset[int]:
    """Windows of the group whose interval covers sites ``x_lo .. x_hi`` (indices)."""
    return frozenset(np.flatnonzero((grp.lo <= x_lo) & (grp.hi >= x_hi)).tolist())


def _hold_place(grp: _Group, j: int, s_v: np.ndarray) -> float:
    """Arc position to hold at for a hold found at site ``j``: same in-range set, preferring an
    existing vertex, then the middle of an adjacent cell, then the site itself."""
    x = float(grp.sites[j])
    lab = _label(grp, j, j)
    regions = []
    if j + 1 < len(grp.sites) and _label(grp, j, j + 1) == lab:
        regions.append((x, float(grp.sites[j + 1])))
    if j > 0 and _label(grp, j - 1, j) == lab:
        regions.append((float(grp.sites[j - 1]), x))
    cands = [x] + [q for lo_, hi_ in regions for q in (lo_, hi_)]
    lo_all, hi_all = min(cands), max(cands)
    vs = np.flatnonzero((s_v >= lo_all) & (s_v <= hi_all))
    good = []
    for q in vs:
        sq = float(s_v[q])
        if sq == x or any(lo_ < sq < hi_ for lo_, hi_ in regions):
            good.append(sq)
    if good:
        mid = 0.5 * (regions[0][0] + regions[0][1]) if regions else x
        return min(good, key=lambda sq: (abs(sq - mid), sq))
    if regions:
        lo_, hi_ = max(regions, key=lambda t: t[1] - t[0])
        return 0.5 * (lo_ + hi_)
    return x


def _place_in(lo: float, hi: float, s_v: np.ndarray) -> float:
    """Hold position for a lone window on ``[lo, hi]``: the vertex in it nearest its middle,
    else the middle (the nearest point to the sensor for a tangent touch)."""
    mid = 0.5 * (lo + hi)
    i0 = np.searchsorted(s_v, lo, side="left")
    i1 = np.searchsorted(s_v, hi, side="right")
    if i1 > i0:
        cand = s_v[i0:i1]
        return float(cand[int(np.argmin(np.abs(cand - mid)))])
    return mid


def _insert_vertices(p: np.ndarray, s_v: np.ndarray, g0: np.ndarray, place: list[float]):
    """Insert vertices at arc positions ``place`` (reusing existing vertices at equal arc
    length); returns the new path, arc lengths, holds, inserted mask and the vertex index of
    each requested position."""
    q = np.unique(np.asarray(place, dtype=float))
    pos = np.searchsorted(s_v, q, side="left")
    new = (pos >= len(s_v)) | (s_v[np.minimum(pos, len(s_v) - 1)] != q)
    q, pos = q[new], pos[new]
    if q.size:
        assert np.all((pos > 0) & (pos < len(s_v)))
        f = (q - s_v[pos - 1]) / (s_v[pos] - s_v[pos - 1])
        pts = p[pos - 1] + f[:, None] * (p[pos] - p[pos - 1])
        new_p = np.insert(p, pos, pts, axis=0)
        new_s = np.insert(s_v, pos, q)
        new_g = np.insert(g0, pos, 0.0)
        ins = np.insert(np.zeros(len(p), bool), pos, True)
    else:
        new_p, new_s, new_g, ins = p.copy(), s_v.copy(), g0.copy(), np.zeros(len(p), bool)
    idx = np.searchsorted(new_s, np.asarray(place, dtype=float), side="left")
    return new_p, new_s, new_g, ins, idx.tolist()
