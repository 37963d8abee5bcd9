"""Independent check of a split mission's sorties, from ``plan.json`` alone.

Every sortie must start and end at one of the plan's bases, stay within the battery budget by
its own energy recomputed from its path and holds (``c D - c0 + P_hover sum(holds)``, the
reference note ``shared/reference/mission-timeline.md``), and carry a valid upload schedule
for its sensors (its windows are on the UAV's mission clock: ``t_takeoff_s`` plus the time in
the sortie) (re-simulated by :func:`dronemule.planning.uploads.timeline_check.check_plan_dict`);
every sensor is collected by exactly one sortie. A failure is a bug (exit 1, nothing written).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..planning.core.geometry import polyline_length
from ..planning.uploads.timeline_check import check_plan_dict, raise_problems

__all__ = ["BASE_TOL_M", "ENERGY_REL", "check_sorties", "check_sorties_or_raise"]

BASE_TOL_M = 1e-6
"""A sortie end this close (m) to a base is at the base."""
ENERGY_REL = 1e-9
"""Relative rounding allowed on the budget and on the written energies."""


def check_sorties(doc: Mapping[str, Any], centers: Any, radii: Any, upload_s: Any,
                  ids: Sequence[str], *, budget_j: float, c_j_per_m: float, c0_j: float,
                  hover_power_w: float) -> list[str]:
    """All problems of ``doc["sorties"]`` as lines (empty: every sortie is valid).

    Parameters
    ----------
    doc : mapping
        ``plan.json`` (``sorties``, ``bases``, ``speed_mps``, ``channels``).
    centers, radii, upload_s : array_like
        Sensor positions, horizontal radii and upload times, in the order of ``ids``.
    budget_j : float
        Energy one sortie may use.
    c_j_per_m, c0_j, hover_power_w : float
        The UAV model at the cruise speed: flight ``c D - c0``, hover ``P_hover``.
    """
    probs: list[str] = []
    c = np.asarray(centers, float).reshape(-1, 2)
    r = np.asarray(radii, float).reshape(-1)
    t = np.broadcast_to(np.asarray(upload_s, float), (len(c),))
    where = {str(i): k for k, i in enumerate(ids)}
    bases = np.asarray(doc.get("bases") or [], float).reshape(-1, 2)
    sorties = doc.get("sorties") or []
    if not sorties:
        return ["the plan has no sorties"]
    seen: Counter[str] = Counter()
    for s in sorties:
        who = f"sortie u{s.get('uav')}_s{s.get('index')}"
        p = np.asarray(s["path"], float).reshape(-1, 2)
        h = np.asarray(s["holds_s"], float).reshape(-1)
        if len(p) < 2 or len(h) != len(p):
            probs.append(f"{who}: {len(p)} path points and {len(h)} holds")
            continue
        for end, name in ((p[0], "starts"), (p[-1], "ends")):
            if not len(bases) or float(np.min(np.hypot(*(bases - end).T))) > BASE_TOL_M:
                probs.append(f"{who} {name} at {end.tolist()}, not at a base")
        if np.hypot(*(p[0] - np.asarray(s["base_start"], float))) > BASE_TOL_M or \
                np.hypot(*(p[-1] - np.asarray(s["base_end"], float))) > BASE_TOL_M:
            probs.append(f"{who}: path ends differ from base_start / base_end")
        length = polyline_length(p)
        e = c_j_per_m * length - c0_j + hover_power_w * float(np.sum(h))
        if e > budget_j * (1 + ENERGY_REL):
            probs.append(f"{who} needs {e:.1f} J, more than the budget of {budget_j:.1f} J")
        wrote = float(s["energy_j"]["total"])
        if abs(wrote - e) > ENERGY_REL * max(1.0, abs(e)) + 1e-6:
            probs.append(f"{who}: energy_j.total {wrote} differs from its path and holds "
                         f"({e})")
        names = [str(x) for x in s["sensors"]]
        unknown = [x for x in names if x not in where]
        if unknown:
            probs.append(f"{who} collects unknown sensor '{unknown[0]}'")
            continue
        if sorted(str(w["id"]) for w in s["schedule"]) != sorted(names):
            probs.append(f"{who}: its schedule and its sensors differ")
        seen.update(names)
        k = np.array([where[x] for x in names], np.int64)
        t0 = float(s.get("t_takeoff_s", 0.0))   # windows are on the UAV's mission clock
        own = [{**w, "t_start_s": float(w["t_start_s"]) - t0,
                "t_end_s": float(w["t_end_s"]) - t0} for w in s["schedule"]]
        sub = {"path": s["path"], "holds_s": s["holds_s"], "speed_mps": doc["speed_mps"],
               "channels": doc["channels"], "schedule": own, "duration_s": s["duration_s"]}
        probs += [f"{who}: {m}" for m in check_plan_dict(sub, c[k], r[k], t[k], names)]
    for i in ids:
        if seen[str(i)] != 1:
            probs.append(f"sensor '{i}' is collected by {seen[str(i)]} sorties, not 1")
    return probs


def check_sorties_or_raise(*args: Any, **kw: Any) -> None:
    """:func:`check_sorties`, raising
    :class:`~dronemule.planning.uploads.timeline_check.TimelineCheckError` (exit 1) on a
    problem."""
    raise_problems(check_sorties(*args, **kw), "the sorties")
