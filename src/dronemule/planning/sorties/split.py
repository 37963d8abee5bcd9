"""Optimal split of a giant tour into battery-feasible sorties (Prins' split, with bases).

The giant tour visits the sensors in a fixed sequence; sensor ``k`` is first served at the point
``q_k`` at arc length ``s_k`` along it. A sortie covering the consecutive sensors ``k..l``
flies ``base -> q_k ->`` (the giant tour from ``s_k`` to ``s_l``) ``-> q_l -> base'``, so its
flight length is known in O(1) from prefix sums, an upper bound on the exact-points sortie for
the same sub-sequence (the exact solver is never longer than a feasible path). Its hover is
estimated from per-sensor hold seconds ``hv`` (prefix sums) plus ``ex_l`` for the last sensor,
whose exit chord the sortie may lose.

Two dynamic programs over the sequence, both O(N * cap * B^2) with ``cap`` the largest number
of sensors a sortie may hold and B the number of bases (a sortie's energy is monotone in ``l``
for a fixed ``k``, so the inner loop also stops at the first ``l`` past the budget):

* :func:`split_energy`: a single chain of sorties (each sortie leaves from the base where the
  previous one landed; the first from any base) minimising (number of sorties, energy),
  lexicographically: Prins' split with the base as an extra state.
* :func:`split_time`: for a makespan bound ``T``, the least number of UAVs whose chains (each a
  contiguous stretch of the tour, starting at any base, ``swap_s`` between two sorties) each
  finish by ``T``; lexicographic state (UAVs, time of the current UAV, energy). A binary
  search on ``T`` (:func:`min_makespan_split`) gives the smallest makespan that M UAVs reach.

Both return the split as a list of ``(k, l, base_start, base_end, uav_chunk)`` tuples.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["SplitInput", "sortie_estimate", "split_energy", "split_time", "min_makespan_split"]


class SplitInput:
    """The giant tour as the DPs see it, with the cost model (all arrays in tour order).

    Parameters
    ----------
    q : array (N, 2)
        First service point of each sensor along the giant tour.
    s : array (N,)
        Arc length of ``q`` (non-decreasing).
    hv : array (N,)
        Estimated hold seconds of each sensor inside a sortie.
    ex : array (N,)
        Extra hold seconds when the sensor is the last of its sortie.
    bases : array (B, 2)
        Places to take off from and land at.
    c, c0 : float
        Flight energy ``c D - c0`` per sortie (J/m, J).
    p_hover, speed : float
        Hover power (W) and cruise speed (m/s).
    budget : float
        Energy a sortie may use (J).
    single_e : array (N, B, B)
        Energy of a sortie with one sensor from base i to base j (a value a real path reaches
        or a lower bound; the caller checks the exact energy afterwards).
    single_t : array (N, B, B)
        Its duration (s).
    cap : int
        Most sensors in one sortie.
    """

    def __init__(self, q, s, hv, ex, bases, c, c0, p_hover, speed, budget, single_e, single_t,
                 cap):
        self.q = np.ascontiguousarray(q, dtype=np.float64)
        self.s = np.ascontiguousarray(s, dtype=np.float64)
        self.h = np.concatenate([[0.0], np.cumsum(np.asarray(hv, dtype=np.float64))])
        self.ex = np.ascontiguousarray(ex, dtype=np.float64)
        self.bases = np.ascontiguousarray(bases, dtype=np.float64).reshape(-1, 2)
        self.d = np.ascontiguousarray(
            np.hypot(self.q[:, None, 0] - self.bases[None, :, 0],
                     self.q[:, None, 1] - self.bases[None, :, 1]))
        self.c, self.c0 = float(c), float(c0)
        self.p_hover, self.speed = float(p_hover), float(speed)
        self.budget = float(budget)
        self.single_e = np.ascontiguousarray(single_e, dtype=np.float64)
        self.single_t = np.ascontiguousarray(single_t, dtype=np.float64)
        self.cap = int(max(1, cap))

    @property
    def n(self) -> int:
        """Number of sensors in the tour."""
        return int(self.q.shape[0])

    def args(self) -> tuple:
        """Positional arguments of the numba kernels."""
        return (self.s, self.h, self.ex, self.d, self.c, self.c0, self.p_hover, self.speed,
                self.budget, self.single_e, self.single_t, self.cap)


@njit(cache=True, nogil=True)
def _nearest(d: np.ndarray) -> np.ndarray:
    """Row minima of ``d`` (N, B): each sensor's distance to its nearest base."""
    n, nb = d.shape
    out = np.empty(n)
    for l in range(n):
        m = np.inf
        for b in range(nb):
            if d[l, b] < m:
                m = d[l, b]
        out[l] = m
    return out


@njit(cache=True)
def _sortie_cost(k, l, bs, be, s, h, ex, d, c, c0, ph, v, se, st):
    """Estimated energy and duration of the sortie ``k..l`` from base ``bs`` to ``be``."""
    if k == l:
        return se[k, bs, be], st[k, bs, be]
    length = d[k, bs] + (s[l] - s[k]) + d[l, be]
    hold = h[l + 1] - h[k] + ex[l]
    return c * length - c0 + ph * hold, length / v + hold


@njit(cache=True, nogil=True)
def _least_load(k, l, bs, s, h, d, dmin):
    """Lower bounds of the sortie ``k..l`` from base ``bs``: flight length (out to ``k``,
    along the tour, back from ``l`` to its nearest base) and holds."""
    return d[k, bs] + s[l] - s[k] + dmin[l], h[l + 1] - h[k]


@njit(cache=True)
def _split_energy(s, h, ex, d, c, c0, ph, v, budget, se, st, cap):
    n = s.shape[0]
    nb = d.shape[1]
    big = 1 << 60
    cnt = np.full((n + 1, nb), big, np.int64)
    en = np.full((n + 1, nb), np.inf)
    pk = np.full((n + 1, nb), -1, np.int64)
    pb = np.full((n + 1, nb), -1, np.int64)
    for b in range(nb):
        cnt[0, b] = 0
        en[0, b] = 0.0
    dmin = _nearest(d)
    for k in range(n):
        for bs in range(nb):
            if cnt[k, bs] >= big:
                continue
            for l in range(k, min(n, k + cap)):
                if l > k:
                    fl, hold = _least_load(k, l, bs, s, h, d, dmin)
                    if c * fl - c0 + ph * hold > budget:
                        break
                for be in range(nb):
                    e, _t = _sortie_cost(k, l, bs, be, s, h, ex, d, c, c0, ph, v, se, st)
                    if e > budget and l > k:
                        continue
                    nc = cnt[k, bs] + 1
                    ne = en[k, bs] + e
                    if nc < cnt[l + 1, be] or (nc == cnt[l + 1, be] and ne < en[l + 1, be]):
                        cnt[l + 1, be] = nc
                        en[l + 1, be] = ne
                        pk[l + 1, be] = k
                        pb[l + 1, be] = bs
    return cnt, en, pk, pb


def sortie_estimate(inp: SplitInput, k: int, l: int, bs: int, be: int) -> tuple[float, float]:
    """Estimated energy (J) and duration (s) of the sortie ``k..l`` from base ``bs`` to ``be``."""
    e, t = _sortie_cost(k, l, bs, be, inp.s, inp.h, inp.ex, inp.d, inp.c, inp.c0, inp.p_hover,
                        inp.speed, inp.single_e, inp.single_t)
    return float(e), float(t)


def split_energy(inp: SplitInput) -> list[tuple[int, int, int, int, int]]:
    """Least (number of sorties, energy) split of the tour into one chain of sorties.

    A one-sensor sortie is always allowed (the caller has checked that each sensor can be
    collected alone), so a split always exists.

    Returns
    -------
    list of (k, l, base_start, base_end, 0)
        Sorties in tour order, covering sensors ``k..l`` (inclusive).
    """
    n = inp.n
    if n == 0:
        return []
    cnt, en, pk, pb = _split_energy(*inp.args())
    best = min(range(cnt.shape[1]), key=lambda b: (cnt[n, b], en[n, b]))
    out = []
    l, b = n, best
    while l > 0:
        k, bs = int(pk[l, b]), int(pb[l, b])
        out.append((k, l - 1, bs, b, 0))
        l, b = k, bs
    return out[::-1]


@njit(cache=True)
def _lex_less(u, t, e, u0, t0, e0):
    """(u, t, e) < (u0, t0, e0) lexicographically."""
    return u < u0 or (u == u0 and (t < t0 or (t == t0 and e < e0)))


@njit(cache=True)
def _split_time(s, h, ex, d, c, c0, ph, v, budget, se, st, cap, tmax, swap):
    n = s.shape[0]
    nb = d.shape[1]
    big = 1 << 60
    uu = np.full((n + 1, nb), big, np.int64)
    tt = np.full((n + 1, nb), np.inf)
    ee = np.full((n + 1, nb), np.inf)
    pk = np.full((n + 1, nb), -1, np.int64)
    pb = np.full((n + 1, nb), -1, np.int64)
    pnew = np.zeros((n + 1, nb), np.bool_)
    dmin = _nearest(d)
    for k in range(n):
        # best state at k over the bases, to open a new UAV at any base
        fu, fe, fb = big, np.inf, -1
        if k == 0:
            fu, fe, fb = 0, 0.0, 0
        else:
            for b in range(nb):
                if uu[k, b] < fu or (uu[k, b] == fu and ee[k, b] < fe):
                    fu, fe, fb = uu[k, b], ee[k, b], b
        for bs in range(nb):
            cont = k > 0 and uu[k, bs] < big
            if not cont and fb < 0:
                continue
            for l in range(k, min(n, k + cap)):
                if l > k:
                    fl, hold = _least_load(k, l, bs, s, h, d, dmin)
                    if c * fl - c0 + ph * hold > budget or fl / v + h[l + 1] - h[k] > tmax:
                        break
                for be in range(nb):
                    e, t = _sortie_cost(k, l, bs, be, s, h, ex, d, c, c0, ph, v, se, st)
                    if (e > budget and l > k) or t > tmax:
                        continue
                    # continue the current UAV (it is at bs)
                    if cont and tt[k, bs] + swap + t <= tmax:
                        nu, nt, ne = uu[k, bs], tt[k, bs] + swap + t, ee[k, bs] + e
                        if _lex_less(nu, nt, ne, uu[l + 1, be], tt[l + 1, be], ee[l + 1, be]):
                            uu[l + 1, be], tt[l + 1, be], ee[l + 1, be] = nu, nt, ne
                            pk[l + 1, be], pb[l + 1, be], pnew[l + 1, be] = k, bs, False
                    # a new UAV, positioned at bs; pk keeps the sortie's own start base
                    if fb >= 0:
                        nu, nt, ne = fu + 1, t, fe + e
                        if _lex_less(nu, nt, ne, uu[l + 1, be], tt[l + 1, be], ee[l + 1, be]):
                            uu[l + 1, be], tt[l + 1, be], ee[l + 1, be] = nu, nt, ne
                            pk[l + 1, be] = -(k * nb + bs) - 2
                            pb[l + 1, be], pnew[l + 1, be] = fb, True
    return uu, tt, ee, pk, pb, pnew


def split_time(inp: SplitInput, tmax: float, swap_s: float
               ) -> tuple[int, float, list[tuple[int, int, int, int, int]]]:
    """Least number of UAV chains, each finishing by ``tmax``, covering the tour.

    Returns
    -------
    uavs : int
        UAVs needed (a very large number when some sortie alone exceeds ``tmax``).
    energy : float
        Estimated total energy of that split.
    split : list of (k, l, base_start, base_end, chunk)
        Sorties in tour order; ``chunk`` numbers the UAV chains 0, 1, ...
    """
    n = inp.n
    if n == 0:
        return 0, 0.0, []
    args = (*inp.args(), float(tmax), float(swap_s))
    uu, tt, ee, pk, pb, pnew = _split_time(*args)
    nb = uu.shape[1]
    best = min(range(nb), key=lambda b: (uu[n, b], tt[n, b], ee[n, b]))
    if uu[n, best] >= (1 << 60):
        return 1 << 60, math.inf, []
    out = []
    l, b = n, best
    chunk = 0
    while l > 0:
        code = int(pk[l, b])
        if pnew[l, b]:
            kb = -code - 2
            k, bs = kb // nb, kb % nb
            out.append((k, l - 1, bs, b, chunk))
            chunk += 1
            l, b = k, int(pb[l, b])
        else:
            k, bs = code, int(pb[l, b])
            out.append((k, l - 1, bs, b, chunk))
            l, b = k, bs
    out = out[::-1]
    nchunks = chunk
    out = [(k, l, bs, be, nchunks - 1 - ch) for k, l, bs, be, ch in out]
    return int(uu[n, best]), float(ee[n, best]), out


def min_makespan_split(inp: SplitInput, uavs: int, swap_s: float, t_hi: float,
                       rel_tol: float = 2e-3, max_steps: int = 40
                       ) -> tuple[float, list[tuple[int, int, int, int, int]]]:
    """Smallest makespan bound (within ``rel_tol``) that ``uavs`` chains reach, and its split.

    Parameters
    ----------
    t_hi : float
        A bound known to be reachable (e.g. the makespan of the energy split).

    Returns
    -------
    (tmax, split), or ``(inf, [])`` when even ``t_hi`` is not reached.
    """
    u, _, best = split_time(inp, t_hi, swap_s)
    if u > uavs:
        return math.inf, []
    hi, lo = t_hi, 0.0
    for _ in range(max_steps):
        if hi - lo <= rel_tol * hi:
            break
        mid = 0.5 * (lo + hi)
        u, _, sp = split_time(inp, mid, swap_s)
        if u <= uavs:
            hi, best = mid, sp
        else:
            lo = mid
    return hi, best
