"""dronemule: plan UAV data-collection flights over IoT sensors with communication ranges.

The flight must come within each sensor's range (the close-enough TSP with disk
neighbourhoods). From a sensors file to the files a ground-control station loads, exactly as
``dronemule plan`` plans them (upload-aware: a collection schedule with holds)::

    from dronemule import load_deployment, plan_mission, PlanOptions, MaxRuntime
    dep = load_deployment("farm.geojson", range_m=600, altitude=60,
                          start=(-38.15, 144.30), end=(-38.10, 144.42))
    mission = plan_mission(dep, PlanOptions(method="best", seed=1, channels=1),
                           stop=MaxRuntime(5))
    mission.write("out/", formats="all")

or step by step, with the paper's instant uploads (``--ideal-upload``)::

    from dronemule import load_deployment, solve, Mission, MaxRuntime
    dep = load_deployment("farm.geojson", range_m=600, altitude=60,
                          start=(-38.15, 144.30), end=(-38.10, 144.42))
    res = solve(dep.problem, "best", stop=MaxRuntime(5), seed=1)
    mission = Mission.from_result(res, dep)   # geodesic check, A1 / upload data, energy
    mission.to_dict()                         # plan.json, as the CLI writes it
    mission.write("out/", formats=["plan", "waypoints", "kml", "geojson", "csv"])

or, in the plane: ``solve(Problem.from_points(centers, 2000.0, start=(0, 10_000),
end=(20_000, 10_000)), "best", stop=MaxIterations(200))``; with no-fly polygons,
``problem.with_zones(Zones([polygon_xy], buffer_m=5))`` (every leg routed around them).
"""

from typing import TYPE_CHECKING

from .errors import DronemuleError, InfeasibleError, InputError
from .io.cetsp_reader import read_cetsp
from .mission.deployment import Deployment, load_deployment
from .mission.mission import Mission, UploadModel
from .mission.planner import PlanOptions, plan_mission
from .mission.replan import replan
from .planning.core.problem import Problem
from .planning.core.result import Result, SolveStats
from .planning.core.stop import MaxIterations, MaxRuntime, MultipleCriteria, NoImprovement
from .planning.flight.solve import METHODS, solve, visiting_order

if TYPE_CHECKING:  # loaded lazily by __getattr__ below
    from .energy.rangeopt import optimize_range, range_planner
    from .experiments import reproduce
    from .planning.core.zones import Zones
    from .planning.search import SearchParams

__version__ = "0.1.0"

__all__ = [
    "Problem", "Result", "SolveStats", "solve", "METHODS", "visiting_order", "SearchParams",
    "Zones",
    "MaxRuntime", "MaxIterations", "NoImprovement", "MultipleCriteria",
    "load_deployment", "Deployment", "Mission", "UploadModel", "PlanOptions", "plan_mission",
    "replan",
    "read_cetsp",
    "DronemuleError", "InputError", "InfeasibleError",
    "optimize_range", "range_planner", "reproduce",
]


def __getattr__(name: str) -> object:
    """Lazy access to the heavier parts of the API (search tuning, range optimisation,
    experiments): importing them compiles or loads more than planning needs."""
    if name == "Zones":
        from .planning.core.zones import Zones

        return Zones
    if name == "SearchParams":
        from .planning.search import SearchParams

        return SearchParams
    if name in ("optimize_range", "range_planner"):
        from .energy import rangeopt

        return getattr(rangeopt, name)
    if name == "reproduce":
        from .experiments import reproduce

        return reproduce
    raise AttributeError(name)
