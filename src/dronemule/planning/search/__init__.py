"""The route search of the ``best`` planner (close-enough TSP with disk neighbourhoods).

:mod:`.ils` drives it (start tour, pool of late-acceptance trajectories, final polish),
:mod:`.localsearch` holds its numba operators on the turning sequence, :mod:`.construct`
the preprocessing (essential disks, neighbour lists, Hilbert start order) and
:mod:`.coverage` the grid that tells which disks a segment serves, :mod:`.crossover` the
recombination of two trajectories of the pool. For heavy overlap and long
tours: :mod:`.reduce` (proxy disks), :mod:`.sweep` (boustrophedon starts on dense instances)
and :mod:`.windows` (the search on one stretch of a long tour at a time).

Public API::

    search(problem, stop, seed=0, initial_order=None, progress=None, params=SearchParams())
        -> SearchResult
"""

from .coverage import uncovered_disks
from .ils import SearchParams, SearchResult, search

__all__ = ["search", "SearchParams", "SearchResult", "uncovered_disks"]
