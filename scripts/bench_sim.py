"""Tracking and simulation speed, each row beside its ceiling: the closed loop (recording
off) against bare stepping of the very scene it drives in (the same compiled walls,
the wall pool on big maps, sensors on the loop's ticks, no controller), measured in
turn in one run so that a shared machine's drift moves both.

    python scripts/bench_sim.py [--reps 3] [--quick] [--out docs/results/bench_sim.json]

Rows: s1-s3 under ``pid`` with the sonar EKF (the default), with dead reckoning, and
under ``p_leader``; the depot errand (``scenarios/depot_30m.yaml``); the longest fixed
pair of each shared map (``scenarios/benchmark_pairs.yaml``: the ROS SLAM maps and
the MovingAI maps). Real-time factors are medians of ``--reps``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np
import yaml

from gaplan_mj.benchmark import fixed_pair
from gaplan_mj.config import load_scenario, parse_scenario
from gaplan_mj.planner.problem import build_problem
from gaplan_mj.planner.search import plan
from gaplan_mj.sim import mujoco_senses, simulate, start_yaw, world_scene
from gaplan_mj.sim.plant import Plant
from gaplan_mj.nav.profile import limits_from, profile

ROOT = Path(__file__).resolve().parents[1]
SC = ROOT / "scenarios"


def cases(quick: bool):
    for k in ("s1", "s2", "s3"):
        yield f"{k} pid", load_scenario(SC / f"{k}.yaml")
        if not quick:
            yield f"{k} pid dead reckoning", load_scenario(SC / f"{k}.yaml", ["controller.localisation=none"])
            yield f"{k} p_leader", load_scenario(SC / f"{k}.yaml", ["controller.type=p_leader", "sim.max_time=900"])
    yield "depot_30m pid", load_scenario(SC / "depot_30m.yaml")
    pairs = yaml.safe_load((SC / "benchmark_pairs.yaml").read_text())
    for name in pairs["maps"]:
        yield f"{name} longest pair pid", parse_scenario(fixed_pair(pairs, name, "longest"), source=name, base_dir=SC)


def bare_rtf(scn, pb, path_xy_m, seconds: float = 4.0) -> tuple[float, int]:
    """Real-time factor of the scene stepping alone: the plant's step (MuJoCo and the
    wall pool's upkeep), MuJoCo's sensors on the log ticks where the loop asks for them
    (its rangefinders read: one ray, ideal sensors, walkers), a gentle constant torque."""
    prof = profile(path_xy_m, limits_from(scn.controller))
    scene = world_scene(scn, pb.cspace.grid, prof.xy_m[0], start_yaw(scn, prof))
    plant = Plant(scene)
    every = max(1, int(round(1.0 / (scn.sim.log_hz * plant.dt))))
    sensing = mujoco_senses(scn)
    plant.actuate(0.03, 0.03)
    n = int(seconds / plant.dt)
    t = time.perf_counter()
    for k in range(n):
        tick = k % every == 0 and sensing
        plant.step(sense=tick)
        if tick:
            plant.sonar()
        plant.touching_walls()
    return n * plant.dt / (time.perf_counter() - t), int(plant.model.ngeom)


def row(scn, reps: int) -> dict:
    pb = build_problem(scn)
    pr = plan(pb, scn.planner, np.random.default_rng(scn.planner.seed), keep_population=False)
    loop, bare, r, ngeom = [], [], None, 0
    for _ in range(reps):
        r = simulate(scn, pb.cspace, pr.path_xy_m, pb.goal_xy_m)
        loop.append(r.realtime_factor)
        b, ngeom = bare_rtf(scn, pb, pr.path_xy_m)
        bare.append(b)
    return {"status": r.status, "reach_time_s": r.reach_time_s, "min_time_s": r.min_time_s, "collisions": r.collisions,
            "max_crosstrack_m": r.max_crosstrack_m, "rms_crosstrack_m": r.rms_crosstrack_m, "max_pose_error_m": r.max_pose_error_m,
            "path_length_m": pr.length_m, "sim_time_s": r.sim_time_s, "relocalisations": r.relocalisations,
            "loop_rtf": statistics.median(loop), "bare_rtf": statistics.median(bare), "loop_over_bare": statistics.median(a / b for a, b in zip(loop, bare)),
            "loop_rtf_all": loop, "bare_rtf_all": bare, "scene_geoms": ngeom}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="s1-s3 pid and the maps only")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    res = {}
    for name, scn in cases(args.quick):
        res[name] = row(scn, args.reps)
        x = res[name]
        print(f"| {name} | {x['status']} | {x['reach_time_s'] or float('nan'):.2f} / {x['min_time_s']:.2f} s | "
              f"{1000 * x['max_crosstrack_m']:.1f} / {1000 * x['rms_crosstrack_m']:.1f} mm | {1000 * x['max_pose_error_m']:.1f} mm | "
              f"{x['collisions']} | {x['loop_rtf']:.0f}x | {x['bare_rtf']:.0f}x ({x['scene_geoms']} geoms) |", flush=True)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
