"""One trial of a sweep, run where an engine puts it: in a pool worker or a Ray task.

A trial is the CLI's run (`gaplan_mj.run.run`, the same generator from the same seed),
quiet, without pictures, and with a recording only when the sweep keeps one. Its line is
the run's summary JSON plus ``trial``: the key, the problem it posed, and the exact
shortest path of the disc for the length ratio.
"""

from __future__ import annotations

import json
import re
import tempfile
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import yaml

from ..config import Scenario, load_scenario, parse_scenario
from ..exceptions import ConfigError
from ..grid.cache import default_dir
from ..grid.cspace import THRESHOLD_TOLERANCE_M
from ..planner import tangent
from ..planner.problem import PlanningProblem, build_problem
from ..run import WALL_CLOCK, RunOptions, run, without_keys
from .spec import Trial

#: the summary's long per-sample arrays, dropped unless the sweep keeps paths
_LONG = ("path_world",)
#: exact references already found in this process: (map, start, goal, radius) -> metres
_REFERENCES: dict[tuple, float] = {}


@dataclass(frozen=True)
class TrialOptions:
    """What every trial of one sweep shares."""

    sim: bool = True
    rrd_dir: Path | None = None
    keep_paths: bool = False
    reference: bool = True


def file_stem(trial_id: str) -> str:
    """A file name for a trial id (its ``|``, ``=``, ``,`` and slashes made safe)."""
    return re.sub(r"[^A-Za-z0-9._#+-]+", "_", trial_id)


def scenario_of(trial: Trial) -> tuple[Scenario, str]:
    """The trial's scenario (its setting's overrides and seed applied) and the text the
    recording stores as its input."""
    c = trial.case
    if c.raw is None:
        return load_scenario(c.source, trial.overrides), c.source.read_text(errors="replace")
    return (parse_scenario(c.raw, source=f"{c.source}: {c.name}", base_dir=c.base_dir or c.source.parent, overrides=trial.overrides),
            yaml.safe_dump(c.raw, sort_keys=False))


def reference_m(problem: PlanningProblem) -> float | None:
    """The exact shortest path of the disc at the radius the benchmark's judge accepts
    (radius - 1 cm): a true lower bound for any path the planner hands on. Memoised in
    the process, since every setting and seed of a problem shares it."""
    if len(problem.targets) != 1:
        return None  # a mission's legs: no single reference
    m = problem.scenario.map
    k = (json.dumps(m.model_dump(mode="json"), sort_keys=True), str(problem.scenario.base_dir),
         tuple(problem.start_xy_m.round(6)), tuple(problem.goal_xy_m.round(6)), round(problem.radius_m, 6))
    if k not in _REFERENCES:
        r = tangent.shortest_path(problem.cspace, problem.start_xy_m, problem.goal_xy_m,
                                  radius_m=problem.radius_m - THRESHOLD_TOLERANCE_M)
        _REFERENCES[k] = round(float(r.length_m), 6)
    return _REFERENCES[k]


def _trial_section(trial: Trial) -> dict:
    c = trial.case
    return {**trial.key, "id": trial.id, "overrides": list(trial.overrides), "problem_set": c.problem_set,
            "octile_m": c.octile_m}


def run_trial(trial: Trial, opts: TrialOptions) -> dict:
    """Run one trial; its output line as a dict. Never raises for a trial's own failure:
    bad input is status ``bad_input``, anything unforeseen is ``error`` with its
    traceback, so one trial cannot stop a sweep of thousands."""
    t0 = time.perf_counter()
    head = _trial_section(trial)
    try:
        scn, text = scenario_of(trial)
        problem = build_problem(scn, cache_dir=default_dir())
    except ConfigError as exc:
        return {"schema": 1, "status": "bad_input", "error": str(exc), "trial": head}
    try:
        with tempfile.TemporaryDirectory(prefix="gaplan-trial-") as tmp:
            rrd = None if opts.rrd_dir is None else Path(opts.rrd_dir) / f"{file_stem(trial.id)}.rrd"
            ro = RunOptions(rrd=rrd, summary=Path(tmp) / "summary.json", no_sim=not opts.sim, quiet=True, pictures=False)
            out = run(scn, text, ro, problem=problem)
        summary = dict(out.summary)
        if not opts.keep_paths and isinstance(summary.get("plan"), dict):
            summary["plan"] = {k: v for k, v in summary["plan"].items() if k not in _LONG}
        if opts.reference and out.plan is not None and out.status != "no_path":
            head["reference_m"] = reference_m(problem)
    except Exception as exc:  # noqa: BLE001 - a trial's defect is its line, not the sweep's end
        return {"schema": 1, "status": "error", "error": repr(exc), "traceback": traceback.format_exc(limit=6), "trial": head}
    head["trial_wall_s"] = round(time.perf_counter() - t0, 4)
    return {**summary, "trial": head}


#: fields that differ between two runs of the same trial (wall clock, cache hits, files)
VARYING = WALL_CLOCK | {"trial_wall_s", "rrd"}


def comparable(line: dict) -> dict:
    """A line without what the wall clock and the file system decide: two engines, or
    two runs, of the same trial give equal ``comparable`` lines."""
    return without_keys(line, VARYING)
