"""Generate the CETSP instance families of the benchmarks as ``.cetsp`` files (seeded).

Families
--------
random
    The pair-center benchmark generator: ``n`` disks, centres uniform in ``[-n, n]^2``, radius
    ``n * U(0.01, 0.02)`` (the disks cover the square about three times over); depot at the
    origin.
structured
    A jittered square lattice of ``n`` points (spacing 1, jitter U(-0.25, 0.25)), radius
    U(0.2, 0.5); depot at the lattice centre.
spiral
    Nested groups of overlapping disks along an Archimedean spiral (in the style of Mennell's
    ``bubbles``): groups of 5-12 disks whose radii overlap their neighbours'.
randrad
    Random centres in a square of side ``10 sqrt(n)`` with random radii U(0.1, 3) x spacing
    (in the style of Mennell's ``*rdmRad`` instances).
bubbles
    Heavily overlapping bands in the style of Mennell's ``bubbles``: groups of 3-9 nested
    rings (square frames, or circles) of disks spaced 10 apart along the ring and 10 between
    rings, one radius per group of 10 x U(0.9, 1.1) (every disk overlaps its ring and ring
    neighbours; a band is wider than a disk, so the tour must weave through it), the groups
    on a grid; depot at the plane's centre (a lone band's centre, as in Mennell's).

Usage::

    python benchmarks/gen_instances.py random 16384 --seed 1 --output /tmp/r16k.cetsp
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np


def random_family(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, tuple]:
    """Centres uniform in [-n, n]^2, radius n U(0.01, 0.02), depot at the origin."""
    c = rng.uniform(-n, n, (n, 2))
    r = n * rng.uniform(0.01, 0.02, n)
    return c, r, (0.0, 0.0)


def structured_family(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, tuple]:
    """Jittered lattice of n points, radius U(0.2, 0.5), depot at the centre."""
    side = int(math.ceil(math.sqrt(n)))
    g = np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2)[:n]
    c = g + rng.uniform(-0.25, 0.25, (n, 2))
    r = rng.uniform(0.2, 0.5, n)
    return c.astype(float), r, (side / 2.0, side / 2.0)


def spiral_family(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, tuple]:
    """Groups of overlapping disks along an Archimedean spiral (bubbles-like)."""
    cs, rs = [], []
    t = 0.0
    while len(cs) < n:
        t += 0.9
        rad = 3.0 + 2.5 * t
        gx, gy = rad * math.cos(t), rad * math.sin(t)
        k = int(rng.integers(5, 13))
        base = rng.uniform(1.5, 3.0)
        ang0 = rng.uniform(0, 2 * math.pi)
        for j in range(k):
            a = ang0 + 2 * math.pi * j / k
            cs.append((gx + base * math.cos(a), gy + base * math.sin(a)))
            rs.append(base * rng.uniform(0.5, 0.9))
    return np.asarray(cs[:n]), np.asarray(rs[:n]), (0.0, 0.0)


def randrad_family(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, tuple]:
    """Random centres, random radii of 0.1-3 times the mean spacing."""
    side = 10.0 * math.sqrt(n)
    c = rng.uniform(0, side, (n, 2))
    spacing = side / math.sqrt(n)
    r = spacing * rng.uniform(0.1, 3.0, n)
    return c, r, (side / 2.0, side / 2.0)


def _ring(shape: str, half: float, step: float) -> np.ndarray:
    """Points every ``step`` along a square frame of half-side ``half`` or a circle of radius
    ``half`` (centred at the origin)."""
    if shape == "circle":
        k = max(3, int(round(2 * math.pi * half / step)))
        a = 2 * math.pi * np.arange(k) / k
        return half * np.stack([np.cos(a), np.sin(a)], 1)
    k = max(1, int(round(2 * half / step)))
    t = np.linspace(-half, half, k + 1)[:-1]
    return np.concatenate([np.stack([t, np.full_like(t, -half)], 1),
                           np.stack([np.full_like(t, half), t], 1),
                           np.stack([-t, np.full_like(t, half)], 1),
                           np.stack([np.full_like(t, -half), -t], 1)])


def bubbles_family(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, tuple]:
    """Thick bands of nested rings of heavily overlapping disks (Mennell's bubbles style)."""
    step = 10.0
    groups = []
    total = 0
    while total < n:
        shape = "square" if rng.random() < 0.7 else "circle"
        inner = step * int(rng.integers(2, 6))
        rings = int(rng.integers(3, 10))
        pts = np.concatenate([_ring(shape, inner + j * step, step) for j in range(rings)])
        rad = step * rng.uniform(0.9, 1.1)   # one radius per band, as in Mennell's
        groups.append((pts, np.full(pts.shape[0], rad)))
        total += pts.shape[0]
    cells = int(math.ceil(math.sqrt(len(groups))))
    pitch = 2 * (5 + 9) * step + 4 * step
    slots = rng.permutation(cells * cells)[: len(groups)]
    cs = [g + pitch * np.array([slot % cells, slot // cells], float)
          for (g, _), slot in zip(groups, slots)]
    c = np.concatenate(cs)[:n]
    r = np.concatenate([rr for _, rr in groups])[:n]
    mid = (c.min(0) + c.max(0)) / 2
    return c, r, (float(mid[0]), float(mid[1]))


FAMILIES = {"bubbles": bubbles_family, "random": random_family, "structured": structured_family,
            "spiral": spiral_family, "randrad": randrad_family}


def write_cetsp(path: Path, centers: np.ndarray, radii: np.ndarray, depot: tuple) -> None:
    """Write Mennell's ``x y z radius demand`` format with the depot in a comment."""
    lines = [f"//Depot: {depot[0]:.10g}, {depot[1]:.10g}, 0"]
    lines += [f"{x:.10g} {y:.10g} 0 {r:.10g} 1" for (x, y), r in zip(centers, radii)]
    path.write_text("\n".join(lines) + "\n")


def main() -> None:
    """Command line: family, n, seed, output file."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("family", choices=sorted(FAMILIES))
    ap.add_argument("n", type=int)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--output", required=True)
    a = ap.parse_args()
    c, r, depot = FAMILIES[a.family](a.n, np.random.default_rng(a.seed))
    write_cetsp(Path(a.output), c, r, depot)


if __name__ == "__main__":
    main()
