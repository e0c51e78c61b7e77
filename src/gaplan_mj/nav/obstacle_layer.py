"""What the sonars found that the map does not hold, kept as Nav2's obstacle layer
keeps it: marked when the robot stops and replans (held up by the guard, or for any
other stop), cleared when a later echo is seen beyond it, and forgotten after
``controller.mark_decay_s``.

A mark is a cell of the map's grid. A cell is marked when at least `SEEN_MIN_ECHOES`
echoes of something unmapped fell in it. It is cleared by raytracing. An echo at
range r shows that the inner part of its cone (`CLEAR_HALF_CONE_RAD`) is empty up to
r less `CLEAR_SHORT_M`, so every mark whose centre lies there goes. Only real echoes
clear. A sonar that heard nothing may have missed a surface seen at a grazing angle,
and a specular miss must not wipe a wall from the layer.
"""

from __future__ import annotations

import math

import numpy as np

from .raycast import sonar_rays

#: A cell is marked only if this many echoes fell in it (all sonars every tick) ...
SEEN_MIN_ECHOES = 5
#: ... or this many, one sonar at a time (25 readings a second, not 400).
SEEN_MIN_ECHOES_SEQUENTIAL = 2
#: Clearing uses the middle of each 30 deg cone, and stops this short of the echo [m].
CLEAR_HALF_CONE_RAD = math.radians(7.5)
CLEAR_SHORT_M = 0.15


class ObstacleLayer:
    """Marks over ``grid``'s cells, with the time each was marked.

    Args:
        grid: The map (`OccupancyGrid`: its cells, frame and ``blocked``; it is not
            changed: a planner lays the `cells` on its own copy).
        sonar_mounts: ``(8, 3)`` x [m], y [m], heading [rad] in the robot frame.
        decay_s: A mark older than this is forgotten [s] (inf: never).
        min_echoes: Echoes a cell needs to be marked (`SEEN_MIN_ECHOES` with all eight
            sonars every tick; fewer where they fire one at a time, 16 times fewer
            readings a second).
    """

    def __init__(self, grid, sonar_mounts: np.ndarray, decay_s: float = math.inf, min_echoes: int = SEEN_MIN_ECHOES):
        self.grid = grid
        self.min_echoes = int(min_echoes)
        m = np.asarray(sonar_mounts, float)
        self._mounts = m
        self.decay_s = float(decay_s)
        self._cells = np.zeros(0, np.int64)  # flat indices into the grid
        self._born = np.zeros(0)
        self._xy = np.zeros((0, 2))
        #: Changes to the marks since the start (a replan rebuilds its C-space on change).
        self.version = 0
        self.cleared = 0
        self.decayed = 0

    def __len__(self) -> int:
        return len(self._cells)

    @property
    def cells(self) -> np.ndarray:
        """``(K,)`` flat cell indices (row * width + col) of the marks."""
        return self._cells.copy()

    def mark(self, t_s: float, echoes_xy_m: np.ndarray, readings: np.ndarray | None = None) -> int:
        """Mark the cells at least ``min_echoes`` of ``echoes_xy_m (N, 2)`` [m] fell in;
        a cell marked again is renewed. ``readings (N,)``: the reading each point came
        from (a cone's rays are one reading): a cell counts each reading once (None:
        each point is a reading). Returns how many cells are newly marked."""
        g = self.grid
        xy = np.asarray(echoes_xy_m, float).reshape(-1, 2)
        if not len(xy):
            return 0
        c = g.world_to_cell(xy)
        inside = (c[:, 0] >= 0) & (c[:, 0] < g.width) & (c[:, 1] >= 0) & (c[:, 1] < g.height)
        flat = c[inside, 1] * g.width + c[inside, 0]
        if readings is not None:
            pairs = np.unique(np.stack([flat, np.asarray(readings, np.int64).reshape(-1)[inside]], 1), axis=0)
            flat = pairs[:, 0]
        cells, n = np.unique(flat, return_counts=True)
        cells = cells[n >= self.min_echoes]
        cells = cells[~g.blocked.reshape(-1)[cells]]  # the map has those already
        if not len(cells):
            return 0
        known = np.isin(cells, self._cells)
        self._born[np.isin(self._cells, cells)] = t_s
        new = cells[~known]
        if len(new):
            self._cells = np.concatenate([self._cells, new])
            self._born = np.concatenate([self._born, np.full(len(new), float(t_s))])
            self._refresh()
        return int(len(new))

    def observe(self, t_s: float, pose, ranges_m: np.ndarray) -> None:
        """One sensor tick at the believed ``pose``: echoes ``ranges_m (8,)`` [m] (-1 none,
        nan not fired) clear the marks they see past; old marks decay."""
        if not len(self._cells):
            return
        keep = np.ones(len(self._cells), bool)
        if math.isfinite(self.decay_s):
            old = t_s - self._born > self.decay_s
            self.decayed += int(old.sum())
            keep &= ~old
        r = np.asarray(ranges_m, float)
        fired = np.flatnonzero(np.isfinite(r) & (r > 0.0))
        if len(fired):
            o, a = sonar_rays(pose, self._mounts[fired])
            dx = self._xy[None, :, 0] - o[:, 0, None]
            dy = self._xy[None, :, 1] - o[:, 1, None]
            along = dx * np.cos(a)[:, None] + dy * np.sin(a)[:, None]
            across = -dx * np.sin(a)[:, None] + dy * np.cos(a)[:, None]
            seen_past = (along > 0.0) & (along < (r[fired] - CLEAR_SHORT_M)[:, None]) & (np.abs(across) <= along * math.tan(CLEAR_HALF_CONE_RAD))
            gone = seen_past.any(axis=0) & keep
            self.cleared += int(gone.sum())
            keep &= ~gone
        if not keep.all():
            self._cells, self._born = self._cells[keep], self._born[keep]
            self._refresh()

    def _refresh(self) -> None:
        g = self.grid
        col, row = self._cells % g.width, self._cells // g.width
        self._xy = g.cell_to_world(np.column_stack([col, row]))
        self.version += 1
