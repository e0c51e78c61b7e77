"""Planner figures (planner issue): quality against the geodesic, and plan time.

    python scripts/bench_plan.py [--seeds 5] [--out runs/bench_plan.json]

* s1-s3 with the `default` preset over seeds 0..N-1: length / the exact shortest
  length (`gaplan_mj.tangent`) at the radius the planner's 1 cm accuracy allows
  (radius - 1 cm, a true lower bound: see scripts/bench.py), plan time;
* the fixed pairs of scenarios/benchmark_pairs.yaml on the public maps;
* the `seed` preset (Table 2, literally) on s1-s3 with seed 1, for the README's table
  next to the report's Table 5, and the same with `grow_waypoints` (the report's own
  suggested remedy, variable-size individuals).
Medians are quoted; every run is listed in the JSON.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np
import yaml

from gaplan_mj.config import load_scenario, parse_scenario
from gaplan_mj.grid.cspace import THRESHOLD_TOLERANCE_M
from gaplan_mj.planner.search import plan
from gaplan_mj.planner.problem import build_problem
from gaplan_mj.planner.tangent import shortest_path

ROOT = Path(__file__).resolve().parents[1]
SC = ROOT / "scenarios"


def one(pb, cfg, seed, ref):
    r = plan(pb, cfg, np.random.default_rng(seed), keep_population=False)
    return {"seed": seed, "status": r.status, "feasible": r.feasible, "ratio": r.length_m / ref if r.feasible else None,
            "length_m": r.length_m, "fitness_cells": r.fitness, "time_s": r.time_s, "generations": r.generations,
            "evaluations": r.evaluations, "waypoints": r.n_waypoints, "stop_reason": r.stop_reason}


def summarise(runs):
    ok = [r for r in runs if r["feasible"]]
    return {"success_rate": len(ok) / len(runs),
            "median_length_ratio": statistics.median(r["ratio"] for r in ok) if ok else None,
            "within_5pct": sum(r["ratio"] <= 1.05 for r in ok),
            "median_time_s": statistics.median(r["time_s"] for r in runs), "runs": runs}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    res = {"scenarios": {}, "maps": {}, "seed_preset": {}}
    for name in ("s1", "s2", "s3"):
        scn = load_scenario(SC / f"{name}.yaml")
        pb = build_problem(scn)
        ref = shortest_path(pb.cspace, pb.start_xy_m, pb.goal_xy_m, radius_m=pb.radius_m - THRESHOLD_TOLERANCE_M).length_m
        full = shortest_path(pb.cspace, pb.start_xy_m, pb.goal_xy_m).length_m
        res["scenarios"][name] = {"reference_m": ref, "shortest_m": full, **summarise([one(pb, scn.planner, s, ref) for s in range(args.seeds)])}
        row = {}
        for label, over in (("seed", []), ("seed+grow", ["planner.grow_waypoints=true"])):
            s2 = load_scenario(SC / f"{name}.yaml", ["planner.preset=seed", *over])
            row[label] = one(build_problem(s2), s2.planner, 1, ref)
        res["seed_preset"][name] = row
        print(name, json.dumps({k: v for k, v in res["scenarios"][name].items() if k != "runs"}), flush=True)
    pairs = yaml.safe_load((SC / "benchmark_pairs.yaml").read_text())
    for mname, m in pairs["maps"].items():
        runs = []
        for p in m["pairs"]:
            scn = parse_scenario({"map": m["map"], "units": "metres", "start": p["start"], "goal": p["goal"]}, source=mname, base_dir=SC)
            runs.append({**one(build_problem(scn), scn.planner, 1, p["reference_m"]), "pair": p})
        res["maps"][mname] = summarise(runs)
        print(mname, json.dumps({k: v for k, v in res["maps"][mname].items() if k != "runs"}), flush=True)
    for name, row in res["seed_preset"].items():
        print("seed preset", name, {k: (v["status"], round(v["fitness_cells"], 2), v["generations"]) for k, v in row.items()})
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
