"""The search's preprocessing (essential disks) against a brute-force oracle."""

from __future__ import annotations

import numpy as np
import pytest

from dronemule.planning.search.construct import essential_disks


def brute_essential(c: np.ndarray, r: np.ndarray, start, end) -> np.ndarray:
    """O(n^2) definition: drop disks holding start/end (with the 1e-9 r slack the search
    uses for the ends) and disks containing another disk (of identical ones keep the first)."""
    n = r.size
    keep = []
    for a in range(n):
        if any(np.hypot(*(np.asarray(p, float) - c[a])) <= r[a] for p in (start, end)):
            continue
        keep.append(a)
    out = []
    for a in keep:
        dom = False
        for b in keep:
            if b == a:
                continue
            d = float(np.hypot(*(c[b] - c[a])))
            if d + r[b] <= r[a] and not (d == 0.0 and r[b] == r[a] and b > a):
                dom = True
                break
        if not dom:
            out.append(a)
    return np.asarray(out, np.int64)


@pytest.mark.parametrize("seed", range(6))
def test_essential_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = 300
    c = rng.uniform(0, 100, (n, 2))
    r = rng.uniform(1, 12, n)
    # nested and identical disks, the cases the rule is about
    c[10:20] = c[0:10]
    r[10:20] = r[0:10]
    c[20:30] = c[30:40] + rng.uniform(-0.5, 0.5, (10, 2))
    r[20:30] = r[30:40] + 2.0
    start = end = np.array([-50.0, -50.0])
    got = essential_disks(c, r, start, end)
    want = brute_essential(c, r, start, end)
    assert np.array_equal(got, want)
    # every dropped disk contains some kept disk (so serving the kept ones serves it)
    dropped = np.setdiff1d(np.arange(n), got)
    for a in dropped:
        d = np.hypot(*(c[got] - c[a]).T)
        assert np.any(d + r[got] <= r[a])
