"""Realistic sensors against ideal ones, with and without map error: s1-s3 and the depot
errand reached, collisions, tracking and pose error.

    python scripts/bench_sensors.py [--seeds 5] [--out docs/results/bench_sensors.json]
    python scripts/bench_sensors.py --set robot.sensors.sonar_cone_deg=0 --out F    # MobileSim's one ray per sonar
    python scripts/bench_sensors.py --first-seed 10 --seeds 10 --out F          # held-out sensor streams 10-19
    python scripts/bench_sensors.py --sensors realistic --map-error on           # the map-error rows alone
    python scripts/bench_sensors.py --scenarios pairs --map-error off --seeds 3  # the shared maps' fixed pairs

Ideal sensors (``robot.sensors.ideal: true``) fire all eight sonars every tick, exactly,
with the true yaw rate; the realistic defaults fire one transducer every 40 ms with
noise, dropouts and specular misses, and a gyro with noise and a drifting bias
(`gaplan_mj.sim.sensors`). Realistic rows run ``--seeds`` sensor streams
(``robot.sensors.seed``) on the same plan; map error is ``world.map_error``'s defaults
(walls shifted up to 3 cm, 20 clutter boxes; seed 0). ``pairs`` among ``--scenarios``
stands for every fixed pair of the shared ROS and MovingAI maps
(``scenarios/benchmark_pairs.yaml``), each driven as a scenario of its own with the
defaults. Prints a Markdown table of medians (max over runs for the error columns)
and writes the runs.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from pathlib import Path

import yaml

from gaplan_mj.benchmark import fixed_pair
from gaplan_mj.sweep.engines import run_all

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "results" / "bench_sensors.json"
MAP_ERROR = "world.map_error={wall_shift_m: 0.03, clutter: 20, seed: 0}"


def pair_scenarios(folder: Path) -> dict[str, Path]:
    """Every fixed pair of the shared maps as a scenario file in ``folder``: name ->
    path (``<map> pair <i>``; the map's path made absolute, the pairs' margin kept)."""
    spec = yaml.safe_load((ROOT / "scenarios" / "benchmark_pairs.yaml").read_text())
    out = {}
    for name, m in spec["maps"].items():
        for i in range(len(m["pairs"])):
            raw = fixed_pair(spec, name, i)
            raw["map"]["file"] = str((ROOT / "scenarios" / raw["map"]["file"]).resolve())
            f = folder / f"{name}_pair{i}.yaml"
            f.write_text(yaml.safe_dump(raw))
            out[f"{name} pair {i}"] = f
    return out


def outcome(line: dict, overrides: list[str]) -> dict:
    """What the table shows, from a run's summary line."""
    r = line["sim"]
    return {"status": line["status"], "reach_time_s": r["reach_time_s"], "collisions": r["collisions"],
            "max_crosstrack_m": round(r["max_crosstrack_m"], 4), "rms_crosstrack_m": round(r["rms_crosstrack_m"], 4),
            "max_pose_error_m": round(r["max_pose_error_m"], 4), "final_distance_m": round(r["final_distance_m"], 4),
            "replans": r["replans"], "waits": r["waits"], "overrides": overrides,
            # where each touch was: a run's events name them
            "collisions_at": [e for e in r.get("events", []) if e.startswith("collision with")]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--first-seed", type=int, default=0, help="the realistic rows' first sensor stream (held-out checks)")
    ap.add_argument("--scenarios", default="s1,s2,s3,depot_30m")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="an override on every run (repeatable)")
    ap.add_argument("--sensors", default="ideal,realistic", help="which rows: ideal, realistic or both")
    ap.add_argument("--map-error", default="off,on", help="which rows: off, on or both (off,on)")
    a = ap.parse_args()
    kinds = set(a.sensors.split(","))
    tmp = tempfile.TemporaryDirectory(prefix="gaplan_pairs_")
    files = {k: ROOT / "scenarios" / f"{k}.yaml" for k in a.scenarios.split(",") if k != "pairs"}
    names = []
    for k in a.scenarios.split(","):
        if k == "pairs":
            pairs = pair_scenarios(Path(tmp.name))
            files.update(pairs)
            names += list(pairs)
        else:
            names.append(k)
    cases = []
    for scen in names:
        for err in [e == "on" for e in a.map_error.split(",")]:
            extra = ([MAP_ERROR] if err else []) + a.set
            if "ideal" in kinds:
                cases.append((scen, err, "ideal", [["robot.sensors.ideal=true", *extra]]))
            if "realistic" in kinds:
                cases.append((scen, err, "realistic", [[f"robot.sensors.seed={k}", *extra] for k in range(a.first_seed, a.first_seed + a.seeds)]))
    # every run is a trial of the sweep engine (the CLI's run, seeded by its scenario)
    runs = [(files[scen], ov) for scen, _, _, ovs in cases for ov in ovs]
    lines = iter(run_all(runs, a.workers))
    results = [[outcome(next(lines), ov) for ov in ovs] for _, _, _, ovs in cases]
    tmp.cleanup()
    doc: dict = {"seeds": a.seeds, "first_seed": a.first_seed, "overrides": a.set, "rows": []}
    print("| scenario | map error | sensors | reached | with a collision | reach time (median) | max crosstrack | rms crosstrack (median) | max pose error |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for (scen, err, sensors, _), rows in zip(cases, results):
        doc["rows"].append({"scenario": scen, "map_error": err, "sensors": sensors, "runs": rows})
        k = len(rows)
        times = [r["reach_time_s"] for r in rows if r["reach_time_s"] is not None]
        print(f"| {scen} | {'on' if err else 'off'} | {sensors} | {sum(r['status'] == 'reached' for r in rows)}/{k} | "
              f"{sum(r['collisions'] > 0 for r in rows)}/{k} | {statistics.median(times) if times else float('nan'):.1f} s | "
              f"{max(r['max_crosstrack_m'] for r in rows):.3f} m | {statistics.median(r['rms_crosstrack_m'] for r in rows):.3f} m | "
              f"{max(r['max_pose_error_m'] for r in rows):.3f} m |", flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"written {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
