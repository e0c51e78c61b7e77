"""Pick fixed start/goal pairs on the public maps: scenarios/benchmark_pairs.yaml.

For each map: pairs of free C-space points in its largest free component whose
straight line is blocked and whose shortest length is between 25 % and 60 % of the
extent of that component (8room_000: 15-40 m), screened by fast marching. Each pair
stores its exact shortest length (`gaplan_mj.tangent`) at the robot's radius
(``shortest_m``) and at the radius the benchmark's judge accepts, 1 cm less
(``reference_m``). Deterministic (seeded); rerun only to change the set, or with
``--recompute`` to redo the lengths of the pairs already there. Needs the dev extra
(scikit-fmm).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import yaml

from gaplan_mj.config import parse_scenario
from gaplan_mj.grid.cspace import THRESHOLD_TOLERANCE_M, CSpace, robot_radius_m
from gaplan_mj.planner.tangent import shortest_path
from gaplan_mj.planner.problem import load_grid

ROOT = Path(__file__).resolve().parents[1]
MAPS = {
    "linorobot_lab": {"file": "maps/ros_linorobot_lab/lab.yaml"},
    "nav2_depot": {"file": "maps/ros_nav2_depot/depot.yaml"},
    "tb3_world": {"file": "maps/ros_tb3_world/map.yaml"},
    "dao_arena": {"file": "maps/movingai_dao_arena/arena.map", "resolution": 0.5},
    "room-32-32-4": {"file": "maps/movingai_mapf_room-32-32-4/room-32-32-4.map", "resolution": 0.5},
    # At the 0.25 m/cell the planner issue names, every door of 8room_000 is one cell,
    # 0.25 m, narrower than the 0.36 m robot: all 4084 rooms are isolated (no pair with a
    # blocked straight line exists). At 0.5 m/cell its doors pass the 0.42 m disc.
    "8room_000": {"file": "maps/movingai_rooms_8room_000/8room_000.map", "resolution": 0.5},
}
#: geodesic length band [m] for maps whose diagonal is far longer than a robot errand
LENGTH_BAND_M = {"8room_000": (15.0, 40.0)}


def pick(name: str, spec: dict, n_pairs: int, rng: np.random.Generator) -> list[dict]:
    scn = parse_scenario({"map": spec, "start": [0, 0], "goal": [0, 0], "units": "metres"}, source=name, base_dir=ROOT / "scenarios")
    grid = load_grid(scn)
    cs = CSpace(grid, robot_radius_m(0.03))
    labels = cs.labels
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    big = int(np.argmax(sizes))
    ys, xs = np.nonzero(labels == big)
    span = np.hypot(np.ptp(xs), np.ptp(ys)) * grid.resolution_m
    # cheap screen: fast marching over cell centres from each candidate start
    import skfmm

    out = []
    tries = 0
    while len(out) < n_pairs and tries < 2000:
        tries += 1
        i, j = rng.integers(0, xs.size, 2)
        a = grid.cell_to_world(np.array([xs[i], ys[i]]))
        b = grid.cell_to_world(np.array([xs[j], ys[j]]))
        seg = a + np.linspace(0, 1, 400)[:, None] * (b - a)
        if cs.is_free(seg).all():
            continue
        lo, hi = LENGTH_BAND_M.get(name, (0.25 * span, 0.6 * span))
        phi = np.ma.MaskedArray(np.hypot(np.arange(grid.width)[None] - xs[i], np.arange(grid.height)[:, None] - ys[i]) - 1.5, mask=~cs.free_cells)
        rough = float(skfmm.distance(phi, order=1)[ys[j], xs[j]] + 1.5) * grid.resolution_m
        if not (0.9 * lo <= rough <= 1.1 * hi):
            continue
        L = shortest_path(cs, a, b).length_m
        if not (lo <= L <= hi):
            continue
        out.append({"start": [float(round(v, 3)) for v in a], "goal": [float(round(v, 3)) for v in b], **lengths(cs, a, b)})
    return out


def lengths(cs: CSpace, a, b) -> dict:
    """Exact shortest lengths [m]: at the radius, and at the judge's radius - 1 cm."""
    return {"shortest_m": round(shortest_path(cs, a, b).length_m, 5),
            "reference_m": round(shortest_path(cs, a, b, radius_m=cs.radius_m - THRESHOLD_TOLERANCE_M).length_m, 5)}


def recompute(path: Path) -> dict:
    doc = yaml.safe_load(path.read_text())
    for name, m in doc["maps"].items():
        scn = parse_scenario({"map": m["map"], "start": [0, 0], "goal": [0, 0], "units": "metres"}, source=name, base_dir=ROOT / "scenarios")
        cs = CSpace(load_grid(scn), robot_radius_m(doc["margin_m"]))
        for p in m["pairs"]:
            p.pop("geodesic_m", None)
            p.update(lengths(cs, np.array(p["start"], float), np.array(p["goal"], float)))
        print(name, [p["shortest_m"] for p in m["pairs"]])
    return doc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--out", type=Path, default=ROOT / "scenarios" / "benchmark_pairs.yaml")
    ap.add_argument("--recompute", action="store_true", help="keep the pairs in --out, redo their lengths")
    args = ap.parse_args()
    if args.recompute:
        doc = recompute(args.out)
    else:
        rng = np.random.default_rng(2026)
        doc = {"units": "metres", "margin_m": 0.03, "maps": {}}
        for name, spec in MAPS.items():
            doc["maps"][name] = {"map": spec, "pairs": pick(name, spec, args.pairs, rng)}
            print(name, len(doc["maps"][name]["pairs"]), "pairs")
    args.out.write_text("# Fixed start/goal pairs (metres) made by scripts/make_benchmark_pairs.py; lengths exact (tangent graph):\n"
                        "# shortest_m at the robot's radius 0.21 m, reference_m at the judge's 0.20 m.\n" + yaml.safe_dump(doc, sort_keys=False))


if __name__ == "__main__":
    main()
