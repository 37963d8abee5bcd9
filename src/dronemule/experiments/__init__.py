"""Reproduction of the paper's section V-B figures (``dronemule reproduce``).

>>> from dronemule.experiments import reproduce          # doctest: +SKIP
>>> files = reproduce("out/repro", quick=True)           # doctest: +SKIP
>>> sorted(files)[:2]                                    # doctest: +SKIP
['fig2_energy_vs_range.csv', 'fig2_energy_vs_range.json']

Modules: :mod:`.trials` (one random deployment -> range optimisation), :mod:`.runner`
(cache, process pool, Dask, progress bar), :mod:`.study` (the study's settings and trials,
running them, the files of each figure), :mod:`.statistics` (confidence intervals and the
table of each figure) and :mod:`.plotting` (the PNGs).
"""

from __future__ import annotations

from .study import FIGURES, Study, reproduce
from .trials import run_trial

__all__ = ["reproduce", "Study", "FIGURES", "run_trial"]
