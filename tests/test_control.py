"""Controllers and odometry against hand computations; commanded speeds in MuJoCo."""

import math

import mujoco
import numpy as np
import pytest

from gaplan_mj.config import ControllerConfig
from gaplan_mj.nav.control import TICK_M, Ghost, GoalApproach, Odometry, PathTracker, PLeaderController
from gaplan_mj.nav.drive import RateLimiter, WheelPID, wheel_targets
from gaplan_mj.grid.maps import OccupancyGrid
from gaplan_mj.sim.scene import build_scene
from gaplan_mj.nav.profile import Limits, profile


def test_wheel_targets_by_hand():
    # v = 0.3 m/s, w = 0.5 rad/s, track 0.1818 m, r = 0.05 m: (0.3 -/+ 0.04545) / 0.05
    left, right = wheel_targets(0.3, 0.5)
    assert left == pytest.approx(5.0910, abs=1e-4) and right == pytest.approx(6.9090, abs=1e-4)


def test_odometry_quantised_straight_and_turn():
    od = Odometry((0.0, 0.0, 0.0))
    od.update(0.0, 0.0)
    phi = 1.0 / 0.05  # one metre of wheel travel
    od.update(phi, phi)
    ticks = math.floor(1.0 / TICK_M)
    assert od.x == pytest.approx(ticks * TICK_M, abs=1e-12) and od.y == 0.0 and od.th == 0.0
    od2 = Odometry((0.0, 0.0, 0.0))
    od2.update(0.0, 0.0)
    quarter = 0.5 * math.pi * 0.1818 / 2 / 0.05  # spin in place by 90 degrees
    od2.update(-quarter, quarter)
    assert od2.th == pytest.approx(math.pi / 2, abs=2 * TICK_M / 0.1818)
    assert math.hypot(od2.x, od2.y) < 1e-3


def test_min_time_of_a_straight_line_is_the_trapezoid():
    L = 3.0
    prof = profile(np.array([[0.0, 0.0], [L, 0.0]]), Limits(v_max=0.75, accel=0.3, decel=0.75), ds_m=0.001)
    # accelerate 0.3 m/s^2 to 0.75 (0.9375 m), cruise, brake 0.75 m/s^2 (0.375 m)
    expect = 0.75 / 0.3 + (L - 0.9375 - 0.375) / 0.75 + 0.75 / 0.75
    assert prof.min_time_s == pytest.approx(expect, rel=2e-3)


def test_profile_respects_the_rotational_limit_on_an_arc():
    a = np.linspace(0, math.pi, 400)
    arc = np.column_stack([np.cos(a), np.sin(a)]) * 0.5  # radius 0.5 m: w = v / 0.5
    prof = profile(arc, Limits())
    mid = len(prof.v_mps) // 2
    assert prof.v_mps[mid] * abs(prof.kappa[mid]) <= 0.87 + 1e-6
    assert prof.v_mps[mid] == pytest.approx(min(0.87 * 0.5, math.sqrt(0.3 * 0.5)), rel=0.02)


def test_p_leader_equations_in_aria_units():
    prof = profile(np.array([[0.0, 0.0], [2.0, 0.0]]), Limits())
    ctl = PLeaderController(ControllerConfig(type="p_leader"), prof, Limits())
    # leader at (1, 0): set the ghost's clock to when the profile reaches s = 1 m; the
    # follower at (0, 0.5) facing +x lags by 1 m, beyond the gap, so the ghost waits there
    ctl.ghost.tau = float(np.interp(1.0, prof.s_m, prof.t_s))
    ctl.ghost.s_m = 1.0
    cmd = ctl.command((0.0, 0.5, 0.0), 0.002)
    d_mm = math.hypot(1000.0, 500.0)
    bearing_deg = math.degrees(math.atan2(-500.0, 1000.0))
    assert cmd.v == pytest.approx(d_mm / 100 * 10.0 / 1000.0)  # lvel = |F| Lc, F = dist / 100 in mm -> m/s
    assert math.degrees(cmd.w) == pytest.approx(bearing_deg * 0.5)  # rotvel = alpha_f Rc in deg/s


def test_rate_limiter_ramps():
    rl = RateLimiter(Limits())
    v, _ = rl(10.0, 0.0, 0.1)
    assert v == pytest.approx(0.03)  # 0.3 m/s^2 for 0.1 s
    for _ in range(100):
        v, w = rl(10.0, 10.0, 0.1)
    assert (v, w) == (pytest.approx(0.75), pytest.approx(0.87))


def drive(v_cmd, w_cmd, seconds=4.0):
    """Open-field run with the inner wheel loop only; returns the true speeds over the last second."""
    grid = OccupancyGrid(np.zeros((200, 200), np.int8), 0.05)
    m = build_scene(grid, np.array([5.0, 5.0]), 0.0).model
    d = mujoco.MjData(m)
    cfg = ControllerConfig()
    pl, pr = WheelPID(cfg.wheel_kp, cfg.wheel_ki, 0.0, 0.3), WheelPID(cfg.wheel_kp, cfg.wheel_ki, 0.0, 0.3)
    rl = RateLimiter(Limits())
    ql, qr = m.joint("left_wheel").dofadr[0], m.joint("right_wheel").dofadr[0]
    n = int(seconds / m.opt.timestep)
    xs = []
    for k in range(n):
        v, w = rl(v_cmd, w_cmd, m.opt.timestep)
        tl, tr = wheel_targets(v, w)
        d.ctrl[0] = pl(tl, d.qvel[ql], m.opt.timestep)
        d.ctrl[1] = pr(tr, d.qvel[qr], m.opt.timestep)
        mujoco.mj_step(m, d)
        if k >= n - int(1.0 / m.opt.timestep):
            q = d.qpos[3:7]
            xs.append((d.qpos[0], d.qpos[1], math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))))
    xs = np.array(xs)
    dist = np.linalg.norm(xs[-1, :2] - xs[0, :2])
    turn = np.unwrap(xs[:, 2])
    return dist / (len(xs) - 1) / m.opt.timestep, (turn[-1] - turn[0]) / (len(xs) - 1) / m.opt.timestep


def test_straight_line_speed_matches_command():
    v, w = drive(0.5, 0.0)
    assert v == pytest.approx(0.5, rel=0.02) and abs(w) < 0.01


def test_spin_in_place_matches_command():
    v, w = drive(0.0, 0.6)
    assert w == pytest.approx(0.6, rel=0.02) and v < 0.01


def test_wheel_targets_with_learnt_scales():
    # a left wheel 10 % large needs 10 % less spin for the same travel
    tl, tr = wheel_targets(0.5, 0.0, scale_l=1.1)
    assert tl == pytest.approx(0.5 / (0.05 * 1.1)) and tr == pytest.approx(0.5 / 0.05)


def test_goal_approach_by_hand():
    ga = GoalApproach((0.1, 0.0))
    assert ga.command((0.0, 0.0, 0.0)) == pytest.approx((0.08, 0.0))  # ahead: 0.8 * 0.1 m
    assert ga.command((0.2, 0.0, 0.0)) == pytest.approx((-0.08, 0.0))  # behind: back onto it
    v, w = ga.command((0.1, -0.1, 0.0))  # beside: turn first
    assert v == 0.0 and w == pytest.approx(1.5 * math.pi / 2)
    assert GoalApproach((5.0, 0.0)).command((0.0, 0.0, 0.0))[0] == pytest.approx(0.1)  # capped


def test_ghost_speed_scales_time():
    prof = profile(np.column_stack([np.linspace(0, 3, 301), np.zeros(301)]), Limits())
    full, half = Ghost(prof), Ghost(prof)
    half.speed = 0.5
    for _ in range(500):
        full.advance(0.002, 0.0)
    for _ in range(1000):
        half.advance(0.002, 0.0)
    assert half.s_m == pytest.approx(full.s_m, abs=1e-9)  # 2 s at half speed = 1 s planned
    assert half.v_mps == pytest.approx(0.5 * full.v_mps, abs=1e-9)


def test_the_truths_tracker_finds_a_path_that_doubles_back():
    """A path out 2 m along y = 0, up 1 m and back along y = 1 (a replanned path that
    goes round a box and back past where it began). A robot first at the start, then
    on the way back at (0.2, 1.0): the local search, from the start, stops on the way
    out and counts it 1 m off; the truth's tracker (reacquiring beyond 0.1 m) finds the
    way back and counts 0, as the nearest point of the path says."""
    from gaplan_mj.nav.control import PathTracker
    from gaplan_mj.nav.supervisor import TRUTH_REACQUIRE_M

    u = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    prof = profile(u, Limits())
    local, truth = PathTracker(prof), PathTracker(prof, reacquire_m=TRUTH_REACQUIRE_M)
    for tr in (local, truth):
        assert abs(tr.locate(0.0, 0.0)[1]) < 1e-6
    s_l, ct_l, _, _ = local.locate(0.2, 1.0)
    s_t, ct_t, _, _ = truth.locate(0.2, 1.0)
    assert abs(ct_l) == pytest.approx(1.0, abs=0.02) and s_l < 0.5
    assert abs(ct_t) < 0.02 and s_t == pytest.approx(prof.s_m[-1] - 0.2, abs=0.05)
    # on the path, the two agree to the float (the reacquiring search is not asked)
    for p in ((0.5, 0.05), (1.2, -0.03)):
        a, b = PathTracker(prof), PathTracker(prof, reacquire_m=TRUTH_REACQUIRE_M)
        assert a.locate(*p) == b.locate(*p)


def test_docking_stands_within_its_arrival_distance():
    """The creep onto the goal stands within ``arrive_m``: nearer, the bearing to the goal
    is the estimate's noise (s1 with the cone spun on the spot for 25 s, the goal 0-5 mm
    off by its belief, never at rest to be called reached). Outside it, v = min(0.1,
    0.8 d) cos(bearing) and w = 1.5 bearing, as before."""
    ga = GoalApproach((0.0, 0.0), arrive_m=0.0125)
    assert ga.command((0.006, 0.009, 1.0)) == (0.0, 0.0)  # 1.08 cm: stands, whatever the bearing
    v, w = ga.command((-0.02, 0.0, 0.5))  # 2 cm behind, facing 0.5 rad off
    assert v == pytest.approx(0.8 * 0.02 * math.cos(0.5)) and w == pytest.approx(-1.5 * 0.5)


def _limiter_by_min_max(state, L, v, w, dt):
    """`RateLimiter` as it was written with min and max, for the bit-for-bit check."""
    v = max(-L.v_max, min(L.v_max, v))
    w = max(-L.w_max, min(L.w_max, w))
    up = L.accel if abs(v) > abs(state[0]) else L.decel
    state[0] += max(-up * dt, min(up * dt, v - state[0]))
    upw = L.w_accel if abs(w) > abs(state[1]) else L.w_decel
    state[1] += max(-upw * dt, min(upw * dt, w - state[1]))
    return state[0], state[1]


def _pid_by_min_max(state, kp, ki, lim, target, measured, dt):
    """`WheelPID` (kd = 0) as it was written with min and max."""
    e = target - measured
    u = kp * e + state[0] + 0.0
    if -lim < u < lim or (u >= lim and e < 0) or (u <= -lim and e > 0):
        state[0] += ki * e * dt
        state[0] = max(-lim, min(lim, state[0]))
    return max(-lim, min(lim, kp * e + state[0] + 0.0))


def test_the_drive_loops_clamps_are_min_and_max_to_the_bit():
    # the clamps are written as comparisons for speed (README, "Simulation speed"):
    # the same floats as min / max, signed zeros, limits met exactly and NaN included
    rng = np.random.default_rng(7)
    L = Limits()
    rl, ref = RateLimiter(L), [0.0, 0.0]
    pid, ref_i = WheelPID(0.05, 0.4, 0.0, 0.3), [0.0]
    specials = [0.0, -0.0, L.v_max, -L.v_max, L.w_max, -L.w_max, math.nan, math.inf, -math.inf]
    for k in range(20_000):
        v = specials[k % len(specials)] if k % 7 == 0 else float(rng.normal(0.0, 1.0))
        w = specials[(k // 7) % len(specials)] if k % 5 == 0 else float(rng.normal(0.0, 1.5))
        got, want = rl(v, w, 0.002), _limiter_by_min_max(ref, L, v, w, 0.002)
        assert [math.copysign(1.0, x) for x in got] == [math.copysign(1.0, x) for x in want] and got == want, (k, v, w)
        target, measured = float(rng.normal(0.0, 8.0)), float(rng.normal(0.0, 8.0))
        if k % 11 == 0:
            target = measured + (0.3 / 0.05 if k % 2 else -0.3 / 0.05)  # the torque limit met exactly
        t, t_ref = pid(target, measured, 0.002), _pid_by_min_max(ref_i, 0.05, 0.4, 0.3, target, measured, 0.002)
        assert t == t_ref and math.copysign(1.0, t) == math.copysign(1.0, t_ref) and pid.i == ref_i[0], k


def test_the_trackers_written_out_search_is_the_method_calls_to_the_bit():
    # `PathTracker.locate` writes its squared distances out (every step, twice): the
    # same index, crosstrack and arc length as the search by `_d2`, clamped by min / max
    t = np.linspace(0.0, 2.0 * np.pi, 400)
    prof = profile(np.column_stack([2.0 * np.cos(t), np.sin(2.0 * t)]), Limits())
    tr, ref = PathTracker(prof), PathTracker(prof)
    rng = np.random.default_rng(3)
    for k in range(3000):
        s_true = (k % 1500) / 1500.0 * prof.s_m[-1]
        j = int(np.searchsorted(prof.s_m, s_true).clip(0, len(prof.s_m) - 1))
        px, py = (prof.xy_m[j] + rng.normal(0.0, 0.05, 2)).tolist()
        i, d = ref.i, ref._d2(ref.i, px, py)
        while i + 1 < ref.n and ref._d2(i + 1, px, py) <= d:
            i, d = i + 1, ref._d2(i + 1, px, py)
        while i > 0 and ref._d2(i - 1, px, py) < d:
            i, d = i - 1, ref._d2(i - 1, px, py)
        ref.i = i
        h = ref.h[i]
        ex, ey = px - ref.x[i], py - ref.y[i]
        along = ex * math.cos(h) + ey * math.sin(h)
        s_m = min(max(i * ref.ds + along, 0.0), (ref.n - 1) * ref.ds)
        want = (s_m, -ex * math.sin(h) + ey * math.cos(h), h, ref.k[i])
        got = tr.locate(px, py)
        assert got == want and tr.i == ref.i, (k, got, want)
