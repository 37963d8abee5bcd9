"""Numba kernels of the route search on the *turning sequence*.

A solution is held in fixed-capacity arrays: ``P[0] = start``, ``P[1..m]`` the waypoints,
``P[m+1] = end``; ``seq[i]`` is the disk of waypoint ``i`` (``-1`` at both ends) and
``pos[d]`` the position of disk ``d`` in the sequence (``-1`` when the path only crosses it).
Only the disks where the path turns carry a waypoint; every other disk must be crossed by
some segment, which :func:`repair` restores by cheapest insertion at the exact reflection
point.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .coverage import collect_segment, find_uncovered
from ..geometry import dist, path_length, reflection_point, seg_covers


@njit(cache=True)
def seed_rng(seed):
    """Seed numba's own random generator (separate from numpy's)."""
    np.random.seed(seed)


@njit(cache=True)
def _mk(act, d):
    if d >= 0:
        act[-1] += 1
        act[d] = act[-1]


@njit(cache=True)
def _touch_all(act):
    """Mark every disk as touched (the last slot of act is the clock)."""
    act[-1] += 1
    act[:-1] = act[-1]


@njit(cache=True)
def set_pos(seq, m, pos):
    pos[:] = -1
    for i in range(1, m + 1):
        pos[seq[i]] = i


@njit(cache=True)
def insert_at(P, seq, pos, act, m, i, d, x, y):
    """Insert disk d with point (x, y) at position i (1 <= i <= m + 1); returns m + 1."""
    for k in range(m + 1, i - 1, -1):
        P[k + 1, 0] = P[k, 0]
        P[k + 1, 1] = P[k, 1]
        seq[k + 1] = seq[k]
        if seq[k + 1] >= 0:
            pos[seq[k + 1]] = k + 1
    P[i, 0] = x
    P[i, 1] = y
    seq[i] = d
    pos[d] = i
    _mk(act, d)
    _mk(act, seq[i - 1])
    _mk(act, seq[i + 1])
    return m + 1


@njit(cache=True)
def remove_at(P, seq, pos, act, m, i):
    _mk(act, seq[i - 1])
    _mk(act, seq[i + 1])
    pos[seq[i]] = -1
    for k in range(i, m + 1):
        P[k, 0] = P[k + 1, 0]
        P[k, 1] = P[k + 1, 1]
        seq[k] = seq[k + 1]
        if seq[k] >= 0:
            pos[seq[k]] = k
    return m - 1


@njit(cache=True)
def remove_flagged(P, seq, pos, act, m, flags):
    k = 1
    for i in range(1, m + 1):
        if flags[i]:
            _mk(act, seq[i - 1])
            _mk(act, seq[i + 1])
            pos[seq[i]] = -1
            flags[i] = False
            continue
        P[k, 0] = P[i, 0]
        P[k, 1] = P[i, 1]
        seq[k] = seq[i]
        pos[seq[k]] = k
        k += 1
    P[k, 0] = P[m + 1, 0]
    P[k, 1] = P[m + 1, 1]
    seq[k] = -1
    return k - 1


@njit(cache=True)
def reverse(P, seq, pos, act, lo, hi):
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
def reopt(P, seq, act, m, ce, re, lo, hi, tol, max_sweeps, from_act):
    """Gauss-Seidel: move each waypoint to the reflection point between its neighbours.

    The first sweep visits positions lo..hi; later sweeps only the neighbours of points that
    moved more than tol. Stops when nothing moves or after max_sweeps sweeps.
    Returns the number of point updates.
    """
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
def _ins_bound(P, j, cx, cy, r):
    """Lower bound of the insertion cost of disk (c, r) into segment j."""
    return (max(0.0, dist(P[j, 0], P[j, 1], cx, cy) - r) + max(0.0, dist(P[j + 1, 0], P[j + 1, 1], cx, cy) - r)
            - dist(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1]))


@njit(cache=True)
def _ins_cost(P, j, cx, cy, r):
    x, y = reflection_point(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], cx, cy, r)
    c = (dist(P[j, 0], P[j, 1], x, y) + dist(x, y, P[j + 1, 0], P[j + 1, 1])
         - dist(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1]))
    return c, x, y


@njit(cache=True)
def best_insertion(d, P, seq, pos, m, ce, re, knn, full_max, skip_lo, skip_hi):
    """Cheapest segment j (insert between P[j] and P[j+1]) for disk d, skipping skip_lo..skip_hi."""
    cx = ce[d, 0]
    cy = ce[d, 1]
    r = re[d]
    bc = np.inf
    bj = -1
    bx = cx
    by = cy
    if m + 1 <= full_max:
        for j in range(m + 1):
            if skip_lo <= j <= skip_hi:
                continue
            if _ins_bound(P, j, cx, cy, r) >= bc:
                continue
            c, x, y = _ins_cost(P, j, cx, cy, r)
            if c < bc:
                bc, bj, bx, by = c, j, x, y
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
        for j in range(j0, j1 + 1):
            if skip_lo <= j <= skip_hi:
                continue
            if _ins_bound(P, j, cx, cy, r) >= bc:
                continue
            c, x, y = _ins_cost(P, j, cx, cy, r)
            if c < bc:
                bc, bj, bx, by = c, j, x, y
    if bj < 0 or bc > 0.0:
        # nothing near, or no neighbour segment crosses the disk: scan everything
        if bj < 0 or m + 1 <= 8 * full_max:
            for j in range(m + 1):
                if skip_lo <= j <= skip_hi:
                    continue
                if _ins_bound(P, j, cx, cy, r) >= bc:
                    continue
                c, x, y = _ins_cost(P, j, cx, cy, r)
                if c < bc:
                    bc, bj, bx, by = c, j, x, y
    return bj, bx, by, bc


@njit(cache=True)
def repair(P, seq, pos, act, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark, stamp,
           knn, full_max, tol, local_sweeps, order_mode, max_rounds):
    """Insert every disk the path misses (cheapest insertion); returns (m, feasible)."""
    for rnd in range(max_rounds):
        stamp[0] += 1
        unc = find_uncovered(P, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark, stamp[0])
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
            j, x, y, c = best_insertion(d, P, seq, pos, m, ce, re, knn, full_max, -1, -1)
            m = insert_at(P, seq, pos, act, m, j + 1, d, x, y)
            for k2 in range(k + 1, nu):
                if alive[k2]:
                    dd = unc[k2]
                    if (seg_covers(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], ce[dd, 0], ce[dd, 1], re[dd])
                            or seg_covers(P[j + 1, 0], P[j + 1, 1], P[j + 2, 0], P[j + 2, 1],
                                          ce[dd, 0], ce[dd, 1], re[dd])):
                        alive[k2] = False
            reopt(P, seq, act, m, ce, re, j, j + 2, tol, local_sweeps, False)
    stamp[0] += 1
    unc = find_uncovered(P, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark, stamp[0])
    return m, unc.shape[0] == 0


@njit(cache=True)
def drop_collinear(P, seq, pos, act, m, ce, re, eps):
    """Remove waypoints where the path does not turn (their disk is crossed anyway)."""
    k = 1
    for i in range(1, m + 1):
        d = seq[i]
        ax = P[k - 1, 0]
        ay = P[k - 1, 1]
        bx = P[i + 1, 0]
        by = P[i + 1, 1]
        ux = P[i, 0]
        uy = P[i, 1]
        if (dist(ax, ay, ux, uy) + dist(ux, uy, bx, by) - dist(ax, ay, bx, by) <= eps
                and seg_covers(ax, ay, bx, by, ce[d, 0], ce[d, 1], re[d])):
            pos[d] = -1
            _mk(act, seq[k - 1])
            _mk(act, seq[i + 1])
            continue
        P[k, 0] = ux
        P[k, 1] = uy
        seq[k] = d
        pos[d] = k
        k += 1
    P[k, 0] = P[m + 1, 0]
    P[k, 1] = P[m + 1, 1]
    seq[k] = -1
    return k - 1


@njit(cache=True)
def _collect(P, segs, nseg, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark, stamp, buf):
    """Disks served by the segments segs[:nseg] (j means P[j] -> P[j+1]); -1 if buf overflows."""
    stamp[0] += 1
    n = 0
    for t in range(nseg):
        j = segs[t]
        n = collect_segment(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], ce, re, gx0, gy0, gcs,
                            gnx, gny, gstart, gitems, mark, stamp[0], buf, n)
    if n > buf.shape[0]:
        return -1
    return n


@njit(cache=True)
def _served(P, m, d, ce, re, lo, hi):
    """Is disk d served by the path P[0..m+1]? Segments lo..hi are tried first."""
    cx = ce[d, 0]
    cy = ce[d, 1]
    r = re[d]
    lo = max(0, lo)
    hi = min(m, hi)
    for j in range(lo, hi + 1):
        if seg_covers(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], cx, cy, r):
            return True
    for j in range(0, m + 1):
        if j >= lo and j <= hi:
            continue
        if seg_covers(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], cx, cy, r):
            return True
    return False


@njit(cache=True)
def _all_served(P, m, buf, n, ce, re, lo, hi):
    for k in range(n):
        if not _served(P, m, buf[k], ce, re, lo, hi):
            return False
    return True


@njit(cache=True)
def _save(P, seq, lo, hi, bP, bs):
    for k in range(lo, hi + 1):
        bP[k - lo, 0] = P[k, 0]
        bP[k - lo, 1] = P[k, 1]
        bs[k - lo] = seq[k]


@njit(cache=True)
def _restore(P, seq, pos, lo, hi, bP, bs):
    for k in range(lo, hi + 1):
        P[k, 0] = bP[k - lo, 0]
        P[k, 1] = bP[k - lo, 1]
        seq[k] = bs[k - lo]
        if seq[k] >= 0:
            pos[seq[k]] = k


@njit(cache=True)
def two_opt(P, seq, pos, act, m, knn, eps, max_moves, safe, ce, re, gx0, gy0, gcs, gnx, gny,
            gstart, gitems, mark, stamp, full_nb):
    """2-opt with neighbour lists on the current points (points fixed). Returns moves made.

    With safe, a move is kept only if every disk stays served.
    """
    moves = 0
    seen = np.zeros(act.shape[0], np.int64)
    improved = True
    K = knn.shape[1]
    segs = np.empty(3, np.int64)
    buf = np.empty(4096, np.int64)
    bP = np.empty((m + 2, 2))
    bs = np.empty(m + 2, np.int64)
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
                    delta = (dist(P[a, 0], P[a, 1], P[b, 0], P[b, 1])
                             + dist(P[a + 1, 0], P[a + 1, 1], P[b + 1, 0], P[b + 1, 1])
                             - dist(P[a, 0], P[a, 1], P[a + 1, 0], P[a + 1, 1])
                             - dist(P[b, 0], P[b, 1], P[b + 1, 0], P[b + 1, 1]))
                    if delta < -eps:
                        n = 0
                        if safe:
                            segs[0] = a
                            segs[1] = b
                            n = _collect(P, segs, 2, ce, re, gx0, gy0, gcs, gnx, gny, gstart,
                                         gitems, mark, stamp, buf)
                            if n < 0:
                                continue
                        reverse(P, seq, pos, act, a + 1, b)
                        if safe and not (_all_served(P, m, buf, n, ce, re, a - 1, a + 1)):
                            reverse(P, seq, pos, act, a + 1, b)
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
def or_opt(P, seq, pos, act, m, knn, eps, max_len, safe, ce, re, gx0, gy0, gcs, gnx, gny,
           gstart, gitems, mark, stamp, full_nb):
    """Move strings of 2..max_len waypoints (points fixed, maybe reversed) next to a neighbour."""
    moves = 0
    seen = np.zeros(act.shape[0], np.int64)
    K = knn.shape[1]
    tmpP = np.empty((max_len, 2))
    tmps = np.empty(max_len, np.int64)
    segs = np.empty(3, np.int64)
    buf = np.empty(4096, np.int64)
    bP = np.empty((m + 2, 2))
    bs = np.empty(m + 2, np.int64)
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
            g = (dist(P[i - 1, 0], P[i - 1, 1], P[i, 0], P[i, 1])
                 + dist(P[e, 0], P[e, 1], P[e + 1, 0], P[e + 1, 1])
                 - dist(P[i - 1, 0], P[i - 1, 1], P[e + 1, 0], P[e + 1, 1]))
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
                        base = dist(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1])
                        c1 = (dist(P[j, 0], P[j, 1], P[i, 0], P[i, 1])
                              + dist(P[e, 0], P[e, 1], P[j + 1, 0], P[j + 1, 1]) - base)
                        c2 = (dist(P[j, 0], P[j, 1], P[e, 0], P[e, 1])
                              + dist(P[i, 0], P[i, 1], P[j + 1, 0], P[j + 1, 1]) - base)
                        if c1 < bestc:
                            bestc, bj, brev = c1, j, False
                        if c2 < bestc:
                            bestc, bj, brev = c2, j, True
            if bj >= 0:
                n = 0
                lo = min(i - 1, bj)
                hi = max(e + 1, bj + 1)
                if safe:
                    segs[0] = i - 1
                    segs[1] = e
                    segs[2] = bj
                    n = _collect(P, segs, 3, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems,
                                 mark, stamp, buf)
                    if n < 0:
                        continue
                    _save(P, seq, lo, hi, bP, bs)
                _mk(act, seq[i - 1])
                _mk(act, seq[e + 1])
                for k in range(L):
                    src = e - k if brev else i + k
                    tmpP[k, 0] = P[src, 0]
                    tmpP[k, 1] = P[src, 1]
                    tmps[k] = seq[src]
                if bj > e:
                    for k in range(e + 1, bj + 1):
                        P[k - L, 0] = P[k, 0]
                        P[k - L, 1] = P[k, 1]
                        seq[k - L] = seq[k]
                        pos[seq[k - L]] = k - L
                    base = bj - L + 1
                else:
                    for k in range(i - 1, bj, -1):
                        P[k + L, 0] = P[k, 0]
                        P[k + L, 1] = P[k, 1]
                        seq[k + L] = seq[k]
                        pos[seq[k + L]] = k + L
                    base = bj + 1
                for k in range(L):
                    P[base + k, 0] = tmpP[k, 0]
                    P[base + k, 1] = tmpP[k, 1]
                    seq[base + k] = tmps[k]
                    pos[tmps[k]] = base + k
                for k in range(base - 1, base + L + 1):
                    _mk(act, seq[k])
                if safe and not _all_served(P, m, buf, n, ce, re, lo, hi):
                    _restore(P, seq, pos, lo, hi, bP, bs)
                    continue
                moves += 1
                done = True
                break
        if not done:
            seen[seq[i]] = act[-1]
            i += 1
    return moves


@njit(cache=True)
def relocate(P, seq, pos, act, m, ce, re, knn, full_max, eps, safe, gx0, gy0, gcs, gnx, gny,
             gstart, gitems, mark, stamp):
    """Move single waypoints elsewhere, at the exact reflection point. Returns (m, moves)."""
    moves = 0
    seen = np.zeros(act.shape[0], np.int64)
    segs = np.empty(3, np.int64)
    buf = np.empty(4096, np.int64)
    bP = np.empty((m + 3, 2))
    bs = np.empty(m + 3, np.int64)
    i = 1
    while i <= m:
        d = seq[i]
        if act[d] <= seen[d]:
            i += 1
            continue
        gain = (dist(P[i - 1, 0], P[i - 1, 1], P[i, 0], P[i, 1])
                + dist(P[i, 0], P[i, 1], P[i + 1, 0], P[i + 1, 1])
                - dist(P[i - 1, 0], P[i - 1, 1], P[i + 1, 0], P[i + 1, 1]))
        if gain > eps:
            j, x, y, c = best_insertion(d, P, seq, pos, m, ce, re, knn, full_max, i - 1, i)
            if j >= 0 and c < gain - eps:
                n = 0
                lo = min(i - 1, j)
                hi = max(i + 1, j + 1)
                if safe:
                    segs[0] = i - 1
                    segs[1] = i
                    segs[2] = j
                    n = _collect(P, segs, 3, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems,
                                 mark, stamp, buf)
                    if n < 0:
                        i += 1
                        continue
                    _save(P, seq, lo, hi, bP, bs)
                m = remove_at(P, seq, pos, act, m, i)
                jj = j if j < i else j - 1
                m = insert_at(P, seq, pos, act, m, jj + 1, d, x, y)
                if safe and not _all_served(P, m, buf, n, ce, re, lo, hi):
                    pos[d] = -1
                    _restore(P, seq, pos, lo, hi, bP, bs)
                    seen[d] = act[-1]
                    i += 1
                    continue
                moves += 1
                continue
        seen[d] = act[-1]
        i += 1
    return m, moves


@njit(cache=True)
def _drop_keeps_coverage(P, m, i, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark,
                         stamp, buf):
    """True when removing waypoint i leaves every disk served (exact test)."""
    stamp[0] += 1
    st = stamp[0]
    n = collect_segment(P[i - 1, 0], P[i - 1, 1], P[i, 0], P[i, 1], ce, re, gx0, gy0, gcs,
                        gnx, gny, gstart, gitems, mark, st, buf, 0)
    n = collect_segment(P[i, 0], P[i, 1], P[i + 1, 0], P[i + 1, 1], ce, re, gx0, gy0, gcs,
                        gnx, gny, gstart, gitems, mark, st, buf, n)
    if n > buf.shape[0]:
        return False
    ax = P[i - 1, 0]
    ay = P[i - 1, 1]
    bx = P[i + 1, 0]
    by = P[i + 1, 1]
    for k in range(n):
        d = buf[k]
        cx = ce[d, 0]
        cy = ce[d, 1]
        r = re[d]
        if seg_covers(ax, ay, bx, by, cx, cy, r):
            continue
        ok = False
        for j in range(m + 1):
            if j == i - 1 or j == i:
                continue
            if seg_covers(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], cx, cy, r):
                ok = True
                break
        if not ok:
            return False
    return True


@njit(cache=True)
def try_drop(P, seq, pos, act, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark, stamp,
             eps, max_m):
    """Remove waypoints whose removal keeps the path feasible (checked exactly). Returns m."""
    if m > max_m:
        return m
    buf = np.empty(4096, np.int64)
    i = 1
    while i <= m:
        gain = (dist(P[i - 1, 0], P[i - 1, 1], P[i, 0], P[i, 1])
                + dist(P[i, 0], P[i, 1], P[i + 1, 0], P[i + 1, 1])
                - dist(P[i - 1, 0], P[i - 1, 1], P[i + 1, 0], P[i + 1, 1]))
        if act[seq[i]] > 0 and gain > eps and _drop_keeps_coverage(P, m, i, ce, re, gx0, gy0, gcs, gnx, gny,
                                                               gstart, gitems, mark, stamp, buf):
            m = remove_at(P, seq, pos, act, m, i)
            continue
        i += 1
    return m


@njit(cache=True)
def perturb(P, seq, pos, act, m, knn, mode, strength, flags):
    """Ruin part of the turning sequence (the repair puts missed disks back)."""
    if m <= 0:
        return m
    if mode == 0:
        # a string of consecutive waypoints
        L = 1 + np.random.randint(0, max(1, strength))
        p = 1 + np.random.randint(0, m)
        for k in range(p, min(m, p + L - 1) + 1):
            flags[k] = True
        return remove_flagged(P, seq, pos, act, m, flags)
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
        return remove_flagged(P, seq, pos, act, m, flags)
    if mode == 2:
        # random scattered waypoints
        want = 1 + np.random.randint(0, max(1, strength))
        for k in range(want):
            flags[1 + np.random.randint(0, m)] = True
        return remove_flagged(P, seq, pos, act, m, flags)
    # mode 3: segment reversal between a waypoint and a spatial neighbour (random 2-opt)
    i = 1 + np.random.randint(0, m)
    j = -1
    if knn.shape[1] > 0:
        j = pos[knn[seq[i], np.random.randint(0, knn.shape[1])]]
    if j >= 1 and j != i:
        a = min(i, j)
        b = max(i, j)
        reverse(P, seq, pos, act, a + 1, b)
    L = 1 + np.random.randint(0, max(1, strength // 2))
    p = 1 + np.random.randint(0, m)
    for k in range(p, min(m, p + L - 1) + 1):
        flags[k] = True
    return remove_flagged(P, seq, pos, act, m, flags)


@njit(cache=True)
def improve(P, seq, pos, act, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark, stamp,
            knn, full_max, tol, eps, sweeps, local_sweeps, order_mode, max_rounds, drop_max, safe,
            dlb, full_nb):
    """Local search to a feasible local optimum. Returns (m, feasible).

    With dlb (don't-look bits) only the waypoints flagged in act, and those the moves touch,
    are examined; otherwise every waypoint in every round.
    """
    L = path_length(P, m)
    ok = False
    for rnd in range(max_rounds):
        if not dlb:
            _touch_all(act)
        mv = two_opt(P, seq, pos, act, m, knn, eps, 50 * (m + 10), safe, ce, re, gx0, gy0, gcs,
                     gnx, gny, gstart, gitems, mark, stamp, full_nb)
        mv += or_opt(P, seq, pos, act, m, knn, eps, 3, safe, ce, re, gx0, gy0, gcs, gnx, gny,
                     gstart, gitems, mark, stamp, full_nb)
        m, mv2 = relocate(P, seq, pos, act, m, ce, re, knn, full_max, eps, safe, gx0, gy0, gcs,
                          gnx, gny, gstart, gitems, mark, stamp)
        reopt(P, seq, act, m, ce, re, 1, m, tol, sweeps, dlb)
        m = drop_collinear(P, seq, pos, act, m, ce, re, eps)
        m, ok = repair(P, seq, pos, act, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems,
                       mark, stamp, knn, full_max, tol, local_sweeps, order_mode, 30)
        if not ok:
            return m, False
        if not dlb:
            _touch_all(act)
        m = try_drop(P, seq, pos, act, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark,
                     stamp, eps, drop_max)
        L2 = path_length(P, m)
        if L2 > L - eps:
            break
        L = L2
    return m, ok


@njit(cache=True)
def step(P, seq, pos, act, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark, stamp,
         knn, full_max, tol, eps, sweeps, local_sweeps, max_rounds, drop_max, seed, mode,
         strength, order_mode, flags, safe, dlb, full_nb):
    """One ruin-and-recreate iteration followed by local search. Returns (m, feasible, length)."""
    np.random.seed(seed)
    if dlb:
        act[:] = 0
    else:
        act[:] = 1
    m = perturb(P, seq, pos, act, m, knn, mode, strength, flags)
    reopt(P, seq, act, m, ce, re, 1, m, tol, sweeps, dlb)
    m = drop_collinear(P, seq, pos, act, m, ce, re, eps)
    m, ok = repair(P, seq, pos, act, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark,
                   stamp, knn, full_max, tol, local_sweeps, order_mode, 30)
    if not ok:
        return m, False, np.inf
    m, ok = improve(P, seq, pos, act, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark,
                    stamp, knn, full_max, tol, eps, sweeps, local_sweeps, order_mode,
                    max_rounds, drop_max, safe, dlb, full_nb)
    if not ok:
        return m, False, np.inf
    return m, True, path_length(P, m)
