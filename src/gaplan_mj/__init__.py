"""gaplan_mj: GA path planning with B-spline smoothing, driven by a simulated AmigoBot
in MuJoCo and recorded to rerun.

Data flows one way: scenario file -> `Scenario` -> `PlanningProblem` (map, C-space)
-> `plan` (GA + B-spline) -> `simulate` (MuJoCo) -> recording + summary.
"""

__version__ = "0.1.0"

from .config import PRESETS, Scenario, load_scenario, parse_scenario
from .grid.cspace import CSpace
from .exceptions import ConfigError, GaplanError, MapError
from .grid.loaders import load_map_file
from .grid.maps import OccupancyGrid
from .planner.search import PlanResult, plan
from .planner.problem import PlanningProblem, build_problem

__all__ = [
    "__version__", "PRESETS", "Scenario", "load_scenario", "parse_scenario", "CSpace", "ConfigError",
    "GaplanError", "MapError", "OccupancyGrid", "load_map_file", "PlanResult", "plan", "PlanningProblem",
    "build_problem",
]
