"""Window re-optimisation of a long tour: the route search on one stretch at a time.

Above some 10^4 turning points one iteration of the search costs O(tour) (copies, coverage
scans), too slow to improve a tour of 10^5 waypoints. Here a stretch of ``width`` consecutive
waypoints becomes a small open instance of its own: from the waypoint before it to the one after
it, over the disks only that stretch serves (disks whose own waypoint lies outside the stretch,
or that the stretches beside it serve, are left out: the unchanged path serves them). The full
search solves it for a few tenths of a second; a shorter stretch that serves all its disks (by
the search's strict predicate, checked here) replaces the old one. Windows move along the tour
with a stride of half a width, so the cost is linear in the tour length and stops with the
time limit.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit

from ..core.geometry import polyline_length
from ..core.problem import Problem
from .coverage import collect_segment
from .localsearch import segments_serve


@njit(cache=True)
def _served_by(P, lo, hi, ce, re, x0, y0, cs, nx, ny, gstart, gitems, mark, stamp, out):
    """Disks served by the segments P[lo] -> ... -> P[hi] not yet marked with stamp."""
    n = 0
    for j in range(lo, hi):
        n = collect_segment(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], ce, re, x0, y0, cs, nx,
                            ny, gstart, gitems, mark, stamp, out, n)
    return n


@njit(cache=True)
def _all_served(Q, ce, re, disks):
    """Does the polyline Q serve every disk of ``disks`` (the search's strict predicate)?"""
    for t in range(disks.shape[0]):
        d = disks[t]
        if not segments_serve(Q, 0, Q.shape[0] - 2, -1, -1, ce[d, 0], ce[d, 1], re[d]):
            return False
    return True


def window_pass(ctx, s, out_of_time: Callable[[], bool], solve_window: Callable,
                width: int = 40, offset: int = 0) -> float:
    """One pass of windows over the tour in s (a ``_State`` of :mod:`.ils`), in place.

    ``solve_window(problem)`` returns (waypoints, order into the problem's disks) of an open
    path; returns the total length gained.
    """
    cov = ctx.cov
    K = ctx.K
    mark = np.zeros(K, np.int64)
    out = np.empty(max(K, 1), np.int64)
    stamp = 0
    gained = 0.0
    a = offset
    while a + 2 <= s.m and not out_of_time():
        m = s.m
        b = min(a + width + 1, m + 1)
        P = s.P
        # the disks of the stretch's waypoints and those its segments serve ...
        stamp += 1
        n = _served_by(P, a, b, ctx.ce, ctx.re, cov.x0, cov.y0, cov.cs, cov.nx, cov.ny,
                       cov.start, cov.items, mark, stamp, out)
        if n > out.size:
            a += max(1, width // 2)
            continue
        # (the stretch's own waypoints always, even if numerically just outside their disk)
        cand = np.union1d(out[:n], s.seq[a + 1: b]).astype(np.int64)
        # ... minus those the unchanged path serves (own waypoint outside, or beside it)
        pos = s.pos[cand]
        cand = cand[(pos < 0) | ((pos > a) & (pos < b))]
        stamp += 1
        lo, hi = max(0, a - width), min(m + 1, b + width)
        _served_by(P, lo, a, ctx.ce, ctx.re, cov.x0, cov.y0, cov.cs, cov.nx, cov.ny,
                   cov.start, cov.items, mark, stamp, out[:0])
        _served_by(P, b, hi, ctx.ce, ctx.re, cov.x0, cov.y0, cov.cs, cov.nx, cov.ny,
                   cov.start, cov.items, mark, stamp, out[:0])
        own = cand[mark[cand] != stamp]
        old_seg = P[a: b + 1]
        old_len = polyline_length(old_seg)
        if own.size == 0:
            new_wp = np.zeros((0, 2))
            new_seq = np.zeros(0, np.int64)
        else:
            sub = Problem(ctx.ce[own], ctx.re[own], P[a].copy(), P[b].copy(), closed=False)
            wp, order = solve_window(sub)
            new_wp = np.asarray(wp, float).reshape(-1, 2)
            new_seq = own[np.asarray(order, np.int64)]
        Q = np.vstack([P[a][None], new_wp, P[b][None]])
        new_len = polyline_length(Q)
        if (new_len < old_len - ctx.eps and np.unique(new_seq).size == new_seq.size
                and _all_served(Q, ctx.ce, ctx.re, own)):
            _splice(s, a, b, new_wp, new_seq)
            gained += old_len - new_len
            b = a + 1 + new_seq.size
        a = max(a + 1, (a + b) // 2)
    return gained


def _splice(s, a: int, b: int, new_wp: np.ndarray, new_seq: np.ndarray) -> None:
    """Replace the waypoints strictly between a and b of s by new_wp (disks new_seq).

    (A Ctrl-C between two of these statements can leave s half spliced: the search's final
    check of every disk repairs a tour in any state.)"""
    m = s.m
    k = new_seq.size
    m2 = m - (b - a - 1) + k
    P = np.concatenate([s.P[: a + 1], new_wp, s.P[b: m + 2]])
    seq = np.concatenate([s.seq[: a + 1], new_seq, s.seq[b: m + 2]])
    s.pos[s.seq[a + 1: b]] = -1
    s.P[: m2 + 2] = P
    s.seq[: m2 + 2] = seq
    s.m = m2
    s.pos[s.seq[a + 1: m2 + 1]] = np.arange(a + 1, m2 + 1)


def window_search(ctx, s, more: Callable[[], bool], seed: int, params,
                  width: int = 40, iterations: int = 50) -> tuple[float, int]:
    """Window passes (offsets alternating by half a width) while ``more()`` (asked once per
    window: an iteration of the outer search); returns (length gained, windows solved).

    Each window runs :func:`.ils.search` for ``iterations`` iterations (seeded per window, so
    an iteration budget gives the same tour every run)."""
    from ..core.stop import MaxIterations
    from .ils import search

    count = [0]

    def solve_window(sub: Problem):
        count[0] += 1
        r = search(sub, MaxIterations(iterations), seed=seed + count[0], params=params)
        if r.interrupted:  # the inner search caught a Ctrl-C: it is the outer search's
            raise KeyboardInterrupt
        return r.waypoints, r.order

    stopped = [False]

    def out_of_time() -> bool:
        stopped[0] = stopped[0] or not more()
        return stopped[0]

    total = 0.0
    k = 0
    while not out_of_time():
        g = window_pass(ctx, s, out_of_time, solve_window, width, (k % 2) * (width // 2))
        total += g
        k += 1
        if g <= 1e-9 * max(1.0, s.length()) and k >= 2:
            break
    return total, count[0]
