"""Scenario -> the planning problem: grid, C-space, start and goal in the world frame."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..config import Scenario
from ..grid.cspace import EPS_M, CSpace, robot_radius_m
from ..exceptions import ConfigError
from ..grid.maps import OccupancyGrid
from ..grid.loaders import load_map_file, parse_inline_grid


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
    return load_map_file(path, resolution=m.resolution, unknown_free=unknown_free, origin_xy_m=m.origin, image_opts=image_opts, where=f"{where}.file '{m.file}'")


def to_world(scn: Scenario, grid: OccupancyGrid, xy, key: str) -> np.ndarray:
    v = np.asarray(xy, float)
    if scn.units == "cells":
        w = grid.cell_to_world(v)
    else:
        w = v
    lo = np.asarray(grid.origin_xy_m)
    hi = lo + np.asarray(grid.size_m)
    if not (np.all(w >= lo) and np.all(w <= hi)):
        if scn.units == "cells":
            bound = f"cells x in [0, {grid.width - 1}], y in [0, {grid.height - 1}]"
        else:
            bound = f"metres x in [{lo[0]:.3f}, {hi[0]:.3f}], y in [{lo[1]:.3f}, {hi[1]:.3f}]"
        raise ConfigError(f"{scn.source}: {key}: {list(xy)} is outside the map ({bound})")
    return w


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
    pts = {}
    for key in ("start", "goal"):
        xy = getattr(scn, key)
        w = to_world(scn, grid, xy, key)
        c = float(cs.clearance(w[None])[0])
        if c < radius - EPS_M:
            raise ConfigError(
                f"{scn.source}: {key}: {list(xy)} ({scn.units}) is in collision: clearance {c:.3f} m, "
                f"the robot needs {radius:.3f} m (radius 0.18 + margin {scn.robot.margin:g})"
            )
        pts[key] = w
    if scn.start_yaw_deg is not None and not math.isfinite(scn.start_yaw_deg):
        raise ConfigError(f"{scn.source}: start_yaw_deg: {scn.start_yaw_deg} must be finite")
    return PlanningProblem(scn, grid, cs, pts["start"], pts["goal"], radius, timing)
