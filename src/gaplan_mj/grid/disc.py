"""Disc dilation on a grid: which cells' centres a disc of a given radius (in cells)
cannot stand on, exactly, by running maxima along rows."""

from __future__ import annotations

import math

import numpy as np


def disc_offsets_halfwidths(radius_cells: float) -> dict[int, int]:
    """For a disc of ``radius_cells`` at a cell centre: row offset ``dy`` -> the largest
    column offset ``|dx|`` whose cell square the disc overlaps (strictly)."""
    out: dict[int, int] = {}
    r2 = radius_cells * radius_cells
    dy_max = int(math.floor(radius_cells + 0.5)) + 1
    for dy in range(-dy_max, dy_max + 1):
        ey = max(0.0, abs(dy) - 0.5)
        rem = r2 - ey * ey
        if rem <= 1e-9:
            continue
        # (dx - 0.5)^2 < rem  <=>  dx < 0.5 + sqrt(rem)
        w = int(math.ceil(0.5 + math.sqrt(rem) - 1e-9)) - 1
        out[dy] = max(w, 0)
    return out


def dilate_disc(blocked: np.ndarray, radius_cells: float) -> np.ndarray:
    """Cells whose centre's disc of ``radius_cells`` overlaps a blocked square.

    Done as a union of row-shifted running maxima (van Herk filters), O(rows of the
    disc x cells), far cheaper than an EDT on large maps. Outside the array is free;
    pad first to make it blocked.
    """
    halfw = disc_offsets_halfwidths(radius_cells)
    b = blocked.astype(np.uint8)
    h, _ = b.shape
    out = np.zeros(b.shape, dtype=bool)
    rows_by_w: dict[int, np.ndarray] = {}
    from scipy import ndimage  # here, not at import: a C-space read from the cache never needs it

    for dy, w in halfw.items():
        if w not in rows_by_w:
            rows_by_w[w] = ndimage.maximum_filter1d(b, size=2 * w + 1, axis=1, mode="constant", cval=0).astype(bool)
        d = rows_by_w[w]
        # out[y] |= d[y + dy]
        if dy >= 0:
            out[: h - dy] |= d[dy:]
        else:
            out[-dy:] |= d[: h + dy]
    return out
