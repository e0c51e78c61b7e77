"""Named places, forbidden zones, simulator boxes and a mission on MobileSim's own sample
office (AMROffice.map), planned and driven in MuJoCo.

    python scripts/bench_places.py                       # writes docs/results/bench_places.json
    python scripts/bench_places.py --map PATH/AMROffice.map --out FILE

AMROffice.map is MobileSim's sample map (GPL-2): it is not in this project; the default
path is the shared folder beside a checkout (``../shared/maps/aria_amroffice``). Every
run is a scenario like a user's (``start: Dock``, ``goal: room1``, 0.05 m/cell, the
scenario defaults: sonar localisation, sonar guard, the map's forbidden lines and its
five Sim.BoxObstacle boxes in the MuJoCo world).

Rows:
* ``dock_to``: Dock -> each named goal: plan length with the forbidden lines and
  without them, the forbidden-aware shortest length (exact tangent graph, a true lower bound), reach time, collisions,
  final error, replans (the boxes are not in the map: the guard and a replan go round).
* ``forbidden_changes``: every pair of places whose exact shortest length the forbidden
  lines change, with gaplan's plans with and without them and the lines each crosses.
* ``through_boxes``: Outside -> Far Away, whose plan runs into MobileSim's boxes: driven
  with them in the world (the guard stops, the sonars' echoes are marked, the GA plans
  round) and without.
* ``mission``: Dock -> room1 -> room4 -> Dock in one run: each leg's plan, reach time,
  final error (and heading error at the dock).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from gaplan_mj.config import parse_scenario
from gaplan_mj.grid.cspace import THRESHOLD_TOLERANCE_M
from gaplan_mj.planner import tangent
from gaplan_mj.planner.problem import build_problem
from gaplan_mj.planner.search import plan
from gaplan_mj.run import plan_and_drive

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_MAP = ROOT.parent / "shared" / "maps" / "aria_amroffice" / "AMROffice.map"
OUT = ROOT / "docs" / "results" / "bench_places.json"


def scenario(map_path: Path, **keys):
    raw = {"name": "amroffice", "map": {"file": str(map_path), "resolution": 0.05}, "start": "Dock"}
    raw.update(keys)
    return parse_scenario(raw, source=str(map_path.parent / "amroffice.yaml"), base_dir=map_path.parent)


def reference_m(pb) -> float:
    """The exact shortest length for the disc (tangent graph), with the tolerance the
    planner's feasibility test allows: a true lower bound, as `scripts/bench.py` uses."""
    return tangent.shortest_path(pb.cspace, pb.start_xy_m, pb.goal_xy_m, radius_m=pb.radius_m - THRESHOLD_TOLERANCE_M).length_m


def r(x, nd=3):
    return None if x is None else round(float(x), nd)


def dock_to(map_path: Path, goal: str) -> dict:
    scn = scenario(map_path, goal=goal)
    t0 = time.perf_counter()
    pb, pr, sim = plan_and_drive(scn)
    wall = time.perf_counter() - t0
    free = scenario(map_path, goal=goal, map={"file": str(map_path), "resolution": 0.05, "forbidden": False})
    pbf = build_problem(free)
    prf = plan(pbf, free.planner, np.random.default_rng(free.planner.seed), keep_population=False)
    return {
        "goal": goal, "status": sim.status if sim is not None else pr.status,
        "plan_length_m": r(pr.length_m), "plan_time_s": r(pr.time_s),
        "reference_m": r(reference_m(pb)),
        "plan_length_ignoring_forbidden_m": r(prf.length_m),
        "reference_ignoring_forbidden_m": r(reference_m(pbf)),
        "reach_time_s": r(sim.reach_time_s) if sim else None, "collisions": sim.collisions if sim else None,
        "final_distance_m": r(sim.final_distance_m, 4) if sim else None, "replans": len(sim.replans) if sim else None,
        "guard_stops": sim.guard_stops if sim else None, "max_crosstrack_m": r(sim.max_crosstrack_m, 4) if sim else None,
        "wall_s": r(wall, 2),
    }


def crossings(path_xy: np.ndarray, lines_m: np.ndarray) -> int:
    """How many of the forbidden segments ``(L, 2, 2)`` the polyline ``(K, 2)`` crosses."""
    p, q = path_xy[:-1], path_xy[1:]

    def side(u, v, w):
        return np.sign((v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0]))

    return int(sum(np.any((side(p, q, a) != side(p, q, b)) & (side(a, b, p) != side(a, b, q))) for a, b in lines_m))


def pairs_changed(map_path: Path, names: list[str]) -> list[dict]:
    """Every pair of places whose shortest length the forbidden lines change: the exact
    lengths with and without them, and gaplan's plans (length, forbidden lines crossed)."""
    out = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            pbs, prs = {}, {}
            for on in (True, False):
                scn = parse_scenario({"name": "pair", "map": {"file": str(map_path), "resolution": 0.05, "forbidden": on}, "start": a, "goal": b},
                                     source=str(map_path.parent / "pair.yaml"), base_dir=map_path.parent)
                pbs[on] = build_problem(scn)
            ref = {on: reference_m(pbs[on]) for on in (True, False)}
            if ref[True] - ref[False] < 1e-3:
                continue
            lines = pbs[True].grid.features.forbidden_lines_m
            for on in (True, False):
                cfg = pbs[on].scenario.planner
                prs[on] = plan(pbs[on], cfg, np.random.default_rng(cfg.seed), keep_population=False)
            out.append({"start": a, "goal": b, "reference_m": r(ref[True]), "reference_ignoring_forbidden_m": r(ref[False]),
                        "plan_length_m": r(prs[True].length_m), "plan_crossings": crossings(prs[True].path_xy_m, lines),
                        "plan_ignoring_forbidden_m": r(prs[False].length_m),
                        "plan_ignoring_forbidden_crossings": crossings(prs[False].path_xy_m, lines)})
            print(json.dumps(out[-1]), flush=True)
    return out


def through_boxes(map_path: Path, start: str, goal: str) -> dict:
    """An errand whose plan runs into the simulator's boxes (which the map does not
    hold), driven with them in the world and without."""
    out = {"start": start, "goal": goal}
    for on in (True, False):
        scn = scenario(map_path, start=start, goal=goal, map={"file": str(map_path), "resolution": 0.05, "sim_boxes": on})
        _, pr, sim = plan_and_drive(scn)
        out["with_boxes" if on else "without_boxes"] = {
            "status": sim.status, "plan_length_m": r(pr.length_m), "reach_time_s": r(sim.reach_time_s), "collisions": sim.collisions,
            "replans": len(sim.replans), "guard_stops": sim.guard_stops, "final_distance_m": r(sim.final_distance_m, 4)}
    print(json.dumps(out), flush=True)
    return out


def mission(map_path: Path, goals: list[str]) -> dict:
    scn = scenario(map_path, goals=goals)
    _, pr, sim = plan_and_drive(scn)
    legs = []
    for leg in sim.legs:
        legs.append({"goal": leg.goal.label, "status": leg.status, "plan_length_m": r(leg.plan.length_m) if leg.plan else None,
                     "start_s": r(leg.start_s), "reach_time_s": r(leg.reach_time_s), "duration_s": r(leg.duration_s),
                     "final_distance_m": r(leg.final_distance_m, 4), "heading_error_deg": r(leg.heading_error_deg, 2),
                     "collisions": leg.collisions, "replans": len(leg.replans)})
    return {"goals": goals, "status": sim.status, "reach_time_s": r(sim.reach_time_s), "collisions": sim.collisions, "legs": legs}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", type=Path, default=DEFAULT_MAP)
    ap.add_argument("--out", type=Path, default=OUT)
    a = ap.parse_args()
    if not a.map.is_file():
        print(f"bench_places: {a.map} does not exist; pass --map PATH/AMROffice.map (MobileSim's sample, GPL-2)", file=sys.stderr)
        return 2
    from gaplan_mj.grid.loaders import load_map_file

    feats = load_map_file(a.map, resolution=0.05).features
    goals = [p.name for p in feats.places if p.kind == "Goal"]
    rows = []
    for g in goals:
        rows.append(dock_to(a.map, g))
        print(json.dumps(rows[-1]), flush=True)
    changed = pairs_changed(a.map, [p.name for p in feats.places if p.name])
    boxes = through_boxes(a.map, "Outside", "Far Away")
    m = mission(a.map, ["room1", "room4", "Dock"])
    print(json.dumps(m), flush=True)
    doc = {"map": a.map.name, "resolution_m": 0.05, "places": feats.names(), "forbidden_lines": int(len(feats.forbidden_lines_m)),
           "sim_boxes": int(len(feats.sim_boxes_m)), "dock_to": rows, "forbidden_changes": changed, "through_boxes": boxes, "mission": m}
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"written {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
