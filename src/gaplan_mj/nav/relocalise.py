"""Relocalisation for the sonar EKF: a grid search for the pose that best explains
the last few sweeps, each placed by the odometry's motion since it. A mixin of
`gaplan_mj.nav.localisation.SonarEKF`, which holds the sweeps, the pose and the
covariance it reads and sets."""

from __future__ import annotations

import math

import numpy as np

from . import raycast
from .raycast import cast_rays_many, cone_cast


#: Relocalisation moves the pose only on at least this many echoes in its sweeps.
RELOC_MIN_RAYS = 12
#: Coarse candidates refined when relocalising.
RELOC_SEEDS = 8
#: A range residual beyond this counts as this much (a robust, truncated square) [m].
RELOC_TRUNCATE_M = 0.10
#: Sweeps matched together when relocalising (0.1 s at 50 Hz: 40 ranges, not 8).
RELOC_SWEEPS = 5
#: A pose explains the sweeps if their residuals average this per ray [m], or this
#: many of the sonar noise sigmas the filter has learnt, if more: 3 cm is the ideal
#: sonars' allowance; noisy ones on walls a few cm off their map need more.
RELOC_GOOD_M = 0.03
RELOC_GOOD_SIGMAS = 1.5
#: An echo this much short of the map's range [m], and below this share of it, is
#: something in front of the wall, not evidence of a wrong pose (the beam model's
#: "short" reading; `SonarEKF._keep`, and the check at rest of a filter that was lost).
OCCLUDED_M = 0.5
OCCLUDED_SHARE = 0.5


class Sweep(tuple):
    """One stored tick ``(pose, z)`` (it unpacks as that pair; ``pose`` is the dead-
    reckoned one the tick was taken at, which places it) with its count of readings,
    ``n`` (the trimming runs every tick over some 40 of them, and counting each again
    was a numpy call apiece), and the ``estimate`` then (``pose`` if not given), by
    which the filter's belief is judged settled."""

    def __new__(cls, pose, z: np.ndarray, estimate=None):
        self = super().__new__(cls, (pose, z))
        self.n = int(np.isfinite(z).sum())
        self.estimate = pose if estimate is None else estimate
        return self

    def __getnewargs__(self):  # copy and pickle make it as it was made
        return (self[0], self[1], self.estimate)


class Relocalisation:
    """Needs of its host: ``pose``, ``dead_reckoned`` (the odometry's pose, which places
    the stored sweeps), ``mu``, ``P``, ``m`` (mounts), ``rmax``, ``distrusted``,
    ``relocalisations``, ``lost_ticks``, ``lost_for``, ``sonar_sigma_m``, ``_sweeps``
    (`Sweep` ticks) and ``_settled_memo`` (None at the start), ``_boxes_near``, ``cone`` (the beam's ray offsets) and ``_index``
    (the wall index, or None), which `cast_many` casts with, and ``n`` (the noise it
    assumes: ``max_incidence_rad``)."""

    @property
    def _grazing_cos(self) -> float:
        return math.cos(self.n.max_incidence_rad)

    def sweep_cost(self, poses: np.ndarray, short_weight: float = 1.0, well_short: bool = False) -> np.ndarray:
        """Truncated squared range residuals ``(C,)`` of the stored sweeps, were the robot
        now at each of ``poses (C, 3)``: each past sweep is placed by the odometry's
        motion since it (dead reckoning is right over 0.1 s even when the pose is not;
        the estimate's own motion is not: a lost filter's corrections jump it).
        Echoes nearer than the map's wall, or where it has none, cost ``short_weight``
        of their residual; with ``well_short``, only those where it has none or that are
        `OCCLUDED_M` short and below `OCCLUDED_SHARE` of its range."""
        cur = self.dead_reckoned
        c0, s0 = math.cos(cur[2]), math.sin(cur[2])
        rel = []
        for (px, py, pth), _ in self._sweeps:
            dx, dy = px - cur[0], py - cur[1]
            rel.append((c0 * dx + s0 * dy, -s0 * dx + c0 * dy, pth - cur[2]))
        rel = np.asarray(rel)  # (K, 3) past poses in the current robot frame
        Z = np.stack([z for _, z in self._sweeps])  # (K, 8)
        # only the readings there are: one transducer fires at a time, and a cone is
        # several rays, so casting the seven that did not fire would cost 8 times over
        ks, js = np.nonzero(np.isfinite(Z))  # (F,) each reading's sweep and sonar
        zf = Z[ks, js]
        cost = np.empty(len(poses))
        trunc = RELOC_TRUNCATE_M**2
        boxes = self._boxes_near(cur[0], cur[1])
        use = self.trusted().astype(float)[js]
        mx, my, ma = self.m[js, 0], self.m[js, 1], self.m[js, 2]
        rx, ry, rth = rel[ks, 0][None], rel[ks, 1][None], rel[ks, 2][None]  # (1, F) each reading's past pose
        # a search's many rays go to the compiled caster, every part of it (same floats)
        compiled = raycast.compiled_for(len(poses) * len(zf) * len(self.cone))
        for a in range(0, len(poses), 256):  # bounded memory on maps with many walls
            P = poses[a:a + 256]
            c, s = np.cos(P[:, 2])[:, None], np.sin(P[:, 2])[:, None]
            bx = P[:, 0:1] + c * rx - s * ry  # (C, F) the past robot pose of each reading
            by = P[:, 1:2] + s * rx + c * ry
            bth = P[:, 2:3] + rth
            cb, sb = np.cos(bth), np.sin(bth)
            ox = bx + cb * mx - sb * my  # (C, F)
            oy = by + sb * mx + cb * my
            r, face, hit = self.cast_many(np.column_stack([ox.ravel(), oy.ravel()]), (bth + ma).ravel(), boxes, compiled)
            r = r.reshape(ox.shape)
            zz = np.broadcast_to(zf[None], r.shape)
            seen, echo = np.isfinite(r), zz > 0.0
            rr_ = np.where(seen, r, 0.0)
            # a wall met at grazing incidence reflects the pulse away as often as not (the
            # specular miss), and the filter does not use such rays: no echo from one
            # costs nothing (eight misses by the two left sonars along s2's wall, each
            # at the truncation, once failed the true pose)
            grazing = np.abs(np.where(face == 0, np.cos(hit), np.sin(hit))).reshape(r.shape) <= self._grazing_cos
            res = np.where(seen & echo, np.minimum((zz - rr_) ** 2, trunc), np.where((seen != echo) & ~(seen & grazing), trunc, 0.0))
            if short_weight != 1.0:
                # an echo nearer than the map's wall, or where the map has none, may be
                # something the map does not hold; one from beyond a wall cannot be
                nearer = (zz < rr_ - OCCLUDED_M) & (zz < OCCLUDED_SHARE * rr_) if well_short else zz < rr_
                res = res * np.where(echo & (~seen | nearer), short_weight, 1.0)
            cost[a:a + 256] = (res * use).sum(axis=1)
        return cost

    def cast_many(self, origins_xy_m: np.ndarray, angles_rad: np.ndarray, boxes_near: np.ndarray,
                  compiled: bool | None = None):
        """First hits ``(range, face, heading of the ray across the cone that met it)``
        of many rays from near the estimate: through the
        wall index on a big map (each ray against its own buckets' boxes), else against
        ``boxes_near`` (`_boxes_near` of the estimate); by the compiled caster if
        ``compiled`` (None: by their count). The same values every way. Each ray is a
        sonar's axis: the nearest hit across its cone."""
        rmax = self.rmax
        if self._index is not None:
            index = self._index
            return cone_cast(lambda o, a: index.cast_each(o, a, rmax, compiled), origins_xy_m, angles_rad, self.cone)
        return cone_cast(lambda o, a: cast_rays_many(o, a, boxes_near, rmax, compiled), origins_xy_m, angles_rad, self.cone)

    def _newest_holding(self, n_sweeps: int) -> tuple[int, int]:
        """``(k, readings)``: the stored sweeps from ``k`` on are the fewest newest that
        hold ``n_sweeps`` sweeps' worth of readings (all of them if they hold fewer),
        and how many readings they hold."""
        need, have, k = n_sweeps * len(self.m), 0, len(self._sweeps)
        while k > 0 and have < need:
            k -= 1
            have += self._sweeps[k].n
        return k, have

    def _trim_sweeps(self) -> None:
        """Keep the stored sweeps that hold the last `RELOC_SWEEPS` sweeps' worth of
        readings (5 sweeps when all sonars fire at once; 40 ticks of one at a time)."""
        del self._sweeps[: self._newest_holding(RELOC_SWEEPS)[0]]

    def _readings_stored(self) -> int:
        return sum(sw.n for sw in self._sweeps)

    def trusted(self) -> np.ndarray:
        """``(8,)`` the sonars relocalisation matches: all but the distrusted ones (which
        see what the map does not hold: a box left in the corridor, the floor), unless
        that would leave fewer than half — a filter that distrusts most of its sonars
        is lost, not looking at obstacles."""
        keep = ~self.distrusted
        return keep if 2 * int(keep.sum()) >= len(keep) else np.ones(len(keep), bool)

    def settled_at_rest(self, n: int) -> bool:
        """Whether the newest stored ticks holding the last ``n`` sweeps' worth of readings
        were taken without the estimate moving (2 mm, 2 mrad): the robot stood and the
        filter's corrections have settled. The supervisor asks every physics step while
        the store changes only at a sensor tick, so the answer is kept until it does
        (the store is the same while its newest tick, held here, and its length are)."""
        sweeps = self._sweeps
        last = sweeps[-1] if sweeps else None
        memo = self._settled_memo
        if memo is not None and memo[0] is last and memo[1] == len(sweeps) and memo[2] == n:
            return memo[3]
        k, have = self._newest_holding(n)
        if have < n * len(self.m):
            settled = False
        else:
            p = np.array([sw.estimate for sw in sweeps[k:]])
            settled = bool(np.ptp(p[:, :2], axis=0).max() < 2e-3 and np.ptp(p[:, 2]) < 2e-3)
        self._settled_memo = (last, len(sweeps), n, settled)
        return settled

    def relocalise(self, reach_m: float = 0.6, reach_rad: float = 0.6, short_weight: float = 1.0,
                   well_short: bool = False) -> bool:
        """Search poses within ``reach`` of the estimate for the one that best explains
        the last sweeps (a 0.1 m x 0.1 rad grid, then a 0.025 one around its best few);
        move there if it is much better than where the filter is. Returns whether the
        filter now knows where it is: it moved, or where it was explains the sweeps.
        ``relocalisations`` counts the moves. With ``short_weight`` < 1, for a filter
        that was tracking when it stopped, the pose it has is confirmed if it explains
        the sweeps with echoes nearer than the map says costing only that share (a
        robot held up by something the map does not hold sees it in most of its front
        sonars), or a step of the fine grid from it is (`_confirm_where_stopped`). With
        ``well_short``, only the echoes `sweep_cost` calls well short are forgiven: for a
        filter that was lost, whose pose may be a dm off towards a wall."""
        if self._readings_stored() < RELOC_SWEEPS * len(self.m):
            return False
        here = np.array(self.pose)
        coarse = here + _grid(reach_m, reach_rad, 0.1)
        # at 0.1 m and 0.1 rad the true basin can score worse than a wrong place (its
        # residuals hit the truncation): refine the best few, then choose
        seeds = coarse[np.argsort(self.sweep_cost(coarse), kind="stable")[:RELOC_SEEDS]]
        fine = (seeds[:, None, :] + _grid(0.075, 0.075, 0.025)[None]).reshape(-1, 3)
        best = fine[int(np.argmin(self.sweep_cost(fine)))]
        c_best, c_here = self.sweep_cost(np.stack([best, here]))
        self.lost_ticks = 0
        self.agreeing = 0
        trusted = self.trusted()
        n_rays = sum(int(((z > 0) & trusted).sum()) for _, z in self._sweeps)  # nan > 0 is False
        per_ray = max(RELOC_GOOD_M, RELOC_GOOD_SIGMAS * self.sonar_sigma_m)
        good = n_rays * per_ray**2 + 4 * RELOC_TRUNCATE_M**2  # four outliers
        if short_weight != 1.0 and self._confirm_where_stopped(here, good, short_weight, well_short):
            return True
        if c_here <= good and c_best > 0.25 * c_here:
            # where the filter is already explains the sweeps (it was rejecting them for
            # its tight gate, e.g. pressed against a wall): it is not lost
            self.P[:3, :3] += np.diag([0.02**2, 0.02**2, 0.02**2])
            self.lost_for = 0
            return True
        if c_best > 0.25 * c_here or c_best > good:
            self.P[0, 0] += 0.05**2  # no better place: widen a little and keep tracking
            self.P[1, 1] += 0.05**2
            self.P[2, 2] += 0.05**2
            return False
        if n_rays < RELOC_MIN_RAYS:
            # a handful of echoes fits many places equally (an open hall, one wall in
            # range): no move on so few, keep tracking a little wider
            self.P[0, 0] += 0.05**2
            self.P[1, 1] += 0.05**2
            self.P[2, 2] += 0.05**2
            return False
        self.mu[:3] = best
        self.P[:3, :3] = np.diag([0.03**2, 0.03**2, 0.03**2])
        self.P[:3, 3:] = 0.0
        self.P[3:, :3] = 0.0
        self.relocalisations += 1
        self.lost_for = 0
        self._sweeps.clear()
        return True

    def _confirm_where_stopped(self, here: np.ndarray, good: float, short_weight: float, well_short: bool) -> bool:
        """For a filter stopped by something the map does not hold: whether the pose it
        has (or a step of the fine grid from it) explains the sweeps within ``good``
        with the nearer echoes costing ``short_weight`` (`relocalise`); if so the filter
        moves there, a little wider, and is no longer lost."""
        # where it is explains every echo but the nearer ones. The search is not asked,
        # as it would "explain" the obstacle by a wall somewhere else. A filter that was
        # lost is let off a step of the fine grid (7.5 cm, 0.075 rad): it lost itself by
        # as much (one short echo off an unmapped box, taken at 2 sigma, turned the
        # depot's estimate 0.09 rad), and only well-short echoes being forgiven, so
        # short a step cannot make an echo forgiven
        near = here[None] + _grid(0.075, 0.075, 0.025) if well_short else here[None]
        c_near = self.sweep_cost(near, short_weight, well_short)
        if not well_short and c_near[0] > good:
            # nor is one that was tracking held to its last few degrees: stopped by a
            # box in an open hall (ten echoes, the front sonars distrusted), the depot's
            # estimate 3 degrees off explained nothing at 4-5 m, and the run ended "not
            # found" where a step of the fine grid explained all
            near = here[None] + _grid(0.075, 0.075, 0.025)
            c_near = self.sweep_cost(near, short_weight, well_short)
        k = int(np.argmin(c_near))
        if c_near[k] > good:
            return False
        self.mu[:3] = near[k]
        self.P[:3, :3] += np.diag([0.02**2, 0.02**2, 0.02**2])
        self.lost_for = 0
        return True


def _grid(half_m: float, half_rad: float, step: float) -> np.ndarray:
    """``(n, 3)`` offsets ``(dx [m], dy [m], dtheta [rad])`` on a grid of ``step`` within
    the halves given (both ends in)."""
    g = np.arange(-round(half_m / step), round(half_m / step) + 1) * step
    gt = np.arange(-round(half_rad / step), round(half_rad / step) + 1) * step
    DX, DY, DT = np.meshgrid(g, g, gt, indexing="ij")
    return np.column_stack([DX.ravel(), DY.ravel(), DT.ravel()])
