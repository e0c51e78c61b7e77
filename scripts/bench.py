"""The planner benchmark: gaplan against OMPL in C++, grid search and its own seeding.

    python scripts/bench.py            # full run: writes docs/benchmarks.md, docs/img/, docs/results/
    python scripts/bench.py --quick    # a few problems per map, two budgets: writes runs/bench-quick/
    python scripts/bench.py --out DIR  # anything, written under DIR (docs/ untouched)

Every planner plans on the same C-space and every path is judged the same way:

* **Reference.** The exact shortest path of the disc among the map's square cells (a
  tangent graph over the inflated convex corners, `gaplan_mj.tangent`) at the radius the
  judge accepts, ``radius - 1 cm``: no accepted path can be shorter. A run below 0.999 x
  its reference is reported as a defect of the reference, never counted as a win.
* **Judge.** The path handed on, resampled every 1 cm, with the exact clearance: a
  success keeps ``radius - 1 cm`` everywhere (the planner's stated 1 cm).
* **OMPL** in C++ (``bench/ompl_grid``, built here with cmake against Debian's
  libompl-dev): a state is one lookup in a bitmap of the C-space on gaplan's lattice
  (a quarter cell on the SLAM maps), a motion is checked every half of min(cell, radius)
  (gaplan's own sampling), the path-length objective, default parameters, and each
  solution with and without ``simplifySolution()``'s simplifier. Anytime planners run
  once for the longest budget and report their path at every budget on the way.
* **gaplan** ``default`` with ``planner.time_budget_s`` at each budget and with its own
  stopping rule; its seeding alone (routes and string pulling, no generations); the
  ``seed`` preset (Table 2; on the fixed pairs only, at 5-30 s a plan).
* **Grid search**: 8-connected Dijkstra (A*'s path) over the free cell centres; the same
  string-pulled (any-angle); and that smoothed afterwards by the same B-spline.

Problem sets: the fixed pairs (``scenarios/benchmark_pairs.yaml``, and s1-s3), which
earlier sessions tuned on; seeded random pairs nobody tuned on (straight line blocked,
at least 3 m apart); and pairs from each MovingAI map's ``.scen`` file. Planning times
leave out the C-space build, which is measured per map and reported with the end-to-end
wall time of ``gaplan-run --no-sim``.

Outputs: one JSON line per run (``bench_runs.jsonl``), aggregates (``bench.json``), an
OMPL benchmark log per map (``ompl_logs/``, for ``ompl_benchmark_statistics.py`` and
Planner Arena), ``benchmarks.md`` and plots.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import os
import platform
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import yaml

from gaplan_mj.planner import bspline
from gaplan_mj.planner import routing
from gaplan_mj.planner import tangent
from gaplan_mj.benchmark import ompl_cpp, path_metrics, random_pairs, scen_problems, timed_process, write_ompl_log
from gaplan_mj.benchmark.problems import Problem
from gaplan_mj.config import load_scenario, parse_scenario
from gaplan_mj.grid.cspace import THRESHOLD_TOLERANCE_M
from gaplan_mj.planner.search import plan
from gaplan_mj.planner.problem import PlanningProblem, build_problem, to_world

ROOT = Path(__file__).resolve().parents[1]
SC = ROOT / "scenarios"
BUDGETS = (0.05, 0.1, 0.25, 0.5, 1.0, 2.0)
ANYTIME = ("bitstar", "abitstar", "aitstar", "rrtstar", "informed_rrtstar")

#: map name -> (map set, map spec relative to scenarios/, .scen file or None)
MAPS = {
    "lab": ("lab", {"file": "maps/lab.yaml"}, None),
    "linorobot_lab": ("ros", {"file": "maps/ros_linorobot_lab/lab.yaml"}, None),
    "nav2_depot": ("ros", {"file": "maps/ros_nav2_depot/depot.yaml"}, None),
    "tb3_world": ("ros", {"file": "maps/ros_tb3_world/map.yaml"}, None),
    "dao_arena": ("movingai", {"file": "maps/movingai_dao_arena/arena.map", "resolution": 0.5}, "maps/movingai_dao_arena/arena.map.scen"),
    "room-32-32-4": ("movingai", {"file": "maps/movingai_mapf_room-32-32-4/room-32-32-4.map", "resolution": 0.5},
                     "maps/movingai_mapf_room-32-32-4/room-32-32-4-even-1.scen"),
    "8room_000": ("movingai", {"file": "maps/movingai_rooms_8room_000/8room_000.map", "resolution": 0.5}, "maps/movingai_rooms_8room_000/8room_000.map.scen"),
}
SET_TITLES = {"lab": "stand-in lab (s1-s3's map)", "ros": "ROS SLAM maps", "movingai": "MovingAI maps (0.5 m/cell)"}


@dataclass
class MapState:
    """What every worker shares about a map (built once in the parent, inherited by fork)."""

    name: str
    map_set: str
    pb: PlanningProblem
    cspace_s: float
    bitmap_path: Path | None
    bitmap: ompl_cpp.Bitmap | None


MAP_STATE: dict[str, MapState] = {}
OPTS: dict = {}


# ----------------------------------------------------------------------------- baselines


def grid_path(pb: PlanningProblem) -> np.ndarray | None:
    """8-connected shortest path (no corner cutting) over the free cell centres: the path
    A* returns with an admissible heuristic; scipy's Dijkstra computes it in C."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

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
    sc, gc = g.world_to_cell(pb.start_xy_m), g.world_to_cell(pb.goal_xy_m)
    a = int(np.argmin((xx - sc[0]) ** 2 + (yy - sc[1]) ** 2))
    b = int(np.argmin((xx - gc[0]) ** 2 + (yy - gc[1]) ** 2))
    _, pred = dijkstra(G, directed=False, indices=a, return_predecessors=True)
    if pred[b] < 0 and a != b:
        return None
    node = [b]
    while node[-1] != a:
        node.append(int(pred[node[-1]]))
    cells = np.column_stack([xx[node[::-1]], yy[node[::-1]]])
    return np.vstack([pb.start_xy_m, g.cell_to_world(cells), pb.goal_xy_m])


def smooth_like_gaplan(pb: PlanningProblem, xy: np.ndarray, degree: int = 3) -> np.ndarray:
    """The same B-spline afterwards: the path, resampled every half robot radius, as the
    control polygon of a clamped cubic B-spline (what "smooth the A* path" means)."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    n = max(2, int(s[-1] / (0.5 * pb.radius_m)))
    u = np.linspace(0, s[-1], n + 1)
    ctrl = np.column_stack([np.interp(u, s, xy[:, 0]), np.interp(u, s, xy[:, 1])])
    return bspline.sample_dense_enough(ctrl[None], degree, 0.5 * min(pb.grid.resolution_m, pb.radius_m))[0]


# ----------------------------------------------------------------------------- one problem


def run_problem(task) -> tuple[list[dict], dict]:
    """Every planner on one problem (none with ``seeds == []``: the reference alone);
    returns the run rows and the reference record. A failure is caught and reported in
    the record (``error``), so one problem cannot end a long run."""
    prob = task[0]
    try:
        return _run_problem(*task)
    except Exception as e:  # noqa: BLE001 - reported, counted, and shown in the markdown
        import traceback

        return [], {"problem": prob.name, "map": prob.map_name, "problem_set": prob.problem_set, "error": repr(e),
                    "traceback": traceback.format_exc(limit=4)}


def _run_problem(prob: Problem, seeds: list[int]) -> tuple[list[dict], dict]:
    M = MAP_STATE[prob.map_name]
    budgets = OPTS["budgets"]
    pb = replace(M.pb, start_xy_m=np.array(prob.start_xy_m), goal_xy_m=np.array(prob.goal_xy_m))
    cs = pb.cspace
    t = time.perf_counter()
    ref = tangent.shortest_path(cs, pb.start_xy_m, pb.goal_xy_m, radius_m=pb.radius_m - THRESHOLD_TOLERANCE_M)
    ref_s = time.perf_counter() - t
    full = tangent.shortest_path(cs, pb.start_xy_m, pb.goal_xy_m)
    refrec = {"problem": prob.name, "map": prob.map_name, "map_set": M.map_set, "problem_set": prob.problem_set,
              "reference_m": ref.length_m, "reference_full_radius_m": full.length_m, "reference_s": ref_s,
              "reference_circles": ref.circles, "octile_m": prob.octile_m,
              "reference_traversal_s": path_metrics(cs, ref.xy_m, ref.length_m, pb.radius_m, 1.0)["traversal_time_s"]}
    if not seeds:  # a resumed run's finished problem: its reference record only
        return [], refrec
    rows: list[dict] = []

    def emit(planner, variant, budget, seed, xy, plan_s, **extra):
        row = {"map_set": M.map_set, "map": prob.map_name, "problem": prob.name, "problem_set": prob.problem_set,
               "planner": planner, "variant": variant, "budget_s": budget, "seed": seed, "plan_time_s": plan_s,
               "cspace_s": M.cspace_s, "reference_m": ref.length_m}
        if xy is None or len(xy) < 2:
            row.update({"success": False, "found": False})
        else:
            row.update({"found": True, **path_metrics(cs, xy, ref.length_m, pb.radius_m, THRESHOLD_TOLERANCE_M)})
        row.update(extra)
        rows.append(row)

    base = pb.scenario.planner
    seed_cfg = load_scenario(SC / "s1.yaml", ["planner.preset=seed"]).planner
    for seed in seeds:
        for b in list(budgets) + [None]:
            r = plan(pb, base.model_copy(update={"time_budget_s": b}), np.random.default_rng(seed), keep_population=False)
            emit("gaplan-default", "", b, seed, r.path_xy_m if r.feasible else None, r.time_s, generations=r.generations, stop_reason=r.stop_reason)
        cfg0 = base.model_copy(update={"max_generations": 0, "min_generations": 0, "grow_waypoints": False})
        r = plan(pb, cfg0, np.random.default_rng(seed), keep_population=False)
        emit("gaplan-seeding", "", None, seed, r.path_xy_m if r.feasible else None, r.time_s)
        if OPTS["seed_preset"] and prob.problem_set == "fixed":  # the report's Table 2: 5-30 s a plan
            r = plan(pb, seed_cfg.model_copy(update={"seed": seed}), np.random.default_rng(seed), keep_population=False)
            emit("gaplan-seed-preset", "", None, seed, r.path_xy_m if r.feasible else None, r.time_s, generations=r.generations)
    t = time.perf_counter()
    gp = grid_path(pb)
    t_grid = time.perf_counter() - t
    emit("astar8", "", None, 0, gp, t_grid)
    if gp is not None:
        t = time.perf_counter()
        sp = routing.string_pull(cs, gp, pb.radius_m)
        t_sp = t_grid + time.perf_counter() - t
        emit("astar8-sp", "", None, 0, sp, t_sp)
        t = time.perf_counter()
        sm = smooth_like_gaplan(pb, sp)
        emit("astar8-sp-bspline", "", None, 0, sm, t_sp + time.perf_counter() - t)
    if OPTS.get("ompl_exe") is not None:
        out = ompl_cpp.run(OPTS["ompl_exe"], M.bitmap_path, M.bitmap, [(prob.name.replace(" ", "_"), prob.start_xy_m, prob.goal_xy_m)],
                           budgets=budgets, planners=OPTS["ompl_planners"], seeds=seeds,
                           motion_step_m=0.5 * min(pb.grid.resolution_m, pb.radius_m), work_dir=Path(OPTS["work"]),
                           tag=f"{os.getpid()}_{abs(hash(prob.name))}")
        for o in out:
            name = f"ompl-{o['planner']}"
            b = o["budget_s"] if o["planner"] in ANYTIME else None
            if o["solved"]:
                emit(name, "raw", b, o["seed"], np.asarray(o["raw"]), o["solve_s"])
                emit(name, "simplified", b, o["seed"], np.asarray(o["simplified"]), o["solve_s"] + o["simplify_s"], simplify_s=o["simplify_s"])
            else:
                emit(name, "raw", b, o["seed"], None, o["solve_s"])
                emit(name, "simplified", b, o["seed"], None, o["solve_s"])
    return rows, refrec


# ----------------------------------------------------------------------------- set-up


def prepare_maps(names, tmp: Path) -> None:
    pairs = yaml.safe_load((SC / "benchmark_pairs.yaml").read_text())["maps"]
    for name in names:
        mset, spec, _ = MAPS[name]
        if name == "lab":
            scn = load_scenario(SC / "s1.yaml")
        else:
            p = pairs[name]["pairs"][0]
            scn = parse_scenario({"map": spec, "units": "metres", "start": p["start"], "goal": p["goal"], "robot": {"margin": 0.03}},
                                 source=name, base_dir=SC)
        t = time.perf_counter()
        pb = build_problem(scn)
        cspace_s = time.perf_counter() - t
        bm = bpath = None
        if OPTS.get("ompl_exe") is not None:
            bm = ompl_cpp.cspace_bitmap(pb.cspace, THRESHOLD_TOLERANCE_M)
            bpath = bm.write(tmp / f"{name}.grid")
        MAP_STATE[name] = MapState(name, mset, pb, cspace_s, bpath, bm)
        print(f"{name}: {pb.grid.width} x {pb.grid.height} at {pb.grid.resolution_m} m, C-space {cspace_s:.2f} s"
              + (f", OMPL bitmap {bm.free.shape[1]} x {bm.free.shape[0]} at {bm.spacing_m * 100:.2f} cm (shrunk {bm.shrink_m * 1000:.1f} mm)" if bm else ""),
              flush=True)


def problem_sets(names, n_random: int, n_scen: int, n_fixed: int | None) -> tuple[list[Problem], dict]:
    pairs = yaml.safe_load((SC / "benchmark_pairs.yaml").read_text())["maps"]
    out: list[Problem] = []
    scen_counts = {}
    for name in names:
        M = MAP_STATE[name]
        if name == "lab":
            fixed = []
            for k in ("s1", "s2", "s3"):  # s1-s3 share the lab's grid: their cells to world, no C-space rebuilt
                scn = load_scenario(SC / f"{k}.yaml")
                a, b = (tuple(map(float, to_world(scn, M.pb.grid, getattr(scn, key), key))) for key in ("start", "goal"))
                fixed.append(Problem(f"lab#{k}", "lab", "fixed", a, b))
        else:
            fixed = [Problem(f"{name}#f{k}", name, "fixed", tuple(p["start"]), tuple(p["goal"])) for k, p in enumerate(pairs[name]["pairs"])]
        out += fixed[:n_fixed]
        out += random_pairs(M.pb.cspace, name, n_random)
        scen = MAPS[name][2]
        if scen and n_scen:
            ps, counts = scen_problems(M.pb.cspace, name, SC / scen, n_scen)
            out += ps
            scen_counts[name] = counts
    return out, scen_counts


def end_to_end(names, tmp: Path, reps: int) -> dict:
    """Wall time of ``gaplan-run --no-sim`` (import, map, C-space, plan, summary) on each
    map's first fixed problem, the median of ``reps`` runs, and the summary's own split."""
    pairs = yaml.safe_load((SC / "benchmark_pairs.yaml").read_text())["maps"]
    out = {}
    for name in names:
        if name == "lab":
            scen = SC / "s1.yaml"
        else:
            p = pairs[name]["pairs"][0]
            spec = dict(MAPS[name][1])
            spec["file"] = str((SC / spec["file"]).resolve())
            scen = tmp / f"e2e_{name}.yaml"
            scen.write_text(yaml.safe_dump({"name": f"e2e_{name}", "map": spec, "units": "metres", "start": p["start"], "goal": p["goal"]}))
        js = tmp / f"e2e_{name}.json"
        runs = [timed_process([sys.executable, str(ROOT / "scripts" / "run_scenario.py"), str(scen), "--no-sim", "--no-rrd", "--no-pictures",
                               "--quiet", "--summary", str(js)]) for _ in range(reps)]
        summ = json.loads(js.read_text()) if js.exists() else {}
        walls = [r[0] for r in runs]
        out[name] = {"wall_s": statistics.median(walls), "runs": walls, "peak_MiB": statistics.median(r[1] for r in runs),
                     "status": summ.get("status"), "plan_s": (summ.get("plan") or {}).get("time_s"), "timing": summ.get("timing")}
        print(f"end to end {name}: {out[name]['wall_s']:.2f} s", flush=True)
    return out


# ----------------------------------------------------------------------------- aggregates


def _med(v):
    v = [x for x in v if x is not None and not (isinstance(x, float) and math.isnan(x))]
    return statistics.median(v) if v else None


def aggregate(rows: list[dict]) -> list[dict]:
    groups = defaultdict(list)
    for r in rows:
        for mkey in (r["map"], r["map_set"]):
            groups[(mkey, r["problem_set"], r["planner"], r["variant"], r["budget_s"])].append(r)
            groups[(mkey, "all", r["planner"], r["variant"], r["budget_s"])].append(r)
    out = []
    for (where, pset, planner, variant, budget), rs in groups.items():
        ok = [r for r in rs if r["success"]]
        out.append({
            "where": where, "problem_set": pset, "planner": planner, "variant": variant, "budget_s": budget, "runs": len(rs),
            "success_rate": len(ok) / len(rs),
            "median_length_ratio": _med([r["length_ratio"] for r in ok]),
            "median_plan_time_s": _med([r["plan_time_s"] for r in rs]),
            "median_traversal_time_s": _med([r["traversal_time_s"] for r in ok]),
            "median_min_clearance_m": _med([r["min_clearance_m"] for r in ok]),
            "median_mean_clearance_m": _med([r["mean_clearance_m"] for r in ok]),
            "median_max_curvature": _med([r["max_curvature"] for r in ok]),
            "median_angle_over_length": _med([r["angle_over_length"] for r in ok]),
            "median_cusps": _med([r["cusps"] for r in ok]),
            "below_reference": sum(1 for r in ok if r["length_ratio"] < 0.999),
        })
    return out


def ga_over_seeding(rows: list[dict]) -> dict:
    """Per map set: the GA's own result (its stopping rule) against its seeding alone, on
    the same problem and seed: median change in length and in traversal time [%]."""
    by = defaultdict(dict)
    for r in rows:
        if r["planner"] in ("gaplan-default", "gaplan-seeding") and r["budget_s"] is None and r["success"]:
            by[(r["problem"], r["seed"])][r["planner"]] = r
    out = defaultdict(lambda: {"length": [], "time": [], "seeding_ratio": [], "default_ratio": []})
    for (prob, seed), d in by.items():
        if len(d) == 2:
            a, b = d["gaplan-seeding"], d["gaplan-default"]
            for key in (a["map_set"], "all"):
                o = out[key]
                o["length"].append(100 * (b["length_m"] / a["length_m"] - 1))
                o["time"].append(100 * (b["traversal_time_s"] / a["traversal_time_s"] - 1))
                o["seeding_ratio"].append(a["length_ratio"])
                o["default_ratio"].append(b["length_ratio"])
    return {k: {"pairs": len(v["length"]), "median_length_change_pct": _med(v["length"]), "median_time_change_pct": _med(v["time"]),
                "median_seeding_ratio": _med(v["seeding_ratio"]), "median_default_ratio": _med(v["default_ratio"])} for k, v in out.items()}


def pair_by_pair(rows: list[dict], budgets, other: str = "ompl-bitstar", variant: str = "simplified") -> dict:
    """Per map set, on the random and ``.scen`` pairs both solve: gaplan ``default``'s
    length over ``other``'s (``variant``) [%], median, and how many pairs gaplan's is no
    longer, at each budget (``same_budget``) and at equal wall time (``equal_time``:
    ``other`` at the smallest budget not below gaplan's actual plan time, so it had at
    least as long; a run that overran the largest budget is left out)."""
    by = {}
    for r in rows:
        if r["problem_set"] in ("random", "scen") and r["budget_s"] is not None:
            by[(r["planner"], r["variant"], r["problem"], r["budget_s"])] = r
    out = defaultdict(lambda: {"same_budget": {}, "equal_time": {}})
    cells = defaultdict(list)
    for (planner, _, prob, b), g in by.items():
        if planner != "gaplan-default" or not g["success"]:
            continue
        later = [bb for bb in budgets if bb >= g["plan_time_s"]]
        for kind, bb in (("same_budget", b), ("equal_time", later[0] if later else None)):
            o = by.get((other, variant, prob, bb)) if bb is not None else None
            if o is not None and o["success"]:
                cells[(g["map_set"], kind, b)].append(g["length_m"] / o["length_m"] - 1.0)
    for (ms, kind, b), d in cells.items():
        out[ms][kind][str(b)] = {"pairs": len(d), "median_pct": 100.0 * statistics.median(d), "no_longer": sum(x <= 0.0 for x in d)}
    return dict(out)


def write_logs(rows: list[dict], log_dir: Path, budgets) -> list[str]:
    props = [("time", float), ("solved", bool), ("solution length", float), ("length ratio", float), ("solution clearance", float),
             ("mean clearance", float), ("max curvature", float), ("angle over length", float), ("cusps", int), ("traversal time", float),
             ("reference length", float), ("problem", str), ("problem set", str), ("seed", int)]
    written = []
    by_map = defaultdict(lambda: defaultdict(list))
    for r in rows:
        name = r["planner"] + (f"+{r['variant']}" if r["variant"] and r["variant"] != "raw" else "") + (f"@{r['budget_s']}s" if r["budget_s"] is not None else "")
        ok = r["success"]
        by_map[r["map"]][name].append({
            "time": r["plan_time_s"], "solved": ok, "solution length": r.get("length_m") if ok else None,
            "length ratio": r.get("length_ratio") if ok else None, "solution clearance": r.get("min_clearance_m") if ok else None,
            "mean clearance": r.get("mean_clearance_m") if ok else None, "max curvature": r.get("max_curvature") if ok else None,
            "angle over length": r.get("angle_over_length") if ok else None, "cusps": r.get("cusps") if ok else None,
            "traversal time": r.get("traversal_time_s") if ok else None, "reference length": r["reference_m"],
            "problem": r["problem"], "problem set": r["problem_set"], "seed": r["seed"]})
    for m, planners in by_map.items():
        p = write_ompl_log(log_dir / f"{m}.log", m, dict(sorted(planners.items())), props, time_limit_s=max(budgets),
                           setup=f"gaplan_mj scripts/bench.py on {m}: every planner on the same C-space, judged by exact clearance")
        written.append(str(p))
    return written


# ----------------------------------------------------------------------------- report


TQ_PLANNERS = [("gaplan-default", ""), ("ompl-bitstar", "simplified"), ("ompl-abitstar", "simplified"), ("ompl-aitstar", "simplified"),
               ("ompl-informed_rrtstar", "simplified"), ("ompl-rrtstar", "simplified")]
CONST_PLANNERS = [("gaplan-default", "", "gaplan default, own stop"), ("gaplan-seeding", "", "gaplan seeding alone"),
                  ("gaplan-seed-preset", "", "gaplan `seed` preset"), ("astar8", "", "A* 8-conn."), ("astar8-sp", "", "A* + string pulling"),
                  ("astar8-sp-bspline", "", "A* + s.p. + B-spline"), ("ompl-rrtconnect", "simplified", "RRT-Connect + simplify")]


def _agg(agg, where, pset, planner, variant, budget):
    for a in agg:
        if (a["where"], a["problem_set"], a["planner"], a["variant"], a["budget_s"]) == (where, pset, planner, variant, budget):
            return a
    return None


def _cell(a, key="median_length_ratio", fmt="{:.3f}"):
    if a is None:
        return "—"
    v = a.get(key)
    s = "—" if v is None else fmt.format(v)
    return f"{s} ({a['success_rate']:.0%})"


def time_quality_plot(agg, where, pset, budgets, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.4, 5.6), dpi=110, sharex=True)
    for planner, variant in TQ_PLANNERS:
        xs, ys, ss = [], [], []
        for b in budgets:
            a = _agg(agg, where, pset, planner, variant, b)
            if a is None:
                continue
            # x: the wall time actually taken (a planner may overrun a small budget)
            xs.append(max(a["median_plan_time_s"] or b, 1e-3))
            ys.append(a["median_length_ratio"] if a["median_length_ratio"] is not None else np.nan)
            ss.append(100 * a["success_rate"])
        label = planner.replace("ompl-", "") + (" + simplify" if variant == "simplified" else "")
        ax1.plot(xs, ys, "o-", ms=4, label=label)
        ax2.plot(xs, ss, "o-", ms=4, label=label)
    for planner, variant, label in (("astar8-sp", "", "A* + string pulling"),):
        a = _agg(agg, where, pset, planner, variant, None)
        if a is not None and a["median_length_ratio"] is not None:
            ax1.plot([a["median_plan_time_s"]], [a["median_length_ratio"]], "k*", ms=9, label=label)
    ax1.axhline(1.0, color="0.6", lw=0.8)
    ax1.set_xscale("log")
    ax1.set_ylabel("median length / exact shortest")
    ax2.set_ylabel("success [%]")
    ax2.set_ylim(0, 105)
    ax2.set_xlabel("median wall time of the plan [s] (one point per budget: " + ", ".join(f"{b:g}" for b in budgets) + " s)")
    ax1.set_title(f"{SET_TITLES.get(where, where)}: {pset} pairs", fontsize=10)
    ax1.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def write_markdown(res: dict, md: Path, img_dir: Path, img_rel: str) -> None:
    agg, budgets = res["aggregates"], res["budgets"]
    sets = [s for s in ("lab", "ros", "movingai") if any(a["where"] == s for a in agg)]
    L = ["# Planner benchmark", "",
         f"Made by `{res['command']}` on {res['machine']} ({res['date']}); every run is a line of `bench_runs.jsonl` "
         f"({res['n_runs']} runs), aggregates in `bench.json`, OMPL benchmark logs in `ompl_logs/` (load them with "
         "`ompl_benchmark_statistics.py LOG -d bench.db` and open the database in Planner Arena). Method: `scripts/bench.py`'s docstring.", "",
         f"OMPL: {res['ompl']}.", "",
         "**Reference** = the exact shortest path of the disc among the square cells (tangent graph, `gaplan_mj.tangent`) at the judged "
         "radius (radius − 1 cm), so no accepted path can be shorter; **length ratio** = path length / reference. **Success** = the path "
         "handed on keeps radius − 1 cm everywhere by the exact clearance. Medians over successful runs; success rate in brackets. "
         f"Runs below 0.999 × reference: **{res['below_reference']}**.", ""]
    L += ["## Problem sets", "", "| map | map set | fixed | random | `.scen` | C-space build [s] | `gaplan-run --no-sim` end to end [s] |",
          "| --- | --- | --- | --- | --- | --- | --- |"]
    for m, info in res["maps"].items():
        e = res["end_to_end"].get(m, {})
        L.append(f"| {m} | {info['map_set']} | {info['fixed']} | {info['random']} | {info['scen']} | {info['cspace_s']:.2f} | "
                 f"{e.get('wall_s', float('nan')):.2f} |")
    if res["scen_counts"]:
        L += ["", "`.scen` pairs: " + "; ".join(f"{m}: {c['rows']} rows, {c['in_band']} with an optimal length of 3–40 m, "
                                             f"{c['infeasible_for_disc']} of those infeasible for the disc, {c['used']} used"
                                             for m, c in res["scen_counts"].items()) + "."]
        octs = [(r["octile_m"], r["reference_m"]) for r in res["references"] if r["octile_m"]]
        if octs:
            q = statistics.median(ref / o for o, ref in octs)
            L += ["", f"On those pairs our reference (disc, any angle) is a median {q:.3f} × the file's optimal octile length "
                      "(a point on the 8-connected grid)."]
    for s in sets:
        for pset in ("random", "fixed", "scen"):
            if not any(a["where"] == s and a["problem_set"] == pset for a in agg):
                continue
            L += ["", f"## {SET_TITLES[s]} — {pset} pairs: time against quality", "",
                  "Median length ratio (success rate) at each budget; `gaplan-default` runs with `planner.time_budget_s` = budget "
                  "(its median actual time in the last column: it finishes its generation and validation, so it can overrun a "
                  "small budget), OMPL planners with that solve time, then simplified.", "",
                  "| budget [s] | " + " | ".join(p.replace("ompl-", "") for p, _ in TQ_PLANNERS) + " | gaplan time [s] |",
                  "| --- |" + " --- |" * (len(TQ_PLANNERS) + 1)]
            for b in budgets:
                g = _agg(agg, s, pset, "gaplan-default", "", b)
                g_time = f"{g['median_plan_time_s']:.3f}" if g else "—"
                L.append(f"| {b:g} | " + " | ".join(_cell(_agg(agg, s, pset, p, v, b)) for p, v in TQ_PLANNERS) + f" | {g_time} |")
            L += ["", "| planner | length ratio (success) | plan time [s] | traversal time [s] | min clearance [m] | max curvature [1/m] | angle / length [rad/m] | cusps |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- |"]
            rows_c = CONST_PLANNERS + [(p, v, f"{p.replace('ompl-', '')} + simplify @ 1 s") for p, v in TQ_PLANNERS[1:]] + \
                [(p, "raw", f"{p.replace('ompl-', '')} raw @ 1 s") for p, _ in TQ_PLANNERS[1:2]]
            for p, v, label in rows_c:
                a = _agg(agg, s, pset, p, v, 1.0 if (p in dict(TQ_PLANNERS) and p != "gaplan-default") else None)
                if a is None:
                    continue
                f = lambda k, fm: "—" if a.get(k) is None else fm.format(a[k])  # noqa: E731
                L.append(f"| {label} | {_cell(a)} | {f('median_plan_time_s', '{:.3f}')} | {f('median_traversal_time_s', '{:.2f}')} | "
                         f"{f('median_min_clearance_m', '{:.3f}')} | {f('median_max_curvature', '{:.1f}')} | {f('median_angle_over_length', '{:.3f}')} | "
                         f"{f('median_cusps', '{:.0f}')} |")
            if pset == "random":
                L += ["", f"![time against quality, {SET_TITLES[s]}, random pairs]({img_rel}/bench_tq_{s}.png)"]
    L += ["", "## What the GA adds over its own seeding", "",
          "Same problem and seed: the seeding alone (routes, string pulling, the best seed's spline; no generations) against "
          "`default` with its own stopping rule.", "",
          "| map set | pairs | seeding ratio | default ratio | median length change | median traversal-time change |", "| --- | --- | --- | --- | --- | --- |"]
    for k, v in res["ga_over_seeding"].items():
        if v["pairs"]:
            L.append(f"| {SET_TITLES.get(k, k)} | {v['pairs']} | {v['median_seeding_ratio']:.4f} | {v['median_default_ratio']:.4f} | "
                     f"{v['median_length_change_pct']:+.2f} % | {v['median_time_change_pct']:+.2f} % |")
    if res.get("pair_by_pair"):
        L += ["", "## Pair by pair against BIT* + simplify", "",
              "Random and `.scen` pairs both solve: gaplan `default`'s length over BIT*'s (simplified), median, and in brackets the "
              "pairs where gaplan's is no longer. *Same budget*: both given the budget (gaplan overruns the small ones, "
              "\"gaplan time\" above). *Equal time*: BIT* at the smallest budget not below gaplan's actual plan time, so it had "
              "at least as long.", "",
              "| map set | pairing | " + " | ".join(f"{b:g} s" for b in budgets) + " |", "| --- | --- |" + " --- |" * len(budgets)]
        for ms, v in res["pair_by_pair"].items():
            for kind, label in (("same_budget", "same budget"), ("equal_time", "equal time")):
                c = [v[kind].get(str(b)) for b in budgets]
                L.append(f"| {SET_TITLES.get(ms, ms)} | {label} | " + " | ".join(
                    "—" if x is None else f"{x['median_pct']:+.3f} % ({x['no_longer']}/{x['pairs']})" for x in c) + " |")
    if res.get("errors"):
        L += ["", "## Problems that failed to run", ""] + [f"- {e['problem']}: `{e['error']}`" for e in res["errors"]]
    if res["defects"]:
        L += ["", "## Runs below 0.999 × reference (defects of the reference)", "", "| problem | planner | ratio |", "| --- | --- | --- |"]
        L += [f"| {d['problem']} | {d['planner']} {d['variant']} @ {d['budget_s']} | {d['length_ratio']:.4f} |" for d in res["defects"][:50]]
    L.append("")
    md.parent.mkdir(parents=True, exist_ok=True)
    md.write_text("\n".join(L))


# ----------------------------------------------------------------------------- main


def output_paths(quick: bool, out: Path | None) -> tuple[Path, Path, Path, str]:
    """Where a run writes ``(results dir, markdown, image dir, image dir relative to the
    markdown)``: docs/ only for a full run without ``--out``; ``--quick`` and ``--out``
    write under their own folder, so a trial run never replaces the published figures."""
    if out is None and not quick:
        return ROOT / "docs" / "results", ROOT / "docs" / "benchmarks.md", ROOT / "docs" / "img", "img"
    base = Path(out) if out is not None else ROOT / "runs" / "bench-quick"
    return base, base / "benchmarks.md", base / "img", "img"


def render(src: Path, res_dir: Path, md: Path, img_dir: Path, img_rel: str) -> None:
    import shutil

    res = json.loads((src / "bench.json").read_text())
    if "pair_by_pair" not in res:  # a run made before the table was: from its runs
        runs = [json.loads(line) for line in (src / "bench_runs.jsonl").read_text().splitlines() if line.strip()]
        res["pair_by_pair"] = pair_by_pair(runs, res["budgets"])
    if "rendered" not in res["command"]:
        res["command"] += f"`, rendered here by `python scripts/bench.py --render {src.relative_to(ROOT) if src.is_relative_to(ROOT) else src}"
    if src.resolve() != res_dir.resolve():
        shutil.copy(src / "bench_runs.jsonl", res_dir / "bench_runs.jsonl")
        shutil.rmtree(res_dir / "ompl_logs", ignore_errors=True)
        shutil.copytree(src / "ompl_logs", res_dir / "ompl_logs")
        res["ompl_logs"] = [str(res_dir / "ompl_logs" / Path(p).name) for p in res["ompl_logs"]]
        (res_dir / "bench.json").write_text(json.dumps(res, indent=1, default=float))
    for s in ("lab", "ros", "movingai"):
        if any(a["where"] == s and a["problem_set"] == "random" for a in res["aggregates"]):
            time_quality_plot(res["aggregates"], s, "random", res["budgets"], img_dir / f"bench_tq_{s}.png")
    write_markdown(res, md, img_dir, img_rel)
    print(f"rendered {md} from {src}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one fixed, two random and two .scen pairs per map, budgets 0.1 and 0.5 s, one seed")
    ap.add_argument("--out", type=Path, help="write everything under this folder (default: docs/ for a full run, runs/bench-quick/ with --quick)")
    ap.add_argument("--maps", default=",".join(MAPS), help="comma-separated subset of " + ", ".join(MAPS))
    ap.add_argument("--workers", type=int, default=2, help="problems run in parallel (each planner is single-threaded)")
    ap.add_argument("--random", type=int, default=20, help="random pairs per map")
    ap.add_argument("--scen", type=int, default=10, help=".scen pairs per MovingAI map")
    ap.add_argument("--seeds", type=int, default=3, help="seeds per fixed pair (random and .scen pairs: one each, the pairs vary)")
    ap.add_argument("--no-ompl", action="store_true", help="skip the C++ OMPL rows")
    ap.add_argument("--resume", action="store_true", help="keep the problems already in the output's bench_runs.jsonl, run the rest")
    ap.add_argument("--render", type=Path, metavar="DIR", help="measure nothing: copy DIR's bench.json, bench_runs.jsonl and ompl_logs/ "
                    "to the output folder and remake the tables and plots there")
    args = ap.parse_args()
    names = [m for m in args.maps.split(",") if m]
    for m in names:
        if m not in MAPS:
            sys.exit(f"bench.py: error: --maps: unknown map {m!r}; choose from {', '.join(MAPS)}")
    quick = args.quick
    res_dir, md, img_dir, img_rel = output_paths(quick, args.out)
    res_dir.mkdir(parents=True, exist_ok=True)
    if args.render:
        render(args.render, res_dir, md, img_dir, img_rel)
        return
    budgets = (0.1, 0.5) if quick else BUDGETS
    OPTS.update({"budgets": budgets, "seed_preset": True, "ompl_planners": list(ANYTIME) + ["rrtconnect"]})
    ompl_note = "skipped (--no-ompl)"
    if not args.no_ompl:
        exe, why = ompl_cpp.build(ROOT / "bench" / "ompl_grid", ROOT / "bench" / "ompl_grid" / "build")
        OPTS["ompl_exe"] = exe
        ompl_note = f"C++, Debian's libompl-dev, {', '.join(OPTS['ompl_planners'])}" if exe else f"not run: {why}"
        if exe is None:
            print(f"bench.py: OMPL rows skipped: {why}", flush=True)
    t_all = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="gaplan-bench-") as tmpd:
        tmp = Path(tmpd)
        OPTS["work"] = str(tmp)
        prepare_maps(names, tmp)
        probs, scen_counts = problem_sets(names, 2 if quick else args.random, 2 if quick else args.scen, 1 if quick else None)
        seeds_fixed = [0] if quick else list(range(args.seeds))
        tasks = [(p, seeds_fixed if p.problem_set == "fixed" else [0]) for p in probs]
        # the longest first, so the pool does not wait on a straggler at the end
        tasks.sort(key=lambda t: -np.linalg.norm(np.subtract(t[0].goal_xy_m, t[0].start_xy_m)) * len(t[1]))
        rows, refs, errors = [], [], []
        runs_path = res_dir / "bench_runs.jsonl"
        if args.resume and runs_path.exists():
            rows = [json.loads(line) for line in runs_path.read_text().splitlines() if line.strip()]
            done = {r["problem"] for r in rows}
            tasks = [(p, [] if p.name in done else s) for p, s in tasks]  # references only, for those done
            print(f"resuming: {len(done)} problems kept from {runs_path}", flush=True)
        with open(runs_path, "a" if args.resume else "w") as fh, mp.get_context("fork").Pool(args.workers) as pool:
            for k, (rs, ref) in enumerate(pool.imap_unordered(run_problem, tasks), 1):
                if "error" in ref:
                    errors.append(ref)
                    print(f"[{k}/{len(tasks)}] {ref['problem']}: FAILED {ref['error']}", flush=True)
                    continue
                rows += rs
                refs.append(ref)
                for r in rs:
                    fh.write(json.dumps(r, default=float) + "\n")
                fh.flush()
                print(f"[{k}/{len(tasks)}] {ref['problem']}: reference {ref['reference_m']:.3f} m ({ref['reference_s']:.2f} s), {len(rs)} runs, "
                      f"{time.perf_counter() - t_all:.0f} s", flush=True)
        e2e = end_to_end(names, tmp, 1 if quick else 3)
    agg = aggregate(rows)
    defects = sorted(({k: r[k] for k in ("problem", "planner", "variant", "budget_s", "seed", "length_ratio")} for r in rows
                      if r["success"] and r["length_ratio"] < 0.999), key=lambda d: d["length_ratio"])
    counts = defaultdict(lambda: defaultdict(int))
    for p in probs:
        counts[p.map_name][p.problem_set] += 1
    res = {
        "command": " ".join(["python scripts/bench.py", *sys.argv[1:]]),  # every option, as run
        "machine": f"{platform.machine()}, Python {platform.python_version()}, {os.cpu_count()} cores, {args.workers} workers",
        "date": time.strftime("%Y-%m-%d"), "ompl": ompl_note, "budgets": list(budgets), "n_runs": len(rows), "wall_s": time.perf_counter() - t_all,
        "maps": {m: {"map_set": MAP_STATE[m].map_set, "cspace_s": MAP_STATE[m].cspace_s, "fixed": counts[m]["fixed"], "random": counts[m]["random"],
                     "scen": counts[m]["scen"], "bitmap_shrink_m": MAP_STATE[m].bitmap.shrink_m if MAP_STATE[m].bitmap else None} for m in names},
        "scen_counts": scen_counts, "end_to_end": e2e, "references": refs, "aggregates": agg, "ga_over_seeding": ga_over_seeding(rows),
        "below_reference": len(defects), "defects": defects, "errors": errors, "pair_by_pair": pair_by_pair(rows, budgets),
    }
    res["ompl_logs"] = write_logs(rows, res_dir / "ompl_logs", budgets)
    for s in ("lab", "ros", "movingai"):
        if any(a["where"] == s and a["problem_set"] == "random" for a in agg):
            time_quality_plot(agg, s, "random", budgets, img_dir / f"bench_tq_{s}.png")
    (res_dir / "bench.json").write_text(json.dumps(res, indent=1, default=float))
    write_markdown(res, md, img_dir, img_rel)
    print(f"wrote {runs_path}, {res_dir / 'bench.json'}, {md}; {len(rows)} runs, {len(defects)} below 0.999 x reference, "
          f"{time.perf_counter() - t_all:.0f} s")


if __name__ == "__main__":
    main()
