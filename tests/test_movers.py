"""Coping with a world that moves: the approach speeds of echoes (`MoverWatch`), the
rule that gives way (`YieldRule`), the obstacle layer's marking, raytraced clearing
and decay (`ObstacleLayer`), the replanner planning on its marks, the judgement of
which touches stopping could have avoided, and a crossing walker met with and
without the rule."""

import math

import numpy as np

from gaplan_mj.config import parse_scenario
from gaplan_mj.grid.maps import OccupancyGrid
from gaplan_mj.nav.estimator import ARC_MARK_MAX_M, PoseEstimator
from gaplan_mj.nav.movers import MOVER_MPS, MoverWatch, YieldRule
from gaplan_mj.nav.obstacle_layer import ObstacleLayer
from gaplan_mj.nav.raycast import cone_offsets
from gaplan_mj.planner.problem import build_problem
from gaplan_mj.planner.replan import Replanner
from gaplan_mj.run import plan_and_drive
from gaplan_mj.sim.walkers import REACT_S, seen_too_late

#: ARIA's amigo-sh sonar 2 and 0 (x m, y m, heading rad), and six others pointing away.
MOUNTS = np.array([[0.07, 0.10, math.pi / 2], [0.125, 0.075, math.radians(41)], [0.144, 0.03, math.radians(15)],
                   [0.144, -0.03, math.radians(-15)], [0.12, -0.075, math.radians(-41)], [0.07, -0.10, -math.pi / 2],
                   [-0.146, -0.058, math.radians(-145)], [-0.146, 0.058, math.radians(145)]])


def _feed(watch, ranges_of_t, v_mps=0.0, t_end=1.0, dt=0.02, sonar=2):
    """Ticks of ``dt`` to ``t_end``, the robot driving along +x at ``v_mps``."""
    for k in range(int(round(t_end / dt)) + 1):
        t = k * dt
        z = np.full(8, -1.0)
        z[sonar] = ranges_of_t(t)
        mask = np.zeros(8, bool)
        mask[sonar] = True
        watch.update(t, z, mask, (v_mps * t, 0.0, 0.0))
    return watch


def test_approach_speed_by_hand():
    # standing, a thing closing along sonar 2's axis at 1 m/s comes on at 1 m/s
    w = _feed(MoverWatch(MOUNTS), lambda t: 3.0 - 1.0 * t)
    assert abs(w.approach[2] - 1.0) < 1e-9 and w.moved_recently(1.0)
    # driving at 0.5 m/s at a static point on sonar 2's axis: its range closes at
    # 0.5 cos 15 deg (the point at r along the axis, the sonar moving with the robot),
    # which is the robot's own motion: the thing itself does not come on
    w = _feed(MoverWatch(MOUNTS), lambda t: 3.0 - 0.5 * math.cos(math.radians(15)) * t, v_mps=0.5)
    assert abs(w.approach[2]) < 1e-9 and not w.moved_recently(1.0)
    # nothing mapped-out, nothing measured: an echo the map explains is not watched
    w = MoverWatch(MOUNTS)
    for k in range(20):
        w.update(0.02 * k, np.full(8, 1.0 - 0.02 * k), np.zeros(8, bool), (0, 0, 0))
    assert np.isnan(w.approach).all()
    # a jump of more than 0.3 m is another thing: the rate starts again
    w = _feed(MoverWatch(MOUNTS), lambda t: 3.0 - 1.0 * t if t < 0.5 else 1.0)
    assert abs(w.approach[2]) < 1e-9


def test_approach_speed_one_transducer_at_a_time():
    # one sonar every 0.32 s (nan between): a person coming at 1.2 m/s along sonar 2's
    # axis while the robot drives at it at 0.6 m/s closes 0.55 m between readings,
    # more than `SAME_THING_M`, yet it is the same thing: 1.2 m/s after two readings
    from gaplan_mj.nav.movers import SAME_THING_M

    closing = 1.2 + 0.6 * math.cos(math.radians(15))
    assert closing * 0.32 > SAME_THING_M
    w = MoverWatch(MOUNTS)
    for k in range(26):
        t = 0.02 * k
        z = np.full(8, np.nan)
        if k % 16 == 0:
            z[2] = 3.0 - closing * t
        w.update(t, z, np.isfinite(z), (0.6 * t, 0.0, 0.0))
    assert abs(w.approach[2] - 1.2) < 1e-6 and w.moved_recently(0.5)
    # 2 m/s or more apart per second between readings is another thing, not a rate
    w = MoverWatch(MOUNTS)
    for k, r in ((0, 3.0), (16, 2.3)):
        z = np.full(8, np.nan)
        z[2] = r
        w.update(0.02 * k, z, np.isfinite(z), (0.0, 0.0, 0.0))
    assert np.isnan(w.approach[2])


def test_the_rule_yields_ahead_and_drives_on_beside():
    # coming on at 1 m/s 2 m ahead (sonar 2): the robot at 0.5 m/s stops
    # (0.05 + 0.167 m of braking, plus its front, is well short of 2 m)
    w = _feed(MoverWatch(MOUNTS), lambda t: 3.0 - 1.0 * t, v_mps=0.5)
    y = YieldRule(0.75)
    cap, ev = y.cap(1.0, 0.02, w, 0.5, (0.0, 0.0, 0.0))
    assert cap == 0.0 and ev is not None and ev.kind == "yielding" and ev["sonar"] == 2
    # one beside it (sonar 0, 90 deg) 1.5 m off: braking cannot keep it short, the robot drives on
    w = _feed(MoverWatch(MOUNTS), lambda t: 2.5 - 1.0 * t, sonar=0, v_mps=0.5)
    assert YieldRule(0.75).cap(1.0, 0.02, w, 0.5, (0.0, 0.0, 0.0)) == (math.inf, None)
    # ... but one that comes within 1 m of it from the side makes it stand
    w = _feed(MoverWatch(MOUNTS), lambda t: 1.8 - 1.0 * t, sonar=0, v_mps=0.5)
    assert YieldRule(0.75).cap(1.0, 0.02, w, 0.5, (0.0, 0.0, 0.0))[0] == 0.0


def test_a_look_that_sees_nothing_move_marks_it_static():
    """A static face that seemed to come on while the robot drove: stopped, the robot
    sees it still, lets go, and does not stop for it again nearby."""
    y, w = YieldRule(0.75), MoverWatch(MOUNTS)
    t = 0.0
    for _ in range(30):  # driving at 0.5 m/s: the range closes faster than a point's would
        z = np.full(8, -1.0)
        z[2] = 3.0 - 0.9 * t
        pose = (0.5 * t, 0.0, 0.0)
        w.update(t, z, np.eye(8, dtype=bool)[2], pose)
        y.cap(t, 0.02, w, 0.5, pose)
        t += 0.02
    assert y.yielding and y.waits == 1
    r_stop = 3.0 - 0.9 * t
    stop_x = pose[0]
    for _ in range(100):  # standing: the range holds
        z = np.full(8, -1.0)
        z[2] = r_stop
        pose = (stop_x, 0.0, 0.0)
        w.update(t, z, np.eye(8, dtype=bool)[2], pose)
        y.cap(t, 0.02, w, 0.0, pose)
        t += 0.02
    assert not y.yielding
    t_go = t
    for _ in range(30):  # driving on towards it: the same face seems to come on again
        z = np.full(8, -1.0)
        z[2] = r_stop - 0.9 * (t - t_go)
        pose = (stop_x + 0.5 * (t - t_go), 0.0, 0.0)
        w.update(t, z, np.eye(8, dtype=bool)[2], pose)
        assert y.cap(t, 0.02, w, 0.5, pose)[0] == math.inf
        t += 0.02
    assert y.waits == 1


def _grid():
    return OccupancyGrid(np.zeros((40, 40), np.int8), 0.1, origin_xy_m=(0.0, 0.0))


def test_the_layer_marks_clears_by_raytracing_and_decays():
    g = _grid()
    layer = ObstacleLayer(g, MOUNTS, decay_s=30.0)
    echoes = np.array([[2.05, 2.05]] * 5 + [[1.05, 3.05]] * 4)  # cell (20, 20) five times; (10, 30) four
    assert layer.mark(1.0, echoes) == 1 and layer.cells.tolist() == [20 * 40 + 20] and layer.version == 1
    assert layer.mark(2.0, echoes) == 0  # renewed, not new
    # the robot turned so that sonar 2's axis, from its mount at (1.144, 2.03), points
    # at the mark's centre
    ox, oy = 1.0 + 0.144, 2.0 + 0.03
    heading = math.atan2(2.05 - oy, 2.05 - ox) - math.radians(15)
    c, s = math.cos(heading), math.sin(heading)
    pose = (ox - (c * 0.144 - s * 0.03), oy - (s * 0.144 + c * 0.03), heading)
    d = math.hypot(2.05 - ox, 2.05 - oy)
    z = np.full(8, np.nan)
    z[2] = -1.0  # no echo: a specular miss may be why, so it clears nothing
    layer.observe(3.0, pose, z)
    assert len(layer) == 1
    z[2] = d + 0.10  # an echo just beyond it, less than CLEAR_SHORT_M past: not enough
    layer.observe(3.0, pose, z)
    assert len(layer) == 1
    z[2] = d + 0.50  # seen through
    layer.observe(3.0, pose, z)
    assert len(layer) == 0 and layer.cleared == 1 and layer.version == 2
    layer.mark(10.0, echoes)
    layer.observe(39.9, pose, np.full(8, np.nan))
    assert len(layer) == 1
    layer.observe(40.1, pose, np.full(8, np.nan))  # 30 s after it was marked
    assert len(layer) == 0 and layer.decayed == 1
    # the map's own walls are never marked
    walled = OccupancyGrid(np.where(np.arange(1600).reshape(40, 40) == 820, 100, 0).astype(np.int8), 0.1)
    assert ObstacleLayer(walled, MOUNTS).mark(0.0, echoes) == 0


def test_the_replanner_plans_on_the_marks_and_forgets_cleared_ones():
    scn = parse_scenario({"map": {"grid": ["." * 40] * 9, "resolution": 0.1}, "units": "metres",
                          "start": [0.3, 0.45], "goal": [3.7, 0.45], "planner": {"seed": 1}})
    pb = build_problem(scn)
    layer = ObstacleLayer(pb.grid, MOUNTS, decay_s=1.0)
    rp = Replanner(pb, scn.planner, np.random.default_rng(0))
    wall = np.array([[2.05, 0.05 + 0.1 * k] for k in range(9) for _ in range(5)])  # a wall across, x = 2.0-2.1
    layer.mark(0.0, wall)
    assert rp((0.3, 0.45, 0.0), layer) is None  # the marks close the way: no path
    assert not rp.problem.cspace.is_free(np.array([[2.05, 0.45]]))[0]
    layer.observe(2.0, (0.0, 0.0, 0.0), np.full(8, np.nan))  # forgotten: a second is its decay
    path = rp((0.3, 0.45, 0.0), layer)
    assert path is not None and rp.problem.cspace is pb.cspace  # back on the map's own C-space


def test_a_touch_seen_too_late_to_stop_for_is_counted_unavoidable():
    """Driving at 0.6 m/s, the robot brakes to rest in 0.8 s at 0.75 m/s^2, after
    REACT_S: a walker first seen walking 0.5 s before the touch could not have been
    avoided by stopping, one seen 2 s before could; one never seen walking could not."""
    assert seen_too_late(5.0, 4.5, 0.6, 0.75)
    assert not seen_too_late(5.0, 3.0, 0.6, 0.75)
    assert seen_too_late(5.0, 5.0 - (0.8 + REACT_S) + 0.01, 0.6, 0.75)
    assert not seen_too_late(5.0, 5.0 - (0.8 + REACT_S) - 0.01, 0.6, 0.75)
    assert seen_too_late(5.0, math.nan, 0.0, 0.75)
    assert not seen_too_late(5.0, 5.0 - REACT_S - 0.01, 0.0, 0.75)  # standing: it only had to see


def _crossing_run(yield_on: bool):
    """A 9 m hall, the robot driving down its middle; a person crossing it at 1 m/s,
    2 m ahead of where the robot is when they set off 1.2 m to its left. Ideal sensors:
    the bench's figure (README "People crossing the path"); with one sonar at a time
    the robot sees the person too late in this crossing (README says so)."""
    scn = parse_scenario({
        "map": {"grid": ["#" * 100] + ["#" + "." * 98 + "#"] * 28 + ["#" * 100], "resolution": 0.1}, "units": "metres",
        "start": [1.0, 1.5], "goal": [8.5, 1.5], "planner": {"seed": 3},
        "controller": {"yield_to_movers": yield_on}, "sim": {"max_time": 40.0}, "robot": {"sensors": {"ideal": True}},
        "world": {"walkers": [{"path": [[5.0, 2.7], [5.0, 0.3]], "speed_mps": 1.0, "loop": False, "start_s": 5.0}]}})
    return plan_and_drive(scn)[2]


def test_a_person_crossing_ahead_is_waited_for_and_met_without_it():
    met = _crossing_run(False)
    waited = _crossing_run(True)
    assert met.walkers["collisions"] >= 1 and met.waits == 0
    assert waited.status == "reached" and waited.walkers["collisions"] == 0 and waited.walkers["collisions_robot_still"] == 0
    assert waited.waits >= 1 and waited.wait_time_s > 0.5 and waited.walkers["min_separation_m"] > 0.1
    assert any(e.kind == "yielding" for e in waited.events)
    assert waited.reach_time_s > met.reach_time_s - 0.5  # waiting costs time, and nothing else
    assert MOVER_MPS < 1.0


def test_a_reading_counts_once_in_a_cell_however_many_of_its_rays_fall_there():
    layer = ObstacleLayer(_grid(), MOUNTS, min_echoes=2)
    one_reading = np.array([[2.01, 2.01], [2.05, 2.05], [2.09, 2.09]])  # three rays of a cone, one cell
    assert layer.mark(0.0, one_reading, np.array([7, 7, 7])) == 0
    assert layer.mark(0.0, one_reading) == 1  # without readings each point is one
    two = ObstacleLayer(_grid(), MOUNTS, min_echoes=2)
    assert two.mark(0.0, one_reading, np.array([7, 7, 8])) == 1 and two.cells.tolist() == [20 * 40 + 20]


def test_a_near_unmapped_echo_is_placed_across_its_cone_a_far_one_on_its_axis():
    # a wall 5 m ahead explains nothing the sonars hear at 0.5 m and 2 m: both unmapped
    est = PoseEstimator((0.0, 0.0, 0.0), "sonar", "odometry", "gyro", MOUNTS, np.array([[5.0, -5.0, 5.2, 5.0]]), 5.0,
                        cone_rad=cone_offsets(math.radians(15)))
    z = np.full(8, np.nan)
    z[2], z[3] = 0.5, ARC_MARK_MAX_M + 1.0
    est.on_sweep(0.0, z)
    xy, readings = est.unmapped_since(-1.0)
    near, far = xy[readings == readings[0]], xy[readings != readings[0]]
    (mx, my, ma), (fx, fy, fa) = MOUNTS[2], MOUNTS[3]
    assert len(near) == 7 and np.allclose(np.hypot(near[:, 0] - mx, near[:, 1] - my), 0.5)
    bearing = np.arctan2(near[:, 1] - my, near[:, 0] - mx) - ma
    assert math.isclose(bearing.min(), -math.radians(15)) and math.isclose(bearing.max(), math.radians(15))
    r = ARC_MARK_MAX_M + 1.0
    assert np.allclose(far, [[fx + r * math.cos(fa), fy + r * math.sin(fa)]])


def test_unmapped_echoes_are_dropped_when_a_relocalisation_moves_the_pose():
    """Echoes are placed in the world by the pose of their sweep: once a relocalisation
    has moved that pose, they lie where nothing is, and a replan must not go round them."""
    walls = np.array([[5.0, -5.0, 5.2, 5.0]])

    def placed():
        est = PoseEstimator((0.0, 0.0, 0.0), "sonar", "odometry", "gyro", MOUNTS, walls, 5.0,
                            cone_rad=cone_offsets(math.radians(15)))
        z = np.full(8, np.nan)
        z[2] = 0.5  # nothing mapped within 4 m of it: unmapped
        est.on_sweep(0.0, z)
        assert len(est.unmapped_since(-1.0)[0]) == 7
        return est

    # the wide search at rest moved the pose
    est = placed()
    ekf = est.ekf

    def moved(*args, **kwargs):
        ekf.relocalisations += 1
        return True

    ekf.relocalise = moved
    assert est.relocalise_wide(was_tracking=True) == (True, True)
    assert len(est.unmapped_since(-1.0)[0]) == 0
    # a search that finds the pose where it was keeps them
    est = placed()
    est.ekf.relocalise = lambda *args, **kwargs: True
    assert est.relocalise_wide(was_tracking=True) == (True, False)
    assert len(est.unmapped_since(-1.0)[0]) == 7
    # the filter relocalised within a sweep (lost): the echoes before it go, the sweep's
    # own (placed by the new pose, if it tracks) are kept
    est = placed()
    ekf, update = est.ekf, est.ekf.update

    def lost_then_found(z):
        ekf.relocalisations += 1
        return update(z)

    ekf.update = lost_then_found
    z = np.full(8, np.nan)
    est.on_sweep(0.02, z)
    assert len(est.unmapped_since(-1.0)[0]) == 0


class _EchoStub:
    """What the supervisor reads of the estimator at rest: a tracking pose that the wide
    search confirms, and the unmapped echoes of the last seconds."""

    can_relocalise = True
    relocalisations = 0

    def __init__(self, pose, echoes_xy_m):
        self.pose, self._xy = pose, np.asarray(echoes_xy_m, float)
        self.unmapped = [0]  # not empty

    def settled_at_rest(self, *args):
        return True

    def relocalise_wide(self, was_tracking):
        return True, False

    def unmapped_since(self, t_s):
        return self._xy, np.arange(len(self._xy))  # each its own reading


def test_every_replan_marks_the_unmapped_echoes_not_only_the_guards():
    """A robot that stops for leaving its path beside a box the map lacks plans round
    what it heard of the box, as it does when the guard holds it up: on AMROffice a
    replan for leaving the path, planned without them, ran through a box's unheard face
    and spent the last replan at the guard's next stop."""
    from gaplan_mj.config import ControllerConfig
    from gaplan_mj.nav.events import event
    from gaplan_mj.nav.profile import limits_from, profile
    from gaplan_mj.nav.supervisor import Supervisor

    lim = limits_from(ControllerConfig())
    xy = np.column_stack([np.linspace(0.0, 3.0, 301), np.zeros(301)])

    for stop, by_guard in ((event("left_path", 1.0, crosstrack_m=0.35, limit_m=0.3), False),
                           (event("guard_stop", 1.0, ahead_m=0.02, held="for 2.0 s"), True)):
        g = _grid()
        layer = ObstacleLayer(g, MOUNTS)
        seen = []

        def replan(pose, marks):
            seen.append(marks.cells.tolist())
            return np.column_stack([np.linspace(pose[0], 3.0, 50), np.zeros(50)])

        sup = Supervisor(ControllerConfig(rotate_first=False), (3.0, 0.0), 0.025, 0.02, lim, replan, obstacles=layer)
        sup.follow(profile(xy, lim))
        sup.stop(stop, by_guard=by_guard)
        est = _EchoStub((1.0, 0.35, 0.0), [[2.05, 2.05]] * 5 + [[1.05, 3.05]] * 5)  # five readings in each of two cells
        assert sup.settle(1.0, 0.002, 0.0, 0.0, est, 1.0, lambda: None)
        assert seen == [sorted([20 * 40 + 20, 30 * 40 + 10])], stop.kind
        assert any(e.kind == "marking_unmapped" for e in sup.events)
