"""The sonar EKF: ray casting by hand, its Jacobian by finite differences, learning a
wrong wheel radius, and finding itself again after a kidnap."""

import math

import numpy as np
import pytest

from gaplan_mj.nav.control import TRACK_M
from gaplan_mj.nav.localisation import SonarEKF, cast_rays
from gaplan_mj.nav.relocalise import Sweep

# a 4 m x 2 m room with 0.1 m thick walls, and a pillar
ROOM = np.array([
    [-0.1, -0.1, 4.1, 0.0], [-0.1, 2.0, 4.1, 2.1], [-0.1, 0.0, 0.0, 2.0], [4.0, 0.0, 4.1, 2.0],
    [2.0, 1.4, 2.2, 2.0],
])
MOUNTS = np.array([[0.07, 0.10, math.pi / 2], [0.125, 0.075, math.radians(41)], [0.144, 0.03, math.radians(15)],
                   [0.144, -0.03, math.radians(-15)], [0.12, -0.075, math.radians(-41)], [0.07, -0.10, -math.pi / 2],
                   [-0.146, -0.058, math.radians(-145)], [-0.146, 0.058, math.radians(145)]])


def sweep(pose, walls=ROOM, rmax=5.0):
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    o = np.column_stack([x + c * MOUNTS[:, 0] - s * MOUNTS[:, 1], y + s * MOUNTS[:, 0] + c * MOUNTS[:, 1]])
    r, _ = cast_rays(o, th + MOUNTS[:, 2], walls, rmax)
    return np.where(np.isfinite(r), r, -1.0)


def test_rays_by_hand():
    o = np.array([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [3.0, 1.0]])
    a = np.array([0.0, math.pi / 2, math.pi, math.radians(30), -math.pi / 2, math.pi / 2])
    r, face = cast_rays(o, a, ROOM, 5.0)
    # east wall at x = 4, north at y = 2, west at x = 0; at 30 deg the pillar's west face
    # x = 2 (met at y = 1.577, inside its 1.4..2.0); south at y = 0; from (3, 1) straight
    # up: the north wall (the pillar is at x 2..2.2)
    assert r == pytest.approx([3.0, 1.0, 1.0, 1.0 / math.cos(math.radians(30)), 1.0, 1.0])
    assert face.tolist() == [0, 1, 0, 0, 1, 1]
    r, face = cast_rays(np.array([[2.1, 1.0]]), np.array([math.pi / 2]), ROOM, 5.0)
    assert r[0] == pytest.approx(0.4) and face[0] == 1  # the pillar's underside
    r, face = cast_rays(np.array([[1.0, 1.0]]), np.array([0.0]), ROOM, 2.5)
    assert r[0] == math.inf and face[0] == -1  # beyond range: no echo


def test_jacobian_matches_finite_differences():
    ekf = SonarEKF((1.3, 0.8, 0.4), MOUNTS, ROOM, TRACK_M)
    r, face, H, inc = ekf.expected()
    h = 1e-6
    for j in range(3):
        mu = ekf.mu.copy()
        mu[j] += h
        rp = ekf.expected(mu)[0]
        mu[j] -= 2 * h
        rm = ekf.expected(mu)[0]
        ok = np.isfinite(r) & np.isfinite(rp) & np.isfinite(rm)
        assert ok.sum() >= 6
        assert H[ok, j] == pytest.approx((rp - rm)[ok] / (2 * h), rel=1e-5, abs=1e-6)


def drive(ekf, true_pose, left_scale, steps, v=0.3, w=0.0, dt=0.02):
    """Drive the truth with a left wheel ``left_scale`` larger than the filter assumes."""
    x, y, th = true_pose
    for _ in range(steps):
        dr = (v + 0.5 * w * TRACK_M) * dt
        dl = (v - 0.5 * w * TRACK_M) * dt
        # the encoders report the nominal radius: the true left travel is larger
        tl = dl * left_scale
        ds, dth = 0.5 * (tl + dr), (dr - tl) / TRACK_M
        x, y, th = x + ds * math.cos(th + 0.5 * dth), y + ds * math.sin(th + 0.5 * dth), th + dth
        ekf.predict(dl, dr)
        ekf.update(sweep((x, y, th)))
    return x, y, th


def test_learns_a_wrong_wheel_radius_and_keeps_the_pose():
    ekf = SonarEKF((0.5, 1.0, 0.0), MOUNTS, ROOM, TRACK_M)
    truth = drive(ekf, (0.5, 1.0, 0.0), 1.05, 150, v=0.2, w=0.1)  # 6 m of arcs and turning
    truth = drive(ekf, truth, 1.05, 100, v=0.2, w=-0.25)
    assert ekf.scales[0] == pytest.approx(1.05, abs=0.01)
    assert ekf.scales[1] == pytest.approx(1.0, abs=0.01)
    assert math.hypot(ekf.pose[0] - truth[0], ekf.pose[1] - truth[1]) < 0.02
    # dead reckoning alone, with the same encoder readings, is off by decimetres
    dr = SonarEKF((0.5, 1.0, 0.0), MOUNTS, np.zeros((0, 4)), TRACK_M)
    t2 = drive(dr, (0.5, 1.0, 0.0), 1.05, 150, v=0.2, w=0.1)
    t2 = drive(dr, t2, 1.05, 100, v=0.2, w=-0.25)
    assert math.hypot(dr.pose[0] - t2[0], dr.pose[1] - t2[1]) > 0.1


def test_finds_itself_after_a_kidnap():
    truth = (1.2, 0.9, 0.3)
    ekf = SonarEKF((truth[0] + 0.35, truth[1] - 0.25, truth[2] + 0.3), MOUNTS, ROOM, TRACK_M)
    for _ in range(12):  # standing still: every sweep disagrees with where it thinks it is
        ekf.predict(0.0, 0.0)
        ekf.update(sweep(truth))
    assert ekf.relocalisations >= 1
    assert ekf.pose[0] == pytest.approx(truth[0], abs=0.03)
    assert ekf.pose[1] == pytest.approx(truth[1], abs=0.03)
    assert ekf.pose[2] == pytest.approx(truth[2], abs=0.03)


def test_outliers_are_gated():
    truth = (1.2, 0.9, 0.3)
    ekf = SonarEKF(truth, MOUNTS, ROOM, TRACK_M)
    z = sweep(truth)
    z[2] = 0.3  # something unmapped in front of one sonar
    ekf.predict(0.0, 0.0)
    used = ekf.update(z)
    assert used <= 7 and ekf.rejected >= 1
    assert math.hypot(ekf.pose[0] - truth[0], ekf.pose[1] - truth[1]) < 0.005


def test_wide_search_at_rest_finds_any_heading():
    truth = (1.2, 0.9, 0.3)
    ekf = SonarEKF((truth[0] - 0.6, truth[1] + 0.4, truth[2] - 2.1), MOUNTS, ROOM, TRACK_M)
    for _ in range(5):
        ekf.predict(0.0, 0.0)
        ekf._sweeps.append(Sweep(ekf.pose, sweep(truth)))
    assert ekf.settled_at_rest(5)
    assert ekf.relocalise(1.0, math.pi)
    assert np.allclose(ekf.pose, truth, atol=0.03)


def test_echoes_nearer_than_the_map_are_reported_unmapped():
    truth = (1.2, 0.9, 0.3)
    ekf = SonarEKF(truth, MOUNTS, ROOM, TRACK_M)
    z = sweep(truth)
    z[2] = 0.3  # a box 0.3 m in front of sonar 2; the map's wall is metres away
    z[5] -= 0.05  # 5 cm short: within what noise and the map's cells explain
    ekf.predict(0.0, 0.0)
    ekf.update(z)
    assert ekf.unmapped.tolist() == [2]


def test_an_echo_short_of_a_face_s_end_is_unmapped_though_the_plane_beyond_is_nearer():
    """Sonar 2's 30 deg cone, from (1, 0.9) heading 0, meets the pillar's west face just
    above its corner (2, 1.4), 0.99 m off; the face's plane, were it the whole wall,
    would be 0.86 m off across the cone, so the edge's spread is 0.14 m, and counted
    both ways (3 sigma of it) a reading 0.25 m short would pass for the map's. But the
    rays turned either side still read the corner: nothing the map holds is nearer, and
    the reading is something the map does not hold (TB3's world, a person 0.8 m off
    read so beside a pillar, was seen moving 0.3 s late, too late to stop short of).
    5 cm short is still the map's."""
    from gaplan_mj.nav.raycast import cone_offsets

    cone = cone_offsets(math.radians(15.0))
    i, pose = 2, (1.0, 0.9, 0.0)
    probe = SonarEKF(pose, MOUNTS, ROOM, TRACK_M, cone_rad=cone)
    r, _, _, inc, side, _, _ = probe._expected(None, sides=True)
    assert r[i] == pytest.approx(0.86 / math.cos(math.radians(30.0)), abs=0.01)  # the 30 deg ray, 3 cm above the corner
    assert probe.edge_spread(r, inc, side)[i] == pytest.approx(0.138, abs=0.005)
    assert r[i] - side[0][:, i].min() < 0.01
    for short_m, unmapped in ((0.25, True), (0.05, False)):
        ekf = SonarEKF(pose, MOUNTS, ROOM, TRACK_M, cone_rad=cone)
        z = np.full(8, np.nan)
        z[i] = r[i] - short_m
        ekf.predict(0.0, 0.0)
        ekf.update(z)
        assert (i in ekf.unmapped.tolist()) == unmapped


def test_at_rest_a_box_in_front_of_the_sonars_does_not_lose_the_robot():
    # held up by a box the map does not hold, four front sonars read 0.25 m: the pose
    # the filter has explains everything else, and the wide check at rest must say so
    truth = (1.2, 0.9, 0.3)
    ekf = SonarEKF(truth, MOUNTS, ROOM, TRACK_M)
    z = sweep(truth)
    z[1:5] = 0.25
    for _ in range(5):
        ekf._sweeps.append(Sweep(ekf.pose, z.copy()))
    assert not ekf.relocalise(1.0, math.pi)  # every echo costs alike: nowhere explains them
    assert ekf.relocalise(1.0, math.pi, short_weight=0.1)
    assert np.allclose(ekf.pose, truth, atol=1e-12)  # confirmed where it was, not moved


def test_readings_that_pass_one_by_one_but_disagree_together_are_not_used():
    """Across the 2 m room the left and right sonars (at +-90 deg) both read 0.15 m
    further than expected. The filter, widened to 0.1 m across, lets each through on
    its own, but together they say the room is 0.3 m wider than it is: only a turn
    of 0.5 rad (10 sigma) explains both. Their joint NIS is far beyond chi-square(2) at
    99.9 %, and the sweep is not used. The same two readings saying the robot is 0.15 m
    further right are used."""
    pose = (2.0, 1.0, 0.0)
    ekf = SonarEKF(pose, MOUNTS, ROOM, TRACK_M, pose_sigma0=(0.1, 0.1, 0.05))
    good = sweep(pose)
    z = np.full(8, -1.0)
    z[0], z[5] = good[0] + 0.15, good[5] + 0.15
    r, _, H, _ = ekf.expected()
    sd = ((H @ ekf.P[:3, :3]) * H).sum(axis=1) + (ekf.sonar_sigma_m + 0.01 * r) ** 2
    assert np.all(0.15**2 <= 3.5**2 * sd[[0, 5]])  # each alone is inside its gate
    assert ekf.update(z) == 0
    assert ekf.pose == pytest.approx(pose)
    z[5] = good[5] - 0.15
    assert ekf.update(z) == 2
    assert ekf.pose[1] < pose[1] - 0.1


def test_of_three_readings_the_one_that_disagrees_is_dropped():
    """The two front sonars (+-15 deg) see the east wall, the left one the north wall;
    the front-left reads 0.3 m short. Alone it passes its gate, but with the others it
    asks for a 0.3 rad turn (6 sigma): it is dropped, the two that agree are used, and
    the pose stays."""
    pose = (2.0, 1.0, 0.0)
    ekf = SonarEKF(pose, MOUNTS, ROOM, TRACK_M, pose_sigma0=(0.1, 0.1, 0.05))
    good = sweep(pose)
    z = np.full(8, -1.0)
    z[0], z[2], z[3] = good[0], good[2] - 0.3, good[3]
    assert ekf.update(z) == 2
    assert ekf.rejected == 1
    assert np.hypot(ekf.pose[0] - pose[0], ekf.pose[1] - pose[1]) < 0.01 and abs(ekf.pose[2]) < 0.01


def test_one_or_two_echoes_do_not_make_the_filter_lost():
    """In the open, a sweep with two echoes the map explains cannot say the filter is
    lost: ten such sweeps failing their gates leave it tracking, with no relocalisation
    (a move on so few echoes is a guess). Four failing echoes count as lost, as before."""
    pose = (2.0, 1.0, 0.0)
    few = SonarEKF(pose, MOUNTS, ROOM, TRACK_M)
    good = sweep(pose)
    z = np.full(8, -1.0)
    z[0], z[5] = good[0] + 0.5, good[5] + 0.5  # both far outside their gates
    for _ in range(10):
        assert few.update(z) == 0
    assert few.lost_ticks == 0 and few.lost_for == 0 and few.relocalisations == 0
    assert few.pose == pytest.approx(pose)
    many = SonarEKF(pose, MOUNTS, ROOM, TRACK_M)
    z4 = np.full(8, -1.0)
    for i in (0, 2, 3, 5):
        z4[i] = good[i] + 0.5
    many.update(z4)
    assert many.lost_ticks == 1 and many.lost_for == 1


def test_a_person_in_front_of_the_walls_does_not_make_the_filter_lost():
    """Where the filter knows the pose, five sonars reading 0.4 of their walls' range
    (short by more than `OCCLUDED_M` and below `OCCLUDED_SHARE`) see something in front
    of them, a person or a box: the beam model's short readings, no evidence against the
    pose while the other three agree with the map. Ten such sweeps leave it tracking.
    The same five reading 0.5 m long (through where the walls should be) make it lost
    at once; and 0.2 m short, as a robot slid 0.2 m towards the walls reads them, too."""
    from gaplan_mj.nav.localisation import OCCLUDED_M, OCCLUDED_SHARE

    pose = (2.0, 1.0, 0.0)
    good = sweep(pose)
    five = [1, 2, 3, 4, 6]
    assert np.all(good[five] * (1 - 0.4) > OCCLUDED_M) and 0.4 < OCCLUDED_SHARE
    for name, z5, lost in (("person", 0.4 * good[five], False), ("long", good[five] + 0.5, True), ("slid", good[five] - 0.2, True)):
        ekf = SonarEKF(pose, MOUNTS, ROOM, TRACK_M)
        z = good.copy()
        z[five] = z5
        ekf.update(z)
        assert (ekf.lost_for > 0) == lost, name
        for _ in range(9):
            ekf.update(z)
        if not lost:
            assert ekf.lost_for == 0 and ekf.relocalisations == 0
            assert ekf.pose == pytest.approx(pose, abs=1e-3)


def test_at_rest_a_lost_filter_forgives_a_box_but_not_walls_a_dm_nearer():
    """A filter that was lost when the robot stopped forgives, where it believes it is,
    only echoes well short of the map's walls (a box 0.25 m ahead where the walls are
    metres away: what the depot's clutter did to it), not front sonars reading the
    walls 12 cm short (a robot that slid towards them, whose belief is a dm off): those
    go to the search, which finds no pose that explains them."""
    truth = (1.2, 0.9, 0.3)
    for front, tracking_ok, lost_ok in ((0.25, True, True), (-0.12, True, False)):
        made = []
        for well_short in (False, True):
            ekf = SonarEKF(truth, MOUNTS, ROOM, TRACK_M)
            z = sweep(truth)
            z[1:5] = front if front > 0 else z[1:5] + front
            for _ in range(5):
                ekf._sweeps.append(Sweep(ekf.pose, z.copy()))
            ekf.lost_for = 50
            made.append(ekf.relocalise(1.0, math.pi, short_weight=0.1, well_short=well_short))
            assert ekf.pose == pytest.approx(truth) and ekf.relocalisations == 0
            assert ekf.lost_for == (0 if made[-1] else 50)  # confirmed: no longer lost
        assert made == [tracking_ok, lost_ok]


def test_at_rest_a_lost_filter_is_let_off_a_step_of_the_fine_grid():
    """A filter lost by (2.5 cm, -2.5 cm, 0.05 rad), at rest, with a box the map does
    not hold 0.3 m before its front sonars (where the walls are metres off): where it
    believes it is explains nothing, and the search, charging the box's ten echoes in
    full, finds no pose that explains the sweeps. A step of the fine grid away, the
    box forgiven, the truth does: the filter moves there and is no longer lost."""
    truth = (1.2, 0.9, 0.3)
    est = (truth[0] + 0.025, truth[1] - 0.025, truth[2] + 0.05)
    z = sweep(truth)
    z[2:4] = 0.3
    ekf = SonarEKF(est, MOUNTS, ROOM, TRACK_M)
    for _ in range(5):
        ekf._sweeps.append(Sweep(ekf.pose, z.copy()))
    ekf.lost_for = 50
    assert ekf.relocalise(1.0, math.pi, short_weight=0.1, well_short=True) is True
    assert ekf.pose == pytest.approx(truth, abs=1e-9) and ekf.lost_for == 0
    # the same sweeps, the box charged in full everywhere: no pose explains them
    ekf = SonarEKF(est, MOUNTS, ROOM, TRACK_M)
    for _ in range(5):
        ekf._sweeps.append(Sweep(ekf.pose, z.copy()))
    ekf.lost_for = 50
    assert ekf.relocalise(1.0, math.pi) is False and ekf.pose == pytest.approx(est)


def test_at_rest_the_allowance_grows_with_the_noise_the_sonars_show():
    """Five sweeps at the true pose with 6 cm of range noise (noisy sonars on walls a
    few cm off their map): their residuals average more than 3 cm a ray, so a filter
    that has learnt 2 cm of noise cannot vouch for the pose, and one that has learnt
    4 cm (1.5 sigma, 6 cm a ray) can. Neither moves it."""
    from gaplan_mj.nav.relocalise import RELOC_GOOD_M, RELOC_GOOD_SIGMAS

    truth = (1.2, 0.9, 0.3)
    assert RELOC_GOOD_SIGMAS * 0.02 <= RELOC_GOOD_M < RELOC_GOOD_SIGMAS * 0.04
    for learnt, found in ((0.02, False), (0.04, True)):
        rng = np.random.default_rng(0)
        ekf = SonarEKF(truth, MOUNTS, ROOM, TRACK_M)
        for _ in range(5):
            z = sweep(truth)
            ekf._sweeps.append(Sweep(ekf.pose, np.where(z > 0, z + rng.normal(0.0, 0.06, 8), z)))
        ekf.sonar_sigma_m = learnt
        assert ekf.relocalise(1.0, math.pi) is found
        assert ekf.pose == pytest.approx(truth) and ekf.relocalisations == 0


def test_a_search_at_rest_that_sets_the_pose_a_grid_step_off_is_counted_for_the_slip_monitor():
    """A filter lost as in the test above, in the robot's estimator: the search at rest
    sets the pose (5 cm, 2.5 cm, 0.05 rad) from where it was without counting a
    relocalisation (it confirmed a pose a step of its grid off). No wheel turned, so
    the estimator counts the search, and the slip monitor, given its resets
    (relocalisations plus searches), drops the window across it; given relocalisations alone it called the
    jump a slip (the depot with map error and the cone, sensor seed 9)."""
    from gaplan_mj.nav.estimator import PoseEstimator
    from gaplan_mj.nav.monitors import SLIP_WINDOW, SlipMonitor

    truth = (1.2, 0.9, 0.3)
    est0 = (truth[0] - 0.05, truth[1] - 0.025, truth[2] + 0.05)
    z = sweep(truth)
    z[2:4] = 0.3
    est = PoseEstimator(est0, "sonar", "odometry", "encoders", MOUNTS, ROOM, 5.0)
    for _ in range(5):
        est.ekf._sweeps.append(Sweep(est.ekf.pose, z.copy()))
    est.ekf.lost_for = 50
    assert est.searches == 0
    assert est.relocalise_wide(was_tracking=False) == (True, False)  # found, not "moved"
    assert est.pose == pytest.approx(truth, abs=1e-9)
    assert est.relocalisations == 0 and est.searches == 1 and est.resets == 1
    jumped_m = (truth[0] - est0[0]) * math.cos(est0[2]) + (truth[1] - est0[1]) * math.sin(est0[2])
    assert abs(jumped_m) > 0.25 * 0.08  # a "slip" by the monitor's rule, had it been motion
    for resets, slip in ((est.resets, False), (est.relocalisations, True)):
        m = SlipMonitor()
        for k in range(SLIP_WINDOW - 1):  # standing, the wheels still, before the search
            assert m.check(0.02 * k, est0, (0.0, 0.0), (1.0, 1.0), True, 0) is None
        ev = m.check(0.02 * SLIP_WINDOW, est.pose, (0.0, 0.0), (1.0, 1.0), True, resets)
        assert (ev is not None) == slip


def test_relocalisation_does_not_move_on_a_handful_of_echoes():
    """In a hall with one short wall ahead, only one sonar has an echo. Five sweeps of
    it (5 rays, under RELOC_MIN_RAYS) fit a whole family of poses as well as the truth
    0.3 m ahead: with the guard the filter stays put, a little wider; without it, it
    would jump to one of them."""
    from gaplan_mj.nav import relocalise as loc

    wall = np.array([[4.0, 1.0, 4.1, 1.6]])
    est, truth = (2.0, 1.0, 0.0), (2.3, 1.0, 0.0)
    z = sweep(truth, walls=wall)
    assert int((z > 0).sum()) == 1
    assert loc.RELOC_SWEEPS * 1 < loc.RELOC_MIN_RAYS

    def filter_with_sweeps():
        ekf = SonarEKF(est, MOUNTS, wall, TRACK_M)
        ekf._sweeps = [Sweep(est, z.copy()) for _ in range(loc.RELOC_SWEEPS)]
        return ekf

    ekf = filter_with_sweeps()
    p_before = ekf.P[0, 0]
    assert ekf.relocalise() is False
    assert ekf.pose == pytest.approx(est) and ekf.relocalisations == 0 and ekf.P[0, 0] > p_before
    keep = loc.RELOC_MIN_RAYS
    try:
        loc.RELOC_MIN_RAYS = 0
        moved = filter_with_sweeps()
        assert moved.relocalise() is True and moved.relocalisations == 1
    finally:
        loc.RELOC_MIN_RAYS = keep


def test_the_stored_sweeps_are_placed_by_the_odometry_not_by_the_estimates_jumps():
    """A robot standing at the truth while its filter, lost, jumps about (0.2 m and 0.2
    rad between sweeps, as wrong corrections moved s3's kidnapped estimate 0.39 m at
    rest): the sweeps stand where the odometry says they were taken, all at one place,
    so at the truth they cost nothing; placed by the estimate's jumps they would be
    strewn over half a metre. The odometry's pose is integrated by hand: 0.1 m
    straight on, then a turn in place of 0.02 m of wheel travel either way."""
    truth = (1.2, 0.9, 0.3)
    ekf = SonarEKF(truth, MOUNTS, ROOM, TRACK_M)
    z = sweep(truth)
    for k, jump in enumerate([(0.2, 0.0, 0.2), (-0.2, 0.2, -0.2), (0.1, -0.2, 0.2), (0.0, 0.1, -0.1)]):
        ekf.predict(0.0, 0.0)
        ekf.mu[:3] += jump
        ekf.update(z)
    assert len(ekf._sweeps) == 4 and ekf.sweep_cost(np.array([truth]))[0] == 0.0
    assert ekf.dead_reckoned == pytest.approx(truth, abs=1e-15)
    assert not ekf.settled_at_rest(4)  # the robot stood, but the belief did not
    ekf.predict(0.1, 0.1)
    assert ekf.dead_reckoned == pytest.approx((1.2 + 0.1 * math.cos(0.3), 0.9 + 0.1 * math.sin(0.3), 0.3), abs=1e-12)
    ekf.predict(-0.01, 0.01)
    assert ekf.dead_reckoned[2] == pytest.approx(0.3 + 0.02 / TRACK_M, abs=1e-12)


def test_a_miss_where_the_map_is_met_at_grazing_incidence_costs_nothing():
    """A wall along y = 1 m: the sonar 15 degrees off the heading meets it at 75 degrees
    of incidence, 3.75 m off, the one at 41 degrees at 49. A smooth face met so obliquely
    reflects the pulse away (the specular miss), and the filter uses no such ray: five
    sweeps with the first missing cost nothing at the true pose; with the second missing
    instead, each miss costs the truncation (0.1 m, squared)."""
    from gaplan_mj.nav.relocalise import RELOC_TRUNCATE_M

    wall = np.array([[-5.0, 1.0, 10.0, 1.1]])
    truth = (0.0, 0.0, 0.0)
    ekf = SonarEKF(truth, MOUNTS, wall, TRACK_M)
    _, _, _, inc = ekf.expected()
    assert math.degrees(inc[2]) == pytest.approx(75.0) and math.degrees(inc[1]) == pytest.approx(49.0)
    assert ekf.n.max_incidence_rad < inc[2] and inc[1] < ekf.n.max_incidence_rad
    for miss, cost in ((2, 0.0), (1, 5 * RELOC_TRUNCATE_M**2)):
        z = sweep(truth, walls=wall)
        assert z[1] > 0 and z[2] == pytest.approx(0.97 / math.sin(math.radians(15.0)), abs=0.01)
        z[miss] = -1.0
        ekf._sweeps = [Sweep(truth, z.copy()) for _ in range(5)]
        assert ekf.sweep_cost(np.array([truth]))[0] == pytest.approx(cost, abs=1e-12)


def _depot_walls():
    from conftest import SCENARIOS
    from gaplan_mj.config import load_scenario
    from gaplan_mj.planner.problem import build_problem
    from gaplan_mj.sim.scene import merge_rectangles

    pb = build_problem(load_scenario(SCENARIOS / "depot_30m.yaml"))
    g, lo = pb.grid, np.asarray(pb.grid.origin_xy_m)
    r, h = merge_rectangles(g.blocked), g.resolution_m
    walls = np.column_stack([lo[0] + r[:, 0] * h, lo[1] + r[:, 1] * h, lo[0] + r[:, 2] * h, lo[1] + r[:, 3] * h])
    return walls, pb


def test_wall_index_casts_what_every_box_gives():
    """The bucketed caster against the depot's 1,322 boxes: ranges and faces equal to
    the all-boxes slab method for random rays, axis-parallel ones, rays from inside a
    box and rays along a shared seam, one sweep at a time and in bulk."""
    from gaplan_mj.nav.raycast import WallIndex

    walls, pb = _depot_walls()
    index = WallIndex(walls)
    rng = np.random.default_rng(11)
    free = np.argwhere(pb.cspace.free_cells)
    c = free[rng.integers(len(free), size=4000)]
    lo, h = np.asarray(pb.grid.origin_xy_m), pb.grid.resolution_m
    org = lo + (c[:, ::-1] + 0.5) * h + rng.uniform(-0.3, 0.3, (4000, 2))
    ang = rng.uniform(-math.pi, math.pi, 4000)
    ang[:40], ang[40:80], ang[80:120] = 0.0, math.pi / 2, -math.pi
    org[120:140] = walls[:20, :2] + 0.01  # inside a box: range 0
    org[140:160, 1] = walls[20:40, 1]  # along a box's bottom face
    ref_r, ref_f = cast_rays(org, ang, walls, 5.0)
    r, f = index.cast_each(org, ang, 5.0)
    assert np.array_equal(r, ref_r) and np.array_equal(f, ref_f)
    assert np.isfinite(ref_r).mean() > 0.3 and (ref_r == 0).sum() >= 20  # hits, misses and starts inside
    for k in range(0, 400, 8):  # sweep by sweep, as the filter casts
        r, f = index.cast(org[k : k + 8], ang[k : k + 8], 5.0)
        assert np.array_equal(r, ref_r[k : k + 8]) and np.array_equal(f, ref_f[k : k + 8])


def test_the_compiled_casts_are_numpys_bit_for_bit():
    """A relocalisation's tens of thousands of rays go to the compiled kernels
    (`raycast_jit`): through the wall index and against every box, the ranges are the
    very floats numpy's slab method gives (signed zeros included) and the faces its
    faces — for rays from the grid's own points, axis-parallel ones, rays from inside a
    box and along a shared seam."""
    from gaplan_mj.nav import raycast

    walls, pb = _depot_walls()
    index = raycast.WallIndex(walls)
    rng = np.random.default_rng(12)
    n = raycast.COMPILED_MIN_RAYS + 500
    free = np.argwhere(pb.cspace.free_cells)
    c = free[rng.integers(len(free), size=n)]
    lo, h = np.asarray(pb.grid.origin_xy_m), pb.grid.resolution_m
    org = lo + (c[:, ::-1] + 0.5) * h + rng.uniform(-0.3, 0.3, (n, 2))
    org[:2000] = np.round(org[:2000] / h) * h  # on the map's grid: edges and corners
    ang = rng.uniform(-math.pi, math.pi, n)
    ang[:600] = rng.integers(-4, 5, 600) * (math.pi / 2)
    org[2000:2020] = walls[:20, :2] + 0.01
    org[2020:2040, 1] = walls[20:40, 1]
    ref = [cast_rays(org[a : a + 2000], ang[a : a + 2000], walls, 5.0) for a in range(0, n, 2000)]
    ref_r, ref_f = np.concatenate([r for r, _ in ref]), np.concatenate([f for _, f in ref])
    near = walls[raycast.boxes_within(walls, *org.mean(axis=0), 6.0)]
    ref_near = [cast_rays(org[a : a + 2000], ang[a : a + 2000], near, 5.0) for a in range(0, n, 2000)]
    for (r, f), (want_r, want_f) in (
        (index.cast_each(org, ang, 5.0), (ref_r, ref_f)),
        (raycast.cast_rays_many(org, ang, near, 5.0), (np.concatenate([x for x, _ in ref_near]), np.concatenate([y for _, y in ref_near]))),
    ):
        assert np.array_equal(r.view(np.int64), want_r.view(np.int64)) and np.array_equal(f, want_f)
    assert np.isfinite(ref_r).mean() > 0.3 and (ref_r == 0).sum() >= 20


def test_a_ray_at_an_edge_of_the_walls_counts_its_spread_as_noise():
    """A 10 cm step in a wall (one box ending at y = 0, the next starting there 0.1 m
    further on): the ray along y = 0 reads 3.0 or 3.1 m by a hundredth of a radian, so
    its prediction is on an edge with a 0.1 m spread; the rays on the flat faces have
    none. Its reading off the other box passes the gate (3.5 sigma is 17 cm there); as
    plain noise (5 cm there) it drags a 5 cm-uncertain estimate by centimetres; with
    the 10 cm spread counted (a variance five times larger) by a quarter of that. The
    heading is known to 4 mrad: a doubt that spans the step makes the reading ambiguous
    instead (the next test)."""
    step = np.array([[3.0, -2.0, 3.2, 0.0], [3.1, 0.0, 3.3, 2.0]])
    mounts = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -0.3], [0.0, 0.0, 0.3]])
    turned = []
    for spread in (True, False):
        ekf = SonarEKF((0.0, 0.0, 0.0), mounts, step, TRACK_M, pose_sigma0=(0.05, 0.05, 0.004))
        r, _, _, inc = ekf.expected()
        assert r[0] in (3.0, 3.1)  # grazing both boxes: either, by a rounding
        assert r[1:].tolist() == pytest.approx([3.0 / math.cos(0.3), 3.1 / math.cos(0.3)])
        assert ekf.edge_spread(r, inc).tolist() == pytest.approx([0.1, 0.0, 0.0], abs=1e-3)  # 3.1 / cos(0.01) - 3.0
        if not spread:
            ekf.edge_spread = lambda r, *rest: np.zeros(len(r))
        used = ekf.update(np.array([6.1 - r[0], 3.0 / math.cos(0.3), 3.1 / math.cos(0.3)]))  # off the other box
        assert used == 3
        turned.append(math.hypot(ekf.pose[0], ekf.pose[1]))
    assert turned[1] > 0.01 and turned[0] < 0.3 * turned[1], turned


def test_a_reading_the_edge_alone_explains_moves_nothing():
    """A 1 m step in a wall: the ray along y = 0 reads 3.0 or 4.0 m by a hundredth of a
    radian, a spread of 1 m. A reading off the far box passes the gate the spread widens
    (3.5 sigma is 3.5 m there), but the near face's Jacobian does not hold across the
    edge, and the linear update would turn the pose to explain a metre: it is neither
    used nor judged, and with the other two rays reading exactly what is predicted the
    pose does not move by a bit. A reading of the main face, 3 cm long, is used (with
    the spread for its noise, as before)."""
    step = np.array([[3.0, -2.0, 3.2, 0.0], [4.0, 0.0, 4.2, 2.0]])
    mounts = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -0.3], [0.0, 0.0, 0.3]])
    for dz, used in ((None, 2), (0.03, 3)):
        ekf = SonarEKF((0.0, 0.0, 0.0), mounts, step, TRACK_M, pose_sigma0=(0.05, 0.05, 0.004))
        r, _, _, inc = ekf.expected()
        assert r[0] in (3.0, 4.0) and r[1:].tolist() == pytest.approx([3.0 / math.cos(0.3), 4.0 / math.cos(0.3)])
        assert ekf.edge_spread(r, inc)[0] == pytest.approx(4.0 / math.cos(0.01) - 3.0 if r[0] == 3.0 else 1.0, abs=1e-3)
        z = np.array([7.0 - r[0] if dz is None else r[0] + dz, r[1], r[2]])
        assert ekf.update(z) == used
        if dz is None:
            assert ekf.pose == (0.0, 0.0, 0.0)
            assert [e for e, _, _ in ekf._judged] == [False, True, True]
        else:
            assert ekf.pose[0] < 0.0  # by little: its noise is the spread's


def test_a_reading_another_face_within_the_heading_doubt_explains_is_not_used():
    """A wall with a 10 cm step at y = 0.1, 3 m ahead. The estimate's ray (heading 0)
    meets the near face at 3.0 m; a robot turned 0.05 rad, as its heading's doubt
    allows, meets the far one at 3.1 / cos(0.05) and reads 3.104. With that doubt
    (sigma 0.05 rad, the side rays at 2 sigma meet the far face and read 3.116) the
    reading is ambiguous: not used, the pose kept. Known to 3 mrad, the same reading is
    used (it passes the gate: 10 cm against 3.5 sigma of 17 cm). Without the check, the
    doubtful filter uses it too and moves 5 cm."""
    step = np.array([[3.0, -2.0, 3.2, 0.1], [3.1, 0.1, 3.3, 2.0]])
    mounts = np.array([[0.0, 0.0, 0.0]])
    z = np.array([3.1 / math.cos(0.05)])
    for sigma_th, used_want in ((0.05, 0), (0.003, 1)):
        ekf = SonarEKF((0.0, 0.0, 0.0), mounts, step, TRACK_M, pose_sigma0=(0.05, 0.05, sigma_th))
        assert ekf.expected()[0][0] == pytest.approx(3.0)
        assert ekf.update(z) == used_want
        if used_want == 0:
            assert ekf.pose == (0.0, 0.0, 0.0)
        else:
            assert ekf.pose[0] < -0.03
    ekf = SonarEKF((0.0, 0.0, 0.0), mounts, step, TRACK_M, pose_sigma0=(0.05, 0.05, 0.05))
    ekf._ambiguous = lambda z, r, face, idx, *rest: np.zeros(len(idx), bool)
    assert ekf.update(z) == 1 and ekf.pose[0] < -0.03


def test_a_face_met_inside_the_heading_doubt_but_not_at_its_ends_makes_a_reading_ambiguous(monkeypatch):
    """A wall 3 m ahead (the plane x = 3) and, 10 cm before it, a post at y 0.12-0.17:
    the estimate's ray (heading 0) meets the wall at 3.0 m, rays turned the doubt's
    full 0.1 rad (sigma 0.05) meet the wall's plane again on either side, and only the
    ray turned 0.05 meets the post, at 2.9 / cos(0.05). A robot turned so reads 2.904:
    ambiguous with the rays across the doubt (`AMBIGUOUS_STEPS`), used (and the pose
    moved) were only the doubt's ends looked at."""
    from gaplan_mj.nav import correction, localisation

    walls = np.array([[3.0, -2.0, 3.2, 2.0], [2.9, 0.12, 2.95, 0.17]])
    mounts = np.array([[0.0, 0.0, 0.0]])
    z = np.array([2.9 / math.cos(0.05)])
    for steps, used_want in ((correction.AMBIGUOUS_STEPS, 0), ((1.0,), 1)):
        monkeypatch.setattr(correction, "AMBIGUOUS_STEPS", steps)
        monkeypatch.setattr(localisation, "AMBIGUOUS_STEPS", steps)
        ekf = SonarEKF((0.0, 0.0, 0.0), mounts, walls, TRACK_M, pose_sigma0=(0.05, 0.05, 0.05))
        assert ekf.expected()[0][0] == pytest.approx(3.0)
        assert ekf.update(z) == used_want
        assert (ekf.pose == (0.0, 0.0, 0.0)) == (used_want == 0)


def test_an_update_that_turns_the_ray_off_its_wall_is_not_made(monkeypatch):
    """One sonar fires at a wall 5 cm short of the wall's end, with 0.1 rad of heading
    uncertainty (one reading at a time in an open hall), and reads 0.3 m long (an edge
    of a jagged wall, a box the map does not hold): the gate passes it, and the linear
    update turns the heading so the ray would read it. Cast again at that pose, the ray
    passes the wall's end and reads nothing: the reading is dropped, the pose kept.
    Without the check the same reading turns the heading by more than 0.05 rad."""
    from gaplan_mj.nav import correction

    wall = np.array([[-1.0, 2.0, 2.06, 2.1]])
    pose = (0.0, 0.0, math.radians(30.0))

    def one_reading(recheck_sigmas):
        monkeypatch.setattr(correction, "RECHECK_SIGMAS", recheck_sigmas)
        ekf = SonarEKF(pose, MOUNTS, wall, TRACK_M, pose_sigma0=(0.01, 0.01, 0.1))
        r = ekf.expected()[0]
        assert 2.6 < r[2] < 2.9  # sonar 2 (15 deg) meets the wall near its end
        z = np.full(8, np.nan)
        z[2] = r[2] + 0.3
        return ekf.update(z), ekf

    used, ekf = one_reading(correction.RECHECK_SIGMAS)
    assert used == 0 and ekf.pose == pytest.approx(pose)
    used, ekf = one_reading(math.inf)
    assert used == 1 and abs(ekf.pose[2] - pose[2]) > 0.05


@pytest.mark.parametrize("cone_deg", [0.0, 30.0])
def test_the_search_costs_only_the_readings_there_are_as_a_reading_by_reading_sum(cone_deg):
    """Relocalisation's cost of the stored sweeps, one transducer firing per tick (nan for
    the others), against the sum worked reading by reading: each
    reading's sonar cast (across its cone) from a candidate pose, its squared residual
    truncated at 0.1 m, an echo where the map has nothing or nothing where it has a wall
    costing the truncation (unless that wall is met at grazing incidence, beyond 65
    degrees: the specular miss); a transducer that did not fire costs nothing. The robot
    stands still; each sweep is placed by the odometry's change since it."""
    from gaplan_mj.nav.raycast import cone_cast, cone_offsets

    cone = cone_offsets(math.radians(cone_deg / 2.0))
    truth = (1.0, 1.0, 0.3)
    ekf = SonarEKF(truth, MOUNTS, ROOM, TRACK_M, cone_rad=cone)
    rng = np.random.default_rng(5)
    for k in range(48):
        z = np.full(8, np.nan)
        i = k % 8
        o = np.array([[truth[0] + math.cos(truth[2]) * MOUNTS[i, 0] - math.sin(truth[2]) * MOUNTS[i, 1],
                       truth[1] + math.sin(truth[2]) * MOUNTS[i, 0] + math.cos(truth[2]) * MOUNTS[i, 1]]])
        r = cone_cast(lambda oo, aa: cast_rays(oo, aa, ROOM, 5.0), o, np.array([truth[2] + MOUNTS[i, 2]]), cone)[0][0]
        z[i] = r + rng.normal(0.0, 0.02) if np.isfinite(r) else -1.0
        ekf.update(z)
    poses = np.array([ekf.pose, (1.05, 0.97, 0.33), (0.9, 1.1, 0.2)])
    got = ekf.sweep_cost(poses)
    stored = [(p, z) for p, z in ekf._sweeps]
    want = np.zeros(len(poses))
    cx, cy, cth = ekf.dead_reckoned
    for c, (ax, ay, ath) in enumerate(poses):
        for (qx, qy, qth), z in stored:
            # a stored sweep is placed where the candidate is, moved as the odometry
            # moved since it (here not at all: the corrections' steps do not count)
            dx, dy = qx - cx, qy - cy
            rx, ry = math.cos(cth) * dx + math.sin(cth) * dy, -math.sin(cth) * dx + math.cos(cth) * dy
            px, py, pth = ax + math.cos(ath) * rx - math.sin(ath) * ry, ay + math.sin(ath) * rx + math.cos(ath) * ry, ath + qth - cth
            for i in np.flatnonzero(np.isfinite(z)):
                o = np.array([[px + math.cos(pth) * MOUNTS[i, 0] - math.sin(pth) * MOUNTS[i, 1],
                               py + math.sin(pth) * MOUNTS[i, 0] + math.cos(pth) * MOUNTS[i, 1]]])
                rr, face, hit = cone_cast(lambda oo, aa: cast_rays(oo, aa, ROOM, 5.0), o, np.array([pth + MOUNTS[i, 2]]), cone)
                r, across = rr[0], abs(math.cos(hit[0]) if face[0] == 0 else math.sin(hit[0]))
                if np.isfinite(r) and z[i] > 0:
                    want[c] += min((z[i] - r) ** 2, 0.1**2)
                elif z[i] > 0 or (np.isfinite(r) and across > math.cos(math.radians(65.0))):  # a grazing miss: free
                    want[c] += 0.1**2
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    assert want[0] < want[1] < want[2]


def cone_sweep(pose, cone, walls=ROOM, rmax=5.0):
    """What the eight sonars read of ``walls`` across their cones ``cone`` [rad] (-1: nothing)."""
    from gaplan_mj.nav.raycast import cone_cast

    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    o = np.column_stack([x + c * MOUNTS[:, 0] - s * MOUNTS[:, 1], y + s * MOUNTS[:, 0] + c * MOUNTS[:, 1]])
    r = cone_cast(lambda oo, aa: cast_rays(oo, aa, walls, rmax), o, th + MOUNTS[:, 2], cone)[0]
    return np.where(np.isfinite(r), r, -1.0)


@pytest.mark.parametrize("cone_deg, short_used", [(30.0, False), (0.0, True)])
def test_heard_across_a_cone_a_reading_short_of_the_wall_is_not_used(cone_deg, short_used):
    """Across a 30 deg beam an unmapped box anywhere in front of the wall answers first:
    a reading shorter than the map's range by more than `SHORT_SIGMAS` of its own sigma
    (the sonar's 0.02 m plus 1 % of the range here) is the beam model's "short" reading
    and moves nothing, though the pose's doubt (5 cm, 0.03 rad) widens its gate enough to
    pass it; as long a reading is a wall further off, and is used. One ray on the axis
    (cone 0, MobileSim's) keeps the gate alone."""
    from gaplan_mj.nav.correction import SHORT_SIGMAS
    from gaplan_mj.nav.raycast import cone_offsets

    cone = cone_offsets(math.radians(cone_deg / 2.0))
    truth = (1.2, 0.9, 0.3)
    z0 = cone_sweep(truth, cone)
    i = 3  # a front sonar, 2.66 m from the right-hand wall, met square on
    sig = 0.02 + 0.01 * z0[i]
    poses = {}
    for name, dz in (("short", -(SHORT_SIGMAS + 0.5) * sig), ("long", (SHORT_SIGMAS + 0.5) * sig), ("none", None)):
        ekf = SonarEKF(truth, MOUNTS, ROOM, TRACK_M, cone_rad=cone, pose_sigma0=(0.05, 0.05, 0.03))
        z = np.full(8, np.nan)
        z[i] = z0[i] + (dz or 0.0) if dz is not None else np.nan
        r, _, H, _ = ekf.expected()
        assert r[i] == pytest.approx(z0[i])
        if dz is not None:  # the gate alone passes it: 3.5 sigma of the innovation's spread
            Sd = H[i] @ ekf.P[:3, :3] @ H[i] + sig**2
            assert dz * dz < 3.5**2 * Sd
        ekf.update(z)
        poses[name] = np.array(ekf.pose)
    moved = lambda k: float(np.abs(poses[k] - np.array(truth)).max())  # noqa: E731
    assert moved("none") == 0.0
    assert moved("long") > 0.003
    if short_used:
        assert moved("short") > 0.003
    else:
        assert moved("short") == 0.0


def test_with_the_gyro_heading_the_wheels_difference_is_learnt_and_a_slide_is_not():
    # no walls: only the wheels' turn against the gyro's can tell the left wheel is 5 %
    # larger than the odometry assumes (its encoder reads 1/1.05 of its travel)
    ekf = SonarEKF((0.0, 0.0, 0.0), MOUNTS, np.zeros((0, 4)), TRACK_M)
    rng = np.random.default_rng(0)
    for k in range(250):  # 5 m, weaving gently
        half = 0.5 * 0.012 * TRACK_M * math.sin(k / 20.0)
        left, right = 0.02 - half, 0.02 + half
        ekf.predict(left / 1.05, right, (right - left) / TRACK_M + rng.normal(0.0, 0.002))
    kl, kr = ekf.scales
    assert kl / kr == pytest.approx(1.05, abs=0.002)
    # wheels that turned 0.3 rad otherwise than the gyro saw slid: nothing is learnt,
    # and the position's variance grows by the slide that implies
    before, p0 = ekf.scales, ekf.P[0, 0]
    nu = 0.3 - (kr * 0.02 - kl * 0.02) / TRACK_M
    assert not ekf.wheels_against_gyro(0.02, 0.02, 0.3)
    assert ekf.scales == before and ekf.P[0, 0] - p0 == pytest.approx((nu * TRACK_M) ** 2)


def test_the_position_sigma_follows_the_covariance_however_it_is_changed():
    """The larger axis of the 1-sigma position ellipse, by hand, and again after the
    covariance is changed in place (as a relocalisation widens it), not only replaced."""
    from gaplan_mj.nav.estimator import PoseEstimator

    est = PoseEstimator((1.0, 1.0, 0.0), "sonar", "odometry", "encoders", MOUNTS, ROOM, 5.0)
    P = est.ekf.P
    P[:2, :2] = [[0.0004, 0.0], [0.0, 0.0001]]
    assert est.position_sigma_m == pytest.approx(0.02, rel=1e-12)
    P[0, 0] += 0.0005  # in place: the same array
    assert est.position_sigma_m == pytest.approx(0.03, rel=1e-12)
    # [[a, b], [b, a]] has eigenvalues a +- b
    est.ekf.P = np.diag([0.0005, 0.0005, 1e-4, 1e-4, 1e-4])
    est.ekf.P[0, 1] = est.ekf.P[1, 0] = 0.0004
    assert est.position_sigma_m == pytest.approx(0.03, rel=1e-12)
    assert PoseEstimator((1.0, 1.0, 0.0), "none", "odometry", "encoders", MOUNTS, ROOM, 5.0).position_sigma_m == 0.0


def test_the_filters_casts_go_compiled_once_numpy_has_spent_their_price(monkeypatch):
    """A sweep's casts are numpy's until this process has spent `COMPILE_AFTER_S` on
    them, the compiled kernels' after (`raycast.rented`); either way the filter's
    predictions are the same floats, through the depot's wall index and against the
    room's walls near the robot, the cone's rays and the side rays included."""
    from gaplan_mj.nav import raycast

    walls, pb = _depot_walls()
    free = np.argwhere(pb.cspace.free_cells)
    rng = np.random.default_rng(3)
    lo, h = np.asarray(pb.grid.origin_xy_m), pb.grid.resolution_m
    depot_poses = [(*(lo + (c[::-1] + 0.5) * h), a) for c, a in zip(free[rng.integers(len(free), size=30)], rng.uniform(-3, 3, 30))]
    room_poses = [(x, y, a) for x, y, a in zip(rng.uniform(0.3, 3.7, 30), rng.uniform(0.3, 1.3, 30), rng.uniform(-3, 3, 30))]
    cone = raycast.cone_offsets(math.radians(15.0))

    def predictions(walls_xyxy, poses):
        out = []
        for pose in poses:
            ekf = SonarEKF(pose, MOUNTS, walls_xyxy, TRACK_M, cone_rad=cone)
            r, face, H, inc, side, _, hit = ekf._expected(None, sides=True)
            out += [r, face, H, inc, side[0], side[1], hit]
        return out

    monkeypatch.setattr(raycast, "_rent_s", [0.0])
    monkeypatch.setattr(raycast, "COMPILE_AFTER_S", math.inf)
    by_numpy = predictions(walls, depot_poses) + predictions(ROOM, room_poses)
    assert raycast._rent_s[0] > 0.0  # numpy's time was counted
    monkeypatch.setattr(raycast, "COMPILE_AFTER_S", 0.0)
    compiled = predictions(walls, depot_poses) + predictions(ROOM, room_poses)
    assert len(by_numpy) == len(compiled) == 7 * 60
    for a, b in zip(by_numpy, compiled):
        assert np.array_equal(np.asarray(a).view(np.uint8), np.asarray(b).view(np.uint8))
    assert np.isfinite(by_numpy[0]).any()

    calls = []
    cast = raycast.rented(lambda o, a: calls.append("numpy") or (o, a), lambda o, a: calls.append("compiled") or (o, a))
    monkeypatch.setattr(raycast, "COMPILE_AFTER_S", 1e-6)
    monkeypatch.setattr(raycast, "_rent_s", [0.0])
    cast(None, None)
    while raycast._rent_s[0] < 1e-6:  # a cast this quick may take less than the price
        cast(None, None)
    cast(None, None)
    assert calls[0] == "numpy" and calls[-1] == "compiled" and calls.count("compiled") == 1


def test_a_reading_the_linear_update_leaves_unexplained_is_used_by_the_iterated_update():
    """One sonar 35 degrees off a long wall 1 m away (55 degrees of incidence), the
    heading 0.2 rad in doubt and truly 0.3 rad off. The range is far from linear in
    the heading (1 / sin): the linear update turns the pose only 0.19 rad, where the ray
    would still read 13 cm long, beyond the recheck's 3 sigmas, and the reading would
    be dropped. The iterated update relinearises until it converges, and lands where
    scipy's minimiser puts the maximum a posteriori of the prior and the reading."""
    from scipy.optimize import minimize

    from gaplan_mj.nav.correction import RECHECK_SIGMAS

    wall = np.array([[-10.0, 1.0, 10.0, 1.2]])
    mount = np.array([[0.0, 0.0, math.radians(35.0)]])
    ekf = SonarEKF((0.0, 0.0, 0.0), mount, wall, TRACK_M, pose_sigma0=(0.01, 0.01, 0.2))
    z = np.array([1.0 / math.sin(math.radians(35.0) + 0.3)])
    mu0, P0 = ekf.mu.copy(), ekf.P.copy()
    r0 = ekf.expected()[0][0]
    R = (ekf.sonar_sigma_m + 0.01 * r0) ** 2
    # the linear update by hand, and its recheck
    H = np.array([0.0, -1.0 / math.sin(math.radians(35.0)), -math.cos(math.radians(35.0)) / math.sin(math.radians(35.0)) ** 2])
    assert ekf.expected()[2][0] == pytest.approx(H, rel=1e-6)
    K = P0[:, :3] @ H / (H @ P0[:3, :3] @ H + R)
    lin = mu0 + K * (z[0] - r0)
    assert 0.15 < lin[2] < 0.22
    assert abs(z[0] - ekf.expected(lin)[0][0]) > RECHECK_SIGMAS * math.sqrt(R)

    def cost(mu):
        d = mu - mu0
        return d @ np.linalg.solve(P0, d) + (z[0] - ekf.expected(mu)[0][0]) ** 2 / R

    ref = minimize(cost, lin, method="Nelder-Mead", options={"xatol": 1e-9, "fatol": 1e-14, "maxiter": 40000, "maxfev": 40000}).x
    assert ekf.update(z) == 1
    assert ekf.mu == pytest.approx(ref, abs=2e-4)
    assert ekf.pose[2] == pytest.approx(0.3, abs=0.02)
    assert cost(ekf.mu) <= cost(ref) + 1e-6


def test_the_iterated_update_does_not_jump_onto_a_nearer_box_to_explain_an_echo():
    """One ray 60 degrees off a wall 2 m away (2.31 m) reads 1.5 m: something the map
    does not hold. A mapped pillar 1.5 m off at 64.5 degrees lies just beside the ray,
    so that a turn of 0.044 rad brings the ray onto it and "explains" the echo to the
    millimetre. With an edge's spread in the noise (0.3 m) the iterated update's line
    search finds that pose; the ranges jump 0.75 m on the way there from the prior,
    and the update is refused."""
    from gaplan_mj.nav.correction import RECHECK_SIGMAS

    b = math.radians(64.5)
    cx, cy = 1.5 * math.cos(b), 1.5 * math.sin(b)
    walls = np.array([[-10.0, 2.0, 10.0, 2.2], [cx - 0.02, cy, cx + 0.06, cy + 0.1]])
    mount = np.array([[0.0, 0.0, math.radians(60.0)]])
    ekf = SonarEKF((0.0, 0.0, 0.0), mount, walls, TRACK_M, pose_sigma0=(0.01, 0.01, 0.1))
    z, idx = np.array([1.5]), np.array([0])
    r0 = ekf.expected()[0][0]
    assert r0 == pytest.approx(2.0 / math.sin(math.radians(60.0)))
    sig = ekf.sonar_sigma_m + 0.01 * r0
    R = np.array([sig**2 + 0.3**2])
    # the pose the line search would land on: the pillar, on the same (y) face
    there = ekf.mu.copy()
    there[2] = 0.0445
    r_there, face_there = ekf.expected(there)[:2]
    assert abs(r_there[0] - 1.5) <= RECHECK_SIGMAS * sig and face_there[0] == 1
    assert ekf._iterated(z, idx, R) is None
    # a reading off the wall itself, the heading truly 0.1 rad the other way, is taken
    z_wall = np.array([2.0 / math.sin(math.radians(60.0) - 0.1)])
    got = ekf._iterated(z_wall, idx, np.array([sig**2]))
    assert got is not None and got[0][2] == pytest.approx(-0.1, abs=0.02)
