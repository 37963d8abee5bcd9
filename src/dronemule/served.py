"""Which segment of a flight path first reaches each sensor, and where (the plan's
``segment`` and ``served_at``), with a KD-tree so it scales to 10^5 sensors."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .geometry import point_segment_distance, tol


def path_length(path: np.ndarray) -> float:
    """Euclidean length of a polyline (P, 2)."""
    p = np.asarray(path, float)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def first_service(path: np.ndarray, centers: np.ndarray, radii: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """For each sensor, the first segment ``k`` (path[k] -> path[k+1]) that comes within its
    radius, and the first point of that segment within range.

    Returns ``(segment, served_at)``; ``segment`` is -1 (and ``served_at`` NaN) for a sensor
    the path never reaches. Radii get the slack :func:`dronemule.geometry.tol`.
    """
    p = np.asarray(path, float)
    c = np.asarray(centers, float).reshape(-1, 2)
    r = np.asarray(radii, float).reshape(-1)
    n = len(c)
    seg = np.full(n, -1, dtype=np.int64)
    at = np.full((n, 2), np.nan)
    if n == 0 or len(p) == 0:
        return seg, at
    if len(p) == 1:
        p = np.vstack([p, p])
    rr = r + tol(r)
    tree = cKDTree(c)
    rmax = float(rr.max())
    a_all, b_all = p[:-1], p[1:]
    mids = 0.5 * (a_all + b_all)
    half = 0.5 * np.linalg.norm(b_all - a_all, axis=1)
    for k in range(len(a_all)):
        cand = tree.query_ball_point(mids[k], half[k] + rmax + 1e-9)
        if not cand:
            continue
        idx = np.asarray(cand, dtype=np.int64)
        idx = idx[seg[idx] < 0]
        if idx.size == 0:
            continue
        a, b = a_all[k], b_all[k]
        d = b - a
        f = a - c[idx]
        cc = np.einsum("ij,ij->i", f, f) - rr[idx] ** 2
        aa = float(d @ d)
        bb = f @ d
        t = np.full(idx.size, np.nan)
        inside = cc <= 0.0
        t[inside] = 0.0
        if aa > 0.0:
            disc = bb * bb - aa * cc
            ok = (~inside) & (disc >= 0.0)
            tt = (-bb[ok] - np.sqrt(disc[ok])) / aa
            good = (tt >= 0.0) & (tt <= 1.0)
            sel = np.flatnonzero(ok)[good]
            t[sel] = tt[good]
        hit = ~np.isnan(t)
        if np.any(hit):
            h = idx[hit]
            seg[h] = k
            at[h] = a + t[hit, None] * d
    return seg, at


def simplify_path(path: np.ndarray, rel: float = 1e-12) -> np.ndarray:
    """Drop repeated points and interior points lying on the segment of their neighbours.

    The polyline (as a set of points) is unchanged, so coverage and length are kept.
    """
    p = np.asarray(path, float)
    if len(p) <= 2:
        return p.copy()
    keep = [p[0]]
    for i in range(1, len(p) - 1):
        a, b, q = keep[-1], p[i + 1], p[i]
        scale = max(1.0, float(np.abs(q).max()))
        if float(point_segment_distance(q[None, :], a, b)[0]) <= rel * scale:
            continue
        keep.append(q)
    keep.append(p[-1])
    return np.asarray(keep)


def prune_waypoints(path: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Drop interior waypoints that the path does not need (never makes it longer).

    Waypoint ``i`` goes when every sensor within range of its two segments is within range
    of the straight segment from its predecessor to its successor; sensors served elsewhere
    stay served because the other segments do not change.
    """
    p = [np.asarray(q, float) for q in np.asarray(path, float)]
    c = np.asarray(centers, float).reshape(-1, 2)
    r = np.asarray(radii, float).reshape(-1)
    if len(p) <= 2 or len(c) == 0:
        return np.asarray(p)
    rr = r + tol(r)
    tree = cKDTree(c)
    rmax = float(rr.max())
    out = [p[0]]
    i = 1
    while i < len(p) - 1:
        a, u, b = out[-1], p[i], p[i + 1]
        lo = np.minimum(np.minimum(a, u), b) - rmax
        hi = np.maximum(np.maximum(a, u), b) + rmax
        mid = 0.5 * (lo + hi)
        cand = np.asarray(tree.query_ball_point(mid, float(np.linalg.norm(hi - lo)) / 2),
                          dtype=np.int64)
        drop = True
        if cand.size:
            cc, rc = c[cand], rr[cand]
            old = np.minimum(point_segment_distance(cc, a, u), point_segment_distance(cc, u, b))
            need = old <= rc
            if np.any(need):
                new = point_segment_distance(cc[need], a, b)
                drop = bool(np.all(new <= rc[need] - 1e-12 * np.maximum(1.0, rc[need])))
        if not drop:
            out.append(u)
        i += 1
    out.append(p[-1])
    return np.asarray(out)
