"""Odometry, the ghost (virtual leader) and the two path trackers (the wheel loop is
`gaplan_mj.nav.drive`).

Everything here runs once per physics step, so it works on Python floats with
`math` — numpy scalar operations would cost more than the physics itself.

Conventions: pose ``(x [m], y [m], theta [rad])`` in the world frame; crosstrack error
positive when the robot is to the LEFT of the path; heading error = path heading minus
robot heading, wrapped to (-pi, pi].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..robot import AMIGOBOT
from .profile import Limits, PathProfile

#: ARIA amigo DistConvFactor: metres of wheel travel per encoder tick; the wheel radius
#: and the track, all read from the MJCF (`gaplan_mj.robot`).
TICK_M = AMIGOBOT.tick_m
WHEEL_RADIUS_M = AMIGOBOT.wheel_radius_m
TRACK_M = AMIGOBOT.track_m


#: Beyond this heading error [rad] the pid follower turns before it drives.
TURN_FIRST_RAD = math.radians(60.0)


def wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class Odometry:
    """Dead reckoning from quantised wheel encoders, as ARIA gives the real robot.

    Args:
        pose: Initial ``(x, y, theta)``.
        wheel_radius_m / track_m: What the odometry *assumes* (faults change the truth).
        tick_m: Wheel travel per encoder tick [m].
        scale_dist / scale_rot: The encoder-side odometry error (1 = none).
    """

    def __init__(self, pose, wheel_radius_m=WHEEL_RADIUS_M, track_m=TRACK_M, tick_m=TICK_M, scale_dist=1.0, scale_rot=1.0):
        self.x, self.y, self.th = (float(v) for v in pose)
        # MobileSim (Stage) odometry error: a scale error on distance and on rotation,
        # drawn once per run, so the odometry is off by up to e per metre and per radian
        self.k_d = float(scale_dist)
        self.k_th = float(scale_rot)
        self.r = wheel_radius_m
        self.b = track_m
        self.tick = tick_m
        self._tl = self._tr = None
        self.distance_m = 0.0
        self.turned_rad = 0.0
        #: Each wheel's travel since the start as the encoders report it, odometry error
        #: included (nominal radius) [m].
        self.left_m = self.right_m = 0.0

    def update(self, phi_l: float, phi_r: float, dth_gyro: float | None = None) -> tuple[float, float]:
        """Absolute wheel angles [rad] -> (distance, rotation) increments this update.
        With ``dth_gyro`` [rad] (the gyro's yaw rate times dt) the rotation comes from it
        instead of the wheel difference, which a wrong wheel radius or a slide corrupts."""
        # the encoders' counts: whole ticks of wheel travel
        tl, tr = math.floor(phi_l * self.r / self.tick), math.floor(phi_r * self.r / self.tick)
        if self._tl is None:
            self._tl, self._tr = tl, tr
            return 0.0, 0.0
        dl = (tl - self._tl) * self.tick
        dr = (tr - self._tr) * self.tick
        self._tl, self._tr = tl, tr
        if dl == 0.0 and dr == 0.0 and dth_gyro is None:
            return 0.0, 0.0
        ds = 0.5 * (dl + dr) * self.k_d
        dth_enc = (dr - dl) / self.b * self.k_th
        # the wheel travels the (faulty) encoders report, for the localisation filter
        self.left_m += ds - 0.5 * self.b * dth_enc
        self.right_m += ds + 0.5 * self.b * dth_enc
        dth = dth_enc if dth_gyro is None else dth_gyro
        mid = self.th + 0.5 * dth
        self.x += ds * math.cos(mid)
        self.y += ds * math.sin(mid)
        self.th += dth
        self.distance_m += abs(ds)
        self.turned_rad += abs(dth)
        return ds, dth

    @property
    def pose(self) -> tuple[float, float, float]:
        return self.x, self.y, self.th


class PathTracker:
    """Where the robot is relative to the path: arc length, crosstrack, heading error.

    A local search around the last index keeps this O(1) per step; the path's two
    sides of a U-turn are at least a wall and a robot diameter apart, so it cannot
    jump between them.
    """

    def __init__(self, prof: PathProfile, reacquire_m: float | None = None):
        self.x = prof.xy_m[:, 0].tolist()
        self.y = prof.xy_m[:, 1].tolist()
        self.h = prof.heading_rad.tolist()
        self.k = prof.kappa.tolist()
        self.ds = prof.ds_m
        self.n = len(self.x)
        self.i = 0
        #: Found farther than this [m] from the path by the local search, look along the
        #: whole of it (None: never). For the truth's tracker, which measures: a replanned
        #: path can double back near itself (round a box just marked, back past where it
        #: began), and the local search then stays at the first pass while the robot
        #: drives the second, 1.5 m off by its count on s1 with map error.
        self._reacquire2 = None if reacquire_m is None else reacquire_m * reacquire_m
        self._xy = prof.xy_m if reacquire_m is not None else None

    def _d2(self, i: int, px: float, py: float) -> float:
        dx, dy = self.x[i] - px, self.y[i] - py
        return dx * dx + dy * dy

    def locate(self, px: float, py: float) -> tuple[float, float, float, float]:
        """``(s [m], crosstrack [m], path heading [rad], curvature [1/m])`` at the projection."""
        # the squared distances written out, not `_d2`: twice a physics step, a call each
        # would be a tenth of the drive stack's Python
        xs, ys, i, n = self.x, self.y, self.i, self.n
        dx, dy = xs[i] - px, ys[i] - py
        d = dx * dx + dy * dy
        while i + 1 < n:
            dx, dy = xs[i + 1] - px, ys[i + 1] - py
            d1 = dx * dx + dy * dy
            if d1 > d:
                break
            i, d = i + 1, d1
        while i > 0:
            dx, dy = xs[i - 1] - px, ys[i - 1] - py
            d1 = dx * dx + dy * dy
            if d1 >= d:
                break
            i, d = i - 1, d1
        if self._reacquire2 is not None and d > self._reacquire2:
            j = int(np.argmin(((self._xy - (px, py)) ** 2).sum(axis=1)))
            if self._d2(j, px, py) < d:
                i = j
        self.i = i
        h = self.h[i]
        c, s = math.cos(h), math.sin(h)
        ex, ey = px - xs[i], py - ys[i]
        along = ex * c + ey * s
        cross = -ex * s + ey * c
        # min(max(s, 0), end) as comparisons, the same values (a builtin's call costs more)
        s_m, end = i * self.ds + along, (n - 1) * self.ds
        s_m = 0.0 if s_m < 0.0 else s_m
        return (end if end < s_m else s_m), cross, h, self.k[i]

    def point(self, s_m: float) -> tuple[float, float, float]:
        """``(x, y, heading)`` at arc length ``s_m`` (nearest sample below, interpolated)."""
        f = min(max(s_m / self.ds, 0.0), self.n - 1.0)
        i = min(int(f), self.n - 2) if self.n > 1 else 0
        u = f - i
        j = min(i + 1, self.n - 1)
        return self.x[i] + u * (self.x[j] - self.x[i]), self.y[i] + u * (self.y[j] - self.y[i]), self.h[i]


class Ghost:
    """The virtual leader: runs the speed profile in time, but its clock slows and
    stops while the follower lags by more than ``lag_soft_m`` .. ``lag_hard_m``."""

    def __init__(self, prof: PathProfile, lag_soft_m: float = 0.10, lag_hard_m: float = 0.30):
        self.t = prof.t_s.tolist()
        self.s = prof.s_m.tolist()
        self.v = prof.v_mps.tolist()
        self.n = len(self.t)
        self.tau = 0.0
        self.i = 0
        self.soft = lag_soft_m
        self.hard = lag_hard_m
        self.s_m = 0.0
        self.v_mps = 0.0
        #: Time scale of the profile (1: as planned): speeds scale by it, accelerations
        #: by its square. Lowered when the wheels slip.
        self.speed = 1.0

    @property
    def done(self) -> bool:
        return self.i >= self.n - 1

    def advance(self, dt: float, lag_m: float) -> None:
        if lag_m <= self.soft:
            rate = 1.0
        elif lag_m >= self.hard:
            rate = 0.0
        else:
            rate = 1.0 - (lag_m - self.soft) / (self.hard - self.soft)
        self.tau += rate * self.speed * dt
        t, i, n = self.t, self.i, self.n
        while i + 1 < n and t[i + 1] <= self.tau:
            i += 1
        self.i = i
        if i + 1 < n and t[i + 1] > t[i]:
            u = (self.tau - t[i]) / (t[i + 1] - t[i])
            self.s_m = self.s[i] + u * (self.s[i + 1] - self.s[i])
            self.v_mps = rate * self.speed * (self.v[i] + u * (self.v[i + 1] - self.v[i]))
        else:
            self.s_m, self.v_mps = self.s[-1], 0.0


@dataclass(slots=True)
class Command:
    v: float
    w: float
    crosstrack: float
    heading_err: float
    s_robot: float
    s_ghost: float


class _GhostFollower:
    """The `Follower` interface for the followers that chase a ghost on the profile."""

    ghost: "Ghost"
    tracker: PathTracker

    @property
    def done(self) -> bool:
        return self.ghost.done

    def reference_xy(self) -> tuple[float, float]:
        x, y, _ = self.tracker.point(self.ghost.s_m)
        return x, y

    @property
    def time_scale(self) -> float:
        return self.ghost.speed

    @time_scale.setter
    def time_scale(self, value: float) -> None:
        self.ghost.speed = value


class PIDController(_GhostFollower):
    """Crosstrack and heading PID against the ghost.

    ``w = v kappa + kp_h e_psi - (kp_ct e + ki_ct I - kd_ct de/dt)`` with the derivative
    taken on the measured crosstrack (low-pass filtered: encoder quantisation would make
    it spiky) and the integral clamped and frozen while the command saturates
    (anti-windup). ``v = v_ghost + kp_along (s_ghost - s_robot)``, scaled by
    ``cos e_psi`` and zero beyond 60 degrees so the robot turns before it drives.
    Linearised, the crosstrack obeys ``e'' + kp_h e' + v kp_ct e = 0``: the defaults
    give about 2 rad/s and damping 0.75 at 0.5 m/s.
    """

    def __init__(self, cfg, prof: PathProfile, limits: Limits):
        self.cfg = cfg
        self.tracker = PathTracker(prof)
        self.ghost = Ghost(prof)
        self.lim = limits
        self.integral = 0.0
        self.d_filt = 0.0
        self.prev_ct: float | None = None

    def command(self, pose, dt: float) -> Command:
        c = self.cfg
        x, y, th = pose
        s_r, ct, h, kappa = self.tracker.locate(x, y)
        g = self.ghost
        g.advance(dt, g.s_m - s_r)
        e_psi = wrap(h - th)
        if self.prev_ct is None:
            self.prev_ct = ct
        rate = (ct - self.prev_ct) / dt
        self.prev_ct = ct
        a = dt / (dt + 0.05)
        self.d_filt += a * (rate - self.d_filt)
        v = g.v_mps + c.kp_along * (g.s_m - s_r)
        # the clamps as comparisons, the same values as max / min
        if abs(e_psi) < TURN_FIRST_RAD:
            v = v * math.cos(e_psi)
            v = v if v > 0.0 else 0.0
        else:
            v = 0.0
        v_max = self.lim.v_max
        v = v_max if v_max < v else v
        u_ct = c.kp_crosstrack * ct + c.ki_crosstrack * self.integral + c.kd_crosstrack * self.d_filt
        w = v * kappa + c.kp_heading * e_psi - u_ct
        if abs(w) < self.lim.w_max:
            i = self.integral + ct * dt
            i = i if i < 0.2 else 0.2
            self.integral = i if i > -0.2 else -0.2
        return Command(v, w, ct, e_psi, s_r, g.s_m)


class PLeaderController(_GhostFollower):
    """The report's leader-follower P controller (Table 4, gains Table 5).

    In ARIA's units: ``dist = |P - C| / 100`` with positions in mm, ``alpha - theta`` in
    degrees, ``F = sqrt(F_rx^2 + F_ry^2)``, ``alpha_f = atan2(F_ry, F_rx)``, ``lvel = |F| Lc``
    [mm/s], ``rotvel = alpha_f Rc`` [deg/s]. In SI that is ``v = Lc / 100 * d`` [m/s, d in m]
    and ``w = Rc * bearing`` [rad/s, bearing in rad]. The ghost runs the speed profile
    but waits while it is more than ``leader_gap_m`` ahead of the follower.
    """

    def __init__(self, cfg, prof: PathProfile, limits: Limits):
        self.cfg = cfg
        self.tracker = PathTracker(prof)
        self.ghost = Ghost(prof, lag_soft_m=0.5 * cfg.leader_gap_m, lag_hard_m=cfg.leader_gap_m)
        self.lim = limits

    def command(self, pose, dt: float) -> Command:
        c = self.cfg
        cx_m, cy_m, th = pose
        s_r, ct, h, _ = self.tracker.locate(cx_m, cy_m)
        self.ghost.advance(dt, self.ghost.s_m - s_r)
        px_m, py_m, _ = self.tracker.point(self.ghost.s_m)
        # Table 4, literally, in ARIA units (mm, degrees)
        cx, cy, px, py = cx_m * 1000.0, cy_m * 1000.0, px_m * 1000.0, py_m * 1000.0
        theta_deg = math.degrees(th)
        dist = math.sqrt((cx - px) ** 2 + (cy - py) ** 2) / 100.0
        alpha = math.degrees(math.atan2(py - cy, px - cx)) - theta_deg
        f_rx = math.cos(alpha * math.pi / 180.0) * dist
        f_ry = math.sin(alpha * math.pi / 180.0) * dist
        f = math.sqrt(f_rx * f_rx + f_ry * f_ry)
        alpha_f = math.atan2(f_ry, f_rx) * 180.0 / math.pi
        lvel_mmps = abs(f) * c.lc
        rotvel_dps = alpha_f * c.rc
        return Command(lvel_mmps / 1000.0, math.radians(rotvel_dps), ct, wrap(h - th), s_r, self.ghost.s_m)


class GoalApproach:
    """The last centimetres: a path follower at the end of its path cannot remove a
    sideways offset (its along-track error is zero there). This turns to the goal and
    creeps onto it, backwards if the goal is behind; within ``arrive_m`` of it, it
    stands (nearer, the bearing to the goal is the estimate's noise, and turning to it
    would spin the robot on the spot)."""

    def __init__(self, goal_xy_m, v_max_mps: float = 0.1, k_v: float = 0.8, k_w: float = 1.5, arrive_m: float = 0.0):
        self.gx, self.gy = float(goal_xy_m[0]), float(goal_xy_m[1])
        self.v_max, self.k_v, self.k_w, self.arrive = v_max_mps, k_v, k_w, arrive_m

    def command(self, pose) -> tuple[float, float]:
        x, y, th = pose
        d = math.hypot(self.gx - x, self.gy - y)
        if d <= self.arrive:
            return 0.0, 0.0
        bearing = wrap(math.atan2(self.gy - y, self.gx - x) - th)
        speed = min(self.v_max, self.k_v * d)
        if abs(bearing) <= math.radians(60.0):
            return speed * math.cos(bearing), self.k_w * bearing
        if abs(bearing) >= math.radians(120.0):
            back = wrap(bearing - math.pi)
            return -speed * math.cos(back), self.k_w * back
        return 0.0, self.k_w * bearing
