"""C-space figures (foundation issue): query speed, dense vs sparse, and no-path proof time.

    python scripts/bench_cspace.py [--quick]

Prints medians over repeats, measured side by side in one run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

from gaplan_mj.grid.cspace import CSpace
from gaplan_mj.grid.maps import OccupancyGrid
from gaplan_mj.grid.loaders import load_ros_yaml

ROOT = Path(__file__).resolve().parents[1]


def timed(fn, repeats):
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return statistics.median(out)


def big_map(n: int, seed: int = 0) -> OccupancyGrid:
    """An n x n office-like map at 0.05 m/cell: walls every 4 m with doors, and clutter."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((n, n), np.int8)
    for k in range(0, n, 80):
        occ[k : k + 2, :] = 100
        occ[:, k : k + 2] = 100
    for k in range(40, n, 80):  # doors
        occ[:, k : k + 16][np.arange(n) % 80 < 2] = 0
        occ[np.arange(n) % 80 < 2, k : k + 16] = 0
    clutter = rng.random((n, n)) < 0.002
    occ[clutter] = 100
    return OccupancyGrid(occ, 0.05)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    rep = 3 if args.quick else 7
    res: dict = {}
    lab = load_ros_yaml(ROOT / "scenarios" / "maps" / "lab.yaml")
    cs = CSpace(lab, 0.21, "dense")
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(0, 8.82, 1_000_000), rng.uniform(0, 10.78, 1_000_000)])
    res["lab_dense_1M"] = {
        "clearance_s": timed(lambda: cs.clearance(pts), rep),
        "is_free_s": timed(lambda: cs.is_free(pts), rep),
        "memory_MB": cs.nbytes / 2**20,
        "build_s": cs.build_time_s,
    }
    n = 2000 if args.quick else 4000
    g = big_map(n)
    q = np.column_stack([rng.uniform(0, n * 0.05, 100_000), rng.uniform(0, n * 0.05, 100_000)])
    for rep_name in ("dense", "sparse"):
        t = time.perf_counter()
        c = CSpace(g, 0.21, rep_name, max_memory_mb=None)
        build = time.perf_counter() - t
        res[f"{n}x{n}_{rep_name}"] = {
            "build_s": build, "memory_MB": c.nbytes / 2**20,
            "clearance_100k_s": timed(lambda c=c: c.clearance(q), rep),
        }
        del c
    d, s = CSpace(g, 0.21, "dense", max_memory_mb=None), CSpace(g, 0.21, "sparse")
    res["dense_vs_sparse_max_abs_diff_cells"] = float(np.abs(d.clearance(q) - s.clearance(q)).max() / 0.05)
    del d, s
    # no-path proof: a full wall splits the map; time from map to "not connected"
    wall = g.occupancy.copy()
    wall[:, n // 2 : n // 2 + 4] = 100
    gw = OccupancyGrid(wall, 0.05)
    a, b = np.array([1.0, 1.0]), np.array([n * 0.05 - 1.0, n * 0.05 - 1.0])

    def proof():
        c = CSpace(gw, 0.21, "sparse")
        assert not c.connected(a, b)

    res[f"no_path_proof_{n}x{n}_s"] = timed(proof, 3)
    print(json.dumps(res, indent=1))
    if args.out:
        args.out.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
