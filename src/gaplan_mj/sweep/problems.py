"""Problem sets of a sweep file posed as cases: a map, and start/goal pairs on it.

The pairs are the benchmark's (`gaplan_mj.benchmark.problems`): seeded random pairs whose
generator is made from the map's name (name a map as ``scripts/bench.py`` does — ``lab``,
``tb3_world``, ``dao_arena`` … — and the pairs are the benchmark's own), or the rows of a
MovingAI ``.scen`` file. Each pair becomes a scenario in world metres on that map, with
the robot and planner keys of ``scenario:`` if one is named.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

from ..benchmark.problems import random_pairs, scen_problems
from ..config import parse_scenario
from ..exceptions import ConfigError
from ..grid.cache import default_dir
from ..grid.cspace import CSpace, robot_radius_m
from ..planner.problem import load_grid
from .spec import PROBLEM_KEYS, Case

#: what a problem replaces in its base scenario
_POSE_KEYS = ("name", "start", "goal", "goals", "start_yaw_deg", "units")


def _map_spec(m: Any, base: Path) -> dict:
    spec = {"file": m} if isinstance(m, str) else copy.deepcopy(m)
    if not isinstance(spec, dict) or not isinstance(spec.get("file"), str):
        raise ValueError("must be a map file or {file: ..., resolution: ...}")
    spec["file"] = str((base / spec["file"]).resolve())
    if isinstance(spec.get("keepout"), str):
        spec["keepout"] = str((base / spec["keepout"]).resolve())
    return spec


def _base_raw(entry: dict, base: Path, where: str, i: int) -> tuple[dict, Path]:
    """The scenario mapping a problem set is posed on, and the folder its paths are relative to."""
    raw: dict = {}
    folder = base
    if entry.get("scenario") is not None:
        f = (base / str(entry["scenario"])).resolve()
        if not f.is_file():
            raise ConfigError(f"{where}: problems[{i}].scenario: '{entry['scenario']}' does not exist (looked for {f})")
        raw = yaml.safe_load(f.read_text()) or {}
        folder = f.parent
    if entry.get("map") is not None:
        try:
            raw["map"] = _map_spec(entry["map"], base)
        except ValueError as exc:
            raise ConfigError(f"{where}: problems[{i}].map: {entry['map']!r} {exc}") from None
    elif "map" not in raw:
        raise ConfigError(f"{where}: problems[{i}]: give a 'map' (or a 'scenario' that has one)")
    for k in _POSE_KEYS:
        raw.pop(k, None)
    return raw, folder


def _name(entry: dict, raw: dict) -> str:
    if entry.get("name"):
        return str(entry["name"])
    m = raw["map"]
    return Path(m if isinstance(m, str) else m["file"]).stem


def pose_problems(entries: list, base: Path, where: str) -> tuple[list[Case], dict]:
    """Cases for the ``problems:`` entries of a sweep file at ``where`` (paths relative
    to ``base``), and per map how many pairs each set gave (``.scen`` counts as the
    benchmark reports them)."""
    cases: list[Case] = []
    counts: dict = {}
    for i, e in enumerate(entries):
        if not isinstance(e, dict) or set(e) - set(PROBLEM_KEYS):
            bad = sorted(set(e) - set(PROBLEM_KEYS)) if isinstance(e, dict) else e
            raise ConfigError(f"{where}: problems[{i}]: {bad!r}: a problem set is {{map, random: N}} or {{map, scen: FILE, count: N}}")
        has_random, has_scen = e.get("random") is not None, e.get("scen") is not None
        if has_random == has_scen:
            raise ConfigError(f"{where}: problems[{i}]: give exactly one of 'random: N' and 'scen: FILE'")
        n = e.get("random") if has_random else e.get("count", 10)
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise ConfigError(f"{where}: problems[{i}]: {'random' if has_random else 'count'}: {n!r} must be a positive integer")
        raw, folder = _base_raw(e, base, where, i)
        name = _name(e, raw)
        probe = parse_scenario({**raw, "units": "metres", "start": [0.0, 0.0], "goal": [0.0, 0.0]},
                               source=f"{where}: problems[{i}]", base_dir=folder)
        cs = CSpace(load_grid(probe), robot_radius_m(probe.robot.margin), probe.map.representation,
                    max_memory_mb=probe.map.max_memory_mb, cache_dir=default_dir())
        band = {k: float(e[k]) for k in ("min_m", "max_m") if e.get(k) is not None}
        if has_random:
            ps = random_pairs(cs, name, n, **band)
            counts[name] = {"random": len(ps)}
        else:
            scen = (base / str(e["scen"])).resolve()
            if not scen.is_file():
                raise ConfigError(f"{where}: problems[{i}].scen: '{e['scen']}' does not exist (looked for {scen})")
            try:
                ps, c = scen_problems(cs, name, scen, n, **band)
            except ValueError as exc:
                raise ConfigError(f"{where}: problems[{i}].scen: {exc}") from None
            counts[name] = {"scen": c}
        for pb in ps:
            r = {**copy.deepcopy(raw), "name": pb.name, "units": "metres", "start": list(pb.start_xy_m), "goal": list(pb.goal_xy_m)}
            cases.append(Case(pb.name, Path(where), r, folder, pb.name, pb.problem_set, pb.octile_m))
    return cases, counts
