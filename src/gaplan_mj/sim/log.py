"""What a run leaves behind: the log at the sensor rate (`SimLog`), the truth's
crosstrack statistics, the collisions MuJoCo's contacts count, and the result."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..nav.events import Event, event

#: Contacts closer together than this are one collision [s].
COLLISION_GAP_S = 0.5
#: Collisions past this many are summed up in one event, not listed.
COLLISIONS_LISTED = 10


@dataclass
class SimLog:
    """Samples at the log rate. Shapes ``(N,)`` or ``(N, k)``; units in the names."""

    t_s: np.ndarray
    true_pose: np.ndarray  # (N, 3) x [m], y [m], theta [rad]
    odom_pose: np.ndarray  # (N, 3) dead reckoning alone
    est_pose: np.ndarray  # (N, 3) what the controller steers by (odometry + sonar localisation)
    ghost_xy_m: np.ndarray  # (N, 2)
    crosstrack_m: np.ndarray
    heading_err_rad: np.ndarray
    v_cmd_mps: np.ndarray
    w_cmd_radps: np.ndarray
    wheel_cmd_radps: np.ndarray  # (N, 2) left, right
    wheel_meas_radps: np.ndarray  # (N, 2)
    wheel_angle_rad: np.ndarray  # (N, 2)
    sonar_m: np.ndarray  # (N, 8), -1 where nothing within 5 m
    gyro_z_radps: np.ndarray  # (N,) the body's true yaw rate at the tick (the gyro's, without its errors)


@dataclass
class SimResult:
    status: str  # reached | not_reached | collision | interrupted
    reached: bool
    reach_time_s: float | None
    collisions: int
    max_crosstrack_m: float
    rms_crosstrack_m: float
    final_distance_m: float
    min_time_s: float
    sim_time_s: float
    wall_time_s: float
    steps: int
    min_clearance_m: float
    odometry_drift_m: float
    realtime_factor: float
    start_yaw_rad: float
    log: SimLog | None = None
    events: list[Event] = field(default_factory=list)
    #: Final and worst distance between the pose the controller used and the truth [m].
    pose_error_m: float = 0.0
    max_pose_error_m: float = 0.0
    #: Wheel scale factors the localisation learnt ``(left, right)``; None without it.
    wheel_scales: tuple[float, float] | None = None
    sonar_used: int = 0
    sonar_rejected: int = 0
    relocalisations: int = 0
    #: ``(t_s, path_xy_m (K, 2))`` for each path driven after a replan.
    replans: list[tuple[float, np.ndarray]] = field(default_factory=list)
    guard_stops: int = 0
    #: The true heading's error from the goal's [deg] when the goal has one, else None.
    final_heading_error_deg: float | None = None
    #: A mission's legs (`gaplan_mj.nav.mission.Leg`), in order; one for a single goal.
    legs: list = field(default_factory=list)
    #: With ``world.walkers``: collisions (the robot moving; and apart, standing still),
    #: the least edge-to-edge separation [m], the time within each of 0.45 and 1.2 m [s],
    #: and their positions at the sensor rate (``t_s (N,)``, ``xy_m (N, W, 2)``).
    walkers: dict | None = None
    #: Waits for things that moved (the yield rule), and the time spent in them [s].
    waits: int = 0
    wait_time_s: float = 0.0
    #: The obstacle layer at the end: marks left, and those cleared by later echoes or
    #: forgotten by decay.
    marks: int = 0
    marks_cleared: int = 0
    marks_decayed: int = 0


class TickLog:
    """Preallocated rows for at most ``n`` sensor ticks."""

    _WIDE = (("true", 3), ("odom", 3), ("est", 3), ("ghost", 2), ("wcmd", 2), ("wmeas", 2), ("wang", 2), ("sonar", 8))
    _FLAT = ("t", "ct", "he", "v", "w", "gyro")

    def __init__(self, n: int):
        self.L = {k: np.zeros((n, w)) for k, w in self._WIDE}
        self.S = {k: np.zeros(n) for k in self._FLAT}
        self.k = 0
        self.pose_err_max_m = 0.0

    def row(self, t, true_pose, odom_pose, est_pose, ghost_xy, wheel_cmd, wheel_meas, wheel_angle, sonar, ct, he, v, w, gyro) -> None:
        L, S, k = self.L, self.S, self.k
        pe = math.hypot(est_pose[0] - true_pose[0], est_pose[1] - true_pose[1])
        if pe > self.pose_err_max_m:
            self.pose_err_max_m = pe
        L["true"][k], L["odom"][k], L["est"][k], L["ghost"][k] = true_pose, odom_pose, est_pose, ghost_xy
        L["wcmd"][k], L["wmeas"][k], L["wang"][k], L["sonar"][k] = wheel_cmd, wheel_meas, wheel_angle, sonar
        S["t"][k], S["ct"][k], S["he"][k] = t, ct, he
        S["v"][k], S["w"][k], S["gyro"][k] = v, w, gyro
        self.k = k + 1

    def freeze(self) -> SimLog:
        L, S, k = self.L, self.S, self.k
        return SimLog(
            t_s=S["t"][:k], true_pose=L["true"][:k], odom_pose=L["odom"][:k], est_pose=L["est"][:k], ghost_xy_m=L["ghost"][:k],
            crosstrack_m=S["ct"][:k], heading_err_rad=S["he"][:k], v_cmd_mps=S["v"][:k], w_cmd_radps=S["w"][:k],
            wheel_cmd_radps=L["wcmd"][:k], wheel_meas_radps=L["wmeas"][:k], wheel_angle_rad=L["wang"][:k],
            sonar_m=L["sonar"][:k], gyro_z_radps=S["gyro"][:k],
        )


class Crosstrack:
    """The truth's distance from the path, every step: max and RMS [m], over the run
    and over the current leg of a mission."""

    def __init__(self):
        self.sq = 0.0
        self.max = 0.0
        self.n = 0
        self.leg_max = 0.0
        self._leg_at = (0.0, 0)  # (sq, n) when the leg began

    def add(self, ct_m: float) -> None:
        a = abs(ct_m)
        self.sq += a * a
        self.n += 1
        if a > self.leg_max:
            self.leg_max = a
            if a > self.max:
                self.max = a

    def new_leg(self) -> None:
        self.leg_max, self._leg_at = 0.0, (self.sq, self.n)

    @property
    def rms(self) -> float:
        return math.sqrt(self.sq / max(self.n, 1))

    @property
    def leg_rms(self) -> float:
        sq0, n0 = self._leg_at
        return math.sqrt(max(self.sq - sq0, 0.0) / max(self.n - n0, 1))


class Collisions:
    """Touches of the walls, one per contact episode: a robot grinding along a wall
    makes and breaks contact every few steps, which is one collision, not hundreds."""

    def __init__(self):
        self.count = 0
        self._last_s = -math.inf

    def touch(self, t_s: float, x_m: float, y_m: float) -> Event | None:
        ev = None
        if t_s - self._last_s > COLLISION_GAP_S:
            self.count += 1
            if self.count <= COLLISIONS_LISTED:
                ev = event("collision", t_s, x_m=x_m, y_m=y_m)
        self._last_s = t_s
        return ev
