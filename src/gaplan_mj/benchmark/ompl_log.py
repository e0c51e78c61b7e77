"""OMPL's benchmark log, the text that ``ompl_benchmark_statistics.py`` (shipped in the
``ompl`` Python package) turns into the SQLite database Planner Arena reads.

One log holds one experiment (a map here): planners, each with a property list and one
line of values per run. The layout follows ``ompl/tools/Benchmark.cpp``'s writer and
the parser ``readBenchmarkLog``: every value is followed by ``"; "``, booleans are 0/1,
missing values are written empty (the parser stores them as NULL).
"""

from __future__ import annotations

import math
import platform
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

#: SQL type per Python value type
_TYPES = {bool: "BOOLEAN", int: "INTEGER", float: "REAL", str: "VARCHAR(128)"}


def _value(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float) and not math.isfinite(v):
        return ""
    if isinstance(v, str):
        return v.replace(";", ",").replace("\n", " ")
    return repr(v) if isinstance(v, float) else str(v)


def write_ompl_log(
    path: Path,
    experiment: str,
    planners: Mapping[str, Sequence[Mapping[str, Any]]],
    properties: Sequence[tuple[str, type]],
    *,
    time_limit_s: float,
    setup: str = "",
    seed: int = 0,
    total_time_s: float = 0.0,
    memory_limit_mb: float = 0.0,
    version: str = "gaplan_mj",
) -> Path:
    """Write one experiment.

    Args:
        path: The log file to write.
        experiment: Experiment name (one word: spaces become underscores).
        planners: Planner name -> its runs, each a mapping from property name to value.
        properties: ``(name, type)`` of every run property, in order; names may hold
            spaces (``"time"``, ``"solution length"``), types are bool/int/float/str.
        time_limit_s: The longest budget of the experiment [s].
    """
    lines = [
        f"{version} version 0.1.0",
        f"Experiment {experiment.replace(' ', '_')}",
        f"Running on {platform.node() or 'localhost'}",
        f"Starting at {time.strftime('%Y-%m-%d %H:%M:%S')}",
        "<<<|",
        setup.strip() or experiment,
        "|>>>",
        "<<<|",
        f"{platform.machine()} {platform.processor()}".strip(),
        "|>>>",
        f"{int(seed)} is the random seed",
        f"{float(time_limit_s)!r} seconds per run",
        f"{float(memory_limit_mb)!r} MB per run",
        f"{float(total_time_s)!r} seconds spent to collect the data",
        "0 enum types",
        f"{len(planners)} planners",
    ]
    for name, runs in planners.items():
        lines += [name, "0 common properties", f"{len(properties)} properties for each run"]
        lines += [f"{p} {_TYPES[t]}" for p, t in properties]
        lines.append(f"{len(runs)} runs")
        for r in runs:
            lines.append("".join(_value(r.get(p)) + "; " for p, _ in properties))
        lines.append(".")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path
