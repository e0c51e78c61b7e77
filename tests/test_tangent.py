"""The exact shortest path of a disc among squares (tangent graph): closed forms, an
independent fast-marching reference, and the lower-bound property the benchmark needs."""

import math

import numpy as np
import pytest

from gaplan_mj.planner import tangent
from gaplan_mj.config import load_scenario
from gaplan_mj.grid.cspace import THRESHOLD_TOLERANCE_M, CSpace
from gaplan_mj.grid.maps import OccupancyGrid
from gaplan_mj.planner.search import plan
from conftest import SCENARIOS
from gaplan_mj.planner.problem import build_problem


def _grid(blocks, w=120, h=80, res=0.05):
    occ = np.zeros((h, w), np.int8)
    for r0, r1, c0, c1 in blocks:
        occ[r0:r1, c0:c1] = 100
    return OccupancyGrid(occ, res)


def _polyline_length(xy):
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())


def test_round_one_square_matches_the_closed_form():
    # a 1 m square on x [2.5, 3.5], y [1.5, 2.5]; start and goal level with its middle
    cs = CSpace(_grid([(30, 50, 50, 70)]), 0.2)
    s, g, rho = np.array([1.0, 2.0]), np.array([5.0, 2.0]), 0.2
    r = tangent.shortest_path(cs, s, g)
    # tangent from s to the circle at the corner (2.5, 2.5), the arc to its top, the
    # 1 m edge, and the mirror image: 2 (sqrt(D^2 - rho^2) + rho (phi + beta)) + 1
    c = np.array([2.5, 2.5])
    D = float(np.linalg.norm(c - s))
    phi = math.atan2(c[1] - s[1], c[0] - s[0])
    beta = math.asin(rho / D)
    exact = 2 * (math.sqrt(D * D - rho * rho) + rho * (phi + beta)) + 1.0
    assert r.length_m == pytest.approx(exact, rel=1e-9)
    # the path it returns is that long, touches the obstacle and never enters it
    assert _polyline_length(r.xy_m) == pytest.approx(exact, abs=2e-4)
    clr = cs.clearance_exact(r.xy_m)
    assert clr.min() == pytest.approx(rho, abs=1e-6)


def test_smaller_disc_gives_the_closed_form_at_its_own_radius():
    cs = CSpace(_grid([(30, 50, 50, 70)]), 0.2)
    s, g = np.array([1.0, 2.0]), np.array([5.0, 2.0])
    rho = 0.15
    c = np.array([2.5, 2.5])
    D = float(np.linalg.norm(c - s))
    phi, beta = math.atan2(c[1] - s[1], c[0] - s[0]), math.asin(rho / D)
    exact = 2 * (math.sqrt(D * D - rho * rho) + rho * (phi + beta)) + 1.0
    assert tangent.shortest_path(cs, s, g, radius_m=rho).length_m == pytest.approx(exact, rel=1e-9)


def test_straight_line_when_it_is_free():
    cs = CSpace(_grid([(60, 70, 50, 70)]), 0.2)
    r = tangent.shortest_path(cs, np.array([1.0, 1.0]), np.array([5.0, 1.5]))
    assert r.length_m == pytest.approx(math.hypot(4.0, 0.5), rel=1e-12)


def test_disconnected_is_infinite():
    cs = CSpace(_grid([(0, 80, 58, 62)]), 0.2)  # a wall across the map
    assert math.isinf(tangent.shortest_path(cs, np.array([1.0, 2.0]), np.array([5.0, 2.0])).length_m)


def test_slalom_is_below_fine_fast_marching_and_close_to_it():
    """Two offset walls force an S (an inner tangent between two corners). Fast marching
    on a lattice converges to the shortest length from above; the exact length must lie
    below it, and close."""
    skfmm = pytest.importorskip("skfmm")
    # walls: x [2.0, 2.25] from the bottom to y 2.6; x [3.5, 3.75] from y 1.4 to the top
    cs = CSpace(_grid([(0, 52, 40, 45), (28, 80, 70, 75)]), 0.2)
    s, g = np.array([1.0, 3.0]), np.array([5.0, 1.0])
    r = tangent.shortest_path(cs, s, g)
    assert cs.clearance_exact(r.xy_m).min() >= 0.2 - 1e-6
    assert _polyline_length(r.xy_m) == pytest.approx(r.length_m, abs=2e-4)
    sp = 0.005
    xs, ys = np.arange(0, 6.0, sp) + sp / 2, np.arange(0, 4.0, sp) + sp / 2
    X, Y = np.meshgrid(xs, ys)
    free = cs.clearance_exact(np.column_stack([X.ravel(), Y.ravel()])).reshape(X.shape) >= 0.2
    phi = np.ma.MaskedArray(np.hypot(X - s[0], Y - s[1]) - 0.02, mask=~free)
    d = skfmm.distance(phi, dx=sp, order=2) + 0.02
    j, i = int((g[0] - xs[0]) / sp + 0.5), int((g[1] - ys[0]) / sp + 0.5)
    fmm = float(d[i, j])
    assert r.length_m <= fmm
    assert fmm / r.length_m - 1.0 < 0.005


def test_no_planner_path_is_shorter_than_the_reference_at_the_judged_radius():
    """gaplan's path on s3 is judged free to within the 1 cm tolerance: the exact
    shortest path at radius - 1 cm bounds it from below."""
    pb = build_problem(load_scenario("scenarios/s3.yaml"))
    ref = tangent.shortest_path(pb.cspace, pb.start_xy_m, pb.goal_xy_m, radius_m=pb.radius_m - THRESHOLD_TOLERANCE_M)
    full = tangent.shortest_path(pb.cspace, pb.start_xy_m, pb.goal_xy_m)
    assert ref.length_m < full.length_m
    r = plan(pb, pb.scenario.planner, np.random.default_rng(1), keep_population=False)
    assert r.feasible
    assert r.length_m >= 0.999 * ref.length_m
    # and the lab's stored fast-marching length (354.8 cells) is an overestimate
    assert full.length_m < 354.8 * 0.02


def test_round_a_single_corner_matches_the_closed_form():
    """Wrapping one corner only (one orientation has no tangent points at all, which
    once broke the arc step): tangent, arc, tangent round the circle at (3.5, 2.5)."""
    cs = CSpace(_grid([(30, 50, 50, 70)]), 0.2)
    s, g, c, rho = np.array([2.3, 3.0]), np.array([4.5, 0.8]), np.array([3.5, 2.5]), 0.2
    r = tangent.shortest_path(cs, s, g)
    ds, dg = float(np.linalg.norm(s - c)), float(np.linalg.norm(g - c))
    between = math.acos(float(np.dot(s - c, g - c)) / (ds * dg))
    # over the top and down the right side: the larger angle at the corner (the
    # smaller one runs through the square)
    theta = (2 * math.pi - between) - math.acos(rho / ds) - math.acos(rho / dg)
    exact = math.sqrt(ds * ds - rho * rho) + math.sqrt(dg * dg - rho * rho) + rho * theta
    assert r.circles >= 1
    assert r.length_m == pytest.approx(exact, rel=1e-9)
    assert cs.clearance_exact(r.xy_m).min() >= rho - 1e-6


def test_one_circle_with_tangents_of_one_orientation_only():
    """dao_arena at 0.5 m/cell: the shortest path wraps a single corner and only one
    tangent from each end is free, so one orientation has no tangent points (this
    case once crashed the arc step)."""
    from gaplan_mj.config import parse_scenario

    scn = parse_scenario({"map": {"file": "maps/movingai_dao_arena/arena.map", "resolution": 0.5}, "units": "metres",
                          "start": [16.75, 17.25], "goal": [11.25, 16.75]}, source="dao_arena", base_dir=SCENARIOS)
    pb = build_problem(scn)
    r = tangent.shortest_path(pb.cspace, pb.start_xy_m, pb.goal_xy_m, radius_m=pb.radius_m - THRESHOLD_TOLERANCE_M)
    assert r.circles == 1
    assert np.linalg.norm(pb.goal_xy_m - pb.start_xy_m) < r.length_m < 1.05 * np.linalg.norm(pb.goal_xy_m - pb.start_xy_m)
    assert _polyline_length(r.xy_m) == pytest.approx(r.length_m, abs=2e-4)
    assert pb.cspace.clearance_exact(r.xy_m).min() >= r.radius_m - 1e-6


def test_a_corridor_round_the_right_side_gives_the_exact_path_and_the_wrong_side_its_own():
    # the 1 m square again: a route over its top keeps the exact (symmetric) length; a
    # route under it gets the mirror image, equally long; a corridor too narrow to hold
    # the corners it needs never gives anything shorter than the exact
    cs = CSpace(_grid([(30, 50, 50, 70)]), 0.2)
    s, g = np.array([1.0, 2.0]), np.array([5.0, 2.0])
    exact = tangent.shortest_path(cs, s, g).length_m
    over = np.array([s, [2.5, 2.8], [3.5, 2.8], g])
    under = np.array([s, [2.5, 1.2], [3.5, 1.2], g])
    a = tangent.shortest_path(cs, s, g, corridor=(over, 0.15))
    b = tangent.shortest_path(cs, s, g, corridor=(under, 0.15))
    assert a.length_m == pytest.approx(exact, rel=1e-9) and a.xy_m[:, 1].max() > 2.6
    assert b.length_m == pytest.approx(exact, rel=1e-9) and b.xy_m[:, 1].min() < 1.4
    far = np.array([s, [3.0, 3.9], g])  # 1.4 m above the square: no corner in reach
    c = tangent.shortest_path(cs, s, g, corridor=(far, 0.05))
    assert not math.isfinite(c.length_m) or c.length_m >= exact
    assert tangent.distance_to_polyline(np.array([[3.0, 3.0], [0.0, 0.0]]), np.array([[1.0, 2.0], [5.0, 2.0]])) == pytest.approx([1.0, math.hypot(1, 2)])


def test_the_lattice_bounds_hold_the_exact_clearance_and_are_several_times_tighter_than_its_worst_error():
    # the tangent graph leaves to exact queries only what its bounds cannot settle: the
    # bounds must hold everywhere (inside blocks, past the lattice's edge) for the graph
    # to be the same, and be tight for the queries to be few
    from gaplan_mj.planner.tangent_geometry import Clearance

    rng = np.random.default_rng(3)
    occ = (rng.random((60, 90)) < 0.04).astype(np.int8) * 100
    cs = CSpace(OccupancyGrid(occ, 0.05), 0.2)
    assert cs.representation == "dense"
    lo_m, size_m = cs.origin_padded_m, np.array(cs.blocked_padded.shape[::-1]) * cs.resolution_m
    p = lo_m - 0.3 + rng.random((100_000, 2)) * (size_m + 0.6)
    ex = cs.clearance_exact(p)
    lo, hi = Clearance(cs).bounds(p)
    assert np.all(lo <= ex) and np.all(ex <= hi)
    near = np.abs(ex - 0.2) < 0.02  # what the graph's arcs and segments ask about
    assert near.sum() > 1000
    width = hi[near] - lo[near]
    assert float(np.mean(width)) < 0.2 * (2.0 * cs.dense_error_m)  # 7x on this map, the docstring's 5-7x
