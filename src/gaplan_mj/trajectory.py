"""The planned path as something a robot can drive: arc length, heading, curvature, and
the fastest speed profile under the robot's limits (report goal 5: minimum time).

The profile is the classic forward-backward pass: at every point the speed is capped
by the translational limit, by the rotational limit (``v |kappa| <= w_max``), by a
lateral-acceleration limit, and by the rotational acceleration limit where the
curvature changes (``v^2 |dkappa/ds| <= alpha_max``); then acceleration and deceleration
limits are enforced forwards and backwards. Its traversal time is `min_time_s`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d


@dataclass(frozen=True)
class Limits:
    """Operating limits (MobileSim's amigo-sh): speeds [m/s], [rad/s], accelerations [m/s^2], [rad/s^2]."""

    v_max: float = 0.75
    w_max: float = 0.87
    accel: float = 0.3
    decel: float = 0.75
    w_accel: float = 0.87
    w_decel: float = 2.5
    lat_accel: float = 0.3


@dataclass(frozen=True)
class PathProfile:
    """A path resampled at uniform arc length with its speed profile.

    Attributes:
        s_m: ``(N,)`` arc length [m]; ``xy_m``: ``(N, 2)``; ``heading_rad``: ``(N,)``;
        ``kappa``: ``(N,)`` curvature [1/m]; ``v_mps``: ``(N,)`` profile speed [m/s];
        ``t_s``: ``(N,)`` time at which the profile reaches each point [s].
    """

    s_m: np.ndarray
    xy_m: np.ndarray
    heading_rad: np.ndarray
    kappa: np.ndarray
    v_mps: np.ndarray
    t_s: np.ndarray
    ds_m: float

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1])

    @property
    def min_time_s(self) -> float:
        return float(self.t_s[-1])


def resample(xy_m: np.ndarray, ds_m: float) -> np.ndarray:
    """Points ``(N, 2)`` every ``ds_m`` of arc length along the polyline ``xy_m``."""
    seg = np.linalg.norm(np.diff(xy_m, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-12])
    xy = xy_m[keep]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    n = max(2, int(np.ceil(s[-1] / ds_m)) + 1)
    u = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(u, s, xy[:, 0]), np.interp(u, s, xy[:, 1])])


def profile(xy_m: np.ndarray, limits: Limits = Limits(), ds_m: float = 0.01, smooth_m: float = 0.05) -> PathProfile:
    """Resample ``xy_m (M, 2)`` and compute its minimum-time speed profile.

    Curvature is the derivative of the unwrapped heading, smoothed over ``smooth_m``
    so that sampling noise does not masquerade as curvature.
    """
    p = resample(np.asarray(xy_m, float), ds_m)
    n = len(p)
    d = np.gradient(p, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    ds = float(np.linalg.norm(p[1] - p[0])) if n > 1 else ds_m
    s = np.arange(n) * ds
    win = max(1, int(round(smooth_m / max(ds, 1e-9))))
    kappa = uniform_filter1d(np.gradient(heading, ds), win, mode="nearest") if n > 2 else np.zeros(n)
    dk = np.gradient(kappa, ds) if n > 2 else np.zeros(n)
    eps = 1e-9
    cap = np.full(n, limits.v_max)
    cap = np.minimum(cap, limits.w_max / (np.abs(kappa) + eps))
    cap = np.minimum(cap, np.sqrt(limits.lat_accel / (np.abs(kappa) + eps)))
    cap = np.minimum(cap, np.sqrt(limits.w_accel / (np.abs(dk) + eps)))
    v = cap.copy()
    v[0] = 0.0
    for i in range(1, n):  # forward: acceleration
        v[i] = min(v[i], np.sqrt(v[i - 1] ** 2 + 2 * limits.accel * ds))
    v[-1] = 0.0
    for i in range(n - 2, -1, -1):  # backward: deceleration
        v[i] = min(v[i], np.sqrt(v[i + 1] ** 2 + 2 * limits.decel * ds))
    # time: trapezoid in 1/v except where both ends are zero (use the kinematic form)
    vm = 0.5 * (v[1:] + v[:-1])
    dt = np.where(vm > 1e-9, ds / np.maximum(vm, 1e-9), 0.0)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    return PathProfile(s, p, heading, kappa, v, t, ds)


def min_time_s(xy_m: np.ndarray, limits: Limits = Limits()) -> float:
    """The minimum time [s] to drive ``xy_m`` from rest to rest within ``limits``."""
    return profile(xy_m, limits).min_time_s
