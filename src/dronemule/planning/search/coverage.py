"""Which disks a polyline serves, for the route search, with a uniform grid (10^5 disks).

Each disk is registered in every grid cell that its bounding box overlaps; a segment only
visits the cells it passes through (column by column), so a check costs O(segments x local
density) instead of O(segments x disks). The search's moves decide with the core's stricter
:func:`dronemule.planning.core.geometry.seg_covers`; :func:`uncovered_disks`, the search's last
check, with the final predicate :func:`dronemule.planning.core.geometry.serves`. A grid walk can
only miss a disk, never invent one, so both stay sound.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..core.geometry import seg_covers, serves
from ..core.spatial import Grid, cell, cell_id, disk_grid


@njit(cache=True)
def _walk(ax, ay, bx, by, centers, radii, x0, y0, cs, nx, ny, gstart, gitems, mark, stamp,
          out, nout, final):
    """Mark with stamp (and append to out[nout:]) the disks not yet marked that segment ab
    serves: by :func:`serves` when final, else by the search's :func:`seg_covers`."""
    minx = min(ax, bx)
    maxx = max(ax, bx)
    ix0 = cell(minx, x0, cs, nx)
    ix1 = cell(maxx, x0, cs, nx)
    dxab = bx - ax
    for ix in range(ix0, ix1 + 1):
        xl = max(minx, x0 + ix * cs)
        xr = min(maxx, x0 + (ix + 1) * cs)
        if ix == 0:
            xl = minx
        if ix == nx - 1:
            xr = maxx
        if abs(dxab) > 1e-300 and xr >= xl:
            ya = ay + (xl - ax) * (by - ay) / dxab
            yb = ay + (xr - ax) * (by - ay) / dxab
            ylo = min(ya, yb)
            yhi = max(ya, yb)
        else:
            ylo = min(ay, by)
            yhi = max(ay, by)
        for iy in range(cell(ylo, y0, cs, ny), cell(yhi, y0, cs, ny) + 1):
            c = cell_id(ix, iy, nx)
            for k in range(gstart[c], gstart[c + 1]):
                d = gitems[k]
                if mark[d] == stamp:
                    continue
                cx = centers[d, 0]
                cy = centers[d, 1]
                if final:
                    ok = serves(ax, ay, bx, by, cx, cy, radii[d])
                else:
                    ok = seg_covers(ax, ay, bx, by, cx, cy, radii[d])
                if ok:
                    mark[d] = stamp
                    if nout < out.shape[0]:
                        out[nout] = d
                    nout += 1
    return nout


@njit(cache=True)
def collect_segment(ax: float, ay: float, bx: float, by: float, centers: np.ndarray,
                    radii: np.ndarray, x0: float, y0: float, cs: float, nx: int, ny: int,
                    gstart: np.ndarray, gitems: np.ndarray, mark: np.ndarray, stamp: int,
                    out: np.ndarray, nout: int) -> int:
    """Append to out[nout:] every disk served by segment ab (the search's predicate) not yet
    marked with stamp, marking it; returns the new count (may exceed len(out): overflow)."""
    return _walk(ax, ay, bx, by, centers, radii, x0, y0, cs, nx, ny, gstart, gitems, mark,
                 stamp, out, nout, False)


@njit(cache=True)
def _unmarked(P, m, centers, radii, x0, y0, cs, nx, ny, gstart, gitems, mark, stamp, final):
    """Disks no segment of P[0..m+1] serves (mark is scratch, stamp a fresh value)."""
    none = np.empty(0, dtype=np.int64)
    for j in range(m + 1):
        _walk(P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1], centers, radii, x0, y0, cs, nx, ny,
              gstart, gitems, mark, stamp, none, 0, final)
    cnt = 0
    for d in range(centers.shape[0]):
        if mark[d] != stamp:
            cnt += 1
    out = np.empty(cnt, np.int64)
    cnt = 0
    for d in range(centers.shape[0]):
        if mark[d] != stamp:
            out[cnt] = d
            cnt += 1
    return out


@njit(cache=True)
def find_uncovered(P: np.ndarray, m: int, centers: np.ndarray, radii: np.ndarray, x0: float,
                   y0: float, cs: float, nx: int, ny: int, gstart: np.ndarray,
                   gitems: np.ndarray, mark: np.ndarray, stamp: int) -> np.ndarray:
    """Disks the polyline P[0..m+1] does not serve by the search's predicate."""
    return _unmarked(P, m, centers, radii, x0, y0, cs, nx, ny, gstart, gitems, mark, stamp,
                     False)


def uncovered_disks(path: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                    grid: Grid | None = None) -> np.ndarray:
    """Indices of the disks that the polyline ``path`` (K, 2) does not serve (final predicate,
    with the core's tolerance ``COVER_TOL``)."""
    centers = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)
    radii = np.ascontiguousarray(radii, dtype=np.float64)
    if centers.shape[0] == 0:
        return np.zeros(0, np.int64)
    path = np.ascontiguousarray(path, dtype=np.float64).reshape(-1, 2)
    if path.shape[0] == 1:
        path = np.vstack([path, path])
    g = grid if grid is not None else disk_grid(centers, radii)
    mark = np.zeros(centers.shape[0], dtype=np.int64)
    return _unmarked(path, path.shape[0] - 2, centers, radii, g.x0, g.y0, g.cs, g.nx, g.ny,
                     g.start, g.items, mark, 1, True)
