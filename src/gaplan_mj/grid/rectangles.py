"""Blocked cells -> a few disjoint axis-aligned rectangles (greedy maximal rectangles:
the longest run of a row, grown upwards while the rows above it are blocked too)."""

from __future__ import annotations

import numpy as np


def merge_rectangles(blocked: np.ndarray) -> np.ndarray:
    """Cover the True cells of ``blocked (H, W)`` with disjoint rectangles.

    Returns ``(K, 4)`` int ``[x0, y0, x1, y1)`` half-open, in cells. Greedy: for each
    row, each run of uncovered blocked cells becomes a rectangle that grows over the
    next rows for as long as the whole run is blocked and uncovered there.
    """
    b = np.asarray(blocked, bool)
    h, w = b.shape
    covered = np.zeros_like(b)
    rects = []
    for y in range(h):
        row = b[y] & ~covered[y]
        if not row.any():
            continue
        d = np.diff(np.concatenate([[0], row.view(np.int8), [0]]))
        starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
        for x0, x1 in zip(starts.tolist(), ends.tolist()):
            y1 = y + 1
            while y1 < h and b[y1, x0:x1].all() and not covered[y1, x0:x1].any():
                y1 += 1
            covered[y:y1, x0:x1] = True
            rects.append((x0, y, x1, y1))
    return np.asarray(rects, dtype=np.int64).reshape(-1, 4)
