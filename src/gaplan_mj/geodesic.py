"""Geodesic reference: the shortest collision-free length by fast marching.

Fast marching (scikit-fmm, second order) on the exact cell-centre C-space,
`CSpace.free_cells`, from a small circle around the start. It is independent of the
planner's own lattice search, so it can judge the planner. scikit-fmm is a dev/bench
dependency; this module imports it lazily.
"""

from __future__ import annotations

import numpy as np

from .cspace import CSpace


def geodesic_field(cs: CSpace, source_xy_m: np.ndarray, r0_cells: float = 2.0) -> np.ma.MaskedArray:
    """Distances [m] ``(H, W)`` from ``source_xy_m`` through free cell centres (masked elsewhere)."""
    import skfmm

    g = cs.grid
    h = g.resolution_m
    yy, xx = np.mgrid[0 : g.height, 0 : g.width]
    src = g.world_to_cell_float(np.asarray(source_xy_m, float))
    r = np.hypot(xx - src[0], yy - src[1])
    phi = np.ma.MaskedArray(r - r0_cells, mask=~cs.free_cells)
    d = skfmm.distance(phi, dx=1.0, order=2)
    return (d + r0_cells) * h


def geodesic_length(cs: CSpace, a_xy_m, b_xy_m) -> float:
    """Shortest free length [m] from a to b (inf if not connected)."""
    d = geodesic_field(cs, a_xy_m)
    g = cs.grid
    c = g.world_to_cell_float(np.asarray(b_xy_m, float))
    # bilinear read over the four surrounding centres that are reached
    x0, y0 = int(np.floor(c[0])), int(np.floor(c[1]))
    vals, wts = [], []
    for dx in (0, 1):
        for dy in (0, 1):
            x, y = x0 + dx, y0 + dy
            if 0 <= x < g.width and 0 <= y < g.height and not np.ma.is_masked(d[y, x]):
                wgt = (1 - abs(c[0] - x)) * (1 - abs(c[1] - y))
                vals.append(float(d[y, x]))
                wts.append(max(wgt, 1e-9))
    if not vals:
        return float("inf")
    return float(np.average(vals, weights=wts))
