"""Scenario files (CONTRACT §2): read, override, validate once, and hand on typed values.

Everything below this module trusts its inputs; everything wrong with a scenario is
raised here as one `ConfigError` line naming the file, the key and the value.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, Discriminator, Field, Tag, ValidationError, field_validator, model_validator

from .config_messages import did_you_mean, format_loc, resolve_value
from .exceptions import ConfigError

from .config_base import Box, Finite, NonNeg, Positive, Rate, Strict  # noqa: F401  (re-exported)
from .config_world import MapErrorConfig, SensorsConfig, WalkerConfig, WorldConfig  # noqa: F401


class MapConfig(Strict):
    """Where the occupancy grid comes from (`file` or inline `grid`)."""

    file: str | None = None
    grid: list[str] | None = None
    resolution: Positive | None = None
    origin: tuple[Finite, Finite] | None = None
    unknown: Literal["blocked", "free"] = "blocked"
    representation: Literal["auto", "dense", "sparse"] = "auto"
    max_memory_mb: Positive | None = 4096.0
    # plain-image reading rules (ROS map_server's, with its defaults)
    negate: Literal[0, 1] = 0
    occupied_thresh: Rate = 0.65
    free_thresh: Rate = 0.196
    mode: Literal["trinary", "scale", "raw"] = "trinary"
    #: ARIA ForbiddenLine/ForbiddenArea cairns block planning (never physics or sensors).
    forbidden: bool = True
    #: A Nav2 keepout mask (map_server YAML + image, relative to the scenario): its
    #: occupied cells are forbidden like an ARIA forbidden area.
    keepout: str | None = None
    #: ARIA Sim.BoxObstacle sectors become boxes in the simulated world (not the map).
    sim_boxes: bool = True

    @model_validator(mode="after")
    def _one_source(self):
        if (self.file is None) == (self.grid is None):
            raise ValueError("give exactly one of 'file' or 'grid'")
        if self.grid is not None and self.resolution is None:
            raise ValueError("an inline grid needs 'resolution' in metres per cell")
        return self


class RobotConfig(Strict):
    model: Literal["amigobot"] = "amigobot"
    margin: NonNeg = 0.03
    sensors: SensorsConfig = SensorsConfig()


class PlannerConfig(Strict):
    """The GA. Unset keys come from the preset (`default` or `seed`)."""

    preset: Literal["default", "seed"] = "default"
    seed: int = 1
    population: Annotated[int, Field(ge=2)] = 40
    waypoints: Annotated[int, Field(ge=1, le=1000)] = 5
    crossover_rate: Rate = 0.8
    mutation_rate: Rate = 0.1
    tournament_size: Annotated[int, Field(ge=1)] = 2
    mutation_width: Positive = 0.5
    mutation_width_m: Positive | None = None
    mutation_decay: Annotated[float, Field(gt=0.0, le=1.0)] = 1.0
    max_generations: Annotated[int, Field(ge=1)] = 300
    min_generations: Annotated[int, Field(ge=0)] = 100
    selection: Literal["tournament", "roulette", "rank"] = "tournament"
    crossover: Literal["single_point", "blend", "sbx", "arithmetic"] = "single_point"
    mutation: Literal["uniform", "gaussian", "nonuniform"] = "uniform"
    elitism: Annotated[int, Field(ge=0)] = 0
    blx_alpha: NonNeg = 0.5
    sbx_eta: Positive = 15.0
    nonuniform_b: Positive = 2.0
    degree: Annotated[int, Field(ge=1, le=5)] = 3
    stall_generations: Annotated[int, Field(ge=1)] = 20
    tolerance: NonNeg = 1e-4
    time_budget_s: Positive | None = None
    init: Literal["random", "routes"] = "random"
    init_budget: Annotated[int, Field(ge=1)] = 20000
    route_fraction: Rate = 0.5
    route_jitter_m: NonNeg = 0.05
    # with init: routes, also seed the route made taut (tangent graph) and fitted
    taut: bool = False
    # what the GA minimises: path length (Eq. 2) or the minimum traversal time under
    # the controller's speed and acceleration limits (report goal 5)
    objective: Literal["length", "time"] = "length"
    grow_waypoints: bool = False
    max_waypoints: Annotated[int, Field(ge=1, le=1000)] = 400
    clearance_weight: NonNeg = 0.0
    clearance_target_m: NonNeg = 0.1
    curvature_weight: NonNeg = 0.0

    @model_validator(mode="after")
    def _generations(self):
        if self.max_generations < self.min_generations:
            raise ValueError(
                f"max_generations ({self.max_generations}) is below min_generations ({self.min_generations})"
            )
        if self.tournament_size > self.population:
            raise ValueError(f"tournament_size ({self.tournament_size}) exceeds population ({self.population})")
        if self.elitism >= self.population:
            raise ValueError(f"elitism ({self.elitism}) must be below population ({self.population})")
        return self


from .presets import DEFAULT_PRESET, PRESETS, SEED_PRESET  # noqa: E402,F401  (re-exported)


class ControllerConfig(Strict):
    type: Literal["pid", "p_leader", "rpp"] = "pid"
    lc: Finite = 10.0
    rc: Finite = 0.5
    pose_source: Literal["odometry", "truth"] = "odometry"
    # encoders: ARIA's bare wheel difference, which a shove, a slip or a turn in place
    # among clutter turns unseen; gyro: odometry's rotation from the IMU, the wheels'
    # difference still learnt against it (gyro-corrected odometry, as ARIA's robots
    # with a gyro and robot_localization's wheel + IMU fusion). Not the default: with
    # map error it reaches more goals but touched once where the encoders did not (README)
    heading_source: Literal["encoders", "gyro"] = "encoders"
    # sonar: the odometry is corrected by the sonars against the map (an EKF, see
    # localisation.py); none: dead reckoning alone, as ARIA's bare odometry
    localisation: Literal["sonar", "none"] = "sonar"
    replan_distance: Positive = 0.3
    max_replans: Annotated[int, Field(ge=0, le=20)] = 3
    # slow down so the robot can always stop before what its front sonars see
    sonar_guard: bool = True
    #: Held still by the guard this long [s] (something ahead: a person may walk on),
    #: the robot stops for good and replans round what its sonars saw.
    wait_s: Positive = 2.0
    #: Stop for a person coming ahead while braking still stops short (nav/movers.py).
    yield_to_movers: bool = True
    #: Marks of what held the robot up are forgotten after this long [s] (None: never).
    mark_decay_s: Positive | None = 60.0
    # crosstrack/heading PID (gains per README "Controllers")
    kp_crosstrack: NonNeg = 8.0
    ki_crosstrack: NonNeg = 0.5
    kd_crosstrack: NonNeg = 0.3
    kp_heading: NonNeg = 3.0
    kp_along: NonNeg = 1.5
    leader_gap_m: Positive = 0.25
    # inner wheel-speed loop: [N m / (rad/s)], [N m / rad], [N m s / rad]
    wheel_kp: NonNeg = 0.2
    wheel_ki: NonNeg = 2.0
    wheel_kd: NonNeg = 0.0
    max_speed: Positive = 0.75
    max_rot_speed: Positive = 0.87
    accel: Positive = 0.3
    decel: Positive = 0.75
    max_lat_accel: Positive = 0.3
    # turn in place toward the path before following it, at the start and after every
    # replan (Nav2's RotationShimController); None: on for pid and rpp, off for the
    # report's p_leader
    rotate_first: bool | None = None
    # Regulated Pure Pursuit (controller.type: rpp), Nav2's parameter names and defaults
    # but the speed: None drives at max_speed
    rpp_desired_speed: Positive | None = None
    rpp_lookahead_time: Positive = 1.5
    rpp_min_lookahead: Positive = 0.3
    rpp_max_lookahead: Positive = 0.9
    rpp_min_radius: Positive = 0.9
    rpp_min_speed: Positive = 0.25
    rpp_approach_distance: Positive = 0.6
    rpp_cost_scaling_dist: Positive = 0.6
    rpp_cost_scaling_gain: Positive = 1.0


class SimConfig(Strict):
    max_time: Positive = 120.0
    goal_tolerance: Positive = 0.05
    timestep: Annotated[float, Field(gt=0.0, le=0.05, allow_inf_nan=False)] = 0.002
    log_hz: Annotated[float, Field(gt=0.0, le=500.0)] = 50.0
    stop_speed: Positive = 0.02
    #: Where a goal has a heading (ARIA GoalWithHeading, a dock): reached also means
    #: facing it within this many degrees.
    goal_heading_tolerance_deg: Annotated[float, Field(gt=0.0, le=180.0, allow_inf_nan=False)] = 10.0


class PushConfig(Strict):
    time_s: NonNeg = 5.0
    impulse_Ns: tuple[Finite, Finite] = (0.0, 2.0)


class KidnapConfig(Strict):
    time_s: NonNeg = 5.0
    # [dx m, dy m, dyaw deg]: the robot is carried this far, in the world frame, at rest
    offset: tuple[Finite, Finite, Finite] = (0.5, 0.0, 90.0)


class FaultsConfig(Strict):
    odometry_error: NonNeg = 0.0
    wheel_radius_error: Annotated[float, Field(gt=-0.5, lt=0.5, allow_inf_nan=False)] = 0.0
    floor_friction: Positive | None = None
    push: PushConfig | None = None
    sonar_noise_m: NonNeg = 0.0
    kidnap: KidnapConfig | None = None
    #: Boxes in the world that the map does not hold (a trolley left in the corridor),
    #: ``[x_min, y_min, x_max, y_max]`` in world metres whatever ``units`` says.
    obstacles: list[Box] = []


#: A place: ``[x, y]`` (in the scenario's ``units``) or a name from the map. The
#: discriminator picks the branch by the input's type, so an error names one branch.
Where = Annotated[
    Annotated[tuple[Finite, Finite], Tag("xy")] | Annotated[str, Field(min_length=1), Tag("name")],
    Discriminator(lambda v: "name" if isinstance(v, str) else "xy"),
]


class Scenario(Strict):
    name: str
    map: MapConfig
    units: Literal["cells", "metres"] = "cells"
    start: Where
    goal: Where | None = None
    #: A mission: places visited in order (instead of ``goal``).
    goals: Annotated[list[Where], Field(min_length=1)] | None = None
    start_yaw_deg: Finite | None = None
    robot: RobotConfig = RobotConfig()
    planner: PlannerConfig = PlannerConfig()
    controller: ControllerConfig = ControllerConfig()
    sim: SimConfig = SimConfig()
    faults: FaultsConfig = FaultsConfig()
    world: WorldConfig = WorldConfig()
    #: Folder the scenario's relative paths are resolved against (not a YAML key).
    base_dir: str = Field(default=".", exclude=True)
    source: str = Field(default="<memory>", exclude=True)

    @field_validator("map", mode="before")
    @classmethod
    def _map_shorthand(cls, v):
        return {"file": v} if isinstance(v, str) else v

    @model_validator(mode="after")
    def _goal_or_goals(self):
        if (self.goal is None) == (self.goals is None):
            raise ValueError("give exactly one of 'goal' (one place) or 'goals' (a mission: places in order)")
        return self

    @property
    def targets(self) -> list:
        """The places to reach, in order: ``[goal]`` or ``goals``."""
        return [self.goal] if self.goals is None else list(self.goals)

    def map_path(self) -> Path | None:
        return None if self.map.file is None else (Path(self.base_dir) / self.map.file)


_SUBMODELS: dict[str, type[BaseModel]] = {
    "map": MapConfig, "robot": RobotConfig, "planner": PlannerConfig,
    "controller": ControllerConfig, "sim": SimConfig, "faults": FaultsConfig, "world": WorldConfig,
}
_INTERNAL = {"base_dir", "source"}


def _check_keys(raw: dict, model: type[BaseModel], where: str, prefix: str) -> None:
    fields = [k for k in model.model_fields if k not in _INTERNAL]
    for key, value in raw.items():
        if not isinstance(key, str) or key not in fields:
            raise ConfigError(f"{where}: {prefix}{key}: unknown key{did_you_mean(str(key), fields)}")
        if model is Scenario and key in _SUBMODELS and isinstance(value, dict):
            _check_keys(value, _SUBMODELS[key], where, f"{key}.")
        if model is FaultsConfig and key == "push" and isinstance(value, dict):
            _check_keys(value, PushConfig, where, f"{prefix}push.")
        if model is RobotConfig and key == "sensors" and isinstance(value, dict):
            _check_keys(value, SensorsConfig, where, f"{prefix}sensors.")


def apply_override(raw: dict, assignment: str, where: str = "--set") -> None:
    """Apply ``KEY=VALUE`` (dotted key, YAML value) to the raw scenario mapping in place."""
    key, sep, text = assignment.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"{where}: {assignment!r} is not KEY=VALUE, e.g. --set planner.population=80")
    try:
        value = yaml.safe_load(text) if text.strip() else None
    except yaml.YAMLError:
        value = text
    parts = key.strip().split(".")
    node = raw
    for i, part in enumerate(parts[:-1]):
        nxt = node.get(part)
        if part == "map" and isinstance(nxt, str):
            nxt = node[part] = {"file": nxt}
        if nxt is None:
            nxt = node[part] = {}
        if not isinstance(nxt, dict):
            raise ConfigError(f"{where}: {'.'.join(parts[: i + 1])} is {nxt!r}, not a section; cannot set {key}")
        node = nxt
    node[parts[-1]] = value


def parse_scenario(raw: Any, *, source: str = "<memory>", base_dir: str | Path = ".", overrides: list[str] | tuple = ()) -> Scenario:
    """Validate a raw scenario mapping (after ``--set`` overrides) into a `Scenario`."""
    where = source
    if raw is None:
        raise ConfigError(f"{where}: the scenario is empty; it needs at least 'map', 'start' and 'goal'")
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: the scenario must be a YAML mapping of keys, got a {type(raw).__name__}")
    raw = copy.deepcopy(raw)
    for ov in overrides:
        apply_override(raw, ov)
    _check_keys(raw, Scenario, where, "")
    for req in ("map", "start"):
        if req not in raw:
            raise ConfigError(f"{where}: {req}: missing; a scenario needs 'map', 'start' and 'goal' (or 'goals')")
    if "goal" not in raw and "goals" not in raw:
        raise ConfigError(f"{where}: goal: missing; a scenario needs 'map', 'start' and 'goal' (or 'goals', a mission)")
    if raw.get("goal") is not None and raw.get("goals") is not None:
        raise ConfigError(f"{where}: goals: given together with 'goal'; a scenario has one goal or a mission of 'goals', not both")
    raw.setdefault("name", Path(source).stem if source != "<memory>" else "scenario")
    planner = raw.get("planner") or {}
    if not isinstance(planner, dict):
        raise ConfigError(f"{where}: planner: {planner!r} must be a mapping of planner keys")
    preset = planner.get("preset", "default")
    if preset not in PRESETS:
        raise ConfigError(f"{where}: planner.preset: {preset!r} is not one of {sorted(PRESETS)}")
    raw["planner"] = {**PRESETS[preset], **planner}
    try:
        return Scenario(**raw, base_dir=str(base_dir), source=source)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = tuple(err.get("loc", ()))
        key = format_loc(loc) or "(top level)"
        value = err.get("input", resolve_value(raw, loc))
        msg = err.get("msg", "invalid").replace("Value error, ", "")
        if err.get("type") == "missing" and loc and isinstance(loc[-1], int):
            # a tuple too short (its input is the whole tuple): name it, not its missing slot
            key = format_loc(loc[:-1]) or "(top level)"
            msg = f"too few items: item [{loc[-1]}] is missing"
        shown = repr(value)
        if len(shown) > 60:
            shown = shown[:57] + "..."
        raise ConfigError(f"{where}: {key}: {msg} (got {shown})") from None


def load_scenario(path: str | Path, overrides: list[str] | tuple = ()) -> Scenario:
    """Read and validate a scenario file; relative paths resolve against its folder."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: scenario file does not exist")
    text = p.read_text(errors="replace")
    if not text.strip():
        raise ConfigError(f"{p}: the scenario file is empty; it needs at least 'map', 'start' and 'goal'")
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = str(exc).replace("\n", " ")
        raise ConfigError(f"{p}: not valid YAML ({first[:160]})") from None
    return parse_scenario(raw, source=str(p), base_dir=p.parent, overrides=overrides)

