"""A small-scale version of the scale requirement: a few thousand sensors planned
through the CLI, every sensor reached (independent shapely check), and no stage that needs
O(N^2) memory (measured with tracemalloc: the peak must grow linearly with N). No timing
assertions: the benchmark (benchmarks/bench_scale.py) measures speed."""

from __future__ import annotations

import json
import tracemalloc

import numpy as np
import pytest
from checks import polyline_length, reaches_all

from dronemule.cli import main
from dronemule.planning.flight.ordering import ORTOOLS_MAX_N, path_length_of_order, tsp_order
from dronemule.planning.core.problem import Problem
from dronemule.planning.flight.solve import solve


def deployment(n: int, seed: int = 0) -> Problem:
    """``n`` sensors at the density of the 10k-in-200-km benchmark scaled down (range 400 m)."""
    rng = np.random.default_rng(seed)
    side = 2000.0 * np.sqrt(n)
    return Problem.from_points(rng.uniform(0, side, (n, 2)), 400.0, (0.0, 0.0))


@pytest.fixture(scope="module")
def csv2000(tmp_path_factory):
    pr = deployment(2000, 7)
    f = tmp_path_factory.mktemp("scale") / "s2000.csv"
    f.write_text("id,x,y\n" + "".join(f"s{i},{x:.3f},{y:.3f}\n"
                                      for i, (x, y) in enumerate(pr.centers)))
    return f, pr


@pytest.mark.parametrize("method", ["paper", "exact", "best"])
def test_cli_plan_2000_sensors_reaches_every_sensor(csv2000, tmp_path, capsys, method):
    f, pr = csv2000
    out = tmp_path / method
    # one flight whatever the battery (the sorties of a big area are tested elsewhere); best
    # with the paper's instant uploads: its search for the least-energy holds runs up to 12
    # searches of 2000 disks (its candidates are tested on small deployments; the schedule of
    # 2000 sensors by the paper and exact runs here)
    extra = ["--ideal-upload"] if method == "best" else []
    code = main(["plan", str(f), "--range", "400", "--start", "0,0", "--method", method,
                 "--max-iterations", "3", "--battery-j", "1e12", "-q", "-o", str(out), *extra])
    _, err = capsys.readouterr()
    assert code == 0, err
    doc = json.loads((out / "plan.json").read_text())
    path = np.asarray(doc["path"])
    centers = np.array([[s["x"], s["y"]] for s in doc["sensors"]])
    assert len(centers) == 2000 and doc["feasible"]
    assert reaches_all(path, centers, np.full(2000, 400.0)).all()
    assert doc["length_m"] == pytest.approx(polyline_length(path), rel=1e-12)
    assert (out / "plan.png").stat().st_size > 1000


def _peak_bytes(fn) -> int:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("method", ["paper", "exact"])
def test_memory_grows_linearly(method):
    """Doubling N doubles the peak (a distance matrix would quadruple it and, at N = 4000,
    need 128 MB by itself)."""
    small, big = deployment(2000, 1), deployment(4000, 1)
    solve(small, method)  # compile the kernels first
    p_small = _peak_bytes(lambda: solve(small, method))
    p_big = _peak_bytes(lambda: solve(big, method))
    assert p_big < 3.0 * p_small
    assert p_big < 0.25 * 8 * 4000 ** 2


def test_large_tsp_backend_memory_and_permutation():
    n = 20_000
    pts = np.random.default_rng(2).uniform(0, 1e5, (n, 2))
    tsp_order(pts[:100], pts[0], pts[1], False, backend="greedy")
    order = None

    def run():
        nonlocal order
        order = tsp_order(pts, pts[0], pts[1], False)

    peak = _peak_bytes(run)
    assert n > ORTOOLS_MAX_N
    assert peak < 100e6  # the matrix alone would be 3.2 GB
    assert np.array_equal(np.sort(order), np.arange(n))


@pytest.mark.parametrize("closed", [False, True])
def test_large_tsp_backend_is_close_to_ortools(closed):
    rng = np.random.default_rng(11)
    pts = rng.uniform(0, 1000, (250, 2))
    s = np.array([0.0, 0.0])
    e = s if closed else np.array([1000.0, 1000.0])
    g = path_length_of_order(pts, tsp_order(pts, s, e, closed, backend="greedy"), s, e)
    o = path_length_of_order(pts, tsp_order(pts, s, e, closed, backend="ortools"), s, e)
    assert g <= 1.08 * o
