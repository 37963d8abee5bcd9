"""The paper's collection points: K candidates on each region boundary and an exact dynamic
program over the layered graph, O(N K^2) (paper, section IV-B and Pseudocode 1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.geometry import polyline_length
from .boundaries import boundary_candidates
from .clusters import Cluster

#: floating-point operations of one candidate-pair evaluation in the DP: the distance
#: (2 subtractions, 2 multiplications, 1 addition, 1 square root), adding it to the
#: predecessor's cost (1) and the comparison for the minimum (1)
FLOPS_PER_EDGE = 8


@dataclass(frozen=True)
class DPResult:
    """Chosen point per region (in order), the path length and the DP's FLOP count."""

    points: np.ndarray
    length: float
    flops: int
    candidates: tuple[int, ...]


def cluster_candidates(centers: np.ndarray, radii: np.ndarray, clusters: list[Cluster],
                       k: int) -> list[np.ndarray]:
    """K boundary candidates of each cluster's region (circle, or arcs of an intersection)."""
    out = []
    for cl in clusters:
        idx = list(cl.members)
        pts = boundary_candidates(centers[idx], radii[idx], k)
        out.append(pts)
    return out


def layered_dp(start: np.ndarray, end: np.ndarray, layers: list[np.ndarray]) -> DPResult:
    """Shortest path start -> one point of each layer in turn -> end, solved exactly.

    Standard Viterbi recursion; FLOPs are counted as :data:`FLOPS_PER_EDGE` per edge of the
    layered graph (the paper's Fig. 5 reports this count against K).
    """
    if not layers:
        return DPResult(np.empty((0, 2)), float(np.linalg.norm(end - start)), 0, ())
    flops = 0
    cost = np.linalg.norm(layers[0] - start, axis=1)
    flops += FLOPS_PER_EDGE * len(layers[0])
    back: list[np.ndarray] = []
    for prev, cur in zip(layers[:-1], layers[1:]):
        d = np.linalg.norm(prev[:, None, :] - cur[None, :, :], axis=2)
        tot = cost[:, None] + d
        arg = np.argmin(tot, axis=0)
        cost = tot[arg, np.arange(len(cur))]
        back.append(arg)
        flops += FLOPS_PER_EDGE * len(prev) * len(cur)
    final = cost + np.linalg.norm(layers[-1] - end, axis=1)
    flops += FLOPS_PER_EDGE * len(layers[-1])
    j = int(np.argmin(final))
    choice = [j]
    for arg in reversed(back):
        j = int(arg[j])
        choice.append(j)
    choice.reverse()
    pts = np.vstack([layers[i][choice[i]] for i in range(len(layers))])
    seq = np.vstack([start[None, :], pts, end[None, :]])
    length = polyline_length(seq)
    return DPResult(pts, length, int(flops), tuple(len(x) for x in layers))
