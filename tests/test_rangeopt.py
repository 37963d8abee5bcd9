"""Optimal range: real small planners (closed form / brute force), a noisy planner, output files."""

from __future__ import annotations

import csv
import json
import math
import random
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import example, HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from dronemule import energy as en
from dronemule.energy.model import CostParams, RadioParams, Scenario, UavParams
from dronemule.errors import InfeasibleError, InputError
from dronemule.plotting.range_figure import plot_range
from dronemule.energy.rangeopt import CURVE_COLUMNS, RangeResult, optimize_range, write_range_curve_csv


# --------------------------------------------------------------------------- planners
@dataclass(frozen=True)
class Sol:
    """A planned path: the collection points and the range it was planned for."""

    points: tuple[tuple[float, float], ...]
    r: float
    length: float


def path_length(a, pts, b) -> float:
    seq = [np.asarray(a, float), *[np.asarray(p, float) for p in pts], np.asarray(b, float)]
    return float(sum(np.hypot(*(q - p)) for p, q in zip(seq, seq[1:])))


class SymmetricPlanner:
    """One sensor at (0, H) between (-L, 0) and (L, 0): D(r) = 2 sqrt(L^2 + max(H - r, 0)^2).

    The smallest ellipse with foci (-L, 0), (L, 0) touching the disk touches it at (0, H - r)
    (its top vertex), so the optimum is in closed form.
    """

    def __init__(self, half_len: float, height: float) -> None:
        self.L, self.H = half_len, height
        self.calls: list[tuple[float, Sol | None]] = []

    def exact(self, r):
        return 2.0 * np.hypot(self.L, np.maximum(self.H - np.asarray(r, float), 0.0))

    def __call__(self, r: float, warm: Sol | None) -> tuple[float, Sol]:
        self.calls.append((r, warm))
        y = max(self.H - r, 0.0)
        sol = Sol(((0.0, y),), r, path_length((-self.L, 0), [(0, y)], (self.L, 0)))
        return sol.length, sol


class OneSensorBruteForce:
    """One sensor anywhere: exact straight line if it crosses the disk, else the best boundary
    point (Lemma 1) by a dense angle scan refined with a bounded scalar search."""

    def __init__(self, a, b, c) -> None:
        self.a, self.b, self.c = (np.asarray(v, float) for v in (a, b, c))

    def __call__(self, r: float, warm: Sol | None) -> tuple[float, Sol]:
        a, b, c = self.a, self.b, self.c
        ab = b - a
        t = float(np.clip(np.dot(c - a, ab) / np.dot(ab, ab), 0.0, 1.0))
        foot = a + t * ab
        if np.hypot(*(foot - c)) <= r:
            best = Sol((tuple(foot),), r, float(np.hypot(*ab)))
        else:
            f = lambda th: float(np.hypot(*(a - c - r * np.array([np.cos(th), np.sin(th)])))
                                 + np.hypot(*(b - c - r * np.array([np.cos(th), np.sin(th)]))))
            th = np.linspace(-np.pi, np.pi, 721)
            pts = c + r * np.c_[np.cos(th), np.sin(th)]
            vals = np.hypot(*(pts - a).T) + np.hypot(*(pts - b).T)
            i = int(np.argmin(vals))
            res = minimize_scalar(f, bounds=(th[max(i - 1, 0)], th[min(i + 1, 720)]),
                                  method="bounded", options={"xatol": 1e-10})
            x = float(res.x) if res.fun < vals[i] else float(th[i])
            p = c + r * np.array([np.cos(x), np.sin(x)])
            best = Sol((tuple(p),), r, path_length(a, [p], b))
        if warm is not None and warm.length < best.length:
            best = warm
        return best.length, best


class TwoSensorBruteForce:
    """Two sensors: both visiting orders, K boundary points per disk, exact DP over them
    (plus the centres at r = 0). Quantisation makes D(r) slightly noisy; warm keeps it honest."""

    def __init__(self, a, b, c1, c2, k: int = 180) -> None:
        self.a, self.b = np.asarray(a, float), np.asarray(b, float)
        self.c = [np.asarray(c1, float), np.asarray(c2, float)]
        th = np.linspace(0, 2 * np.pi, k, endpoint=False)
        self.u = np.c_[np.cos(th), np.sin(th)]

    def __call__(self, r: float, warm: Sol | None) -> tuple[float, Sol]:
        best = None
        for i, j in ((0, 1), (1, 0)):
            p = self.c[i] + r * self.u
            q = self.c[j] + r * self.u
            tot = (np.hypot(*(p - self.a).T)[:, None]
                   + np.hypot(p[:, None, 0] - q[None, :, 0], p[:, None, 1] - q[None, :, 1])
                   + np.hypot(*(q - self.b).T)[None, :])
            m, n = np.unravel_index(int(np.argmin(tot)), tot.shape)
            if best is None or tot[m, n] < best.length:
                best = Sol((tuple(p[m]), tuple(q[n])), r, float(tot[m, n]))
        if warm is not None and warm.length < best.length:
            best = warm
        return best.length, best


def cost_dense(planner_exact, lo, hi, n, radio=None, uav=None, cost_params=None, m=200_001):
    r = np.linspace(lo, hi, m)
    c = en.cost(r, planner_exact(r), n, radio, uav, cost_params)
    i = int(np.argmin(c))
    return float(r[i]), float(c[i])


# --------------------------------------------------------------------------- closed form
def test_symmetric_closed_form_interior_optimum():
    pl = SymmetricPlanner(10_000.0, 15_000.0)
    res = optimize_range(pl, 1, tol_m=0.5)
    exact_uav = 15_000.0 - math.sqrt(15_000.0 ** 2 - 10_000.0 ** 2)       # D(r) = D_max
    assert exact_uav <= res.r_uav_min_m <= exact_uav + 0.5
    assert res.r_s_max_m == pytest.approx(en.r_s_max(RadioParams()))
    assert res.feasible
    r_ref, c_ref = cost_dense(pl.exact, exact_uav, res.r_s_max_m, 1)
    assert res.r_uav_min_m < r_ref < res.r_s_max_m                     # truly interior
    assert res.r_star_m == pytest.approx(r_ref, abs=5.0)
    assert res.cost_j == pytest.approx(c_ref, rel=1e-7)
    assert res.cost_j <= c_ref * (1 + 1e-9) + 1e-9
    assert res.distance_m == pytest.approx(float(pl.exact(res.r_star_m)), rel=1e-12)
    assert res.e_uav_j == pytest.approx(float(en.uav_energy(res.distance_m)))
    assert res.e_sensors_j == pytest.approx(float(en.sensor_energy(res.r_star_m)))
    assert res.cost_j == pytest.approx(1e6 * res.e_sensors_j + res.e_uav_j)
    assert res.solution.r <= res.r_star_m and res.solution.length == res.distance_m
    assert res.solution_r_m == res.solution.r


def test_r_uav_zero_when_direct_flight_fits():
    pl = SymmetricPlanner(10_000.0, 5_000.0)      # D(0) = 22.4 km < 30 km
    res = optimize_range(pl, 1)
    assert res.r_uav_min_m == 0.0
    r_ref, c_ref = cost_dense(pl.exact, 0.0, res.r_s_max_m, 1)
    assert res.r_star_m == pytest.approx(r_ref, abs=5.0)
    assert res.cost_j == pytest.approx(c_ref, rel=1e-7)


def test_lambda_zero_pushes_r_star_to_r_s_max_and_huge_lambda_to_r_uav():
    pl = SymmetricPlanner(10_000.0, 15_000.0)
    res = optimize_range(pl, 1, cost_params=CostParams(lam=0.0), tol_m=0.1)
    assert res.r_star_m == pytest.approx(res.r_s_max_m, abs=0.1)
    res = optimize_range(pl, 1, cost_params=CostParams(lam=1e12), tol_m=0.1)
    assert res.r_star_m == res.r_uav_min_m


def test_sum_term_equals_per_sensor_with_scaled_bits():
    pl = SymmetricPlanner(10_000.0, 15_000.0)
    a = optimize_range(pl, 8, radio=RadioParams(bits=4e5), tol_m=0.1)
    b = optimize_range(pl, 8, scenario=Scenario(radio=RadioParams(bits=5e4),
                                                cost=CostParams(sensor_term="sum")), tol_m=0.1)
    assert a.r_star_m == pytest.approx(b.r_star_m, abs=0.5)
    assert a.cost_j == pytest.approx(b.cost_j, rel=1e-9)


def test_rotary_model_and_c0():
    pl = SymmetricPlanner(10_000.0, 15_000.0)
    u = UavParams(model="rotary", c0_mode="match_emax")
    res = optimize_range(pl, 1, uav=u, tol_m=0.5)
    # with c0 = c D_max - E_max the battery limit is again D <= D_max
    exact_uav = 15_000.0 - math.sqrt(15_000.0 ** 2 - 10_000.0 ** 2)
    assert exact_uav <= res.r_uav_min_m <= exact_uav + 0.5
    r_ref, c_ref = cost_dense(pl.exact, exact_uav, res.r_s_max_m, 1, uav=u)
    assert res.cost_j == pytest.approx(c_ref, rel=1e-7)
    assert res.params["derived"]["uav"]["c0_j"] == pytest.approx(54_133, abs=1)


def test_sweep_is_increasing_warm_started_and_extends_beyond_r_s():
    pl = SymmetricPlanner(10_000.0, 15_000.0)
    res = optimize_range(pl, 1, n_grid=21)
    n_pts = res.params["sweep"]["n_grid"]               # 21 grid points (+ r_s* unless on it)
    assert n_pts in (21, 22)
    grid_calls = [r for r, _ in pl.calls[:n_pts]]
    assert grid_calls == sorted(grid_calls) and grid_calls[0] == 0.0
    assert pl.calls[0][1] is None
    for r, warm in pl.calls[1:]:                        # warm: a solution from a smaller r
        assert warm is not None and warm.r < r
    rs = [row.r_m for row in res.curve]
    assert rs == sorted(rs) and max(rs) > res.r_s_max_m
    assert res.r_s_max_m in rs and res.r_uav_min_m in rs and res.r_star_m in rs
    assert res.planner_calls == len(res.curve) == len(pl.calls)
    assert [row.feasible for row in res.curve] == \
        [res.r_uav_min_m <= r <= res.r_s_max_m for r in rs]


# --------------------------------------------------------------------------- brute force
def test_one_sensor_brute_force_matches_symmetric_closed_form():
    bf = OneSensorBruteForce((-10_000, 0), (10_000, 0), (0, 15_000))
    sym = SymmetricPlanner(10_000.0, 15_000.0)
    for r in (0.0, 2_000.0, 7_000.0, 16_000.0):
        assert bf(r, None)[0] == pytest.approx(float(sym.exact(r)), rel=1e-9)
    a = optimize_range(bf, 1, tol_m=0.5)
    b = optimize_range(sym, 1, tol_m=0.5)
    assert a.r_star_m == pytest.approx(b.r_star_m, abs=5.0)
    assert a.cost_j == pytest.approx(b.cost_j, rel=1e-7)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cx=st.floats(-5_000, 25_000), cy=st.floats(-12_000, 12_000),
       snr_db=st.sampled_from([0.0, 6.0, 15.0]))
@example(cx=-964.875, cy=0.0, snr_db=0.0)  # a kink at the straight line (found by CI)
def test_one_sensor_random_geometry_r_star_inside_interval(cx, cy, snr_db):
    """Default geometry of the note: u0 = (0, 10) km, u_{N+1} = (20, 10) km."""
    bf = OneSensorBruteForce((0, 10_000), (20_000, 10_000), (cx, 10_000 + cy))
    rp = RadioParams(snr_target_db=snr_db)
    try:
        res = optimize_range(bf, 1, radio=rp, n_grid=25, tol_m=2.0)
    except InfeasibleError as e:
        r = e.result                                    # type: ignore[attr-defined]
        assert not r.feasible and r.r_uav_min_m > r.r_s_max_m
        return
    assert res.r_uav_min_m <= res.r_star_m <= res.r_s_max_m
    assert res.e_uav_j <= UavParams().e_max_j
    # refinement beats every point of the coarse grid inside the interval
    inside = [row.cost_j for row in res.curve if row.feasible]
    assert res.cost_j == min(inside)
    # the minimum is genuine: compare with a fine scan of the same planner
    rr = np.linspace(res.r_uav_min_m, res.r_s_max_m, 400)
    d = np.array([bf(float(x), None)[0] for x in rr])
    cs = en.cost(rr, d, 1, rp)
    k = int(np.argmin(cs))
    # r* is located to tol_m = 2 m: allow what the cost changes within 2 m of the scan's
    # minimiser (at a kink of D(r), e.g. where the path becomes the straight line, that is
    # the slope times 2 m; on a smooth minimum next to nothing)
    near = np.clip(rr[k] + np.array([-2.0, 2.0]), res.r_uav_min_m, res.r_s_max_m)
    c_near = en.cost(near, np.array([bf(float(x), None)[0] for x in near]), 1, rp)
    allow = float(np.max(np.abs(c_near - cs[k])))
    assert res.cost_j <= float(cs[k]) + allow + 1e-9 * float(cs[k])


def test_two_sensor_brute_force():
    tp = TwoSensorBruteForce((0, 10_000), (20_000, 10_000), (6_000, 19_000), (14_000, 1_000))
    res = optimize_range(tp, 2, n_grid=31, tol_m=2.0)
    d = [row.distance_m for row in res.curve]
    assert all(x >= y for x, y in zip(d, d[1:]))
    assert res.r_uav_min_m > 0 and res.r_uav_min_m <= res.r_star_m <= res.r_s_max_m
    # D at r = 0 is the exact fixed-end TSP over the centres (up to the two orders)
    a, b = (0, 10_000), (20_000, 10_000)
    d0 = min(path_length(a, [(6_000, 19_000), (14_000, 1_000)], b),
             path_length(a, [(14_000, 1_000), (6_000, 19_000)], b))
    assert res.curve[0].distance_m == pytest.approx(d0)
    # the solution at r* has length D(r*), fits the battery, and visits both disks at r*
    pts = res.solution.points
    assert path_length(a, pts, b) == pytest.approx(res.distance_m)
    assert res.distance_m <= UavParams().d_max_m + 1e-6
    c1, c2 = (6_000, 19_000), (14_000, 1_000)
    gap = min(max(np.hypot(pts[0][0] - p[0], pts[0][1] - p[1]),
                  np.hypot(pts[1][0] - q[0], pts[1][1] - q[1])) for p, q in ((c1, c2), (c2, c1)))
    assert gap <= res.r_star_m + 1e-6
    # r_uav*: the evaluated range just below it does not fit
    i = [row.r_m for row in res.curve].index(res.r_uav_min_m)
    assert res.curve[i - 1].e_uav_j > UavParams().e_max_j >= res.curve[i].e_uav_j
    assert res.r_uav_min_m - res.curve[i - 1].r_m <= 2.0


# --------------------------------------------------------------------------- noisy planner
class NoisyPlanner(SymmetricPlanner):
    """Returns feasible but suboptimal lengths (up to +40 %), sometimes ignoring warm."""

    def __init__(self, half_len, height, seed):
        super().__init__(half_len, height)
        self.rng = random.Random(seed)

    def __call__(self, r, warm):
        self.calls.append((r, warm))
        assert warm is None or warm.r < r
        length = float(self.exact(r)) * (1.0 + 0.4 * self.rng.random() ** 2)
        return length, Sol((), r, length)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), height=st.floats(6_000, 15_500),
       half=st.floats(8_000, 12_000), n_grid=st.integers(5, 60))
def test_noisy_planner_curve_never_rises(seed, height, half, n_grid):
    pl = NoisyPlanner(half, height, seed)
    try:
        res = optimize_range(pl, 3, n_grid=n_grid, tol_m=5.0)
    except InfeasibleError as e:
        res = e.result                                  # type: ignore[attr-defined]
        assert "r_uav*" in str(e) and "r_s*" in str(e)
    rows = res.curve
    d = [row.distance_m for row in rows]
    e = [row.e_uav_j for row in rows]
    assert all(x >= y for x, y in zip(d, d[1:]))
    assert all(x >= y for x, y in zip(e, e[1:]))
    for row in rows:
        assert row.distance_m <= row.planner_distance_m
        assert row.distance_m >= float(pl.exact(row.r_m)) * (1 - 1e-12)
        assert row.cost_j == pytest.approx(res.lam * row.e_sensors_j + row.e_uav_j)
    if res.feasible:
        assert res.r_uav_min_m <= res.r_star_m <= res.r_s_max_m
        assert res.cost_j == min(row.cost_j for row in rows if row.feasible)
        assert res.solution.length == res.distance_m and res.solution.r <= res.r_star_m
        # r_uav*: fits, and the previous evaluated range (within tol) does not
        i = [row.r_m for row in rows].index(res.r_uav_min_m)
        assert rows[i].e_uav_j <= UavParams().e_max_j
        if i > 0:
            assert rows[i - 1].e_uav_j > UavParams().e_max_j
            assert res.r_uav_min_m - rows[i - 1].r_m <= 5.0


# --------------------------------------------------------------------------- infeasible
def test_infeasible_when_r_uav_exceeds_r_s():
    pl = SymmetricPlanner(10_000.0, 15_000.0)           # r_uav* = 3.82 km
    rp = RadioParams(snr_target_db=15.0)                # r_s* = 3.58 km
    with pytest.raises(InfeasibleError) as ei:
        optimize_range(pl, 1, radio=rp)
    msg = str(ei.value)
    assert "\n" not in msg and "r_uav* = 3.82" in msg and "r_s* = 3.583" in msg
    assert ei.value.exit_code == 3
    res = optimize_range(pl, 1, radio=rp, strict=False)
    assert not res.feasible and math.isnan(res.r_star_m) and res.solution is None
    assert res.r_uav_min_m > res.r_s_max_m
    assert not any(row.feasible for row in res.curve)


def test_infeasible_when_straight_line_too_long():
    pl = SymmetricPlanner(16_000.0, 5_000.0)            # 32 km > D_max even at large r
    with pytest.raises(InfeasibleError, match=r"r_uav\* > .*r_s\* = "):
        optimize_range(pl, 1)
    assert optimize_range(pl, 1, strict=False).r_uav_min_m == math.inf


def test_planner_returning_inf_below_altitude():
    sym = SymmetricPlanner(10_000.0, 15_000.0)

    def pl(r, warm):
        if r < 500.0:
            return math.inf, None
        assert warm is None or warm.r < r
        return sym(r, warm)

    res = optimize_range(pl, 1, r_min_m=0.0)
    assert res.feasible and res.curve[0].distance_m == math.inf
    res2 = optimize_range(sym, 1, r_min_m=500.0)
    assert res2.curve[0].r_m == 500.0


def test_bad_arguments():
    pl = SymmetricPlanner(10_000.0, 15_000.0)
    with pytest.raises(InputError):
        optimize_range(pl, 1, r_grid=[-1.0, 100.0])
    with pytest.raises(InputError):
        optimize_range(pl, 1, n_grid=2)
    with pytest.raises(InputError):
        optimize_range(pl, 1, tol_m=0.0)
    with pytest.raises(ValueError):
        optimize_range(lambda r, w: (math.nan, None), 1)
    with pytest.raises(TypeError):
        optimize_range(lambda r, w: 3.0, 1)


def test_user_grid():
    pl = SymmetricPlanner(10_000.0, 15_000.0)
    res = optimize_range(pl, 1, r_grid=np.arange(0, 12_001, 1_000.0))
    rs = [row.r_m for row in res.curve]
    assert {0.0, 4_000.0, 12_000.0, res.r_s_max_m} <= set(rs)
    assert res.params["sweep"]["grid"] == "user"


# --------------------------------------------------------------------------- outputs
def test_csv_json_and_plot(tmp_path):
    pl = SymmetricPlanner(10_000.0, 15_000.0)
    res = optimize_range(pl, 8, params_extra={"input": "sensors.csv"})
    p = write_range_curve_csv(res, tmp_path / "curve.csv")
    with p.open() as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == CURVE_COLUMNS
    assert len(rows) == len(res.curve) + 1
    for line, row in zip(rows[1:], res.curve):
        vals = [float(x) for x in line[:-1]]
        assert vals == [float(v) for v in row[:-1]]
        assert int(line[-1]) == int(row.feasible)
        assert vals[4] == pytest.approx(1e6 * vals[3] + vals[2])
    d = json.loads(json.dumps(res.to_dict()))
    assert d["params"]["input"] == "sensors.csv"
    assert d["params"]["scenario"]["cost"]["sensor_term"] == "per_sensor"
    assert Scenario.from_dict(d["params"]["scenario"]) == Scenario()
    assert d["r_star_m"] == res.r_star_m and len(d["curve"]) == len(res.curve)
    out = plot_range(res, tmp_path / "fig2.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = optimize_range(pl, 1, radio=RadioParams(snr_target_db=15.0), strict=False)
    assert plot_range(bad, tmp_path / "bad.svg").stat().st_size > 0


def test_result_is_frozen():
    res = optimize_range(SymmetricPlanner(10_000.0, 15_000.0), 1, n_grid=5)
    assert isinstance(res, RangeResult)
    with pytest.raises(AttributeError):
        res.r_star_m = 1.0  # type: ignore[misc]
