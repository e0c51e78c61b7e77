"""The planner presets (README, "Presets"): ``seed``, the report's Table 2 exactly, and
``default``, the project's best measured settings."""

from __future__ import annotations

from typing import Any

#: The report's Table 2, literally (mutation_width in cells, as the report's genes are cells).
SEED_PRESET: dict[str, Any] = {
    "population": 40, "waypoints": 5, "crossover_rate": 0.8, "mutation_rate": 0.1,
    "tournament_size": 2, "mutation_width": 0.5, "max_generations": 300, "min_generations": 100,
    "selection": "tournament", "crossover": "single_point", "mutation": "uniform", "elitism": 0,
    "init": "random", "grow_waypoints": False, "stall_generations": 20, "tolerance": 1e-4,
    "mutation_width_m": None, "mutation_decay": 1.0, "taut": False,
}
#: The project's best measured settings (README, "Presets").
DEFAULT_PRESET: dict[str, Any] = {
    "population": 48, "waypoints": 5, "crossover_rate": 0.9, "mutation_rate": 0.05,
    "tournament_size": 3, "mutation_width": 0.5, "max_generations": 150, "min_generations": 10,
    "selection": "tournament", "crossover": "sbx", "mutation": "gaussian", "elitism": 2,
    "init": "routes", "grow_waypoints": True, "stall_generations": 10, "tolerance": 1e-3,
    "mutation_width_m": 0.02, "mutation_decay": 0.05, "route_fraction": 1.0, "route_jitter_m": 0.05,
    "taut": True,
}
PRESETS = {"seed": SEED_PRESET, "default": DEFAULT_PRESET}
