"""A small real-coded genetic algorithm: operators as pure array functions, one engine."""

from .engine import GAConfig, GAResult, run_ga
from .operators import (
    cross_arithmetic,
    cross_blend,
    cross_sbx,
    cross_single_point,
    mutate_gaussian,
    mutate_nonuniform,
    mutate_uniform,
    select_rank,
    select_roulette,
    select_tournament,
)

__all__ = [
    "GAConfig", "GAResult", "run_ga",
    "select_tournament", "select_roulette", "select_rank",
    "cross_single_point", "cross_blend", "cross_sbx", "cross_arithmetic",
    "mutate_uniform", "mutate_gaussian", "mutate_nonuniform",
]
