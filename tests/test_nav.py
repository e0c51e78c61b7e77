"""The robot's software without MuJoCo: the guard, the monitors, the supervisor's
transitions and each follower against a known path (a kinematic unicycle)."""

import math

import numpy as np
import pytest

from gaplan_mj.config import ControllerConfig
from gaplan_mj.nav.events import Event, event
from gaplan_mj.nav.followers import SHIM_EXIT_RAD, BackUp, RegulatedPurePursuit, RotationShim, make_follower
from gaplan_mj.nav.guard import GUARD_OFF_PATH_S, GUARD_STUCK_S, SonarGuard
from gaplan_mj.nav.monitors import SLIP_BACKOFF, SLIP_WINDOW, OffPath, SlipMonitor
from gaplan_mj.nav.supervisor import DOCK_AFTER_S, Supervisor
from gaplan_mj.nav.profile import Limits, profile

LIM = Limits()


def straight(length_m=3.0):
    return profile(np.column_stack([np.linspace(0.0, length_m, 301), np.zeros(301)]), LIM)


def arc(radius_m, angle_rad=math.pi / 2):
    a = np.linspace(-math.pi / 2, -math.pi / 2 + angle_rad, 400)
    return profile(np.column_stack([radius_m * np.cos(a), radius_m + radius_m * np.sin(a)]), LIM)


def drive(follower, pose, steps, dt=0.002):
    """A perfect unicycle: the command is the motion."""
    x, y, th = pose
    worst = 0.0
    for k in range(steps):
        cmd = follower.command((x, y, th), dt)
        if k > steps // 2:
            worst = max(worst, abs(cmd.crosstrack))
        x, y, th = x + cmd.v * math.cos(th) * dt, y + cmd.v * math.sin(th) * dt, th + cmd.w * dt
    return (x, y, th), worst


def test_events_read_as_the_summary_always_said():
    e = event("left_path", 12.345, crosstrack_m=0.3123, limit_m=0.3)
    assert str(e) == "left the path by 0.312 m (> replan_distance 0.3 m) at t = 12.35 s: stopping"
    assert e.kind == "left_path" and e["crosstrack_m"] == 0.3123 and e.t_s == 12.345
    with pytest.raises(ValueError, match="not one of"):
        Event("left_the_path", 1.0)


def test_off_path_fires_beyond_the_replan_distance_only():
    m = OffPath(0.3)
    assert m.check(1.0, 0.29) is None and m.check(1.0, -0.3) is None
    e = m.check(2.0, -0.31)
    assert e.kind == "left_path" and e["crosstrack_m"] == pytest.approx(0.31)


def test_slip_when_the_wheels_turn_and_the_robot_does_not():
    m = SlipMonitor()
    out = [m.check(0.02 * k, (0.0, 0.0, 0.0), (0.01 * k, 0.01 * k), (1.0, 1.0), True, 0) for k in range(SLIP_WINDOW)]
    # the window is full at the 10th sweep: 0.09 m turned, 0 moved, over 0.25 x 0.09
    assert out[:-1] == [None] * (SLIP_WINDOW - 1)
    assert out[-1].kind == "wheel_slip" and out[-1]["wheels_m"] == pytest.approx(0.09) and out[-1]["moved_m"] == 0.0
    assert m.speed == SLIP_BACKOFF
    assert m.check(0.2, (0.0, 0.0, 0.0), (0.1, 0.1), (1.0, 1.0), True, 0) is None  # held off for 0.5 s
    # moving as the wheels say: never a slip
    ok = SlipMonitor()
    assert all(ok.check(0.02 * k, (0.01 * k, 0.0, 0.0), (0.01 * k, 0.01 * k), (1.0, 1.0), True, 0) is None for k in range(40))
    # a relocalisation (the estimate jumped) starts the window again
    j = SlipMonitor()
    for k in range(SLIP_WINDOW - 1):
        j.check(0.02 * k, (0.0, 0.0, 0.0), (0.01 * k, 0.01 * k), (1.0, 1.0), True, 0)
    assert j.check(0.2, (0.0, 0.0, 0.0), (0.1, 0.1), (1.0, 1.0), True, 1) is None


def test_guard_cap_by_hand_and_its_two_ways_of_being_held():
    # four guard sonars at the front centre, looking straight ahead: of the rays at 0,
    # +-5, +-10, +-15 deg only 0 and +-5 meet a point 1 m out inside the 0.17 m corridor
    mounts = np.zeros((8, 3))
    mounts[:, 0] = 0.16
    g = SonarGuard(mounts, decel_mps2=0.75, replan_distance_m=0.3)
    r = np.full(8, -1.0)
    r[2] = 1.0
    v_cap = g.cap(r, 0.0)
    assert g.ahead_m == pytest.approx(math.cos(math.radians(5.0)))
    assert v_cap == pytest.approx(math.sqrt(2 * 0.5 * 0.75 * (math.cos(math.radians(5.0)) - 0.03)))
    assert g.cap(np.full(8, -1.0), 0.5) == math.inf
    dt = 0.02
    n_stuck = int(round(GUARD_STUCK_S / dt))
    held = [g.judge(k * dt, dt, 0.0, 0.0, False, False) for k in range(n_stuck)]
    assert held[:-1] == [None] * (n_stuck - 1) and held[-1].kind == "guard_stop" and "for 2.0 s" in held[-1]["held"]
    g.reset()
    n_off = int(round(GUARD_OFF_PATH_S / dt))
    off = [g.judge(k * dt, dt, 0.04, 0.2, False, False) for k in range(n_off)]
    assert off[:-1] == [None] * (n_off - 1) and "0.200 m off its path" in off[-1]["held"]
    assert g.judge(1.0, dt, 0.04, 0.2, True, False) is None  # already stopping


def test_guard_waits_for_a_mover_but_not_for_good():
    """Held still while something near moves (``waiting``), the guard does not count the
    hold towards a replan, until it has held the robot still `GUARD_MAX_WAIT_S` in all:
    then `GUARD_STUCK_S` more and it gives up (a way that stays blocked is planned
    round; the depot's robot stood 100 s beside a box, far-wall noise read as a
    person). A moment of not waiting in between does not restart the count; the cap
    letting go does."""
    from gaplan_mj.nav.guard import GUARD_FREE_S, GUARD_MAX_WAIT_S

    assert GUARD_MAX_WAIT_S == 10.0
    g = SonarGuard(np.zeros((8, 3)), decel_mps2=0.75, replan_distance_m=0.3)
    dt = 0.02
    out = []
    for k in range(int(round(20.0 / dt))):
        t = (k + 1) * dt
        waiting = abs(t - 5.0) > 0.5 * dt  # one sweep at 5 s sees nothing move
        ev = g.judge(t, dt, 0.0, 0.0, False, False, waiting=waiting)
        if ev is not None:
            out.append(t)
            break
    assert out == [pytest.approx(GUARD_MAX_WAIT_S + GUARD_STUCK_S, abs=dt + 1e-9)]  # to a sweep
    g.reset()
    for k in range(int(round(9.0 / dt))):
        assert g.judge(k * dt, dt, 0.0, 0.0, False, False, waiting=True) is None
    for k in range(int(round(GUARD_FREE_S / dt))):  # the cap lets go, for a second at speed
        assert g.judge(9.0 + k * dt, dt, 0.5, 0.0, False, False, waiting=True) is None
    for k in range(int(round(9.0 / dt))):
        assert g.judge(10.02 + k * dt, dt, 0.0, 0.0, False, False, waiting=True) is None


def test_guard_gives_up_on_creeping_held_or_waiting_with_a_sweep_at_speed_now_and_then():
    """The cap at 0 but for one sweep in fifty at 0.03 m/s, the robot is never still
    `GUARD_STUCK_S` in a row, and half the time something near reads as moving: still
    the slow sweeps add up, and at `GUARD_MAX_WAIT_S` + ``wait_s`` = 12 s it is held
    up, said once. A second at speed (`GUARD_FREE_S`) between starts the count again;
    so does a new path (`reset`); stopping or a path done is not creeping."""
    from gaplan_mj.nav.guard import GUARD_FREE_S, GUARD_MAX_WAIT_S

    assert (GUARD_MAX_WAIT_S, GUARD_FREE_S) == (10.0, 1.0)
    dt = 0.02
    g = SonarGuard(np.zeros((8, 3)), decel_mps2=0.75, replan_distance_m=0.3)

    def sweeps(t0_s, n, cap_mps=None, **kw):
        out = []
        for k in range(n):
            t = t0_s + (k + 1) * dt
            cap = (0.03 if k % 50 == 49 else 0.0) if cap_mps is None else cap_mps
            ev = g.judge(t, dt, cap, 0.0, kw.get("stopping", False), False, waiting=(k // 100) % 2 == 1)
            if ev is not None:
                out.append((round(t, 2), ev["held"]))
        return out

    assert sweeps(0.0, 700) == [(12.0, "creeping for 12.0 s")]  # 12 s of slow sweeps; then 2 s more, counting again
    g.reset()
    assert sweeps(0.0, 500) == [] and sweeps(10.0, 50, cap_mps=0.5) == [] and sweeps(11.0, 550) == []
    g.reset()
    assert sweeps(0.0, 500) == [] and sweeps(10.0, 200, stopping=True) == [] and sweeps(14.0, 100) == []


def test_guard_remembers_a_near_echo_that_falls_between_the_rays():
    """A box 0.4 m out on sonar 2 (ARIA's 15 deg front-left); 0.32 s later, the robot
    0.1 m on, sonar 2's ray passes beside it and reads the wall 3 m off. The box's arc
    is remembered where it was: its nearest point in the 0.17 m corridor is the 20 deg
    ray's, 0.144 + 0.4 cos 20 deg out, now 0.1 m nearer, less the body's 0.16 m front.
    After `GUARD_MEMORY_S` it is forgotten. Without a pose nothing is remembered, nor
    an echo the map explains (its walls are the planner's to keep clear of)."""
    from gaplan_mj.nav.guard import GUARD_FRONT_M, GUARD_MEMORY_S

    mounts = np.array([[0.07, 0.10, math.pi / 2], [0.125, 0.075, math.radians(41)], [0.144, 0.03, math.radians(15)],
                       [0.144, -0.03, math.radians(-15)], [0.12, -0.075, math.radians(-41)], [0.07, -0.10, -math.pi / 2],
                       [-0.146, -0.058, math.radians(-145)], [-0.146, 0.058, math.radians(145)]])

    def one(i, r):
        z = np.full(8, np.nan)
        z[i] = r
        return z

    box_x = 0.144 + 0.4 * math.cos(math.radians(20.0))
    assert 0.03 + 0.4 * math.sin(math.radians(20.0)) < 0.17 < 0.03 + 0.4 * math.sin(math.radians(25.0))
    unmapped, mapped = np.arange(8) == 2, np.zeros(8, bool)
    for pose, seen, want in (((0.0, 0.0, 0.0), unmapped, box_x - 0.1 - GUARD_FRONT_M), (None, unmapped, None),
                             ((0.0, 0.0, 0.0), mapped, None)):
        g = SonarGuard(mounts, decel_mps2=0.75, replan_distance_m=0.3)
        g.cap(one(2, 0.4), 0.3, 0.0, pose, seen)
        g.cap(one(2, 3.0), 0.3, 0.32, None if pose is None else (0.1, 0.0, 0.0), seen)
        if want is None:
            assert g.ahead_m > 2.5  # the wall behind, aged by the travel
        else:
            assert g.ahead_m == pytest.approx(want, abs=1e-9)
            g.cap(one(3, 3.0), 0.0, 0.32 + GUARD_MEMORY_S + 0.05, (0.1, 0.0, 0.0))
            g.cap(one(2, 3.0), 0.0, 0.32 + GUARD_MEMORY_S + 0.1, (0.1, 0.0, 0.0))
            assert g.ahead_m > 2.5


def test_guard_places_an_echo_the_map_explains_where_the_filter_met_its_wall():
    """Sonar 2 (15 deg front-left, at 0.144, 0.03) hears 0.5 m. Anywhere in its cone, the
    nearest point ahead in the 0.17 m corridor is on its axis, (0.144 + 0.5 cos 15 deg,
    0.159). Explained by a mapped wall met by the ray at +15 deg off the axis (30 deg),
    the echo lies at (0.577, 0.28), beside the corridor: nothing ahead; met by the ray at
    -15 deg (0 deg), at (0.644, 0.03): 0.484 m ahead of the front."""
    from gaplan_mj.nav.guard import GUARD_FRONT_M

    mounts = np.zeros((8, 3))
    mounts[2] = (0.144, 0.03, math.radians(15.0))
    r = np.full(8, -1.0)
    r[2] = 0.5
    lead = np.full(8, np.nan)
    g = SonarGuard(mounts, decel_mps2=0.75, replan_distance_m=0.3)
    g.cap(r, 0.3, leads_rad=lead)
    assert 0.03 + 0.5 * math.sin(math.radians(15.0)) < 0.17 < 0.03 + 0.5 * math.sin(math.radians(20.0))
    assert g.ahead_m == pytest.approx(0.144 + 0.5 * math.cos(math.radians(15.0)) - GUARD_FRONT_M)
    lead[2] = math.radians(15.0)
    assert 0.03 + 0.5 * math.sin(math.radians(30.0)) > 0.17
    assert g.cap(r, 0.3, leads_rad=lead) == math.inf and g.ahead_m == math.inf
    lead[2] = math.radians(-15.0)
    g.cap(r, 0.3, leads_rad=lead)
    assert g.ahead_m == pytest.approx(0.144 + 0.5 - GUARD_FRONT_M)


class StubEstimator:
    """What the supervisor reads of the estimator, without a filter."""

    can_relocalise = False
    unmapped = ()

    def __init__(self, pose, position_sigma_m: float = 0.0):
        self.pose = pose
        self.position_sigma_m = position_sigma_m


def test_supervisor_stop_replan_and_give_up():
    asked = []

    def replan(pose, *seen):
        asked.append(pose)
        return None if len(asked) == 2 else np.column_stack([np.linspace(pose[0], 3.0, 50), np.zeros(50)])

    c = ControllerConfig(max_replans=3, rotate_first=False)
    sup = Supervisor(c, (3.0, 0.0), 0.025, 0.02, LIM, replan)
    sup.follow(straight())
    est = StubEstimator((1.0, 0.4, 0.0))
    sup.command(est.pose, 0.002)
    assert sup.gate(1.0, math.inf, math.inf) == (0.0, 0.0)  # 0.4 m off: stops at once
    assert sup.stopping and sup.events[-1].kind == "left_path"
    assert sup.settle(1.0, 0.002, 1.0, 1.0, est, 1.0, lambda: None)  # still rolling: no replan yet
    reset = []
    assert sup.settle(1.1, 0.002, 0.0, 0.0, est, 0.75, lambda: reset.append(1))  # at rest: replans
    assert asked == [est.pose] and not sup.stopping and reset == [1] and len(sup.replans) == 1
    assert sup.events[-1].kind == "replanned" and sup.follower.time_scale == 0.75
    sup.stop(event("left_path", 2.0, crosstrack_m=0.4, limit_m=0.3))
    assert not sup.settle(2.1, 0.002, 0.0, 0.0, est, 1.0, lambda: None)  # the second finds nothing
    assert sup.events[-1].kind == "replan_failed" and sup.status == "not_reached"
    # out of replans: one event, and the run ends
    sup2 = Supervisor(ControllerConfig(max_replans=0), (3.0, 0.0), 0.025, 0.02, LIM, replan)
    sup2.follow(straight())
    sup2.stop(event("left_path", 1.0, crosstrack_m=0.4, limit_m=0.3))
    assert not sup2.settle(1.0, 0.002, 0.0, 0.0, est, 1.0, lambda: None)
    assert str(sup2.events[-1]) == "stopped at t = 1.00 s after 0 replans (max_replans 0)"


def test_supervisor_reaches_or_docks_at_the_end():
    c = ControllerConfig(rotate_first=False)
    sup = Supervisor(c, (3.0, 0.0), 0.025, 0.02, LIM)
    sup.follow(straight())
    sup.follower.ghost.i = sup.follower.ghost.n  # the ghost has run the whole profile
    assert not sup.settle(5.0, 0.002, 0.0, 0.0, StubEstimator((2.99, 0.0, 0.0)), 1.0, lambda: None)
    assert sup.status == "reached" and sup.reached_at_s == pytest.approx(5.002)
    # at rest 6 cm off the goal: after DOCK_AFTER_S it turns to the goal and creeps on
    sup = Supervisor(c, (3.0, 0.0), 0.025, 0.02, LIM)
    sup.follow(straight())
    sup.follower.ghost.i = sup.follower.ghost.n
    est = StubEstimator((2.98, 0.06, 0.0))
    assert sup.settle(5.0, 0.002, 1.0, 1.0, est, 1.0, lambda: None) and not sup.docking  # 5 cm/s: rolling
    assert sup.settle(5.0 + DOCK_AFTER_S, 0.002, 0.0, 0.0, est, 1.0, lambda: None) and sup.docking
    assert sup.events[-1].kind == "docking" and sup.events[-1]["distance_m"] == pytest.approx(math.hypot(0.02, 0.06))


def test_the_goal_is_called_reached_within_the_tolerance_less_two_sigmas():
    """Tolerance 5 cm. Believing itself 2.1 cm from the goal, a robot whose position
    sigma is 0.5 cm calls it reached (5 - 2 x 0.5 = 4 cm); one whose sigma is 1.5 cm
    (2 cm) does not, and docks; with a sigma of 3 cm it asks itself for 1 cm
    (`ARRIVE_FLOOR_M`), and stands within half that (the approach's arrive). The
    report's p_leader never docks: its goal is the tolerance whatever the sigma."""
    from gaplan_mj.nav.supervisor import ARRIVE_FLOOR_M, ARRIVE_SIGMAS

    assert (ARRIVE_SIGMAS, ARRIVE_FLOOR_M) == (2.0, 0.01)

    def end(sigma_m, ctrl_type="pid"):
        sup = Supervisor(ControllerConfig(rotate_first=False, type=ctrl_type), (3.0, 0.0), 0.05, 0.02, LIM)
        sup.follow(straight())
        sup.follower.ghost.i = sup.follower.ghost.n
        est = StubEstimator((2.979, 0.0, 0.0), sigma_m)
        going = sup.settle(5.0, 0.002, 0.0, 0.0, est, 1.0, lambda: None)
        going = going and sup.settle(5.0 + DOCK_AFTER_S, 0.002, 0.0, 0.0, est, 1.0, lambda: None)
        return sup.status, sup.docking, sup.approach.arrive

    assert end(0.005) == ("reached", False, pytest.approx(0.02))
    assert end(0.015) == ("not_reached", True, pytest.approx(0.01))
    assert end(0.03) == ("not_reached", True, pytest.approx(0.005))
    assert end(0.03, "p_leader")[0] == "reached"
    # docking since 5.5 s, but standing within the tolerance ARRIVE_STALL_S on: it creeps no nearer
    from gaplan_mj.nav.supervisor import ARRIVE_STALL_S

    sup = Supervisor(ControllerConfig(rotate_first=False), (3.0, 0.0), 0.05, 0.02, LIM)
    sup.follow(straight())
    sup.follower.ghost.i = sup.follower.ghost.n
    est = StubEstimator((2.979, 0.0, 0.0), 0.03)
    t = [5.0 + k * 0.1 for k in range(int((DOCK_AFTER_S + ARRIVE_STALL_S) / 0.1) + 3)]
    going = [sup.settle(tk, 0.002, 0.0, 0.0, est, 1.0, lambda: None) for tk in t]
    assert sup.status == "reached" and going[-1] is False
    assert sup.reached_at_s == pytest.approx(5.0 + DOCK_AFTER_S + ARRIVE_STALL_S, abs=0.25)  # settled on 0.1 s steps


class SettlingStub(StubEstimator):
    """A sonar filter whose estimate, standing at the path's end, settles ``rest_s``
    after ``t0_s`` and meanwhile moves to ``pose_after`` at ``moves_at_s`` (if given)."""

    can_relocalise = True

    def __init__(self, pose, t0_s: float, rest_s: float, moves_at_s=None, pose_after=None):
        super().__init__(pose)
        self.t0, self.rest_s, self.moves_at, self.after, self.now = t0_s, rest_s, moves_at_s, pose_after, t0_s

    def settled_at_rest(self, n: int = 5) -> bool:
        return self.now - self.t0 >= self.rest_s


def at_the_end(est, t0_s, t1_s):
    """Stand at the end of a 3 m path from ``t0_s`` to ``t1_s`` (or until the run ends),
    the estimate as ``est`` gives it. Returns the supervisor."""
    sup = Supervisor(ControllerConfig(rotate_first=False), (3.0, 0.0), 0.025, 0.02, LIM)
    sup.follow(straight())
    sup.follower.ghost.i = sup.follower.ghost.n
    for k in range(int(round((t1_s - t0_s) / 0.002)) + 1):
        est.now = t = t0_s + 0.002 * k
        if getattr(est, "moves_at", None) is not None and t >= est.moves_at:
            est.pose = est.after
        sup.command(est.pose, 0.002)
        if not sup.settle(t, 0.002, 0.0, 0.0, est, 1.0, lambda: None):
            break
    return sup


def test_on_the_goal_a_sonar_filter_is_let_settle_before_the_goal_is_called_reached():
    """Stopped on the goal by its belief (1.5 cm off, inside the 2.5 cm the robot aims
    at), the robot calls it reached once its filter has settled at rest (1.0 s), or at
    the latest `GOAL_SETTLE_MAX_S` after it stopped; the estimate moving to 3.5 cm off
    meanwhile (what the walls say once every transducer reads at rest), it docks
    `DOCK_AFTER_S` later instead. Without a filter it is reached at once."""
    from gaplan_mj.nav.supervisor import GOAL_SETTLE_MAX_S

    assert GOAL_SETTLE_MAX_S == 2.5
    sup = at_the_end(SettlingStub((2.985, 0.0, 0.0), 5.0, 1.0), 5.0, 10.0)
    assert sup.status == "reached" and sup.reached_at_s == pytest.approx(6.002)
    sup = at_the_end(SettlingStub((2.985, 0.0, 0.0), 5.0, 9.0), 5.0, 10.0)
    assert sup.status == "reached" and sup.reached_at_s == pytest.approx(5.0 + 2.5 + 0.002)
    sup = at_the_end(SettlingStub((2.985, 0.0, 0.0), 5.0, 9.0, moves_at_s=6.0, pose_after=(2.965, 0.0, 0.0)), 5.0, 7.0)
    assert sup.status == "not_reached" and sup.docking
    assert sup.events[-1].kind == "docking" and sup.events[-1].t_s == pytest.approx(6.0 + DOCK_AFTER_S, abs=0.003)
    sup = at_the_end(StubEstimator((2.985, 0.0, 0.0)), 5.0, 10.0)
    assert sup.status == "reached" and sup.reached_at_s == pytest.approx(5.002)


@pytest.mark.parametrize("kind", ["pid", "rpp"])
def test_each_follower_converges_onto_a_straight_path_and_ends_there(kind):
    c = ControllerConfig(type=kind, rotate_first=False)
    f = make_follower(c, straight(), LIM)
    end, worst = drive(f, (0.0, 0.1, 0.0), 8000)  # 16 s for 3 m from 10 cm off
    assert worst < 0.01
    assert f.done
    assert math.hypot(end[0] - 3.0, end[1]) < 0.03  # rpp stops within the 0.025 m it is given


def test_p_leader_is_the_reports_slow_p_law():
    # v = Lc / 100 * d [m/s]: the ghost waits at leader_gap (0.25 m) ahead, so 0.025 m/s;
    # the crosstrack decays as the follower turns toward a leader on the path
    f = make_follower(ControllerConfig(type="p_leader"), straight(), LIM)
    _, _ = drive(f, (0.0, 0.1, 0.0), 2000)
    cmd = f.command((0.05, 0.06, 0.0), 0.002)
    assert cmd.v == pytest.approx(10.0 / 100.0 * math.hypot(f.reference_xy()[0] - 0.05, f.reference_xy()[1] - 0.06), rel=1e-9)
    end, _ = drive(f, (0.0, 0.1, 0.0), 8000)
    assert abs(end[1]) < 0.5 * 0.1


def test_rpp_curvature_regulation_by_hand():
    # on a circle the pure-pursuit arc through any point ahead on it is the circle: kappa = 1/R
    R = 0.45
    c = ControllerConfig(type="rpp", rotate_first=False)
    f = RegulatedPurePursuit(c, arc(R, math.pi), LIM)
    f.v = 0.4  # lookahead 0.6 m
    cmd = f.command((0.0, 0.0, 0.0), 0.002)
    # speed: 0.75 x R / min_radius (0.9) = 0.375, above min_speed, w = v / R
    assert cmd.v == pytest.approx(0.75 * R / 0.9, rel=2e-3)
    assert cmd.w == pytest.approx(cmd.v / R, rel=5e-3)
    # and near a wall: 0.3 m of clearance of 0.6 halves the speed on a straight
    g = RegulatedPurePursuit(c, straight(), LIM, clearance_m=lambda x, y: 0.3)
    assert g.command((0.0, 0.0, 0.0), 0.002).v == pytest.approx(0.375)
    h = RegulatedPurePursuit(c, straight(), LIM, clearance_m=lambda x, y: 0.01)
    assert h.command((0.0, 0.0, 0.0), 0.002).v == pytest.approx(0.25)  # rpp_min_speed


def test_rotation_shim_turns_in_place_first_and_the_ghost_waits():
    prof = straight()
    c = ControllerConfig(type="pid")
    f = make_follower(c, prof, LIM)
    assert isinstance(f, RotationShim)
    x, y, th = 0.0, 0.0, math.pi / 2  # facing 90 deg off the path
    first = f.command((x, y, th), 0.002)
    assert first.v == 0.0 and first.w < 0.0  # turns right, on the spot
    steps = 0
    while f.active and steps < 5000:
        cmd = f.command((x, y, th), 0.002)
        th += cmd.w * 0.002
        steps += 1
    assert not f.active and abs(th) < SHIM_EXIT_RAD + 0.01
    assert f.reference_xy() == pytest.approx((0.0, 0.0), abs=1e-3)  # the ghost waited (one step at the handover)
    # aligned at the start: the shim stands aside from the first command
    g = make_follower(c, prof, LIM)
    assert g.command((0.0, 0.0, 0.05), 0.002).v >= 0.0 and g.active is False


def test_back_up_drives_straight_back_its_distance_then_hands_over():
    prof = straight()
    c = ControllerConfig(type="pid")
    f = BackUp(make_follower(c, prof, LIM), prof, 0.05, 0.08)
    x, y, th = 0.5, 0.0, math.pi / 2  # facing 90 deg off the path: the shim will turn
    first = f.command((x, y, th), 0.002)
    assert first.v == -0.08 and first.w == 0.0 and f.active
    steps = 0
    while f.active and steps < 5000:
        cmd = f.command((x, y, th), 0.002)
        x, y = x + cmd.v * math.cos(th) * 0.002, y + cmd.v * math.sin(th) * 0.002
        steps += 1
    # backed 5 cm straight back (to within a step's 0.16 mm), then the shim turns on the spot
    assert y == pytest.approx(-0.05, abs=2e-4) and x == pytest.approx(0.5, abs=1e-12)
    nxt = f.command((x, y, th), 0.002)
    assert nxt.v == 0.0 and nxt.w < 0.0
    assert not f.done


def test_room_to_turn_and_to_back_up_by_hand():
    """Every sonar at the front centre looking ahead but one at the rear looking back:
    a reading of 0.05 m ahead puts its 30 deg arc's nearest point (at the cone's edge)
    hypot(0.16 + 0.05 cos 15, 0.05 sin 15) = 0.20870 m from the centre; one of 0.10 m
    behind lies 0.17 + 0.10 cos 15 - 0.175 = 0.09159 m behind the rear. An echo the
    filter explains lies on its lead's ray alone."""
    mounts = np.zeros((8, 3))
    mounts[:, 0] = 0.16
    mounts[7] = (-0.17, 0.0, math.pi)
    g = SonarGuard(mounts, decel_mps2=0.75, replan_distance_m=0.3)
    assert g.room_m(0.175, 0.1395, 0.189) == (math.inf, math.inf)  # nothing heard yet
    z = np.full(8, -1.0)
    z[2], z[7] = 0.05, 0.10
    g.cap(z, 0.0)
    turn, behind = g.room_m(0.175, 0.1395, 0.189)
    c15, s15 = math.cos(math.radians(15)), math.sin(math.radians(15))
    assert turn == pytest.approx(math.hypot(0.16 + 0.05 * c15, 0.05 * s15) - 0.189, abs=1e-12)
    assert behind == pytest.approx(0.17 + 0.10 * c15 - 0.175, abs=1e-12)
    leads = np.full(8, np.nan)
    leads[2] = 0.0  # the wall was met on the axis
    g.cap(z, 0.0, leads_rad=leads)
    assert g.room_m(0.175, 0.1395, 0.189)[0] == pytest.approx(0.16 + 0.05 - 0.189, abs=1e-12)


class RelocalisingStub(StubEstimator):
    """An estimator whose filter relocalises while the robot stands: its estimate has
    settled over stored sweeps holding five sweeps' worth of readings ``rest_s`` after
    the stop (t = 1 s) or the last move, whichever came later, and its search at rest
    finds where it is only then."""

    can_relocalise = True

    def __init__(self, pose, rest_s: float):
        super().__init__(pose)
        self.relocalisations, self.rest_s, self.moved_at, self.now, self.checked = 0, rest_s, 1.0, 0.0, []

    def settled_at_rest(self, n: int = 5) -> bool:
        return self.now - self.moved_at >= self.rest_s

    def relocalise_wide(self, was_tracking: bool):
        self.checked.append(self.now)
        return self.settled_at_rest(), False  # on too few sweeps the search finds nothing


def test_a_relocalisation_while_standing_restarts_the_wait_at_rest():
    """Stopped at t = 1 s, the filter relocalises at 2 s (and drops its sweeps, which
    take 1.6 s to fill again). The wait at rest (at most `REST_SWEEPS_WAIT_S`) counts from
    the move, not from the stop: the check comes at 3.6 s, on a full store, and it
    replans; counted from the stop it came at 3.5 s on too few and ended the run."""
    from gaplan_mj.nav.supervisor import REST_SWEEPS_WAIT_S

    assert 1.6 < REST_SWEEPS_WAIT_S and 1.0 + REST_SWEEPS_WAIT_S < 2.0 + 1.6
    sup = Supervisor(ControllerConfig(max_replans=3, rotate_first=False), (3.0, 0.0), 0.025, 0.02, LIM,
                     lambda pose, *seen: np.column_stack([np.linspace(pose[0], 3.0, 50), np.zeros(50)]))
    sup.follow(straight())
    est = RelocalisingStub((1.0, 0.0, 0.0), rest_s=1.6)
    sup.stop(event("left_path", 1.0, crosstrack_m=0.4, limit_m=0.3))
    assert sup.settle(1.0, 0.002, 1.0, 1.0, est, 1.0, lambda: None)  # still rolling
    for k in range(int(round(4.0 / 0.002))):  # 1.0 .. 5.0 s at rest
        est.now = t = 1.0 + 0.002 * (k + 1)
        if abs(t - 2.0) < 1e-9:
            est.relocalisations, est.moved_at = 1, t
        assert sup.settle(t, 0.002, 0.0, 0.0, est, 1.0, lambda: None), sup.events[-1]
        if est.checked:
            break
    assert est.checked == [pytest.approx(3.6, abs=0.003)]
    assert len(sup.replans) == 1 and sup.events[-1].kind == "replanned"
