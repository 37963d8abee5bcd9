"""The route search of the ``best`` planner (close-enough TSP with disk neighbourhoods).

Public API::

    search(problem, stop, seed=0, initial_order=None, progress=None, params=SearchParams())
        -> SearchResult
"""

from .coverage import uncovered_disks
from .ils import SearchParams, SearchResult, search

__all__ = ["search", "SearchParams", "SearchResult", "uncovered_disks"]
