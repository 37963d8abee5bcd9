"""Assignment of sorties to a fleet of UAVs: the least makespan with battery swaps.

A UAV flies its sorties one after the other with ``swap_s`` seconds between two of them, so a
UAV with sorties ``S`` lands for the last time at ``sum_{j in S} d_j + swap_s (|S| - 1)``. It
swaps its battery at the base where it landed, so its next sortie must leave from that base (no
ferry flights); its first sortie may leave from any base (UAVs are positioned beforehand).

:func:`assign` minimises the makespan (the time the last UAV lands; then the sum of the squared
loads, to balance the others) over three starts, each polished by local search:

* the optimal partition of the sortie chain into at most M contiguous pieces, with a forced
  cut wherever two consecutive sorties do not connect (always valid);
* LPT (longest sortie first onto the least loaded UAV) when every sortie leaves from and lands
  at the same base, so that any order is valid; when every sortie is closed but at several
  bases, the UAVs are shared among the bases by load and LPT runs within each;
* the caller's own chunks (e.g. from the makespan split).

The local search relocates a sortie of the most loaded UAV to another UAV, or swaps it with
one of another UAV, wherever the bases connect; it is a heuristic (makespan scheduling is
NP-hard), exact only for M = 1.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["assign", "loads", "valid"]


def loads(groups: Sequence[Sequence[int]], dur: np.ndarray, swap_s: float) -> np.ndarray:
    """Landing time of the last sortie of each UAV (s)."""
    return np.array([float(np.sum(dur[list(g)])) + swap_s * max(0, len(g) - 1) if len(g) else 0.0
                     for g in groups])


def valid(seq: Sequence[int], bs: np.ndarray, be: np.ndarray) -> bool:
    """True when every sortie of ``seq`` leaves from the base the previous one landed at."""
    return all(be[a] == bs[b] for a, b in zip(seq[:-1], seq[1:]))


def _key(groups, dur, swap_s):
    ld = loads(groups, dur, swap_s)
    return (float(ld.max()) if len(ld) else 0.0, float(np.sum(ld * ld)))


def _contiguous(dur: np.ndarray, m: int, swap_s: float,
                breaks: np.ndarray | None = None) -> list[list[int]] | None:
    """Optimal partition of the chain into at most ``m`` contiguous pieces (bisection);
    ``breaks[j]`` forces a new piece at sortie ``j`` (where the chain does not connect).
    None when the forced pieces alone are more than ``m``."""
    k = len(dur)
    if k == 0:
        return [[] for _ in range(m)]
    if breaks is None:
        breaks = np.zeros(k, bool)
    if 1 + int(np.sum(breaks[1:])) > m:
        return None

    def pieces(t: float) -> list[list[int]] | None:
        out: list[list[int]] = [[]]
        cur = 0.0
        for j in range(k):
            if j > 0 and breaks[j]:
                if dur[j] > t:
                    return None
                out.append([j])
                cur = dur[j]
                continue
            add = dur[j] if not out[-1] else swap_s + dur[j]
            if cur + add <= t:
                out[-1].append(j)
                cur += add
            else:
                if dur[j] > t:
                    return None
                out.append([j])
                cur = dur[j]
        return out if len(out) <= m else None

    lo, hi = float(dur.max()), float(dur.sum() + swap_s * (k - 1))
    best = pieces(hi)
    for _ in range(100):
        if hi - lo <= 1e-9 * max(1.0, hi):
            break
        mid = 0.5 * (lo + hi)
        p = pieces(mid)
        if p is None:
            lo = mid
        else:
            hi, best = mid, p
    assert best is not None
    return best + [[] for _ in range(m - len(best))]


def _lpt(dur: np.ndarray, m: int, swap_s: float) -> list[list[int]]:
    groups: list[list[int]] = [[] for _ in range(m)]
    ld = np.zeros(m)
    for j in sorted(range(len(dur)), key=lambda j: (-dur[j], j)):
        u = int(np.argmin(ld))
        ld[u] += dur[j] + (swap_s if groups[u] else 0.0)
        groups[u].append(j)
    return groups


def _per_base(dur: np.ndarray, bs: np.ndarray, m: int, swap_s: float
              ) -> list[list[int]] | None:
    """Closed sorties at several bases: UAVs shared among the bases by load, LPT within each
    (None when there are more bases with sorties than UAVs)."""
    bases = sorted(set(bs.tolist()))
    if len(bases) > m:
        return None
    work = {b: float(dur[bs == b].sum()) for b in bases}
    count = {b: 1 for b in bases}
    for _ in range(m - len(bases)):
        b = max(bases, key=lambda b: (work[b] / count[b], -b))
        count[b] += 1
    out: list[list[int]] = []
    for b in bases:
        idx = np.flatnonzero(bs == b)
        for g in _lpt(dur[idx], count[b], swap_s):
            out.append([int(idx[j]) for j in g])
    return out


def _improve(groups: list[list[int]], dur: np.ndarray, bs: np.ndarray, be: np.ndarray,
             swap_s: float, max_passes: int = 200) -> list[list[int]]:
    """Relocate / swap sorties of the most loaded UAV while the (makespan, sum of squares)
    key falls, keeping every UAV's sequence connected."""
    groups = [list(g) for g in groups]
    m = len(groups)
    free = len(dur) == 0 or bool(np.all(bs == bs[0]) and np.all(be == bs[0]))

    def ok(seq: list[int]) -> bool:
        return free or valid(seq, bs, be)

    def key_with(ld: np.ndarray, u: int, lu: float, v: int, lv: float) -> tuple[float, float]:
        x = ld.copy()
        x[u], x[v] = lu, lv
        return float(x.max()), float(np.sum(x * x))

    for _ in range(max_passes):
        ld = loads(groups, dur, swap_s)
        u = int(np.argmax(ld))
        best, best_key = None, (float(ld.max()), float(np.sum(ld * ld)))
        src = groups[u]
        for i, x in enumerate(src):
            rest = src[:i] + src[i + 1:]
            if not ok(rest):
                continue
            lu = ld[u] - dur[x] - (swap_s if len(src) > 1 else 0.0)
            for v in range(m):
                if v == u:
                    continue
                dst = groups[v]
                lv = ld[v] + dur[x] + (swap_s if dst else 0.0)
                k2 = key_with(ld, u, lu, v, lv)
                if k2 < best_key:      # relocate: the first connected position
                    for p in range(len(dst) + 1):
                        cand = dst[:p] + [x] + dst[p:]
                        if ok(cand):
                            best, best_key = (u, rest, v, cand), k2
                            break
                for jj, y in enumerate(dst):  # swap x <-> y in place
                    if dur[y] >= dur[x]:
                        continue
                    k2 = key_with(ld, u, ld[u] - dur[x] + dur[y], v, ld[v] + dur[x] - dur[y])
                    if not k2 < best_key:
                        continue
                    a = src[:i] + [y] + src[i + 1:]
                    b = dst[:jj] + [x] + dst[jj + 1:]
                    if ok(a) and ok(b):
                        best, best_key = (u, a, v, b), k2
        if best is None:
            break
        uu, a, vv, b = best
        groups[uu], groups[vv] = a, b
    return groups


def assign(durations: Sequence[float], base_start: Sequence[int], base_end: Sequence[int],
           uavs: int, swap_s: float, chunks: Sequence[int] | None = None
           ) -> list[list[int]]:
    """Sorties (indices into the chain) of each of ``uavs`` UAVs, in flying order.

    Parameters
    ----------
    durations : sequence of float
        Duration of each sortie of the chain (s), in chain order.
    base_start, base_end : sequence of int
        Base each sortie leaves from and lands at; consecutive sorties of the chain connect.
    uavs : int
        Number of UAVs M (>= 1); some may get no sortie when there are fewer sorties.
    swap_s : float
        Battery swap time between two sorties of one UAV (s).
    chunks : sequence of int, optional
        A UAV number per sortie to try as a further start (contiguous pieces of the chain).

    Returns
    -------
    list of list of int
        ``uavs`` lists; every sortie appears in exactly one.

    Raises
    ------
    ValueError
        When no valid assignment exists without ferry flights (e.g. one UAV and closed
        sorties at two bases).
    """
    dur = np.asarray(durations, dtype=float)
    bs = np.asarray(base_start, dtype=np.int64)
    be = np.asarray(base_end, dtype=np.int64)
    m = max(1, int(uavs))
    chain_ok = valid(list(range(len(dur))), bs, be)
    if m == 1:
        if not chain_ok:
            raise ValueError("the sorties do not form a chain of bases: one UAV cannot fly them "
                             "without ferry flights")
        return [list(range(len(dur)))]
    starts = []
    brk = np.zeros(len(dur), bool)
    if len(dur) > 1:
        brk[1:] = be[:-1] != bs[1:]
    cont = _contiguous(dur, m, swap_s, brk)
    if cont is not None:
        starts.append(cont)
    if len(dur) and np.all(bs == bs[0]) and np.all(be == bs[0]):
        starts.append(_lpt(dur, m, swap_s))
    elif len(dur) and np.all(bs == be):
        per_base = _per_base(dur, bs, m, swap_s)
        if per_base is not None:
            starts.append(per_base)
    if chunks is not None and len(chunks) == len(dur) and len(dur):
        ch = np.asarray(chunks, dtype=np.int64)
        ids = sorted(set(ch.tolist()))
        if len(ids) <= m:
            g = [[j for j in range(len(dur)) if ch[j] == c] for c in ids]
            g += [[] for _ in range(m - len(g))]
            if all(valid(x, bs, be) for x in g):
                starts.append(g)
    if not starts:
        raise ValueError(f"the sorties cannot be shared among {m} UAVs without ferry flights")
    best, best_key = None, None
    for g in starts:
        g = _improve(g, dur, bs, be, swap_s)
        k = _key(g, dur, swap_s)
        if best_key is None or k < best_key:
            best, best_key = g, k
    assert best is not None
    return best
