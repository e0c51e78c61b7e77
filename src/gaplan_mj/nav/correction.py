"""The sonar EKF's correction step: the readings that passed their own gates are
checked together (a joint gate), the update is made, and the readings are cast again
at the pose it gives, so that an update linearised on one face of the walls cannot
turn the pose onto another. Where the linear update leaves a reading unexplained, the
iterated EKF's update (Gauss-Newton on the prior and the readings) is tried before the
reading is dropped: off a wall met obliquely the range is far from linear in the
heading. Before any of it, readings that another face within the heading's doubt
explains are left out. A mixin of `gaplan_mj.nav.localisation.SonarEKF`, which holds
the state it reads and sets."""

from __future__ import annotations

import math

import numpy as np

from .raycast import FACE_TOL_M, cone_plane_ranges, sonar_rays

#: A chi-square gate at 1 degree of freedom: 3.5 sigma.
GATE_CHI2 = 3.5**2
#: Heard across a cone, an echo short of the map's range by more than this many of its
#: own sigmas (noise, edge spread) is the beam model's "short" reading (2, not 3: README).
SHORT_SIGMAS = 2.0
#: The joint gate on a sweep's passing readings, by their count: chi-square at 99.9 %
#: (k = 0..8 degrees of freedom; 0 and 1 unused, the single gate decides).
JOINT_CHI2 = (0.0, 10.83, 13.82, 16.27, 18.47, 20.52, 22.46, 24.32, 26.12)
#: After an update, a reading must be explained at the new pose to this many of its
#: own sigmas (noise and edge spread, not the pose's uncertainty).
RECHECK_SIGMAS = 3.0
#: The heading's doubt, in its sigmas, within which another face of the walls that
#: explains a reading better makes it ambiguous (`Correction._ambiguous`) ...
AMBIGUOUS_SIGMAS = 2.0
#: ... looked for only once that doubt is wider than this [rad] (the edge spread's
#: hundredth of a radian covers less).
AMBIGUOUS_MIN_RAD = 0.01
#: The rays turned across that doubt, as shares of it, each to either side: the range
#: off a cluttered hall swings from face to face within a tenth of a radian, so the
#: doubt's ends alone miss the face met in between.
AMBIGUOUS_STEPS = (0.5, 1.0)
#: The iterated update's Gauss-Newton steps at most, and the step [m or rad] at which
#: it has converged.
ITERATIONS = 8
ITERATION_TOL = 1e-4
HALVINGS = 6
#: Sweeps in a row that agreed with the estimate before an update is iterated from it
#: (`LOST_TICKS` in a row that disagree make it lost).
LOST_TICKS_TO_ITERATE = 5
#: Where between the prior and the iterated update the ranges are cast again, as
#: shares of the way, to see that they run there without a jump.
CONTINUITY_STEPS = tuple(k / 8 for k in range(1, 8))


class Correction:
    """Needs of its host: ``mu``, ``P``, ``m`` (mounts), ``cone``, ``sonar_sigma_m``,
    ``used``, ``rejected``, ``agreeing`` and ``_cast``."""

    def _ranges_at(self, mu: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """Ranges ``(k,)`` [m] the sonars ``idx`` would read were the robot at ``mu``
        (inf: no wall within range); the same values `_expected` gives them."""
        origins, phi = sonar_rays(mu[:3], self.m[idx])
        return self._cast(origins, phi, mu[0], mu[1])[0]

    def ambiguity_rad(self) -> float:
        """How far [rad] `_ambiguous` turns a ray: `AMBIGUOUS_SIGMAS` of the heading's
        sigma, or 0 while that is within `AMBIGUOUS_MIN_RAD` (no check)."""
        wide = AMBIGUOUS_SIGMAS * math.sqrt(max(float(self.P[2, 2]), 0.0))
        return wide if wide > AMBIGUOUS_MIN_RAD else 0.0

    def _ambiguous(self, z: np.ndarray, r: np.ndarray, face: np.ndarray, hit: np.ndarray, idx: np.ndarray, wide: float,
                   turned_m: np.ndarray) -> np.ndarray:
        """``(k,) bool``: which readings ``idx`` of ``z (8,)`` another face of the walls,
        met by a ray turned by -+ each of `AMBIGUOUS_STEPS` of ``wide`` (`ambiguity_rad`;
        ``turned_m (2 * len(AMBIGUOUS_STEPS), k)`` [m], what those rays read), explains better than the face ``face`` predicted at
        ``r (8,)`` by the ray across the cone at ``hit (8,)`` [rad], and to within 3 of the
        sonar's sigmas. The face's Jacobian then
        points at one explanation of the reading while the heading's doubt holds
        another: one reading at a time in the depot's open hall, the heading's sigma at
        0.05 rad, three readings of a jagged SLAM wall 3 m off, each matching the truth
        to 3 cm, turned the estimate 0.1 rad the wrong way, and the robot drove off its
        path. The edge spread (a hundredth of a radian) cannot see an edge that far."""
        axis = self.mu[2] + self.m[idx, 2]
        fx = face[idx] == 0
        across = np.where(fx, np.cos(hit[idx]), np.sin(hit[idx]))
        plane = np.vstack([cone_plane_ranges(r[idx], across, fx, axis, self.cone, f * wide) for f in AMBIGUOUS_STEPS])
        other = ~(np.abs(turned_m - plane) <= FACE_TOL_M)  # nothing (inf) or no plane (nan), or another face
        # better, and by itself a fit (within 3 of the sonar's sigmas): an echo of
        # something unmapped, nearer than every face, is no face's
        miss = np.abs(z[idx] - turned_m)
        better = (miss < np.abs(z[idx] - r[idx])) & (miss <= 3.0 * (self.sonar_sigma_m + 0.01 * turned_m))
        return (other & better).any(axis=0)

    def _gate(self, z: np.ndarray, rf: np.ndarray, ok: np.ndarray, spread: np.ndarray, Hp: np.ndarray):
        """Each reading's own gate. ``z (8,)`` the readings, ``rf`` the map's ranges (0
        where none), ``ok`` those that may be used, ``spread`` their edge spreads [m],
        ``Hp (8, 3)`` their Jacobians. Returns the innovations ``nu``, the noise ``R``
        (sonar and spread), the innovation variances ``Sd`` (each ``(8,)``), and masks:
        the readings judged (``cand``), those that pass (``ok``), the "short" ones."""
        nu = z - rf
        sig = self.sonar_sigma_m + 0.01 * rf
        R = sig * sig + spread * spread
        # the measurement only involves the pose: H = [Hp 0], so H P H' = Hp P[:3, :3] Hp'
        HPH = ((Hp @ self.P[:3, :3]) * Hp).sum(axis=1)
        Sd = HPH + R
        # At an edge the spread lets a reading off the far side pass the gate, but the
        # face's Jacobian does not hold across the edge: the linear update would turn
        # the pose by a share of its whole doubt to explain metres of innovation (the
        # depot's front sonar, on a box the map lacks, read 1.8 m for 4.5 m and turned
        # the pose 2.4 degrees, three times in a second). Only a reading of the main
        # ray's face, by its noise alone, corrects; one the edge alone explains says
        # nothing either way (not used, not judged).
        passes = nu * nu <= GATE_CHI2 * Sd
        cand = ok & ~(passes & (nu * nu > GATE_CHI2 * (HPH + sig * sig)))
        ok = cand & passes
        # across a cone an unmapped thing anywhere in the beam answers before the wall:
        # a reading short of it is the beam model's "short" one, not the pose's error
        short = cand & (nu < -SHORT_SIGMAS * np.sqrt(R)) if len(self.cone) > 1 else np.zeros(len(z), bool)
        return nu, R, Sd, cand, ok & ~short, short

    def _correct(self, z: np.ndarray, idx: np.ndarray, nu: np.ndarray, Sd: np.ndarray, Hp: np.ndarray,
                 R: np.ndarray) -> int:
        """Update the state with the readings ``idx`` of ``z (8,)`` (innovations ``nu``,
        their own variances ``Sd``, Jacobians ``Hp (8, 3)``, noise ``R``). Returns how
        many were used."""
        for again in (True, False):
            PHt, S = self._gain_terms(idx, Hp, R)
            idx, PHt, S = self._joint_gate(idx, nu, Sd, Hp, R, PHt, S)
            if len(idx) == 0:
                return 0
            K = np.linalg.solve(S, PHt.T).T  # S is symmetric
            mu = self.mu + K @ nu[idx]
            # One reading at a time in an open hall, the heading's uncertainty grows to
            # 0.1 rad, and a reading whose ray meets another box at the truth than at the
            # estimate (a step of a jagged wall, a wall's end) passes the widened gate:
            # the linear update then turns the pose by up to 0.17 rad to "explain" it, and
            # cast again at that pose the ray reads something else, or nothing. Such
            # readings are dropped and the update made once more without them.
            r_new = self._ranges_at(mu, idx)
            fits = np.abs(z[idx] - r_new) <= RECHECK_SIGMAS * np.sqrt(R[idx])
            if fits.all():
                break
            # only from an estimate that has agreed with the sweeps for a while: one
            # lost or just searched for may be anywhere, and the nearest pose that fits
            # a reading is then no better than none (s1 kidnapped 90 degrees, half a
            # second after it agreed again: turned 0.25 rad more the wrong way)
            it = self._iterated(z, idx, R) if self.agreeing >= LOST_TICKS_TO_ITERATE else None
            if it is not None:
                mu, K, PHt = it
                break
            if not again:
                break
            self.rejected += int((~fits).sum())
            self.used -= int((~fits).sum())
            idx = idx[fits]
            if len(idx) == 0:
                return 0
        self.mu = mu
        self.mu[2] = (self.mu[2] + math.pi) % (2.0 * math.pi) - math.pi
        P = self.P - K @ PHt.T
        self.P = 0.5 * (P + P.T)
        return len(idx)

    def _iterated(self, z: np.ndarray, idx: np.ndarray, R: np.ndarray):
        """The iterated EKF's update with the readings ``idx`` of ``z`` (noise ``R``,
        edge spread included), for when the linear update leaves one of them
        unexplained: Gauss-Newton on the prior and those readings from the prior,
        relinearised at each iterate, each step halved until it lowers that cost (the
        first step is the linear update). A range is far from linear in the heading
        off a wall met obliquely: 3.5 m out at 15 degrees, the heading 0.08 rad in
        doubt (linorobot lab, first fixed pair), the linear step turned the pose 0.15
        rad for a 0.065 rad error, the recheck refused every such reading, and the
        estimate drifted 0.4 m off. Returns ``(mu, K, P H')`` where it converges to a
        pose that explains every reading by the sonars' noise alone (`RECHECK_SIGMAS`),
        on the faces they were predicted off and with ranges that run there from the
        prior without a jump, within the joint gate of the prior; else None (the
        readings are dropped, as without it)."""
        mu0, P = self.mu, self.P
        zk, Rk = z[idx], R[idx]
        r0, face0, Hp0, _ = self.expected(mu0)
        r0, face0 = r0[idx], face0[idx]
        if not np.all(np.isfinite(r0)):
            return None

        def at(mu):
            r, face, Hp, _ = self.expected(mu)
            r, face = r[idx], face[idx]
            if not np.all(np.isfinite(r)) or np.any(face != face0):
                return None
            d = mu - mu0
            return float(d @ np.linalg.solve(P, d) + np.sum((zk - r) ** 2 / Rk)), r, Hp

        # at the prior the cost is the readings' alone (no step from it)
        mu, cur = mu0, (float(np.sum((zk - r0) ** 2 / Rk)), r0, Hp0)
        for _ in range(ITERATIONS):
            cost, r, Hp = cur
            PHt, S = self._gain_terms(idx, Hp, R)
            K = np.linalg.solve(S, PHt.T).T
            step = mu0 + K @ (zk - r - Hp[idx] @ (mu0[:3] - mu[:3])) - mu
            for _ in range(HALVINGS):
                nxt = at(mu + step)
                if nxt is not None and nxt[0] < cost:
                    break
                step = 0.5 * step
            else:
                break
            mu, cur = mu + step, nxt
            if np.abs(step[:3]).max() < ITERATION_TOL:
                break
        _, r, Hp = cur
        d = (mu - mu0)[:3]
        # explained by the sonars' noise alone, as a reading that corrects must be
        # (`_gate`): an edge's spread would let the update "explain" metres
        sig = self.sonar_sigma_m + 0.01 * r0
        if mu is mu0 or not np.all(np.abs(zk - r) <= RECHECK_SIGMAS * sig) or float(d @ np.linalg.solve(P[:3, :3], d)) > JOINT_CHI2[3]:
            return None
        # the ranges must run continuously from the prior to there: across a cone, a
        # hair's turn can bring its edge ray past a gap onto a nearer box, which then
        # "explains" an echo of something the map lacks (the depot's clutter: 58 cm
        # short, "explained" by 0.02 rad); a jagged SLAM wall's steps are small
        path = [r0] + [self._ranges_at(mu0 + f * (mu - mu0), idx) for f in CONTINUITY_STEPS] + [r]
        if np.any(np.abs(np.diff(np.array(path), axis=0)) > RECHECK_SIGMAS * sig):
            return None
        PHt, S = self._gain_terms(idx, Hp, R)
        return mu, np.linalg.solve(S, PHt.T).T, PHt

    def _joint_gate(self, idx, nu, Sd, Hp, R, PHt, S):
        """The readings ``idx`` that passed their own gates and also agree together,
        with the update's ``P H'`` and ``S`` for them."""
        # Each reading passed its own gate, but together they must agree too: a few
        # echoes off walls other than the ones expected (a filter widened by a failed
        # relocalisation, sonars on one wall) can each pass and jointly drag the pose
        # 10 cm and 0.2 rad off in one sweep. While their joint NIS is out, the reading
        # furthest out on its own is dropped (not the sweep: the rest may be right).
        # Two that disagree leave nothing to trust.
        while len(idx) >= 2 and float(nu[idx] @ np.linalg.solve(S, nu[idx])) > JOINT_CHI2[min(len(idx), len(JOINT_CHI2) - 1)]:
            drop = np.arange(len(idx)) if len(idx) == 2 else [int(np.argmax(nu[idx] ** 2 / Sd[idx]))]
            idx = np.delete(idx, drop)
            self.rejected += len(drop)
            self.used -= len(drop)
            if len(idx) == 0:
                break
            PHt, S = self._gain_terms(idx, Hp, R)
        return idx, PHt, S

    def _gain_terms(self, idx: np.ndarray, Hp: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``P H'`` ``(5, k)`` and the innovation covariance ``S`` ``(k, k)`` of the readings ``idx``."""
        Hk = Hp[idx]
        PHt = self.P[:, :3] @ Hk.T
        return PHt, Hk @ PHt[:3] + np.diag(R[idx])

    def wheels_against_gyro(self, dl_m: float, dr_m: float, dth_gyro_rad: float) -> bool:
        """With the gyro as the heading, the wheels' own turn ``(kr dr - kl dl) / b``
        over the same interval is a measurement of what the gyro turned: the wheel
        scales' difference is learnt from it (as the encoder heading learns it from the
        sonars) while the heading itself follows the gyro, which no slip, shove or wrong
        radius fools. Gated: where the wheels turned otherwise than the body (a slide, a
        shove) nothing is learnt, and their travel is not trusted either: the position's
        variance grows by the slide the disagreement implies, so that the sonars may
        correct it (on ice the filter otherwise held a 20 cm error at rest with every
        reading gated out). Travel ``dl_m, dr_m`` as the encoders read it [m]. Returns
        whether the update was made."""
        if dl_m == 0.0 and dr_m == 0.0:
            return False
        b, kl, kr = self.b, float(self.mu[3]), float(self.mu[4])
        H = np.zeros(5)
        H[3], H[4] = -dl_m / b, dr_m / b
        q = self.n.wheel_sigma2_m
        R = self.n.gyro_sigma_rad**2 + q * (abs(dl_m) * kl * kl + abs(dr_m) * kr * kr) / (b * b)
        nu = dth_gyro_rad - (kr * dr_m - kl * dl_m) / b
        PH = self.P @ H
        S = float(H @ PH) + R
        if nu * nu > GATE_CHI2 * S:
            slide2 = (nu * b) ** 2
            self.P[0, 0] += slide2
            self.P[1, 1] += slide2
            return False
        K = PH / S
        self.mu = self.mu + K * nu
        P = self.P - np.outer(K, PH)
        self.P = 0.5 * (P + P.T)
        return True
