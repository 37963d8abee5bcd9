"""Plans in airspace with no-fly zones and an operating fence.

The search works in open airspace; here it is given a problem it can solve and the result is
turned into one that flies around the zones:

1. *Free disks.* A sensor whose disk meets a (buffered) zone or the fence is planned on a
   disk inside the part of its region that is left (the largest inscribed one); a sensor
   with nothing left is :class:`~dronemule.errors.InfeasibleError`, named.
2. *Search.* ``solve`` on the free disks, in open airspace (the order and points).
3. *Visits.* The path becomes the sequence of its service points (start, the first point of
   every sensor's region on it in flight order, end): a shortcut of the path, so never
   longer, and every sensor stays collected whatever each leg becomes.
4. *Routing and local search with routed distances.* Every leg is the shortest path around
   the zones (:class:`~dronemule.planning.core.router.ZoneRouter`, a visibility graph);
   2-opt and or-opt moves of the visits and moves of each point inside its free region
   (the best point between the routes' last bends, its region's boundary, or a pass-through
   where the routed leg of its neighbours already crosses its region) are evaluated with
   those routed distances until none improves or the time is up.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ...errors import InfeasibleError
from ..core.geometry import cumulative_length, polyline_length
from ..core.problem import Problem
from ..core.served import first_service, simplify_path

__all__ = ["free_problem", "visits_of", "route_visits", "improve_visits", "zoned_path",
           "unreachable_message"]

#: neighbours of a visit considered by the 2-opt and or-opt moves
NEIGHBOURS = 8
#: boundary points tried per sensor whose region a zone clips
BOUNDARY_K = 48
#: rounds of (points, or-opt, 2-opt) at most; each round stops early when nothing improves
MAX_ROUNDS = 60
#: relative improvement a move must bring (below: rounding noise)
REL_GAIN = 1e-9
#: a round that shortens the flight by less than this share ends the local search
ROUND_GAIN = 1e-6


def unreachable_message(problem: Problem, i: int) -> str:
    """Why sensor ``i`` cannot be collected: its region lies inside zones or outside the
    fence (with the buffer)."""
    z = problem.zones
    assert z is not None
    where = z.router.zone_at(problem.centers[i])
    rad = float(problem.radii[i])
    buf = f" (with the {z.buffer_m:g} m buffer kept from zones)" if z.buffer_m > 0 else ""
    if where == "fence":
        place = "outside the operating fence"
    elif where is not None and where.startswith("terrain above"):
        place = (f"over {where.split(' #')[0]}, ground the flight cannot clear by the minimum "
                 f"clearance at its altitude (give a higher --altitude, or --altitude auto)")
        buf = ""
    elif where is not None:
        place = f"inside no-fly zone '{where}'"
    else:
        place = "inside no-fly zones"
    return (f"sensor {problem.ids[i]}: its whole region (horizontal radius {rad:,.0f} m) lies "
            f"{place}{buf}, so no flight can collect it")


def free_problem(problem: Problem) -> Problem:
    """The problem in open airspace the search plans on: every disk a zone meets replaced by
    a disk inside what is left of it (InfeasibleError naming a sensor with nothing left).

    The zones stay attached, so a caller that routes (sorties) still has them.
    """
    z = problem.zones
    if z is None or problem.n == 0:
        return problem
    router = z.router
    c, rad = problem.centers.copy(), problem.radii.copy()
    hit = np.flatnonzero(router.disk_blocked(c, rad))
    bad: list[int] = []
    for i in hit:
        d = router.inscribed_disk(problem.centers[i], float(problem.radii[i]))
        if d is None:
            bad.append(int(i))
            continue
        c[i], rad[i] = np.asarray(d[0], float), float(d[1])
    if bad:
        more = f" (and {len(bad) - 1} more sensors)" if len(bad) > 1 else ""
        raise InfeasibleError(unreachable_message(problem, bad[0]) + more)
    _check_connected(problem, c)
    if hit.size == 0:
        return problem
    return problem.with_disks(c, rad)


def _check_connected(problem: Problem, points: np.ndarray) -> None:
    """InfeasibleError when the end, or a sensor's free disk, cannot be reached from the
    start without crossing the zones (a pocket closed by zones or the fence)."""
    router = problem.zones.router  # type: ignore[union-attr]
    s = np.repeat(problem.start[None, :], len(points) + 1, axis=0)
    d = np.asarray(router.distances(s, np.vstack([points, problem.end[None, :]])), float)
    if not np.isfinite(d[-1]):
        raise InfeasibleError("no flight from the start to the end avoids the no-fly zones "
                              "and stays inside the fence")
    cut = np.flatnonzero(~np.isfinite(d[:-1]))
    if cut.size:
        i = int(cut[0])
        more = f" (and {cut.size - 1} more sensors)" if cut.size > 1 else ""
        raise InfeasibleError(f"sensor {problem.ids[i]}: what is left of its region outside "
                              f"the no-fly zones cannot be reached from the start without "
                              f"crossing a zone (closed in by zones or the fence){more}")


def visits_of(path: np.ndarray, centers: np.ndarray, radii: np.ndarray,
              fallback: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The service points of ``path`` in flight order: ``(sensors, points)``, each sensor at
    the first point of its disk on the path, a hair inside it (:func:`inside`); a sensor the
    path misses on ``radii`` is looked up on its ``fallback`` radius (every sensor must be
    served on one of them)."""
    p = np.asarray(path, float)
    seg, at = first_service(p, centers, radii)
    rad = np.asarray(radii, float).copy()
    miss = seg < 0
    if fallback is not None and np.any(miss):
        rad[miss] = np.asarray(fallback, float)[miss]
        seg[miss], at[miss] = first_service(p, centers[miss], rad[miss])
    if np.any(seg < 0):
        raise RuntimeError("the path misses a sensor")  # pragma: no cover
    cum = cumulative_length(p)
    s = cum[seg] + np.hypot(*(at - p[seg]).T) if len(seg) else np.zeros(0)
    order = np.lexsort((np.arange(len(seg)), s))
    return order.astype(np.int64), inside(np.asarray(at, float), centers, rad)[order]


def inside(points: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """``points[i]`` pulled into its disk by a hair (to ``(1 - 2e-9) r``): a point found
    within the coverage tolerance on one segment stays served as a vertex of another."""
    v = np.asarray(points, float) - centers
    d = np.hypot(v[:, 0], v[:, 1])
    lim = np.asarray(radii, float) * (1.0 - 2.0 * 1e-9)
    f = np.where(d > lim, lim / np.where(d > 0, d, 1.0), 1.0)
    return centers + v * f[:, None]


def route_visits(router: Any, start: np.ndarray, points: np.ndarray, end: np.ndarray
                 ) -> np.ndarray:
    """The flight through ``points``: every leg routed around the zones."""
    z = np.vstack([np.asarray(start, float)[None, :], np.asarray(points, float).reshape(-1, 2),
                   np.asarray(end, float)[None, :]])
    keep = np.ones(len(z), bool)
    keep[1:] = np.any(z[1:] != z[:-1], axis=1)   # repeated visits at one point
    keep[-1] = True
    z = z[keep]
    if len(z) == 1:
        z = np.vstack([z, z])
    q, _ = router.route_path(z)
    return simplify_path(np.asarray(q, float))


class _Visits:
    """The visits of a plan and its routed distances, improved in place."""

    def __init__(self, router: Any, c: np.ndarray, r: np.ndarray, start: np.ndarray,
                 end: np.ndarray, sensors: np.ndarray, points: np.ndarray) -> None:
        self.router = router
        self.c, self.r = c, r
        self.s = np.asarray(sensors, np.int64).copy()
        self.z = np.vstack([start[None, :], np.asarray(points, float).reshape(-1, 2),
                            end[None, :]])
        self.clipped = np.zeros(len(c), bool)
        if len(c):
            self.clipped = np.asarray(router.disk_blocked(c, r), bool)
        self._bnd: dict[int, np.ndarray] = {}

    # ------------------------------------------------------------------ distances
    def d(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Routed distances ``a[i] -> b[i]``."""
        if len(a) == 0:
            return np.zeros(0)
        return np.asarray(self.router.distances(np.asarray(a, float), np.asarray(b, float)),
                          float)

    def legs(self) -> np.ndarray:
        return self.d(self.z[:-1], self.z[1:])

    def length(self) -> float:
        return float(np.sum(self.legs()))

    def boundary(self, j: int) -> np.ndarray:
        """Points spread on the boundary of sensor ``j``'s free region (cached)."""
        if j not in self._bnd:
            pts = np.asarray(self.router.boundary_points(self.c[j], float(self.r[j]),
                                                         BOUNDARY_K), float).reshape(-1, 2)
            self._bnd[j] = pts
        return self._bnd[j]

    # ------------------------------------------------------------------ moves
    def points_round(self) -> float:
        """Move every visit to the best point of its region given its neighbours (the odd
        visits, then the even ones: each half moves visits whose neighbours stay); the gain."""
        m = len(self.s)
        if m == 0:
            return 0.0
        gain = 0.0
        for parity in (1, 2):
            gain += self._move_points(np.arange(parity, m + 1, 2))
        return gain

    def _move_points(self, K: np.ndarray) -> float:
        """One move of each visit ``K`` (z indices, no two adjacent), all at once."""
        z, rt = self.z, self.router
        a, p, b = z[K - 1], z[K], z[K + 1]
        j = self.s[K - 1]
        c, r = self.c[j], self.r[j]
        n = len(K)
        blk = np.asarray(rt.blocked(np.vstack([a, p]), np.vstack([p, b])), bool)
        u, w = a.copy(), b.copy()
        for i in np.flatnonzero(blk[:n]):   # the last bend before p, the first after it
            u[i] = rt.route(a[i], p[i])[-2]
        for i in np.flatnonzero(blk[n:]):
            w[i] = rt.route(p[i], b[i])[1]
        # a point of the neighbours' own leg inside the disk (the visit then costs nothing)
        q = _nearest_on_segments(a, b, c)
        hit = np.hypot(*(q - c).T) <= r * (1 - 1e-9)
        straight = ~np.asarray(rt.blocked(a, b), bool)
        hit &= straight
        for i in np.flatnonzero(~straight):
            qi = self._pass_through(a[i], b[i], int(j[i]))
            if qi is not None:
                q[i], hit[i] = qi, True
        star = _best_on_circles(u, w, c, r * (1 - 1e-12))
        owner = [np.arange(n), np.flatnonzero(hit), np.arange(n)]
        pts = [p, q[hit], star]
        for i in np.flatnonzero(self.clipped[j]):
            bnd = self.boundary(int(j[i]))
            owner.append(np.full(len(bnd), i))
            pts.append(bnd)
        own = np.concatenate(owner)
        cand = np.vstack(pts)
        fresh = np.arange(len(cand)) >= n          # the current points stay as they are
        cand[fresh] = inside(cand[fresh], c[own[fresh]], r[own[fresh]])
        ok = ~fresh | (np.hypot(*(cand - c[own]).T) <= r[own])
        clip = fresh & self.clipped[j][own]
        if np.any(clip):
            ok[clip] &= np.asarray(rt.allowed(cand[clip]), bool)
        own, cand = own[ok], cand[ok]
        cost = self.d(a[own], cand) + self.d(cand, b[own])
        best = np.full(n, np.inf)
        np.minimum.at(best, own, cost)
        cur = cost[:n]                               # the first n are the current points
        pick = np.full(n, -1)
        better = np.flatnonzero(best < cur - REL_GAIN * np.maximum(1.0, cur))
        if better.size == 0:
            return 0.0
        first = np.lexsort((cost, own))              # by owner, cheapest first
        lead = first[np.r_[True, own[first][1:] != own[first][:-1]]]
        pick[own[lead]] = lead
        z[K[better]] = cand[pick[better]]
        return float(np.sum(cur[better] - best[better]))

    def _pass_through(self, a: np.ndarray, b: np.ndarray, j: int) -> np.ndarray | None:
        """A point of the routed leg ``a -> b`` inside sensor ``j``'s disk (the visit then
        costs nothing), or None."""
        line = np.asarray(self.router.route(a, b), float)
        c, r = self.c[j], float(self.r[j])
        q = _nearest_on_segments(line[:-1], line[1:], np.broadcast_to(c, line[1:].shape))
        dist = np.hypot(*(q - c).T)
        i = int(np.argmin(dist))
        if dist[i] <= r * (1 - 1e-9):
            return np.asarray(q[i], float)
        return None

    def _neighbours(self) -> np.ndarray:
        from scipy.spatial import cKDTree

        pts = self.z[1:-1]
        m = len(pts)
        kk = min(NEIGHBOURS + 1, m)
        _, nb = cKDTree(pts).query(pts, k=kk)
        return np.asarray(nb, np.int64).reshape(m, kk)[:, 1:] + 1   # indices into z

    def _move_inputs(self) -> tuple[int, np.ndarray, np.ndarray] | None:
        """What the 2-opt and or-opt rounds start from: visits, routed legs, neighbours (None
        with fewer than two visits)."""
        m = len(self.s)
        if m < 2:
            return None
        return m, self.legs(), self._neighbours()

    def two_opt_round(self) -> float:
        """Reverse the visits between non-overlapping pairs of legs that gain most."""
        start = self._move_inputs()
        if start is None:
            return 0.0
        m, leg, nb = start
        z = self.z
        i = np.repeat(np.arange(1, m + 1), nb.shape[1])
        j = nb.reshape(-1)
        # reversal of z[a+1 .. b] for the legs (a, a+1) and (b, b+1), a < b
        a = np.minimum(i, j) - 1
        b = np.maximum(i, j) - 1
        a2 = np.minimum(i, j)
        b2 = np.maximum(i, j)
        # two variants: legs before both (a = min-1, b = max-1) and after both (min, max)
        A = np.concatenate([a, a2])
        B = np.concatenate([b, b2])
        ok = (A < B) & (B <= m) & (A >= 0)
        A, B = A[ok], B[ok]
        if len(A) == 0:
            return 0.0
        key = np.unique(A * (m + 2) + B)
        A, B = key // (m + 2), key % (m + 2)
        new = self.d(z[A], z[B]) + self.d(z[A + 1], z[B + 1])
        delta = new - leg[A] - leg[B]
        return self._apply(delta, A, B, float(np.sum(leg)),
                           lambda lo, hi: self._reverse(lo + 1, hi))

    def _reverse(self, lo: int, hi: int) -> None:
        self.z[lo:hi + 1] = self.z[lo:hi + 1][::-1].copy()
        self.s[lo - 1:hi] = self.s[lo - 1:hi][::-1].copy()

    def or_opt_round(self) -> float:
        """Move single visits between two others where that gains most."""
        start = self._move_inputs()
        if start is None:
            return 0.0
        m, leg, nb = start
        z = self.z
        k = np.repeat(np.arange(1, m + 1), 2 * nb.shape[1])
        j = np.concatenate([nb, nb - 1], axis=1).reshape(-1)   # insert after j: (j, j+1)
        ok = (j >= 0) & (j <= m) & (j != k) & (j != k - 1)
        k, j = k[ok], j[ok]
        if len(k) == 0:
            return 0.0
        close = self.d(z[k - 1], z[k + 1])
        removed = leg[k - 1] + leg[k] - close
        added = self.d(z[j], z[k]) + self.d(z[k], z[j + 1]) - leg[j]
        delta = added - removed
        lo = np.minimum(k - 1, j)
        hi = np.maximum(k + 1, j + 1)
        return self._apply(delta, lo, hi, float(np.sum(leg)), None, moves=(k, j))

    def _apply(self, delta: np.ndarray, lo: np.ndarray, hi: np.ndarray, tot: float,
               fn: Callable[[int, int], None] | None,
               moves: tuple[np.ndarray, np.ndarray] | None = None) -> float:
        """Apply the improving moves in order of gain whose spans ``[lo, hi]`` do not overlap
        a move applied before (``tot``: the flight's length, for the least gain); the gain."""
        order = np.argsort(delta, kind="stable")
        taken: list[tuple[int, int]] = []
        gain = 0.0
        relocs: list[tuple[int, int]] = []
        for t in order:
            if delta[t] >= -REL_GAIN * max(1.0, tot):
                break
            a, b = int(lo[t]), int(hi[t])
            if any(not (b < x or a > y) for x, y in taken):
                continue
            taken.append((a, b))
            gain -= float(delta[t])
            if fn is not None:
                fn(a, b)
            else:
                assert moves is not None
                relocs.append((int(moves[0][t]), int(moves[1][t])))
        if relocs:   # relocations change indices: apply them on a list, spans disjoint
            items = list(range(len(self.z)))
            for k, _ in relocs:
                items[k] = -1
            out: list[int] = []
            ins = {j: k for k, j in relocs}
            for pos in range(len(self.z)):
                if items[pos] >= 0:
                    out.append(pos)
                if pos in ins:
                    out.append(ins[pos])
            idx = np.asarray(out, np.int64)
            self.z = self.z[idx].copy()
            self.s = self.s[idx[1:-1] - 1].copy()
        return gain


def _nearest_on_segments(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The point of each segment ``a[i] b[i]`` nearest ``c[i]``."""
    d = b - a
    ll = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", c - a, d) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
    return a + t[:, None] * d


#: golden-section steps of :func:`_best_on_circles` (the bracket shrinks by 0.618 each)
GOLDEN_STEPS = 48


def _best_on_circles(u: np.ndarray, w: np.ndarray, c: np.ndarray, r: np.ndarray
                     ) -> np.ndarray:
    """For each disk, the point minimising ``|u q| + |q w|``: on segment ``u w`` when it
    meets the disk, else on the half circle facing it (golden section on the angle)."""
    m = _nearest_on_segments(u, w, c)
    v = m - c
    dist = np.hypot(v[:, 0], v[:, 1])
    out = m.copy()
    far = dist > r
    if not np.any(far):
        return out
    uu, ww, cc, rr = u[far], w[far], c[far], r[far]
    phi = np.arctan2(v[far, 1], v[far, 0])
    lo, hi = phi - 0.5 * np.pi, phi + 0.5 * np.pi
    g = 0.5 * (np.sqrt(5.0) - 1.0)

    def f(t: np.ndarray) -> np.ndarray:
        x = cc + rr[:, None] * np.column_stack([np.cos(t), np.sin(t)])
        return np.hypot(*(x - uu).T) + np.hypot(*(x - ww).T)

    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(GOLDEN_STEPS):
        left = f1 < f2             # the minimum is in [lo, x2]: drop (x2, hi]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        nx1 = np.where(left, hi - g * (hi - lo), x2)
        nx2 = np.where(left, x1, lo + g * (hi - lo))
        fn = f(np.where(left, nx1, nx2))
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
        x1, x2 = nx1, nx2
    t = 0.5 * (lo + hi)
    out[far] = cc + rr[:, None] * np.column_stack([np.cos(t), np.sin(t)])
    return out


def improve_visits(router: Any, c: np.ndarray, r: np.ndarray, start: np.ndarray,
                   end: np.ndarray, sensors: np.ndarray, points: np.ndarray, *,
                   deadline: float = math.inf, max_rounds: int = MAX_ROUNDS
                   ) -> tuple[np.ndarray, np.ndarray, int]:
    """Local search on the visits with routed distances: ``(sensors, points, rounds)``.

    Deterministic: the same visits give the same result; ``deadline`` (``perf_counter``)
    stops it between moves."""
    v = _Visits(router, c, r, np.asarray(start, float), np.asarray(end, float), sensors,
                points)
    rounds = 0
    before = v.length()
    for _ in range(max_rounds):
        if time.perf_counter() >= deadline:
            break
        rounds += 1
        v.points_round()
        if time.perf_counter() < deadline:
            v.or_opt_round()
        if time.perf_counter() < deadline:
            v.two_opt_round()
        after = v.length()
        if after >= before - ROUND_GAIN * max(1.0, before):
            break
        before = after
    return v.s, v.z[1:-1].copy(), rounds


def zoned_path(problem: Problem, free: Problem, path: np.ndarray, *,
               deadline: float = math.inf, improve: bool = True
               ) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """The flight for ``problem`` (with zones) from ``path``, a plan for ``free`` (its free
    disks in open airspace): ``(routed path, order, stats)``."""
    z = problem.zones
    assert z is not None
    router = z.router
    t0 = time.perf_counter()
    sensors, pts = visits_of(path, free.centers, free.radii)
    before = polyline_length(route_visits(router, problem.start, pts, problem.end))
    rounds = 0
    if improve:
        sensors, pts, rounds = improve_visits(router, problem.centers, problem.radii,
                                              problem.start,
                                              problem.end, sensors, pts, deadline=deadline)
    routed = route_visits(router, problem.start, pts, problem.end)
    stats = {"routed_length_m": float(before), "routing_rounds": int(rounds),
             "routing_seconds": time.perf_counter() - t0,
             "open_airspace_length_m": float(polyline_length(np.asarray(path, float)))}
    return routed, sensors, stats
