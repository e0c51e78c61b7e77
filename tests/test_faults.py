"""Faults act in the simulated world or sensors, never in the controller's belief.

These guard README's fault table, which is measured with ideal sensors
(``robot.sensors.ideal: true``: every sonar every tick, exact); the table with the
realistic defaults is `scripts/bench_faults.py`'s and README says where it differs."""

import math

import numpy as np
import pytest

from conftest import SCENARIOS
from gaplan_mj.config import load_scenario
from gaplan_mj.nav.control import TICK_M, Odometry
from gaplan_mj.planner.search import plan
from gaplan_mj.planner.problem import build_problem
from gaplan_mj.run import plan_and_drive
from gaplan_mj.sim import simulate


IDEAL = "robot.sensors.ideal=true"


def run(name, overrides):
    """Plan and drive as the CLI does (replanning included), with ideal sensors."""
    return plan_and_drive(load_scenario(SCENARIOS / f"{name}.yaml", [IDEAL, *overrides]))[2]


#: The robustness issue's magnitudes, each alone.
SPEC_FAULTS = {
    "odometry_error_0.0075": "faults.odometry_error=0.0075",
    "wheel_radius_+5%": "faults.wheel_radius_error=0.05",
    "wheel_radius_-5%": "faults.wheel_radius_error=-0.05",
    "floor_friction_0.3": "faults.floor_friction=0.3",
    "shove_2Ns": "faults.push={time_s: 5.0, impulse_Ns: [0.0, 2.0]}",
    "sonar_noise_0.02": "faults.sonar_noise_m=0.02",
}


@pytest.mark.parametrize("name", ["s1", "s2", "s3"])
@pytest.mark.parametrize("fault", list(SPEC_FAULTS))
def test_each_fault_alone_is_survived(fault, name):
    r = run(name, [SPEC_FAULTS[fault]])
    assert r.status == "reached", r.events
    assert r.collisions == 0 and r.final_distance_m <= 0.05
    assert r.min_clearance_m > 0.18  # never touched a wall


def test_localisation_learns_the_wrong_wheel_and_odometry_alone_does_not():
    # both headings learn the wheel: the gyro's from the wheels' own turn
    # against the gyro's, the encoders' from the sonars
    got = {}
    for heading in ("gyro", "encoders"):
        got[heading] = r = run("s1", ["faults.wheel_radius_error=0.05", f"controller.heading_source={heading}"])
        assert r.wheel_scales[0] == pytest.approx(1.05, abs=0.005)
        assert r.wheel_scales[1] == pytest.approx(1.0, abs=0.005)
        assert r.max_pose_error_m < 0.02
    # the encoders' odometry alone drifts over a metre; with the gyro's heading, a
    # sixth of that (0.17 m: the wheel's travel is still 5 % long)
    assert got["encoders"].odometry_drift_m > 1.0 and got["gyro"].odometry_drift_m < 0.25 * got["encoders"].odometry_drift_m
    bare = run("s1", ["faults.wheel_radius_error=0.05", "controller.localisation=none", "controller.heading_source=encoders"])
    assert bare.status != "reached"
    # lost, it is still stopped by the sonar guard before a wall, never driven into one
    assert bare.collisions == 0 and bare.guard_stops >= 1


def test_thrown_off_the_path_it_replans_and_reaches():
    r = run("s2", ["faults.push={time_s: 5.0, impulse_Ns: [0.0, -4.5]}"])
    # thrown towards the partition, it is either more than replan_distance off the path
    # or held by the sonar guard well off it (at -4 N s it now stays within 0.26 m of
    # the path and steers back without replanning)
    assert any(e.kind == "left_path" or (e.kind == "guard_stop" and "off its path" in e["held"]) for e in r.events)
    assert len(r.replans) >= 1 and r.status == "reached" and r.collisions == 0
    t, path = r.replans[0]
    assert t > 5.0 and np.linalg.norm(path[-1] - r.log.true_pose[-1, :2]) < 0.06  # planned to the goal
    again = run("s2", ["faults.push={time_s: 5.0, impulse_Ns: [0.0, -4.5]}"])  # the same seed, the same run
    assert again.events == r.events and np.array_equal(again.log.true_pose, r.log.true_pose)


def test_odometry_scale_error_by_hand():
    od = Odometry((0.0, 0.0, 0.0), scale_dist=1.0075)
    od.update(0.0, 0.0)
    od.update(1.0 / 0.05, 1.0 / 0.05)
    assert od.x == pytest.approx(1.0075 * math.floor(1.0 / TICK_M) * TICK_M)


def test_odometry_error_shows_as_drift():
    # MobileSim's error is in the encoders' readings: their heading drifts with it, the
    # gyro's does not
    enc = ["controller.heading_source=encoders"]
    clean = run("s3", enc)
    faulty = run("s3", ["faults.odometry_error=0.0075", *enc])
    assert faulty.odometry_drift_m > 3 * clean.odometry_drift_m
    assert run("s3", ["faults.odometry_error=0.0075", "controller.heading_source=gyro"]).odometry_drift_m < faulty.odometry_drift_m


def test_shove_moves_the_robot_and_truth_recovers():
    r = run("s3", ["controller.pose_source=truth", "faults.push={time_s: 2.0, impulse_Ns: [0.0, -3.0]}"])
    assert any(e.kind == "shoved" for e in r.events)
    assert r.max_crosstrack_m > 0.02  # the shove showed
    assert r.status == "reached" and r.collisions == 0


def run_no_replan(name, overrides):
    scn = load_scenario(SCENARIOS / f"{name}.yaml", [IDEAL, *overrides])
    pb = build_problem(scn)
    rng = np.random.default_rng(scn.planner.seed)
    pr = plan(pb, scn.planner, rng, keep_population=False)
    return simulate(scn, pb.cspace, pr.path_xy_m, pb.goal_xy_m, rng=rng)


def test_leaving_the_path_stops_safely():
    r = run_no_replan("s3", ["controller.pose_source=truth", "faults.push={time_s: 2.0, impulse_Ns: [0.0, -12.0]}"])
    assert r.status == "not_reached" and r.collisions == 0
    t_stop = next(e.t_s for e in r.events if e.kind == "left_path")
    after = r.log.v_cmd_mps[r.log.t_s > t_stop]
    assert (np.diff(after) <= 1e-12).all() and after[-1] < 0.05  # ramps down, never drives on


def test_sonar_noise_is_on_the_readings():
    # without localisation the noisy sonar cannot steer the robot: same path, same pose
    a = run("s3", ["controller.localisation=none"])
    b = run("s3", ["faults.sonar_noise_m=0.05", "controller.localisation=none"])
    n = min(len(a.log.t_s), len(b.log.t_s)) // 4  # before the paths could diverge
    da = a.log.sonar_m[:n]
    db = b.log.sonar_m[:n]
    both = (da > 0) & (db > 0) & (da < 4.5)
    assert 0.03 < np.std((db - da)[both]) < 0.08


#: These scenarios were staged on the route-seeded paths (the box on s2's path, the
#: shove where s1 passes a wall): they keep those paths, so the fault lands where it
#: was staged. The taut paths face the same faults in `test_each_fault_alone_is_survived`.
STAGED = ["planner.taut=false", "planner.mutation_rate=0.25", "planner.mutation_width_m=0.08", "planner.min_generations=25"]


def test_gyro_heading_survives_the_shove_that_encoders_do_not():
    shove = "faults.push={time_s: 5.0, impulse_Ns: [0.0, 2.0]}"
    bare = "controller.localisation=none"
    enc = run("s1", [shove, bare, "controller.heading_source=encoders", *STAGED])
    gyro = run("s1", [shove, bare, "controller.heading_source=gyro", *STAGED])
    assert enc.status != "reached"
    assert gyro.status == "reached" and gyro.collisions == 0
    assert run("s3", ["controller.heading_source=encoders"]).status == "reached"


def test_kidnapped_it_stops_finds_itself_and_replans():
    # carried 0.5 m and turned 90 degrees at rest: nothing but the sonars can tell
    r = run("s1", ["faults.kidnap={time_s: 5.0, offset: [0.5, 0.0, 90.0]}"])
    assert any(e.kind == "kidnapped" for e in r.events)
    assert any(e.kind == "localisation_untrusted" and e["why"].startswith("lost") for e in r.events)
    t = next(e.t_s for e in r.events if e.kind == "relocalised")
    k = int(np.searchsorted(r.log.t_s, t, side="right"))  # the first sweep after it
    assert np.hypot(*(r.log.est_pose[k, :2] - r.log.true_pose[k, :2])) < 0.03  # found where it truly was
    assert len(r.replans) >= 1 and r.status == "reached" and r.collisions == 0


def test_learnt_wheels_also_drive_the_robot():
    # +-10 %: the body rolls 1.6 degrees and the side sonars meet the floor at 3 m; the
    # filter leaves them out, learns the wheel, and the commands use what it learnt
    for e, k in ((0.1, 1.1), (-0.1, 0.9)):
        r = run("s3", [f"faults.wheel_radius_error={e}", *STAGED])
        assert r.status == "reached" and r.collisions == 0
        assert r.wheel_scales[0] == pytest.approx(k, abs=0.005)
        assert r.max_crosstrack_m < 0.02


def test_an_estimate_no_wheel_could_give_stops_the_robot():
    # at -20 % the robot rocks onto its anti-tip skid and the right wheel lifts: no
    # wheel scale explains that, and it must stop, not drive on
    r = run("s1", ["faults.wheel_radius_error=-0.2"])
    assert any(e.kind == "localisation_untrusted" and "left the physical range" in e["why"] for e in r.events)
    assert r.status == "not_reached" and r.collisions == 0 and not r.replans


def test_on_ice_it_feels_the_slip_and_slows():
    r = run("s1", ["faults.floor_friction=0.05", *STAGED])
    assert any(e.kind == "wheel_slip" for e in r.events)
    assert r.status == "reached" and r.collisions == 0
    # it drove slower than planned, on a profile the slip check slowed: 1.45 times the
    # plan's time (1.56 before readings another face explains were left out, which
    # steadies the sliding robot's estimate); the profile is slowed to 0.75 at a slip
    assert min(e["speed"] for e in r.events if e.kind == "wheel_slip") <= 0.75
    assert r.reach_time_s > 1.35 * r.min_time_s


def test_a_box_the_map_does_not_hold_is_gone_round():
    box = (5.1, 8.6, 5.5, 9.0)  # on s2's path, past the partition
    r = run("s2", [f"faults.obstacles=[[{box[0]}, {box[1]}, {box[2]}, {box[3]}]]", *STAGED])
    assert r.status == "reached" and r.collisions == 0
    assert r.guard_stops >= 1 and len(r.replans) >= 1
    assert any(e.kind == "marking_unmapped" for e in r.events)
    xy = r.log.true_pose[:, :2]
    dx = np.maximum(np.maximum(box[0] - xy[:, 0], xy[:, 0] - box[2]), 0.0)
    dy = np.maximum(np.maximum(box[1] - xy[:, 1], xy[:, 1] - box[3]), 0.0)
    assert np.hypot(dx, dy).min() > 0.16  # the axle centre stayed a body's front away
    # the first replan goes round what the sonars saw of it (its south-west face), not
    # along the path it was stopped on
    _, path = r.replans[0]
    plain = run("s2", [])
    off = np.hypot(*(path[:, None, :] - plain.log.true_pose[None, :, :2]).transpose(2, 0, 1)).min(axis=1)
    assert off.max() > 0.3


@pytest.mark.parametrize("cone_deg", [0.0, 30.0])
def test_stopped_short_of_the_box_it_backs_up_before_turning_round_it(cone_deg):
    # realistic sensors with one ray per sonar: the guard stops the robot 2-3 cm short
    # of the staged box, less than its corners need to turn; it backs up first, and
    # turns and drives round untouched (it touched twice turning on the spot before it
    # could back up). Across the 30 deg cone (the default) the box is heard sooner and
    # the robot stops with room to turn: untouched, with no need to back up.
    scn = load_scenario(SCENARIOS / "s2.yaml", ["faults.obstacles=[[5.1, 8.6, 5.5, 9.0]]", *STAGED,
                                                 f"robot.sensors.sonar_cone_deg={cone_deg}"])
    r = plan_and_drive(scn)[2]
    backs = [e for e in r.events if e.kind == "backing_up"]
    assert r.status == "reached" and r.collisions == 0 and r.guard_stops >= 1
    if cone_deg > 0.0:
        assert not backs
        return
    assert backs and all(0.0 < e["distance_m"] <= 0.15 and e["room_m"] < 0.03 for e in backs)
    assert all(abs(e["room_m"] + e["distance_m"] - 0.03) < 1e-9 for e in backs)
