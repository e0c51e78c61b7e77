"""Benchmark tools: problem sets, per-run metrics, the C++ OMPL runner and OMPL's
benchmark-log format. Used by ``scripts/bench.py``; nothing here runs on the CLI path."""

from .metrics import path_metrics
from .ompl_log import write_ompl_log
from .process import timed_process
from .problems import Problem, fixed_pair, random_pairs, read_scen, scen_problems

__all__ = ["Problem", "fixed_pair", "path_metrics", "random_pairs", "read_scen", "scen_problems", "timed_process", "write_ompl_log"]
