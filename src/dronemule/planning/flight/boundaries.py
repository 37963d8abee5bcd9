"""Intersections of disks: common points and the arcs that bound them (paper, Theorem 2).

The paper's method collects a cluster of sensors at one point of the intersection of their
disks; :func:`common_point` decides whether that intersection is empty (exactly, from O(k^2)
candidates), :func:`intersection_boundary` finds the arcs bounding it and
:func:`boundary_candidates` spreads the method's K candidate points over them. Circle
crossings and point membership come from the core (:mod:`dronemule.planning.core.geometry`):
membership is the planners' strict predicate, inside the final check's tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.geometry import circle_crossings, in_disks


def circle_intersections(c1: np.ndarray, r1: float, c2: np.ndarray, r2: float) -> np.ndarray:
    """Intersection points (0, 1 or 2 rows) of the circles ``(c1, r1)`` and ``(c2, r2)``."""
    k, ax, ay, bx, by = circle_crossings(float(c1[0]), float(c1[1]), float(r1),
                                         float(c2[0]), float(c2[1]), float(r2))
    return np.array([[ax, ay], [bx, by]])[:k]


def in_all_disks(x: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> bool:
    """Whether the point ``x`` lies in every disk (the planners' predicate ``seg_covers``)."""
    return bool(np.all(in_disks(x, centers, radii, search=True)))


def common_point(centers: np.ndarray, radii: np.ndarray) -> np.ndarray | None:
    """A point common to all disks, or None when their intersection is empty.

    The intersection, when not empty, is compact and convex, so it has a leftmost point;
    that point is the leftmost point of one disk or a crossing of two circles. Checking
    these O(k^2) candidates decides emptiness exactly (Helly-free, no pairwise shortcut).
    """
    c = np.asarray(centers, float).reshape(-1, 2)
    r = np.asarray(radii, float).reshape(-1)
    k = len(r)
    if k == 0:
        return None
    cands = [c[i] - np.array([r[i], 0.0]) for i in range(k)]
    for i in range(k):
        for j in range(i + 1, k):
            cands.extend(circle_intersections(c[i], r[i], c[j], r[j]))
    # move to a more central point of the intersection (still feasible): average of the
    # feasible candidates is inside the convex intersection
    feas = [x for x in cands if in_all_disks(x, c, r)]
    if not feas:
        return None
    return np.mean(feas, axis=0)


@dataclass(frozen=True)
class Arc:
    """An arc of the circle ``(center, radius)`` from angle ``theta0`` over ``span`` radians."""

    center: tuple[float, float]
    radius: float
    theta0: float
    span: float

    @property
    def length(self) -> float:
        """Arc length in metres."""
        return self.radius * self.span

    def points(self, k: int) -> np.ndarray:
        """``k`` equally spaced points on the arc (the endpoints for a partial arc included)."""
        if k <= 0:
            return np.empty((0, 2))
        if self.span >= 2 * np.pi - 1e-12:
            th = self.theta0 + 2 * np.pi * np.arange(k) / k
        elif k == 1:
            th = np.array([self.theta0 + self.span / 2])
        else:
            th = self.theta0 + self.span * np.arange(k) / (k - 1)
        return np.column_stack([self.center[0] + self.radius * np.cos(th),
                                self.center[1] + self.radius * np.sin(th)])


def intersection_boundary(centers: np.ndarray, radii: np.ndarray) -> list[Arc]:
    """Arcs that bound the intersection of the disks (empty list if it is empty or a point).

    For each circle the crossings with the other circles cut it into arcs; an arc belongs to
    the boundary when its midpoint lies in every other disk.
    """
    c = np.asarray(centers, float).reshape(-1, 2)
    r = np.asarray(radii, float).reshape(-1)
    k = len(r)
    arcs: list[Arc] = []
    # identical disks would each contribute the same arcs: keep the first of equal ones
    keep: list[int] = []
    for i in range(k):
        if not any(np.allclose(c[i], c[j]) and np.isclose(r[i], r[j]) for j in keep):
            keep.append(i)
    c, r = c[keep], r[keep]
    k = len(r)
    for i in range(k):
        if r[i] == 0.0:
            continue
        others = [j for j in range(k) if j != i]
        angles = []
        for j in others:
            for x in circle_intersections(c[i], r[i], c[j], r[j]):
                angles.append(np.arctan2(x[1] - c[i][1], x[0] - c[i][0]) % (2 * np.pi))
        oc, orr = c[others], r[others]
        if not angles:
            probe = c[i] + np.array([r[i], 0.0])
            if in_all_disks(probe, oc, orr):
                arcs.append(Arc((c[i][0], c[i][1]), float(r[i]), 0.0, 2 * np.pi))
            continue
        a = np.unique(np.round(np.sort(np.asarray(angles)), 15))
        nxt = np.append(a[1:], a[0] + 2 * np.pi)
        for t0, t1 in zip(a, nxt):
            if t1 - t0 <= 1e-12:
                continue
            mid = 0.5 * (t0 + t1)
            probe = c[i] + r[i] * np.array([np.cos(mid), np.sin(mid)])
            if in_all_disks(probe, oc, orr):
                arcs.append(Arc((c[i][0], c[i][1]), float(r[i]), float(t0), float(t1 - t0)))
    return arcs


def boundary_candidates(centers: np.ndarray, radii: np.ndarray, k: int) -> np.ndarray:
    """``k`` candidate points on the boundary of the intersection of the disks.

    Points are shared among the boundary arcs in proportion to their lengths (at least one
    per arc), which follows the paper's Pseudocode 1 for a cluster. A degenerate region (a
    point, or radius 0) gives that single point.
    """
    c = np.asarray(centers, float).reshape(-1, 2)
    r = np.asarray(radii, float).reshape(-1)
    if len(r) == 1:
        if r[0] == 0.0:
            return c[:1].copy()
        return Arc((c[0][0], c[0][1]), float(r[0]), 0.0, 2 * np.pi).points(k)
    arcs = intersection_boundary(c, r)
    total = sum(a.length for a in arcs)
    if not arcs or total <= 0.0:
        p = common_point(c, r)
        return np.empty((0, 2)) if p is None else p[None, :]
    counts = [max(1, int(round(k * a.length / total))) for a in arcs]
    pts = np.vstack([a.points(m) for a, m in zip(arcs, counts)])
    # drop repeated arc endpoints
    _, idx = np.unique(np.round(pts, 9), axis=0, return_index=True)
    return pts[np.sort(idx)]
