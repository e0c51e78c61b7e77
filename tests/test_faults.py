"""Faults act in the simulated world or sensors, never in the controller's belief."""

import math

import numpy as np
import pytest

from conftest import SCENARIOS
from gaplan_mj.config import load_scenario
from gaplan_mj.control import TICK_M, Odometry
from gaplan_mj.planner import plan
from gaplan_mj.problem import build_problem
from gaplan_mj.sim import simulate


def run(name, overrides):
    scn = load_scenario(SCENARIOS / f"{name}.yaml", overrides)
    pb = build_problem(scn)
    rng = np.random.default_rng(scn.planner.seed)
    pr = plan(pb, scn.planner, rng, keep_population=False)
    return simulate(scn, pb.cspace, pr.path_xy_m, pb.goal_xy_m, rng=rng)


def test_odometry_scale_error_by_hand():
    od = Odometry((0.0, 0.0, 0.0), scale_dist=1.0075)
    od.update(0.0, 0.0)
    od.update(1.0 / 0.05, 1.0 / 0.05)
    assert od.x == pytest.approx(1.0075 * math.floor(1.0 / TICK_M) * TICK_M)


def test_odometry_error_shows_as_drift():
    clean = run("s3", [])
    faulty = run("s3", ["faults.odometry_error=0.0075"])
    assert faulty.odometry_drift_m > 3 * clean.odometry_drift_m


def test_shove_moves_the_robot_and_truth_recovers():
    r = run("s3", ["controller.pose_source=truth", "faults.push={time_s: 2.0, impulse_Ns: [0.0, -3.0]}"])
    assert any("shoved" in e for e in r.events)
    assert r.max_crosstrack_m > 0.02  # the shove showed
    assert r.status == "reached" and r.collisions == 0


def test_leaving_the_path_stops_safely():
    r = run("s3", ["controller.pose_source=truth", "faults.push={time_s: 2.0, impulse_Ns: [0.0, -12.0]}"])
    assert r.status == "not_reached" and r.collisions == 0
    assert any("left the path" in e for e in r.events)
    t_stop = float(next(e for e in r.events if "left the path" in e).split("t = ")[1].split(" s")[0])
    after = r.log.v_cmd_mps[r.log.t_s > t_stop]
    assert (np.diff(after) <= 1e-12).all() and after[-1] < 0.05  # ramps down, never drives on


def test_sonar_noise_is_on_the_readings():
    a = run("s3", [])
    b = run("s3", ["faults.sonar_noise_m=0.05"])
    n = min(len(a.log.t_s), len(b.log.t_s)) // 4  # before the paths could diverge
    da = a.log.sonar_m[:n]
    db = b.log.sonar_m[:n]
    both = (da > 0) & (db > 0) & (da < 4.5)
    assert 0.03 < np.std((db - da)[both]) < 0.08


def test_gyro_heading_survives_the_shove_that_encoders_do_not():
    shove = "faults.push={time_s: 5.0, impulse_Ns: [0.0, 2.0]}"
    enc = run("s1", [shove])
    gyro = run("s1", [shove, "controller.heading_source=gyro"])
    assert enc.status != "reached"
    assert gyro.status == "reached" and gyro.collisions == 0
    assert run("s3", ["controller.heading_source=gyro"]).status == "reached"
