"""Assumption A1: in-range length of the flight polyline per sensor against V T_c."""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dronemule.energy import upload as a1check
from dronemule.energy.upload import a1_check, segment_disk_length
from dronemule.energy.model import UavParams, transmit_time
from dronemule.errors import InputError


def reference(path, centers, radii) -> np.ndarray:
    """All pairs, chord formula: perpendicular foot, half-chord sqrt(R^2 - d^2), clipped."""
    path = np.asarray(path, float).reshape(-1, 2)
    a, b = path[:-1], path[1:]
    L = np.hypot(*(b - a).T)
    a, b, L = a[L > 0], b[L > 0], L[L > 0]
    u = (b - a) / L[:, None]
    out = np.zeros(len(centers))
    for i, (c, rad) in enumerate(zip(np.asarray(centers, float),
                                     np.broadcast_to(radii, len(centers)))):
        s = np.einsum("ij,ij->i", c - a, u)
        d2 = ((c - a)[:, 0] * u[:, 1] - (c - a)[:, 1] * u[:, 0]) ** 2   # cross product
        h = np.sqrt(np.maximum(rad * rad - d2, 0.0))
        piece = np.clip(np.minimum(L, s + h) - np.maximum(0.0, s - h), 0.0, None)
        out[i] = float(np.sum(np.where(d2 < rad * rad, piece, 0.0)))
    return out


def test_segment_disk_length_cases():
    c, R = (0.0, 0.0), 5.0
    assert segment_disk_length((-10, 0), (10, 0), c, R) == pytest.approx(10.0)      # diameter
    assert segment_disk_length((-10, 3), (10, 3), c, R) == pytest.approx(8.0)       # chord
    assert segment_disk_length((-10, 5), (10, 5), c, R) == 0.0                      # tangent
    assert segment_disk_length((-10, 6), (10, 6), c, R) == 0.0                      # miss
    assert segment_disk_length((0, 0), (10, 0), c, R) == pytest.approx(5.0)         # from inside
    assert segment_disk_length((-1, 0), (1, 0), c, R) == pytest.approx(2.0)         # all inside
    assert segment_disk_length((6, 0), (10, 0), c, R) == 0.0                        # line hits, segment not
    assert segment_disk_length((1, 1), (1, 1), c, R) == 0.0                         # degenerate
    v = segment_disk_length(np.zeros((3, 2)) + [-10, 0], np.zeros((3, 2)) + [10, 0],
                            np.zeros((3, 2)), np.array([1.0, 2.0, 0.0]))
    assert v == pytest.approx([2.0, 4.0, 0.0])


def test_a1_check_defaults_and_flags():
    speed, tc = UavParams().speed_mps, transmit_time()
    needed = speed * tc
    assert needed == pytest.approx(23.02, abs=0.01)
    path = [(-1000, 0), (1000, 0)]
    centers = [(0, 0), (0, 99.9), (0, 100), (0, 300)]
    out = a1_check(path, centers, [100, 100, 100, 100], speed, tc)
    assert [set(d) for d in out] == [{"in_range_m", "needed_m", "ok"}] * 4
    assert out[0]["in_range_m"] == pytest.approx(200.0) and out[0]["ok"]
    assert out[1]["in_range_m"] == pytest.approx(2 * math.sqrt(100 ** 2 - 99.9 ** 2))
    assert out[1]["in_range_m"] < needed and not out[1]["ok"]
    assert out[2]["in_range_m"] == 0.0 and not out[2]["ok"]                # tangent
    assert out[3]["in_range_m"] == 0.0 and not out[3]["ok"]
    assert all(d["needed_m"] == pytest.approx(needed) for d in out)


def test_boundary_collection_point_has_zero_in_range_length():
    """A path that only touches the disk at a boundary vertex (what the paper's planner
    produces) violates A1 whenever V T_c > 0."""
    r = 1000.0
    top = (0.0, 5000.0 - r)
    out = a1_check([(-10_000, 0), top, (10_000, 0)], [(0, 5000)], [r], 16.7, 1.38)
    assert out[0]["in_range_m"] == pytest.approx(0.0, abs=1e-6) and not out[0]["ok"]
    assert a1_check([(-10_000, 0), top, (10_000, 0)], [(0, 5000)], [r], 16.7, 0.0)[0]["ok"]


def test_passes_add_up_and_exact_threshold():
    path = [(-10, 0), (10, 0), (3, 1), (3, -1)]                 # three passes through the disk
    out = a1_check(path, [(0, 0)], 5.0, 1.0, 0.0)
    # diameter + the return leg from the rim to (3, 1) (t^2 + 2 t (p.u) + |p|^2 - 25 = 0 with
    # p = (3, 1), u = (7, -1)/sqrt(50)) + the leg (3, 1) -> (3, -1), all inside
    pu = 20 / math.sqrt(50)
    back = -pu + math.sqrt(pu * pu + 15)
    expected = 10.0 + back + 2.0
    assert out[0]["in_range_m"] == pytest.approx(expected)
    assert a1_check(path, [(0, 0)], 5.0, 1.0, expected)[0]["ok"]          # equality counts
    assert not a1_check(path, [(0, 0)], 5.0, 1.0, expected * 1.001)[0]["ok"]


def test_degenerate_inputs():
    assert a1_check(np.zeros((0, 2)), [(0, 0)], 1.0, 1.0, 1.0)[0]["in_range_m"] == 0.0
    assert a1_check([(0, 0)], [(0, 0)], 1.0, 1.0, 0.0) == [
        {"in_range_m": 0.0, "needed_m": 0.0, "ok": True}]
    assert a1_check([(0, 0), (0, 0), (3, 0)], [(0, 0)], [1.0], 1.0, 1.0)[0]["in_range_m"] == \
        pytest.approx(1.0)
    assert a1_check([(0, 0), (1, 0)], np.zeros((0, 2)), [], 1.0, 1.0) == []
    assert a1_check([(-1, 0), (1, 0)], [(0, 0)], [0.0], 1.0, 1.0)[0]["in_range_m"] == 0.0


@pytest.mark.parametrize("kw", [dict(path=[(0, 0, 0)]), dict(centers=[(0,)]),
                                dict(radii=[-1.0]), dict(radii=[1.0, 2.0]),
                                dict(speed_mps=-1.0), dict(t_c_s=math.nan),
                                dict(path=[(0, 0), (math.inf, 0)])])
def test_bad_inputs(kw):
    args = dict(path=[(0, 0), (1, 0)], centers=[(0, 0)], radii=[1.0], speed_mps=1.0, t_c_s=1.0)
    args.update(kw)
    with pytest.raises(InputError):
        a1_check(**args)


def reference_decimal(path, centers, radii) -> list[float]:
    """All pairs in 60-digit decimal arithmetic, quadratic |a + t (b - a) - c|^2 = R^2."""
    out = []
    with localcontext() as ctx:
        ctx.prec = 60
        for (cx, cy), rad in zip(centers, radii):
            cx, cy, rad = Decimal(cx), Decimal(cy), Decimal(rad)
            tot = Decimal(0)
            for (ax, ay), (bx, by) in zip(path[:-1], path[1:]):
                ax, ay, bx, by = map(Decimal, (ax, ay, bx, by))
                dx, dy, fx, fy = bx - ax, by - ay, ax - cx, ay - cy
                qa = dx * dx + dy * dy
                if qa == 0:
                    continue
                qb = fx * dx + fy * dy
                disc = qb * qb - qa * (fx * fx + fy * fy - rad * rad)
                if disc <= 0:
                    continue
                t1 = max(Decimal(0), (-qb - disc.sqrt()) / qa)
                t2 = min(Decimal(1), (-qb + disc.sqrt()) / qa)
                if t2 > t1:
                    tot += (t2 - t1) * qa.sqrt()
            out.append(float(tot))
    return out


coords = st.floats(-1000, 1000, allow_nan=False)


@settings(max_examples=80, deadline=None)
@given(path=st.lists(st.tuples(coords, coords), min_size=0, max_size=12),
       disks=st.lists(st.tuples(coords, coords, st.floats(0, 600)), min_size=1, max_size=10))
def test_matches_all_pairs_reference(path, disks):
    centers = [(x, y) for x, y, _ in disks]
    radii = [r for _, _, r in disks]
    out = a1_check(np.array(path, float).reshape(-1, 2), centers, radii, 10.0, 2.0)
    ref = reference_decimal(path, centers, radii)
    assert [d["in_range_m"] for d in out] == pytest.approx(ref, rel=1e-9, abs=1e-9)
    assert [d["ok"] for d in out] == [x + 1e-6 >= 20.0 for x in ref] or \
        any(abs(x - 20.0) < 1e-6 for x in ref)


def test_large_input_uses_prefilter(monkeypatch):
    rng = np.random.default_rng(5)
    steps = rng.normal(0, 150, (20_000, 2))
    path = np.cumsum(steps, axis=0)                           # a long random walk
    lo, hi = path.min(axis=0), path.max(axis=0)
    centers = rng.uniform(lo, hi, (20_000, 2))
    radii = rng.uniform(0, 400, 20_000)
    pairs = []
    real = a1check.segment_disk_length

    def counting(a, b, c, r):
        pairs.append(len(np.atleast_1d(r)))
        return real(a, b, c, r)

    monkeypatch.setattr(a1check, "segment_disk_length", counting)
    out = a1_check(path, centers, radii, 16.7, 1.38)
    n_pairs = sum(pairs)
    assert n_pairs < 0.002 * len(centers) * (len(path) - 1)          # far from N * P
    # exact on a sample, against the all-pairs reference
    idx = rng.choice(len(centers), 40, replace=False)
    ref = reference(path, centers[idx], radii[idx])
    assert [out[i]["in_range_m"] for i in idx] == pytest.approx(ref, rel=1e-7, abs=1e-6)


def test_long_segments_with_small_disks():
    rng = np.random.default_rng(2)
    path = rng.uniform(0, 50_000, (30, 2))                    # 30 very long legs
    centers = rng.uniform(0, 50_000, (500, 2))
    radii = rng.uniform(0, 300, 500)
    out = a1_check(path, centers, radii, 16.7, 1.38)
    ref = reference(path, centers, radii)
    assert [d["in_range_m"] for d in out] == pytest.approx(ref, rel=1e-7, abs=1e-6)
