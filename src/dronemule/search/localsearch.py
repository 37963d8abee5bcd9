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

from .coverage import find_uncovered
from .geometry import dist, path_length, reflection_point, seg_covers


@njit(cache=True)
def seed_rng(seed):
    """Seed numba's own random generator (separate from numpy's)."""
    np.random.seed(seed)


@njit(cache=True)
def set_pos(seq, m, pos):
    pos[:] = -1
    for i in range(1, m + 1):
        pos[seq[i]] = i


@njit(cache=True)
def insert_at(P, seq, pos, m, i, d, x, y):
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
    return m + 1


@njit(cache=True)
def remove_at(P, seq, pos, m, i):
    pos[seq[i]] = -1
    for k in range(i, m + 1):
        P[k, 0] = P[k + 1, 0]
        P[k, 1] = P[k + 1, 1]
        seq[k] = seq[k + 1]
        if seq[k] >= 0:
            pos[seq[k]] = k
    return m - 1


@njit(cache=True)
def remove_flagged(P, seq, pos, m, flags):
    k = 1
    for i in range(1, m + 1):
        if flags[i]:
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
def reverse(P, seq, pos, lo, hi):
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
def reopt(P, seq, m, ce, re, lo, hi, tol, max_sweeps):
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


@njit(cache=True, inline="always")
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
def repair(P, seq, pos, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark, stamp,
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
            j, x, y, c = best_insertion(d, P, seq, pos, m, ce, re, knn, full_max, -1, -1)
            m = insert_at(P, seq, pos, m, j + 1, d, x, y)
            for k2 in range(k + 1, nu):
                if alive[k2]:
                    dd = unc[k2]
                    if (seg_covers(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], ce[dd, 0], ce[dd, 1], re[dd])
                            or seg_covers(P[j + 1, 0], P[j + 1, 1], P[j + 2, 0], P[j + 2, 1],
                                          ce[dd, 0], ce[dd, 1], re[dd])):
                        alive[k2] = False
            reopt(P, seq, m, ce, re, j, j + 2, tol, local_sweeps)
    stamp[0] += 1
    unc = find_uncovered(P, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark, stamp[0])
    return m, unc.shape[0] == 0


@njit(cache=True)
def drop_collinear(P, seq, pos, m, ce, re, eps):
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
def two_opt(P, seq, pos, m, knn, eps, max_moves):
    """2-opt with neighbour lists on the current points (points fixed). Returns moves made."""
    moves = 0
    improved = True
    K = knn.shape[1]
    while improved and moves < max_moves:
        improved = False
        for i in range(1, m + 1):
            for t in range(K):
                j = pos[knn[seq[i], t]]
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
                        reverse(P, seq, pos, a + 1, b)
                        moves += 1
                        improved = True
                        break
                if improved and moves >= max_moves:
                    return moves
    return moves


@njit(cache=True)
def or_opt(P, seq, pos, m, knn, eps, max_len):
    """Move strings of 2..max_len waypoints (points fixed, maybe reversed) next to a neighbour."""
    moves = 0
    K = knn.shape[1]
    tmpP = np.empty((max_len, 2))
    tmps = np.empty(max_len, np.int64)
    i = 1
    while i <= m:
        done = False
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
            for end in range(2):
                dref = seq[i] if end == 0 else seq[e]
                for t in range(K):
                    p = pos[knn[dref, t]]
                    if p < 1:
                        continue
                    for j in range(p - 1, p + 1):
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
                for k in range(L):
                    src = e - k if brev else i + k
                    tmpP[k, 0] = P[src, 0]
                    tmpP[k, 1] = P[src, 1]
                    tmps[k] = seq[src]
                if bj > e:
                    # shift i+L .. bj left by L, put string after
                    for k in range(e + 1, bj + 1):
                        P[k - L, 0] = P[k, 0]
                        P[k - L, 1] = P[k, 1]
                        seq[k - L] = seq[k]
                        pos[seq[k - L]] = k - L
                    base = bj - L + 1
                else:
                    # bj < i - 1: shift bj+1 .. i-1 right by L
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
                moves += 1
                done = True
                break
        if not done:
            i += 1
    return moves


@njit(cache=True)
def relocate(P, seq, pos, m, ce, re, knn, full_max, eps):
    """Move single waypoints elsewhere, at the exact reflection point. Returns (m, moves)."""
    moves = 0
    i = 1
    while i <= m:
        d = seq[i]
        gain = (dist(P[i - 1, 0], P[i - 1, 1], P[i, 0], P[i, 1])
                + dist(P[i, 0], P[i, 1], P[i + 1, 0], P[i + 1, 1])
                - dist(P[i - 1, 0], P[i - 1, 1], P[i + 1, 0], P[i + 1, 1]))
        if gain > eps:
            j, x, y, c = best_insertion(d, P, seq, pos, m, ce, re, knn, full_max, i - 1, i)
            if j >= 0 and c < gain - eps:
                m = remove_at(P, seq, pos, m, i)
                jj = j if j < i else j - 1
                m = insert_at(P, seq, pos, m, jj + 1, d, x, y)
                moves += 1
                continue
        i += 1
    return m, moves


@njit(cache=True)
def try_drop(P, seq, pos, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark, stamp,
             eps, max_m):
    """Remove waypoints whose removal keeps the path feasible (checked exactly). Returns m."""
    if m > max_m:
        return m
    i = 1
    while i <= m:
        gain = (dist(P[i - 1, 0], P[i - 1, 1], P[i, 0], P[i, 1])
                + dist(P[i, 0], P[i, 1], P[i + 1, 0], P[i + 1, 1])
                - dist(P[i - 1, 0], P[i - 1, 1], P[i + 1, 0], P[i + 1, 1]))
        if gain > eps:
            d = seq[i]
            x = P[i, 0]
            y = P[i, 1]
            m = remove_at(P, seq, pos, m, i)
            stamp[0] += 1
            unc = find_uncovered(P, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark,
                                 stamp[0])
            if unc.shape[0] == 0:
                continue
            m = insert_at(P, seq, pos, m, i, d, x, y)
        i += 1
    return m


@njit(cache=True)
def perturb(P, seq, pos, m, knn, mode, strength, flags):
    """Ruin part of the turning sequence (the repair puts missed disks back)."""
    if m <= 0:
        return m
    if mode == 0:
        # a string of consecutive waypoints
        L = 1 + np.random.randint(0, max(1, strength))
        p = 1 + np.random.randint(0, m)
        for k in range(p, min(m, p + L - 1) + 1):
            flags[k] = True
        return remove_flagged(P, seq, pos, m, flags)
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
        return remove_flagged(P, seq, pos, m, flags)
    if mode == 2:
        # random scattered waypoints
        want = 1 + np.random.randint(0, max(1, strength))
        for k in range(want):
            flags[1 + np.random.randint(0, m)] = True
        return remove_flagged(P, seq, pos, m, flags)
    # mode 3: segment reversal between a waypoint and a spatial neighbour (random 2-opt)
    i = 1 + np.random.randint(0, m)
    j = -1
    if knn.shape[1] > 0:
        j = pos[knn[seq[i], np.random.randint(0, knn.shape[1])]]
    if j >= 1 and j != i:
        a = min(i, j)
        b = max(i, j)
        reverse(P, seq, pos, a + 1, b)
    L = 1 + np.random.randint(0, max(1, strength // 2))
    p = 1 + np.random.randint(0, m)
    for k in range(p, min(m, p + L - 1) + 1):
        flags[k] = True
    return remove_flagged(P, seq, pos, m, flags)


@njit(cache=True)
def improve(P, seq, pos, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark, stamp,
            knn, full_max, tol, eps, sweeps, local_sweeps, order_mode, max_rounds, drop_max):
    """Local search to a feasible local optimum. Returns (m, feasible)."""
    L = path_length(P, m)
    ok = False
    for rnd in range(max_rounds):
        two_opt(P, seq, pos, m, knn, eps, 50 * (m + 10))
        or_opt(P, seq, pos, m, knn, eps, 3)
        m, mv = relocate(P, seq, pos, m, ce, re, knn, full_max, eps)
        reopt(P, seq, m, ce, re, 1, m, tol, sweeps)
        m = drop_collinear(P, seq, pos, m, ce, re, eps)
        m, ok = repair(P, seq, pos, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark,
                       stamp, knn, full_max, tol, local_sweeps, order_mode, 30)
        if not ok:
            return m, False
        m = try_drop(P, seq, pos, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark,
                     stamp, eps, drop_max)
        L2 = path_length(P, m)
        if L2 > L - eps:
            break
        L = L2
    return m, ok


@njit(cache=True)
def step(P, seq, pos, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark, stamp,
         knn, full_max, tol, eps, sweeps, local_sweeps, max_rounds, drop_max, seed, mode,
         strength, order_mode, flags):
    """One ruin-and-recreate iteration followed by local search. Returns (m, feasible, length)."""
    np.random.seed(seed)
    m = perturb(P, seq, pos, m, knn, mode, strength, flags)
    reopt(P, seq, m, ce, re, 1, m, tol, sweeps)
    m = drop_collinear(P, seq, pos, m, ce, re, eps)
    m, ok = repair(P, seq, pos, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark,
                   stamp, knn, full_max, tol, local_sweeps, order_mode, 30)
    if not ok:
        return m, False, np.inf
    m, ok = improve(P, seq, pos, m, ce, re, gx0, gy0, gcs, gnx, gny, gstart, gitems, mark,
                    stamp, knn, full_max, tol, eps, sweeps, local_sweeps, order_mode,
                    max_rounds, drop_max)
    if not ok:
        return m, False, np.inf
    return m, True, path_length(P, m)
