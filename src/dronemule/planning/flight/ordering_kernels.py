"""numba kernels for the scalable TSP backend.

The tour is a cycle over node ids ``0..n-1`` stored as an array ``tour`` with the inverse
``pos`` (``tour[pos[v]] == v``). A path with fixed end points ``S -> ... -> E`` is the cycle
with the edge ``{S, E}`` held fixed: no move may remove it.

* :func:`greedy_edges` -- greedy matching (shortest candidate edges first, degree <= 2, no
  early cycle), the classic "greedy" TSP construction restricted to neighbour lists.
* :func:`local_search` -- 2-opt and Or-opt (segments of 1-3 nodes, both orientations) with
  neighbour lists and a don't-look-bit work queue. Segment reversals always reverse the
  shorter side of the cycle, so a move costs at most ``n / 2`` swaps and usually far fewer.

Memory is O(n k) for ``k`` neighbours per node; no distance matrix is ever built.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _d(p: np.ndarray, i: int, j: int) -> float:
    """Distance between the points p[i] and p[j]."""
    dx = p[i, 0] - p[j, 0]
    dy = p[i, 1] - p[j, 1]
    return np.sqrt(dx * dx + dy * dy)


@njit(cache=True, nogil=True)
def _find(uf: np.ndarray, i: int) -> int:
    """Root of i in the union-find forest uf (with path compression)."""
    root = i
    while uf[root] != root:
        root = uf[root]
    while uf[i] != root:
        nxt = uf[i]
        uf[i] = root
        i = nxt
    return root


@njit(cache=True, nogil=True)
def greedy_edges(n: int, ei: np.ndarray, ej: np.ndarray, adj: np.ndarray, deg: np.ndarray,
                 uf: np.ndarray) -> int:
    """Add the candidate edges ``(ei[m], ej[m])`` in the given order when both ends have
    degree < 2 and they lie in different fragments; ``adj``/``deg``/``uf`` are updated in
    place (so that several passes can be chained). Returns the number of edges added."""
    added = 0
    for m in range(len(ei)):
        i = ei[m]
        j = ej[m]
        if i == j or deg[i] >= 2 or deg[j] >= 2:
            continue
        ri = _find(uf, i)
        rj = _find(uf, j)
        if ri == rj:
            continue
        uf[ri] = rj
        adj[i, deg[i]] = j
        deg[i] += 1
        adj[j, deg[j]] = i
        deg[j] += 1
        added += 1
    return added


@njit(cache=True, nogil=True)
def fragments(n: int, adj: np.ndarray, deg: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                   np.ndarray]:
    """The paths of the degree <= 2 forest: node sequence (concatenated), start offsets, and
    for each fragment its two end nodes (``ends[f, 0]`` first, ``ends[f, 1]`` last)."""
    seen = np.zeros(n, dtype=np.bool_)
    seq = np.empty(n, dtype=np.int64)
    starts = np.empty(n + 1, dtype=np.int64)
    ends = np.empty((n, 2), dtype=np.int64)
    k = 0
    f = 0
    for s in range(n):
        if seen[s] or deg[s] == 2:
            continue
        starts[f] = k
        prev = -1
        cur = s
        while True:
            seen[cur] = True
            seq[k] = cur
            k += 1
            nxt = -1
            for t in range(deg[cur]):
                if adj[cur, t] != prev and not seen[adj[cur, t]]:
                    nxt = adj[cur, t]
                    break
            if nxt < 0:
                break
            prev = cur
            cur = nxt
        ends[f, 0] = s
        ends[f, 1] = cur
        f += 1
    starts[f] = k
    return seq[:k], starts[: f + 1], ends[:f]


@njit(cache=True, nogil=True)
def _succ(tour: np.ndarray, pos: np.ndarray, a: int) -> int:
    """The node after a on the cycle."""
    i = pos[a] + 1
    return tour[0] if i == len(tour) else tour[i]


@njit(cache=True, nogil=True)
def _pred(tour: np.ndarray, pos: np.ndarray, a: int) -> int:
    """The node before a on the cycle."""
    i = pos[a]
    return tour[len(tour) - 1] if i == 0 else tour[i - 1]


@njit(cache=True, nogil=True)
def _reverse(tour: np.ndarray, pos: np.ndarray, i: int, j: int) -> None:
    """Reverse the forward cyclic run of positions ``i..j`` (or, equivalently for the cycle,
    the complementary run when that is shorter)."""
    n = len(tour)
    length = j - i
    if length < 0:
        length += n
    length += 1
    if 2 * length > n:
        i, j = j + 1, i - 1
        if i >= n:
            i -= n
        if j < 0:
            j += n
        length = n - length
    for _ in range(length // 2):
        a = tour[i]
        b = tour[j]
        tour[i] = b
        pos[b] = i
        tour[j] = a
        pos[a] = j
        i += 1
        if i == n:
            i = 0
        j -= 1
        if j < 0:
            j = n - 1


@njit(cache=True, nogil=True)
def _reverse_path(tour: np.ndarray, pos: np.ndarray, u: int, v: int, outer: int) -> None:
    """Reverse the sub-path with end nodes ``u`` and ``v`` where ``outer`` is the node next to
    ``u`` outside the sub-path (this fixes which of the two runs is meant)."""
    if u == v:
        return
    if _pred(tour, pos, u) == outer:
        _reverse(tour, pos, pos[u], pos[v])
    else:
        _reverse(tour, pos, pos[v], pos[u])


@njit(cache=True, nogil=True)
def _fixed(u: int, v: int, s: int, e: int) -> bool:
    """Is {u, v} the fixed edge {s, e} (the path ends), which no move may remove?"""
    return (u == s and v == e) or (u == e and v == s)


@njit(cache=True, nogil=True)
def _push(q: np.ndarray, inq: np.ndarray, tail: int, size: int, v: int) -> tuple[int, int]:
    """Queue v (its don't-look bit cleared) unless it is queued; returns (tail, size)."""
    if not inq[v]:
        inq[v] = True
        q[tail] = v
        tail += 1
        if tail == len(q):
            tail = 0
        size += 1
    return tail, size


@njit(cache=True, nogil=True)
def _push_all(q: np.ndarray, inq: np.ndarray, tail: int, size: int,
              vs: tuple[int, ...]) -> tuple[int, int]:
    """Queue the end nodes ``vs`` of a move (their don't-look bits are cleared)."""
    for v in vs:
        tail, size = _push(q, inq, tail, size, v)
    return tail, size


@njit(cache=True, nogil=True)
def _in_run(pos: np.ndarray, n: int, first: int, k: int, c: int) -> bool:
    """Is node c among the k nodes of the run that starts at first?"""
    off = pos[c] - pos[first]
    if off < 0:
        off += n
    return off < k


@njit(cache=True, nogil=True)
def local_search(p: np.ndarray, tour: np.ndarray, nb: np.ndarray, s: int, e: int,
                 eps: float, max_moves: int) -> int:
    """2-opt + Or-opt on the cycle ``tour`` (modified in place) keeping the edge ``{s, e}``.

    ``nb[v]`` are the nearest nodes of ``v`` (closest first). Returns the number of moves.
    """
    n = len(tour)
    if n < 5:
        return 0
    pos = np.empty(n, dtype=np.int64)
    for i in range(n):
        pos[tour[i]] = i
    q = np.empty(n, dtype=np.int64)
    inq = np.zeros(n, dtype=np.bool_)
    head = 0
    tail = 0
    size = 0
    for i in range(n):
        tail, size = _push(q, inq, tail, size, tour[i])
    moves = 0
    kn = nb.shape[1]
    while size > 0 and moves < max_moves:
        a = q[head]
        head += 1
        if head == n:
            head = 0
        size -= 1
        inq[a] = False
        improved = False
        # ---- 2-opt, both tour directions around a
        for direction in range(2):
            if improved:
                break
            b = _succ(tour, pos, a) if direction == 0 else _pred(tour, pos, a)
            if _fixed(a, b, s, e):
                continue
            dab = _d(p, a, b)
            for kk in range(kn):
                c = nb[a, kk]
                dac = _d(p, a, c)
                if dac >= dab - eps:
                    break
                if c == b or c == a:
                    continue
                d = _succ(tour, pos, c) if direction == 0 else _pred(tour, pos, c)
                if d == a or _fixed(c, d, s, e):
                    continue
                delta = dac + _d(p, b, d) - dab - _d(p, c, d)
                if delta < -eps:
                    if direction == 0:   # a b ... c d  ->  a c ... b d
                        _reverse(tour, pos, pos[b], pos[c])
                    else:                # d c ... b a  ->  d b ... c a
                        _reverse(tour, pos, pos[c], pos[b])
                    tail, size = _push_all(q, inq, tail, size, (a, b, c, d))
                    moves += 1
                    improved = True
                    break
        if improved:
            continue
        # ---- Or-opt: move a run of 1..3 nodes that starts or ends at a
        for k in range(1, 4):
            if improved or n < k + 4:
                break
            for side in range(2):
                if improved:
                    break
                if side == 0:
                    first = a
                    last = a
                    for _ in range(k - 1):
                        last = _succ(tour, pos, last)
                else:
                    if k == 1:
                        continue
                    last = a
                    first = a
                    for _ in range(k - 1):
                        first = _pred(tour, pos, first)
                pv = _pred(tour, pos, first)
                nx = _succ(tour, pos, last)
                if _fixed(pv, first, s, e) or _fixed(last, nx, s, e):
                    continue
                gain = _d(p, pv, first) + _d(p, last, nx) - _d(p, pv, nx)
                if gain <= eps:
                    continue
                for endi in range(2):
                    if improved:
                        break
                    end = first if endi == 0 else last
                    for kk in range(kn):
                        c = nb[end, kk]
                        dc = _d(p, end, c)
                        if dc >= gain - eps:
                            break
                        if _in_run(pos, n, first, k, c):
                            continue
                        for w in range(2):
                            if w == 0:
                                x = c
                                y = _succ(tour, pos, c)
                            else:
                                x = _pred(tour, pos, c)
                                y = c
                            if _in_run(pos, n, first, k, x) or _in_run(pos, n, first, k, y):
                                continue
                            if _fixed(x, y, s, e):
                                continue
                            # the run end joined to x
                            if w == 0:
                                sx = end
                            else:
                                sx = last if end == first else first
                            sy = last if sx == first else first
                            add = _d(p, x, sx) + _d(p, sy, y) - _d(p, x, y)
                            if add - gain < -eps:
                                # pv [first..last] nx ... x y  ->  pv nx ... x [run] y
                                _reverse(tour, pos, pos[first], pos[x])
                                # now pv x..nx last..first y (in either array direction)
                                _reverse_path(tour, pos, x, nx, pv)
                                # now pv nx..x last..first y: x-last ... first-y
                                if sx == first and k > 1:
                                    _reverse_path(tour, pos, last, first, x)
                                tail, size = _push_all(q, inq, tail, size,
                                                       (pv, nx, first, last, x, y))
                                moves += 1
                                improved = True
                                break
                        if improved:
                            break
        if improved:
            tail, size = _push(q, inq, tail, size, a)
    return moves


@njit(cache=True, nogil=True)
def cycle_length(p: np.ndarray, tour: np.ndarray) -> float:
    """Length of the closed cycle through ``p[tour]``."""
    n = len(tour)
    total = 0.0
    for i in range(n):
        total += _d(p, tour[i], tour[(i + 1) % n])
    return total
