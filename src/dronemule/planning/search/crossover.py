"""Recombination of two turning sequences of the route search's pool (block transplant).

Two trajectories of the pool often get different parts of a tour right (one spiral arm here,
another group there); local search alone rarely moves one tour's good part into the other.
The crossover takes a contiguous block of the donor's turning sequence (its waypoints
included), removes from the receiver every waypoint whose disk the block already serves,
and inserts the block, as is or reversed, where the receiver's remaining path is cheapest to
break. The child turns at disjoint disks by construction; the disks neither part serves are
put back by the search's repair, and the local search then improves the child like any
ruin-and-recreate candidate (:func:`recombine`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..core.geometry import path_length
from . import localsearch as ls
from .coverage import collect_segment


@njit(cache=True)
def _block_served(P: np.ndarray, lo: int, hi: int, dk: ls.Disks, cov: ls.Cover,
                  out: np.ndarray) -> int:
    """Disks served by the segments P[lo]..P[hi] (the search's predicate) into out; count.

    ``out`` holds every disk (length K), so nothing overflows.
    """
    cov.stamp[0] += 1
    n = 0
    for j in range(lo, hi):
        n = collect_segment(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], dk.ce, dk.re, cov.x0,
                            cov.y0, cov.cs, cov.nx, cov.ny, cov.start, cov.items, cov.mark,
                            cov.stamp[0], out, n)
    return min(n, out.shape[0])


@njit(cache=True)
def transplant(Pa: np.ndarray, seqa: np.ndarray, ma: int, Pb: np.ndarray, seqb: np.ndarray,
               mb: int, i0: int, i1: int, dk: ls.Disks, cov: ls.Cover, P: np.ndarray,
               seq: np.ndarray) -> int:
    """Child of donor a and receiver b in (P, seq): a's waypoints i0..i1 as one block inside
    b's path without the waypoints whose disk the block serves; returns its waypoint count.

    The block goes between the two consecutive points of b's remaining path (start and end
    included) where it adds the least length, in a's direction or reversed. P[0] and the
    end point are b's. Every disk appears at most once in the child's sequence.
    """
    K = dk.ce.shape[0]
    served = np.empty(K, np.int64)
    ns = _block_served(Pa, i0, i1, dk, cov, served)
    drop = np.zeros(K, np.bool_)
    for k in range(ns):
        drop[served[k]] = True
    for i in range(i0, i1 + 1):
        drop[seqa[i]] = True
    # b's remaining points: indices into Pb (0 = start, mb + 1 = end)
    rest = np.empty(mb + 2, np.int64)
    nr = 0
    for i in range(mb + 2):
        if i == 0 or i == mb + 1 or not drop[seqb[i]]:
            rest[nr] = i
            nr += 1
    fx = Pa[i0, 0]
    fy = Pa[i0, 1]
    lx = Pa[i1, 0]
    ly = Pa[i1, 1]
    best = np.inf
    bj = 0
    brev = False
    for t in range(nr - 1):
        u = rest[t]
        v = rest[t + 1]
        ux, uy, vx, vy = Pb[u, 0], Pb[u, 1], Pb[v, 0], Pb[v, 1]
        base = np.hypot(vx - ux, vy - uy)
        c0 = np.hypot(fx - ux, fy - uy) + np.hypot(vx - lx, vy - ly) - base
        c1 = np.hypot(lx - ux, ly - uy) + np.hypot(vx - fx, vy - fy) - base
        if c0 < best:
            best, bj, brev = c0, t, False
        if c1 < best:
            best, bj, brev = c1, t, True
    m = 0
    P[0] = Pb[0]
    seq[0] = -1
    for t in range(1, bj + 1):
        m += 1
        P[m] = Pb[rest[t]]
        seq[m] = seqb[rest[t]]
    L = i1 - i0 + 1
    for k in range(L):
        i = i1 - k if brev else i0 + k
        m += 1
        P[m] = Pa[i]
        seq[m] = seqa[i]
    for t in range(bj + 1, nr - 1):
        m += 1
        P[m] = Pb[rest[t]]
        seq[m] = seqb[rest[t]]
    P[m + 1] = Pb[mb + 1]
    seq[m + 1] = -1
    return m


@njit(cache=True)
def recombine(Pa: np.ndarray, seqa: np.ndarray, ma: int, sol: ls.Route, mb: int, dk: ls.Disks,
              cov: ls.Cover, prm: ls.Params, seed: int, min_frac: float, max_frac: float,
              order_mode: int, safe: bool, dlb: bool) -> tuple[int, bool, float]:
    """Replace the receiver ``sol`` (m = mb) by its child with donor a, then repair and improve
    it like a ruin-and-recreate candidate. Returns (m, feasible, length).

    The block is a random window of a's sequence of min_frac..max_frac of its waypoints;
    ``seed`` reseeds numba's generator so that the result depends only on the inputs.
    """
    np.random.seed(seed)
    if ma < 2 or mb < 1:
        return mb, False, np.inf
    lo = max(2, int(min_frac * ma))
    hi = max(lo, int(max_frac * ma))
    L = min(ma, lo + np.random.randint(0, hi - lo + 1))
    i0 = 1 + np.random.randint(0, ma - L + 1)
    i1 = i0 + L - 1
    P = np.empty_like(sol.P)
    seq = np.empty_like(sol.seq)
    m = transplant(Pa, seqa, ma, sol.P, sol.seq, mb, i0, i1, dk, cov, P, seq)
    sol.P[: m + 2] = P[: m + 2]
    sol.seq[: m + 2] = seq[: m + 2]
    sol.pos[:] = -1
    ls.set_pos(sol.seq, m, sol.pos)
    sol.act[:] = 1
    ls.reopt(sol, m, dk, 1, m, dk.tol, prm.sweeps, False)
    m = ls.drop_collinear(sol, m, dk)
    m, ok = ls.repair(sol, m, dk, cov, prm, order_mode, 30)
    if not ok:
        return m, False, np.inf
    m, ok = ls.improve(sol, m, dk, cov, prm, order_mode, prm.ls_rounds, safe, dlb)
    if not ok:
        return m, False, np.inf
    return m, True, path_length(sol.P, m)
