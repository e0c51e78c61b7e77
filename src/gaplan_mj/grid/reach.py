"""Reachability at cell resolution: which free-cell components a point can step into,
and whether two points share one. What proves "no path" in bounded time."""

from __future__ import annotations

import numpy as np


def component_of(cs, xy_m) -> set[int]:
    """Labels of the free-cell components of the C-space ``cs`` the point can step into
    directly: its own cell, or a free 8-neighbour cell whose centre is joined to the
    point by a free segment (for points whose own cell centre is not free)."""
    p = np.asarray(xy_m, float).reshape(2)
    cx, cy = cs.grid.world_to_cell(p)
    h, w = cs.free_cells.shape
    out: set[int] = set()
    if 0 <= cx < w and 0 <= cy < h and cs.free_cells[cy, cx]:
        return {int(cs.labels[cy, cx])}
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            x, y = cx + dx, cy + dy
            if 0 <= x < w and 0 <= y < h and cs.free_cells[y, x]:
                c = cs.grid.cell_to_world(np.array([x, y]))
                seg = p + np.linspace(0, 1, 16)[:, None] * (c - p)
                if cs.is_free(seg).all():
                    out.add(int(cs.labels[y, x]))
    return out


def connected(cs, a_xy_m, b_xy_m) -> bool:
    """Whether two free points lie in one component of the free C-space of ``cs``."""
    return bool(component_of(cs, a_xy_m) & component_of(cs, b_xy_m))
