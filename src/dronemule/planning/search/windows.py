"""Window re-optimisation of a long tour: the route search on one stretch at a time.

Above some 10^4 turning points one iteration of the search costs O(tour) (copies, coverage
scans), too slow to improve a tour of 10^5 waypoints. Here a stretch of ``width`` consecutive
waypoints becomes a small open instance of its own: from the waypoint before it to the one after
it, over the disks only that stretch serves (disks whose own waypoint lies outside the stretch,
or that the stretches beside it serve, are left out: the unchanged path serves them). The full
search solves it for some tens of milliseconds, starting from the stretch as it is (its order
replaces the centre tour, beside the pool's random constructions; ``SearchParams.for_window``
names the window search's knobs); a shorter stretch that serves all its disks (by
the search's strict predicate, checked here) replaces the old one. Windows move along the tour
with a stride of half a width, so the cost is linear in the tour length and stops with the
time limit.

Most of a converged tour's windows find nothing, and the ones that do lie where a splice
changed the tour: :class:`_Stamps` keeps, per disk, when a splice last placed it and when each
kind of window last searched it, so a pass may pass over the stretches unchanged since its
kind searched them (:func:`_changed_first` schedules those passes first, then whole ones).

A pass runs two cursors, one from the tour's start and one from its middle, and prepares
their windows in pairs: two stretches far apart whose disks are kept apart (a disk the first
window answers for is not the second's), so both can be searched at once. With
``workers=2`` a forked process searches the second window while this one searches the first;
the schedule, the seeds and so the tour are the same with one worker or two.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..core.geometry import polyline_length
from ..core.problem import Problem
from .coverage import collect_segment
from .forking import Forked, fork_allowed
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


@dataclass
class _Window:
    """A stretch P[a] .. P[b] of the tour, the disks only it serves and their sub-problem."""

    a: int
    b: int
    own: np.ndarray
    old_len: float
    sub: Problem | None = None
    seed: int = 0
    start: np.ndarray | None = None  # the stretch's own order (indices into ``own``)


class _Marks:
    """The scratch arrays of the served-disk scans (one stamp per scan)."""

    def __init__(self, K: int):
        """Room for K disks."""
        self.mark = np.zeros(K, np.int64)
        self.out = np.empty(max(K, 1), np.int64)
        self.stamp = 0

    def served(self, ctx, P, lo: int, hi: int, collect: bool) -> int:
        """Stamp the disks the segments P[lo] -> .. -> P[hi] serve (collected into ``out``
        when ``collect``; returns how many, or more than ``out`` holds)."""
        cov = ctx.cov
        return _served_by(P, lo, hi, ctx.ce, ctx.re, cov.x0, cov.y0, cov.cs, cov.nx, cov.ny,
                          cov.start, cov.items, self.mark, self.stamp,
                          self.out if collect else self.out[:0])


class _Stamps:
    """Which stretches changed since a window of each kind last searched them: per disk, the
    window count of the last splice that placed it and, per kind, of the last search of it."""

    def __init__(self, K: int, kinds: int):
        """K disks, ``kinds`` kinds of pass."""
        self.mod = np.zeros(max(K, 1), np.int64)
        self.seen = np.full((kinds, max(K, 1)), -1, np.int64)
        self.count = 0

    def _disks(self, s, a: int, b: int) -> np.ndarray:
        """The turning disks of P[a] .. P[b] (its ends included: they fix the stretch)."""
        st = s.seq[a: b + 1]
        return st[st >= 0]

    def dirty(self, s, a: int, b: int, kind: int) -> bool:
        """Has a disk of the stretch moved since this kind of window last searched any of
        them (or was one never searched by it)?"""
        st = self._disks(s, a, b)
        return st.size == 0 or bool(self.mod[st].max() > self.seen[kind, st].min())

    def searched(self, s, w: _Window, kind: int, added: int, gained: bool) -> None:
        """Record the search of w (already spliced, ``added`` waypoints more when it
        ``gained``)."""
        self.count += 1
        st = self._disks(s, w.a, w.b + added)
        self.seen[kind, st] = self.count
        if gained:
            self.mod[st] = self.count


def _prepare(ctx, s, a: int, width: int, marks: _Marks,
             taken: np.ndarray | None = None) -> _Window | None:
    """The window from waypoint a (None when its stretch serves too many disks to list):
    the disks its segments serve or its waypoints turn at, minus those the unchanged path
    serves (own waypoint outside it, or served within a width beside it) and minus
    ``taken`` (the other window of a pair answers for them)."""
    m = s.m
    b = min(a + width + 1, m + 1)
    P = s.P
    marks.stamp += 1
    n = marks.served(ctx, P, a, b, True)
    if n > marks.out.size:
        return None
    # (the stretch's own waypoints always, even if numerically just outside their disk)
    cand = np.union1d(marks.out[:n], s.seq[a + 1: b]).astype(np.int64)
    pos = s.pos[cand]
    cand = cand[(pos < 0) | ((pos > a) & (pos < b))]
    marks.stamp += 1
    marks.served(ctx, P, max(0, a - width), a, False)
    marks.served(ctx, P, b, min(m + 1, b + width), False)
    own = cand[marks.mark[cand] != marks.stamp]
    if taken is not None and taken.size and own.size:
        own = own[~np.isin(own, taken)]
    w = _Window(a, b, own, polyline_length(P[a: b + 1]))
    if own.size:
        w.sub = Problem(ctx.ce[own], ctx.re[own], P[a].copy(), P[b].copy(), closed=False)
        # the window's search starts from the stretch as it is (its disks that are own)
        at = np.searchsorted(own, s.seq[a + 1: b])
        at = np.minimum(at, own.size - 1)
        w.start = at[own[at] == s.seq[a + 1: b]]
    return w


def _accept(ctx, s, w: _Window, result) -> tuple[float, int]:
    """Splice the window's new stretch into s when it is shorter and serves every disk the
    window answers for; returns (length gained, waypoints added: new - old)."""
    P = s.P
    if w.sub is None:
        new_wp = np.zeros((0, 2))
        new_seq = np.zeros(0, np.int64)
    else:
        wp, order = result
        new_wp = np.asarray(wp, float).reshape(-1, 2)
        new_seq = w.own[np.asarray(order, np.int64)]
    Q = np.vstack([P[w.a][None], new_wp, P[w.b][None]])
    new_len = polyline_length(Q)
    if (new_len < w.old_len - ctx.eps and np.unique(new_seq).size == new_seq.size
            and _all_served(Q, ctx.ce, ctx.re, w.own)):
        _splice(s, w.a, w.b, new_wp, new_seq)
        return w.old_len - new_len, new_seq.size - (w.b - w.a - 1)
    return 0.0, 0


class _LocalSolver:
    """Searches every window in this process."""

    def __init__(self, iterations: int, params):
        """Windows searched for ``iterations`` iterations with ``params``."""
        self.iterations = iterations
        self.params = params

    def solve(self, w: _Window):
        """(waypoints, order) of the window's open path (it has a sub-problem)."""
        assert w.sub is not None
        return _solve(w.sub, self.iterations, w.seed, self.params, w.start)

    def solve_pair(self, first: _Window, second: _Window) -> tuple:
        """Both windows' results (both have a sub-problem)."""
        return self.solve(first), self.solve(second)

    def close(self) -> None:
        """Nothing to release."""


def _solve(sub: Problem, iterations: int, seed: int, params, start: np.ndarray | None = None):
    """The route search on one window, from its own stretch's order ``start`` when given
    (``params.warm_start``; a Ctrl-C it caught is raised again: it is the outer search's)."""
    from ..core.stop import MaxIterations
    from .ils import search

    r = search(sub, MaxIterations(iterations), seed=seed, initial_order=start, params=params)
    if r.interrupted:
        raise KeyboardInterrupt
    return r.waypoints, r.order


def _serve(conn, iterations: int, params) -> None:
    """The worker process: solve the windows sent until None or EOF."""
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        c, r, a, b, seed, start = msg
        try:
            wp, order = _solve(Problem(c, r, a, b, closed=False), iterations, seed, params,
                               start)
            conn.send((np.asarray(wp, float), np.asarray(order, np.int64)))
        except Exception as e:  # the parent solves that window itself
            conn.send(repr(e))


class _ForkedSolver(_LocalSolver):
    """Searches the second window of each pair in a forked process, the first here."""

    def __init__(self, iterations: int, params):
        """Fork the worker (it inherits the compiled kernels)."""
        super().__init__(iterations, params)
        self.worker = Forked(_serve, (iterations, params))
        self.conn = self.worker.conn
        self.alive = True

    def solve_pair(self, first: _Window, second: _Window) -> tuple:
        """The second window in the worker while the first is searched here."""
        if not self.alive:
            return super().solve_pair(first, second)
        sub = second.sub
        assert sub is not None
        try:
            self.conn.send((np.asarray(sub.centers), np.asarray(sub.radii),
                            np.asarray(sub.start), np.asarray(sub.end), second.seed,
                            second.start))
        except (OSError, ValueError):
            self.alive = False
            return super().solve_pair(first, second)
        r1 = self.solve(first)
        try:
            r2 = self.conn.recv()
        except (EOFError, OSError):
            self.alive = False
            r2 = None
        if not isinstance(r2, tuple):
            r2 = self.solve(second)
        return r1, r2

    def close(self) -> None:
        """Stop the worker (at once if it does not stop by itself within 2 s)."""
        try:
            if self.alive:
                self.conn.send(None)
        except (OSError, ValueError):
            pass
        self.worker.end(grace=2.0)


def window_solver(iterations: int, params, workers: int = 1) -> _LocalSolver:
    """The window solver: a forked worker beside this process when ``workers`` >= 2 and
    :func:`fork_allowed`, else this process alone. The tours are the same either way."""
    if workers >= 2 and fork_allowed():
        try:
            return _ForkedSolver(iterations, params)
        except OSError:
            pass
    return _LocalSolver(iterations, params)


def window_pass(ctx, s, out_of_time: Callable[[], bool], solver: _LocalSolver,
                width: int = 40, offset: int = 0, first_seed: int = 0,
                warm: bool = True, stamps: _Stamps | None = None, kind: int = 0,
                skip: bool = False) -> tuple[float, int]:
    """One pass of windows over the tour in s (a ``_State`` of :mod:`.ils`), in place: two
    cursors, from ``offset`` and from the middle, their windows prepared in pairs; each
    window's search starts from its stretch when ``warm`` (and the window parameters say
    ``warm_start``), else from its own centre tour. ``stamps`` records each search as of
    ``kind``; with ``skip``, a cursor passes over the stretches unchanged since this kind
    searched them.

    Returns (length gained, windows solved); the k-th window solved is seeded
    ``first_seed + k``.
    """
    marks = _Marks(ctx.K)
    stride = max(1, width // 2)
    gained = 0.0
    count = 0
    a1 = offset
    # the second cursor only on tours long enough that two windows and their sides fit apart
    a2 = offset + s.m // 2 if s.m >= 8 * width + 4 else s.m + 1
    end1 = min(a2, s.m + 1)  # where the first cursor's part ends

    def clean(a: int) -> bool:
        return (skip and stamps is not None
                and not stamps.dirty(s, a, min(a + width + 1, s.m + 1), kind))

    while not out_of_time():
        while a1 + 2 <= min(end1, s.m) and clean(a1):
            a1 += stride
        while a2 + 2 <= s.m and clean(a2):
            a2 += stride
        act1 = a1 + 2 <= min(end1, s.m)
        act2 = a2 + 2 <= s.m
        if not (act1 or act2):
            break
        w1 = _prepare(ctx, s, a1, width, marks) if act1 else None
        # the second cursor's window only where it lies a width after the first one's
        go2 = act2 and (not act1 or a2 >= (w1.b if w1 is not None else a1 + width + 1) + width)
        w2 = None
        if go2 and (not act1 or not out_of_time()):
            w2 = _prepare(ctx, s, a2, width, marks, None if w1 is None else w1.own)
        pair = [w for w in (w1, w2) if w is not None and w.sub is not None]
        for w in pair:
            w.seed = first_seed + count
            count += 1
            if not warm:
                w.start = None
        if len(pair) == 2:
            found = solver.solve_pair(pair[0], pair[1])
        else:
            found = tuple(solver.solve(w) for w in pair)
        result = {id(w): f for w, f in zip(pair, found)}
        # the later stretch first: the earlier one's splice shifts it, not the reverse
        d1 = d2 = 0
        if w2 is not None:
            g, d2 = _accept(ctx, s, w2, result.get(id(w2)))
            gained += g
            if stamps is not None:
                stamps.searched(s, w2, kind, d2, g > 0)
        if w1 is not None:
            g, d1 = _accept(ctx, s, w1, result.get(id(w1)))
            gained += g
            if stamps is not None:
                stamps.searched(s, w1, kind, d1, g > 0)
        if act1:
            a1 = max(a1 + 1, (a1 + w1.b + d1) // 2) if w1 is not None else a1 + stride
            end1 += d1
        if go2 and w2 is not None:
            a2 = max(a2 + 1, (a2 + w2.b + d2) // 2) + d1
        elif go2 and not out_of_time():
            a2 += stride + d1  # (its stretch serves too many disks to list)
        else:
            a2 += d1
    return gained, count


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


def pass_kinds(width: int, warm: bool) -> list[tuple[int, bool]]:
    """The kinds of window pass, in the order :func:`window_search` takes them up: (width,
    from the stretch); without warm starts, the two widths only."""
    wide = max(width + 1, (3 * width) // 2)
    if not warm:
        return [(width, False), (wide, False)]
    return [(width, True), (width, False), (wide, True), (wide, False)]


def window_search(ctx, s, more: Callable[[], bool], seed: int, params,
                  width: int = 40, iterations: int = 50, workers: int = 1,
                  dirty_first: bool = False) -> tuple[float, int]:
    """Window passes (offsets alternating by half a width) while ``more()`` (asked once per
    window: an iteration of the outer search); returns (length gained, windows solved).

    Each window runs :func:`.ils.search` for ``iterations`` iterations (seeded per window, so
    an iteration budget gives the same tour every run, with ``workers`` 1 or 2). The kinds of
    pass (:func:`pass_kinds`): windows from their stretch, from their own centre tour, both
    also 1.5 widths wide; a converged kind is a local optimum of its own, the others still
    find gains there. With ``dirty_first`` (:func:`_changed_first`) passes over the stretches
    changed since their kind last searched them come first; otherwise (:func:`_in_turn`) a
    pass (from the second of a kind on) that gains nothing hands over to the next kind. The
    search ends when every kind in a row has gained nothing, or with ``more()``."""
    stopped = [False]

    def out_of_time() -> bool:
        stopped[0] = stopped[0] or not more()
        return stopped[0]

    kinds = pass_kinds(width, bool(params.warm_start))
    stamps = _Stamps(ctx.K, len(kinds))
    solver = window_solver(iterations, params, workers)
    counts = [0]

    def run(kind: int, k: int, skip: bool) -> tuple[float, int]:
        """The k-th pass of this kind (its offset alternates; clean stretches skipped when
        ``skip``): (length gained, windows solved)."""
        w, warm = kinds[kind]
        g, n = window_pass(ctx, s, out_of_time, solver, w, (k % 2) * (w // 2),
                           seed + counts[0] + 1, warm, stamps, kind, skip)
        counts[0] += n
        return g, n

    try:
        if dirty_first:
            total = _changed_first(kinds, run, out_of_time, s.length)
        else:
            total = _in_turn(kinds, run, out_of_time, s.length)
    finally:
        solver.close()
    return total, counts[0]


_Run = Callable[[int, int, bool], tuple[float, int]]


def _in_turn(kinds: list[tuple[int, bool]], run: _Run, out_of_time: Callable[[], bool],
             length: Callable[[], float]) -> float:
    """Whole passes, a kind at a time: a fruitless pass (from the second of its kind on)
    hands over to the next kind; ends when every kind in a row gained nothing."""
    total = 0.0
    kind = k = idle = 0
    kind_gain = 0.0
    while not out_of_time():
        g, _ = run(kind, k, False)
        total += g
        k += 1
        kind_gain += g
        tol = 1e-9 * max(1.0, length())
        if g <= tol and k >= 2:
            idle = idle + 1 if kind_gain <= tol else 0
            if idle >= len(kinds):
                break
            kind = (kind + 1) % len(kinds)
            k = 0
            kind_gain = 0.0
    return total


def _changed_first(kinds: list[tuple[int, bool]], run: _Run, out_of_time: Callable[[], bool],
                   length: Callable[[], float]) -> float:
    """Passes over the changed stretches only, of the warm kinds (their windows start from
    the stretch): each untried kind once, then the one whose last pass gained most per
    window (measured on 16k disks: better than per unit of work, a wide window costing 1.8
    narrow ones); once no such pass gains, one whole pass of the next kind and offset in
    turn (any kind, every stretch: a converged stretch still yields now and then), then the
    changed ones again. Ends when two whole passes of every kind in a row gained nothing."""
    total = 0.0
    warm = [i for i, (_, wm) in enumerate(kinds) if wm]
    rate = {i: float("inf") for i in warm}   # untried: first
    done = {i: 0 for i in warm}   # skipping passes made of each warm kind (their offsets)
    turn = idle = 0
    while not out_of_time():
        tol = 1e-9 * max(1.0, length())
        live = [i for i in warm if rate[i] > 0.0]
        if live:
            i = max(live, key=lambda j: (rate[j], -j))
            g, n = run(i, done[i], True)
            done[i] += 1
            rate[i] = g / max(1, n) if g > tol else 0.0
        else:
            i = (turn // 2) % len(kinds)
            g, _ = run(i, turn % 2, False)
            turn += 1
            idle = 0 if g > tol else idle + 1
            if idle >= 2 * len(kinds):
                break
        total += g
        if g > tol:
            # the stretches this pass changed are dirty for every kind: they look again
            for j in warm:
                if rate[j] == 0.0:
                    rate[j] = 1e-300
    return total
