"""Forbidden zones onto the grid: the cells the planner may not use though nothing
physical is there (ARIA forbidden lines and areas, a Nav2 keepout mask).

The result is `OccupancyGrid.forbidden`; the C-space inflates it like any wall, so the
robot's disc keeps its radius and margin from a forbidden line as from a wall.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .aria import rasterise_segments
from .features import points_in_polygon
from .maps import OCCUPIED, OccupancyGrid


def feature_cells(grid: OccupancyGrid) -> np.ndarray:
    """``(H, W)`` bool: the cells the map's forbidden lines pass through and the cells
    its forbidden areas cover (centre inside, or an edge through the cell, so that a
    thin area still blocks)."""
    f = grid.features
    shape = (grid.height, grid.width)
    lo, h = np.asarray(grid.origin_xy_m, float), grid.resolution_m
    out = rasterise_segments(f.forbidden_lines_m.reshape(-1, 4), lo, h, shape)
    for poly in f.forbidden_areas_m:
        edges = np.hstack([poly, np.roll(poly, -1, axis=0)])
        out |= rasterise_segments(edges, lo, h, shape)
        c0 = np.clip(np.floor((poly.min(0) - lo) / h).astype(int), 0, [grid.width - 1, grid.height - 1])
        c1 = np.clip(np.floor((poly.max(0) - lo) / h).astype(int), 0, [grid.width - 1, grid.height - 1])
        xs, ys = np.arange(c0[0], c1[0] + 1), np.arange(c0[1], c1[1] + 1)
        gx, gy = np.meshgrid(xs, ys)
        centres = lo + (np.stack([gx.ravel(), gy.ravel()], 1) + 0.5) * h
        inside = points_in_polygon(centres, poly)
        out[gy.ravel()[inside], gx.ravel()[inside]] = True
    return out


def keepout_cells(grid: OccupancyGrid, mask: OccupancyGrid) -> np.ndarray:
    """``(H, W)`` bool: the grid's cells that overlap an occupied cell of a keepout mask
    (Nav2's keepout filter: 100 is keepout; free, graded and unknown cells restrict
    nothing). The mask may have its own size, resolution and origin; where a grid cell
    overlaps any keepout cell it is forbidden (so a fine mask's thin line still blocks),
    and a mask laid on its own grid gives back exactly its cells."""
    keep = mask.occupancy == OCCUPIED
    if not keep.any():
        return np.zeros((grid.height, grid.width), bool)
    # summed-area table of the mask: any keepout cell in a column/row range in O(1)
    sat = np.zeros((mask.height + 1, mask.width + 1), np.int64)
    sat[1:, 1:] = keep.cumsum(0).cumsum(1)

    def spans(n_grid: int, o_grid: float, h_grid: float, n_mask: int, o_mask: float, h_mask: float):
        e = 1e-9 * max(h_grid, h_mask)  # a shared edge is not an overlap
        a = o_grid + np.arange(n_grid) * h_grid
        lo = np.floor((a + e - o_mask) / h_mask).astype(np.int64)
        hi = np.floor((a + h_grid - e - o_mask) / h_mask).astype(np.int64)
        ok = (hi >= 0) & (lo < n_mask)
        return np.clip(lo, 0, n_mask), np.clip(hi + 1, 0, n_mask), ok

    x0, x1, okx = spans(grid.width, grid.origin_xy_m[0], grid.resolution_m, mask.width, mask.origin_xy_m[0], mask.resolution_m)
    y0, y1, oky = spans(grid.height, grid.origin_xy_m[1], grid.resolution_m, mask.height, mask.origin_xy_m[1], mask.resolution_m)
    count = sat[y1][:, x1] - sat[y0][:, x1] - sat[y1][:, x0] + sat[y0][:, x0]
    return (count > 0) & oky[:, None] & okx[None, :]


def lay_forbidden(grid: OccupancyGrid, *, features: bool = True, keepout: OccupancyGrid | None = None) -> OccupancyGrid:
    """The grid with its forbidden cells set: the map's own forbidden lines and areas
    (unless ``features`` is False) and a keepout mask's. The grid itself if there are
    none."""
    cells = None
    if features and grid.features.has_forbidden:
        cells = feature_cells(grid)
    if keepout is not None:
        k = keepout_cells(grid, keepout)
        cells = k if cells is None else (cells | k)
    if cells is None or not cells.any():
        return grid
    return replace(grid, forbidden=cells)
