"""``dronemule reproduce`` on a tiny configuration: the paper's claims checked on the CSVs,
cache resume and invalidation, Dask path == local pool, determinism, CLI errors."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from dronemule.experiments import FIGURES, reproduce
from dronemule.experiments.statistics import mean_ci, wilson
from dronemule.experiments.study import Study, study_tasks
from dronemule.experiments.trials import deployment, range_grid, run_trial, trial_key

# small grids, paper + best with a tiny iteration budget; the claims must already hold here
TINY = dict(n_values=(2, 5, 8), snr_values_db=(0.0, 6.0, 15.0), k_values=(4, 16, 64),
            best_iterations=10, grid_step_m=500.0)
TRIALS = 3


def read(path: Path) -> list[dict[str, float]]:
    with path.open(newline="") as fh:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def col(rows, name):
    return np.array([r[name] for r in rows])


@pytest.fixture(scope="module")
def main_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    files = reproduce(out, trials=TRIALS, seed=0, workers=2, progress=False, config=TINY)
    return out, files, dict(reproduce.last_stats)


# --------------------------------------------------------------------------- outputs
def test_files_and_sidecars(main_run):
    out, files, stats = main_run
    for name in FIGURES:
        for ext in ("csv", "png", "json"):
            assert (out / f"{name}.{ext}").stat().st_size > 0
            assert files[f"{name}.{ext}"] == out / f"{name}.{ext}"
        meta = json.loads((out / f"{name}.json").read_text())
        assert meta["trials"] == TRIALS and meta["seed"] == 0
        assert meta["dronemule_version"]
        assert meta["study"]["best_iterations"] == 10
        assert meta["methods"]["paper"]["candidates"] == 16
        assert meta["sensor_term"] == "per_sensor"
        assert len(meta["deployment_seeds"]["seeds"]) == TRIALS
    assert stats["computed"] == stats["total"] == len(study_tasks(Study(trials=TRIALS, **TINY)))
    assert len(list((out / "cache").glob("*.json"))) == stats["total"]
    head = read(out / "fig2_energy_vs_range.csv")[0].keys()
    for c in ("r_m", "e_uav_j", "e_sensors_j", "cost_j", "e_uav_ci_low_j", "e_uav_ci_high_j",
              "e_uav_j_best", "cost_j_best"):
        assert c in head
    for name, x in (("fig3a_rstar_vs_n", "n"), ("fig3a_rstar_vs_n_15db", "n"),
                    ("fig3b_rstar_vs_snr", "snr_db")):
        head = read(out / f"{name}.csv")[0].keys()
        for c in (x, "r_star_m", "ci_low_m", "ci_high_m", "feasible_fraction", "r_star_m_best",
                  "feasible_fraction_best"):
            assert c in head
    head = read(out / "fig4_baseline_vs_proposed.csv")[0].keys()
    assert {"n", "e_baseline_j", "e_proposed_j", "e_proposed_j_best"} <= set(head)
    head = read(out / "fig5_cost_flops_vs_k.csv")[0].keys()
    assert {"k", "cost_j", "flops", "cost_j_best"} <= set(head)


# --------------------------------------------------------------------------- paper claims
@pytest.mark.parametrize("sfx", ["", "_best"])
def test_fig2_energy_curves(main_run, sfx):
    out, _, _ = main_run
    rows = read(out / "fig2_energy_vs_range.csv")
    r = col(rows, "r_m")
    assert r[0] == 0.0 and r[-1] == 8000.0
    e_uav, e_s, cost = (col(rows, f"{q}_j{sfx}") for q in ("e_uav", "e_sensors", "cost"))
    # E_uav never rises with r (per trial as well: the running minimum, checked on the cache)
    assert np.all(np.diff(e_uav) <= 1e-6)
    # ... and floors above the straight line u0 -> u_{N+1} (20 km x c)
    assert e_uav[-1] >= 20_000.0 * 213_444.0 / 30_000.0 - 1e-6
    # E_s never falls with r
    assert np.all(np.diff(e_s) >= 0) and e_s[0] == 0.0 and e_s[-1] > 0
    # cost = lam * e_s + e_uav, U-shaped with an interior minimum
    assert np.allclose(cost, 1e6 * e_s + e_uav, rtol=1e-9)
    i = int(np.argmin(cost))
    assert 0 < i < len(r) - 1
    assert cost[0] > cost[i] and cost[-1] > cost[i]
    assert np.all(np.diff(cost[: i + 1]) <= 1e-6) or cost[: i + 1].max() == cost[0]


def test_fig2_per_trial_distance_monotone(main_run):
    out, _, _ = main_run
    for f in (out / "cache").glob("*.json"):
        d = np.array(json.loads(f.read_text())["grid"]["distance_m"])
        assert np.all(np.diff(d) <= 0.0)


@pytest.mark.parametrize("sfx", ["", "_best"])
def test_fig3a_rstar_rises_with_n(main_run, sfx):
    out, _, _ = main_run
    rows = read(out / "fig3a_rstar_vs_n.csv")       # 6 dB, the text's setting
    assert col(rows, "n").tolist() == [2, 5, 8]
    rs = col(rows, f"r_star_m{sfx}")
    assert np.all(np.diff(rs) > 0), rs
    assert np.all(col(rows, f"feasible_fraction{sfx}") == 1.0)
    assert np.all(col(rows, f"ci_low_m{sfx}") <= rs) and np.all(rs <= col(rows, f"ci_high_m{sfx}"))


def test_fig3a_15db_feasible_fraction(main_run):
    out, _, _ = main_run
    rows = read(out / "fig3a_rstar_vs_n_15db.csv")
    f = col(rows, "feasible_fraction")
    assert np.all((0 <= f) & (f <= 1))
    # r_s*(15 dB) = 3.58 km: every feasible r* lies below it, and feasibility gets rarer with N
    rs = col(rows, "r_star_m")
    assert np.all(rs[np.isfinite(rs)] <= col(rows, "r_s_max_m")[np.isfinite(rs)] + 1e-6)
    assert f[-1] <= f[0]


@pytest.mark.parametrize("sfx", ["", "_best"])
def test_fig3b_rstar_falls_with_snr(main_run, sfx):
    out, _, _ = main_run
    rows = read(out / "fig3b_rstar_vs_snr.csv")
    assert col(rows, "snr_db").tolist() == [0.0, 6.0, 15.0]
    rs = col(rows, f"r_star_m{sfx}")
    assert np.all(np.isfinite(rs)) and np.all(np.diff(rs) < 0), rs


@pytest.mark.parametrize("sfx", ["", "_best"])
def test_fig4_proposed_saves_more_with_n(main_run, sfx):
    out, _, _ = main_run
    rows = read(out / "fig4_baseline_vs_proposed.csv")
    base, prop = col(rows, f"e_baseline_j{sfx}"), col(rows, f"e_proposed_j{sfx}")
    assert np.all(prop < base)                        # saves at every N
    saving = col(rows, f"saving_j{sfx}")
    assert np.allclose(saving, base - prop, rtol=1e-9)
    assert np.all(np.diff(saving) > 0)                # ... and more as N grows
    assert np.all(np.diff(col(rows, f"saving_fraction{sfx}")) > 0)
    assert np.all(prop <= 213_444.0 + 1e-6)           # the proposed flight fits the battery


def test_fig5_cost_and_flops_vs_k(main_run):
    out, _, _ = main_run
    rows = read(out / "fig5_cost_flops_vs_k.csv")
    assert col(rows, "k").tolist() == [4, 16, 64]
    cost, flops = col(rows, "cost_j"), col(rows, "flops")
    assert np.all(np.diff(cost) <= 1e-9 * cost[:-1])  # C(r*) does not rise with K
    assert np.all(np.diff(flops) > 0)                 # FLOPs rise with K (about K^2)
    assert flops[-1] / flops[0] > 16 * 0.5
    best = col(rows, "cost_j_best")
    assert np.all(best == best[0]) and best[0] <= cost[-1] * (1 + 1e-9)


# --------------------------------------------------------------------------- cache
def test_resume_computes_nothing(main_run):
    out, _, first = main_run
    before = {p.name: p.read_bytes() for p in out.glob("*.csv")}
    reproduce(out, trials=TRIALS, seed=0, workers=2, progress=False, config=TINY)
    st = reproduce.last_stats
    assert st["computed"] == 0 and st["cached"] == first["total"]
    assert {p.name: p.read_bytes() for p in out.glob("*.csv")} == before


def test_interrupted_run_resumes(main_run, tmp_path):
    out, _, first = main_run
    work = tmp_path / "w"
    shutil.copytree(out / "cache", work / "cache")
    files = sorted(f for f in (work / "cache").glob("*.json")
                   if json.loads(f.read_text())["params"]["method"] == "paper")
    for f in files[:2]:
        f.unlink()                                    # two trials "not finished yet"
    files[2].write_text('{"truncated": ')            # a torn file is recomputed too
    (work / "cache" / ".abc.tmp").write_text("junk")  # a leftover temporary is ignored
    reproduce(work, trials=TRIALS, seed=0, workers=1, progress=False, config=TINY)
    assert reproduce.last_stats["computed"] == 3
    for name in FIGURES:
        assert (work / f"{name}.csv").read_bytes() == (out / f"{name}.csv").read_bytes()


def test_changed_parameter_recomputes_only_affected(main_run, tmp_path):
    out, _, _ = main_run
    work = tmp_path / "w"
    shutil.copytree(out / "cache", work / "cache")
    cfg = dict(TINY, k_values=(4, 8, 16, 64))         # one more K: only Fig. 5's K = 8 trials
    reproduce(work, trials=TRIALS, seed=0, workers=1, progress=False, config=cfg)
    st = reproduce.last_stats
    assert st["computed"] == TRIALS
    assert st["cached"] == st["total"] - TRIALS
    # untouched figures are identical
    for name in ("fig2_energy_vs_range", "fig3a_rstar_vs_n", "fig4_baseline_vs_proposed"):
        assert (work / f"{name}.csv").read_bytes() == (out / f"{name}.csv").read_bytes()
    k = col(read(work / "fig5_cost_flops_vs_k.csv"), "k").tolist()
    assert k == [4, 8, 16, 64]


def test_trial_keys_depend_on_parameters():
    s = Study(trials=2, **TINY)
    t = s.task(rep=0, n=5, snr_db=6.0, method="paper")
    assert trial_key(t) == trial_key(s.task(rep=0, n=5, snr_db=6.0, method="paper"))
    assert trial_key(t) != trial_key(s.task(rep=1, n=5, snr_db=6.0, method="paper"))
    assert trial_key(t) != trial_key(s.task(rep=0, n=5, snr_db=6.0, method="paper",
                                            candidates=8))
    # the iteration budget of 'best' does not split the cache of 'paper' trials
    s2 = Study(trials=2, **dict(TINY, best_iterations=99))
    assert trial_key(t) == trial_key(s2.task(rep=0, n=5, snr_db=6.0, method="paper"))
    tb = s.task(rep=0, n=5, snr_db=6.0, method="best")
    assert trial_key(tb) != trial_key(s2.task(rep=0, n=5, snr_db=6.0, method="best"))


# --------------------------------------------------------------------------- determinism
def test_deployments_deterministic_and_nested():
    a = deployment(0, 3, 8)
    assert np.array_equal(a, deployment(0, 3, 8))
    assert np.array_equal(a[:5], deployment(0, 3, 5))      # common random numbers across N
    assert not np.array_equal(a, deployment(1, 3, 8))
    assert not np.array_equal(a, deployment(0, 4, 8))
    assert a.min() >= 0 and a.max() <= 20_000


def test_run_trial_deterministic():
    t = Study(trials=1, **TINY).task(rep=0, n=5, snr_db=6.0, method="best")
    a, b = run_trial(t), run_trial(t)
    a.pop("seconds"), b.pop("seconds")
    assert a == b


def test_dask_localcluster_matches_local_pool(main_run, tmp_path):
    distributed = pytest.importorskip("distributed")
    out, _, _ = main_run
    cfg = dict(TINY, n_values=(2, 8), snr_values_db=(6.0,), fig3a_snr_db=(6.0, 6.0),
               k_values=(4, 16))
    # local pool numbers: from the main run's cache (computed by the spawn pool)
    local = tmp_path / "local"
    shutil.copytree(out / "cache", local / "cache")
    reproduce(local, trials=2, seed=0, workers=1, progress=False, config=cfg)
    assert reproduce.last_stats["computed"] == 0
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        dsk = tmp_path / "dask"
        reproduce(dsk, trials=2, seed=0, progress=False, config=cfg, dask_address=client)
        st = reproduce.last_stats
    assert st["computed"] == st["total"] > 0
    for name in FIGURES:
        assert (dsk / f"{name}.csv").read_bytes() == (local / f"{name}.csv").read_bytes(), name
    for f in (dsk / "cache").glob("*.json"):
        a, b = json.loads(f.read_text()), json.loads((out / "cache" / f.name).read_text())
        a.pop("seconds"), b.pop("seconds")
        assert a == b


# --------------------------------------------------------------------------- helpers, CLI
def test_statistics_helpers():
    n, m, lo, hi = mean_ci([1.0, 2.0, 3.0])
    assert n == 3 and m == 2.0 and lo < 2.0 < hi
    assert math.isclose(hi - m, 4.302652729911275 * 1.0 / math.sqrt(3), rel_tol=1e-9)
    assert math.isnan(mean_ci([1.0])[2]) and mean_ci([])[0] == 0
    assert mean_ci([1.0, None, float("nan"), 3.0])[:2] == (2, 2.0)
    p, lo, hi = wilson(5, 10)
    assert p == 0.5 and 0 < lo < 0.5 < hi < 1
    assert wilson(0, 4)[1] == 0.0 and wilson(4, 4)[2] == 1.0


def test_range_grid():
    g = range_grid(8207.0, 250.0, 8000.0)
    assert g[0] == 0 and g[-1] == 8000 and np.allclose(np.diff(g), 250)
    g = range_grid(3582.5, 250.0, 8000.0)
    assert g[-1] == 3500
    g = range_grid(14262.0, 250.0, 8000.0)
    assert 8000 in g and g[-1] == 14000 and np.allclose(np.diff(g[g >= 8000]), 500)


@pytest.mark.parametrize("argv, msg", [
    (["--trials", "0"], "--trials"),
    (["--workers", "0"], "--workers"),
    (["--dask", "not an address"], "--dask"),
    (["--iterations", "-1"], "--iterations"),
])
def test_cli_bad_options(argv, msg, tmp_path, capsys):
    from dronemule.cli import main
    assert main(["reproduce", "--output", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and msg in err


def test_cli_registers_reproduce():
    import argparse

    from dronemule.cli import reproduce as mod
    p = argparse.ArgumentParser()
    sub = p.add_subparsers()
    mod.register(sub)
    a = p.parse_args(["reproduce", "--quick", "--trials", "3", "--seed", "7", "--workers", "2",
                      "--dask", "tcp://h:8786", "--output", "x"])
    assert a.func is mod.run and a.quick and a.trials == 3 and a.seed == 7
    assert a.workers == 2 and a.dask == "tcp://h:8786" and a.output == "x"
