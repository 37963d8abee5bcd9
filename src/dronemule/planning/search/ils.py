"""Iterated local search with ruin-and-recreate on the turning sequence (the ``best`` planner).

Outline
-------
1. Preprocess: drop the disks served at start/end and the disks that contain another disk.
   Large, heavily overlapping instances (gate: more than ``reduce_min_disks`` essential disks
   whose centres lie on average in >= ``reduce_min_overlap`` other disks) are instead reduced
   to proxy disks (:mod:`.reduce`, several proxy radius ratios within ``reduce_share`` of the
   time; under a time limit with ``workers`` >= 2 a forked helper builds every other one);
   each reduced start tour serves every original disk, is unfolded onto the original
   disks and polished there, and the shortest is the start of step 3 (step 2 is skipped).
   Dense ones (centres in >= ``sweep_min_overlap`` other disks) start from a sweep instead
   (:mod:`.sweep`).
2. Start: a TSP tour of the disk centres (Hilbert curve, then the 2-opt + Or-opt of the TSP
   backend, :func:`..ordering.improve_order`), points moved to the
   exact reflection points (Gauss-Seidel), non-turning waypoints dropped, missed disks
   inserted; and, if given, the caller's ``initial_order`` with its exact points. Beside it,
   orbiting starts (:func:`.construct.ring_order`: 1 to ``ring_starts`` concentric layers,
   each by angle), improved alike within ``ring_share`` of the time left; the shortest of
   all starts goes on.
3. Iterate: a pool of ``population`` trajectories (the first from step 2, the others from
   random-order cheapest insertion) advanced in turn. One iteration ruins part of the
   turning sequence (a string, a spatial cluster, random waypoints, or a random 2-opt),
   recreates it by cheapest insertion at exact reflection points, then runs local search
   (2-opt and Or-opt on the current points, single-waypoint relocation at reflection points,
   Gauss-Seidel point re-optimisation, removal of redundant waypoints); moves keep every disk
   served except in a share ``free_ls_prob`` of iterations (repaired afterwards). In a share
   ``xover_prob`` of the iterations (pool of two or more) the ruin is replaced by a
   recombination (:mod:`.crossover`): a block of another trajectory's best tour is
   transplanted into this one, then repaired and improved alike. Each
   trajectory uses late-acceptance hill climbing; a stalled trailing trajectory is replaced
   by a fresh construction, a stalled leading one restarts from its best with large kicks.
   Above ``window_above`` essential disks, and after a sweep, step 3 is replaced by window
   re-optimisation (:mod:`.windows`, each window searched from its own stretch: an iteration
   there is O(tour), a window O(window)); with
   ``workers`` >= 2 a forked worker searches every other window (the same tour). Below the
   windows and under a time limit, a twin pool in a forked process runs step 3 from the same
   start on its own random stream; the shorter of the two tours goes on (iteration budgets
   stay one stream, so they stay reproducible).
4. Finish: exact point re-solve of the best sequence, strict feasibility check of all disks.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.geometry import COVER_TOL, SEARCH_TOL, path_length, polyline_length, reflection_point
from ..core.problem import Problem
from ..core.spatial import disk_grid
from ..core.stop import StoppingCriterion
from ..flight.ordering import improve_order, path_length_of_order
from ..flight.points_exact import solve_points
from . import crossover as xo
from . import localsearch as ls
from .construct import essential_disks, hilbert_order, knn_lists, ring_order
from .coverage import uncovered_disks
from .forking import Forked, fork_allowed
from .reduce import Reduction, overlap_degree, reduce_disks, unfold
from .sweep import best_sweep, turning_only
from .windows import window_search


@dataclass(frozen=True)
class SearchParams:
    """Tuning knobs of :func:`search` (defaults chosen on the development instances)."""

    neighbours: int = 12          # k of the nearest-neighbour lists (2-opt, Or-opt, insertion)
    full_insertion_max: int = 400  # scan every segment for an insertion up to this many waypoints
    max_ruin: int = 12            # largest number of waypoints removed by one perturbation
    ruin_fraction: float = 0.25   # ... and at most this fraction of the waypoints
    lahc_length: int = 100        # late-acceptance history length
    population: int = 4           # trajectories run side by side (stalled trailing ones restart)
    population_max_disks: int = 3000  # ... only one above this many essential disks
    restart_after: int = 75       # iterations without a new best before a kicked restart
    kick_steps: int = 3           # ... made of this many large ruin-and-recreate steps
    kick_fraction: float = 0.3    # ... each removing up to this fraction of the waypoints
    sweeps: int = 60              # Gauss-Seidel sweeps per point re-optimisation
    local_sweeps: int = 20        # sweeps after one insertion
    ls_rounds: int = 4            # local-search rounds per iteration
    drop_max: int = 3000          # exact redundancy test only up to this many waypoints
    final_sweeps: int = 2000      # sweeps of the final point re-optimisation
    full_moves_max: int = 150     # 2-opt / Or-opt try all position pairs up to this many waypoints
    dlb_above: int = 300          # don't-look bits in the local search above this many waypoints
    # share of iterations whose local search may drop disks (repaired after)
    free_ls_prob: float = 0.25
    safe_moves: bool = True       # local-search moves must keep every disk served
    point_tol: float = 1e-6       # Gauss-Seidel stops when no point moves more (x scale)
    reduce: bool = True           # search a proxy reduction first (:mod:`.reduce`) when gated:
    reduce_min_disks: int = 2000  # ... more essential disks than this and centres in, on average,
    reduce_min_overlap: float = 1.0  # ... at least this many other disks
    reduce_ratio: float = 0.7     # a proxy keeps >= this fraction of its smallest member radius
    reduce_share: float = 0.7     # share of the time left for the reduced starts ...
    reduce_starts: int = 24       # ... at most this many (proxy radius ratios differ; when
    window_reduce_starts: int = 8  # ... windows follow, at most this many: they gain more)
    xover_prob: float = 0.3       # share of pool iterations that recombine two members
    xover_min: float = 0.1        # ... (:mod:`.crossover`): the donor's block is this ...
    xover_max: float = 0.5        # ... to this fraction of its waypoints
    sweep: bool = True            # on dense instances start from a sweep instead (:mod:`.sweep`):
    sweep_min_overlap: float = 4.0  # ... gated ones whose centres lie in >= this many other disks
    window_width: int = 60        # ... then improve it stretch by stretch (:mod:`.windows`) of
    window_iterations: int = 40   # ... this many waypoints, each searched for this many iterations
    window_population: int = 4    # ... by a pool of this many trajectories
    window_above: int = 6000      # windows instead of whole-tour iterations above this many disks
    window_dirty_first: bool = True  # ... first only the stretches changed since last searched
    # processes the search may use: a window pair's second window goes to a forked worker
    # (the same tour as with one); under a time limit, below the windows, a twin pool runs
    # from the same start on its own random stream and the shorter tour is kept
    workers: int = 2
    full_improve_max: int = 20000  # the start tour's full local search up to this many disks
    # starts that orbit (:func:`.construct.ring_order`, 1 to this many rings) beside the centre
    # tour, the shortest after its local search kept, within this share of the time left
    ring_starts: int = 8
    ring_share: float = 0.1
    # pool diversity (distance = share of a tour's edges between turning disks the other lacks)
    xover_distance: bool = False  # pick the crossover donor with probability ~ its distance
    diverse_min: float = 0.0      # a trailing member closer than this to the best restarts ...
    diverse_every: int = 50       # ... (checked every this many of its iterations) ...
    elite_restart: bool = False   # ... and a stalled trailing one, from the best, kicked
    # the caller's order replaces the centre tour as the start (a window's own stretch), with
    # neither its exact-points incumbent nor a second start
    warm_start: bool = False

    def for_window(self) -> SearchParams:
        """The knobs of one window's search (:mod:`.windows`): a short open path under an
        iteration budget, so its own pool, no reduction, no orbiting starts, no diversity
        machinery, and never windowed itself."""
        return dataclasses.replace(self, reduce=False, population=self.window_population,
                                   xover_distance=False, diverse_min=0.0, elite_restart=False,
                                   ring_starts=0, window_above=2**62, warm_start=True,
                                   dlb_above=0)


@dataclass(frozen=True)
class SearchResult:
    """What :func:`search` found: waypoints, the disk of each, length, effort and history."""

    waypoints: np.ndarray
    order: np.ndarray
    length: float
    iterations: int
    seconds: float
    history: list = field(default_factory=list)
    interrupted: bool = False


class _State:
    """A solution in the fixed-capacity array layout of :mod:`localsearch`."""

    __slots__ = ("P", "seq", "pos", "act", "m", "route")

    def __init__(self, cap: int, k: int, start: np.ndarray, end: np.ndarray):
        """An empty path start -> end with room for ``cap`` waypoints over ``k`` disks."""
        self.P = np.zeros((cap + 2, 2))
        self.seq = np.full(cap + 2, -1, np.int64)
        self.pos = np.full(max(k, 1), -1, np.int64)
        self.act = np.ones(max(k, 1) + 1, np.int64)  # touch times; the last slot is the clock
        self.m = 0
        self.P[0] = start
        self.P[1] = end
        # the same arrays as the kernels take them (the arrays are only ever written into)
        self.route = ls.Route(self.P, self.seq, self.pos, self.act)

    def copy_from(self, o: _State) -> None:
        """Make self a copy of o (in place: the route's arrays stay the same objects)."""
        m = o.m
        self.P[: m + 2] = o.P[: m + 2]
        self.seq[: m + 2] = o.seq[: m + 2]
        self.pos[:] = o.pos
        self.act[:] = o.act
        self.m = m

    def length(self) -> float:
        """Length of the path start -> waypoints -> end."""
        return float(path_length(self.P, self.m))


def tour_edges(s: _State) -> np.ndarray:
    """The undirected edges between consecutive turning disks of s (start and end included),
    as sorted integer keys: the pool's measure of how much two tours share."""
    K = s.pos.shape[0]
    seq = s.seq[: s.m + 2].copy()
    seq[0] = K
    seq[s.m + 1] = K + 1
    a, b = seq[:-1], seq[1:]
    return np.unique(np.minimum(a, b) * (K + 2) + np.maximum(a, b))


def tour_distance(ea: np.ndarray, eb: np.ndarray) -> float:
    """1 - shared edges / edges of the longer: 0 for the same tour, 1 for disjoint ones."""
    n = max(ea.size, eb.size, 1)
    return 1.0 - np.intersect1d(ea, eb, assume_unique=True).size / n


class _Member:
    """One trajectory of the pool: current solution, its late-acceptance list, its best."""

    def __init__(self, st: _State, length: float, params: SearchParams):
        """A trajectory starting (and best) at st, its history filled with its length."""
        k = st.pos.shape[0]
        self.cur = st
        self.cur_len = length
        self.best = _State(st.P.shape[0] - 2, k, st.P[0], st.P[st.m + 1])
        self.best.copy_from(st)
        self.best_len = length
        self.lahc = np.full(max(1, params.lahc_length), length)
        self.iters = 0
        self.last_imp = 0


class _Ctx:
    """The instance as the kernels see it (essential disks, grid, tolerances, knobs)."""

    def __init__(self, problem: Problem, params: SearchParams):
        """Preprocess ``problem`` once for all the kernel calls of one search."""
        self.params = params
        self.start = np.asarray(problem.start, float)
        self.end = np.asarray(problem.end, float)
        self.all_c = np.ascontiguousarray(problem.centers, float).reshape(-1, 2)
        self.all_r = np.ascontiguousarray(problem.radii, float)
        self.E = essential_disks(self.all_c, self.all_r, self.start, self.end)
        self.ce = np.ascontiguousarray(self.all_c[self.E])
        self.re = np.ascontiguousarray(self.all_r[self.E])
        self.K = int(self.E.size)
        self.grid = disk_grid(self.ce, self.re)
        self.knn = knn_lists(self.ce, params.neighbours) if self.K else np.zeros((0, 0), np.int64)
        self.flags = np.zeros(self.K + 2, np.bool_)
        pts = np.vstack([self.ce, self.start[None], self.end[None]]) if self.K \
            else np.vstack([self.start, self.end])
        scale = float(np.ptp(pts, axis=0).max()) if pts.shape[0] > 1 else 1.0
        self.scale = max(scale, float(self.re.max()) if self.K else 0.0, 1e-12)
        self.tol = params.point_tol * self.scale
        self.eps = 1e-10 * self.scale
        g = self.grid
        self.dk = ls.Disks(self.ce, self.re, self.knn, float(self.eps), float(self.tol))
        self.cov = ls.Cover(float(g.x0), float(g.y0), float(g.cs), int(g.nx), int(g.ny), g.start,
                            g.items, np.zeros(max(self.K, 1), np.int64), np.zeros(1, np.int64))
        self.prm = ls.Params(int(params.full_insertion_max), int(params.full_moves_max),
                             int(params.sweeps), int(params.local_sweeps), int(params.ls_rounds),
                             int(params.drop_max))

    def repair(self, s: _State, order_mode: int = 0) -> bool:
        """Insert the disks s misses (up to 50 rounds); True when s then serves every disk."""
        s.act[:] = 1
        s.m, ok = ls.repair(s.route, s.m, self.dk, self.cov, self.prm, order_mode, 50)
        return bool(ok)

    def improve(self, s: _State, rounds: int, order_mode: int = 0, safe: bool | None = None,
                dlb: bool | None = None) -> bool:
        """Local search on s (at most ``rounds`` rounds); True when s ends feasible."""
        p = self.params
        safe = p.safe_moves if safe is None else safe
        dlb = s.m > p.dlb_above if dlb is None else dlb
        s.act[:] = 1
        s.m, ok = ls.improve(s.route, s.m, self.dk, self.cov, self.prm, order_mode, rounds,
                             bool(safe), bool(dlb))
        return bool(ok)

    def initial_improve(self, s: _State, rounds: int = 8) -> None:
        """Free local search (moves may drop disks, the repair puts them back), then strict
        (at most ``rounds`` rounds each)."""
        t = _State(s.P.shape[0] - 2, self.K, self.start, self.end)
        t.copy_from(s)
        # (a warm start is a good tour already: the free pass only when it shortens it)
        if (self.improve(t, rounds, safe=False, dlb=False) and self.feasible(t)
                and (not self.params.warm_start or t.length() < s.length())):
            s.copy_from(t)
        self.improve(s, rounds, dlb=False)

    def start_from(self, s: _State, order_ess: np.ndarray, rounds: int) -> None:
        """s becomes a start tour: the path through ``order_ess`` at reflection points,
        missed disks inserted, then ``rounds`` rounds of :meth:`initial_improve` (none: 0)."""
        s.m = 0
        self.load_order(s, order_ess, self.params.sweeps * 4)
        self.repair(s)
        if rounds:
            self.initial_improve(s, rounds)

    def step(self, s: _State, seed: int, mode: int, strength: int, order_mode: int,
             safe: bool | None = None) -> tuple[bool, float]:
        """One ruin-and-recreate iteration on s; returns (feasible, length)."""
        p = self.params
        safe = p.safe_moves if safe is None else safe
        m, ok, L = ls.step(s.route, s.m, self.dk, self.cov, self.prm, self.flags, seed, mode,
                           strength, order_mode, bool(safe), bool(s.m > p.dlb_above))
        s.m = int(m)
        return bool(ok), float(L)

    def recombine(self, s: _State, donor: _State, seed: int, order_mode: int,
                  safe: bool) -> tuple[bool, float]:
        """s becomes its child with donor (:func:`.crossover.recombine`), repaired and
        improved; returns (feasible, length)."""
        p = self.params
        m, ok, L = xo.recombine(donor.P, donor.seq, donor.m, s.route, s.m, self.dk, self.cov,
                                self.prm, seed, float(p.xover_min), float(p.xover_max),
                                order_mode, bool(safe), bool(s.m > p.dlb_above))
        s.m = int(m)
        return bool(ok), float(L)

    def feasible(self, s: _State) -> bool:
        """Does s serve every essential disk (grid test, the search's tolerance)?"""
        return ls.uncovered(s.P, s.m, self.dk, self.cov).size == 0

    def load_order(self, s: _State, order_ess: np.ndarray, sweeps: int) -> None:
        """Make s the path through the disks order_ess at their reflection points."""
        m = int(order_ess.size)
        s.m = m
        s.P[0] = self.start
        s.P[1: m + 1] = self.ce[order_ess]
        s.P[m + 1] = self.end
        s.seq[1: m + 1] = order_ess
        s.seq[0] = -1
        s.seq[m + 1] = -1
        ls.set_pos(s.seq, m, s.pos)
        ls.reopt(s.route, m, self.dk, 1, m, self.tol, sweeps, False)
        s.m = int(ls.drop_collinear(s.route, s.m, self.dk))


def _random_construct(ctx: _Ctx, s: _State) -> None:
    """Cheapest insertion of the disks in random order from the empty path, then local search."""
    s.m = 0
    s.P[0] = ctx.start
    s.P[1] = ctx.end
    s.seq[:] = -1
    s.pos[:] = -1
    ctx.repair(s, 0)
    ctx.initial_improve(s)


def _centre_tour(ctx: _Ctx) -> np.ndarray:
    """Order of the essential disks: the Hilbert curve, then the TSP backend's 2-opt/Or-opt
    (:func:`..ordering.improve_order`) on the centres."""
    order = hilbert_order(ctx.ce)
    # the Hilbert order is a cycle: rotate it to start next to the depot
    if ctx.K > 2:
        k0 = int(np.argmin(np.hypot(*(ctx.ce[order] - ctx.start).T)))
        rot = np.concatenate([order[k0:], order[:k0]])
        if (path_length_of_order(ctx.ce, rot, ctx.start, ctx.end)
                < path_length_of_order(ctx.ce, order, ctx.start, ctx.end)):
            order = rot
    return improve_order(ctx.ce, ctx.start, ctx.end, order).astype(np.int64)


def _essential_order(ctx: _Ctx, order: Sequence[int] | np.ndarray) -> np.ndarray:
    """The essential disks of ``order`` (indices of the problem's disks), in essential
    indices, each at its first occurrence."""
    inv = np.full(ctx.all_c.shape[0], -1, np.int64)
    inv[ctx.E] = np.arange(ctx.K)
    oe = inv[np.asarray(order, np.int64)]
    oe = oe[oe >= 0]
    _, first = np.unique(oe, return_index=True)
    return oe[np.sort(first)]


def _exact_polish(ctx: _Ctx, s: _State, sweeps: int) -> None:
    """Re-optimise all points of s: Gauss-Seidel to convergence, and the exact SOCP if available.

    Converged points may leave a crossed disk, so each candidate is repaired and locally
    improved; s is replaced only by a shorter candidate that serves every disk.
    """
    if s.m == 0:
        return
    cap = s.P.shape[0] - 2
    cands = []
    t = _State(cap, ctx.K, ctx.start, ctx.end)
    t.copy_from(s)
    ls.reopt(t.route, t.m, ctx.dk, 1, t.m, 1e-13 * ctx.scale, sweeps, False)
    cands.append(t)
    pts = _solved_points(ctx, t)
    if pts is not None:
        u = _State(cap, ctx.K, ctx.start, ctx.end)
        u.copy_from(t)
        u.P[1: u.m + 1] = pts
        if u.length() < t.length():
            cands.append(u)
    for t in cands:
        if not ctx.feasible(t):
            if not ctx.repair(t):
                continue
            ctx.improve(t, 2)
        if t.length() < s.length() - ctx.eps and ctx.feasible(t):
            s.copy_from(t)


def _solved_points(ctx: _Ctx, s: _State) -> np.ndarray | None:
    """The exact points of s's sequence from its current points (None if the solve fails)."""
    seq = s.seq[1: s.m + 1]
    try:
        pts, _ = solve_points(ctx.start, ctx.end, ctx.ce[seq], ctx.re[seq],
                              x0=s.P[1: s.m + 1].copy())
    except Exception:
        return None
    pts = np.asarray(pts, float).reshape(-1, 2)
    if pts.shape != (s.m, 2) or not np.all(np.isfinite(pts)):
        return None
    return pts


def _points_polish(ctx: _Ctx, s: _State) -> None:
    """The exact points of s's sequence (one SOCP-equivalent solve), kept only when shorter
    and serving every disk: the light polish of a very long tour (no repair, no moves)."""
    pts = _solved_points(ctx, s)
    if pts is None:
        return
    t = _State(s.P.shape[0] - 2, ctx.K, ctx.start, ctx.end)
    t.copy_from(s)
    t.P[1: t.m + 1] = pts
    if t.length() < s.length() - ctx.eps and ctx.feasible(t):
        s.copy_from(t)


#: more missed disks than this at the final check: fly over every centre instead of
#: inserting them (``solve`` then keeps the shorter ``exact``)
_FINALISE_MAX_MISSES = 1000


def _finalise(problem: Problem, ctx: _Ctx, waypoints: np.ndarray,
              order: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pull waypoints into their disks, verify every disk, repair if needed."""
    c = ctx.all_c
    r = ctx.all_r
    w = np.array(waypoints, dtype=float).reshape(-1, 2)
    o = np.asarray(order, dtype=np.int64).reshape(-1)
    for _ in range(100):
        if w.shape[0]:
            v = w - c[o]
            nv = np.hypot(v[:, 0], v[:, 1])
            out = nv > r[o]
            if out.any():
                f = np.where(nv[out] > 0, r[o][out] / np.where(nv[out] > 0, nv[out], 1.0), 0.0)
                w[out] = c[o][out] + v[out] * (f * (1 - 1e-12))[:, None]
        path = np.vstack([problem.start[None], w, problem.end[None]])
        miss = uncovered_disks(path, c, r)
        if miss.size == 0:
            return w, o
        if miss.size > _FINALISE_MAX_MISSES:
            break  # (an interrupted start: inserting them one by one would be quadratic)
        # insert each missed disk at its best segment (exact reflection point, slightly inside)
        for d in miss:
            path = np.vstack([problem.start[None], w, problem.end[None]])
            best: tuple[float, int, tuple[float, float] | None] = (math.inf, 0, None)
            for j in range(path.shape[0] - 1):
                x, y = reflection_point(path[j, 0], path[j, 1], path[j + 1, 0], path[j + 1, 1],
                                        c[d, 0], c[d, 1], r[d] * (1 - COVER_TOL))
                cost = (math.hypot(x - path[j, 0], y - path[j, 1])
                        + math.hypot(path[j + 1, 0] - x, path[j + 1, 1] - y))
                cost -= math.hypot(*(path[j + 1] - path[j]))
                if cost < best[0]:
                    best = (cost, j, (x, y))
            j = best[1]
            w = np.insert(w, j, np.asarray(best[2]), axis=0)
            o = np.insert(o, j, d)
    # last resort: fly over every centre (always feasible)
    o = np.arange(c.shape[0], dtype=np.int64)
    return c.copy(), o


def search(problem: Problem, stop: StoppingCriterion, seed: int = 0,
           initial_order: Sequence[int] | np.ndarray | None = None,
           progress: Callable[[float, float, int], None] | None = None,
           params: SearchParams = SearchParams()) -> SearchResult:
    """Shortest path start -> ... -> end that comes within radii[n] of every centre n.

    Anytime: runs until ``stop(best_length)`` says so (the clock of a time-based criterion is
    started here, so setup counts), Ctrl-C returns the best so far with ``interrupted=True``.
    """
    t0 = time.perf_counter()
    stop.start()
    history: list = []
    interrupted = False
    it = 0
    ctx = _Ctx(problem, params)
    K = ctx.K
    rng = np.random.RandomState(seed)
    ls.seed_rng(int(rng.randint(0, 2**31 - 1)))
    best = _State(K, K, ctx.start, ctx.end)
    cand = _State(K, K, ctx.start, ctx.end)
    init_wp = None  # (waypoints, original order, length) of the caller's order
    # the gate of :func:`.reduce.gate`, with the overlap degree kept for the sweep's gate
    big = bool(params.reduce and ctx.K > params.reduce_min_disks)
    overlap = overlap_degree(ctx.ce, ctx.re) if big else 0.0
    gated = big and overlap >= params.reduce_min_overlap
    dense = gated and params.sweep and overlap >= params.sweep_min_overlap
    reduced = swept = False
    long_tour = K > params.window_above  # windows instead of whole-tour iterations
    polish = True
    fallback = None  # a reduced tour not loaded (it serves every disk all the same)
    try:
        # (when reduced, the caller's order is not re-solved here: ``solve`` keeps ``exact``
        # whenever it is shorter, and the set-up time goes to the reduced starts instead)
        warm = None  # the start order in essential indices (``warm_start``)
        if not gated and initial_order is not None and len(initial_order):
            if params.warm_start:
                warm = _essential_order(ctx, initial_order)
            else:
                init_wp = _initial_from_order(problem, ctx, initial_order)
        if dense:
            reduced = swept = _sweep_start(ctx, best, stop, params, t0, progress)
            it += 1
            if reduced:
                history.append((time.perf_counter() - t0, best.length()))
        if gated and not reduced:
            n_it, interrupted, reduced, fallback = _reduced_starts(problem, ctx, best, stop,
                                                                   seed, params)
            it += n_it
            if reduced:
                history.append((time.perf_counter() - t0, best.length()))
            if interrupted:
                raise KeyboardInterrupt
        if K > 0 and not reduced:
            t_start = time.perf_counter()
            # (a round of the whole-tour local search costs O(tour): on very long tours only
            # when the time left holds a few rounds; the windows improve it anyway)
            rounds = _rounds_left(stop, K, params)
            ctx.start_from(best, warm if warm is not None and warm.size else _centre_tour(ctx),
                           rounds)
            if not long_tour:
                _ring_starts(ctx, best, stop, params, rounds, time.perf_counter() - t_start)
            if init_wp is not None:
                # the same order in essential indices, as a second start
                oe = _essential_order(ctx, init_wp[1])
                alt = _State(K, K, ctx.start, ctx.end)
                if oe.size:
                    ctx.start_from(alt, oe, _rounds_left(stop, K, params))
                    if ctx.feasible(alt) and alt.length() < best.length():
                        best.copy_from(alt)
            if not ctx.feasible(best):
                ctx.repair(best)
        best_len = best.length() if K else float(np.hypot(*(ctx.end - ctx.start)))
        history.append((time.perf_counter() - t0, best_len))
        npop = params.population if 0 < K <= params.population_max_disks else 1
        pop: list[_Member] = []
        last_prog = time.perf_counter()
        if K > 0:
            lead = _State(K, K, ctx.start, ctx.end)
            lead.copy_from(best)
            pop.append(_Member(lead, best_len, params))
        t_left = stop.remaining()
        # time kept for the final polish (it grows with the number of disks)
        reserve = min(0.05 * t_left, 0.01 * t_left + 1e-4 * K) if math.isfinite(t_left) else 0.0
        if reduced and math.isfinite(t_left):
            # the polish on the original disks pays after a reduction (members are larger
            # than their proxies): keep its full time
            reserve = min(t_left, 0.01 * t_left + _POLISH_S * K)
        windowed = swept or long_tour
        if windowed and math.isfinite(t_left):
            # the light polish and the final checks of a long tour scale with all the disks
            reserve = min(t_left, 0.01 * t_left + _TAIL_S * ctx.all_r.size)
        if windowed:
            # a sweep of a dense instance, or a very long tour: improve it stretch by stretch
            # (one iteration of the outer search per stretch), not by whole-tour iterations
            # (O(tour) each)
            def more() -> bool:
                nonlocal last_prog
                if progress is not None and time.perf_counter() - last_prog >= 1.0:
                    last_prog = time.perf_counter()
                    progress(last_prog - t0, best.length(), it + n_done[0])
                n_done[0] += 1
                return not stop(best_len) and not (reserve and stop.remaining() < reserve)

            n_done = [0]

            gained, n_win = window_search(ctx, best, more, seed, params.for_window(),
                                          params.window_width, params.window_iterations,
                                          params.workers, params.window_dirty_first)
            polish = gained > 0.0 or not swept  # (a sweep's points are exact already)
            it += n_win
            best_len = best.length()
            history.append((time.perf_counter() - t0, best_len))
        def reseed(parent: int) -> None:
            """The twin's own random stream, no progress lines from it, and its stop once
            the parent process is gone (killed: nobody waits for its tour)."""
            nonlocal rng, progress, stop
            rng = np.random.RandomState((seed * 1_000_003 + 7_777_777) % 2**31)
            ls.seed_rng(int(rng.randint(0, 2**31 - 1)))
            progress = None
            stop = _OrphanStop(stop, parent)

        def pool_loop() -> None:
            """Step 3 on the pool until the stopping criterion (or the reserve) says so."""
            nonlocal it, best_len, last_prog
            mb: _Member
            while (K > 0 and not windowed and not stop(best_len)
                   and not (reserve and stop.remaining() < reserve)):
                if len(pop) < npop:
                    # another trajectory from a random-insertion construction (an iteration)
                    it += 1
                    st = _State(K, K, ctx.start, ctx.end)
                    _random_construct(ctx, st)
                    L = st.length()
                    pop.append(_Member(st, L, params))
                    if L < best_len - ctx.eps:
                        best.copy_from(st)
                        best_len = L
                        history.append((time.perf_counter() - t0, best_len))
                    continue
                it += 1
                mb = pop[it % len(pop)]
                mb.iters += 1
                cand.copy_from(mb.cur)
                m = cand.m
                strength = max(1, min(params.max_ruin, int(params.ruin_fraction * m) + 1))
                mode = int(rng.randint(0, 4))
                order_mode = int(rng.randint(0, 2))
                safe = bool(rng.random_sample() >= params.free_ls_prob)
                if (params.xover_prob > 0 and len(pop) >= 2
                        and rng.random_sample() < params.xover_prob):
                    # recombination: a block of another member's best inside this one
                    donor = _donor(pop, mb, rng, params)
                else:
                    donor = None
                if donor is not None:
                    ok, L = ctx.recombine(cand, donor.best, int(rng.randint(0, 2**31 - 1)),
                                          order_mode, safe and params.safe_moves)
                else:
                    ok, L = ctx.step(cand, int(rng.randint(0, 2**31 - 1)), mode, strength,
                                     order_mode, safe and params.safe_moves)
                if ok:
                    v = mb.iters % mb.lahc.size
                    if L < mb.cur_len - ctx.eps or L <= mb.lahc[v]:
                        mb.cur.copy_from(cand)
                        mb.cur_len = L
                    if mb.cur_len < mb.lahc[v]:
                        mb.lahc[v] = mb.cur_len
                    if L < mb.best_len - ctx.eps:
                        mb.best_len = L
                        mb.best.copy_from(cand)
                        mb.last_imp = mb.iters
                    if L < best_len - ctx.eps:
                        best.copy_from(cand)
                        best_len = L
                        history.append((time.perf_counter() - t0, best_len))
                if mb.iters - mb.last_imp > params.restart_after:
                    if mb.best_len <= best_len + ctx.eps or len(pop) == 1:
                        # the leading trajectory stalled: kick its best hard
                        mb.cur.copy_from(mb.best)
                        mb.cur_len = mb.best_len
                        kick = max(2, int(params.kick_fraction * mb.cur.m) + 1)
                        for _ in range(params.kick_steps):
                            cand.copy_from(mb.cur)
                            ok, L = ctx.step(cand, int(rng.randint(0, 2**31 - 1)),
                                             int(rng.randint(0, 3)), kick, int(rng.randint(0, 2)))
                            if ok:
                                mb.cur.copy_from(cand)
                                mb.cur_len = L
                                if L < best_len - ctx.eps:
                                    best.copy_from(cand)
                                    best_len = L
                                    mb.best.copy_from(cand)
                                    mb.best_len = L
                                    history.append((time.perf_counter() - t0, best_len))
                        mb.lahc[:] = mb.cur_len
                        mb.last_imp = mb.iters
                    elif params.elite_restart:
                        # a trailing trajectory stalled: restart it from the best, kicked
                        _restart_from(ctx, mb, best, cand, rng, params)
                    else:
                        # a trailing trajectory stalled: replace it by a fresh construction
                        pop.remove(mb)
                elif (params.diverse_min > 0 and len(pop) > 1
                      and mb.iters % max(1, params.diverse_every) == 0
                      and mb.best_len > best_len + ctx.eps
                      and tour_distance(tour_edges(mb.cur), tour_edges(best)) < params.diverse_min):
                    # the pool collapses onto the best tour: this member starts over from it, kicked
                    _restart_from(ctx, mb, best, cand, rng, params)
                if progress is not None and time.perf_counter() - last_prog >= 1.0:
                    last_prog = time.perf_counter()
                    progress(last_prog - t0, best_len, it)

        twin = None
        if not windowed and K > 0 and _twin_allowed(stop, K, params):
            # a second pool in a forked process, on its own random stream, from the same
            # start: the shorter of the two tours is kept
            parent = os.getpid()
            twin = _Twin(lambda conn: _twin_run(pool_loop, reseed,
                                                lambda: (best, best_len, it), parent, conn))
        try:
            pool_loop()
        except BaseException:
            if twin is not None:
                twin.stop()
            raise
        if twin is not None:
            got = twin.result(reserve)
            if got is not None:
                it += got[3]
                if _adopt(ctx, best, got) < best_len - ctx.eps:
                    best_len = best.length()
                    history.append((time.perf_counter() - t0, best_len))
    except KeyboardInterrupt:
        interrupted = True
    try:
        if K > 0 and best.m > 0 and (swept or long_tour):
            if polish:
                _points_polish(ctx, best)
        elif K > 0 and best.m > 0:
            _exact_polish(ctx, best, params.final_sweeps)
    except KeyboardInterrupt:
        interrupted = True
    wp = best.P[1: best.m + 1].copy()
    order = ctx.E[best.seq[1: best.m + 1]] if best.m else np.zeros(0, np.int64)
    if fallback is not None and not reduced:
        # no unfolded start was loaded (interrupted): the reduced tour serves every disk
        red, sub = fallback
        wp = np.array(sub.waypoints, float)
        order = ctx.E[unfold(red, sub.waypoints, sub.order, ctx.ce, ctx.re)]
    wp, order = _finalise(problem, ctx, wp, order)
    length = polyline_length(np.vstack([problem.start[None], wp, problem.end[None]]))
    if init_wp is not None and init_wp[2] < length:
        wp, order = _finalise(problem, ctx, init_wp[0], init_wp[1])
        length = polyline_length(np.vstack([problem.start[None], wp, problem.end[None]]))
    secs = time.perf_counter() - t0
    if not history or history[-1][1] != length:
        history.append((secs, length))
    return SearchResult(waypoints=wp, order=np.asarray(order, np.int64), length=float(length),
                        iterations=it, seconds=secs, history=history, interrupted=interrupted)


def _donor(pop: list[_Member], mb: _Member, rng: np.random.RandomState,
           params: SearchParams) -> _Member | None:
    """The crossover's donor for mb: another member, at random or (``xover_distance``) with
    probability proportional to the distance of its best from mb's tour; None when every
    other member's best is mb's tour (nothing to transplant)."""
    others = [o for o in pop if o is not mb]
    if not params.xover_distance:
        return others[rng.randint(0, len(others))]
    e = tour_edges(mb.cur)
    d = np.array([tour_distance(e, tour_edges(o.best)) for o in others])
    if d.sum() <= 1e-12:
        return None
    k = int(np.searchsorted(np.cumsum(d / d.sum()), rng.random_sample()))
    return others[min(k, len(others) - 1)]


def _restart_from(ctx: _Ctx, mb: _Member, elite: _State, cand: _State,
                  rng: np.random.RandomState, params: SearchParams) -> None:
    """Restart mb from the elite tour after ``kick_steps`` large ruin-and-recreate steps (a
    perturbed elite: the pool's new member starts good but elsewhere); its history reset."""
    mb.cur.copy_from(elite)
    mb.cur_len = elite.length()
    kick = max(2, int(params.kick_fraction * mb.cur.m) + 1)
    for _ in range(params.kick_steps):
        cand.copy_from(mb.cur)
        ok, L = ctx.step(cand, int(rng.randint(0, 2**31 - 1)), int(rng.randint(0, 3)), kick,
                         int(rng.randint(0, 2)))
        if ok:
            mb.cur.copy_from(cand)
            mb.cur_len = L
    mb.best.copy_from(mb.cur)
    mb.best_len = mb.cur_len
    mb.lahc[:] = mb.cur_len
    mb.last_imp = mb.iters


#: the twin pool only with at least this many seconds left and this many essential disks
#: (below, one stream converges anyway; and while the twin lives, every page the parent writes
#: is copied, which costs a large process more than a short twin can gain)
TWIN_MIN_SECONDS = 5.0
TWIN_MIN_DISKS = 50


def _twin_allowed(stop: StoppingCriterion, K: int, params: SearchParams) -> bool:
    """A twin pool under a time limit (never under an iteration budget: those stay one
    deterministic stream), with ``workers`` >= 2, at least :data:`TWIN_MIN_SECONDS` left,
    :data:`TWIN_MIN_DISKS` essential disks and a process that may fork
    (:func:`.forking.fork_allowed`)."""
    left = stop.remaining()
    return (params.workers >= 2 and K >= TWIN_MIN_DISKS and math.isfinite(left)
            and left >= TWIN_MIN_SECONDS and fork_allowed())


class _Twin(Forked):
    """A forked process running ``target`` (it sends one message: the twin's best)."""

    def __init__(self, target: Callable[[Any], None]):
        """Fork now: the child inherits the search's state as it is."""
        super().__init__(target, duplex=False)

    def result(self, reserve: float) -> tuple | None:
        """The twin's (P, seq, m, iterations), waiting a little for it (the twin stops at
        the same deadline); None when it sends nothing in time or fails."""
        got = None
        try:
            if self.conn.poll(max(0.1, min(2.0, 0.25 * reserve + 0.1))):
                got = self.conn.recv()
        except (EOFError, OSError):
            got = None
        finally:
            self.stop()
        return got if isinstance(got, tuple) else None

    def stop(self) -> None:
        """End the twin (at once: its result is no longer wanted)."""
        self.end()


class _OrphanStop:
    """A twin's stopping criterion: the search's, or the parent process gone."""

    def __init__(self, stop: StoppingCriterion, parent: int):
        """Wrap ``stop``; ``parent`` is the pid the twin was forked from."""
        self.stop = stop
        self.parent = parent

    def start(self) -> None:
        """(Started in the parent already.)"""

    def remaining(self) -> float:
        """The search's time left, none once orphaned."""
        return 0.0 if os.getppid() != self.parent else self.stop.remaining()

    def __call__(self, best_length: float) -> bool:
        """Stop when the search would, or when the parent is gone."""
        return os.getppid() != self.parent or self.stop(best_length)


def _twin_run(pool_loop: Callable[[], None], reseed: Callable[[int], None],
              state: Callable[[], tuple], parent: int, conn: Any = None) -> None:
    """The twin's body: its own stream, the pool loop, then its best tour to the parent
    (nothing when it fails: the parent goes on with its own)."""
    try:
        reseed(parent)
        pool_loop()
        best, _, it = state()
        m = best.m
        conn.send((best.P[: m + 2].copy(), best.seq[: m + 2].copy(), m, it))
    except Exception:
        pass


def _adopt(ctx: _Ctx, best: _State, got: tuple, than: float | None = None) -> float:
    """Load a helper's tour (the twin's, the odd reduced starts') into best when it is
    shorter than ``than`` (default: best) and serves every disk; returns the length of best
    after (``than`` when nothing was loaded)."""
    P, seq, m, _ = got
    L0 = best.length() if than is None else than
    if not (isinstance(m, int) and 0 <= m <= best.P.shape[0] - 2 and P.shape == (m + 2, 2)):
        return L0
    t = _State(best.P.shape[0] - 2, ctx.K, ctx.start, ctx.end)
    t.m = m
    t.P[: m + 2] = P
    t.P[0] = ctx.start
    t.P[m + 1] = ctx.end
    t.seq[: m + 2] = seq
    inner = t.seq[1: m + 1]
    if m and (inner.min() < 0 or inner.max() >= ctx.K or np.unique(inner).size != m):
        return L0
    ls.set_pos(t.seq, m, t.pos)
    if t.length() < L0 - ctx.eps and ctx.feasible(t):
        best.copy_from(t)
        return best.length()
    return L0


#: seconds per essential disk of one round of the whole-tour local search (measured 2.8e-4 at
#: 262k disks of the structured family on the 2-core machine)
_IMPROVE_S = 3e-4

def _ring_starts(ctx: _Ctx, best: _State, stop: StoppingCriterion, params: SearchParams,
                 rounds: int, spent: float) -> int:
    """Replace the start ``best`` by the shortest orbiting start (1, 2, ... rings) that beats
    it after the same local search (``rounds`` rounds); as many as ``ring_share`` of the time
    left holds at the ``spent`` seconds of the centre tour each (all of them without a clock).
    Returns how many were built."""
    K = ctx.K
    left = stop.remaining()
    n = params.ring_starts
    if math.isfinite(left):
        n = min(n, int(params.ring_share * left / max(spent, 1e-6)))
    if K < 3 or n < 1:
        return 0
    alt = _State(K, K, ctx.start, ctx.end)
    best_len = best.length() if ctx.feasible(best) else math.inf
    for rings in range(1, n + 1):
        ctx.start_from(alt, ring_order(ctx.ce, rings), rounds)
        if ctx.feasible(alt) and alt.length() < best_len - ctx.eps:
            best.copy_from(alt)
            best_len = alt.length()
    return n


def _rounds_left(stop: StoppingCriterion, K: int, params: SearchParams) -> int:
    """Rounds of the whole-tour local search to spend on the start tour: 8, but on a very long
    one (above ``full_improve_max`` disks) none unless the time left holds three rounds (free
    and strict), at most 8 (all of them without a clock). (The reduced starts' constructions
    run with no time left: below the bound they get their 8 rounds.)"""
    left = stop.remaining()
    if K <= params.full_improve_max or not math.isfinite(left):
        return 8
    return int(min(8, left / (6.0 * _IMPROVE_S * K)))


#: seconds per disk (all of them) kept for the light polish and the final checks of a long
#: tour (measured 1.2e-5 at 65k disks of the structured family)
_TAIL_S = 1.5e-5

#: seconds per essential disk kept for the final polish after a reduction (each start is
#: polished already, so the last one is short: 0.2-0.3 s at 15k disks on the 2-core machine)
_POLISH_S = 3e-5


class _Share:
    """The outer criterion, cut at ``seconds`` from now (the reduced search's budget)."""

    def __init__(self, outer: StoppingCriterion, seconds: float):
        """Stop with ``outer`` or after ``seconds`` (inf: only with ``outer``)."""
        self.outer = outer
        self.deadline = time.perf_counter() + seconds

    def start(self) -> None:
        """The outer clock is already running."""
        self.outer.start()

    def remaining(self) -> float:
        """Time left: the outer one, at most up to the deadline."""
        return min(self.outer.remaining(), max(0.0, self.deadline - time.perf_counter()))

    def __call__(self, best_length: float) -> bool:
        return bool(self.outer(best_length)) or time.perf_counter() >= self.deadline


def _start_ratio(first: float, k: int) -> float:
    """The proxy radius ratio of the k-th reduced start: ``first``, then a deterministic
    low-discrepancy walk over [0.45, 0.8] (the start tours differ a lot between ratios)."""
    if k == 0:
        return first
    return 0.45 + 0.35 * ((k * 0.6180339887498949) % 1.0)


def _reduced_starts(problem: Problem, ctx: _Ctx, best: _State, stop: StoppingCriterion,
                    seed: int, params: SearchParams
                    ) -> tuple[int, bool, bool, tuple[Reduction, SearchResult] | None]:
    """Start tours from proxy reductions, each unfolded onto the original disks and polished
    there; the shortest goes into ``best``. Up to ``reduce_starts`` of them (when windows
    follow, ``window_reduce_starts``) within ``reduce_share`` of the time left (at least one;
    each calls ``stop`` once, so a MaxIterations budget gives the same starts every run).
    Under a time limit with two workers (:func:`_twin_allowed`) a forked helper builds the
    odd-numbered starts while this process builds the even ones: twice the starts per second.

    Returns (iterations, interrupted, loaded, a reduced tour kept for the case none loaded).
    """
    left = stop.remaining()
    budget = (params.reduce_share * left - _POLISH_S * ctx.K) if math.isfinite(left) else math.inf
    deadline = time.perf_counter() + budget
    # (the proxies' constructions as a whole-tour start: full local search and exact polish)
    sub_params = dataclasses.replace(params, reduce=False,
                                     window_above=max(params.window_above,
                                                      params.full_improve_max))
    starts = params.reduce_starts
    if ctx.K > params.window_above:
        starts = min(starts, params.window_reduce_starts)
    starts = max(1, starts)
    tmp = _State(ctx.K, ctx.K, ctx.start, ctx.end)
    got: dict[str, Any] = {"len": math.inf, "its": 0, "fallback": None, "longest": 0.0}

    def build(ks: range, until: StoppingCriterion) -> bool:
        """Build the starts ks (the first always, the others while ``until`` and the
        deadline allow) into best; returns interrupted."""
        for k in ks:
            if k > ks.start and (until(got["len"]) or time.perf_counter() >= deadline):
                break
            t = time.perf_counter()
            red = reduce_disks(ctx.ce, ctx.re, _start_ratio(params.reduce_ratio, k))
            sp = Problem(red.centers, red.radii, ctx.start, ctx.end, closed=problem.closed)
            # the construction of the search on the proxies only (its loop stops at once)
            sub = search(sp, _Share(until, 0.0), seed=seed + k, params=sub_params)
            got["its"] += sub.iterations + 1
            if _load_unfolded(ctx, tmp, red, sub):
                _exact_polish(ctx, tmp, params.final_sweeps)
                if tmp.length() < got["len"]:
                    best.copy_from(tmp)
                    got["len"] = tmp.length()
            elif got["fallback"] is None:
                got["fallback"] = (red, sub)
            got["longest"] = max(got["longest"], time.perf_counter() - t)
            if sub.interrupted:
                return True
        return False

    def helper(conn: Any, parent: int) -> None:
        """The forked helper: the odd starts (none more once the parent is gone), then its
        best tour (or None) to the parent."""
        build(range(1, starts, 2), _OrphanStop(stop, parent))
        m = best.m
        ok = math.isfinite(got["len"])
        conn.send((best.P[: m + 2].copy(), best.seq[: m + 2].copy(), m, got["its"])
                  if ok else None)

    forked = None
    if starts >= 2 and _twin_allowed(stop, ctx.K, params):
        try:
            forked = Forked(helper, (os.getpid(),), duplex=False)
        except OSError:
            forked = None
    interrupted = False
    try:
        interrupted = build(range(0, starts, 2) if forked is not None else range(starts), stop)
        if forked is not None and not interrupted:
            # (it stops at the same deadline, at most one start later: wait that long, never
            # past the time limit)
            late = max(0.0, deadline - time.perf_counter()) + 2.0 * got["longest"]
            if forked.conn.poll(max(0.5, min(late, stop.remaining()))):
                other = forked.conn.recv()
                if isinstance(other, tuple):
                    got["its"] += int(other[3])
                    # (beat this process's best; any feasible tour when it has none)
                    if _adopt(ctx, best, other, got["len"]) < got["len"]:
                        got["len"] = best.length()
    except KeyboardInterrupt:
        interrupted = True
    except (EOFError, OSError):
        pass
    finally:
        if forked is not None:
            forked.end()
    return got["its"], interrupted, math.isfinite(got["len"]), got["fallback"]


def _sweep_start(ctx: _Ctx, s: _State, stop: StoppingCriterion, params: SearchParams,
                 t0: float | None = None,
                 progress: Callable[[float, float, int], None] | None = None) -> bool:
    """Load into s the shortest sweep tour (:func:`.sweep.best_sweep`, within ``reduce_share``
    of the time left, at least one sweep), its non-turning waypoints dropped; True when s then
    serves every essential disk."""
    left = stop.remaining()
    if math.isfinite(left):  # (the tail of a long tour's search is kept out of the share)
        left = max(0.0, left - _TAIL_S * ctx.all_r.size)
    deadline = time.perf_counter() + (params.reduce_share * left if math.isfinite(left)
                                      else math.inf)
    def report(length: float) -> None:
        if progress is not None:
            progress(time.perf_counter() - (t0 or 0.0), length, 0)

    sw = best_sweep(ctx.ce, ctx.re, ctx.start, ctx.end,
                    out_of_time=lambda last: time.perf_counter() + last >= deadline,
                    report=report)
    if sw is None:
        return False
    # a dropped waypoint moves the path by at most 1e-3 of the search's tolerance
    keep = turning_only(ctx.start, sw.points, ctx.end, 1e-3 * SEARCH_TOL * float(ctx.re.min()))
    for idx in (keep, np.arange(sw.order.size)):
        m = int(idx.size)
        s.m = m
        s.P[0] = ctx.start
        s.P[1: m + 1] = sw.points[idx]
        s.P[m + 1] = ctx.end
        s.seq[:] = -1
        s.seq[1: m + 1] = sw.order[idx]
        s.pos[:] = -1
        ls.set_pos(s.seq, m, s.pos)
        if ctx.feasible(s):
            return True
    return False


def _load_unfolded(ctx: _Ctx, s: _State, red: Reduction, sub: SearchResult) -> bool:
    """Make s the reduced search's tour, each waypoint turning at its tightest member disk;
    True when s then serves every essential disk (after a repair if needed)."""
    m = int(sub.waypoints.shape[0])
    if m == 0 or m > s.P.shape[0] - 2:
        return False
    seq = unfold(red, sub.waypoints, sub.order, ctx.ce, ctx.re)
    if np.unique(seq).size != m:
        return False
    s.m = m
    s.P[0] = ctx.start
    s.P[1: m + 1] = sub.waypoints
    s.P[m + 1] = ctx.end
    s.seq[:] = -1
    s.seq[1: m + 1] = seq
    s.pos[:] = -1
    ls.set_pos(s.seq, m, s.pos)
    if not ctx.feasible(s):
        ctx.repair(s)
    return ctx.feasible(s)


def _initial_from_order(problem: Problem, ctx: _Ctx,
                        initial_order: Sequence[int] | np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, float]:
    """Exact points for the caller's order through all its disks (a guaranteed incumbent)."""
    o = np.asarray(list(initial_order), dtype=np.int64)
    c = ctx.all_c[o]
    r = ctx.all_r[o]
    m = o.size
    P = np.vstack([ctx.start[None], c, ctx.end[None]])
    seq = np.full(m + 2, -1, np.int64)
    seq[1: m + 1] = np.arange(m)
    route = ls.Route(P, seq, np.full(max(m, 1), -1, np.int64), np.ones(m + 1, np.int64))
    dk = ls.Disks(c, r, np.zeros((m, 0), np.int64), ctx.eps, ctx.tol)
    ls.reopt(route, m, dk, 1, m, 1e-14 * ctx.scale, ctx.params.final_sweeps, False)
    try:
        pts, _ = solve_points(ctx.start, ctx.end, c, r, x0=P[1: m + 1].copy())
        pts = np.asarray(pts, float).reshape(-1, 2)
        Q = P.copy()
        Q[1: m + 1] = pts
        if np.all(np.isfinite(pts)) and polyline_length(Q[: m + 2]) < polyline_length(P[: m + 2]):
            P = Q
    except Exception:
        pass
    wp, oo = _finalise(problem, ctx, P[1: m + 1], o)
    L = polyline_length(np.vstack([problem.start[None], wp, problem.end[None]]))
    return wp, oo, L
