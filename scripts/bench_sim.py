"""Tracking figures (MuJoCo issue): s1-s3 under `pid` and `p_leader`, the 30 m depot
errand, simulation speed against the model's bare stepping rate; `pid` with the sonar
localisation (the default) and with dead reckoning alone, side by side.

    python scripts/bench_sim.py [--out runs/bench_sim.json]

Recording off: the figures are for the closed loop itself.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import mujoco
import numpy as np

from gaplan_mj.config import load_scenario
from gaplan_mj.planner.search import plan
from gaplan_mj.planner.problem import build_problem
from gaplan_mj.sim.scene import build_scene
from gaplan_mj.sim import simulate

ROOT = Path(__file__).resolve().parents[1]


def drive(name, overrides=()):
    scn = load_scenario(ROOT / "scenarios" / f"{name}.yaml", list(overrides))
    pb = build_problem(scn)
    pr = plan(pb, scn.planner, np.random.default_rng(scn.planner.seed), keep_population=False)
    t = time.perf_counter()
    r = simulate(scn, pb.cspace, pr.path_xy_m, pb.goal_xy_m)
    wall = time.perf_counter() - t  # includes building the scene
    return {"status": r.status, "reach_time_s": r.reach_time_s, "min_time_s": r.min_time_s,
            "bound_s": 1.3 * r.min_time_s + 2.0, "time_ratio": (r.reach_time_s or np.nan) / r.min_time_s,
            "collisions": r.collisions, "max_crosstrack_m": r.max_crosstrack_m, "rms_crosstrack_m": r.rms_crosstrack_m,
            "final_distance_m": r.final_distance_m, "odometry_drift_m": r.odometry_drift_m, "min_clearance_m": r.min_clearance_m,
            "max_pose_error_m": r.max_pose_error_m, "pose_error_m": r.pose_error_m,
            "sim_time_s": r.sim_time_s, "loop_wall_s": r.wall_time_s, "realtime_factor": r.realtime_factor,
            "realtime_factor_with_scene_build": r.sim_time_s / wall, "path_length_m": pr.length_m}, pb


def bare_rate(pb, seconds=5.0):
    """Steps per second of the compiled scene alone, no controller, sensors on as compiled."""
    sc = build_scene(pb.grid, pb.start_xy_m, 0.0)
    m, d = sc.model, mujoco.MjData(sc.model)
    out = {}
    for label, flags in (("sensors_every_step", 0), ("sensors_off", int(mujoco.mjtDisableBit.mjDSBL_SENSOR))):
        m.opt.disableflags = flags
        n = int(seconds / m.opt.timestep)
        t = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(m, d)
        out[label] = n / (time.perf_counter() - t)
    out["wall_geoms"] = len(sc.walls_xyxy_m)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path)
    ap.add_argument("--skip-p-leader", action="store_true")
    args = ap.parse_args()
    res = {"pid": {}, "pid_dead_reckoning": {}, "p_leader": {}, "bare_steps_per_s": {}}
    for name in ("s1", "s2", "s3"):
        res["pid"][name], pb = drive(name)
        print("pid", name, json.dumps(res["pid"][name]), flush=True)
        res["pid_dead_reckoning"][name], _ = drive(name, ["controller.localisation=none"])
        print("pid, dead reckoning", name, json.dumps(res["pid_dead_reckoning"][name]), flush=True)
        if not args.skip_p_leader:
            res["p_leader"][name], _ = drive(name, ["controller.type=p_leader", "sim.max_time=900"])
            print("p_leader", name, json.dumps(res["p_leader"][name]), flush=True)
        res["bare_steps_per_s"][name] = bare_rate(pb)
    res["depot_30m"], pb = drive("depot_30m")
    res["depot_30m_dead_reckoning"], _ = drive("depot_30m", ["controller.localisation=none"])
    res["bare_steps_per_s"]["depot_30m"] = bare_rate(pb)
    print("depot_30m", json.dumps(res["depot_30m"]))
    print("bare", json.dumps(res["bare_steps_per_s"]))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
