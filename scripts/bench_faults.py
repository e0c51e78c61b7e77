"""Which faults the robot survives: s1-s3 under `pid`, each fault alone, with heading from
the wheel encoders (ARIA's odometry) and from the gyro (`controller.heading_source`).

    python scripts/bench_faults.py [--out docs/results/bench_faults.json]

Magnitudes of the robustness issue: odometry error 0.0075 (MobileSim), left wheel radius
+-5 %, floor friction 0.3, a 2 N s shove at 5 s, sonar noise 0.02 m.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from gaplan_mj.config import load_scenario
from gaplan_mj.planner import plan
from gaplan_mj.problem import build_problem
from gaplan_mj.sim import simulate

ROOT = Path(__file__).resolve().parents[1]
FAULTS = {
    "none": [],
    "floor_friction_0.3": ["faults.floor_friction=0.3"],
    "sonar_noise_0.02": ["faults.sonar_noise_m=0.02"],
    "odometry_error_0.0075": ["faults.odometry_error=0.0075"],
    "wheel_radius_+5%": ["faults.wheel_radius_error=0.05"],
    "wheel_radius_-5%": ["faults.wheel_radius_error=-0.05"],
    "push_2Ns": ["faults.push={time_s: 5.0, impulse_Ns: [0.0, 2.0]}"],
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    res = {}
    for heading in ("encoders", "gyro"):
      for fault, over in FAULTS.items():
        for name in ("s1", "s2", "s3"):
            scn = load_scenario(ROOT / "scenarios" / f"{name}.yaml", [*over, f"controller.heading_source={heading}"])
            pb = build_problem(scn)
            rng = np.random.default_rng(scn.planner.seed)
            pr = plan(pb, scn.planner, rng, keep_population=False)
            r = simulate(scn, pb.cspace, pr.path_xy_m, pb.goal_xy_m, rng=rng)
            res.setdefault(heading, {}).setdefault(fault, {})[name] = {
                "status": r.status, "collisions": r.collisions, "final_distance_m": r.final_distance_m,
                "odometry_drift_m": r.odometry_drift_m, "max_crosstrack_m": r.max_crosstrack_m}
            print(heading, fault, name, r.status, f"{r.final_distance_m:.3f} m off", f"{r.collisions} collisions", flush=True)
    if args.out:
        args.out.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
