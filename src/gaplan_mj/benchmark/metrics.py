"""Per-run path metrics (Bench-MR's set), all judged the same way for every planner."""

from __future__ import annotations

import math

import numpy as np

from ..grid.cspace import CSpace
from ..nav.profile import Limits, profile


def path_metrics(judge: CSpace, xy_m: np.ndarray, reference_m: float, radius_m: float, tolerance_m: float, limits: Limits = Limits()) -> dict:
    """Metrics of a path ``xy_m (M, 2)`` [m] handed on by a planner.

    The path is resampled every 1 cm and judged by the exact clearance: it succeeds if
    that stays within ``tolerance_m`` of ``radius_m``. Curvature is the derivative of
    heading smoothed over 5 cm (a polyline's corner reads as its angle / 5 cm);
    angle-over-length is the total turning over the length [rad/m]; a cusp is a turn
    of more than 90 degrees within 5 cm; the traversal time is the minimum-time profile
    under the AmigoBot's limits (the one the ghost runs).
    """
    xy = np.asarray(xy_m, float)
    p = profile(xy, limits)
    clr = judge.clearance_exact(p.xy_m)
    length = float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
    h = p.heading_rad
    turn = float(np.abs(np.diff(h)).sum()) if len(h) > 1 else 0.0
    win = max(1, int(round(0.05 / p.ds_m)))
    sharp = np.abs(h[win:] - h[:-win]) > 0.5 * math.pi if len(h) > win else np.zeros(0, bool)
    cusps = int(np.count_nonzero(sharp[1:] & ~sharp[:-1]) + (1 if sharp.size and sharp[0] else 0))
    return {
        "success": bool(clr.min() >= radius_m - tolerance_m),
        "length_m": length,
        "length_ratio": length / reference_m if reference_m > 0 else math.nan,
        "min_clearance_m": float(clr.min()),
        "mean_clearance_m": float(clr.mean()),
        "max_curvature": float(np.abs(p.kappa).max()),
        "angle_over_length": turn / max(length, 1e-9),
        "cusps": cusps,
        "traversal_time_s": p.min_time_s,
    }
