"""Sonar localisation against the known map: an extended Kalman filter over the pose and
the two wheels' scale factors.

The AmigoBot's encoders cannot see a wrong wheel radius, a slide or a shove; its eight
sonars can, because the map says how far each should read. This is what SONARNL gives
the real robot, done as an EKF rather than a particle filter because the start pose is
known (tracking, not global localisation) and it must run at the sonar rate inside a
simulation that runs 50 times faster than real time.

State ``(x [m], y [m], theta [rad], k_left, k_right)``: the wheel scales multiply the
encoder travel, so a true left wheel 5 % larger than assumed is ``k_left = 1.05`` once
learnt, and the odometry between sonar ticks is right again. Measurements: each sonar's
range, predicted by casting its ray against the map's wall rectangles (exactly the
geometry the scene is compiled from), with an analytic Jacobian from the face it hits.

Readings are gated one by one on their Mahalanobis distance, then jointly, and
checked again at the pose their update gives (`gaplan_mj.nav.correction`); rays that
meet a wall at a grazing angle are not used (a hundredth of a radian moves their hit
by centimetres, so the linearisation is wrong), nor those another face of the walls
within the heading's doubt explains (the same reason, further out). If the filter
rejects most of what it should be seeing for a while, it has lost track (a shove); it
then widens its pose covariance so the next readings pull it back, rather than
trusting dead reckoning forever.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass

import numpy as np

from .raycast import FACE_TOL_M, WallIndex, boxes_within, cast_rays, cast_rays_many, cone_cast, cone_plane_ranges, rented
from .correction import AMBIGUOUS_STEPS, LOST_TICKS_TO_ITERATE, Correction
from .relocalise import OCCLUDED_M, OCCLUDED_SHARE, Relocalisation, Sweep
from .views import SonarTrust

#: Sweeps in a row with most readings rejected before the filter counts itself lost.
LOST_TICKS = 5
#: A sweep with fewer readings the map explains than this says nothing about being lost.
JUDGE_MIN_READINGS = 3
#: Sonar noise estimate: residuals kept (about 10 sweeps), and its ceiling [m].
NOISE_WINDOW = 64
NOISE_CAP_M = 0.12
#: Lost this long [s], or wheel scales outside this range, and the estimate is not
#: to be driven on.
LOST_FOR_S = 1.0
SCALE_RANGE = (0.75, 1.25)
#: Half the angle [rad] between the rays cast either side of a prediction to tell an
#: edge of the walls (`SonarEKF.edge_spread`).
EDGE_RAD = 0.01
#: Maps with more wall boxes than this cast a sweep through a `WallIndex` (a lab's
#: dozen is faster cast all at once).
INDEX_MIN_BOXES = 48
#: An echo this much nearer than the map's wall (or 3 sigma, if more) is of something
#: the map does not hold [m].
UNMAPPED_MIN_M = 0.10
#: Where the map's wall is met at grazing incidence, an echo is unmapped only if it is
#: shorter than this share of the map's range.
GRAZING_SHORT = 0.7


@dataclass(frozen=True)
class EKFNoise:
    """Noise the filter assumes (not the faults' magnitudes, which it does not know)."""

    sonar_sigma_m: float = 0.02  # plus 1 % of the range
    wheel_sigma2_m: float = 1e-4  # variance per metre of one wheel's travel (slip)
    gyro_sigma_rad: float = 0.002  # per sonar tick
    scale_sigma0: float = 0.05  # prior on each wheel's scale factor
    scale_walk2_per_m: float = 1e-6  # the scales' random walk, per metre driven
    max_incidence_rad: float = math.radians(65.0)


class SonarEKF(Relocalisation, Correction):
    """Pose and wheel-scale EKF; predict from encoder (and gyro) increments, correct
    with the eight sonar ranges. Plain numpy on 5 x 5 matrices, 50 times a second.

    Args:
        pose: Initial ``(x, y, theta)`` (the known start).
        sonar_mounts: ``(8, 3)`` sonar ``x, y, heading`` in the robot frame [m, rad].
        walls_xyxy_m: ``(B, 4)`` wall rectangles of the map.
        track_m: Wheel base the odometry assumes [m].
        max_range_m: The sonars' range; a reading of -1 (nothing within it) is unused.
        pose_sigma0: Initial ``(sx [m], sy [m], sth [rad])``.
        cone_rad: ``(K,)`` the rays across a sonar's cone, as turns off its axis
            (`gaplan_mj.nav.raycast.cone_offsets`): a reading is predicted as the
            nearest of their hits, as the sonar hears the nearest echo. ``[0]``: one ray.
    """

    def __init__(self, pose, sonar_mounts: np.ndarray, walls_xyxy_m: np.ndarray, track_m: float,
                 max_range_m: float = 5.0, noise: EKFNoise = EKFNoise(), pose_sigma0=(0.01, 0.01, 0.01),
                 cone_rad: np.ndarray = np.zeros(1)):
        self.mu = np.array([pose[0], pose[1], pose[2], 1.0, 1.0], float)
        self.P = np.diag([pose_sigma0[0] ** 2, pose_sigma0[1] ** 2, pose_sigma0[2] ** 2, noise.scale_sigma0**2, noise.scale_sigma0**2])
        self.m = np.asarray(sonar_mounts, float)
        self.walls = np.asarray(walls_xyxy_m, float).reshape(-1, 4)
        self.b = float(track_m)
        self.rmax = float(max_range_m)
        self.n = noise
        self.cone = np.asarray(cone_rad, float).reshape(-1)
        self._near = self.walls
        self._near_at = None
        self._index = WallIndex(self.walls) if len(self.walls) > INDEX_MIN_BOXES else None
        index, rmax = self._index, self.rmax
        if index is not None:
            self._ray_cast = rented(lambda o, a: index.cast(o, a, rmax), lambda o, a: index.cast_each(o, a, rmax, compiled=True))
        else:  # against the walls near the robot (`_boxes_near`, refreshed before each cast)
            self._ray_cast = rented(lambda o, a: cast_rays(o, a, self._near, rmax), lambda o, a: cast_rays_many(o, a, self._near, rmax, compiled=True))
        self.lost_ticks = 0
        #: Sweeps in a row that disagreed with the estimate, failed relocalisations
        #: included: how long the filter has not known where it is.
        self.lost_for = 0
        #: Sweeps in a row that agreed since it was last lost or searched for (the known
        #: start counts): only such an estimate is iterated from (`Correction._iterated`).
        self.agreeing = LOST_TICKS_TO_ITERATE
        self.used = self.rejected = self.relocalisations = 0
        self.trust = SonarTrust(len(self.m))  # each sonar's reject rate, and whether it is left out
        self._resid: list[float] = []
        self.sonar_sigma_m = noise.sonar_sigma_m
        #: Indices of the last sweep's echoes that no mapped wall explains (nearer).
        self.unmapped = np.zeros(0, int)
        #: Per sonar, where across its cone [rad off the axis] the map's wall that
        #: explains its last reading lies (it passed its gate); nan: unexplained, or one
        #: ray is cast (the prediction cannot tell where in the beam an echo came from).
        self.explained_lead = np.full(len(self.m), np.nan)
        # the last few sweeps with the dead-reckoned pose they were taken at, for relocalising
        self._sweeps: list[tuple[tuple[float, float, float], np.ndarray]] = []
        self._settled_memo = None  # `Relocalisation.settled_at_rest`'s last answer, and for what
        #: The pose by the odometry alone since the start [m, m, rad] (the learnt wheel
        #: scales, no corrections): the stored sweeps are placed by its motion, which a
        #: lost filter's jumps do not disturb.
        self.dead_reckoned = (float(pose[0]), float(pose[1]), float(pose[2]))
        #: ``(expected, passed, occluded)`` of the last 8 readings, for judging whether it is lost
        self._judged: list[tuple[bool, bool, bool]] = []

    @property
    def pose(self) -> tuple[float, float, float]:
        return float(self.mu[0]), float(self.mu[1]), float(self.mu[2])

    @property
    def scales(self) -> tuple[float, float]:
        return float(self.mu[3]), float(self.mu[4])

    def health(self, sweep_hz: float) -> str | None:
        """Why the estimate can no longer be trusted, or None: lost for longer than
        ``LOST_FOR_S`` despite relocalising, or wheel scales no real wheel has (a tilted
        body's sonars seeing the floor, a slide the filter took for a wheel)."""
        if self.lost_for >= LOST_FOR_S * sweep_hz:
            return f"lost for {self.lost_for / sweep_hz:.1f} s: the sonars no longer match the map near the estimate"
        kl, kr = self.scales
        if not (SCALE_RANGE[0] <= kl <= SCALE_RANGE[1] and SCALE_RANGE[0] <= kr <= SCALE_RANGE[1]):
            return f"wheel scales {kl:.3f} / {kr:.3f} left the physical range {SCALE_RANGE[0]:g}..{SCALE_RANGE[1]:g}"
        return None

    def predict(self, dl_m: float, dr_m: float, dth_gyro: float | None = None) -> None:
        """Encoder travel of each wheel since the last call, as the odometry reads it
        (nominal radius) [m]; with ``dth_gyro`` [rad] the rotation comes from the gyro."""
        x, y, th, kl, kr = self.mu
        dl, dr = kl * dl_m, kr * dr_m
        ds = 0.5 * (dl + dr)
        if dth_gyro is None:
            dth = (dr - dl) / self.b
            dth_dkl, dth_dkr = -dl_m / self.b, dr_m / self.b
            dth_ddl, dth_ddr = -kl / self.b, kr / self.b
        else:
            dth = float(dth_gyro)
            dth_dkl = dth_dkr = dth_ddl = dth_ddr = 0.0
        mid = th + 0.5 * dth
        c, s = math.cos(mid), math.sin(mid)
        self.mu[0] = x + ds * c
        self.mu[1] = y + ds * s
        self.mu[2] = th + dth
        ox, oy, oth = self.dead_reckoned
        omid = oth + 0.5 * dth
        self.dead_reckoned = (ox + ds * math.cos(omid), oy + ds * math.sin(omid), oth + dth)
        F = np.eye(5)
        F[0, 2], F[1, 2] = -ds * s, ds * c

        def col(dds, ddth):
            return (dds * c - ds * s * 0.5 * ddth, dds * s + ds * c * 0.5 * ddth, ddth)

        F[0:3, 3] = col(0.5 * dl_m, dth_dkl)
        F[0:3, 4] = col(0.5 * dr_m, dth_dkr)
        G = np.zeros((5, 2))
        G[0:3, 0] = col(0.5 * kl, dth_ddl)
        G[0:3, 1] = col(0.5 * kr, dth_ddr)
        q = self.n.wheel_sigma2_m
        # G diag(d) G' with the diagonal as a column scaling: the same products, the
        # zeros of diag(d) only ever added
        Q = (G * np.array([q * abs(dl_m) + 1e-12, q * abs(dr_m) + 1e-12])) @ G.T
        if dth_gyro is not None:
            Q[2, 2] += self.n.gyro_sigma_rad**2
        walk = self.n.scale_walk2_per_m * abs(ds)
        Q[3, 3] += walk
        Q[4, 4] += walk
        self.P = F @ self.P @ F.T + Q
        if dth_gyro is not None:
            self.wheels_against_gyro(dl_m, dr_m, float(dth_gyro))

    @property
    def distrusted(self) -> np.ndarray:
        """``(8,) bool``: the sonars left out (`SonarTrust`)."""
        return self.trust.distrusted

    def expected(self, mu: np.ndarray | None = None):
        """Predicted ranges ``(8,)``, faces, and the ``(8, 3)`` Jacobian on the pose."""
        return self._expected(mu, sides=False)[:4]

    def _expected(self, mu: np.ndarray | None, sides: bool, turned=None, only: np.ndarray | None = None):
        """`expected`, and with ``sides`` the ``(2, 8)`` ranges of rays `EDGE_RAD` to
        either side (for `edge_spread`), cast in the same call; with ``turned`` ``(idx,
        wide_rad)`` also the ``(2 * len(AMBIGUOUS_STEPS), k)`` ranges of the sonars
        ``idx`` turned by -+ each step of wide (for `_ambiguous`), else None; last, the
        ``(8,)`` headings [rad] of the rays across each cone that gave its range. With
        ``sides``, ``only`` (indices) casts just those sonars."""
        x, y, th = (self.mu if mu is None else mu)[:3]
        c, s = math.cos(th), math.sin(th)
        mx, my, ma = self.m[:, 0], self.m[:, 1], self.m[:, 2]
        px, py = x + c * mx - s * my, y + s * mx + c * my
        phi = th + ma
        origins = np.column_stack([px, py])
        side = turned_r = None
        if sides:
            # only the sonars ``only`` are cast (those that fired, one at a time); the
            # others read as if no wall were in range
            n, on = len(phi), np.arange(len(phi)) if only is None else only
            k, o_on, p_on = len(on), origins[on], phi[on]
            rays_o, rays_a = [o_on, o_on, o_on], [p_on, p_on - EDGE_RAD, p_on + EDGE_RAD]
            if turned is not None and len(turned[0]):
                ti, wide = turned
                for f in AMBIGUOUS_STEPS:
                    rays_o += [origins[ti], origins[ti]]
                    rays_a += [phi[ti] - f * wide, phi[ti] + f * wide]
            r3, f3, p3 = self._cast(np.vstack(rays_o), np.concatenate(rays_a), x, y)
            r, face, side, hit = np.full(n, np.inf), np.full(n, -1, f3.dtype), np.full((2, n), np.inf), phi.copy()
            r[on], face[on], side[:, on], hit[on] = r3[:k], f3[:k], r3[k : 3 * k].reshape(2, k), p3[:k]
            turned_r = r3[3 * k :].reshape(2 * len(AMBIGUOUS_STEPS), -1)
        else:
            r, face, hit = self._cast(origins, phi, x, y)
        # the ray across the cone that met the nearest wall: the range is its
        cphi, sphi = np.cos(hit), np.sin(hit)
        dpx, dpy = -s * mx - c * my, c * mx - s * my  # d(origin)/d(theta)
        rf = np.where(np.isfinite(r), r, 0.0)
        fx, fy = face == 0, face == 1
        # x-face: r = (X - px) / cos(phi); y-face: r = (Y - py) / sin(phi). The ray's
        # component across the face it hits is never 0, the others are masked off
        across = np.where(fx, cphi, np.where(fy, sphi, 1.0))
        inv = 1.0 / across
        H = np.zeros((len(r), 3))
        H[:, 0] = np.where(fx, -inv, 0.0)
        H[:, 1] = np.where(fy, -inv, 0.0)
        H[:, 2] = np.where(fx, (rf * sphi - dpx) * inv, np.where(fy, -(rf * cphi + dpy) * inv, 0.0))
        incidence = np.arccos(np.minimum(np.abs(across), 1.0))
        if sides:
            # what the side rays (phi -+ EDGE_RAD) would read off the main ray's face
            side = (side, cone_plane_ranges(rf, across, fx, phi, self.cone, EDGE_RAD))
        return r, face, H, incidence, side, turned_r, hit

    def _cast(self, origins: np.ndarray, phi: np.ndarray, x: float, y: float):
        """What the sonars with axes at ``origins (k, 2)``, ``phi (k,)`` read of the map:
        `cone_cast`'s range, face and the heading of the ray that met it."""
        if self._index is None:
            self._boxes_near(x, y)
        return cone_cast(self._ray_cast, origins, phi, self.cone)

    def edge_spread(self, r: np.ndarray, incidence_rad: np.ndarray, side_m=None) -> np.ndarray:
        """``(8,)`` [m] how far each predicted ray ``r`` (`expected` at the estimate)
        could read otherwise, where it lies at an edge of the walls: the rays `EDGE_RAD`
        to either side are cast, and where either reads other than the main ray's face
        would give it (a corner, a step of a jagged SLAM wall, a wall ending into the
        open), the largest difference. There the range jumps with the pose and the
        face's Jacobian knows nothing of it: the update counts the spread as noise, so
        a reading off the far side of the edge cannot wrench the pose (the linorobot
        lab's longest pair lost the robot so; AMROffice's hall, by a 4 cm step seen at
        4 m, drew it 5 cm off). ``side_m``: the side rays' ``(ranges, plane ranges)``,
        each ``(2, 8)``, if `_expected` has cast them."""
        rs, plane = self._expected(None, sides=True)[4] if side_m is None else side_m
        got = np.where(np.isfinite(rs), rs, self.rmax)
        want = np.where(np.isfinite(plane), plane, self.rmax)
        jump = np.abs(got - want).max(axis=0)
        # a hit on the same plane reads it to rounding; anything over 5 mm is another face
        return np.where(jump > FACE_TOL_M, jump, 0.0)

    def _boxes_near(self, x: float, y: float) -> np.ndarray:
        # only walls within sonar range (plus a metre of travel) can be hit: refilter the
        # map's rectangles when the robot has moved half a metre
        if self._near_at is None or math.hypot(x - self._near_at[0], y - self._near_at[1]) > 0.5:
            self._near = self.walls[boxes_within(self.walls, x, y, self.rmax + 1.0)]
            self._near_at = (x, y)
        return self._near

    def update(self, ranges_m: np.ndarray) -> int:
        """Correct with one sonar sweep ``(8,)`` [m] (-1: no echo). Returns how many
        readings were used."""
        # MuJoCo clamps a rangefinder at its cutoff: an echo at the cutoff is "nothing
        # nearer", not a wall there
        z = np.where(np.asarray(ranges_m, float) >= self.rmax - 1e-9, -1.0, np.asarray(ranges_m, float))
        fired = np.isfinite(z)  # nan: the transducer did not fire this tick (one at a time)
        self.explained_lead[fired] = np.nan
        if not fired.any():
            self.unmapped = np.zeros(0, int)
            self.lost_for += bool(self.lost_for)  # lost time runs on between readings
            return 0
        wide = self.ambiguity_rad()
        echo_idx = np.flatnonzero(z > 0.0) if wide > 0.0 else np.zeros(0, int)
        only = None if fired.all() else np.flatnonzero(fired)
        r, face, Hp, inc, side, turned, hit = self._expected(None, sides=True, turned=(echo_idx, wide), only=only)
        seen = np.isfinite(r)
        ok = (z > 0.0) & seen & (r > 0.0) & (inc < self.n.max_incidence_rad)
        if wide > 0.0 and ok.any():  # what another face within the heading's doubt explains says nothing
            cand_idx = np.flatnonzero(ok)
            ok[cand_idx[self._ambiguous(z, r, face, hit, cand_idx, wide, turned[:, np.searchsorted(echo_idx, cand_idx)])]] = False
        spread = self.edge_spread(r, inc, side) if ok.any() else np.zeros(len(r))
        n_expect = int(ok.sum())
        self.unmapped = np.flatnonzero((z > 0.0) & ~seen)
        if n_expect == 0:
            if not fired.all():  # one at a time: the reading still counts for relocalising and judging
                self._keep(z, fired, ok, ok)
            return 0
        rf = np.where(seen, r, 0.0)
        nu, R, Sd, cand, ok, short = self._gate(z, rf, ok, spread, Hp)
        if len(self.cone) > 1:
            self.explained_lead[ok] = (hit - (self.mu[2] + self.m[:, 2]))[ok]
        # echoes from nearer than any mapped wall (or where the map has none): something
        # the map does not hold, if the filter knows where it is
        # the map's nearest range within the doubt: an edge counts one way, only a side
        # ray reading nearer explains a nearer echo (a cone whose nearest ray meets a
        # face's end reads the corner, whatever the face's plane would give beyond it)
        nearer = np.maximum(rf - np.where(np.isfinite(side[0]), side[0], self.rmax).min(axis=0), 0.0)
        near = z < rf - nearer - np.maximum(UNMAPPED_MIN_M, 3.0 * np.sqrt(Sd - spread * spread))
        # at grazing incidence the map's range swings with the pose: only an echo well
        # short of it says something is there
        grazing_near = (inc >= self.n.max_incidence_rad) & (z < GRAZING_SHORT * rf)
        self.unmapped = np.flatnonzero((z > 0.0) & (~seen | ((r > 0.0) & near & ((inc < self.n.max_incidence_rad) | grazing_near))))
        self._learn_noise(np.abs(nu[ok]))
        # a sonar whose echoes keep failing the gate sees something the map does not
        # hold (the floor, from a tilted body; a box left in the corridor): its rare
        # readings that pass, by coincidence, are not to be trusted either, until the
        # robot has moved on from where it saw that
        self.trust.judge(cand, ~ok, self.mu[:3])
        n_pass = int(ok.sum())
        idx = np.flatnonzero(ok & ~self.distrusted)
        self.used += len(idx)
        self.rejected += n_expect - len(idx)
        # an echo well short of the wall is the beam model's "short" reading (`_keep`)
        # (heard across a cone, a short one says nothing of being lost either: the
        # pose can be right to a centimetre while a box in the hall answers two sonars)
        n_expect, n_pass = self._keep(z, fired, cand & ~short, ok, near & ~ok & (z < rf - OCCLUDED_M) & (z < OCCLUDED_SHARE * rf))
        if n_expect < JUDGE_MIN_READINGS:
            # in the open, one or two echoes cannot say the filter is lost (nor that it
            # is not): dead reckoning holds, and what passes its gate is used
            if len(idx) == 0:
                return 0
        elif n_pass == 0 or n_pass * 2 < n_expect:
            self.lost_ticks += 1
            self.lost_for += 1
            self.agreeing = 0
            if self.lost_ticks >= LOST_TICKS and self.relocalise():
                self.lost_for = 0
                return 0
            if len(idx) == 0:
                return 0
        else:
            self.lost_ticks = 0
            self.lost_for = 0
            self.agreeing += 1
        return self._correct(z, idx, nu, Sd, Hp, R)

    def _learn_noise(self, passed_abs_m: np.ndarray) -> None:
        """The sonars' noise as they show it: a robust spread (MAD) of the residuals that
        passed the gate in the last sweeps, never below what the filter assumes and
        capped. Only passing ones: a lost filter's wild residuals must not widen its gate."""
        self._resid.extend(passed_abs_m.tolist())
        del self._resid[:-NOISE_WINDOW]
        if len(self._resid) >= 16:
            mad = 1.4826 * statistics.median(self._resid)  # a sort of 64: cheaper than numpy's
            self.sonar_sigma_m = min(max(self.n.sonar_sigma_m, mad), NOISE_CAP_M)

    def _keep(self, z: np.ndarray, fired: np.ndarray, cand: np.ndarray, passed: np.ndarray,
              occluded: np.ndarray | None = None) -> tuple[int, int]:
        """Store a tick's readings for relocalising, and return ``(expected, passed)``
        over the last 8 readings, which the filter is judged on: a whole sweep where all
        fire at once, the last cycle where they fire one at a time.

        ``occluded``: readings well short of the map's, something unmapped in front of
        the wall (a person, a box), which says nothing of the pose: not expected while
        `JUDGE_MIN_READINGS` others pass (a kidnapped robot's few pass). "Well short" is
        beyond a pose error still corrected: sliding on ice reads walls a dm nearer."""
        self._sweeps.append(Sweep(self.dead_reckoned, z.copy(), self.pose))
        self._trim_sweeps()
        occ = np.zeros(len(z), bool) if occluded is None else occluded
        self._judged.extend(zip(cand[fired].tolist(), passed[fired].tolist(), occ[fired].tolist()))
        del self._judged[:-len(z)]
        n_expect, n_pass = sum(e for e, _, _ in self._judged), sum(p for _, p, _ in self._judged)
        if n_pass >= JUDGE_MIN_READINGS:
            n_expect -= sum(o for _, _, o in self._judged)
        return n_expect, n_pass
