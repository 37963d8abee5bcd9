"""Holds the autopilot keeps: hold times rounded up to the firmware's resolution, and the
schedule re-timed on them.

ArduPilot stores a waypoint's hold (``NAV_WAYPOINT`` param1) in whole seconds and truncates a
fraction (1.29 s becomes 1 s): a plan whose uploads need 1.29 s of hold then loses its last
0.29 s. :func:`quantise_holds` rounds every hold *up* to a multiple of ``step_s`` and moves
each upload window by the extra hold flown before it, so the re-timed schedule is what the
vehicle will do.

Why the re-timing stays valid: with ``a_v`` the arrival at vertex ``v``, ``h_v`` its old hold
and ``D_v`` the extra hold added before ``v``, every instant ``t`` in ``[a_v, a_{v+1})`` (the
hold at ``v`` and the leg after it) maps to ``t + D_{v+1}``. An instant of the hold maps into
the new, longer hold at the same vertex, an instant of the leg to the same point of the leg:
the UAV is where it was, so a window in range stays in range. The map is non-decreasing, so
windows that did not overlap on a channel still do not, and no window gets shorter.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .timeline import Timeline, arrival_times

__all__ = ["FIRMWARE_HOLD_STEP_S", "hold_step_s", "quantise_holds", "retime"]

#: resolution of a hold in each autopilot's mission item (s): ArduPilot whole seconds; PX4 and
#: a generic MAVLink autopilot keep a float (0.1 s keeps the exports tidy)
FIRMWARE_HOLD_STEP_S = {"ardupilot": 1.0, "px4": 0.1, "generic": 0.1}


def hold_step_s(firmware: str) -> float:
    """The hold resolution of ``firmware`` (s)."""
    return FIRMWARE_HOLD_STEP_S[firmware]


def _round_up(holds: np.ndarray, step: float) -> np.ndarray:
    # a hold within 1e-9 s of a multiple is that multiple (float noise, not a lost second)
    q = np.ceil(np.asarray(holds, float) / step - 1e-9)
    return np.maximum(q, 0.0) * step


def retime(path: np.ndarray, holds_old: np.ndarray, holds_new: np.ndarray, speed_mps: float,
           times: np.ndarray) -> np.ndarray:
    """The instants ``times`` of a flight with ``holds_old`` on the same flight with
    ``holds_new >= holds_old`` (see the module notes)."""
    h0, h1 = np.asarray(holds_old, float), np.asarray(holds_new, float)
    arrive = arrival_times(path, h0, speed_mps)
    extra_after = np.cumsum(h1 - h0)          # D_{v+1}
    t = np.asarray(times, float)
    v = np.clip(np.searchsorted(arrive, t, side="right") - 1, 0, len(arrive) - 1)
    return t + extra_after[v]


def quantise_holds(tl: Timeline, step_s: float) -> Timeline:
    """``tl`` with every hold rounded up to a multiple of ``step_s`` and its windows re-timed
    (unchanged when every hold already is one)."""
    if not (math.isfinite(step_s) and step_s > 0):
        raise ValueError(f"hold step must be > 0, got {step_s}")
    old = np.asarray(tl.holds_s, float)
    new = _round_up(old, step_s)
    if np.array_equal(new, old):
        return tl
    w = np.asarray(tl.windows, float).reshape(-1, 2)
    w2 = retime(tl.path, old, new, tl.speed_mps, w.ravel()).reshape(-1, 2) if w.size else w
    return dataclasses.replace(tl, holds_s=new, windows=w2, exact=False,
                               lower_bound_s=float(tl.lower_bound_s))
