"""Numba kernels of the route search on the *turning sequence*.

A solution is a :class:`Route` of fixed-capacity arrays: ``P[0] = start``, ``P[1..m]`` the
waypoints, ``P[m+1] = end``; ``seq[i]`` is the disk of waypoint ``i`` (``-1`` at both ends),
``pos[d]`` the position of disk ``d`` in the sequence (``-1`` when the path only crosses it)
and ``act`` the touch times that drive the don't-look bits. Only the disks where the path
turns carry a waypoint; every other disk must be crossed by some segment, which
:func:`repair` restores by cheapest insertion at the exact reflection point. The kernels take
the route, its waypoint count ``m`` (returned when it changes: a tuple is immutable), the
:class:`Disks` of the instance, the :class:`Cover` grid that answers "which disks does this
segment serve" and the :class:`Params` knobs; numba compiles the NamedTuples as structs.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..core.geometry import dist, path_length, reflection_point, seg_covers
from .coverage import collect_segment, find_uncovered

#: capacity of the list of disks served by the segments a safe move removes (more: no move)
_BUF = 4096


class Route(NamedTuple):
    """The arrays of one solution (its waypoint count ``m`` travels beside it)."""

    P: np.ndarray    # (cap + 2, 2) start, waypoints P[1..m], end at P[m + 1]
    seq: np.ndarray  # (cap + 2,) disk of each waypoint, -1 at both ends
    pos: np.ndarray  # (K,) position of each disk in seq, -1 when the path only crosses it
    act: np.ndarray  # (K + 1,) touch time of each disk; the last slot is the clock


class Disks(NamedTuple):
    """The disks the search serves, their neighbour lists and the instance-scaled tolerances."""

    ce: np.ndarray   # (K, 2) centres
    re: np.ndarray   # (K,) radii
    knn: np.ndarray  # (K, k) nearest disks of each disk, closest first
    eps: float       # smallest length change that counts as an improvement
    tol: float       # Gauss-Seidel: a waypoint that moves less has converged


class Cover(NamedTuple):
    """The uniform grid of :mod:`.coverage` (disks per cell) with its scratch marks."""

    x0: float
    y0: float
    cs: float
    nx: int
    ny: int
    start: np.ndarray  # (nx * ny + 1,) offsets into items
    items: np.ndarray  # disk ids, cell by cell
    mark: np.ndarray   # (K,) scratch: mark[d] == stamp[0] means "seen by this query"
    stamp: np.ndarray  # (1,) query counter


class Params(NamedTuple):
    """The integer knobs of the local search (taken from :class:`.ils.SearchParams`)."""

    full_max: int      # scan every segment for an insertion up to this many waypoints
    full_nb: int       # 2-opt / Or-opt try all position pairs up to this many waypoints
    sweeps: int        # Gauss-Seidel sweeps per point re-optimisation
    local_sweeps: int  # ... after one insertion
    ls_rounds: int     # local-search rounds per iteration
    drop_max: int      # exact redundancy test only up to this many waypoints


class _Undo(NamedTuple):
    """Scratch of a coverage-safe move: the disks its removed segments served, a saved range."""

    segs: np.ndarray  # (3,) the segments the move removes
    buf: np.ndarray   # (_BUF,) the disks they serve
    P: np.ndarray     # copy of P[lo..hi]
    seq: np.ndarray   # copy of seq[lo..hi]


@njit(cache=True)
def seed_rng(seed: int) -> None:
    """Seed numba's own random generator (separate from numpy's), for reproducible kernels."""
    np.random.seed(seed)


@njit(cache=True)
def _mk(act: np.ndarray, d: int) -> None:
    """Mark disk d as touched now (ends of the path, d < 0, are skipped)."""
    if d >= 0:
        act[-1] += 1
        act[d] = act[-1]


@njit(cache=True)
def _touch_all(act: np.ndarray) -> None:
    """Mark every disk as touched (the last slot of act is the clock)."""
    act[-1] += 1
    act[:-1] = act[-1]


@njit(cache=True)
def _d(P: np.ndarray, a: int, b: int) -> float:
    """Distance between the points P[a] and P[b]."""
    return dist(P[a, 0], P[a, 1], P[b, 0], P[b, 1])


@njit(cache=True)
def _detour(P: np.ndarray, a: int, i: int, b: int) -> float:
    """Length added by the path a -> i -> b over a -> b (the gain of dropping i)."""
    return _d(P, a, i) + _d(P, i, b) - _d(P, a, b)


@njit(cache=True)
def set_pos(seq: np.ndarray, m: int, pos: np.ndarray) -> None:
    """Rebuild the inverse ``pos`` of the sequence ``seq[1..m]`` (after loading an order)."""
    pos[:] = -1
    for i in range(1, m + 1):
        pos[seq[i]] = i


@njit(cache=True)
def _shift(sol: Route, lo: int, hi: int, by: int) -> None:
    """Move the entries lo..hi of the route ``by`` places, in an order that overwrites nothing
    still to be moved; the caller fills the slots left behind."""
    P, seq, pos = sol.P, sol.seq, sol.pos
    for t in range(hi - lo + 1):
        k = hi - t if by > 0 else lo + t
        P[k + by, 0] = P[k, 0]
        P[k + by, 1] = P[k, 1]
        seq[k + by] = seq[k]
        if seq[k + by] >= 0:
            pos[seq[k + by]] = k + by


@njit(cache=True)
def _keep(sol: Route, k: int, i: int) -> None:
    """Copy waypoint i to slot k (k <= i) while compacting the route."""
    P, seq, pos = sol.P, sol.seq, sol.pos
    P[k, 0] = P[i, 0]
    P[k, 1] = P[i, 1]
    seq[k] = seq[i]
    pos[seq[k]] = k


@njit(cache=True)
def _close(sol: Route, k: int, m: int) -> int:
    """End a compaction: the end point goes to slot k; returns the new waypoint count."""
    sol.P[k, 0] = sol.P[m + 1, 0]
    sol.P[k, 1] = sol.P[m + 1, 1]
    sol.seq[k] = -1
    return k - 1


@njit(cache=True)
def insert_at(sol: Route, m: int, i: int, d: int, x: float, y: float) -> int:
    """Insert disk d with point (x, y) at position i (1 <= i <= m + 1); returns m + 1."""
    P, seq, pos, act = sol
    _shift(sol, i, m + 1, 1)
    P[i, 0] = x
    P[i, 1] = y
    seq[i] = d
    pos[d] = i
    _mk(act, d)
    _mk(act, seq[i - 1])
    _mk(act, seq[i + 1])
    return m + 1


@njit(cache=True)
def remove_at(sol: Route, m: int, i: int) -> int:
    """Remove waypoint i (its disk is then only crossed, or missed); returns m - 1."""
    seq, act = sol.seq, sol.act
    _mk(act, seq[i - 1])
    _mk(act, seq[i + 1])
    sol.pos[seq[i]] = -1
    _shift(sol, i + 1, m + 1, -1)
    return m - 1


@njit(cache=True)
def remove_flagged(sol: Route, m: int, flags: np.ndarray) -> int:
    """Remove the waypoints i with flags[i] (and clear the flags); returns the new m."""
    seq, pos, act = sol.seq, sol.pos, sol.act
    k = 1
    for i in range(1, m + 1):
        if flags[i]:
            _mk(act, seq[i - 1])
            _mk(act, seq[i + 1])
            pos[seq[i]] = -1
            flags[i] = False
            continue
        _keep(sol, k, i)
        k += 1
    return _close(sol, k, m)


@njit(cache=True)
def reverse(sol: Route, lo: int, hi: int) -> None:
    """Reverse the waypoints lo..hi (the 2-opt move; the points stay where they are)."""
    P, seq, pos, act = sol
    _mk(act, seq[lo - 1])
    _mk(act, seq[lo])
    _mk(act, seq[hi])
    _mk(act, seq[hi + 1])
    while lo < hi:
        tx = P[lo, 0]
        ty = P[lo, 1]
        P[lo, 0] = P[hi, 0]
        P[lo, 1] = P[hi, 1]
        P[hi, 0] = tx
        P[hi, 1] = ty
        t = seq[lo]
        seq[lo] = seq[hi]
        seq[hi] = t
        pos[seq[lo]] = lo
        pos[seq[hi]] = hi
        lo += 1
        hi -= 1


@njit(cache=True)
def reopt(sol: Route, m: int, dk: Disks, lo: int, hi: int, tol: float, max_sweeps: int,
          from_act: bool) -> int:
    """Gauss-Seidel: move each waypoint to the reflection point between its neighbours.

    The first sweep visits positions lo..hi (with ``from_act`` only those next to a touched
    disk); later sweeps only the neighbours of points that moved more than tol. Stops when
    nothing moves or after max_sweeps sweeps. Returns the number of point updates.
    """
    P, seq, act = sol.P, sol.seq, sol.act
    ce, re = dk.ce, dk.re
    if m <= 0:
        return 0
    lo = max(1, lo)
    hi = min(m, hi)
    cur = np.zeros(m + 2, np.bool_)
    nxt = np.zeros(m + 2, np.bool_)
    if from_act:
        nlo = m + 1
        nhi = 0
        for i in range(lo, hi + 1):
            if act[seq[i]] > 0:
                for q in range(max(1, i - 1), min(m, i + 1) + 1):
                    cur[q] = True
                nlo = min(nlo, max(1, i - 1))
                nhi = max(nhi, min(m, i + 1))
        lo = nlo
        hi = nhi
    else:
        cur[lo: hi + 1] = True
    sw = 0
    work = 0
    while sw < max_sweeps and lo <= hi:
        nlo = m + 1
        nhi = 0
        for k in range(lo, hi + 1):
            i = k if sw % 2 == 0 else lo + hi - k
            if not cur[i]:
                continue
            cur[i] = False
            d = seq[i]
            x, y = reflection_point(P[i - 1, 0], P[i - 1, 1], P[i + 1, 0], P[i + 1, 1],
                                    ce[d, 0], ce[d, 1], re[d])
            work += 1
            mv = abs(x - P[i, 0]) + abs(y - P[i, 1])
            P[i, 0] = x
            P[i, 1] = y
            if mv > tol:
                a = max(1, i - 1)
                b = min(m, i + 1)
                for q in range(a, b + 1):
                    nxt[q] = True
                _mk(act, seq[i - 1])
                _mk(act, d)
                _mk(act, seq[i + 1])
                if a < nlo:
                    nlo = a
                if b > nhi:
                    nhi = b
        sw += 1
        if nhi == 0:
            break
        t = cur
        cur = nxt
        nxt = t
        lo = nlo
        hi = nhi
    return work


@njit(cache=True)
def _ins_bound(P: np.ndarray, j: int, cx: float, cy: float, r: float) -> float:
    """Lower bound of the insertion cost of disk (c, r) into segment j (prunes the scan)."""
    return (max(0.0, dist(P[j, 0], P[j, 1], cx, cy) - r)
            + max(0.0, dist(P[j + 1, 0], P[j + 1, 1], cx, cy) - r)
            - dist(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1]))


@njit(cache=True)
def _ins_cost(P: np.ndarray, j: int, cx: float, cy: float, r: float) -> tuple[float, float, float]:
    """Cost of serving disk (c, r) from segment j at its exact reflection point (x, y)."""
    x, y = reflection_point(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], cx, cy, r)
    c = (dist(P[j, 0], P[j, 1], x, y) + dist(x, y, P[j + 1, 0], P[j + 1, 1])
         - dist(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1]))
    return c, x, y


@njit(cache=True)
def _scan_insert(P: np.ndarray, j0: int, j1: int, skip_lo: int, skip_hi: int, cx: float,
                 cy: float, r: float, bc: float, bj: int, bx: float,
                 by: float) -> tuple[float, int, float, float]:
    """Improve the best insertion (cost bc, segment bj, point (bx, by)) of disk (c, r) over
    the segments j0..j1 outside skip_lo..skip_hi."""
    for j in range(j0, j1 + 1):
        if skip_lo <= j <= skip_hi:
            continue
        if _ins_bound(P, j, cx, cy, r) >= bc:
            continue
        c, x, y = _ins_cost(P, j, cx, cy, r)
        if c < bc:
            bc, bj, bx, by = c, j, x, y
    return bc, bj, bx, by


@njit(cache=True)
def best_insertion(d: int, sol: Route, m: int, dk: Disks, full_max: int, skip_lo: int,
                   skip_hi: int) -> tuple[int, float, float, float]:
    """Cheapest segment j (insert between P[j] and P[j+1]) for disk d, skipping skip_lo..skip_hi.

    Up to ``full_max`` waypoints every segment is tried, above only those next to the disk's
    neighbours (and both ends), then everything if none of those crosses the disk.
    Returns (j, x, y, cost), j = -1 when no segment is allowed.
    """
    P, pos, knn = sol.P, sol.pos, dk.knn
    cx = dk.ce[d, 0]
    cy = dk.ce[d, 1]
    r = dk.re[d]
    bc = np.inf
    bj = -1
    bx = cx
    by = cy
    if m + 1 <= full_max:
        bc, bj, bx, by = _scan_insert(P, 0, m, skip_lo, skip_hi, cx, cy, r, bc, bj, bx, by)
        return bj, bx, by, bc
    for t in range(knn.shape[1] + 2):
        if t < knn.shape[1]:
            p = pos[knn[d, t]]
            if p < 1:
                continue
            j0 = p - 1
            j1 = p
        elif t == knn.shape[1]:
            j0 = 0
            j1 = 0
        else:
            j0 = m
            j1 = m
        bc, bj, bx, by = _scan_insert(P, j0, j1, skip_lo, skip_hi, cx, cy, r, bc, bj, bx, by)
    if bj < 0 or bc > 0.0:
        # nothing near, or no neighbour segment crosses the disk: scan everything
        if bj < 0 or m + 1 <= 8 * full_max:
            bc, bj, bx, by = _scan_insert(P, 0, m, skip_lo, skip_hi, cx, cy, r, bc, bj, bx, by)
    return bj, bx, by, bc


@njit(cache=True)
def uncovered(P: np.ndarray, m: int, dk: Disks, cov: Cover) -> np.ndarray:
    """Disks the polyline P[0..m+1] does not serve (one grid query with a fresh stamp)."""
    cov.stamp[0] += 1
    return find_uncovered(P, m, dk.ce, dk.re, cov.x0, cov.y0, cov.cs, cov.nx, cov.ny,
                          cov.start, cov.items, cov.mark, cov.stamp[0])


@njit(cache=True)
def repair(sol: Route, m: int, dk: Disks, cov: Cover, prm: Params, order_mode: int,
           max_rounds: int) -> tuple[int, bool]:
    """Insert every disk the path misses (cheapest insertion); returns (m, feasible).

    order_mode 0 inserts in random order, 1 smallest disks first; an insertion also retires
    the missed disks its two new segments serve.
    """
    P, seq, pos, act = sol
    ce, re = dk.ce, dk.re
    for _rnd in range(max_rounds):
        unc = uncovered(P, m, dk, cov)
        nu = unc.shape[0]
        if nu == 0:
            return m, True
        if order_mode == 0:
            np.random.shuffle(unc)
        elif order_mode == 1:
            # largest disks last (small ones constrain most)
            key = np.empty(nu)
            for k in range(nu):
                key[k] = re[unc[k]] + 1e-9 * np.random.random()
            unc = unc[np.argsort(key)]
        alive = np.ones(nu, np.bool_)
        for k in range(nu):
            if not alive[k]:
                continue
            d = unc[k]
            if pos[d] >= 0:
                # already in the sequence but numerically just outside (tiny radii): its
                # centre serves it exactly; inserting it twice would overrun the buffers
                P[pos[d], 0] = ce[d, 0]
                P[pos[d], 1] = ce[d, 1]
                _mk(act, d)
                continue
            if m + 2 >= P.shape[0]:
                return m, False
            j, x, y, c = best_insertion(d, sol, m, dk, prm.full_max, -1, -1)
            m = insert_at(sol, m, j + 1, d, x, y)
            for k2 in range(k + 1, nu):
                if alive[k2]:
                    dd = unc[k2]
                    if (seg_covers(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1],
                                   ce[dd, 0], ce[dd, 1], re[dd])
                            or seg_covers(P[j + 1, 0], P[j + 1, 1], P[j + 2, 0], P[j + 2, 1],
                                          ce[dd, 0], ce[dd, 1], re[dd])):
                        alive[k2] = False
            reopt(sol, m, dk, j, j + 2, dk.tol, prm.local_sweeps, False)
    unc = uncovered(P, m, dk, cov)
    return m, unc.shape[0] == 0


@njit(cache=True)
def drop_collinear(sol: Route, m: int, dk: Disks) -> int:
    """Remove waypoints where the path does not turn (their disk is crossed anyway); returns m."""
    P, seq, pos, act = sol
    k = 1
    for i in range(1, m + 1):
        d = seq[i]
        if (_detour(P, k - 1, i, i + 1) <= dk.eps
                and seg_covers(P[k - 1, 0], P[k - 1, 1], P[i + 1, 0], P[i + 1, 1],
                               dk.ce[d, 0], dk.ce[d, 1], dk.re[d])):
            pos[d] = -1
            _mk(act, seq[k - 1])
            _mk(act, seq[i + 1])
            continue
        _keep(sol, k, i)
        k += 1
    return _close(sol, k, m)


@njit(cache=True)
def _collect(P: np.ndarray, segs: np.ndarray, nseg: int, dk: Disks, cov: Cover,
             buf: np.ndarray) -> int:
    """Disks served by the segments segs[:nseg] (j means P[j] -> P[j+1]); -1 if buf overflows."""
    cov.stamp[0] += 1
    n = 0
    for t in range(nseg):
        j = segs[t]
        n = collect_segment(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], dk.ce, dk.re, cov.x0,
                            cov.y0, cov.cs, cov.nx, cov.ny, cov.start, cov.items, cov.mark,
                            cov.stamp[0], buf, n)
    if n > buf.shape[0]:
        return -1
    return n


@njit(cache=True)
def segments_serve(P: np.ndarray, j0: int, j1: int, skip_lo: int, skip_hi: int, cx: float,
               cy: float, r: float) -> bool:
    """Does one of the segments j0..j1 outside skip_lo..skip_hi serve disk (c, r)?"""
    for j in range(j0, j1 + 1):
        if skip_lo <= j <= skip_hi:
            continue
        if seg_covers(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], cx, cy, r):
            return True
    return False


@njit(cache=True)
def _served(P: np.ndarray, m: int, d: int, dk: Disks, lo: int, hi: int) -> bool:
    """Is disk d served by the path P[0..m+1]? Segments lo..hi (where it changed) go first."""
    cx = dk.ce[d, 0]
    cy = dk.ce[d, 1]
    r = dk.re[d]
    lo = max(0, lo)
    hi = min(m, hi)
    return (segments_serve(P, lo, hi, -1, -1, cx, cy, r)
            or segments_serve(P, 0, m, lo, hi, cx, cy, r))


@njit(cache=True)
def _all_served(P: np.ndarray, m: int, buf: np.ndarray, n: int, dk: Disks, lo: int,
                hi: int) -> bool:
    """Are all the disks buf[:n] still served after a move that changed segments lo..hi?"""
    for k in range(n):
        if not _served(P, m, buf[k], dk, lo, hi):
            return False
    return True


@njit(cache=True)
def _undo_buffers(m: int) -> _Undo:
    """Scratch for the safe moves of one operator call on a route of m waypoints."""
    return _Undo(np.empty(3, np.int64), np.empty(_BUF, np.int64), np.empty((m + 3, 2)),
                 np.empty(m + 3, np.int64))


@njit(cache=True)
def _begin_move(sol: Route, u: _Undo, j0: int, j1: int, j2: int, safe: bool, dk: Disks,
                cov: Cover) -> tuple[int, int, int]:
    """Start a move that replaces the segments j0 < j1 (the waypoints j0+1..j1 leave) and j2.

    Returns (lo, hi, n): the waypoints lo..hi the move may change and, with safe, the number
    of disks the removed segments serve (collected in u.buf, -1 if too many: no move) after
    saving lo..hi in u; n = 0 without safe.
    """
    lo = min(j0, j2)
    hi = max(j1 + 1, j2 + 1)
    if not safe:
        return lo, hi, 0
    u.segs[0] = j0
    u.segs[1] = j1
    u.segs[2] = j2
    n = _collect(sol.P, u.segs, 3, dk, cov, u.buf)
    if n < 0:
        return lo, hi, n
    for k in range(lo, hi + 1):
        u.P[k - lo, 0] = sol.P[k, 0]
        u.P[k - lo, 1] = sol.P[k, 1]
        u.seq[k - lo] = sol.seq[k]
    return lo, hi, n


@njit(cache=True)
def _restore(sol: Route, lo: int, hi: int, u: _Undo) -> None:
    """Undo a safe move that broke coverage: put back the waypoints lo..hi saved in u."""
    P, seq, pos = sol.P, sol.seq, sol.pos
    for k in range(lo, hi + 1):
        P[k, 0] = u.P[k - lo, 0]
        P[k, 1] = u.P[k - lo, 1]
        seq[k] = u.seq[k - lo]
        if seq[k] >= 0:
            pos[seq[k]] = k


@njit(cache=True)
def two_opt(sol: Route, m: int, dk: Disks, cov: Cover, max_moves: int, safe: bool,
            full_nb: int) -> int:
    """2-opt with neighbour lists on the current points (points fixed). Returns moves made.

    Not :func:`..ordering_kernels.local_search` (the TSP 2-opt on fixed points): this one
    works on the route's turning points, with its touch clock and the safe-mode coverage test.

    Up to ``full_nb`` waypoints every pair of positions is tried. With safe, a move is kept
    only if every disk stays served. The reversal of the whole sequence (a = 0, b = m) is
    not in the neighbourhood (on a closed tour it changes nothing).
    """
    P, seq, pos, act = sol
    knn, eps = dk.knn, dk.eps
    moves = 0
    seen = np.zeros(act.shape[0], np.int64)
    improved = True
    K = knn.shape[1]
    segs = np.empty(3, np.int64)
    buf = np.empty(_BUF, np.int64)
    while improved and moves < max_moves:
        improved = False
        for i in range(1, m + 1):
            if act[seq[i]] <= seen[seq[i]]:
                continue
            found = False
            full = m <= full_nb
            nc = m if full else K
            for t in range(nc):
                j = t + 1 if full else pos[knn[seq[i], t]]
                if j < 1:
                    continue
                for v in range(2):
                    a = min(i, j) - v
                    b = max(i, j) - v
                    if a < 0 or b > m or b <= a + 1:
                        continue
                    delta = _d(P, a, b) + _d(P, a + 1, b + 1) - _d(P, a, a + 1) - _d(P, b, b + 1)
                    if delta < -eps:
                        n = 0
                        if safe:
                            segs[0] = a
                            segs[1] = b
                            n = _collect(P, segs, 2, dk, cov, buf)
                            if n < 0:
                                continue
                        reverse(sol, a + 1, b)
                        if safe and not (_all_served(P, m, buf, n, dk, a - 1, a + 1)):
                            reverse(sol, a + 1, b)
                            continue
                        moves += 1
                        improved = True
                        found = True
                        break
                if found:
                    break
            if not found:
                seen[seq[i]] = act[-1]
            if improved and moves >= max_moves:
                return moves
    return moves


@njit(cache=True)
def or_opt(sol: Route, m: int, dk: Disks, cov: Cover, max_len: int, safe: bool,
           full_nb: int) -> int:
    """Move strings of 2..max_len waypoints (points fixed, maybe reversed) next to a neighbour.

    Not the TSP backend's Or-opt: it moves turning points, keeps the touch clock and, with
    safe, every disk served.

    Single waypoints are :func:`relocate`'s job (at a new reflection point). Returns moves.
    """
    P, seq, pos, act = sol
    knn, eps = dk.knn, dk.eps
    moves = 0
    seen = np.zeros(act.shape[0], np.int64)
    K = knn.shape[1]
    tmpP = np.empty((max_len, 2))
    tmps = np.empty(max_len, np.int64)
    u = _undo_buffers(m)
    i = 1
    while i <= m:
        done = False
        if act[seq[i]] <= seen[seq[i]]:
            i += 1
            continue
        for L in range(2, max_len + 1):
            e = i + L - 1
            if e > m:
                break
            # removal gain
            g = _d(P, i - 1, i) + _d(P, e, e + 1) - _d(P, i - 1, e + 1)
            if g <= eps:
                continue
            bestc = g - eps
            bj = -1
            brev = False
            full = m <= full_nb
            for end in range(1 if full else 2):
                dref = seq[i] if end == 0 else seq[e]
                for t in range(1 if full else K):
                    p = pos[knn[dref, t]] if not full else 0
                    if p < 1 and not full:
                        continue
                    j0 = 0 if full else p - 1
                    j1 = m if full else p
                    for j in range(j0, j1 + 1):
                        if j >= i - 1 and j <= e:
                            continue
                        if j < 0 or j > m:
                            continue
                        base = _d(P, j, j + 1)
                        c1 = _d(P, j, i) + _d(P, e, j + 1) - base
                        c2 = _d(P, j, e) + _d(P, i, j + 1) - base
                        if c1 < bestc:
                            bestc, bj, brev = c1, j, False
                        if c2 < bestc:
                            bestc, bj, brev = c2, j, True
            if bj >= 0:
                lo, hi, n = _begin_move(sol, u, i - 1, e, bj, safe, dk, cov)
                if n < 0:
                    continue
                _mk(act, seq[i - 1])
                _mk(act, seq[e + 1])
                for k in range(L):
                    src = e - k if brev else i + k
                    tmpP[k, 0] = P[src, 0]
                    tmpP[k, 1] = P[src, 1]
                    tmps[k] = seq[src]
                if bj > e:
                    _shift(sol, e + 1, bj, -L)
                    at = bj - L + 1
                else:
                    _shift(sol, bj + 1, i - 1, L)
                    at = bj + 1
                for k in range(L):
                    P[at + k, 0] = tmpP[k, 0]
                    P[at + k, 1] = tmpP[k, 1]
                    seq[at + k] = tmps[k]
                    pos[tmps[k]] = at + k
                for k in range(at - 1, at + L + 1):
                    _mk(act, seq[k])
                if safe and not _all_served(P, m, u.buf, n, dk, lo, hi):
                    _restore(sol, lo, hi, u)
                    continue
                moves += 1
                done = True
                break
        if not done:
            seen[seq[i]] = act[-1]
            i += 1
    return moves


@njit(cache=True)
def relocate(sol: Route, m: int, dk: Disks, cov: Cover, full_max: int,
             safe: bool) -> tuple[int, int]:
    """Move single waypoints elsewhere, at the exact reflection point. Returns (m, moves)."""
    P, seq, pos, act = sol
    eps = dk.eps
    moves = 0
    seen = np.zeros(act.shape[0], np.int64)
    u = _undo_buffers(m)
    i = 1
    while i <= m:
        d = seq[i]
        if act[d] <= seen[d]:
            i += 1
            continue
        gain = _detour(P, i - 1, i, i + 1)
        if gain > eps:
            j, x, y, c = best_insertion(d, sol, m, dk, full_max, i - 1, i)
            if j >= 0 and c < gain - eps:
                lo, hi, n = _begin_move(sol, u, i - 1, i, j, safe, dk, cov)
                if n < 0:
                    i += 1
                    continue
                m = remove_at(sol, m, i)
                jj = j if j < i else j - 1
                m = insert_at(sol, m, jj + 1, d, x, y)
                if safe and not _all_served(P, m, u.buf, n, dk, lo, hi):
                    pos[d] = -1
                    _restore(sol, lo, hi, u)
                    seen[d] = act[-1]
                    i += 1
                    continue
                moves += 1
                continue
        seen[d] = act[-1]
        i += 1
    return m, moves


@njit(cache=True)
def _drop_keeps_coverage(P: np.ndarray, m: int, i: int, dk: Disks, cov: Cover,
                         segs: np.ndarray, buf: np.ndarray) -> bool:
    """True when removing waypoint i leaves every disk served (exact test)."""
    segs[0] = i - 1
    segs[1] = i
    n = _collect(P, segs, 2, dk, cov, buf)
    if n < 0:
        return False
    for k in range(n):
        d = buf[k]
        cx = dk.ce[d, 0]
        cy = dk.ce[d, 1]
        r = dk.re[d]
        if seg_covers(P[i - 1, 0], P[i - 1, 1], P[i + 1, 0], P[i + 1, 1], cx, cy, r):
            continue
        if not segments_serve(P, 0, m, i - 1, i, cx, cy, r):
            return False
    return True


@njit(cache=True)
def try_drop(sol: Route, m: int, dk: Disks, cov: Cover, max_m: int) -> int:
    """Remove waypoints whose removal keeps the path feasible (checked exactly). Returns m.

    Only touched waypoints are tried, and nothing above ``max_m`` waypoints (the exact test
    scans the whole path).
    """
    if m > max_m:
        return m
    segs = np.empty(3, np.int64)
    buf = np.empty(_BUF, np.int64)
    i = 1
    while i <= m:
        if (sol.act[sol.seq[i]] > 0 and _detour(sol.P, i - 1, i, i + 1) > dk.eps
                and _drop_keeps_coverage(sol.P, m, i, dk, cov, segs, buf)):
            m = remove_at(sol, m, i)
            continue
        i += 1
    return m


@njit(cache=True)
def _flag_string(flags: np.ndarray, m: int, strength: int) -> None:
    """Flag a random string of 1..strength consecutive waypoints (for removal)."""
    L = 1 + np.random.randint(0, max(1, strength))
    p = 1 + np.random.randint(0, m)
    for k in range(p, min(m, p + L - 1) + 1):
        flags[k] = True


@njit(cache=True)
def perturb(sol: Route, m: int, knn: np.ndarray, mode: int, strength: int,
            flags: np.ndarray) -> int:
    """Ruin part of the turning sequence (the repair puts missed disks back); returns m.

    Modes: 0 a string, 1 a spatial cluster, 2 scattered waypoints, 3 a random 2-opt and a
    short string; ``flags`` is all-False scratch of the route's capacity.
    """
    seq, pos = sol.seq, sol.pos
    if m <= 0:
        return m
    if mode == 0:
        # a string of consecutive waypoints
        _flag_string(flags, m, strength)
        return remove_flagged(sol, m, flags)
    if mode == 1:
        # waypoints that are spatially close to a random one (several tour parts)
        i = 1 + np.random.randint(0, m)
        flags[i] = True
        cnt = 1
        want = 1 + np.random.randint(0, max(1, strength))
        for t in range(knn.shape[1]):
            if cnt >= want:
                break
            p = pos[knn[seq[i], t]]
            if p >= 1 and not flags[p]:
                flags[p] = True
                cnt += 1
        return remove_flagged(sol, m, flags)
    if mode == 2:
        # random scattered waypoints
        want = 1 + np.random.randint(0, max(1, strength))
        for _k in range(want):
            flags[1 + np.random.randint(0, m)] = True
        return remove_flagged(sol, m, flags)
    # mode 3: segment reversal between a waypoint and a spatial neighbour (random 2-opt)
    i = 1 + np.random.randint(0, m)
    j = -1
    if knn.shape[1] > 0:
        j = pos[knn[seq[i], np.random.randint(0, knn.shape[1])]]
    if j >= 1 and j != i:
        reverse(sol, min(i, j) + 1, max(i, j))
    _flag_string(flags, m, strength // 2)
    return remove_flagged(sol, m, flags)


@njit(cache=True)
def improve(sol: Route, m: int, dk: Disks, cov: Cover, prm: Params, order_mode: int,
            max_rounds: int, safe: bool, dlb: bool) -> tuple[int, bool]:
    """Local search to a feasible local optimum. Returns (m, feasible).

    A round is 2-opt, Or-opt, relocation, point re-optimisation, collinear drop, repair and
    redundant-waypoint drop; rounds stop when one gains nothing. With dlb (don't-look bits)
    only the waypoints flagged in act, and those the moves touch, are examined; otherwise
    every waypoint in every round.
    """
    act = sol.act
    L = path_length(sol.P, m)
    ok = False
    for _rnd in range(max_rounds):
        if not dlb:
            _touch_all(act)
        two_opt(sol, m, dk, cov, 50 * (m + 10), safe, prm.full_nb)
        or_opt(sol, m, dk, cov, 3, safe, prm.full_nb)
        m, mv = relocate(sol, m, dk, cov, prm.full_max, safe)
        reopt(sol, m, dk, 1, m, dk.tol, prm.sweeps, dlb)
        m = drop_collinear(sol, m, dk)
        m, ok = repair(sol, m, dk, cov, prm, order_mode, 30)
        if not ok:
            return m, False
        if not dlb:
            _touch_all(act)
        m = try_drop(sol, m, dk, cov, prm.drop_max)
        L2 = path_length(sol.P, m)
        if L2 > L - dk.eps:
            break
        L = L2
    return m, ok


@njit(cache=True)
def step(sol: Route, m: int, dk: Disks, cov: Cover, prm: Params, flags: np.ndarray, seed: int,
         mode: int, strength: int, order_mode: int, safe: bool,
         dlb: bool) -> tuple[int, bool, float]:
    """One ruin-and-recreate iteration followed by local search. Returns (m, feasible, length).

    ``seed`` reseeds numba's generator so that an iteration depends only on its inputs.
    """
    np.random.seed(seed)
    if dlb:
        sol.act[:] = 0
    else:
        sol.act[:] = 1
    m = perturb(sol, m, dk.knn, mode, strength, flags)
    reopt(sol, m, dk, 1, m, dk.tol, prm.sweeps, dlb)
    m = drop_collinear(sol, m, dk)
    m, ok = repair(sol, m, dk, cov, prm, order_mode, 30)
    if not ok:
        return m, False, np.inf
    m, ok = improve(sol, m, dk, cov, prm, order_mode, prm.ls_rounds, safe, dlb)
    if not ok:
        return m, False, np.inf
    return m, True, path_length(sol.P, m)
