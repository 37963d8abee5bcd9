"""The local-search operators of the route search against brute force on small cases.

Each operator (2-opt, Or-opt, relocate, drop, repair) runs on a small turning sequence where
brute force -- every move of that kind, lengths and coverage computed here with numpy and
shapely (tests/checks.py), not with the search's own kernels or grid -- finds an improving
move. The operator must end at least as short as the best such move, at a point where brute
force finds no improving move left, and in safe mode every disk must stay served.
"""

from __future__ import annotations

import numpy as np
import pytest

from checks import polyline_length, reaches_all
from dronemule.planning.core.spatial import disk_grid
from dronemule.planning.search import localsearch as ls
from dronemule.planning.search.construct import knn_lists

BOX = 10.0
#: a brute-force move counts as improving when it gains more than this (the operators work
#: to 1e-10 of the scale; the dense scan of the reflection point errs by < 1e-9 here)
GAIN = 1e-7 * BOX
#: brute force requires this margin (relative to r) before it calls a disk served, so that
#: it never counts a move the search rejects by its own (tighter) tolerance
MARGIN = -1e-6


# --------------------------------------------------------------------------- instances
def _case(seed: int, n_way: int, n_crossed: int = 0, closed: bool = True):
    """Disks 0..n_way-1 carry the waypoints (a random point inside each, in this order);
    disks n_way.. are only crossed: each is placed over a random point of the path."""
    rng = np.random.default_rng(seed)
    cw = rng.uniform(0, BOX, (n_way, 2))
    rw = rng.uniform(0.2, 1.0, n_way)
    ang = rng.uniform(0, 2 * np.pi, n_way)
    rad = rw * np.sqrt(rng.uniform(0, 1, n_way))
    pts = cw + rad[:, None] * np.c_[np.cos(ang), np.sin(ang)]
    start = rng.uniform(0, BOX, 2)
    end = start.copy() if closed else rng.uniform(0, BOX, 2)
    path = np.vstack([start, pts, end])
    cc, rc = [], []
    for _ in range(n_crossed):
        j = rng.integers(0, n_way + 1)
        q = path[j] + rng.uniform(0, 1) * (path[j + 1] - path[j])
        r = rng.uniform(0.3, 1.0)
        a = rng.uniform(0, 2 * np.pi)
        cc.append(q + r * rng.uniform(0, 0.9) * np.array([np.cos(a), np.sin(a)]))
        rc.append(r)
    ce = np.vstack([cw] + [np.asarray(cc).reshape(-1, 2)])
    re = np.concatenate([rw, rc])
    return ce, re, path


def _kernels(ce: np.ndarray, re: np.ndarray, path: np.ndarray, seq: np.ndarray, k: int):
    """The search's structures for the route ``path`` through the disks ``seq``."""
    K = ce.shape[0]
    cap = K + 2
    P = np.zeros((cap + 2, 2))
    m = seq.size
    P[: m + 2] = path
    s = np.full(cap + 2, -1, np.int64)
    s[1: m + 1] = seq
    pos = np.full(K, -1, np.int64)
    pos[seq] = np.arange(1, m + 1)
    sol = ls.Route(P, s, pos, np.ones(K + 1, np.int64))
    dk = ls.Disks(np.ascontiguousarray(ce), np.ascontiguousarray(re), knn_lists(ce, k),
                  1e-10 * BOX, 1e-6 * BOX)
    g = disk_grid(ce, re)
    cov = ls.Cover(g.x0, g.y0, g.cs, g.nx, g.ny, g.start, g.items, np.zeros(K, np.int64),
                   np.zeros(1, np.int64))
    return sol, dk, cov


def _path(sol: ls.Route, m: int) -> np.ndarray:
    return sol.P[: m + 2].copy()


def _covers(path: np.ndarray, ce: np.ndarray, re: np.ndarray, rel: float = 1e-7) -> bool:
    return bool(reaches_all(path, ce, re, rel=rel).all())


# --------------------------------------------------------------------------- brute force
def _best_point(p: np.ndarray, q: np.ndarray, c: np.ndarray, r: float) -> np.ndarray:
    """The point of disk (c, r) minimising |p - x| + |x - q|, by a dense scan of the circle
    (or the closest point of pq when pq meets the disk)."""
    d = q - p
    t = np.clip((c - p) @ d / max(d @ d, 1e-300), 0.0, 1.0)
    h = p + t * d
    if np.hypot(*(h - c)) <= r:
        return h
    lo, hi = 0.0, 2 * np.pi
    for _ in range(4):
        a = np.linspace(lo, hi, 2001)
        x = c + r * np.c_[np.cos(a), np.sin(a)]
        f = np.hypot(*(x - p).T) + np.hypot(*(x - q).T)
        k = int(np.argmin(f))
        w = (hi - lo) / 2000
        lo, hi = a[k] - 2 * w, a[k] + 2 * w
    return x[k]


def _two_opt_moves(path, seq, ce, re):
    m = len(path) - 2
    for a in range(0, m - 1):
        for b in range(a + 2, m + 1):
            if a == 0 and b == m:
                continue  # not in the operator's neighbourhood (see ls.two_opt)
            new = path.copy()
            new[a + 1: b + 1] = path[a + 1: b + 1][::-1]
            yield new


def _or_opt_moves(path, seq, ce, re, max_len=3):
    m = len(path) - 2
    for i in range(1, m + 1):
        for L in range(2, max_len + 1):
            e = i + L - 1
            if e > m:
                break
            block = path[i: e + 1]
            rest = np.vstack([path[:i], path[e + 1:]])
            for j in range(len(rest) - 1):
                if j == i - 1:
                    continue  # back where it was
                for blk in (block, block[::-1]):
                    yield np.vstack([rest[: j + 1], blk, rest[j + 1:]])


def _relocate_moves(path, seq, ce, re):
    m = len(path) - 2
    for i in range(1, m + 1):
        d = seq[i - 1]
        rest = np.vstack([path[:i], path[i + 1:]])
        for j in range(len(rest) - 1):
            if j == i - 1:
                continue  # the same place (a point re-optimisation, not a relocation)
            x = _best_point(rest[j], rest[j + 1], ce[d], re[d])
            yield np.vstack([rest[: j + 1], x, rest[j + 1:]])


def _drop_moves(path, seq, ce, re):
    for i in range(1, len(path) - 1):
        yield np.vstack([path[:i], path[i + 1:]])


def _best_move(moves, path, seq, ce, re, need_cover: bool) -> float:
    """Length of the shortest path one move away (``need_cover``: serving every disk)."""
    best = polyline_length(path)
    for new in moves(path, seq, ce, re):
        L = polyline_length(new)
        if L < best and (not need_cover or _covers(new, ce, re, rel=MARGIN)):
            best = L
    return best


# --------------------------------------------------------------------------- operators
def _run(op: str, sol, m, dk, cov, safe: bool, full: bool):
    """One call of the operator; returns (m, moves)."""
    sol.act[:] = 1
    nb = m if full else 0
    if op == "2-opt":
        return m, ls.two_opt(sol, m, dk, cov, 10_000, safe, nb)
    if op == "or-opt":
        return m, ls.or_opt(sol, m, dk, cov, 3, safe, nb)
    if op == "relocate":
        return ls.relocate(sol, m, dk, cov, m + 10 if full else 0, safe)
    if op == "drop":
        m2 = ls.try_drop(sol, m, dk, cov, 10_000)
        return m2, m - m2
    raise ValueError(op)


def _to_fixed_point(op, sol, m, dk, cov, safe, full):
    for _ in range(200):
        m, moves = _run(op, sol, m, dk, cov, safe, full)
        if moves == 0:
            return m
    raise AssertionError(f"{op} did not converge")


_MOVES = {"2-opt": _two_opt_moves, "or-opt": _or_opt_moves, "relocate": _relocate_moves,
          "drop": _drop_moves}


def _check_route(sol, m, K, seq0, op):
    """The arrays stay consistent: pos inverts seq, no disk twice, only dropped disks lost."""
    seq = sol.seq[1: m + 1]
    assert sol.seq[0] == -1 and sol.seq[m + 1] == -1
    assert len(set(seq.tolist())) == m
    for i, d in enumerate(seq, start=1):
        assert sol.pos[d] == i
    assert np.count_nonzero(sol.pos >= 0) == m
    if op in ("2-opt", "or-opt", "relocate"):
        assert sorted(seq.tolist()) == sorted(seq0.tolist())
    else:
        assert set(seq.tolist()) <= set(seq0.tolist())


def _n_drops(path, ce, re) -> int:
    """How many single waypoints can go (gain, and every disk still served with margin)."""
    L0 = polyline_length(path)
    return sum(polyline_length(new) < L0 - GAIN and _covers(new, ce, re, rel=MARGIN)
               for new in _drop_moves(path, None, ce, re))


def _op_case(op: str, seed: int):
    """A case with an improving move of kind ``op`` (for drop: exactly one redundant waypoint,
    since dropping one can forbid dropping another and no order is right for every case)."""
    for t in range(100):
        s = 100 * seed + t
        n = 7 + seed % 3
        closed = op == "2-opt" or seed % 2 == 0
        ce, re, path = _case(s, n, closed=closed)
        if op == "drop" and _n_drops(path, ce, re) != 1:
            continue
        return ce, re, path
    raise AssertionError("no case found")


@pytest.mark.parametrize("full", [True, False], ids=["all-pairs", "neighbour-lists"])
@pytest.mark.parametrize("op", ["2-opt", "or-opt", "relocate", "drop"])
@pytest.mark.parametrize("seed", range(6))
def test_operator_finds_improving_move(op, seed, full):
    """On waypoints only (free mode): at least as good as the best brute-force move, and a
    brute-force local optimum afterwards (the operator stops only when no move is left)."""
    ce, re, path = _op_case(op, seed)
    n = path.shape[0] - 2
    seq0 = np.arange(n)
    need = op == "drop"
    L0 = polyline_length(path)
    best = _best_move(_MOVES[op], path, seq0, ce, re, need)
    assert best < L0 - GAIN, "the case must have an improving move"
    sol, dk, cov = _kernels(ce, re, path, seq0, k=n - 1)
    m = _to_fixed_point(op, sol, n, dk, cov, safe=False, full=full)
    _check_route(sol, m, ce.shape[0], seq0, op)
    out = _path(sol, m)
    L = polyline_length(out)
    assert L <= best + GAIN
    seq = sol.seq[1: m + 1]
    assert _best_move(_MOVES[op], out, seq, ce, re, need) >= L - GAIN
    if op != "relocate":  # the points stay; relocate moves one to a reflection point
        assert {tuple(p) for p in out[1:-1]} <= {tuple(p) for p in path[1:-1]}
    else:
        o = sol.seq[1: m + 1]
        assert np.all(np.hypot(*(out[1:-1] - ce[o]).T) <= re[o] * (1 + 1e-9))
    if need:
        assert _covers(out, ce, re)


def test_drop_keeps_the_disks_it_needs():
    """Drop removes redundant waypoints until none is left, never one whose disk (or a disk
    only its segments crossed) would then be missed."""
    dropped = 0
    for seed in range(8):
        ce, re, path = _case(500 + seed, 9, n_crossed=4, closed=seed % 2 == 0)
        re = re.copy()
        re[:9] *= 2.0
        if not _covers(path, ce, re, rel=MARGIN):
            continue
        sol, dk, cov = _kernels(ce, re, path, np.arange(9), k=8)
        m = _to_fixed_point("drop", sol, 9, dk, cov, safe=True, full=True)
        out = _path(sol, m)
        assert _covers(out, ce, re)
        assert _n_drops(out, ce, re) == 0
        dropped += 9 - m
    assert dropped > 0  # the cases exercise the operator


@pytest.mark.parametrize("op", ["2-opt", "or-opt", "relocate"])
def test_safe_mode_never_breaks_coverage(op):
    """With disks that only the path's segments cross: safe moves keep all of them served
    (checked with shapely), while the same operator in free mode loses some."""
    lost_free = 0
    for seed in range(10):
        ce, re, path = _case(900 + seed, 8, n_crossed=6, closed=seed % 2 == 0)
        if not _covers(path, ce, re, rel=MARGIN):
            continue
        seq0 = np.arange(8)
        sol, dk, cov = _kernels(ce, re, path, seq0, k=ce.shape[0] - 1)
        m = _to_fixed_point(op, sol, 8, dk, cov, safe=True, full=True)
        _check_route(sol, m, ce.shape[0], seq0, op)
        out = _path(sol, m)
        assert _covers(out, ce, re), f"seed {seed}: a safe {op} lost a disk"
        assert polyline_length(out) <= polyline_length(path) + 1e-12
        if op == "2-opt":  # it takes any safe move, so none is left at the end
            assert _best_move(_MOVES[op], out, None, ce, re, True) >= polyline_length(out) - GAIN
        sol, dk, cov = _kernels(ce, re, path, seq0, k=ce.shape[0] - 1)
        m = _to_fixed_point(op, sol, 8, dk, cov, safe=False, full=True)
        lost_free += not _covers(_path(sol, m), ce, re)
    assert lost_free > 0  # the cases are ones where coverage is at stake


_PRM = ls.Params(full_max=100, full_nb=100, sweeps=60, local_sweeps=20, ls_rounds=4,
                 drop_max=3000)


@pytest.mark.parametrize("seed", range(6))
def test_repair_inserts_a_missed_disk_at_its_cheapest_place(seed):
    """One disk missed, every other one carries a waypoint: the repair serves it at no more
    than the brute-force cheapest insertion (any segment, best point of the disk)."""
    for t in range(50):
        ce, re, path = _case(1300 + 50 * seed + t, 8, closed=seed % 2 == 0)
        miss = 7  # disk 7 loses its waypoint
        path = np.delete(path, miss + 1, axis=0)
        if not reaches_all(path, ce, re)[miss]:
            break
    L0 = polyline_length(path)
    cands = []
    for j in range(path.shape[0] - 1):
        x = _best_point(path[j], path[j + 1], ce[miss], re[miss])
        cands.append(polyline_length(np.vstack([path[: j + 1], x, path[j + 1:]])))
    best = min(cands)
    assert best > L0 + GAIN
    sol, dk, cov = _kernels(ce, re, path, np.arange(7), k=7)
    m, ok = ls.repair(sol, 7, dk, cov, _PRM, seed % 2, 30)
    out = _path(sol, m)
    assert ok and m == 8 and sol.pos[miss] >= 1
    assert _covers(out, ce, re)
    assert polyline_length(out) <= best + GAIN


@pytest.mark.parametrize("seed", range(4))
def test_repair_serves_every_disk(seed):
    """A route through a few disks: the repair makes it serve all of them (shapely check),
    each new waypoint inside its disk."""
    rng = np.random.default_rng(seed)
    n = 25
    ce = rng.uniform(0, BOX, (n, 2))
    re = rng.uniform(0.05, 0.8, n)
    re[:3] = 0.0  # fly over these
    start = rng.uniform(0, BOX, 2)
    path = np.vstack([start, ce[3:6], start])
    sol, dk, cov = _kernels(ce, re, path, np.arange(3, 6), k=8)
    m, ok = ls.repair(sol, 3, dk, cov, _PRM, seed % 2, 30)
    out = _path(sol, m)
    assert ok
    _check_route(sol, m, n, np.arange(n), "repair")
    assert _covers(out, ce, re)
    o = sol.seq[1: m + 1]
    assert np.all(np.hypot(*(out[1:-1] - ce[o]).T) <= re[o] * (1 + 1e-9) + 1e-12)
