"""People crossing the robot's path as it passes: success, collision and timeout rates,
separation and the time lost, on s1-s3.

    python scripts/bench_world.py                          # 10 seeds, 1 and 3 walkers
    python scripts/bench_world.py --seeds 20 --walkers 1,3,5 --out FILE

For each scenario the path is planned once (its own seed) and its minimum-time profile
says when the robot should be where. Each walker crosses the path at a point drawn
uniformly between 20 % and 80 % of its length, at right angles, at 0.5-1.2 m/s, timed
to be on the path when the robot is due there (+-1 s), from up to 1.5 m either side
(less where a wall is nearer); seeded, so a row is the same every time. Scripted
walkers ignore the robot (MRPB's actors do), so some crossings cannot be avoided by any
robot that keeps to its path; a walker walking into the robot standing still is counted
apart. Writes ``docs/results/bench_world.json`` and prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
from pathlib import Path

import numpy as np

from gaplan_mj.config import load_scenario
from gaplan_mj.nav.profile import limits_from, profile
from gaplan_mj.planner.problem import build_problem
from gaplan_mj.planner.search import plan
from gaplan_mj.run import plan_and_drive

ROOT = Path(__file__).resolve().parents[1]
SC = ROOT / "scenarios"
OUT = ROOT / "docs" / "results" / "bench_world.json"
HALF_M = 1.5


def crossings(pb, path_xy: np.ndarray, limits, n: int, rng: np.random.Generator, behaviour: str = "scripted") -> list[dict]:
    """``n`` walkers, each crossing the path as the robot is due at the crossing."""
    prof = profile(path_xy, limits)
    s, t = prof.s_m, prof.t_s
    out = []
    for _ in range(n):
        f = rng.uniform(0.2, 0.8)
        k = int(np.searchsorted(s, f * s[-1]))
        p, tan = prof.xy_m[k], prof.xy_m[min(k + 5, len(s) - 1)] - prof.xy_m[max(k - 5, 0)]
        nrm = np.array([-tan[1], tan[0]]) / max(np.hypot(*tan), 1e-9) * rng.choice([-1.0, 1.0])
        v, radius = rng.uniform(0.5, 1.2), 0.25
        half = HALF_M
        while half > 0.3 and min(pb.cspace.clearance((p + s_ * half * nrm)[None])[0] for s_ in (-1, 1)) < radius:
            half -= 0.1
        t_cross = float(t[k]) + rng.uniform(-1.0, 1.0)
        out.append({"path": [(p - half * nrm).round(3).tolist(), (p + half * nrm).round(3).tolist()], "speed_mps": round(float(v), 3),
                    "radius_m": radius, "loop": False, "start_s": round(max(0.0, t_cross - half / v), 3), "behaviour": behaviour})
    return out


def run(scen: str, walkers: list[dict], extra: list[str] = ()) -> dict:
    scn = load_scenario(SC / f"{scen}.yaml", ([f"world.walkers={json.dumps(walkers)}"] if walkers else []) + list(extra))
    _, _, sim = plan_and_drive(scn)
    w = sim.walkers or {}
    return {"status": sim.status, "reach_time_s": sim.reach_time_s, "collisions": sim.collisions,
            "walker_collisions": w.get("collisions", 0), "walker_collisions_robot_still": w.get("collisions_robot_still", 0),
            "min_separation_m": None if not w else round(float(w["min_separation_m"]), 4),
            "time_within_0_45_s": None if not w else round(w["time_within_s"][0.45], 3),
            "time_within_1_2_s": None if not w else round(w["time_within_s"][1.2], 3),
            "replans": len(sim.replans), "guard_stops": sim.guard_stops, "walkers": walkers}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--walkers", default="1,3")
    ap.add_argument("--scenarios", default="s1,s2,s3")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--behaviour", default="scripted", choices=["scripted", "social_force"])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="an override for every run")
    a = ap.parse_args()
    counts = [int(x) for x in a.walkers.split(",")]
    doc: dict = {"seeds": a.seeds, "behaviour": a.behaviour, "overrides": a.set, "rows": {}}
    print("| scenario | walkers | success | collision (robot moving) | walked into, standing | not reached | min separation (median) | time within 0.45 m (median) | time lost (median) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for scen in a.scenarios.split(","):
        scn = load_scenario(SC / f"{scen}.yaml")
        pb = build_problem(scn)
        pr = plan(pb, scn.planner, np.random.default_rng(scn.planner.seed), keep_population=False)
        base = run(scen, [], a.set)
        doc["rows"][f"{scen} 0"] = [base]
        for n in counts:
            rows = []
            for seed in range(a.seeds):
                rng = np.random.default_rng(1000 * n + seed)
                rows.append(run(scen, crossings(pb, pr.path_xy_m, limits_from(scn.controller), n, rng, a.behaviour), a.set))
            doc["rows"][f"{scen} {n}"] = rows
            k = len(rows)
            ok = [r for r in rows if r["status"] == "reached"]
            lost = [r["reach_time_s"] - base["reach_time_s"] for r in ok if base["reach_time_s"] is not None]
            seps = [r["min_separation_m"] for r in rows]
            within = [r["time_within_0_45_s"] for r in rows]
            print(f"| {scen} | {n} | {len(ok)}/{k} | {sum(r['walker_collisions'] > 0 for r in rows)}/{k} | "
                  f"{sum(r['walker_collisions_robot_still'] > 0 for r in rows)}/{k} | {sum(r['status'] == 'not_reached' for r in rows)}/{k} | "
                  f"{statistics.median(seps):.2f} m | {statistics.median(within):.2f} s | "
                  f"{statistics.median(lost) if lost else math.nan:.1f} s |", flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"written {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
