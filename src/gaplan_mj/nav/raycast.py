"""Rays against axis-aligned wall rectangles, vectorised over rays and boxes: what the
sonar EKF predicts each transducer should read."""

from __future__ import annotations

import numpy as np


def cast_rays(origins_xy_m: np.ndarray, angles_rad: np.ndarray, boxes_xyxy_m: np.ndarray, max_range_m: float):
    """First hit of each ray on a set of axis-aligned rectangles (the slab method).

    Args:
        origins_xy_m: ``(k, 2)`` ray origins.
        angles_rad: ``(k,)`` ray directions.
        boxes_xyxy_m: ``(B, 4)`` rectangles ``x0, y0, x1, y1``.
        max_range_m: Rays that hit nothing closer read no hit.

    Returns:
        ``range_m (k,)`` (``inf`` for no hit, ``0`` for an origin inside a box) and
        ``face (k,)``: 0 if the hit face is perpendicular to x, 1 if to y, -1 for no hit.
    """
    k = len(angles_rad)
    if len(boxes_xyxy_m) == 0:
        return np.full(k, np.inf), np.full(k, -1)
    u = np.column_stack([np.cos(angles_rad), np.sin(angles_rad)])
    # an axis-parallel ray: a tiny component instead of 0 keeps the slabs' inf/-inf
    # right without a branch (the hit moves by < 1e-9 m at 5 m)
    inv = (1.0 / np.where(np.abs(u) < 1e-12, 1e-12, u))[:, :, None]  # (k, 2, 1)
    o = origins_xy_m[:, :, None]
    B = boxes_xyxy_m.T  # (4, B): rows x0, y0, x1, y1
    ta, tb = (B[None, 0:2] - o) * inv, (B[None, 2:4] - o) * inv  # (k, 2, B) slab entries, x and y
    t0 = np.minimum(ta, tb)
    t_in = t0.max(axis=1)
    t_out = np.maximum(ta, tb).min(axis=1)
    t = np.where((t_in <= t_out) & (t_out >= 0.0), np.maximum(t_in, 0.0), np.inf)
    j = np.argmin(t, axis=1)
    rows = np.arange(k)
    r = t[rows, j]
    hit = r <= max_range_m
    face = np.where(t0[rows, 0, j] >= t0[rows, 1, j], 0, 1)
    return np.where(hit, r, np.inf), np.where(hit, face, -1)
