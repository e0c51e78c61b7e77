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


def moving_mean(a: np.ndarray, size: int) -> np.ndarray:
    """The mean over ``size`` samples along axis 0, edges padded with the end values:
    ``scipy.ndimage.uniform_filter1d(a, size, axis=0, mode="nearest")`` (the window of
    sample i is ``i - size // 2 .. i + (size - 1) // 2``), by a cumulative sum."""
    if size <= 1:
        return np.asarray(a, float)
    a = np.asarray(a, float)
    lo, hi = size // 2, (size - 1) // 2
    pad = np.concatenate([np.repeat(a[:1], lo, axis=0), a, np.repeat(a[-1:], hi, axis=0)])
    c = np.concatenate([np.zeros((1,) + a.shape[1:]), np.cumsum(pad, axis=0)])
    return (c[size:] - c[:-size]) / size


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
    ds = float(np.linalg.norm(p[1] - p[0])) if n > 1 else ds_m
    heading, kappa, dk = _curvature(p[:, :1], p[:, 1:], np.array([ds]), smooth_m)
    s = np.arange(n) * ds
    cap = speed_caps(kappa, dk, limits)
    step = np.full((n - 1, 1), ds)
    v = speed_passes(cap, step, limits)[:, 0]
    t = np.concatenate([[0.0], np.cumsum(step_times(v[:, None], step)[:, 0])])
    return PathProfile(s, p, heading[:, 0], kappa[:, 0], v, t, ds)


def _curvature(x: np.ndarray, y: np.ndarray, ds: np.ndarray, smooth_m: float):
    """Heading, curvature and its rate ``(n, k)`` of k paths sampled every ``ds (k,)``
    [m] along ``x, y (n, k)``: the heading's derivative, averaged over ``smooth_m``."""
    n = x.shape[0]
    if n <= 2:
        z = np.zeros_like(x)
        return np.zeros_like(x), z, z
    heading = np.unwrap(np.arctan2(np.gradient(y, axis=0), np.gradient(x, axis=0)), axis=0)
    win = max(1, int(round(smooth_m / max(float(np.median(ds)), 1e-9))))
    kappa = moving_mean(np.gradient(heading, axis=0) / ds, win)
    return heading, kappa, np.gradient(kappa, axis=0) / ds


def resample_batch(x_m: np.ndarray, y_m: np.ndarray, ds_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """k sampled paths ``x_m, y_m: (M, k)`` resampled every ``ds_m`` of arc length:
    ``(m, k)`` arrays, m for the longest path. A shorter path is continued past its end
    along its last direction by steps of ``1e-6 ds_m`` (no length, no time, no turn),
    so every column keeps the same step and the same curvature smoothing. Returns the
    arrays and the step ``(k,)`` [m]. One sorted search over all columns, no loop."""
    n, k = x_m.shape
    seg = np.hypot(np.diff(x_m, axis=0), np.diff(y_m, axis=0))
    s = np.concatenate([np.zeros((1, k)), np.cumsum(seg, axis=0)])
    L = s[-1]
    m = max(2, int(np.ceil(L.max() / ds_m)) + 1)
    u = np.arange(m)[:, None] * ds_m
    u = np.where(u <= L[None], u, L[None] + (u - L[None]) * 1e-6)
    # columns side by side on one axis: column j's arc length offset by j * (max L + 1)
    off = (L.max() + 1.0) * np.arange(k)
    flat_s = (s + off).T.ravel()
    q = (u + off).T.ravel()
    col = np.repeat(np.arange(k), m)
    i = np.searchsorted(flat_s, q, side="right") - 1
    i = np.clip(i, col * n, (col + 1) * n - 2)
    s0, s1 = flat_s[i], flat_s[i + 1]
    w = np.maximum((q - s0) / np.maximum(s1 - s0, 1e-12), 0.0)  # > 1 only past the end
    fx, fy = x_m.T.ravel(), y_m.T.ravel()
    xr = (fx[i] + w * (fx[i + 1] - fx[i])).reshape(k, m).T
    yr = (fy[i] + w * (fy[i + 1] - fy[i])).reshape(k, m).T
    return xr, yr, np.full(k, float(ds_m))


def speed_passes(cap_mps: np.ndarray, ds_m: np.ndarray, limits: Limits) -> np.ndarray:
    """The forward-backward pass for many paths at once: speeds ``(M, k)`` [m/s] from
    the speed caps ``(M, k)`` at M samples of k paths and the step lengths ``(M-1, k)``
    [m], starting and ending at rest.

    Forwards, ``v_i^2 = min(cap_i^2, v_{i-1}^2 + 2 a ds_i)`` unrolls to
    ``v_i^2 = S_i + min_{j<=i}(cap_j^2 - S_j)`` with ``S`` the running sum of
    ``2 a ds``: a cumulative minimum, so no loop over samples; backwards the same
    from the goal with the deceleration.
    """
    c2 = np.asarray(cap_mps, float) ** 2
    c2[0] = 0.0
    c2[-1] = 0.0
    S = np.concatenate([np.zeros((1, c2.shape[1])), np.cumsum(2.0 * limits.accel * ds_m, axis=0)])
    fwd = S + np.minimum.accumulate(c2 - S, axis=0)
    T = np.concatenate([np.cumsum((2.0 * limits.decel * ds_m)[::-1], axis=0)[::-1], np.zeros((1, c2.shape[1]))])
    bwd = T + np.minimum.accumulate((c2 - T)[::-1], axis=0)[::-1]
    return np.sqrt(np.maximum(np.minimum(fwd, bwd), 0.0))


def step_times(v_mps: np.ndarray, ds_m: np.ndarray) -> np.ndarray:
    """``(M-1, k)`` time [s] of each step: the trapezoid in 1/v, which is exact for the
    constant acceleration from rest (``ds / (v/2)``); 0 where both ends are at rest."""
    vm = 0.5 * (v_mps[1:] + v_mps[:-1])
    return np.where(vm > 1e-9, ds_m / np.maximum(vm, 1e-9), 0.0)


def speed_caps(kappa: np.ndarray, dkappa_ds: np.ndarray, limits: Limits) -> np.ndarray:
    """Speed caps [m/s] from curvature [1/m] and its rate [1/m^2] (any shape): the
    translational, rotational, lateral-acceleration and rotational-acceleration limits."""
    eps = 1e-9
    k, dk = np.abs(kappa) + eps, np.abs(dkappa_ds) + eps
    return np.minimum(np.minimum(limits.v_max, limits.w_max / k), np.minimum(np.sqrt(limits.lat_accel / k), np.sqrt(limits.w_accel / dk)))


def min_time_batch(x_m: np.ndarray, y_m: np.ndarray, limits: Limits, ds_m: float = 0.01, smooth_m: float = 0.05) -> np.ndarray:
    """Minimum traversal time [s] ``(k,)`` of k sampled paths ``x_m, y_m: (M, k)``
    (samples need not be evenly spaced), rest to rest: `profile` for many paths at
    once, on the same even resampling and curvature smoothing."""
    x, y, ds = resample_batch(np.asarray(x_m, float), np.asarray(y_m, float), ds_m)
    _, kappa, dk = _curvature(x, y, ds, smooth_m)
    step = np.hypot(np.diff(x, axis=0), np.diff(y, axis=0))
    v = speed_passes(speed_caps(kappa, dk, limits), step, limits)
    # the continuation past a path's end is no part of it (its creep would add time)
    real = step > 1e-3 * ds_m
    return np.where(real, step_times(v, step), 0.0).sum(axis=0)


#: Corners tighter than this radius [m] are reported (issue: >= 0.15 m where there is room).
MIN_CORNER_RADIUS_M = 0.15


def tight_bends(p: PathProfile, min_radius_m: float = MIN_CORNER_RADIUS_M) -> list[dict]:
    """Where the profiled path ``p`` bends tighter than ``min_radius_m`` [m]: one entry
    per run of such samples (curvature as `profile` measures it), with the tightest
    point's position [m] and radius [m], and where along the path it starts [m]."""
    k = np.abs(p.kappa)
    tight = k > 1.0 / min_radius_m
    if not tight.any():
        return []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], tight.view(np.int8), [0]])))
    out = []
    for a, b in zip(edges[0::2], edges[1::2]):
        i = a + int(np.argmax(k[a:b]))
        out.append({"xy_m": [round(float(p.xy_m[i, 0]), 3), round(float(p.xy_m[i, 1]), 3)],
                    "radius_m": round(float(1.0 / k[i]), 4), "s_m": round(float(p.s_m[a]), 3)})
    return out


def limits_from(cfg) -> Limits:
    """The `Limits` of a controller configuration (its ``max_speed`` ... keys)."""
    return Limits(v_max=cfg.max_speed, w_max=cfg.max_rot_speed, accel=cfg.accel, decel=cfg.decel, lat_accel=cfg.max_lat_accel)


def min_time_s(xy_m: np.ndarray, limits: Limits = Limits()) -> float:
    """The minimum time [s] to drive ``xy_m`` from rest to rest within ``limits``."""
    return profile(xy_m, limits).min_time_s
