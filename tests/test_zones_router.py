"""No-fly zones and the visibility graph router against independent references.

Routes are checked with shapely on the zones as given (buffered by ``buffer_m`` less 1 cm),
distances against a brute-force shortest path over every vertex of the buffered polygons (no
tangent filter, scipy Dijkstra), on random rectangles, convex polygons, L and U shapes,
overlapping zones and a fence with a concave notch, with buffers 0 and 5 m.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from dronemule.errors import InfeasibleError, InputError
from dronemule.planning.core.router import ZoneRouter
from dronemule.planning.core.zones import Zones

SQUARE = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]])


def _rect(rng, c, w, h):
    """A rectangle of sides ``w``, ``h`` centred at ``c``, randomly rotated."""
    a = rng.uniform(0, np.pi)
    rot = np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
    return c + np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2 @ rot


def _convex(rng, c, s):
    """A random convex polygon about ``s`` across centred at ``c``."""
    hull = shapely.MultiPoint(c + rng.normal(0, s / 3, (12, 2))).convex_hull
    return np.asarray(hull.exterior.coords)[:-1]


def _lshape(c, s):
    """An L of size ``s`` at ``c`` (non-convex)."""
    return c + s * np.array([[0, 0], [1, 0], [1, 0.3], [0.3, 0.3], [0.3, 1], [0, 1]])


def _ushape(c, s):
    """A U of size ``s`` at ``c``, its opening up (a pocket)."""
    return c + s * np.array([[0, 0], [1, 0], [1, 1], [0.75, 1], [0.75, 0.25], [0.25, 0.25],
                             [0.25, 1], [0, 1]])


def _instance(seed, buffer_m, fence):
    """Random zones in a 1 km square: rectangles, convex polygons, an L, a U, an overlap and
    circles."""
    rng = np.random.default_rng(seed)
    polys = []
    for _ in range(3):
        polys.append(_rect(rng, rng.uniform(100, 900, 2), *rng.uniform(30, 200, 2)))
    for _ in range(2):
        polys.append(_convex(rng, rng.uniform(100, 900, 2), rng.uniform(50, 200)))
    polys.append(_lshape(rng.uniform(100, 700, 2), rng.uniform(100, 250)))
    u = _ushape(rng.uniform(100, 700, 2), rng.uniform(100, 250))
    polys.append(u[::-1] if seed % 2 else u)      # either orientation
    polys.append(polys[0] + rng.uniform(-40, 40, 2))  # overlaps the first
    for _ in range(2):                                 # circles: long chains of corners
        k = int(rng.integers(12, 48))
        t = np.linspace(0, 2 * np.pi, k, endpoint=False)
        polys.append(rng.uniform(100, 900, 2) + rng.uniform(20, 120) * np.c_[np.cos(t), np.sin(t)])
    fence_ring = None
    if fence:
        fence_ring = np.array([[-50, -50], [1050, -50], [1050, 1050], [600, 1050], [500, 700],
                               [400, 1050], [-50, 1050]], dtype=float)
    return Zones(polygons=tuple(polys), fence=fence_ring, buffer_m=buffer_m)


def _free_points(router, rng, n, lo=-40.0, hi=1040.0):
    """``n`` random allowed points in the largest connected part of the free space."""
    free = shapely.box(lo, lo, hi, hi).difference(router.forbidden)
    main = max(shapely.get_parts(free), key=lambda g: g.area)
    out = np.zeros((0, 2))
    while len(out) < n:
        P = rng.uniform(lo, hi, (4 * n, 2))
        P = P[router.allowed(P) & shapely.intersects_xy(main, P[:, 0], P[:, 1])]
        out = np.vstack([out, P])
    return out[:n]


def _keepout(zones, slack):
    """The zones as given buffered by ``buffer_m - slack`` (shrunk when negative), the fence
    shrunk by the same: what a route may not meet, resp. must stay in (shapely directly)."""
    d = zones.buffer_m - slack
    polys = [shapely.Polygon(p).buffer(d, quad_segs=32) for p in zones.polygons]
    fence = None
    if zones.fence is not None:
        fence = shapely.Polygon(zones.fence).buffer(-d, quad_segs=32)
    return shapely.unary_union(polys), fence


def _brute_distance(router, a, b):
    """Shortest free path over every vertex of ``forbidden``'s rings plus a and b: all pairs,
    blocking against ``forbidden`` shrunk by 1 um, scipy Dijkstra (no tangent filter)."""
    geom = router.forbidden
    box = router._box
    rings = []
    for part in shapely.get_parts(geom):
        for ring in [part.exterior, *part.interiors]:
            if box is not None and ring.bounds == box.bounds:
                continue
            rings.append(np.asarray(ring.coords)[:-1])
    V = np.vstack([a, b, *rings]) if rings else np.vstack([a, b])
    n = len(V)
    i, j = np.triu_indices(n, 1)
    lines = shapely.linestrings(np.stack([V[i], V[j]], axis=1))
    shrunk = geom.buffer(-1e-6)
    ok = ~shapely.intersects(shrunk, lines)
    w = np.maximum(np.hypot(*(V[i] - V[j]).T), 1e-300)
    g = coo_matrix((w[ok], (i[ok], j[ok])), shape=(n, n)).tocsr()
    return dijkstra(g, directed=False, indices=0)[1]


CASES = [(seed, buf, fence) for seed in range(3) for buf in (0.0, 5.0) for fence in (False, True)]


@pytest.mark.parametrize("seed,buf,fence", CASES)
def test_routes_clear_short_and_optimal(seed, buf, fence):
    """Routes avoid the zones as given (less 1 cm), distances are their lengths and equal a
    brute-force shortest path; unblocked pairs get the Euclidean distance."""
    zones = _instance(seed, buf, fence)
    router = zones.router
    rng = np.random.default_rng(100 + seed)
    A, B = _free_points(router, rng, 40), _free_points(router, rng, 40)
    d = router.distances(A, B)
    keep, fence_in = _keepout(zones, 1e-2)
    blk = router.blocked(A, B)
    assert blk.any() and (~blk).any()
    euclid = np.hypot(*(B - A).T)
    assert np.array_equal(d[~blk], euclid[~blk])
    assert np.all(d >= euclid * (1 - 1e-12))
    for k in range(len(A)):
        path = router.route(A[k], B[k])
        assert np.array_equal(path[0], A[k]) and np.array_equal(path[-1], B[k])
        line = shapely.LineString(path)
        assert not line.intersects(keep), (k, path)
        if fence_in is not None:
            assert line.covered_by(fence_in), (k, path)
        assert math.isclose(line.length, d[k], rel_tol=1e-9)
        if blk[k]:
            assert len(path) > 2
        else:
            assert len(path) == 2
    for k in np.flatnonzero(blk)[:12]:
        ref = _brute_distance(router, A[k], B[k])
        assert math.isclose(d[k], ref, rel_tol=1e-6), (k, d[k], ref)


@pytest.mark.parametrize("buf,fence", [(0.0, True), (5.0, True), (5.0, False)])
def test_route_path_and_conflicts(buf, fence):
    """``route_path`` keeps the given points at ``idx`` and its legs are free; ``conflicts``
    finds a leg through a zone (with its length inside) and nothing on the routed path."""
    zones = _instance(7, buf, fence)
    router = zones.router
    P = _free_points(router, np.random.default_rng(5), 12)
    Q, idx = router.route_path(P)
    assert np.array_equal(Q[idx], P)
    assert not np.any(np.all(Q[1:] == Q[:-1], axis=1))
    assert not router.blocked(Q[:-1], Q[1:]).any()
    assert router.conflicts(Q) == []
    total = np.hypot(*np.diff(Q, axis=0).T).sum()
    legs = router.distances(P[:-1], P[1:]).sum()
    assert math.isclose(total, legs, rel_tol=1e-9)
    given = [shapely.Polygon(p) for p in zones.polygons]
    found = router.conflicts(P)
    truth = {}
    for j in range(len(P) - 1):
        line = shapely.LineString(P[j:j + 2])
        for z, poly in enumerate(given):
            x = line.intersection(poly.buffer(-0.5)).length
            if x > 0:
                truth[(j, zones.names[z])] = x
    assert truth, "the instance should have legs through zones"
    got = {(j, n): x for j, n, x in found if n != "fence"}
    assert got.keys() == truth.keys()
    for key, x in truth.items():
        assert math.isclose(got[key], x, rel_tol=1e-9)


def test_conflicts_fence():
    """A leg leaving the fence is reported with the length outside it (grown by 0.5 m)."""
    zones = Zones(polygons=(), fence=SQUARE)
    P = np.array([[50.0, 50.0], [150.0, 50.0], [150.0, 60.0]])
    c = zones.router.conflicts(P)
    assert [(j, n) for j, n, _ in c] == [(0, "fence"), (1, "fence")]
    assert math.isclose(c[0][2], 49.5) and math.isclose(c[1][2], 10.0)
    assert zones.router.conflicts(np.array([[1.0, 1.0], [99.0, 1.0]])) == []


def test_buffer_contains_exact_buffer():
    """Every boundary point of ``forbidden`` is at least ``buffer_m`` from the zones as given
    and, with a fence, at least ``buffer_m`` inside it (also at sharp corners: bevels)."""
    spikes = Zones(polygons=(np.array([[0, 0], [300, 10], [0, 20.0]]),
                             np.array([[400, 0], [500, 0], [450, 1.0]])),
                   fence=np.array([[-100, -100], [600, -100], [600, 200], [300, 30],
                                   [-100, 200.0]]), buffer_m=5.0)
    for zones in (_instance(3, 5.0, False), _instance(3, 5.0, True), spikes):
        router = zones.router
        given = shapely.unary_union([shapely.Polygon(p) for p in zones.polygons])
        fence_line = None if zones.fence is None else shapely.Polygon(zones.fence).exterior
        bnd = shapely.segmentize(router.forbidden.boundary, 0.5)
        pts = shapely.points(shapely.get_coordinates(bnd))
        if router._box is not None:
            pts = pts[shapely.distance(router._box.exterior, pts) > 1.0]
        dz = shapely.distance(given, pts)
        dz = np.minimum(dz, np.inf if fence_line is None else shapely.distance(fence_line, pts))
        assert dz.min() >= 5.0 - 1e-9


def test_no_path_is_inf():
    """A point inside a closed ring of zones has no path out: inf, and route raises."""
    ring = (np.array([[0, 0], [100, 0], [100, 10], [0, 10.0]]),
            np.array([[90, 0], [100, 0], [100, 100], [90, 100.0]]),
            np.array([[0, 90], [100, 90], [100, 100], [0, 100.0]]),
            np.array([[0, 0], [10, 0], [10, 100], [0, 100.0]]))
    router = Zones(polygons=ring, buffer_m=2.0).router
    a, b = np.array([50.0, 50.0]), np.array([200.0, 50.0])
    assert router.allowed(np.array([a, b])).all()
    d = router.distances(np.array([a, a]), np.array([b, [60.0, 40.0]]))
    assert d[0] == np.inf and math.isclose(d[1], math.hypot(10, 10))
    with pytest.raises(InfeasibleError):
        router.route(a, b)
    with pytest.raises(InfeasibleError):
        router.route_path(np.array([b, [200.0, 0.0], a]))
    # the hole of the united zones is free space: routes inside it work
    assert np.isfinite(router.distances(a[None], np.array([[20.0, 80.0]]))).all()


def test_disks():
    """free_region, inscribed_disk, boundary_points and nearest_free give allowed points within
    the disk; an unblocked disk is its own inscribed disk; a disk inside a zone has none."""
    zones = _instance(1, 5.0, True)
    router = zones.router
    rng = np.random.default_rng(9)
    C = rng.uniform(0, 1000, (60, 2))
    R = rng.uniform(5, 80, 60)
    blocked = router.disk_blocked(C, R)
    dist = shapely.distance(router.forbidden, shapely.points(C))
    assert np.array_equal(blocked, dist < R)
    assert blocked.any() and (~blocked).any()
    for c, r, blk in zip(C, R, blocked):
        ins = router.inscribed_disk(c, r)
        if not blk:
            assert ins is not None and np.array_equal(ins[0], c) and ins[1] == r
            continue
        region = router.free_region(c, r)
        if ins is None:
            assert region.is_empty or shapely.maximum_inscribed_circle(region).length < 0.05
            continue
        cc, rr = ins
        assert 1e-2 <= rr <= r
        assert np.hypot(*(cc - c)) + rr <= r * (1 + 1e-12)
        assert shapely.distance(router.forbidden, shapely.Point(cc)) >= rr
        pts = router.boundary_points(c, r, 20)
        assert 10 <= len(pts) <= 40
        assert router.allowed(pts).all()
        assert np.all(np.hypot(*(pts - c).T) <= r)
        p = rng.uniform(-100, 1100, 2)
        q = router.nearest_free(c, r, p)
        assert router.allowed(q[None])[0] and np.hypot(*(q - c)) <= r
        near = shapely.distance(region, shapely.Point(p))
        assert np.hypot(*(q - p)) <= near + 1e-3
    inside = np.asarray(shapely.Polygon(zones.polygons[2]).representative_point().coords)[0]
    assert router.inscribed_disk(inside, 1.0) is None
    assert len(router.boundary_points(inside, 1.0, 10)) == 0


def test_allowed_blocked_and_zone_at():
    """Boundary points are allowed, segments along the boundary are not blocked, segments
    through a zone are; zone_at names the zone as given or the fence."""
    zones = Zones(polygons=(SQUARE, SQUARE + [300.0, 0.0]), names=("a", "b"),
                  fence=np.array([[-100, -100], [500, -100], [500, 300], [-100, 300.0]]))
    router = zones.router
    assert router.allowed(np.array([[0, 50], [50, 50], [200, 50], [600, 0], [-100, 0]])
                          ).tolist() == [True, False, True, False, True]
    A = np.array([[0, 0], [-10, 50], [100, 0], [-50, 150], [-99, 0]], dtype=float)
    B = np.array([[100, 0], [110, 50], [300, 0], [450, 150], [-99, 250]], dtype=float)
    assert router.blocked(A, B).tolist() == [False, True, False, False, False]
    assert router.zone_at([50, 50]) == "a" and router.zone_at([350, 0]) == "b"
    assert router.zone_at([200, 50]) is None and router.zone_at([600, 0]) == "fence"
    d = router.distances(np.array([[-10.0, 50.0]]), np.array([[110.0, 50.0]]))[0]
    assert math.isclose(d, 2 * math.hypot(10, 50) + 100)


def test_zones_validation():
    """Zones validates and freezes its arrays, fills default names, caches the router."""
    closed = np.vstack([SQUARE, SQUARE[:1]])
    z = Zones(polygons=(closed[::-1],), fence=SQUARE * 10 - 300)
    assert z.names == ("zone 1",) and z.polygons[0].shape == (4, 2)
    assert not z.polygons[0].flags.writeable and not z.fence.flags.writeable
    assert z and not Zones(polygons=()) and Zones(polygons=(), fence=SQUARE)
    assert z.router is z.router and isinstance(z.router, ZoneRouter)
    z5 = z.with_buffer(5.0)
    assert z5.buffer_m == 5.0 and z5.router is not z.router and z.with_buffer(0) is z
    back = pickle.loads(pickle.dumps(z5))
    assert back._router is None and back.names == z5.names and back.buffer_m == 5.0
    assert np.array_equal(back.router.vertices, z5.router.vertices)
    with pytest.raises(InputError, match="bow"):
        Zones(polygons=(np.array([[0, 0], [1, 1], [1, 0], [0, 1.0]]),), names=("bow",))
    with pytest.raises(InputError, match="3 distinct"):
        Zones(polygons=(np.array([[0, 0], [1, 1], [0, 0.0]]),))
    with pytest.raises(InputError, match="finite"):
        Zones(polygons=(np.array([[0, 0], [1, np.nan], [1, 0.0]]),))
    with pytest.raises(InputError):
        Zones(polygons=(SQUARE,), names=("a", "b"))
    with pytest.raises(InputError):
        Zones(polygons=(SQUARE,), buffer_m=-1.0)
    with pytest.raises(InputError, match="fence"):
        Zones(polygons=(), fence=np.array([[0, 0], [1, 1], [1, 0], [0, 1.0]]))


def test_blocked_matches_shapely():
    """The grid kernel of ``blocked`` agrees with shapely on ``forbidden`` shrunk by 1 cm, for
    random segments, segments along the boundary, between corners and of zero length."""
    for fence in (False, True):
        router = _instance(4, 5.0, fence).router
        rng = np.random.default_rng(11)
        A = rng.uniform(-100, 1100, (3000, 2))
        B = np.where(rng.random((3000, 1)) < 0.5, rng.uniform(-100, 1100, (3000, 2)),
                     A + rng.normal(0, 30, (3000, 2)))
        V = router.vertices
        i, j = rng.integers(0, len(V), (2, 2000))
        A = np.vstack([A, V[i], V, A[:50]])
        B = np.vstack([B, V[j], np.roll(V, -1, axis=0), A[:50]])
        lines = shapely.linestrings(np.stack([A, B], axis=1))
        ref = shapely.intersects(router.forbidden.buffer(-1e-2), lines)
        if router._box is not None:
            ref |= ~shapely.contains_xy(router._box, A[:, 0], A[:, 1])
        got = router.blocked(A, B)
        assert (got != ref).sum() <= 2, np.flatnonzero(got != ref)
        # consecutive corners of one ring: along the boundary, never blocked
        ring = np.asarray(shapely.get_parts(router.forbidden)[0].exterior.coords)
        if router._box is None:
            assert not router.blocked(ring[:-1], ring[1:]).any()


def test_far_coordinates_and_empty():
    """Distances do not change when the instance moves to UTM-like coordinates; zones without
    polygons or fence block nothing."""
    zones = _instance(2, 5.0, True)
    off = np.array([512_345.0, 5_412_345.0])
    moved = Zones(polygons=tuple(p + off for p in zones.polygons), fence=zones.fence + off,
                  buffer_m=5.0)
    rng = np.random.default_rng(4)
    A, B = _free_points(zones.router, rng, 30), _free_points(zones.router, rng, 30)
    d0 = zones.router.distances(A, B)
    d1 = moved.router.distances(A + off, B + off)
    assert np.allclose(d0, d1, rtol=1e-7, atol=1e-6)
    assert moved.router.conflicts(moved.router.route_path(np.vstack([A, B]) + off)[0]) == []
    empty = Zones(polygons=()).router
    assert not empty.blocked(A, B).any() and np.array_equal(empty.distances(A, B),
                                                            np.hypot(*(B - A).T))
    assert empty.allowed(A).all() and empty.zone_at(A[0]) is None
    assert empty.conflicts(np.vstack([A, B])) == []


def test_degenerate_queries():
    """Zero-length legs, legs from a corner along an edge, points inside a zone (inf)."""
    router = Zones(polygons=(SQUARE,), buffer_m=0.0).router
    a = np.array([[-5.0, 50.0]])
    assert router.distances(a, a)[0] == 0.0
    assert router.distances(np.array([[0.0, 0.0]]), np.array([[100.0, 0.0]]))[0] == 100.0
    d = router.distances(np.array([[0.0, 0.0]]), np.array([[100.0, 100.0]]))[0]
    assert math.isclose(d, 200.0)
    assert router.distances(np.array([[50.0, 50.0]]), a)[0] == np.inf
    Q, idx = router.route_path(np.array([[-5.0, 50.0], [-5.0, 50.0], [105.0, 50.0]]))
    assert idx.tolist() == [0, 1, 4] and math.isclose(
        np.hypot(*np.diff(Q, axis=0).T).sum(), 2 * math.hypot(5, 50) + 100)


def test_lone_circle():
    """One circle: its corners form a pure cycle of the graph (one hub); paths around either
    side of it, and between points near its boundary, equal the brute force."""
    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    router = Zones(polygons=(100 * np.c_[np.cos(t), np.sin(t)],), buffer_m=5.0).router
    assert len(router.hubs) == 1
    rng = np.random.default_rng(2)
    ang = rng.uniform(0, 2 * np.pi, (2, 20))
    rad = rng.uniform(110, 300, (2, 20))
    A = np.c_[rad[0] * np.cos(ang[0]), rad[0] * np.sin(ang[0])]
    B = np.c_[rad[1] * np.cos(ang[1]), rad[1] * np.sin(ang[1])]
    d = router.distances(A, B)
    for k in np.flatnonzero(router.blocked(A, B)):
        assert math.isclose(d[k], _brute_distance(router, A[k], B[k]), rel_tol=1e-9)
        assert math.isclose(shapely.LineString(router.route(A[k], B[k])).length, d[k],
                            rel_tol=1e-9)


def test_too_complex(monkeypatch):
    """A visibility graph with more hubs than the all-pairs matrices may hold is refused."""
    from dronemule.planning.core import router as router_module
    monkeypatch.setattr(router_module, "MAX_HUBS", 0)
    with pytest.raises(InputError, match="too complex"):
        Zones(polygons=(SQUARE,)).router  # noqa: B018
