"""Reach times in MuJoCo: gaplan ``objective: time`` against gaplan ``length`` and
C++ OMPL BIT* (simplified), each path driven to the goal by the same `pid` controller.

    python scripts/bench_reach.py                 # writes docs/results/bench_reach.json
    python scripts/bench_reach.py --out FILE      # anywhere else
    python scripts/bench_reach.py --pairs 2       # fixed pairs per ROS map (default 5)

Problems: s1-s3 on the lab map (their own scenarios), and the fixed pairs of the shared
ROS maps (``scenarios/benchmark_pairs.yaml``). Every path is planned on the same C-space
and handed to the same simulation (scenario defaults: sonar localisation, sonar guard);
the reach time is the simulated time until the robot stops at the goal. BIT* gets 1 s
and `simplifySolution`, its users' default; its path is a polyline, and the controller
drives polylines as it drives splines (it slows for the turn the path makes ahead).
``min_time_s`` is the path's own minimum-time profile (`gaplan_mj.trajectory`).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

from gaplan_mj.nav import profile as trajectory
from gaplan_mj.benchmark import fixed_pair, ompl_cpp
from gaplan_mj.config import load_scenario, parse_scenario
from gaplan_mj.grid.cspace import THRESHOLD_TOLERANCE_M
from gaplan_mj.planner.search import plan
from gaplan_mj.planner.problem import build_problem
from gaplan_mj.sim import simulate

from bench import MAPS  # scripts/ is on the path when a script runs

ROOT = Path(__file__).resolve().parents[1]
SC = ROOT / "scenarios"
#: the shared ROS maps, as the planner benchmark names them
ROS = {name: spec["file"] for name, (map_set, spec, _) in MAPS.items() if map_set == "ros"}


def scenarios(n_pairs: int):
    for k in ("s1", "s2", "s3"):
        yield f"lab#{k}", load_scenario(SC / f"{k}.yaml")
    pairs = yaml.safe_load((SC / "benchmark_pairs.yaml").read_text())
    for name in ROS:
        for i in range(min(n_pairs, len(pairs["maps"][name]["pairs"]))):
            yield f"{name}#f{i}", parse_scenario(fixed_pair(pairs, name, i), source=name, base_dir=SC)


def drive(scn, pb, path_xy_m) -> dict:
    r = simulate(scn, pb.cspace, path_xy_m, pb.goal_xy_m, rng=np.random.default_rng(scn.planner.seed))
    return {"status": r.status, "reach_time_s": r.reach_time_s, "collisions": int(r.collisions),
            "max_crosstrack_m": r.max_crosstrack_m, "min_clearance_m": r.min_clearance_m,
            "path_length_m": float(np.linalg.norm(np.diff(path_xy_m, axis=0), axis=1).sum()),
            "min_time_s": trajectory.profile(path_xy_m, trajectory.limits_from(scn.controller)).min_time_s}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "bench_reach.json")
    ap.add_argument("--pairs", type=int, default=5)
    args = ap.parse_args()
    exe, why = ompl_cpp.build(ROOT / "bench" / "ompl_grid", ROOT / "bench" / "ompl_grid" / "build")
    if exe is None:
        print(f"OMPL rows skipped: {why}", file=sys.stderr)
    tmp = Path(tempfile.mkdtemp(prefix="gaplan_reach_"))
    rows = []
    for name, scn in scenarios(args.pairs):
        pb = build_problem(scn)
        row = {"problem": name}
        for obj in ("length", "time"):
            cfg = scn.planner.model_copy(update={"objective": obj})
            pr = plan(pb, cfg, np.random.default_rng(cfg.seed), keep_population=False)
            row[f"gaplan-{obj}"] = {"plan_s": pr.time_s, **drive(scn, pb, pr.path_xy_m)} if pr.feasible else {"status": pr.status}
        if exe is not None:
            bm = ompl_cpp.cspace_bitmap(pb.cspace, THRESHOLD_TOLERANCE_M)
            bp = bm.write(tmp / "map.grid")
            out = ompl_cpp.run(exe, bp, bm, [("q", tuple(pb.start_xy_m), tuple(pb.goal_xy_m))], budgets=(1.0,), planners=["bitstar"],
                               seeds=[1], motion_step_m=0.5 * min(pb.grid.resolution_m, pb.radius_m), work_dir=tmp, tag="reach")
            o = out[0]
            row["ompl-bitstar"] = {"plan_s": o["solve_s"] + o["simplify_s"], **drive(scn, pb, np.asarray(o["simplified"]))} if o["solved"] \
                else {"status": "not solved"}
        rows.append(row)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.with_suffix(".partial.json").write_text(json.dumps(rows, indent=1))  # so a long run can be read as it goes
        print(name, "  ".join(f"{k}: {v.get('reach_time_s')}" for k, v in row.items() if k != "problem"), flush=True)
    planners = [k for k in rows[0] if k != "problem"]
    med = {}
    for k in planners:
        t = [r[k]["reach_time_s"] for r in rows if r[k].get("reach_time_s") is not None]
        med[k] = {"median_reach_time_s": statistics.median(t) if t else None, "reached": len(t), "problems": len(rows),
                  "collisions": sum(r[k].get("collisions", 0) for r in rows)}
    faster = [r["gaplan-time"]["reach_time_s"] / r[k]["reach_time_s"] for k in planners if k != "gaplan-time" for r in rows
              if r[k].get("reach_time_s") and r["gaplan-time"].get("reach_time_s")]
    res = {"rows": rows, "summary": med, "note": "reach_time_s: simulated seconds to stop at the goal, same pid controller",
           "time_over_others_median": statistics.median(faster) if faster else None}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=1))
    args.out.with_suffix(".partial.json").unlink(missing_ok=True)
    print(json.dumps(med, indent=1))


if __name__ == "__main__":
    main()
