"""dronemule: plan UAV data-collection flights over IoT sensors with communication ranges.

The flight must come within each sensor's range (the close-enough TSP with disk
neighbourhoods). Typical use::

    from dronemule import Problem, solve
    problem = Problem.from_points(centers, 2000.0, start=(0, 10_000), end=(20_000, 10_000))
    result = solve(problem, "best", time_limit=10, seed=1)
    result.length, result.path, result.segment, result.served_at
"""

from .errors import DronemuleError, InfeasibleError, InputError
from .io.cetsp import read_cetsp
from .mission.deployment import Deployment, load_deployment
from .planning.problem import Problem
from .planning.result import Result
from .planning.solve import METHODS, solve, visiting_order
from .planning.stop import MaxIterations, MaxRuntime, MultipleCriteria, NoImprovement

__version__ = "0.1.0"

__all__ = [
    "Problem", "Result", "solve", "METHODS", "visiting_order",
    "MaxRuntime", "MaxIterations", "NoImprovement", "MultipleCriteria",
    "load_deployment", "Deployment", "read_cetsp",
    "DronemuleError", "InputError", "InfeasibleError",
    "optimize_range", "reproduce",
]


def __getattr__(name: str):
    """Lazy access to the heavier parts of the API (range optimisation, experiments)."""
    if name == "optimize_range":
        from .energy.rangeopt import optimize_range

        return optimize_range
    if name == "reproduce":
        from .experiments import reproduce

        return reproduce
    raise AttributeError(name)
