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

    warm = warmup.cache_is_warm()
    sys.stderr.write("dronemule: loading the cached numba kernels\n" if warm else
                     "dronemule: compiling the numba kernels once (about a minute)\n")
    sys.stderr.flush()
    seconds = warmup.warm_up()
    print(f"dronemule: numba kernels {'loaded' if warm else 'compiled and cached'} in "
          f"{seconds:.1f} s")
    return 0
