"""Check of the paper's assumption A1: does the flight stay in range long enough to upload?

A1 says the upload time ``T_c`` is negligible, so the UAV may merely touch each disk. With
``B = 4e5`` bit, ``T_c = 1.38 s`` and the UAV moves ``V T_c = 23 m`` while uploading;
:func:`a1_check` measures, for each sensor, the length of the planned polyline inside its
disk and compares it with ``V T_c``.

The in-range length is exact (the core's segment-disk intersection,
:func:`dronemule.planning.core.geometry.segment_disk_interval`, summed over all segments, so
separate passes through the same disk add up:
:func:`dronemule.planning.core.served.in_range_lengths`); the core's spatial query restricts
the exact test to nearby segments, so large inputs cost about ``O((N + P) log P)``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..planning.core.geometry import segment_disk_length
from ..planning.core.served import in_range_lengths
from .model import RadioParams, spectral_eff

__all__ = ["a1_check", "segment_disk_length", "upload_times"]

def a1_check(path: ArrayLike, centers: ArrayLike, radii: ArrayLike, speed_mps: float,
             t_c_s: ArrayLike) -> list[dict[str, Any]]:
    """Per sensor, the flown length inside its disk against the length ``V T_c`` it needs.

    Parameters
    ----------
    path : array_like (P, 2)
        The flight polyline (metres), e.g. ``u0, collection points..., u_{N+1}``.
    centers : array_like (N, 2)
        Sensor positions (metres).
    radii : array_like (N,) or float
        Horizontal radii of the communication disks (metres; ``sqrt(r^2 - h^2)`` for a
        slant range ``r`` at altitude ``h``).
    speed_mps : float
        UAV speed ``V`` (m/s).
    t_c_s : float or array_like (N,)
        Upload time ``T_c`` (s), one for all or each sensor's own (its ``data_bits``), e.g.
        :func:`upload_times`.

    Returns
    -------
    list of dict
        One dict per sensor, in input order: ``in_range_m`` (length of the path inside the
        disk), ``needed_m`` (``V T_c``) and ``ok`` (``in_range_m >= needed_m``, with a
        relative tolerance of 1e-9).

    Raises
    ------
    InputError
        Bad shapes, non-finite values, negative radii, speed or time.
    """
    pts = np.asarray(path, dtype=float)
    if pts.size == 0:
        pts = pts.reshape(0, 2)
    ctr = np.asarray(centers, dtype=float)
    if ctr.size == 0:
        ctr = ctr.reshape(0, 2)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise InputError(f"path must have shape (P, 2), got {pts.shape}")
    if ctr.ndim != 2 or ctr.shape[1] != 2:
        raise InputError(f"centers must have shape (N, 2), got {ctr.shape}")
    n = ctr.shape[0]
    try:
        rad = np.broadcast_to(np.asarray(radii, dtype=float), (n,)).astype(float)
    except ValueError:
        raise InputError(f"radii must have shape ({n},), got {np.shape(radii)}") from None
    if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(ctr)) and np.all(np.isfinite(rad))):
        raise InputError("path, centers and radii must be finite")
    if np.any(rad < 0):
        raise InputError(f"radii must be >= 0, got {float(rad.min())}")
    v = float(speed_mps)
    try:
        tc = np.broadcast_to(np.asarray(t_c_s, dtype=float), (n,)).astype(float)
    except ValueError:
        raise InputError(f"t_c_s must be one time or ({n},), got {np.shape(t_c_s)}") from None
    if not (math.isfinite(v) and v >= 0 and np.all(np.isfinite(tc)) and np.all(tc >= 0)):
        raise InputError(f"speed_mps and t_c_s must be finite and >= 0, got {speed_mps}, "
                         f"{np.asarray(t_c_s, float).min()!r}")
    needed = v * tc

    inside = in_range_lengths(pts, ctr, rad)
    return [{"in_range_m": float(x), "needed_m": float(nd),
             "ok": bool(x + 1e-9 * max(1.0, nd) >= nd)} for x, nd in zip(inside, needed)]


def upload_times(bits: ArrayLike, radio: RadioParams | None = None) -> np.ndarray:
    """``T_n = B_n / (W log2(1 + SNR_target))`` per sensor (s), from the scenario's radio.

    Parameters
    ----------
    bits : array_like (N,)
        Bits per sensor (finite, >= 0).
    radio : RadioParams, optional
        Link parameters (defaults of the reference note: 289,557 bit/s).
    """
    rp = RadioParams() if radio is None else radio
    b = np.asarray(bits, dtype=float)
    if not np.all(np.isfinite(b)) or np.any(b < 0):
        raise InputError("data bits must be finite and >= 0", field="data_bits")
    return b / (rp.bandwidth_hz * float(spectral_eff(rp.snr_target)))
