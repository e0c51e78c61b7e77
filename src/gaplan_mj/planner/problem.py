"""Scenario -> the planning problem: grid (with its forbidden zones), C-space, and the
places to go (start, goal or a mission's goals) in the world frame, each checked."""

from __future__ import annotations

import difflib
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import Scenario
from ..grid.cspace import EPS_M, CSpace, robot_radius_m
from ..exceptions import ConfigError
from ..grid.maps import OccupancyGrid
from ..grid.features import HOME_NAME
from ..grid.loaders import load_map_file, load_ros_yaml, parse_inline_grid
from ..grid.zones import lay_forbidden


@dataclass(frozen=True)
class Target:
    """A place to reach.

    Attributes:
        xy_m: ``(2,)`` world position [m].
        name: The map's name for it, or None for coordinates.
        heading_rad: The heading to face on arrival [rad], or None (any).
    """

    xy_m: np.ndarray
    name: str | None = None
    heading_rad: float | None = None

    def describe(self) -> str | list[float]:
        """The target as the scenario gave it: its name, else ``[x, y]`` [m]."""
        return self.name if self.name is not None else [round(float(v), 4) for v in self.xy_m]


@dataclass(frozen=True)
class PlanningProblem:
    """Everything the planner needs, validated.

    Attributes:
        start_xy_m, goal_xy_m: ``(2,)`` world positions in [m].
        radius_m: Planning disc radius in [m] (0.18 + margin).
        timing_s: Wall time [s] of loading the map (``load_s``) and building or reading
            the C-space (``cspace_s``).
    """

    scenario: Scenario
    grid: OccupancyGrid
    cspace: CSpace
    start_xy_m: np.ndarray
    goal_xy_m: np.ndarray
    radius_m: float
    timing_s: dict = field(default_factory=dict, compare=False)
    #: The places to reach in order (one, or a mission's); the first is ``goal_xy_m``.
    targets: tuple[Target, ...] = ()
    #: The start's heading from the map (a dock, a ...WithHeading) [rad], else None.
    start_heading_rad: float | None = None

    @property
    def start_cell(self) -> np.ndarray:
        return self.grid.world_to_cell_float(self.start_xy_m)

    @property
    def goal_cell(self) -> np.ndarray:
        return self.grid.world_to_cell_float(self.goal_xy_m)


def load_grid(scn: Scenario) -> OccupancyGrid:
    m = scn.map
    where = f"{scn.source}: map"
    unknown_free = m.unknown == "free"
    if m.grid is not None:
        return parse_inline_grid(m.grid, m.resolution, where=where, origin_xy_m=m.origin or (0.0, 0.0), unknown_free=unknown_free)
    path = scn.map_path()
    image_opts = {"negate": m.negate, "occupied_thresh": m.occupied_thresh, "free_thresh": m.free_thresh, "mode": m.mode}
    grid = load_map_file(path, resolution=m.resolution, unknown_free=unknown_free, origin_xy_m=m.origin, image_opts=image_opts, where=f"{where}.file '{m.file}'")
    keepout = None
    if m.keepout is not None:
        kp = Path(scn.base_dir) / m.keepout
        if not kp.is_file():
            raise ConfigError(f"{scn.source}: map.keepout: '{m.keepout}' does not exist; expected a Nav2 keepout mask (map_server YAML + image)")
        if kp.suffix.lower() not in (".yaml", ".yml"):
            raise ConfigError(f"{scn.source}: map.keepout: '{m.keepout}' is not a map_server YAML; a keepout mask is a YAML naming its image")
        keepout = load_ros_yaml(kp)
    return lay_forbidden(grid, features=m.forbidden, keepout=keepout)


def to_world(scn: Scenario, grid: OccupancyGrid, xy, key: str) -> np.ndarray:
    v = np.asarray(xy, float)
    if scn.units == "cells":
        w = grid.cell_to_world(v)
    else:
        w = v
    if not grid.contains(w):
        lo = np.asarray(grid.origin_xy_m)
        hi = lo + np.asarray(grid.size_m)
        if scn.units == "cells":
            bound = f"cells x in [0, {grid.width - 1}], y in [0, {grid.height - 1}]"
        else:
            bound = f"metres x in [{lo[0]:.3f}, {hi[0]:.3f}], y in [{lo[1]:.3f}, {hi[1]:.3f}]"
        raise ConfigError(f"{scn.source}: {key}: {list(xy)} is outside the map ({bound})")
    return w


def resolve(scn: Scenario, grid: OccupancyGrid, value, key: str) -> Target:
    """A scenario place (``[x, y]`` in its ``units`` or a name of the map) as a `Target`."""
    if not isinstance(value, str):
        return Target(to_world(scn, grid, value, key))
    f = grid.features
    p = f.place(value)
    if p is None:
        names = f.names()
        if not names:
            raise ConfigError(f"{scn.source}: {key}: {value!r} names a place, but the map has no named places "
                              "(ARIA Goal, GoalWithHeading, Dock or RobotHome cairns); give [x, y] instead")
        close = difflib.get_close_matches(value, names, n=1, cutoff=0.5)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(f"{scn.source}: {key}: no place named {value!r} in the map{hint}; its places: {', '.join(map(repr, names))}")
    w = _world_checked(scn, grid, p.xy_m, key, value)
    return Target(w, p.name if value != HOME_NAME else HOME_NAME, p.heading_rad)


def _world_checked(scn: Scenario, grid: OccupancyGrid, xy_m, key: str, name: str) -> np.ndarray:
    w = np.asarray(xy_m, float)
    if not grid.contains(w):
        raise ConfigError(f"{scn.source}: {key}: place {name!r} at {w.round(3).tolist()} m is outside the map")
    return w


def _check_free(scn: Scenario, grid: OccupancyGrid, cs: CSpace, t: Target, key: str, given, radius: float) -> None:
    """A start or goal the robot's disc cannot stand on is bad input, said so: in a
    forbidden zone, too near one, or in collision."""
    c = float(cs.clearance(t.xy_m[None])[0])
    if c >= radius - EPS_M:
        return
    what = f"{given!r}" if isinstance(given, str) else f"{list(given)} ({scn.units})"
    if grid.forbidden is not None:
        cell = grid.world_to_cell(t.xy_m)
        inside = 0 <= cell[0] < grid.width and 0 <= cell[1] < grid.height and bool(grid.forbidden[cell[1], cell[0]])
        if inside:
            raise ConfigError(f"{scn.source}: {key}: {what} is inside a forbidden zone (forbidden area or keepout); "
                              "choose a place outside it, or set map.forbidden: false to ignore the map's zones")
        if _near(grid.forbidden, grid, t.xy_m, radius) and not _near(grid.solid, grid, t.xy_m, radius):
            raise ConfigError(f"{scn.source}: {key}: {what} is within {radius:.3f} m of a forbidden zone: the robot "
                              f"(radius 0.18 + margin {scn.robot.margin:g}) would overlap it; move it away from the zone")
    raise ConfigError(
        f"{scn.source}: {key}: {what} is in collision: clearance {c:.3f} m, "
        f"the robot needs {radius:.3f} m (radius 0.18 + margin {scn.robot.margin:g})"
    )


def _near(cells: np.ndarray, grid: OccupancyGrid, xy_m: np.ndarray, radius_m: float) -> bool:
    """Whether a cell of ``cells (H, W)`` lies (its square) within ``radius_m`` of ``xy_m``."""
    h = grid.resolution_m
    k = int(math.ceil(radius_m / h)) + 1
    c = grid.world_to_cell(xy_m)
    y0, y1, x0, x1 = max(0, c[1] - k), min(grid.height, c[1] + k + 1), max(0, c[0] - k), min(grid.width, c[0] + k + 1)
    ys, xs = np.nonzero(cells[y0:y1, x0:x1])
    if not len(ys):
        return False
    lo = np.asarray(grid.origin_xy_m) + np.stack([xs + x0, ys + y0], 1) * h
    d = np.hypot(*(np.maximum(0.0, np.maximum(lo - xy_m, xy_m - (lo + h)))).T)
    return bool(d.min() < radius_m - EPS_M)


def build_problem(scn: Scenario, grid: OccupancyGrid | None = None, cache_dir=None) -> PlanningProblem:
    """Load the map, build the C-space (or read it from the on-disk cache in
    ``cache_dir``), and check that start and goal are free."""
    t0 = time.perf_counter()
    grid = grid if grid is not None else load_grid(scn)
    t1 = time.perf_counter()
    radius = robot_radius_m(scn.robot.margin)
    try:
        cs = CSpace(grid, radius, scn.map.representation, max_memory_mb=scn.map.max_memory_mb, cache_dir=cache_dir)
    except ConfigError as exc:
        raise ConfigError(f"{scn.source}: map: {exc}") from None
    timing = {"load_s": t1 - t0, "cspace_s": time.perf_counter() - t1}
    start = resolve(scn, grid, scn.start, "start")
    _check_free(scn, grid, cs, start, "start", scn.start, radius)
    key = "goal" if scn.goals is None else "goals"
    targets = []
    for i, given in enumerate(scn.targets):
        k = key if scn.goals is None else f"goals[{i}]"
        t = resolve(scn, grid, given, k)
        _check_free(scn, grid, cs, t, k, given, radius)
        targets.append(t)
    if scn.start_yaw_deg is not None and not math.isfinite(scn.start_yaw_deg):
        raise ConfigError(f"{scn.source}: start_yaw_deg: {scn.start_yaw_deg} must be finite")
    return PlanningProblem(scn, grid, cs, start.xy_m, targets[0].xy_m, radius, timing, tuple(targets), start.heading_rad)
