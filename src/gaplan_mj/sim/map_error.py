"""A world that is not its map (``world.map_error``): what a SLAM map is to its building.
The scene is compiled from a perturbed copy of the map — each wall rectangle shifted,
small objects the map never saw added — while the planner and the filter keep the map
as it is. Seeded by its own ``seed``, so the same world comes back for every run.
"""

from __future__ import annotations

import numpy as np

#: Clutter: box sides drawn in this range [m], kept this far from the walls and from
#: the start and goals [m] (a box on the goal would make the errand impossible).
CLUTTER_SIDE_M = (0.1, 0.3)
CLUTTER_WALL_GAP_M = 0.05
CLUTTER_KEEP_CLEAR_M = 0.6


def shifted(walls_xyxy_m: np.ndarray, shift_m: float, rng: np.random.Generator) -> np.ndarray:
    """``(K, 4)`` the wall rectangles, each moved by its own uniform draw in
    ``[-shift_m, shift_m]`` along x and y (a SLAM map's walls are off by a few
    centimetres, not all the same way)."""
    w = np.asarray(walls_xyxy_m, float).reshape(-1, 4)
    d = rng.uniform(-shift_m, shift_m, (len(w), 2))
    return w + np.hstack([d, d])


def clutter(grid, n: int, rng: np.random.Generator, keep_clear_xy_m=()) -> np.ndarray:
    """``(n, 4)`` small boxes ``x0, y0, x1, y1`` [m] in the map's free space: clear of
    its solid cells by `CLUTTER_WALL_GAP_M` and of the points ``keep_clear_xy_m`` by
    `CLUTTER_KEEP_CLEAR_M`. Fewer if the map has no room for them (after 200 tries each)."""
    lo = np.asarray(grid.origin_xy_m, float)
    hi = lo + np.asarray(grid.size_m, float)
    keep = np.asarray(keep_clear_xy_m, float).reshape(-1, 2)
    h = grid.resolution_m
    out = []
    for _ in range(n):
        for _ in range(200):
            side = rng.uniform(*CLUTTER_SIDE_M)
            c = rng.uniform(lo + side, hi - side)
            if len(keep) and np.min(np.hypot(*(keep - c).T)) < CLUTTER_KEEP_CLEAR_M + 0.5 * side:
                continue
            r = 0.5 * side + CLUTTER_WALL_GAP_M
            c0 = np.floor((c - r - lo) / h).astype(int)
            c1 = np.floor((c + r - lo) / h).astype(int)
            if np.any(c0 < 0) or c1[0] >= grid.width or c1[1] >= grid.height or grid.solid[c0[1]:c1[1] + 1, c0[0]:c1[0] + 1].any():
                continue
            out.append([c[0] - 0.5 * side, c[1] - 0.5 * side, c[0] + 0.5 * side, c[1] + 0.5 * side])
            break
    return np.asarray(out, float).reshape(-1, 4)
