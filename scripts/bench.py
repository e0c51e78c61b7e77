"""Benchmarks against the references a user would compare with.

    python scripts/bench.py [--quick] [--out docs/results/bench.json]

Writes ``docs/benchmarks.md`` (tables and plots) and a JSON of the raw figures. All
planners run side by side in one process on the same machine and the same C-space:

1. path quality and planning speed on s1-s3 and the fixed pairs of
   ``scenarios/benchmark_pairs.yaml``: gaplan ``default`` and ``seed``, 8-connected grid
   search on the exact cell-centre C-space (``astar8``; scipy's Dijkstra, which returns
   the same optimal path as A*) with and without the same B-spline smoothing, and OMPL's
   RRT* and BIT* given the median wall time gaplan ``default`` took on that problem;
2. fitness throughput (vectorised against a per-individual loop; dense against sparse);
3. tracking of s1-s3 with ``pid`` and ``p_leader``, and the bare stepping rate;
4. scaling: plan time and peak memory against map size and path length; simulation
   steps per second against the number of wall geoms.

``--quick`` runs a subset in under two minutes. OMPL is a bench-only extra
(``pip install ompl``); without it those rows are skipped and the JSON says so.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from gaplan_mj import bspline  # noqa: E402
from gaplan_mj.config import load_scenario, parse_scenario  # noqa: E402
from gaplan_mj.cspace import THRESHOLD_TOLERANCE_M, CSpace  # noqa: E402
from gaplan_mj.geodesic import geodesic_length  # noqa: E402
from gaplan_mj.maps import OccupancyGrid  # noqa: E402
from gaplan_mj.planner import plan  # noqa: E402
from gaplan_mj.problem import build_problem  # noqa: E402
from gaplan_mj.trajectory import profile  # noqa: E402

SC = ROOT / "scenarios"


# ----------------------------------------------------------------------------- metrics


def path_metrics(pb, xy: np.ndarray, ref: float, judge=None) -> dict:
    """Length ratio, min clearance [m] and max curvature [1/m] (heading derivative over
    a 1 cm resampling, smoothed over 5 cm: a polyline's corner reads as angle / 5 cm).
    Collision-free means the polyline handed on keeps the disc clear, judged by an exact
    C-space (``judge``, the KD tree over boundary squares) to the planner's stated 1 cm."""
    xy = np.asarray(xy, float)
    dense = profile(xy).xy_m
    judge = judge or pb.cspace
    clr = float(judge.clearance(dense).min())
    L = float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
    return {"length_m": L, "length_ratio": L / ref, "min_clearance_m": clr, "max_curvature": float(np.abs(profile(xy).kappa).max()),
            "collision_free": clr >= pb.radius_m - THRESHOLD_TOLERANCE_M}


# ----------------------------------------------------------------------------- planners


def run_gaplan(pb, cfg, seed):
    t = time.perf_counter()
    r = plan(pb, cfg, np.random.default_rng(seed), keep_population=False)
    dt = time.perf_counter() - t
    return (r.path_xy_m if r.feasible else None), dt


def astar8(pb):
    """Shortest 8-connected path (no corner cutting) over the free cell centres."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    t0 = time.perf_counter()
    cs, g = pb.cspace, pb.grid
    free = cs.free_cells
    h, w = free.shape
    ids = -np.ones((h + 2, w + 2), np.int64)
    ids[1:-1, 1:-1][free] = np.arange(int(free.sum()))
    rows, cols, wts = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = ids[1:-1, 1:-1]
        b = ids[1 + dy : h + 1 + dy, 1 + dx : w + 1 + dx]
        m = (a >= 0) & (b >= 0)
        if dx and dy:
            m &= (ids[1 + dy : h + 1 + dy, 1:-1] >= 0) & (ids[1:-1, 1 + dx : w + 1 + dx] >= 0)
        rows.append(a[m]), cols.append(b[m]), wts.append(np.full(int(m.sum()), math.hypot(dx, dy)))
    n = int(free.sum())
    G = coo_matrix((np.concatenate(wts), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    yy, xx = np.nonzero(free)
    sc = g.world_to_cell(pb.start_xy_m)
    gc = g.world_to_cell(pb.goal_xy_m)
    d2s = (xx - sc[0]) ** 2 + (yy - sc[1]) ** 2
    d2g = (xx - gc[0]) ** 2 + (yy - gc[1]) ** 2
    a, b = int(np.argmin(d2s)), int(np.argmin(d2g))
    _, pred = dijkstra(G, directed=False, indices=a, return_predecessors=True)
    if pred[b] < 0 and a != b:
        return None, time.perf_counter() - t0
    node = [b]
    while node[-1] != a:
        node.append(int(pred[node[-1]]))
    node = node[::-1]
    cells = np.column_stack([xx[node], yy[node]])
    xy = np.vstack([pb.start_xy_m, g.cell_to_world(cells), pb.goal_xy_m])
    return xy, time.perf_counter() - t0


def smooth_like_gaplan(pb, xy: np.ndarray, degree: int = 3) -> np.ndarray:
    """The same B-spline smoothing: the grid path, thinned to control points every half
    robot radius of arc length, as the control polygon of a clamped cubic B-spline."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    n = max(2, int(s[-1] / (0.5 * pb.radius_m)))
    u = np.linspace(0, s[-1], n + 1)
    ctrl = np.column_stack([np.interp(u, s, xy[:, 0]), np.interp(u, s, xy[:, 1])])
    return bspline.sample_dense_enough(ctrl[None], degree, 0.5 * min(pb.grid.resolution_m, pb.radius_m))[0]


def ompl_plan(pb, name: str, seconds: float, seed: int):
    try:
        from ompl import base as ob, geometric as og, util as ou
    except ImportError:
        return "missing", 0.0
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(int(seed) + 1)
    g = pb.grid
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, g.origin_xy_m[0])
    bounds.setHigh(0, g.origin_xy_m[0] + g.size_m[0])
    bounds.setLow(1, g.origin_xy_m[1])
    bounds.setHigh(1, g.origin_xy_m[1] + g.size_m[1])
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    cs = pb.cspace
    buf = np.zeros((1, 2))

    def valid(state):
        buf[0, 0], buf[0, 1] = state[0], state[1]
        return bool(cs.is_free(buf)[0])

    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    # motion checks at the same spacing gaplan samples its splines at
    si.setStateValidityCheckingResolution(0.5 * min(g.resolution_m, pb.radius_m) / space.getMaximumExtent())
    st, gl = space.allocState(), space.allocState()
    st[0], st[1] = float(pb.start_xy_m[0]), float(pb.start_xy_m[1])
    gl[0], gl[1] = float(pb.goal_xy_m[0]), float(pb.goal_xy_m[1])
    ss.setStartAndGoalStates(st, gl)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    ss.setPlanner(og.RRTstar(si) if name == "rrtstar" else og.BITstar(si))
    t = time.perf_counter()
    solved = ss.solve(float(seconds))
    dt = time.perf_counter() - t
    if not solved or not ss.haveExactSolutionPath():
        return None, dt
    p = ss.getSolutionPath()
    xy = np.array([[p.getState(i)[0], p.getState(i)[1]] for i in range(p.getStateCount())])
    return xy, dt


# ----------------------------------------------------------------------------- 1. planners


def problems(quick: bool):
    out = []
    for name in ("s1", "s2", "s3"):
        scn = load_scenario(SC / f"{name}.yaml")
        out.append((name, name, scn, None))
    pairs = yaml.safe_load((SC / "benchmark_pairs.yaml").read_text())
    for mname, m in pairs["maps"].items():
        for k, p in enumerate(m["pairs"][: 1 if quick else None]):
            scn = parse_scenario({"map": m["map"], "units": "metres", "start": p["start"], "goal": p["goal"]}, source=mname, base_dir=SC)
            # the fixed pairs carry their reference, made once on a fine lattice (a 256 m map's
            # 0.08 m door bands need more nodes than a per-run reference can afford)
            out.append((mname, f"{mname}#{k}", scn, p["geodesic_m"]))
    return out


def bench_planners(quick: bool) -> list[dict]:
    seeds = 3 if quick else 10
    rows: dict[tuple[str, str], list] = {}
    for mapname, label, scn, ref in problems(quick):
        pb = build_problem(scn)
        judge = CSpace(pb.grid, pb.radius_m, "sparse")
        ref = ref if ref is not None else geodesic_length(pb.cspace, pb.start_xy_m, pb.goal_xy_m)
        runs = {}
        t_default = []
        for seed in range(seeds):
            xy, dt = run_gaplan(pb, scn.planner, seed)
            t_default.append(dt)
            runs.setdefault("gaplan-default", []).append((xy, dt))
        budget = statistics.median(t_default)
        seed_cfg = load_scenario(SC / "s1.yaml", ["planner.preset=seed"]).planner.model_copy(update={"seed": 1})
        for seed in range(seeds if (not quick and mapname in ("s1", "s2", "s3")) else (1 if not quick else 0)):
            runs.setdefault("gaplan-seed", []).append(run_gaplan(pb, seed_cfg, seed))
        xy, dt = astar8(pb)
        runs["astar8"] = [(xy, dt)]
        t = time.perf_counter()
        sm = smooth_like_gaplan(pb, xy) if xy is not None else None
        runs["astar8-smoothed"] = [(sm, dt + time.perf_counter() - t)]
        for planner in ("rrtstar", "bitstar"):
            for seed in range(seeds):
                xy, dt = ompl_plan(pb, planner, budget, seed)
                if isinstance(xy, str):
                    break
                runs.setdefault(f"ompl-{planner}", []).append((xy, dt))
        for planner, rs in runs.items():
            for xy, dt in rs:
                m = path_metrics(pb, xy, ref, judge) if xy is not None else None
                ok = m is not None and m["collision_free"]
                rows.setdefault((planner, mapname), []).append({"problem": label, "success": ok, "time_s": dt, **(m or {})})
        print(label, {p: f"{np.median([r['time_s'] for r in rows[(p, mapname)]]):.3f}s" for p in runs}, flush=True)
    out = []
    for (planner, mapname), rs in rows.items():
        ok = [r for r in rs if r["success"]]
        out.append({
            "planner": planner, "map": mapname, "runs": len(rs), "success_rate": len(ok) / len(rs),
            "median_length_ratio": statistics.median(r["length_ratio"] for r in ok) if ok else None,
            "median_time_s": statistics.median(r["time_s"] for r in rs),
            "median_min_clearance_m": statistics.median(r["min_clearance_m"] for r in ok) if ok else None,
            "median_max_curvature": statistics.median(r["max_curvature"] for r in ok) if ok else None,
        })
    return out


# ----------------------------------------------------------------------------- 4. scaling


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

    from gaplan_mj.scene import build_scene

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


# ----------------------------------------------------------------------------- report


def write_markdown(res: dict, path: Path, plot_dir: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    P = res["planners"]
    maps = list(dict.fromkeys(r["map"] for r in P))
    names = ["gaplan-default", "gaplan-seed", "astar8", "astar8-smoothed", "ompl-rrtstar", "ompl-bitstar"]
    lines = ["# Benchmarks", "", f"Made by `python scripts/bench.py{' --quick' if res['quick'] else ''}` on {res['machine']}; "
             "raw figures in `docs/results/bench.json`. Medians over runs; OMPL planners get gaplan `default`'s median wall time "
             "on each problem. Length ratio = path length / fast-marching geodesic on the same C-space. A path counts as a "
             "success only if collision-free for the robot disc, judged by an exact C-space to within 1 cm. "
             f"OMPL: {res.get('ompl', 'installed')}.", ""]

    def cell(r, k, fmt):
        return "—" if r is None or r.get(k) is None else fmt.format(r[k])

    for title, key, fmt in (("Success rate", "success_rate", "{:.0%}"), ("Median length ratio", "median_length_ratio", "{:.3f}"),
                            ("Median plan time [s]", "median_time_s", "{:.3f}"), ("Median min clearance [m]", "median_min_clearance_m", "{:.3f}"),
                            ("Median max curvature [1/m]", "median_max_curvature", "{:.1f}")):
        lines += [f"## {title}", "", "| map | " + " | ".join(names) + " |", "| --- |" + " --- |" * len(names)]
        for m in maps:
            row = {r["planner"]: r for r in P if r["map"] == m}
            lines.append(f"| {m} | " + " | ".join(cell(row.get(n), key, fmt) for n in names) + " |")
        lines.append("")
    f = res["fitness"]
    lines += ["## Fitness throughput", "", f"One `seed` run's {f['ga']['evaluations']} GA evaluations: vectorised {f['ga']['vectorised_s']:.2f} s, "
              f"per-individual loop {f['ga']['loop_s']:.2f} s — **{f['ga']['speedup']:.1f}×** ({f['ga']['evals_per_s_vectorised']:.0f} vs "
              f"{f['ga']['evals_per_s_loop']:.0f} evaluations/s). Its random-initialisation candidates: {f['init']['speedup']:.1f}×.", ""]
    c = res["cspace"]
    big = [k for k in c if k.endswith("_dense") and "x" in k]
    if big:
        n = big[0].split("_")[0]
        lines += [f"Dense against sparse C-space on a {n} map: dense {c[n + '_dense']['memory_MB']:.0f} MB, {c[n + '_dense']['clearance_100k_s'] * 1e3:.1f} ms per 100k queries; "
                  f"sparse {c[n + '_sparse']['memory_MB']:.0f} MB, {c[n + '_sparse']['clearance_100k_s'] * 1e3:.0f} ms per 100k queries.", ""]
    s = res["tracking"]
    lines += ["## Tracking", "", "| scenario | controller | reach / minimum time | max / RMS crosstrack [mm] | collisions | × real time |", "| --- | --- | --- | --- | --- | --- |"]
    for ctl in ("pid", "p_leader"):
        for name, r in s.get(ctl, {}).items():
            lines.append(f"| {name} | {ctl} | {r['time_ratio']:.2f} | {r['max_crosstrack_m'] * 1e3:.1f} / {r['rms_crosstrack_m'] * 1e3:.1f} | {r['collisions']} | {r['realtime_factor']:.0f} |")
    bare = s.get("bare_steps_per_s", {})
    if bare:
        lines += ["", "Bare stepping rate of the compiled scene (the ceiling): " + ", ".join(f"{k} {v['sensors_every_step']:.0f} steps/s" for k, v in bare.items()) + "."]
    sc = res["scaling"]
    lines += ["", "## Scaling", "", "| map cells | C-space | build [s] | plan [s] | peak memory [MB] | waypoints |", "| --- | --- | --- | --- | --- | --- |"]
    for n, r in sc["plan_vs_map_size"].items():
        lines.append(f"| {n}² | {r['representation']} | {r['cspace_s']:.2f} | {r['plan_s']:.3f} | {r['peak_MB']:.0f} | {r['waypoints']} |")
    lines += ["", f"| errand [m] ({'1000' if res['quick'] else '1500'}² map) | plan [s] | path length [m] | waypoints |", "| --- | --- | --- | --- |"]
    for L, r in sc["plan_vs_path_length_m"].items():
        lines.append(f"| {L} | {r['plan_s']:.3f} | {r['length_m']:.1f} | {r['waypoints']} |")
    lines += ["", "| wall geoms | steps/s (sensors off) |", "| --- | --- |"] + [f"| {k} | {v:.0f} |" for k, v in sc["steps_per_s_vs_wall_geoms"].items()]
    # plots
    plot_dir.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 3.6), dpi=110)
    for i, n in enumerate(names):
        xs, ys = [], []
        for j, m in enumerate(maps):
            r = next((r for r in P if r["map"] == m and r["planner"] == n), None)
            if r and r["median_length_ratio"] is not None:
                xs.append(j + (i - 2.5) * 0.12)
                ys.append(r["median_length_ratio"])
        ax.plot(xs, ys, "o", label=n, ms=5)
    ax.set_xticks(range(len(maps)), maps, rotation=30, fontsize=7)
    ax.set_ylabel("median length / geodesic")
    ax.axhline(1.0, color="0.6", lw=0.8)
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(plot_dir / "bench_length_ratio.png")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(5, 3.4), dpi=110)
    ns = list(sc["plan_vs_map_size"])
    ax.plot(ns, [sc["plan_vs_map_size"][n]["cspace_s"] for n in ns], "o-", label="C-space build")
    ax.plot(ns, [sc["plan_vs_map_size"][n]["plan_s"] for n in ns], "s-", label="plan")
    ax.set_xlabel("map side [cells]")
    ax.set_ylabel("s")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(plot_dir / "bench_scaling.png")
    plt.close(fig)
    lines += ["", "![median length ratio by planner and map](img/bench_length_ratio.png)", "", "![C-space build and plan time against map size](img/bench_scaling.png)", ""]
    path.write_text("\n".join(lines) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a subset that finishes in under two minutes")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "bench.json")
    ap.add_argument("--markdown", type=Path, default=ROOT / "docs" / "benchmarks.md")
    ap.add_argument("--sections", default="planners,fitness,cspace,tracking,scaling",
                    help="comma-separated subset to measure (the rest comes from --reuse)")
    ap.add_argument("--reuse", type=Path, help="an earlier JSON whose other sections are kept")
    args = ap.parse_args()
    want = set(args.sections.split(","))
    import platform

    import bench_cspace
    import bench_fitness
    import bench_sim

    res = json.loads(args.reuse.read_text()) if args.reuse else {}
    res.update({"quick": args.quick, "machine": f"{platform.machine()}, {platform.python_version()}, 2 cores"})
    if "planners" in want:
        try:
            import ompl  # noqa: F401

            res["ompl"] = "installed"
        except ImportError:
            res["ompl"] = "not installed: its rows are skipped (pip install ompl)"
        res["planners"] = bench_planners(args.quick)
    if "fitness" in want:
        pb, scn, X_init, X_ga = bench_fitness.capture("s3")
        from gaplan_mj.planner import PathFitness

        fit = PathFitness(pb, X_ga.shape[1] // 2, scn.planner)
        reps = 1 if args.quick else 3
        res["fitness"] = {"ga": bench_fitness.compare(fit, X_ga, 40, reps), "init": bench_fitness.compare(fit, X_init[: len(X_ga)], 40, reps)}
        res["fitness_speedup_vs_loop"] = res["fitness"]["ga"]["speedup"]
    if "cspace" in want:
        sys.argv = ["bench_cspace"] + (["--quick"] if args.quick else [])
        import contextlib
        import io

        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            bench_cspace.main()
        res["cspace"] = json.loads(buf.getvalue())
    if "tracking" in want:
        tracking = {"pid": {}, "p_leader": {}, "bare_steps_per_s": {}}
        for name in ("s1", "s2", "s3"):
            tracking["pid"][name], pbn = bench_sim.drive(name)
            if not args.quick:
                tracking["p_leader"][name], _ = bench_sim.drive(name, ["controller.type=p_leader", "sim.max_time=900"])
            tracking["bare_steps_per_s"][name] = bench_sim.bare_rate(pbn, 1.0 if args.quick else 5.0)
        res["tracking"] = tracking
        res["sim_realtime_factor"] = {k: v["realtime_factor"] for k, v in tracking["pid"].items()}
    if "scaling" in want:
        res["scaling"] = bench_scaling(args.quick)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=1, default=float))
    write_markdown(res, args.markdown, args.markdown.parent / "img")
    print(f"wrote {args.out} and {args.markdown}")


if __name__ == "__main__":
    main()
