"""Scaling: plan time and peak memory against map size and errand length; simulation
steps per second against the number of wall geoms; with ``--e2e``, the whole
``gaplan-run --no-sim`` process on 1000², 2000² and 4000² offices, cold and with the
C-space cache (wall time and the process's peak resident memory).

    python scripts/bench_scaling.py [--quick] [--e2e] [--out runs/bench_scaling.json]

The maps are synthetic offices (0.05 m cells, 4 m rooms with 0.8 m doors, sparse
clutter), so any size can be made.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import tracemalloc
from pathlib import Path

import numpy as np

from gaplan_mj.benchmark import timed_process
from gaplan_mj.config import parse_scenario
from gaplan_mj.grid.maps import OccupancyGrid
from gaplan_mj.planner.search import plan
from gaplan_mj.planner.problem import build_problem

ROOT = Path(__file__).resolve().parents[1]


def office(n: int, seed: int = 0) -> OccupancyGrid:
    rng = np.random.default_rng(seed)
    occ = np.zeros((n, n), np.int8)
    step = 80
    for k in range(0, n, step):
        occ[k : k + 2, :] = 100
        occ[:, k : k + 2] = 100
    occ[rng.random((n, n)) < 0.001] = 100
    walls = np.arange(n) % step < 2
    for k in range(step // 2, n, step):  # 0.8 m doors in every wall of every room
        occ[np.ix_(walls, np.arange(k - 8, min(k + 8, n)))] = 0
        occ[np.ix_(np.arange(k - 8, min(k + 8, n)), walls)] = 0
    occ[:2, :] = occ[-2:, :] = occ[:, :2] = occ[:, -2:] = 100
    return OccupancyGrid(occ, 0.05)


def errand(grid: OccupancyGrid, length_m: float):
    """From the centre of the first room to a room centre about ``length_m`` away
    diagonally (room centres are 4 m apart)."""
    a = np.array([2.0, 2.0])
    k = max(1, int(round(length_m / math.sqrt(2) / 4.0)))
    k = min(k, int(grid.size_m[0] // 4.0) - 1)
    return a, a + 4.0 * k


def plan_on(grid, a, b, seed=1):
    occ = grid.occupancy.copy()
    for p in (a, b):  # keep clutter off the errand's ends
        c = grid.world_to_cell(p)
        occ[c[1] - 12 : c[1] + 13, c[0] - 12 : c[0] + 13] = 0
    grid = OccupancyGrid(occ, grid.resolution_m)
    scn = parse_scenario({"map": {"grid": ["."], "resolution": grid.resolution_m}, "units": "metres", "start": [0, 0], "goal": [0, 0]}, source="scaling")
    scn = scn.model_copy(update={"start": tuple(a), "goal": tuple(b)})
    tracemalloc.start()
    t = time.perf_counter()
    pb = build_problem(scn, grid=grid)
    t_cs = time.perf_counter() - t
    r = plan(pb, scn.planner, np.random.default_rng(seed), keep_population=False)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return {"cspace_s": t_cs, "plan_s": r.time_s, "peak_MB": peak / 2**20, "feasible": r.feasible, "length_m": r.length_m,
            "representation": pb.cspace.representation, "waypoints": r.n_waypoints}


def bench_scaling(quick: bool) -> dict:
    sizes = (500, 1000) if quick else (500, 1000, 2000, 3000, 4000)
    by_size = {}
    for n in sizes:
        g = office(n)
        a, b = errand(g, 0.6 * n * 0.05)
        by_size[n] = plan_on(g, a, b)
        print("size", n, by_size[n], flush=True)
    g = office(1000 if quick else 1500)
    by_len = {}
    for L in ((10, 20) if quick else (10, 20, 40, 70)):
        a, b = errand(g, float(L))
        by_len[L] = plan_on(g, a, b)
        print("length", L, by_len[L], flush=True)
    import mujoco

    from gaplan_mj.sim.scene import build_scene

    by_geoms = {}
    rng = np.random.default_rng(0)
    for k in ((10, 100, 1000) if quick else (10, 100, 300, 1000, 3000)):
        occ = np.zeros((400, 400), np.int8)
        placed = 0
        while placed < k:  # isolated single blocked cells: one box each
            x, y = rng.integers(2, 398, 2)
            if abs(x - 200) < 10 and abs(y - 200) < 10 or occ[y - 1 : y + 2, x - 1 : x + 2].any():
                continue
            occ[y, x] = 100
            placed += 1
        sc = build_scene(OccupancyGrid(occ, 0.05), np.array([10.0, 10.0]), 0.0)
        m, d = sc.model, mujoco.MjData(sc.model)
        m.opt.disableflags = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        n = 3000
        t = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(m, d)
        by_geoms[len(sc.walls_xyxy_m)] = n / (time.perf_counter() - t)
    return {"plan_vs_map_size": by_size, "plan_vs_path_length_m": by_len, "steps_per_s_vs_wall_geoms": by_geoms}


def bench_e2e(sizes=(1000, 2000, 4000), reps: int = 3) -> dict:
    """``gaplan-run --no-sim --no-rrd --no-pictures`` on a synthetic office of each size
    (an errand of 0.6 x its side), run as a user runs it: cold (``--no-cache``), then
    with a cache first filled by one run. Medians of ``reps``."""
    import os
    import statistics
    import sys
    import tempfile

    import yaml

    out = {}
    with tempfile.TemporaryDirectory(prefix="gaplan-e2e-") as tmpd:
        tmp = Path(tmpd)
        env = dict(os.environ, GAPLAN_CACHE_DIR=str(tmp / "cache"))
        for n in sizes:
            g = office(n)
            a, b = errand(g, 0.6 * n * 0.05)
            occ = g.occupancy.copy()
            for p in (a, b):  # keep clutter off the errand's ends, as plan_on does
                c = g.world_to_cell(p)
                occ[c[1] - 12 : c[1] + 13, c[0] - 12 : c[0] + 13] = 0
            np.save(tmp / f"office{n}.npy", occ[::-1])  # .npy maps are stored row 0 at the top, like images
            scen = tmp / f"office{n}.yaml"
            scen.write_text(yaml.safe_dump({"name": f"office{n}", "map": {"file": f"office{n}.npy", "resolution": 0.05},
                                            "units": "metres", "start": [float(v) for v in a], "goal": [float(v) for v in b]}))
            base = [sys.executable, str(ROOT / "scripts" / "run_scenario.py"), str(scen), "--no-sim", "--no-rrd", "--no-pictures", "--quiet",
                    "--summary", str(tmp / f"office{n}.json")]
            row = {}
            for label, extra in (("cold", ["--no-cache"]), ("fill", []), ("cached", [])):
                runs = [timed_process(base + extra, env) for _ in range(1 if label == "fill" else reps)]
                summ = json.loads((tmp / f"office{n}.json").read_text())
                row[label] = {"wall_s": statistics.median(r[0] for r in runs), "peak_MiB": statistics.median(r[1] for r in runs),
                              "exit": runs[-1][2], "timing": summ.get("timing"), "cspace_cache": summ["map"].get("cspace_cache"),
                              "status": summ["status"]}
            out[n] = row
            print(f"{n}^2: cold {row['cold']['wall_s']:.2f} s / {row['cold']['peak_MiB']:.0f} MiB, "
                  f"cached {row['cached']['wall_s']:.2f} s / {row['cached']['peak_MiB']:.0f} MiB ({row['cached']['status']})", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="500 and 1000 cells only")
    ap.add_argument("--e2e", action="store_true", help="only the end-to-end CLI latency, cold and cached")
    ap.add_argument("--reps", type=int, default=3, help="--e2e: runs per size and state (medians)")
    ap.add_argument("--sizes", default="1000,2000,4000", help="--e2e: map sides in cells")
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_scaling.json")
    args = ap.parse_args()
    sizes = (1000,) if args.quick else tuple(int(v) for v in args.sizes.split(","))
    res = {"end_to_end": bench_e2e(sizes, args.reps)} if args.e2e else bench_scaling(args.quick)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=1, default=float))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
