"""Which faults the robot survives, at which magnitude: s1-s3 under `pid`, each fault alone,
with the defaults (sonar localisation against the map, sonar guard, GA replanning) and
with dead reckoning alone (`controller.localisation: none`).

    python scripts/bench_faults.py [--out docs/results/bench_faults.json] [--quick] [--set robot.sensors.ideal=true]

The first magnitude of each fault is the robustness issue's (MobileSim's odometry error
0.0075, left wheel radius +-5 %, floor friction 0.3, a 2 N s shove at 5 s, sonar noise
0.02 m); the others are beyond it, to show where the margin ends, and the kidnapped
robot (carried elsewhere at rest) is the classic test of a localiser; a box the map does
not hold, placed on each scenario's planned path, tests the guard and replanning round
what the sonars saw. Prints a Markdown table
(one cell per fault and configuration: how many of s1-s3 reached the goal, and how many
runs touched a wall).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gaplan_mj.sweep.engines import run_all

ROOT = Path(__file__).resolve().parents[1]


def shove(ns: float) -> str:
    return f"faults.push={{time_s: 5.0, impulse_Ns: [0.0, {ns}]}}"


FAULTS: dict[str, list[tuple[str, str]]] = {
    "none": [("-", "")],
    "odometry error (per m, per rad)": [(m, f"faults.odometry_error={m}") for m in ("0.0075", "0.02", "0.05")],
    "left wheel radius": [(f"{p:+d} %", f"faults.wheel_radius_error={p / 100}") for p in (5, -5, 10, -10, 15, -15, 20, -20)],
    "floor friction": [(m, f"faults.floor_friction={m}") for m in ("0.3", "0.1", "0.05")],
    "shove at 5 s, sideways (N s)": [(f"{ns:+g}", shove(ns)) for ns in (2.0, -2.0, 4.0, -4.0, 6.0, -6.0)],
    "sonar noise (m)": [(m, f"faults.sonar_noise_m={m}") for m in ("0.02", "0.05", "0.1")],
    "kidnap at 5 s (dx m, dy m, dyaw deg)": [(o, f"faults.kidnap={{time_s: 5.0, offset: [{o}]}}")
                                             for o in ("0.5, 0, 90", "0, 0.5, -90", "-0.4, 0.4, 180")],
}
#: Where the default plan (seed 1) of each scenario is 30, 50 and 70 % of the way along.
ALONG = {"s1": {30: (4.48, 2.11), 50: (6.04, 2.80), 70: (6.13, 4.45)},
         "s2": {30: (4.24, 7.27), 50: (5.33, 8.82), 70: (6.50, 10.30)},
         "s3": {30: (3.70, 7.48), 50: (4.60, 8.30), 70: (3.40, 9.03)}}


def box_on_path(pct: int, half_m: float = 0.2) -> dict[str, str]:
    return {name: f"faults.obstacles=[[{x - half_m}, {y - half_m}, {x + half_m}, {y + half_m}]]"
            for name, at in ALONG.items() for x, y in [at[pct]]}


FAULTS["0.4 m box not in the map, on the path"] = [(f"{pct} % along", box_on_path(pct)) for pct in (30, 50, 70)]
CONFIGS = {"sonar": [], "none": ["controller.localisation=none"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path)
    ap.add_argument("--quick", action="store_true", help="the issue's magnitudes only")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="an override for every run "
                    "(e.g. robot.sensors.ideal=true: the table with ideal sensors)")
    ap.add_argument("--workers", type=int, default=2, help="processes (every run is seeded: the table does not depend on it)")
    args = ap.parse_args()
    res: dict = {}
    rows = []
    plan_cells = []  # (fault, level, cfg, [(name, overrides)])
    for fault, levels in FAULTS.items():
        for level, over in (levels[:2] if args.quick and fault == "left wheel radius" else levels[:1] if args.quick else levels):
            for cfg, extra in CONFIGS.items():
                plan_cells.append((fault, level, cfg, [(name, [o for o in ((over[name] if isinstance(over, dict) else over), *extra, *args.set) if o])
                                                       for name in ("s1", "s2", "s3")]))
    # every run is a trial of the sweep engine: the CLI's run, on a pool of --workers
    lines = iter(run_all([(ROOT / "scenarios" / f"{name}.yaml", ov) for *_, runs in plan_cells for name, ov in runs], args.workers))
    cells: dict[tuple[str, str], list[str]] = {}
    for fault, level, cfg, runs in plan_cells:
        reached = touched = 0
        for name, _ in runs:
            line = next(lines)
            r = line["sim"]
            loc = r.get("localisation") or {}
            res.setdefault(f"{fault} {level}", {}).setdefault(cfg, {})[name] = {
                "status": line["status"], "collisions": r["collisions"], "final_distance_m": round(r["final_distance_m"], 4),
                "max_crosstrack_m": round(r["max_crosstrack_m"], 4), "max_pose_error_m": round(r["max_pose_error_m"], 4),
                "odometry_drift_m": round(r["odometry_drift_m"], 4), "replans": r["replans"],
                "guard_stops": r["guard_stops"], "reach_time_s": r["reach_time_s"], "min_time_s": round(r["min_time_s"], 3),
                "wheel_scales": [round(k, 4) for k in loc["wheel_scales"]] if loc.get("wheel_scales") else None}
            reached += line["status"] == "reached"
            touched += r["collisions"] > 0
            print(f"{fault} {level} [{cfg}] {name}: {line['status']}, {r['collisions']} collisions, "
                  f"{r['replans']} replans, pose error max {r['max_pose_error_m']:.3f} m", flush=True)
        cells.setdefault((fault, level), []).append(f"{reached}/3" + (f", {touched} hit a wall" if touched else ""))
    rows = [f"| {fault} | {level} | {c[0]} | {c[1]} |" for (fault, level), c in cells.items()]
    print("\n| fault | magnitude | defaults (sonar localisation) | dead reckoning alone |\n| --- | --- | --- | --- |")
    print("\n".join(rows))
    if args.out:
        args.out.write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
