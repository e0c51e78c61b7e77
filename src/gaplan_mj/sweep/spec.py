"""The sweep file (CONTRACT §1, "Batch runs") and its trials.

A sweep is scenarios and problem sets × settings × seeds. Every trial is named by its
key — which scenario or problem, which setting, which seed — and everything it does
follows from that key alone (the seed is the planner's, and the generator is made from it
in the trial), so the order trials run in, or the engine that runs them, never changes a
line of the output.

    scenarios: [s1.yaml, s2.yaml]              # base scenarios, run as they are
    problems:                                  # problem sets: start/goal pairs posed on a map
      - {map: maps/lab.yaml, random: 10}       #   seeded random pairs (gaplan_mj.benchmark.problems)
      - {map: {file: arena.map, resolution: 0.5}, scen: arena.map.scen, count: 10}
    seeds: [1, 2, 3]                           # or {count: 10} (1..10), or {count: 10, first: 100}
    grid: {planner.preset: [default, seed]}    # every combination of --set overrides
    settings: [[planner.population=80], {name: wide, set: [planner.mutation_width=1.0]}]
    set: [sim.max_time=60]                     # applied to every trial
    sim: true                                  # false: plan only
    keep: {rrd: false, paths: false}           # per trial: the .rrd; the summary's long path arrays
    reference: true                            # the exact shortest path of the disc, for length ratios
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..exceptions import ConfigError

KEYS = ("scenarios", "problems", "seeds", "grid", "settings", "set", "sim", "keep", "reference", "name")
PROBLEM_KEYS = ("map", "random", "scen", "count", "scenario", "min_m", "max_m", "name")


@dataclass(frozen=True)
class Setting:
    """One combination of overrides: ``name`` (``base`` when there are none) and the
    ``KEY=VALUE`` strings, in ``--set`` form."""

    name: str
    overrides: tuple[str, ...]


@dataclass(frozen=True)
class Case:
    """What a trial plans on: a base scenario file as it is (``problem`` None), or a
    problem's start and goal [m] posed on a map (``raw`` is the scenario mapping)."""

    name: str
    source: Path
    raw: dict | None = None
    base_dir: Path | None = None
    problem: str | None = None
    problem_set: str = "fixed"
    octile_m: float | None = None


@dataclass(frozen=True)
class Trial:
    """One run. ``key`` is what names it in the output (and seeds it)."""

    case: Case
    setting: Setting
    seed: int | None

    @property
    def key(self) -> dict:
        return {"case": self.case.name, "setting": self.setting.name, "seed": self.seed}

    @property
    def id(self) -> str:
        return f"{self.case.name}|{self.setting.name}|seed={self.seed}"

    @property
    def overrides(self) -> tuple[str, ...]:
        seed = () if self.seed is None else (f"planner.seed={self.seed}",)
        return self.setting.overrides + seed


@dataclass(frozen=True)
class SweepSpec:
    path: Path
    name: str
    cases: tuple[Case, ...]
    settings: tuple[Setting, ...]
    seeds: tuple[int | None, ...]
    common: tuple[str, ...] = ()
    sim: bool = True
    keep_rrd: bool = False
    keep_paths: bool = False
    reference: bool = True
    problem_counts: dict = field(default_factory=dict)

    def trials(self) -> list[Trial]:
        """Every trial, in a fixed order: case, then setting, then seed."""
        return [Trial(c, Setting(s.name, self.common + s.overrides), seed)
                for c in self.cases for s in self.settings for seed in self.seeds]


def _fail(where: str, key: str, msg: str) -> ConfigError:
    return ConfigError(f"{where}: {key}: {msg}")


def _seeds(v: Any, where: str) -> tuple[int | None, ...]:
    if v is None:
        return (None,)  # each scenario's own planner.seed
    if isinstance(v, dict):
        bad = set(v) - {"count", "first"}
        if bad or not isinstance(v.get("count"), int) or v["count"] < 1:
            raise _fail(where, "seeds", f"{v!r} must be a list of integers or {{count: N, first: 1}} with N >= 1")
        first = v.get("first", 1)
        if not isinstance(first, int) or first < 0:
            raise _fail(where, "seeds.first", f"{first!r} must be a non-negative integer")
        return tuple(range(first, first + v["count"]))
    if isinstance(v, list) and v and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in v):
        if len(set(v)) != len(v):
            raise _fail(where, "seeds", f"{v!r} repeats a seed; each trial must have its own key")
        return tuple(v)
    raise _fail(where, "seeds", f"{v!r} must be a list of non-negative integers or {{count: N}}")


def assignment(key: str, value: Any) -> str:
    """``KEY=VALUE`` in ``--set`` form (the value as YAML)."""
    return f"{key}={yaml.safe_dump(value, default_flow_style=True, width=math.inf).strip().removesuffix('...').strip()}"


def parse_settings(grid: Any, settings: Any, where: str) -> tuple[Setting, ...]:
    combos: list[tuple[str, ...]] = [()]
    if grid is not None:
        if not isinstance(grid, dict) or not grid:
            raise _fail(where, "grid", f"{grid!r} must map dotted keys to lists of values, e.g. {{planner.population: [40, 80]}}")
        axes = []
        for k, vals in grid.items():
            if not isinstance(vals, list) or not vals:
                raise _fail(where, f"grid.{k}", f"{vals!r} must be a non-empty list of values")
            axes.append([assignment(str(k), v) for v in vals])
        combos = [tuple(c) for c in itertools.product(*axes)]
    listed: list[tuple[str | None, tuple[str, ...]]] = [(None, ())]
    if settings is not None:
        if not isinstance(settings, list) or not settings:
            raise _fail(where, "settings", f"{settings!r} must be a list of override lists or {{name, set}} mappings")
        listed = []
        for i, s in enumerate(settings):
            name, ovs = (s.get("name"), s.get("set", [])) if isinstance(s, dict) else (None, s)
            if isinstance(s, dict) and set(s) - {"name", "set"}:
                raise _fail(where, f"settings[{i}]", f"unknown keys {sorted(set(s) - {'name', 'set'})}; a setting is {{name, set}}")
            if not isinstance(ovs, list) or not all(isinstance(o, str) and "=" in o for o in ovs):
                raise _fail(where, f"settings[{i}]", f"{ovs!r} must be a list of KEY=VALUE strings")
            listed.append((None if name is None else str(name), tuple(ovs)))
    out = []
    for (name, ovs), combo in itertools.product(listed, combos):
        full = tuple(ovs) + combo
        label = ",".join(x for x in ([name] if name else list(ovs)) + list(combo)) or "base"
        out.append(Setting(label, full))
    names = [s.name for s in out]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise _fail(where, "settings", f"two settings are both named {sorted(dup)[0]!r}; give them distinct names")
    return tuple(out)


def _keep(v: Any, where: str) -> tuple[bool, bool]:
    if v is None:
        return False, False
    if not isinstance(v, dict) or set(v) - {"rrd", "paths"} or not all(isinstance(x, bool) for x in v.values()):
        raise _fail(where, "keep", f"{v!r} must be {{rrd: true|false, paths: true|false}}")
    return v.get("rrd", False), v.get("paths", False)


def read_yaml(path: str | Path, what: str) -> dict:
    """A YAML mapping from ``path``, or a `ConfigError` saying what is wrong with it."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: {what} file does not exist")
    try:
        raw = yaml.safe_load(p.read_text(errors="replace"))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f"line {mark.line + 1}" if mark is not None else "?"
        raise ConfigError(f"{p}: {at}: not valid YAML ({getattr(exc, 'problem', exc)})") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{p}: a {what} file is a YAML mapping with 'scenarios' and/or 'problems'")
    return raw


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check a sweep file, and pose its problem sets (which reads their maps)."""
    return sweep_from_raw(read_yaml(path, "sweep"), Path(path))


def sweep_from_raw(raw: dict, p: Path, extra_keys: tuple[str, ...] = ()) -> SweepSpec:
    """A `SweepSpec` from the mapping of the file at ``p`` (paths relative to it); keys
    in ``extra_keys`` belong to an enclosing file (a tune file) and are left alone here."""
    from .problems import pose_problems

    where = str(p)
    from ..config_messages import did_you_mean

    for k in raw:
        if k not in KEYS + extra_keys:
            raise _fail(where, str(k), f"unknown key{did_you_mean(str(k), list(KEYS + extra_keys))}")
    base = p.parent
    cases: list[Case] = []
    scenarios = raw.get("scenarios") or []
    if not isinstance(scenarios, list) or not all(isinstance(s, str) for s in scenarios):
        raise _fail(where, "scenarios", f"{scenarios!r} must be a list of scenario files (relative to the sweep file)")
    for s in scenarios:
        f = (base / s).resolve()
        if not f.is_file():
            raise _fail(where, "scenarios", f"'{s}' does not exist (looked for {f})")
        cases.append(Case(Path(s).stem, f))
    problems = raw.get("problems") or []
    if not isinstance(problems, list):
        raise _fail(where, "problems", f"{problems!r} must be a list of {{map, random: N}} or {{map, scen, count: N}}")
    posed, counts = pose_problems(problems, base, where)
    cases += posed
    if not cases:
        raise ConfigError(f"{p}: nothing to run: give 'scenarios' or 'problems'")
    names = [c.name for c in cases]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise _fail(where, "scenarios", f"two cases are both named {dup[0]!r}; scenario names (file stems) must differ")
    common = raw.get("set") or []
    if not isinstance(common, list) or not all(isinstance(o, str) and "=" in o for o in common):
        raise _fail(where, "set", f"{common!r} must be a list of KEY=VALUE strings")
    for k in ("sim", "reference"):
        if k in raw and not isinstance(raw[k], bool):
            raise _fail(where, k, f"{raw[k]!r} must be true or false")
    keep_rrd, keep_paths = _keep(raw.get("keep"), where)
    return SweepSpec(p.resolve(), str(raw.get("name") or p.stem), tuple(cases), parse_settings(raw.get("grid"), raw.get("settings"), where),
                     _seeds(raw.get("seeds"), where), tuple(common), raw.get("sim", True), keep_rrd, keep_paths,
                     raw.get("reference", True), counts)
