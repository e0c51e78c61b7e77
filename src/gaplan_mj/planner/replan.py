"""Replanning during a drive: the GA again from where the robot stopped, round what
its sonars saw that the map does not hold (a costmap's obstacle layer, kept)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..config import PlannerConfig
from ..grid.cspace import CSpace
from ..grid.maps import OCCUPIED, OccupancyGrid
from .problem import PlanningProblem
from .search import PlanResult, plan

#: A cell the sonars put something unmapped in must have had this many echoes.
SEEN_MIN_ECHOES = 5


def mark_seen(grid: OccupancyGrid, seen_xy_m: np.ndarray, min_echoes: int = SEEN_MIN_ECHOES) -> tuple[OccupancyGrid, int]:
    """The grid with the cells that at least ``min_echoes`` of the echoes
    ``seen_xy_m (N, 2)`` [m] fell in marked occupied, and how many were newly marked."""
    occ = grid.occupancy.copy()
    flat_occ = occ.reshape(-1)  # a view: occ is a fresh contiguous copy
    if len(seen_xy_m):
        c = grid.world_to_cell(np.asarray(seen_xy_m, float))
        inside = (c[:, 0] >= 0) & (c[:, 0] < grid.width) & (c[:, 1] >= 0) & (c[:, 1] < grid.height)
        flat = c[inside, 1] * grid.width + c[inside, 0]
        cells, n = np.unique(flat, return_counts=True)
        cells = cells[n >= min_echoes]
        new = cells[flat_occ[cells] != OCCUPIED]
        flat_occ[new] = OCCUPIED
        if len(new):
            return replace(grid, occupancy=occ), int(len(new))
    return grid, 0


class Replanner:
    """Plans during a drive: ``replan(pose, seen_xy_m=None) -> path (K, 2) | None`` again
    to the current goal, and `plan_leg` to a mission's next goal; the GA with the run's
    generator, from where the robot believes it stopped.

    ``seen_xy_m (N, 2)`` are sonar echoes [m] of things the map does not hold (what
    held the robot up); the cells enough of them fell in are marked occupied, the
    C-space is rebuilt, and what was learnt is kept for every later plan (the replans
    and the mission's later legs), as a costmap's obstacle layer keeps what the sensors
    saw.

    A robot stopped beside a wall can be closer to it than the planning margin; it then
    plans from the nearest point of the free C-space within 0.15 m and backs onto it
    in a straight line (the robot's own disc is clear there, or it would be touching).
    ``log`` collects each replan's `PlanResult` (not the legs': `plan_leg` returns them).
    """

    def __init__(self, problem: PlanningProblem, cfg: PlannerConfig, rng: np.random.Generator, *, log: list | None = None):
        self.problem, self.cfg, self.rng, self.log = problem, cfg, rng, log

    def __call__(self, pose, seen_xy_m=None):
        if seen_xy_m is not None and len(seen_xy_m):
            pb = self.problem
            grid, n_new = mark_seen(pb.grid, seen_xy_m)
            if n_new:
                cs = CSpace(grid, pb.radius_m, pb.cspace.representation, max_memory_mb=pb.scenario.map.max_memory_mb)
                pb = self.problem = replace(pb, grid=grid, cspace=cs)
                if not cs.is_free(pb.goal_xy_m[None])[0]:
                    return None  # what the sonars saw covers the goal
        pr, lead = self._plan_from(pose)
        if pr is None:
            return None
        if self.log is not None:
            self.log.append(pr)
        if not pr.feasible:
            return None
        path = pr.path_xy_m
        return path if lead is None else np.vstack([lead[None], path])

    def plan_leg(self, pose, goal_xy_m) -> tuple[PlanResult | None, np.ndarray | None]:
        """A mission's next leg: the goal becomes ``goal_xy_m (2,)`` [m] (for the replans
        after it too) and the GA plans from ``pose``. Returns the `PlanResult` (None if no
        free point is near the pose) and the path to drive (with its lead-in), or None."""
        self.problem = replace(self.problem, goal_xy_m=np.asarray(goal_xy_m, float))
        pr, lead = self._plan_from(pose)
        if pr is None or not pr.feasible:
            return pr, None
        return pr, (pr.path_xy_m if lead is None else np.vstack([lead[None], pr.path_xy_m]))

    def _plan_from(self, pose) -> tuple[PlanResult | None, np.ndarray | None]:
        pb = self.problem
        cs = pb.cspace
        xy = np.asarray(pose[:2], float)
        lead = None
        if not cs.is_free(xy[None])[0]:
            a = np.linspace(0.0, 2.0 * math.pi, 48, endpoint=False)
            r = np.arange(1, 16) * 0.01
            cand = (xy[None, None, :] + r[:, None, None] * np.stack([np.cos(a), np.sin(a)], -1)[None]).reshape(-1, 2)
            free = cs.is_free(cand)
            if not free.any():
                return None, None
            lead, xy = xy, cand[int(np.argmax(free))]  # rings go outwards: the first free is the nearest
        return plan(replace(pb, start_xy_m=xy), self.cfg, self.rng, keep_population=False), lead


def replanner(problem: PlanningProblem, cfg: PlannerConfig, rng: np.random.Generator, *, log: list | None = None) -> Replanner:
    """The run's `Replanner` (see there)."""
    return Replanner(problem, cfg, rng, log=log)
