"""Planning, offline: the problem (map, C-space, start, goal), the B-spline, the
fitness of Eq. 2 over a whole population, the seeding (random waypoints, lattice
routes, the taut route through the tangent graph), the GA, and replanning."""

from .fitness import PathFitness
from .problem import PlanningProblem, build_problem
from .replan import replanner
from .search import PlanResult, plan

__all__ = ["PathFitness", "PlanResult", "PlanningProblem", "build_problem", "plan", "replanner"]
