"""The pose the robot steers by: encoder odometry (with the gyro's heading if asked),
corrected against the map by the sonar EKF 50 times a second and held in between as a
map -> odometry transform (ROS's ``map -> odom``). One owner for all of it: the loop
hands in wheel angles and sweeps, and reads a pose back."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from .control import TICK_M, TRACK_M, WHEEL_RADIUS_M, Odometry
from .localisation import LOST_TICKS, SCALE_RANGE, UNMAPPED_MIN_M, SonarEKF
from .raycast import boxes_within, cast_rays, cone_cast, sonar_rays

#: Echoes of what the map does not hold are kept this long for a replan [s].
UNMAPPED_WINDOW_S = 4.0
#: Echoes of unmapped things nearer than this [m] are placed across their cone.
ARC_MARK_MAX_M = 1.0
#: Stopped, at rest, the robot searches this far ([m], [rad]), once its estimate has
#: settled over this many sweeps' worth of readings ...
RELOC_WIDE = (1.0, math.pi)
RELOC_WIDE_SWEEPS = 5
#: ... where an echo nearer than the map says costs this share (it may be of something
#: the map does not hold, like what stopped the robot): any nearer echo if the filter
#: was tracking when the robot stopped; one well short of the wall if it was lost.
RELOC_WIDE_SHORT_WEIGHT = 0.1


def compose(a, b):
    """SE(2) ``a * b`` for poses ``(x, y, theta)``."""
    c, s_ = math.cos(a[2]), math.sin(a[2])
    return a[0] + c * b[0] - s_ * b[1], a[1] + s_ * b[0] + c * b[1], a[2] + b[2]


def inverse(a):
    c, s_ = math.cos(a[2]), math.sin(a[2])
    return -c * a[0] - s_ * a[1], s_ * a[0] - c * a[1], -a[2]


class PoseEstimator:
    """Odometry, optionally the sonar EKF, and the correction between them.

    Args:
        pose0: The known start ``(x [m], y [m], theta [rad])``.
        localisation: ``sonar`` (the EKF) or ``none`` (odometry alone).
        pose_source: ``truth`` steers by the simulator's pose (no EKF), else ``estimate``.
        heading_source: ``gyro`` integrates the gyro for heading, else the encoders.
        sonar_mounts: ``(8, 3)`` x [m], y [m], heading [rad] in the robot frame.
        walls_xyxy_m: ``(B, 4)`` the map's wall rectangles, for the EKF's ray casts.
        sonar_range_m: The rangefinders' cutoff.
        odometry_scales: The encoders' ``(distance, rotation)`` scale error (a fault).
        cone_rad: ``(K,)`` the rays across a sonar's cone (`gaplan_mj.nav.raycast.cone_offsets`).
    """

    def __init__(self, pose0, localisation: str, pose_source: str, heading_source: str, sonar_mounts: np.ndarray,
                 walls_xyxy_m: np.ndarray, sonar_range_m: float, odometry_scales=(1.0, 1.0), cone_rad: np.ndarray = np.zeros(1)):
        self.odom = Odometry(tuple(pose0), WHEEL_RADIUS_M, TRACK_M, TICK_M, scale_dist=odometry_scales[0], scale_rot=odometry_scales[1])
        self.use_truth = pose_source == "truth"
        self.use_gyro = heading_source == "gyro"
        self.ekf = None
        if localisation == "sonar" and not self.use_truth:
            self.ekf = SonarEKF(tuple(pose0), sonar_mounts, walls_xyxy_m, TRACK_M, max_range_m=sonar_range_m, cone_rad=cone_rad)
        mounts = np.asarray(sonar_mounts, float)
        self._mount_arr, self._walls, self._rmax = mounts, np.asarray(walls_xyxy_m, float).reshape(-1, 4), float(sonar_range_m)
        self._cone = np.asarray(cone_rad, float).reshape(-1)
        self._corr = (0.0, 0.0, 0.0)
        self._ekf_l = self._ekf_r = 0.0
        self._gyro_acc = 0.0
        #: ``(t [s], reading, x [m], y [m])`` of echoes no mapped wall explains, placed by
        #: a pose the filter vouched for: what a replan should go round (dropped when a
        #: relocalisation moves the pose they were placed by). A near echo is
        #: placed across its cone (`ARC_MARK_MAX_M`), one row a ray, all with its reading's
        #: number.
        self.unmapped: deque[tuple[float, int, float, float]] = deque()
        self._readings = 0
        # the cone's rays, the axis first: a far echo is placed on it alone
        self._arc = self._cone[np.argsort(np.abs(self._cone), kind="stable")] if len(self._cone) else np.zeros(1)
        #: Wheel scales the drive uses: the learnt ones, within what a wheel can be.
        self.drive_scales = (1.0, 1.0)
        self.pose = tuple(pose0)
        #: Searches at rest that set the pose: a move, or a confirmation that may put it
        #: a step of the search's grid off (7.5 cm), which no wheel turned.
        self.searches = 0
        self._sigma_key, self._sigma_m = None, 0.0  # `position_sigma_m`'s last answer, and for what

    # ---------------------------------------------------------------- every step

    def on_step(self, phi_l_rad: float, phi_r_rad: float, dth_gyro_rad: float, true_pose) -> tuple[float, float, float]:
        """Wheel angles and the gyro's yaw increment of one physics step -> the pose."""
        self._gyro_acc += dth_gyro_rad
        self.odom.update(phi_l_rad, phi_r_rad, dth_gyro_rad if self.use_gyro else None)
        if self.use_truth:
            self.pose = true_pose
        elif self.ekf is not None:
            self.pose = compose(self._corr, self.odom.pose)
        else:
            self.pose = self.odom.pose
        return self.pose

    # ---------------------------------------------------------------- every sweep

    def on_sweep(self, t_s: float, sonar_m: np.ndarray) -> tuple[float, float, float]:
        """Correct with one sweep ``(8,)`` [m] (-1: no echo) -> the pose."""
        ekf = self.ekf
        if ekf is not None:
            odom = self.odom
            ekf.predict(odom.left_m - self._ekf_l, odom.right_m - self._ekf_r, self._gyro_acc if self.use_gyro else None)
            self._ekf_l, self._ekf_r = odom.left_m, odom.right_m
            relocs = ekf.relocalisations
            ekf.update(sonar_m)
            if ekf.relocalisations != relocs:
                self.unmapped.clear()  # placed by a pose the filter has since found wrong
            self._corr = compose(ekf.pose, inverse(odom.pose))
            self.pose = pose = ekf.pose
            if len(ekf.unmapped) and not ekf.lost_for:
                self._place_unmapped(t_s, pose, sonar_m, ekf.unmapped.tolist())
            k_l, k_r = (min(max(k, SCALE_RANGE[0]), SCALE_RANGE[1]) for k in ekf.scales)
            self.drive_scales = (k_l, k_r)
        self._gyro_acc = 0.0
        return self.pose

    def unmapped_mask(self, sonar_m: np.ndarray) -> np.ndarray:
        """``(8,) bool``: this sweep's echoes no mapped wall explains: by the filter while
        it tracks (a lost one cannot tell: none), without a filter those nearer than the
        map's walls, cast from the believed pose, by `UNMAPPED_MIN_M`."""
        z = np.asarray(sonar_m, float)
        echo = np.isfinite(z) & (z > 0.0)
        ekf = self.ekf
        mask = np.zeros(len(z), bool)
        if ekf is None:
            # cast for the echoes alone (one transducer fires at a time, most ticks none)
            idx = np.flatnonzero(echo)
            if len(idx):
                mask[idx] = z[idx] < self._map_ranges(idx) - UNMAPPED_MIN_M
            return mask
        if not ekf.lost_for:
            mask[ekf.unmapped] = True
        return mask & echo

    def explained_leads(self) -> np.ndarray:
        """``(8,)`` [rad off each sonar's axis] where across its cone lies the mapped wall
        that explains its last reading, while the filter tracks; nan where none does
        (`SonarEKF.explained_lead`)."""
        ekf = self.ekf
        if ekf is None or ekf.lost_for:
            return np.full(len(self._mount_arr), np.nan)
        return ekf.explained_lead.copy()

    def _map_ranges(self, idx: np.ndarray) -> np.ndarray:
        """``(k,)`` [m] the map's ranges across the cones of the sonars ``idx`` from the
        belief (inf: none)."""
        origins, angles = sonar_rays(self.pose, self._mount_arr[idx])
        near = self._walls[boxes_within(self._walls, self.pose[0], self.pose[1], self._rmax + 0.5)]
        return cone_cast(lambda o, a: cast_rays(o, a, near, self._rmax), origins, angles, self._cone)[0]

    @property
    def in_doubt(self) -> bool:
        """The sweeps have disagreed for a while and no nearby pose explains them."""
        return self.ekf is not None and self.ekf.lost_for >= LOST_TICKS

    @property
    def tracking(self) -> bool:
        """The filter agreed with the last sweep (always, without a filter)."""
        return self.ekf is None or not self.ekf.lost_for

    @property
    def relocalisations(self) -> int:
        return self.ekf.relocalisations if self.ekf is not None else 0

    @property
    def resets(self) -> int:
        """Changes whenever the pose was set rather than corrected: a relocalisation
        (moving or at rest), or a search at rest that set it (`searches`). What no wheel
        turned: the slip monitor drops a window across a change."""
        return self.relocalisations + self.searches

    def health(self, sweep_hz: float) -> str | None:
        """Why the pose can no longer be trusted, or None (see `SonarEKF.health`)."""
        return self.ekf.health(sweep_hz) if self.ekf is not None else None

    def wheel_travel_m(self) -> tuple[float, float]:
        return self.odom.left_m, self.odom.right_m

    def _place_unmapped(self, t_s: float, pose, sonar_m: np.ndarray, sonars: list[int]) -> None:
        # An echo says something lies at its range somewhere across the 30 degree cone:
        # put on the axis alone, a box met at the cone's edge is marked up to 8 cm (at
        # 0.3 m) from where it is, and the replan runs the path through it again (s2,
        # map error, sensor seed 13: three replans into the same box, the guard holding
        # the robot 2 cm short each time). Near ones are placed across the whole cone, as
        # the guard counts them; a far one on its axis (at 3 m the cone is 1.6 m wide).
        origins, heads = sonar_rays(pose, self._mount_arr[sonars])
        for (ox, oy), h, r in zip(origins.tolist(), heads.tolist(), np.asarray(sonar_m, float)[sonars].tolist()):
            k, self._readings = self._readings, self._readings + 1
            for a in (self._arc if r <= ARC_MARK_MAX_M else self._arc[:1]).tolist():
                self.unmapped.append((t_s, k, ox + r * math.cos(h + a), oy + r * math.sin(h + a)))
        while self.unmapped[0][0] < t_s - UNMAPPED_WINDOW_S:
            self.unmapped.popleft()

    def unmapped_since(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Echoes of what the map does not hold seen since ``t_s``: ``(K, 2)`` points [m]
        and ``(K,)`` the reading each came from (a near echo gives a point a ray of its
        cone, all of one reading)."""
        rows = [(k, x, y) for tt, k, x, y in self.unmapped if tt >= t_s]
        a = np.array(rows, float).reshape(-1, 3)
        return a[:, 1:], a[:, 0].astype(np.int64)

    # ---------------------------------------------------------------- at rest

    @property
    def position_sigma_m(self) -> float:
        """The filter's doubt of the position [m]: the larger axis of its 1-sigma
        ellipse (0 without a filter, whose dead reckoning claims none)."""
        if self.ekf is None:
            return 0.0
        P = self.ekf.P
        key = (float(P[0, 0]), float(P[1, 0]), float(P[1, 1]))  # what eigvalsh reads: the lower triangle
        # asked every step while the robot stands at the path's end, and the covariance
        # only moves on sweeps: the same three floats give the same eigenvalue
        if key != self._sigma_key:
            self._sigma_key = key
            self._sigma_m = float(np.sqrt(max(np.linalg.eigvalsh(P[:2, :2])[-1], 0.0)))
        return self._sigma_m

    @property
    def can_relocalise(self) -> bool:
        return self.ekf is not None

    def settled_at_rest(self, n: int = RELOC_WIDE_SWEEPS) -> bool:
        return self.ekf is not None and self.ekf.settled_at_rest(n)

    def relocalise_wide(self, was_tracking: bool) -> tuple[bool, bool]:
        """Search 1 m and any heading with the sweeps taken at rest: ``(found, moved)``.
        Where the robot believes it is, it forgives echoes nearer than the map (what
        stopped it may not be on the map): all of them if the filter was tracking when
        the robot stopped; if it was lost, only those well short of the map's walls or
        where it has none (a box that made the filter lost as the robot met it), not
        the dm-short ones of a robot that slid towards a wall."""
        ekf = self.ekf
        before = ekf.relocalisations
        found = ekf.relocalise(*RELOC_WIDE, short_weight=RELOC_WIDE_SHORT_WEIGHT, well_short=not was_tracking)
        if ekf.relocalisations > before:
            self.unmapped.clear()  # placed by a pose the search has since moved
        if found:
            self._corr = compose(ekf.pose, inverse(self.odom.pose))
            self.pose = ekf.pose
            self.searches += 1
        return found, ekf.relocalisations > before

    # ---------------------------------------------------------------- results

    @property
    def wheel_scales(self) -> tuple[float, float] | None:
        return self.ekf.scales if self.ekf is not None else None

    @property
    def sonar_counts(self) -> tuple[int, int]:
        """Readings ``(used, rejected)`` by the filter."""
        return (self.ekf.used, self.ekf.rejected) if self.ekf is not None else (0, 0)
