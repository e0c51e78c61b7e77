"""Where the closed loop's wall time goes: the physics step, the sensor ticks (the
sonars' sweep, the filter and the rest of the robot's software at 50 Hz, the log row)
and the drive stack's per-step Python (encoders, odometry, the follower, the drive
base and its wheel PI, the truth's tracker, the contact check, the supervisor) at
500 Hz; beside the bare stepping of the same scene (`bench_sim.bare_rtf`).

    python scripts/bench_sim_split.py [--cases s1,s2,s3,depot_30m] [--reps 3] [--out F]

The parts are timed by wrapping `Plant.step`, `Sensors.sweep`, the loop's `_sweep` and
`TickLog.row` (a few hundred nanoseconds a call, about 1 % of the loop). Two ceilings
follow from them: the loop's real-time factor were the ticks free, and were the
per-step Python free too (the physics alone, as the loop steps it). Medians of
``--reps``; the machine's drift moves all the columns of a row together.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_sim  # noqa: E402

from gaplan_mj.config import load_scenario  # noqa: E402
from gaplan_mj.planner.problem import build_problem  # noqa: E402
from gaplan_mj.planner.search import plan  # noqa: E402
from gaplan_mj.sim import loop, log, plant, sensors, simulate  # noqa: E402


class Split:
    """Seconds spent in the wrapped callables, by part."""

    def __init__(self):
        self.s = {"physics": 0.0, "ticks": 0.0}

    def wrap(self, owner, name: str, part: str) -> None:
        fn = getattr(owner, name)
        acc, clock = self.s, time.perf_counter

        def timed(*a, **k):
            t = clock()
            try:
                return fn(*a, **k)
            finally:
                acc[part] += clock() - t

        setattr(owner, name, timed)

    def reset(self) -> None:
        for k in self.s:
            self.s[k] = 0.0


def row(split: Split, name: str, reps: int) -> dict:
    scn = load_scenario(bench_sim.SC / f"{name}.yaml")
    pb = build_problem(scn)
    pr = plan(pb, scn.planner, np.random.default_rng(scn.planner.seed), keep_population=False)
    runs = []
    for _ in range(reps):
        split.reset()
        r = simulate(scn, pb.cspace, pr.path_xy_m, pb.goal_xy_m)
        wall, phys, ticks = r.wall_time_s, split.s["physics"], split.s["ticks"]
        bare, ngeom = bench_sim.bare_rtf(scn, pb, pr.path_xy_m)
        runs.append({"loop_rtf": r.realtime_factor, "bare_rtf": bare, "physics_s": phys, "ticks_s": ticks,
                     "step_python_s": wall - phys - ticks, "wall_s": wall, "sim_s": r.sim_time_s, "steps": r.steps,
                     "ticks_free_rtf": r.sim_time_s / (wall - ticks), "physics_only_rtf": r.sim_time_s / phys})
    med = {k: statistics.median(x[k] for x in runs) for k in runs[0]}
    n = med["steps"]
    med.update(us_per_step_physics=1e6 * med["physics_s"] / n, us_per_step_python=1e6 * med["step_python_s"] / n,
               us_per_tick=1e6 * med["ticks_s"] / (n / 10), status=r.status, scene_geoms=ngeom, runs=runs)
    return med


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="s1,s2,s3,depot_30m")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    split = Split()
    split.wrap(plant.Plant, "step", "physics")
    split.wrap(sensors.Sensors, "sweep", "ticks")
    split.wrap(loop, "_sweep", "ticks")
    split.wrap(log.TickLog, "row", "ticks")
    print("| scenario | loop | bare stepping | physics / step | drive stack's Python / step | tick | were ticks free | physics alone |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    res = {}
    for name in args.cases.split(","):
        x = res[name] = row(split, name, args.reps)
        print(f"| {name} | {x['loop_rtf']:.0f}x | {x['bare_rtf']:.0f}x | {x['us_per_step_physics']:.1f} us | "
              f"{x['us_per_step_python']:.1f} us | {x['us_per_tick']:.0f} us | {x['ticks_free_rtf']:.0f}x | "
              f"{x['physics_only_rtf']:.0f}x |", flush=True)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
