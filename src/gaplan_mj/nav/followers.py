"""Path followers behind one interface, as Nav2's controller plugins: a command from
the pose and the time step, a time scale others can lower (the slip monitor), whether
the path is done, and the reference point being chased (for the log).

* ``pid`` — the crosstrack/heading PID chasing a ghost on the speed profile
  (`gaplan_mj.nav.control.PIDController`);
* ``p_leader`` — the report's leader-follower P law (Table 4);
* ``rpp`` — Regulated Pure Pursuit (Nav2's RPP): a lookahead scaled with speed, the
  speed regulated by curvature, by the nearness of walls and on the approach to the end;
* `RotationShim` wraps any of them: first turn in place toward the path (Nav2's
  RotationShimController), then hand over;
* `BackUp` wraps any follower too: first back straight up a few centimetres (Nav2's
  BackUp behaviour), where something unmapped stands too near for the body to turn.

`make_follower` builds the one ``controller.type`` names.
"""

from __future__ import annotations

import math
from typing import Callable, Protocol

from .control import Command, PathTracker, PIDController, PLeaderController, wrap
from .profile import Limits, PathProfile

#: The rotation shim turns while the path ahead is more than this far off the heading
#: [rad], aiming at the path this far ahead [m], at this gain [1/s] on the error ...
SHIM_ENTER_RAD = 0.35
SHIM_AHEAD_M = 0.3
SHIM_GAIN = 2.0
#: ... and hands over once within this [rad].
SHIM_EXIT_RAD = 0.05


class Follower(Protocol):
    """What the loop and the supervisor need of a path follower."""

    def command(self, pose: tuple[float, float, float], dt_s: float) -> Command: ...

    @property
    def done(self) -> bool: ...

    def reference_xy(self) -> tuple[float, float]: ...

    time_scale: float


class _Before:
    """A behaviour run before ``inner`` follows (``active`` until it hands over for
    good): the rest of the `Follower` interface is the inner follower's."""

    inner: Follower
    active: bool | None

    @property
    def done(self) -> bool:
        return self.active is False and self.inner.done

    def reference_xy(self) -> tuple[float, float]:
        return self.inner.reference_xy()

    @property
    def time_scale(self) -> float:
        return self.inner.time_scale

    @time_scale.setter
    def time_scale(self, value: float) -> None:
        self.inner.time_scale = value


class RotationShim(_Before):
    """Turn in place toward the path ``SHIM_AHEAD_M`` ahead while it is more than
    `SHIM_ENTER_RAD` off the heading, until within `SHIM_EXIT_RAD`; then ``inner``
    follows, for good. While turning the inner follower is not asked, so its ghost
    waits at the start of the path."""

    def __init__(self, inner: Follower, prof: PathProfile, limits: Limits):
        self.inner = inner
        self.tracker = PathTracker(prof)
        self.w_max = limits.w_max
        self.active: bool | None = None  # None: not yet judged
        #: Seconds spent turning in place.
        self.turned_s = 0.0

    def command(self, pose, dt_s: float) -> Command:
        if self.active is False:
            return self.inner.command(pose, dt_s)
        x, y, th = pose
        s_r, ct, h, _ = self.tracker.locate(x, y)
        px, py, _ = self.tracker.point(s_r + SHIM_AHEAD_M)
        e = wrap(math.atan2(py - y, px - x) - th) if math.hypot(px - x, py - y) > 1e-6 else wrap(h - th)
        if self.active is None:
            self.active = abs(e) > SHIM_ENTER_RAD
        elif abs(e) < SHIM_EXIT_RAD:
            self.active = False
        if not self.active:
            return self.inner.command(pose, dt_s)
        self.turned_s += dt_s
        w = max(-self.w_max, min(self.w_max, SHIM_GAIN * e))
        return Command(0.0, w, ct, wrap(h - th), s_r, 0.0)


class BackUp(_Before):
    """Back straight up by ``distance_m`` [m] (by the estimate) at ``speed_mps``, then
    hand over to ``inner`` for good: the room a turn in place needs, where the guard
    stopped the robot a few centimetres short of a box its corners would sweep."""

    def __init__(self, inner: Follower, prof: PathProfile, distance_m: float, speed_mps: float):
        self.inner = inner
        self.tracker = PathTracker(prof)
        self.distance_m, self.speed = float(distance_m), float(speed_mps)
        self.active = True
        self._from: tuple[float, float] | None = None

    def command(self, pose, dt_s: float) -> Command:
        if self.active:
            x, y, th = pose
            if self._from is None:
                self._from = (x, y)
            self.active = math.hypot(x - self._from[0], y - self._from[1]) < self.distance_m
        if not self.active:
            return self.inner.command(pose, dt_s)
        s_r, ct, h, _ = self.tracker.locate(x, y)
        return Command(-self.speed, 0.0, ct, wrap(h - th), s_r, 0.0)


class RegulatedPurePursuit:
    """Nav2's Regulated Pure Pursuit on the sampled path.

    Lookahead ``L = clip(|v| * lookahead_time, min, max)``, taken along the path from
    the robot's projection; curvature ``kappa = 2 y / d^2`` of the arc through the
    lookahead point (``y`` its offset across the heading, ``d`` its distance).
    Speed: the desired speed, times ``r / min_radius`` where the arc's radius ``r`` is
    tighter; times ``gain * c / cost_scaling_dist`` within ``cost_scaling_dist`` of a
    wall (``c``: the clearance of the robot's disc, from ``clearance_m(x, y)``); never
    below ``min_speed`` for those two; and scaled down linearly over the last
    ``approach_distance`` of the path. The follower stops within ``stop_within_m`` of
    the path's end (then `done`)."""

    def __init__(self, cfg, prof: PathProfile, limits: Limits, clearance_m: Callable[[float, float], float] | None = None,
                 stop_within_m: float = 0.025):
        self.cfg, self.lim = cfg, limits
        self.tracker = PathTracker(prof)
        self.length_m = float(prof.s_m[-1])
        self.v_desired = min(cfg.rpp_desired_speed or limits.v_max, limits.v_max)
        self.clearance_m = clearance_m
        self.stop_within = stop_within_m
        self.time_scale = 1.0
        self.v = 0.0
        self._done = False
        self._ref = (float(prof.xy_m[0, 0]), float(prof.xy_m[0, 1]))

    def command(self, pose, dt_s: float) -> Command:
        c = self.cfg
        x, y, th = pose
        s_r, ct, h, _ = self.tracker.locate(x, y)
        ex, ey = self.tracker.point(self.length_m)[:2]
        left = self.length_m - s_r
        if self._done or (left <= self.stop_within and math.hypot(ex - x, ey - y) <= 2.0 * self.stop_within):
            self._done = True
            self.v = 0.0
            return Command(0.0, 0.0, ct, wrap(h - th), s_r, self.length_m)
        L = min(max(abs(self.v) * c.rpp_lookahead_time, c.rpp_min_lookahead), c.rpp_max_lookahead)
        px, py, _ = self.tracker.point(min(s_r + L, self.length_m))
        self._ref = (px, py)
        dx, dy = px - x, py - y
        lx = math.cos(th) * dx + math.sin(th) * dy
        ly = -math.sin(th) * dx + math.cos(th) * dy
        d2 = max(lx * lx + ly * ly, 1e-9)
        kappa = 2.0 * ly / d2
        v = self.v_desired * self.time_scale
        if abs(kappa) * c.rpp_min_radius > 1.0:  # radius tighter than min_radius
            v *= 1.0 / (abs(kappa) * c.rpp_min_radius)
        if self.clearance_m is not None:
            near = self.clearance_m(x, y)
            if near < c.rpp_cost_scaling_dist:
                v *= c.rpp_cost_scaling_gain * near / c.rpp_cost_scaling_dist
        v = max(v, min(c.rpp_min_speed, self.v_desired))
        if left < c.rpp_approach_distance:
            v = max(0.05, v * left / c.rpp_approach_distance)
        if lx < 0.0:  # the lookahead point is behind: turn toward it first
            v = 0.0
        v = min(v, self.lim.v_max, abs(self.lim.w_max / kappa) if kappa else math.inf)
        self.v = v
        w = v * kappa if v > 0.0 else math.copysign(min(self.lim.w_max, 1.0), ly)
        return Command(v, w, ct, wrap(h - th), s_r, min(s_r + L, self.length_m))

    @property
    def done(self) -> bool:
        return self._done

    def reference_xy(self) -> tuple[float, float]:
        return self._ref


def rotate_first(cfg) -> bool:
    return cfg.rotate_first if cfg.rotate_first is not None else cfg.type in ("pid", "rpp")


def make_follower(cfg, prof: PathProfile, limits: Limits, clearance_m=None, stop_within_m: float = 0.025) -> Follower:
    """The follower ``cfg.type`` names on the profile ``prof``, behind the rotation
    shim if ``controller.rotate_first``. ``clearance_m(x, y)`` [m] (the robot disc's
    distance to the walls) feeds RPP's proximity regulation."""
    if cfg.type == "pid":
        f: Follower = PIDController(cfg, prof, limits)
    elif cfg.type == "p_leader":
        f = PLeaderController(cfg, prof, limits)
    elif cfg.type == "rpp":
        f = RegulatedPurePursuit(cfg, prof, limits, clearance_m, stop_within_m)
    else:
        raise ValueError(f"controller.type: {cfg.type!r} is not one of pid, p_leader, rpp")
    return RotationShim(f, prof, limits) if rotate_first(cfg) else f
