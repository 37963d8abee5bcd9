"""``dronemule warmup``: compile and cache every numba kernel once, ahead of the first plan.

Without it the first planning command of a fresh install compiles the kernels itself (about a
minute, once: numba caches the machine code next to the package, or in its user-wide cache).
``make setup`` does the same with ``python -m dronemule.warmup``.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any


def register(sub: Any) -> None:
    """Add the ``warmup`` sub-command."""
    p = sub.add_parser("warmup", help="compile and cache the numba kernels once (about a minute)",
                       description="Compile and cache every numba kernel, so that no later "
                                   "plan pays for the one-time compilation.")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``warmup``; returns the exit code."""
    from .. import warmup

    sys.stderr.write("dronemule: compiling and caching the numba kernels (about a minute "
                     "once; seconds when they are cached already)\n")
    sys.stderr.flush()
    print(f"dronemule: numba kernels compiled and cached in {warmup.warm_up():.1f} s")
    return 0
