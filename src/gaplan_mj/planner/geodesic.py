"""Geodesic reference: the shortest collision-free length by fast marching.

Fast marching (scikit-fmm, second order) from a small circle around the start, on
the exact cell-centre C-space `CSpace.free_cells` where cells are fine, and on a
lattice at a quarter of the robot radius where they are coarse (at most
`MAX_NODES` nodes). It is independent of the
planner's own lattice search, so it can judge the planner. scikit-fmm is a dev/bench
dependency; this module imports it lazily.
"""

from __future__ import annotations

import numpy as np

from ..grid.cspace import CSpace

#: Largest sub-cell lattice built for the reference (a 256 m map at 0.13 m spacing).
MAX_NODES = 4_000_000


def _lattice(cs: CSpace) -> tuple[np.ndarray, float, np.ndarray]:
    """A lattice over the map at ``min(cell, radius / 4)``: node origin [m], spacing
    [m], and free ``(ny, nx)`` by the continuous C-space test — on coarse maps the
    cell centres alone would miss sub-cell positions and overstate lengths."""
    g = cs.grid
    area = g.size_m[0] * g.size_m[1]
    sp = min(g.resolution_m, max(cs.radius_m / 4.0, float(np.sqrt(area / MAX_NODES))))
    nx = int(np.floor(g.size_m[0] / sp))
    ny = int(np.floor(g.size_m[1] / sp))
    lo = np.asarray(g.origin_xy_m, float) + 0.5 * (np.asarray(g.size_m) - np.array([nx - 1, ny - 1]) * sp)
    if sp == g.resolution_m:
        return lo, sp, cs.free_cells
    jj, ii = np.meshgrid(np.arange(nx), np.arange(ny))
    free = cs.is_free(lo + np.column_stack([jj.ravel(), ii.ravel()]) * sp).reshape(ny, nx)
    return lo, sp, free


def geodesic_field(cs: CSpace, source_xy_m: np.ndarray, r0_nodes: float = 2.0):
    """Distances [m] ``(ny, nx)`` from ``source_xy_m`` over the free lattice (masked
    elsewhere), with the lattice's origin [m] and spacing [m]."""
    import skfmm

    lo, sp, free = _lattice(cs)
    ny, nx = free.shape
    yy, xx = np.mgrid[0:ny, 0:nx]
    src = (np.asarray(source_xy_m, float) - lo) / sp
    r = np.hypot(xx - src[0], yy - src[1])
    phi = np.ma.MaskedArray(r - r0_nodes, mask=~free)
    d = skfmm.distance(phi, dx=1.0, order=2)
    return (d + r0_nodes) * sp, lo, sp


def geodesic_length(cs: CSpace, a_xy_m, b_xy_m) -> float:
    """Shortest free length [m] from a to b (inf if not connected)."""
    d, lo, sp = geodesic_field(cs, a_xy_m)
    c = (np.asarray(b_xy_m, float) - lo) / sp
    ny, nx = d.shape
    x0, y0 = int(np.floor(c[0])), int(np.floor(c[1]))
    vals, wts = [], []
    for dx in (0, 1):
        for dy in (0, 1):
            x, y = x0 + dx, y0 + dy
            if 0 <= x < nx and 0 <= y < ny and not np.ma.is_masked(d[y, x]):
                vals.append(float(d[y, x]))
                wts.append(max((1 - abs(c[0] - x)) * (1 - abs(c[1] - y)), 1e-9))
    if not vals:
        return float("inf")
    return float(np.average(vals, weights=wts))
