"""Check of the paper's assumption A1: does the flight stay in range long enough to upload?

A1 says the upload time ``T_c`` is negligible, so the UAV may merely touch each disk. With
``B = 4e5`` bit, ``T_c = 1.38 s`` and the UAV moves ``V T_c = 23 m`` while uploading;
:func:`a1_check` measures, for each sensor, the length of the planned polyline inside its
disk and compares it with ``V T_c``.

The in-range length is exact (the core's segment-disk intersection,
:func:`dronemule.planning.core.geometry.segment_disk_interval`, summed over all segments, so
separate passes through the same disk add up). A k-d tree on sub-segment midpoints
restricts the exact test to nearby segments, so large inputs cost about
``O((N + P) log P)`` instead of ``O(N P)``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from ..errors import InputError
from ..planning.core.geometry import segment_disk_intervals
from .model import RadioParams, spectral_eff

__all__ = ["a1_check", "segment_disk_length", "upload_times"]

_BLOCK = 4096


def segment_disk_length(a: ArrayLike, b: ArrayLike, centers: ArrayLike,
                        radii: ArrayLike) -> np.ndarray:
    """Length of each segment ``a_i b_i`` inside the closed disk ``(centers_i, radii_i)``.

    Vectorised over the leading axis (all arguments broadcast).

    Parameters
    ----------
    a, b : array_like (..., 2)
        Segment end points.
    centers : array_like (..., 2)
        Disk centres.
    radii : array_like (...)
        Disk radii (>= 0).

    Returns
    -------
    ndarray (...)
        Intersection lengths, 0 for disjoint or tangent segments.
    """
    a, b, c = (np.asarray(v, dtype=np.float64) for v in (a, b, centers))
    rr = np.asarray(radii, dtype=np.float64)
    shape = np.broadcast_shapes(a.shape[:-1], b.shape[:-1], c.shape[:-1], rr.shape)
    a, b, c = (np.broadcast_to(v, shape + (2,)).reshape(-1, 2) for v in (a, b, c))
    t0, t1 = segment_disk_intervals(a, b, c, np.broadcast_to(rr, shape).reshape(-1))
    length = np.maximum(t1 - t0, 0.0) * np.hypot(*(b - a).T)
    return length.reshape(shape)


def a1_check(path: ArrayLike, centers: ArrayLike, radii: ArrayLike, speed_mps: float,
             t_c_s: float) -> list[dict[str, Any]]:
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
    t_c_s : float
        Upload time ``T_c`` (s), e.g. :func:`dronemule.energy.transmit_time`.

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
    v, tc = float(speed_mps), float(t_c_s)
    if not (math.isfinite(v) and v >= 0 and math.isfinite(tc) and tc >= 0):
        raise InputError(f"speed_mps and t_c_s must be finite and >= 0, got {speed_mps}, {t_c_s}")
    needed = v * tc

    inside = np.zeros(n)
    if n and pts.shape[0] >= 2:
        a, b = pts[:-1], pts[1:]
        seg_len = np.hypot(*(b - a).T)
        keep = seg_len > 0
        a, b, seg_len = a[keep], b[keep], seg_len[keep]
        if seg_len.size:
            # split long segments into pieces of length <= L0 (index only: the pieces partition
            # the segments, so the exact lengths add up); a sensor then only meets the pieces
            # whose midpoints lie within radius + L0/2. L0 ~ the typical radius keeps that
            # candidate set tight, bounded below so there are at most ~P + 8 (P + N) pieces.
            total = float(seg_len.sum())
            piece = max(float(np.median(rad)), total / (8.0 * (seg_len.size + n)))
            k = np.maximum(1, np.ceil(seg_len / piece - 1e-9)).astype(np.int64)
            seg = np.repeat(np.arange(seg_len.size), k)
            j = np.arange(seg.size) - np.repeat(np.cumsum(k) - k, k)
            d = (b - a)[seg]
            pa = a[seg] + (j / k[seg])[:, None] * d
            pb = a[seg] + ((j + 1) / k[seg])[:, None] * d
            half = 0.5 * float(np.max(np.hypot(*(pb - pa).T)))
            scale = max(1.0, float(np.max(np.abs(pts))), float(np.max(np.abs(ctr))))
            tree = cKDTree(0.5 * (pa + pb))
            for lo in range(0, n, _BLOCK):       # blocks of sensors bound the memory
                hi = min(n, lo + _BLOCK)
                near = tree.query_ball_point(ctr[lo:hi], rad[lo:hi] + half + 1e-9 * scale)
                counts = np.fromiter((len(x) for x in near), dtype=np.int64, count=hi - lo)
                total_pairs = int(counts.sum())
                if not total_pairs:
                    continue
                sens = np.repeat(np.arange(lo, hi), counts)
                pieces = np.fromiter((q for x in near for q in x), dtype=np.int64,
                                     count=total_pairs)
                lengths = segment_disk_length(pa[pieces], pb[pieces], ctr[sens], rad[sens])
                inside[lo:hi] = np.bincount(sens - lo, weights=lengths, minlength=hi - lo)
    tol = 1e-9 * max(1.0, needed)
    return [{"in_range_m": float(x), "needed_m": needed, "ok": bool(x + tol >= needed)}
            for x in inside]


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
