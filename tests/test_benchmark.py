"""The benchmark's parts: OMPL's log format read back by OMPL's own script, the C-space
bitmap, the C++ OMPL program, MovingAI scenario files and the per-run metrics."""

import math
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gaplan_mj.planner import tangent
from gaplan_mj.benchmark import ompl_cpp, path_metrics, read_scen, scen_problems, write_ompl_log
from gaplan_mj.benchmark.problems import random_pairs
from gaplan_mj.grid.cspace import THRESHOLD_TOLERANCE_M, CSpace
from gaplan_mj.grid.maps import OccupancyGrid

ROOT = Path(__file__).resolve().parents[1]


def _square_map():
    occ = np.zeros((80, 120), np.int8)
    occ[30:50, 50:70] = 100  # x [2.5, 3.5], y [1.5, 2.5]
    return CSpace(OccupancyGrid(occ, 0.05), 0.2)


def test_ompl_log_parses_with_the_shipped_script(tmp_path):
    pytest.importorskip("ompl", reason="the ompl package (dev extra) ships ompl_benchmark_statistics.py")
    props = [("time", float), ("solved", bool), ("solution length", float), ("cusps", int), ("problem", str)]
    runs = {
        "gaplan-default": [{"time": 0.2, "solved": True, "solution length": 9.5, "cusps": 0, "problem": "s1"},
                           {"time": 0.3, "solved": True, "solution length": 9.6, "cusps": 1, "problem": "s2"},
                           {"time": 0.25, "solved": False, "solution length": None, "cusps": 0, "problem": "s3"}],
        "bitstar+simplify@1.0s": [{"time": 1.0, "solved": True, "solution length": float("inf"), "cusps": 0, "problem": "s1"},
                                  {"time": 1.0, "solved": True, "solution length": 9.9, "cusps": 2, "problem": "s2"}],
    }
    log = write_ompl_log(tmp_path / "lab.log", "lab", runs, props, time_limit_s=2.0, total_time_s=12.5)
    db = tmp_path / "lab.db"
    subprocess.run([sys.executable, "-m", "ompl.ompl_benchmark_statistics", str(log), "-d", str(db)], check=True, capture_output=True)
    con = sqlite3.connect(db)
    names = dict(con.execute("SELECT id, name FROM plannerConfigs").fetchall())
    assert sorted(names.values()) == ["bitstar+simplify@1.0s", "gaplan-default"]
    counts = {names[p]: n for p, n in con.execute("SELECT plannerid, COUNT(*) FROM runs GROUP BY plannerid")}
    assert counts == {"gaplan-default": 3, "bitstar+simplify@1.0s": 2}
    rows = con.execute("SELECT time, solved, solution_length, cusps, problem FROM runs ORDER BY id").fetchall()
    assert rows[1] == (0.3, 1, 9.6, 1, "s2")
    assert rows[2][2] is None and rows[3][2] is None  # missing and infinite become NULL
    assert con.execute("SELECT name, timelimit, runcount FROM experiments").fetchone()[:2] == ("lab", 2.0)


def test_bitmap_nodes_are_the_exact_cspace():
    cs = _square_map()
    bm = ompl_cpp.cspace_bitmap(cs, THRESHOLD_TOLERANCE_M)
    assert bm.shrink_m == 0.0 and bm.spacing_m == pytest.approx(0.0125)
    ny, nx = bm.free.shape
    rng = np.random.default_rng(0)
    ii, jj = rng.integers(0, ny, 4000), rng.integers(0, nx, 4000)
    xy = bm.origin_m + np.column_stack([jj, ii]) * bm.spacing_m
    exact = cs.clearance_exact(xy) >= cs.radius_m - 1e-6
    assert np.array_equal(bm.free[ii, jj].astype(bool), exact)


def test_coarse_map_bitmap_is_fine_enough_or_shrunk():
    occ = np.zeros((20, 20), np.int8)
    occ[8:12, 8:12] = 100
    cs = CSpace(OccupancyGrid(occ, 0.5), 0.21)
    bm = ompl_cpp.cspace_bitmap(cs, THRESHOLD_TOLERANCE_M)
    # half a node diagonal within the tolerance, or the free set shrunk by the excess
    err = 0.5 * math.sqrt(2) * bm.spacing_m
    assert err <= THRESHOLD_TOLERANCE_M + 1e-12 or bm.shrink_m == pytest.approx(err - THRESHOLD_TOLERANCE_M)


def test_cpp_ompl_finds_the_path_round_a_square(tmp_path):
    exe, why = ompl_cpp.build(ROOT / "bench" / "ompl_grid", tmp_path / "build")
    if exe is None:
        pytest.skip(f"C++ OMPL program not built: {why}")
    cs = _square_map()
    bm = ompl_cpp.cspace_bitmap(cs, THRESHOLD_TOLERANCE_M)
    s, g = (1.0, 2.0), (5.0, 2.0)
    rows = ompl_cpp.run(exe, bm.write(tmp_path / "bm.grid"), bm, [("q", s, g)], budgets=[0.2, 0.5], planners=["bitstar", "rrtconnect"],
                        seeds=[0], motion_step_m=0.025, work_dir=tmp_path, tag="t")
    by = {(r["planner"], r["budget_s"]): r for r in rows}
    assert set(by) == {("bitstar", 0.2), ("bitstar", 0.5), ("rrtconnect", 0.5)}  # rrt-connect runs once, at the largest budget
    ref = tangent.shortest_path(cs, np.array(s), np.array(g)).length_m
    for r in rows:
        assert r["solved"]
        for key in ("raw", "simplified"):
            xy = np.asarray(r[key])
            assert np.allclose(xy[0], s) and np.allclose(xy[-1], g)
            assert cs.clearance_exact(xy).min() >= cs.radius_m - THRESHOLD_TOLERANCE_M  # vertices by the judge
    bit = np.asarray(by[("bitstar", 0.5)]["simplified"])
    L = float(np.linalg.norm(np.diff(bit, axis=0), axis=1).sum())
    assert ref * 0.999 <= L <= ref * 1.015
    assert by[("bitstar", 0.5)]["solve_s"] >= by[("bitstar", 0.2)]["solve_s"]  # one run, continued


def test_scen_rows_and_the_y_flip(tmp_path):
    grid = ["....", "....", "##..", "...."]  # row 0 at the top
    occ = np.array([[100 if c == "#" else 0 for c in row] for row in grid[::-1]], np.int8)
    cs = CSpace(OccupancyGrid(occ, 1.0), 0.2)
    f = tmp_path / "m.scen"
    f.write_text("version 1\n"
                 "0\tm.map\t4\t4\t0\t0\t3\t3\t4.24264\n"   # top-left to bottom-right
                 "1\tm.map\t4\t4\t0\t2\t3\t0\t3.5\n")       # start on a blocked cell: infeasible
    rows = read_scen(f)
    assert rows[0] == (0, "m.map", 4, 4, 0, 0, 3, 3, 4.24264)
    probs, counts = scen_problems(cs, "m", f, 10)
    assert counts == {"rows": 2, "in_band": 2, "infeasible_for_disc": 1, "used": 1}
    # file (0, 0) is the top-left cell: world centre (0.5, 3.5)
    assert probs[0].start_xy_m == (0.5, 3.5) and probs[0].goal_xy_m == (3.5, 0.5)
    assert probs[0].octile_m == pytest.approx(4.24264)
    bad = tmp_path / "bad.scen"
    bad.write_text("version 1\n0\tm.map\t4\t4\n")
    with pytest.raises(ValueError, match="line 2: expected 9 tab-separated fields"):
        read_scen(bad)


def test_random_pairs_are_seeded_blocked_and_long_enough():
    cs = _square_map()
    a = random_pairs(cs, "sq", 6, min_m=3.0)
    assert [p.start_xy_m for p in a] == [p.start_xy_m for p in random_pairs(cs, "sq", 6, min_m=3.0)]
    for p in a:
        s, g = np.array(p.start_xy_m), np.array(p.goal_xy_m)
        assert np.linalg.norm(g - s) >= 3.0
        seg = s + np.linspace(0, 1, 400)[:, None] * (g - s)
        assert not cs.is_free(seg).all()


def test_metrics_by_hand():
    occ = np.zeros((80, 120), np.int8)
    cs = CSpace(OccupancyGrid(occ, 0.05), 0.2)
    straight = np.array([[1.0, 2.0], [5.0, 2.0]])
    m = path_metrics(cs, straight, 3.2, 0.2, 0.01)
    assert m["success"] and m["length_m"] == pytest.approx(4.0) and m["length_ratio"] == pytest.approx(1.25)
    assert m["cusps"] == 0 and m["angle_over_length"] == pytest.approx(0.0, abs=1e-9)
    assert m["min_clearance_m"] == pytest.approx(1.0)  # 1 m from the map's left edge
    # accelerate at 0.3 m/s^2 to 0.75 m/s, cruise, brake at 0.75 m/s^2: closed form
    v, a, d = 0.75, 0.3, 0.75
    s_acc, s_dec = v * v / (2 * a), v * v / (2 * d)
    assert m["traversal_time_s"] == pytest.approx(v / a + v / d + (4.0 - s_acc - s_dec) / v, rel=2e-3)
    ell = np.array([[1.0, 1.0], [3.0, 1.0], [3.0, 3.0]])
    m = path_metrics(cs, ell, 4.0, 0.2, 0.01)
    assert m["angle_over_length"] == pytest.approx((math.pi / 2) / 4.0, rel=1e-3) and m["cusps"] == 0
    back = np.array([[1.0, 1.0], [3.0, 1.0], [1.5, 1.0]])
    assert path_metrics(cs, back, 3.5, 0.2, 0.01)["cusps"] == 1
    wall = np.array([[0.1, 2.0], [5.0, 2.0]])  # starts 0.1 m from the map edge
    assert not path_metrics(cs, wall, 4.9, 0.2, 0.01)["success"]


def _bench_script():
    import importlib.util

    spec = importlib.util.spec_from_file_location("gaplan_bench_script", ROOT / "scripts" / "bench.py")
    bench = importlib.util.module_from_spec(spec)
    sys.modules["gaplan_bench_script"] = bench  # dataclasses look their module up there
    spec.loader.exec_module(bench)
    return bench


def test_pair_by_pair_by_hand():
    """Two random pairs. Pair a: gaplan 10.1 m at 0.1 s in 0.3 s of planning, BIT* 10.0 m
    at 0.1 s and 10.2 m at 0.5 s (+1 % at the same budget; at equal time BIT* at 0.5 s,
    the first budget not below 0.3 s: -0.98 %). Pair b: gaplan 5.0 m in 0.05 s, BIT*
    5.0 m at 0.1 s (0 %, no longer; at equal time the same run). A fixed pair and a failed
    run are left out; a gaplan run past the largest budget has no equal-time partner."""
    bench = _bench_script()

    def run(planner, prob, b, length, t=None, ok=True, pset="random", variant="simplified"):
        return {"planner": planner, "variant": "" if planner.startswith("gaplan") else variant, "problem": prob, "problem_set": pset,
                "map_set": "ros", "budget_s": b, "length_m": length, "plan_time_s": t if t is not None else b, "success": ok}

    rows = [run("gaplan-default", "a", 0.1, 10.1, 0.3), run("ompl-bitstar", "a", 0.1, 10.0), run("ompl-bitstar", "a", 0.5, 10.2),
            run("ompl-bitstar", "a", 0.1, 9.0, variant="raw"),
            run("gaplan-default", "b", 0.1, 5.0, 0.05), run("ompl-bitstar", "b", 0.1, 5.0),
            run("gaplan-default", "c", 0.1, 1.0, pset="fixed"), run("ompl-bitstar", "c", 0.1, 2.0, pset="fixed"),
            run("gaplan-default", "d", 0.1, 1.0, ok=False), run("ompl-bitstar", "d", 0.1, 2.0),
            run("gaplan-default", "e", 0.5, 3.0, 0.9), run("ompl-bitstar", "e", 0.5, 3.3)]
    out = bench.pair_by_pair(rows, (0.1, 0.5))["ros"]
    same, equal = out["same_budget"]["0.1"], out["equal_time"]["0.1"]
    assert same["pairs"] == 2 and same["no_longer"] == 1 and same["median_pct"] == pytest.approx(0.5)
    assert equal["pairs"] == 2 and equal["no_longer"] == 2 and equal["median_pct"] == pytest.approx(0.5 * (100 * (10.1 / 10.2 - 1)))
    assert out["same_budget"]["0.5"]["pairs"] == 1 and "0.5" not in out["equal_time"]


def test_quick_and_out_never_write_docs(tmp_path):
    bench = _bench_script()
    docs = (ROOT / "docs").resolve()
    for quick, out in ((True, None), (True, tmp_path), (False, tmp_path)):
        for p in bench.output_paths(quick, out)[:3]:
            assert docs not in Path(p).resolve().parents and Path(p).resolve() != docs
    res, md, img, _ = bench.output_paths(False, None)
    assert md == ROOT / "docs" / "benchmarks.md" and res == ROOT / "docs" / "results"
