"""The exact Euclidean distance transform the dense C-space is built from."""

from __future__ import annotations

import numpy as np


def exact_field_m(free: np.ndarray, node_m: float, block_nodes: int = 1 << 22) -> np.ndarray:
    """Euclidean distance [m] from each node of ``free`` ``(H, W)`` bool to the nearest
    false node, float32 ``(H, W)``.

    seung-lab's ``edt`` (separable Felzenszwalb-Huttenlocher, two threads) computes the
    squared distances five times faster than ``scipy.ndimage.distance_transform_edt``,
    which also builds a feature transform (16 bytes a node) that is not needed here. The
    squared distances are integers, exact in float32 below 2^24 (51 m at a 1.25 cm
    lattice); the root and the scaling are taken in float64, a block of rows at a time,
    and rounded once to float32 — the values scipy's transform gives, bit for bit — so
    the peak stays at the output plus a block of ``block_nodes``."""
    import edt

    out = edt.edtsq(free, black_border=False, parallel=2)
    rows = max(1, block_nodes // max(1, out.shape[1]))
    for r0 in range(0, out.shape[0], rows):
        blk = out[r0 : r0 + rows]
        blk[...] = np.sqrt(blk.astype(np.float64)) * node_m
    return out
