"""Relocalisation's wall time: runs whose filter searches for itself, with the
compiled caster (`gaplan_mj.nav.raycast_jit`) and with numpy's, in turn, in one
process — the same summaries either way, checked.

    python scripts/bench_reloc.py [--reps 2] [--out docs/results/bench_reloc.json]

Cases: s1 kidnapped at 5 s (the lab, 25 boxes: every ray against every box), and the
depot errand with map error and the 30-degree cone (sensor seed 3, which relocalises
four times; 1,322 boxes through the wall index). Figures are the drive's wall time
(`SimResult.wall_time_s`), medians of ``--reps``; the compiled runs come second in
each pair, numba's import and its cached kernels' load (about 0.6 s) in the first;
"same summary": the run's whole summary but its wall-clock fields, equal.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from gaplan_mj.config import load_scenario
from gaplan_mj.nav import raycast
from gaplan_mj.output.summary import sim_section
from gaplan_mj.run import WALL_CLOCK, plan_and_drive, without_keys

ROOT = Path(__file__).resolve().parents[1]
MAP_ERROR = "world.map_error={wall_shift_m: 0.03, clutter: 20, seed: 0}"
CASES = {
    "s1 kidnapped": ("s1", ["faults.kidnap={time_s: 5.0, offset: [0.5, 0.0, 90.0]}"]),
    "depot, map error, cone, sensor seed 3": ("depot_30m", [MAP_ERROR, "robot.sensors.sonar_cone_deg=30", "robot.sensors.seed=3"]),
}


def drive(name: str, overrides: list[str], compiled: bool) -> tuple[float, str, int]:
    raycast.COMPILED_MIN_RAYS = 20_000 if compiled else 1 << 62
    scn = load_scenario(ROOT / "scenarios" / f"{name}.yaml", overrides)
    _, _, sim = plan_and_drive(scn)
    return sim.wall_time_s, json.dumps(without_keys(sim_section(sim), WALL_CLOCK), sort_keys=True), sim.relocalisations


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    default = raycast.COMPILED_MIN_RAYS
    res = {}
    print("| case | numpy's caster | compiled | ratio | relocalisations | same summary |")
    print("| --- | --- | --- | --- | --- | --- |")
    for label, (name, ov) in CASES.items():
        t_np, t_jit, same = [], [], True
        for _ in range(args.reps):
            a, sum_a, n_reloc = drive(name, ov, False)
            b, sum_b, _ = drive(name, ov, True)
            t_np.append(a)
            t_jit.append(b)
            same &= sum_a == sum_b
        res[label] = {"numpy_s": statistics.median(t_np), "compiled_s": statistics.median(t_jit), "numpy_all_s": t_np,
                      "compiled_all_s": t_jit, "relocalisations": n_reloc, "same_summary": same}
        x = res[label]
        print(f"| {label} | {x['numpy_s']:.1f} s | {x['compiled_s']:.1f} s | {x['compiled_s'] / x['numpy_s']:.2f} | "
              f"{n_reloc} | {'yes' if same else 'NO'} |", flush=True)
    raycast.COMPILED_MIN_RAYS = default
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
