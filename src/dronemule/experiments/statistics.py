"""Statistics of the section V-B study: confidence intervals and the table behind each figure.

:func:`mean_ci` is the Student-t 95 % interval of a mean over trials (nan with fewer than two
values) and :func:`wilson` the Wilson 95 % interval of a feasible fraction. The ``*_table``
functions turn the trial results of one figure (``{method: [[result of rep 0..T-1] per x
value]}``) into ``(columns, rows, summary)``: the CSV's column order, one dict per CSV row,
and the summary recorded in the figure's JSON sidecar. Columns of a method other than
``paper`` carry its name as a suffix (``_best``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats as sps

__all__ = ["mean_ci", "wilson", "suffix", "Table", "Results", "energy_table",
           "rstar_table", "saving_table", "k_table"]

#: ``{method: [[trial result of rep 0..T-1] for each x value of the figure]}``
Results = Mapping[str, list[list[dict[str, Any]]]]
#: ``(CSV columns, CSV rows, sidecar summary)`` of one figure
Table = tuple[list[str], list[dict[str, Any]], Any]


def mean_ci(values: Iterable[float | None], level: float = 0.95
            ) -> tuple[int, float, float, float]:
    """``(count, mean, ci_low, ci_high)``: Student-t interval of the mean (nan if < 2).

    None and non-finite values are left out (a trial without a feasible range has none).
    """
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    n = int(v.size)
    if n == 0:
        return 0, math.nan, math.nan, math.nan
    m = float(v.mean())
    if n < 2:
        return n, m, math.nan, math.nan
    half = float(sps.t.ppf(0.5 + level / 2, n - 1) * v.std(ddof=1) / math.sqrt(n))
    return n, m, m - half, m + half


def wilson(k: int, n: int, level: float = 0.95) -> tuple[float, float, float]:
    """``(fraction, low, high)``: Wilson score interval of a binomial proportion ``k / n``."""
    if n == 0:
        return math.nan, math.nan, math.nan
    z = float(sps.norm.ppf(0.5 + level / 2))
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return p, max(0.0, mid - half), min(1.0, mid + half)


def suffix(method: str) -> str:
    """Column suffix of a method: ``''`` for the paper's, ``'_best'`` for ``best``."""
    return "" if method == "paper" else f"_{method}"


def _cells(R: Results, rows: list[dict[str, Any]]
           ) -> Iterator[tuple[str, str, dict[str, Any], list[dict[str, Any]],
                               list[dict[str, Any]]]]:
    """``(method, column suffix, CSV row, trials, feasible trials)`` per method and x value."""
    for m, per_x in R.items():
        for row, trials in zip(rows, per_x):
            yield m, suffix(m), row, trials, [t for t in trials if t["feasible"]]


def energy_table(R: Results, r_max_m: float) -> Table:
    """Fig. 2: mean energy curves over ``r`` (up to ``r_max_m``) with their intervals."""
    rows: dict[float, dict[str, Any]] = {}
    summary: dict[str, Any] = {}
    r_lim = r_max_m + 1e-6
    for m, per_x in R.items():
        trials = per_x[0]
        sfx = suffix(m)
        r = np.asarray(trials[0]["grid"]["r_m"])
        sel = r <= r_lim
        r = r[sel]
        arr = {q: np.array([np.asarray(t["grid"][q])[sel] for t in trials])
               for q in ("distance_m", "e_uav_j", "e_sensors_j", "cost_j")}
        for i, ri in enumerate(r):
            row = rows.setdefault(float(ri), {"r_m": float(ri)})
            for q, name in (("distance_m", "distance"), ("e_uav_j", "e_uav"),
                            ("e_sensors_j", "e_sensors"), ("cost_j", "cost")):
                _, mu, lo, hi = mean_ci(arr[q][:, i])
                unit = "m" if q == "distance_m" else "j"
                row[f"{name}_{unit}{sfx}"] = mu
                row[f"{name}_ci_low_{unit}{sfx}"] = lo
                row[f"{name}_ci_high_{unit}{sfx}"] = hi
        e = arr["e_uav_j"]
        mono_uav = bool(np.all(np.diff(e, axis=1) <= 1e-9 * np.abs(e[:, 1:]) + 1e-9))
        imin = np.argmin(arr["cost_j"], axis=1)
        mean_cost = arr["cost_j"].mean(axis=0)
        feas = [t for t in trials if t["feasible"]]
        summary[m] = {
            "trials": len(trials),
            "per_trial_e_uav_non_increasing": mono_uav,
            "mean_curve_argmin_r_m": float(r[int(np.argmin(mean_cost))]),
            "interior_minimum_fraction": float(np.mean((imin > 0) & (imin < r.size - 1))),
            "r_star_mean_m": mean_ci(t["r_star_m"] for t in feas)[1],
            "feasible_fraction": len(feas) / len(trials),
            "r_uav_min_mean_m": mean_ci(t["r_uav_min_m"] for t in trials)[1],
            "r_s_max_m": trials[0]["r_s_max_m"],
        }
    cols = ["r_m"]
    for m in R:
        sfx = suffix(m)
        for name, unit in (("e_uav", "j"), ("e_sensors", "j"), ("cost", "j"), ("distance", "m")):
            cols += [f"{name}_{unit}{sfx}", f"{name}_ci_low_{unit}{sfx}",
                     f"{name}_ci_high_{unit}{sfx}"]
    return cols, [rows[k] for k in sorted(rows)], summary


def rstar_table(xname: str, xs: Sequence[float], R: Results) -> Table:
    """Fig. 3: mean ``r*`` over the feasible draws and the feasible fraction, per x value."""
    rows: list[dict[str, Any]] = [{xname: x} for x in xs]
    summary: dict[str, Any] = {}
    for m, s, row, trials, feas in _cells(R, rows):
        _, mu, lo, hi = mean_ci(t["r_star_m"] for t in feas)
        fr, flo, fhi = wilson(len(feas), len(trials))
        row.update({f"r_star_m{s}": mu, f"ci_low_m{s}": lo, f"ci_high_m{s}": hi,
                    f"feasible_fraction{s}": fr, f"feasible_ci_low{s}": flo,
                    f"feasible_ci_high{s}": fhi, f"n_feasible{s}": len(feas),
                    f"trials{s}": len(trials),
                    f"r_uav_min_m{s}": mean_ci(t["r_uav_min_m"] for t in trials)[1],
                    f"r_s_max_m{s}": trials[0]["r_s_max_m"]})
        summary.setdefault(m, []).append({xname: row[xname], "r_star_m": mu,
                                          "feasible": len(feas), "trials": len(trials)})
    cols = [xname]
    for m in R:
        s = suffix(m)
        cols += [f"r_star_m{s}", f"ci_low_m{s}", f"ci_high_m{s}", f"feasible_fraction{s}",
                 f"feasible_ci_low{s}", f"feasible_ci_high{s}", f"n_feasible{s}", f"trials{s}",
                 f"r_uav_min_m{s}", f"r_s_max_m{s}"]
    return cols, rows, summary


def saving_table(n_values: Sequence[int], R: Results, e_max_j: float) -> Table:
    """Fig. 4: UAV energy of the conventional TSP (r = 0) against r = r*, and the saving."""
    rows: list[dict[str, Any]] = [{"n": n} for n in n_values]
    summary: dict[str, Any] = {}
    for m, s, row, trials, feas in _cells(R, rows):
        _, b, blo, bhi = mean_ci(t["e_uav0_j"] for t in trials)
        _, p, plo, phi = mean_ci(t["e_uav_j"] for t in feas)
        _, sv, svlo, svhi = mean_ci(t["e_uav0_j"] - t["e_uav_j"] for t in feas)
        _, sf, sflo, sfhi = mean_ci(1.0 - t["e_uav_j"] / t["e_uav0_j"] for t in feas)
        over = float(np.mean([t["e_uav0_j"] > e_max_j for t in trials]))
        row.update({f"e_baseline_j{s}": b, f"e_baseline_ci_low_j{s}": blo,
                    f"e_baseline_ci_high_j{s}": bhi, f"e_proposed_j{s}": p,
                    f"e_proposed_ci_low_j{s}": plo, f"e_proposed_ci_high_j{s}": phi,
                    f"saving_j{s}": sv, f"saving_ci_low_j{s}": svlo,
                    f"saving_ci_high_j{s}": svhi, f"saving_fraction{s}": sf,
                    f"saving_fraction_ci_low{s}": sflo, f"saving_fraction_ci_high{s}": sfhi,
                    f"baseline_over_emax_fraction{s}": over,
                    f"feasible_fraction{s}": len(feas) / len(trials),
                    f"trials{s}": len(trials)})
        summary.setdefault(m, []).append({"n": row["n"], "e_baseline_j": b, "e_proposed_j": p,
                                          "saving_j": sv, "saving_fraction": sf})
    cols = ["n"]
    for m in R:
        s = suffix(m)
        cols += [f"e_baseline_j{s}", f"e_proposed_j{s}", f"e_baseline_ci_low_j{s}",
                 f"e_baseline_ci_high_j{s}", f"e_proposed_ci_low_j{s}",
                 f"e_proposed_ci_high_j{s}", f"saving_j{s}", f"saving_ci_low_j{s}",
                 f"saving_ci_high_j{s}", f"saving_fraction{s}", f"saving_fraction_ci_low{s}",
                 f"saving_fraction_ci_high{s}", f"baseline_over_emax_fraction{s}",
                 f"feasible_fraction{s}", f"trials{s}"]
    return cols, rows, summary


def k_table(k_values: Sequence[int], R: Results, trials: int) -> Table:
    """Fig. 5: ``C(r*)`` and the DP's FLOPs per K, paired over the draws feasible for all K.

    With ``best`` results present, the paired excess of each K over ``best`` is added.
    """
    paper = R["paper"]
    best = R.get("best")
    ok = [all(per_k[i]["feasible"] for per_k in paper) and
          (best is None or best[0][i]["feasible"]) for i in range(trials)]
    idx = [i for i in range(trials) if ok[i]]
    rows: list[dict[str, Any]] = []
    for k, per_k in zip(k_values, paper):
        _, c, clo, chi = mean_ci(per_k[i]["cost_j"] for i in idx)
        _, f, flo, fhi = mean_ci(t["flops_at_star"] for t in per_k)
        _, rs, _, _ = mean_ci(per_k[i]["r_star_m"] for i in idx)
        rows.append({"k": k, "cost_j": c, "cost_ci_low_j": clo, "cost_ci_high_j": chi,
                     "flops": f, "flops_ci_low": flo, "flops_ci_high": fhi,
                     "flops_per_call": mean_ci(t["flops_mean"] for t in per_k)[1],
                     "flops_total": mean_ci(t["flops_total"] for t in per_k)[1],
                     "r_star_m": rs,
                     "feasible_fraction": float(np.mean([t["feasible"] for t in per_k])),
                     "n_paired": len(idx), "trials": trials})
    cols = ["k", "cost_j", "flops", "cost_ci_low_j", "cost_ci_high_j", "flops_ci_low",
            "flops_ci_high", "flops_per_call", "flops_total", "r_star_m", "feasible_fraction",
            "n_paired", "trials"]
    summary: dict[str, Any] = {"n_paired": len(idx)}
    if best is not None:
        _, cb, cblo, cbhi = mean_ci(best[0][i]["cost_j"] for i in idx)
        for row, per_k in zip(rows, paper):
            _, ex, exlo, exhi = mean_ci(per_k[i]["cost_j"] - best[0][i]["cost_j"] for i in idx)
            row.update({"cost_j_best": cb, "cost_ci_low_j_best": cblo,
                        "cost_ci_high_j_best": cbhi, "cost_excess_vs_best_j": ex,
                        "cost_excess_ci_low_j": exlo, "cost_excess_ci_high_j": exhi})
        cols += ["cost_j_best", "cost_ci_low_j_best", "cost_ci_high_j_best",
                 "cost_excess_vs_best_j", "cost_excess_ci_low_j", "cost_excess_ci_high_j"]
        summary["cost_j_best"] = cb
    return cols, rows, summary
