"""Bounds on the clearance between the nodes of the dense C-space's lattice.

The lattice's values are exact at its nodes (`gaplan_mj.grid.cspace`) and clearance,
a distance to a set, is 1-Lipschitz: each of the four nodes around a point bounds the
point's clearance by its value minus and plus its distance. The four together are
5-7x tighter near the walls than the nearest node +- the lattice's worst error (half
a node diagonal), so threshold tests leave far fewer points to the exact query.
"""

from __future__ import annotations

import numpy as np

#: Slack on the bounds: the values are float32, off by up to 6e-8 of their size
#: (1.5e-8 m at 0.2 m), here allowed 8 times that plus this [m].
SLACK_M = 1e-7
SLACK_REL = 2.0**-21


def lattice_bounds(field_flat: np.ndarray, row: int, q: np.ndarray, node_m: float) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` [m], each ``(N,)`` float64, for points ``q (N, 2)`` in lattice units
    (node ``(i, j)`` at ``(j, i)``) on the lattice ``field_flat`` [m] of rows ``row``
    long, nodes ``node_m`` [m] apart. Valid anywhere, past the lattice's edge too (the
    nearest four nodes are then farther, and the bounds looser)."""
    q = np.asarray(q, np.float64).reshape(-1, 2)
    ix = np.clip(np.floor(q[:, 0]).astype(np.intp), 0, row - 2)
    iy = np.clip(np.floor(q[:, 1]).astype(np.intp), 0, field_flat.size // row - 2)
    fx, fy = q[:, 0] - ix, q[:, 1] - iy
    base = iy * row + ix
    lo = np.full(len(q), -np.inf)
    hi = np.full(len(q), np.inf)
    for dy in (0, 1):
        for dx in (0, 1):
            v = field_flat[base + (dy * row + dx)].astype(np.float64)
            r = node_m * np.hypot(fx - dx, fy - dy)
            np.maximum(lo, v - r, out=lo)
            np.minimum(hi, v + r, out=hi)
    return lo - (SLACK_M + SLACK_REL * np.abs(lo)), hi + (SLACK_M + SLACK_REL * hi)
