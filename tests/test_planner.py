"""The path planner: Eq. 2 by hand, vectorised = loop, quality against fast marching."""

import numpy as np
import pytest
from conftest import SCENARIOS, exact_clearance
from gaplan_mj.config import load_scenario, parse_scenario
from gaplan_mj.planner.fitness import PathFitness, fitness_loop
from gaplan_mj.planner.search import plan
from gaplan_mj.planner.problem import build_problem


def inline_problem(rows, start, goal, res=0.1, **planner):
    raw = {"map": {"grid": rows, "resolution": res}, "units": "metres", "start": start, "goal": goal, "planner": planner}
    scn = parse_scenario(raw, source="t.yaml")
    return build_problem(scn), scn


EMPTY = ["." * 30] * 20


def test_fitness_of_a_straight_path_is_its_length():
    pb, scn = inline_problem(EMPTY, [0.5, 1.0], [2.5, 1.0])
    fit = PathFitness(pb, 3, scn.planner)
    genes = np.array([[1.0, 1.0, 1.5, 1.0, 2.0, 1.0]])
    t = fit.terms(genes)
    assert t["length"][0] == pytest.approx(2.0, abs=1e-9) and t["hits"][0] == 0
    assert t["fitness"][0] == pytest.approx(2.0, abs=1e-9)
    # alpha exceeds any feasible length: (n + 1) x diagonal
    assert fit.alpha_m == pytest.approx(4 * np.hypot(3.0, 2.0))


def test_collision_penalty_counts_samples_in_collision():
    rows = ["." * 30] * 20
    rows = [r[:14] + "##" + r[16:] if 5 <= i <= 14 else r for i, r in enumerate(rows)]
    pb, scn = inline_problem(rows, [0.5, 1.0], [2.5, 1.0])
    fit = PathFitness(pb, 3, scn.planner)
    genes = np.array([[1.0, 1.0, 1.5, 1.0, 2.0, 1.0]])
    t = fit.terms(genes)
    # by hand: the straight spline y = 1.0 crosses the wall x in [1.4, 1.6] with the disc of 0.21 m,
    # so it is in collision for x in (1.19, 1.81): 0.62 m, over samples 0.05 m apart -> 13 (rounded up)
    assert fit.max_step_m == pytest.approx(0.05)
    assert int(t["hits"][0]) == 13
    pts = fit.samples(genes)[0]
    inside = exact_clearance(pb.grid, pts) < pb.radius_m - 1e-6
    assert pts[inside, 0].min() == pytest.approx(1.19, abs=0.03) and pts[inside, 0].max() == pytest.approx(1.81, abs=0.03)
    assert t["fitness"][0] == pytest.approx(t["length"][0] + fit.alpha_m * t["hits"][0])


def test_vectorised_fitness_equals_the_loop():
    scn = load_scenario(SCENARIOS / "s2.yaml")
    pb = build_problem(scn)
    rng = np.random.default_rng(0)
    fit = PathFitness(pb, 5, scn.planner)
    genes = rng.uniform(fit.xl, fit.xu, (24, 10))
    t = fit.terms(genes)
    ref = fitness_loop(fit, genes)[:, 1:]
    # lengths of finer samplings differ by the chord error only
    np.testing.assert_allclose(t["length"], ref[:, 0], rtol=2e-4)
    # collision counts: equal up to where the two samplings cross each obstacle edge
    assert (ref[:, 1] > 0).sum() >= 20
    np.testing.assert_allclose(t["hits"], ref[:, 1], rtol=0.02, atol=2)
    assert ((t["hits"] == 0) == (ref[:, 1] == 0)).all()


def test_on_a_slam_resolution_map_the_hot_path_settles_most_near_readings_without_the_tree(monkeypatch):
    # a 0.05 m map errs by 8.8 mm on its lattice, so readings near the radius go to the
    # tree; in the GA's hot path only the collision test is read, and the four nodes
    # around a sample settle it for most: the same counts with 5-9x fewer tree queries
    from gaplan_mj.grid.cspace import CSpace

    rng = np.random.default_rng(5)
    rows = ["".join("#" if rng.random() < 0.02 and not (i < 14 and j < 14 or i > 46 and j > 76) else "." for j in range(90))
            for i in range(60)]
    pb, scn = inline_problem(rows, [0.35, 2.65], [4.15, 0.35], res=0.05)
    fit = PathFitness(pb, 6, scn.planner)
    assert fit.refine
    asked = [0]
    near = CSpace.clearance_near

    def counted(self, p):
        asked[0] += len(p)
        return near(self, p)

    monkeypatch.setattr(CSpace, "clearance_near", counted)
    genes = rng.uniform(fit.xl, fit.xu, (64, 12))
    hot = fit.terms(genes, details=False)
    n_hot, asked[0] = asked[0], 0
    full = fit.terms(genes, details=True)  # every reading near the radius from the tree
    assert (full["hits"] > 0).sum() > 30
    np.testing.assert_array_equal(hot["hits"], full["hits"])
    np.testing.assert_array_equal(hot["fitness"], full["fitness"])
    assert asked[0] > 1000 and asked[0] >= 5 * n_hot


@pytest.mark.parametrize("name", ["s1", "s2", "s3"])
def test_default_preset_is_near_the_geodesic(name):
    from gaplan_mj.grid.cspace import THRESHOLD_TOLERANCE_M
    from gaplan_mj.planner.tangent import shortest_path

    scn = load_scenario(SCENARIOS / f"{name}.yaml")
    pb = build_problem(scn)
    ref = shortest_path(pb.cspace, pb.start_xy_m, pb.goal_xy_m).length_m
    judged = shortest_path(pb.cspace, pb.start_xy_m, pb.goal_xy_m, radius_m=pb.radius_m - THRESHOLD_TOLERANCE_M).length_m
    r = plan(pb, scn.planner, np.random.default_rng(scn.planner.seed), keep_population=False)
    assert r.feasible and r.status == "planned" and r.collisions == 0
    assert r.length_m <= 1.05 * ref
    assert r.length_m >= 0.999 * judged  # never shorter than what its 1 cm accuracy allows
    assert r.min_clearance_m >= pb.radius_m - 1e-6
    # the final spline is re-validated at 4x density
    fit = PathFitness(pb, r.n_waypoints, scn.planner)
    assert fit.terms(r.waypoints_xy_m.reshape(1, -1), density=4)["hits"][0] == 0
    h = r.history
    assert len(h["best"]) == r.generations + 1 and h["evaluations"][-1] == r.evaluations
    assert np.all(np.diff(h["best_so_far"]) <= 1e-9)


def test_same_seed_bit_identical():
    scn = load_scenario(SCENARIOS / "s3.yaml")
    pb = build_problem(scn)
    a = plan(pb, scn.planner, np.random.default_rng(5), keep_population=False)
    b = plan(pb, scn.planner, np.random.default_rng(5), keep_population=False)
    c = plan(pb, scn.planner, np.random.default_rng(6), keep_population=False)
    np.testing.assert_array_equal(a.waypoints_xy_m, b.waypoints_xy_m)
    assert a.fitness == b.fitness and a.evaluations == b.evaluations
    # another seed, another GA run (the best may still be the same taut route)
    assert not np.array_equal(a.history["mean"], c.history["mean"])


def test_no_path_is_proven_quickly():
    rows = ["." * 30] * 20
    rows = [r[:14] + "##" + r[16:] for r in rows]
    pb, scn = inline_problem(rows, [0.5, 1.0], [2.5, 1.0])
    r = plan(pb, scn.planner, np.random.default_rng(0))
    assert r.status == "no_path" and r.evaluations == 0


def test_no_path_on_8room_at_its_native_resolution():
    # 0.25 m/cell: every door is one cell, narrower than the 0.36 m robot
    raw = {"map": {"file": "maps/movingai_rooms_8room_000/8room_000.map", "resolution": 0.25},
           "units": "cells", "start": [3, 3], "goal": [12, 3]}
    scn = parse_scenario(raw, source="t.yaml", base_dir=SCENARIOS)
    pb = build_problem(scn)
    assert plan(pb, scn.planner, np.random.default_rng(0)).status == "no_path"


def test_plan_failed_when_fixed_waypoints_cannot_turn_enough():
    # a zig-zag corridor: two waypoints and no growing cannot make it
    # bottom-first rows at 0.2 m: corridors 0.6 m wide joined by 1.8 m gaps at opposite ends
    rows = ["#" * 40] + ["#" + "." * 38 + "#"] * 3 + ["#" * 30 + "." * 9 + "#"] + ["#" + "." * 38 + "#"] * 3 + \
           ["#" + "." * 9 + "#" * 30] + ["#" + "." * 38 + "#"] * 3 + ["#" * 40]
    pb, scn = inline_problem(rows[::-1], [0.5, 0.5], [0.5, 2.1], res=0.2, preset="seed", waypoints=1,
                             max_generations=20, min_generations=5, init_budget=400)
    r = plan(pb, scn.planner, np.random.default_rng(0), keep_population=False)
    assert r.status == "plan_failed" and not r.feasible and "tried" in r.message
    grown = plan(pb, scn.planner.model_copy(update={"grow_waypoints": True}), np.random.default_rng(0), keep_population=False)
    assert grown.status == "planned" and grown.n_waypoints > 2


def test_sparse_representation_plans_the_same_map():
    scn = load_scenario(SCENARIOS / "s3.yaml", ["map.representation=sparse"])
    pb = build_problem(scn)
    assert pb.cspace.representation == "sparse"
    r = plan(pb, scn.planner, np.random.default_rng(1), keep_population=False)
    assert r.feasible and r.length_m < 7.4


def test_time_budget_stops_the_run():
    scn = load_scenario(SCENARIOS / "s2.yaml", ["planner.time_budget_s=0.05", "planner.min_generations=150", "planner.max_generations=150"])
    pb = build_problem(scn)
    r = plan(pb, scn.planner, np.random.default_rng(0), keep_population=False)
    assert r.stop_reason == "time_budget" and r.generations < 150 and r.feasible


@pytest.mark.parametrize("name", ["s1", "s2", "s3"])
def test_default_is_near_the_exact_shortest_and_rounds_every_corner(name):
    # README "Results": s1-s3 within 0.5 % of the exact shortest disc path (at the
    # judge's radius - 1 cm, a true lower bound) and no corner tighter than 0.15 m
    from gaplan_mj.planner import tangent
    from gaplan_mj.grid.cspace import THRESHOLD_TOLERANCE_M

    scn = load_scenario(SCENARIOS / f"{name}.yaml")
    pb = build_problem(scn)
    r = plan(pb, scn.planner, np.random.default_rng(1), keep_population=False)
    ref = tangent.shortest_path(pb.cspace, pb.start_xy_m, pb.goal_xy_m, radius_m=pb.radius_m - THRESHOLD_TOLERANCE_M)
    assert r.feasible and "taut route" in r.tried[0]
    assert 0.999 <= r.length_m / ref.length_m <= 1.005
    assert r.max_curvature_per_m <= 1 / 0.15 and r.tight_bends == []
    assert pb.cspace.clear_of(r.path_xy_m, pb.radius_m).all()


def test_time_objective_drives_faster_than_the_shortest_path():
    scn = load_scenario(SCENARIOS / "s2.yaml")
    pb = build_problem(scn)
    L = plan(pb, scn.planner, np.random.default_rng(1), keep_population=False)
    T = plan(pb, scn.planner.model_copy(update={"objective": "time"}), np.random.default_rng(1), keep_population=False)
    assert T.feasible and T.objective == "time"
    # its fitness is the ghost's own profile time of the path handed on, to 1 %
    assert T.fitness == pytest.approx(T.min_time_s, rel=0.01)
    # README: s2's minimum time 20.5 s for the shortest path, 17.5 s with objective: time
    assert T.min_time_s <= 0.9 * L.min_time_s
    assert T.length_m >= L.length_m


def test_lattice_window_is_the_ellipse_and_searches_as_the_whole_map():
    """The routing lattice searched only in the ellipse of paths up to a length gives
    the whole lattice's routes (same nodes, same order, same via picks); a window too
    small for the route grows until it holds it."""
    from gaplan_mj.planner import routing, seeding

    # a 12 x 8 m room, a wall 3.2 m high at x = 3 m: the route climbs over it
    rows = ["." * 120] * 80
    rows = [r[:30] + "#" + r[31:] if i >= 48 else r for i, r in enumerate(rows)]
    pb, scn = inline_problem(rows, [1.0, 1.0], [5.0, 1.0])
    cs, sp = pb.cspace, 0.1
    win = routing.ellipse_window(cs, sp, [1.0, 1.0], [5.0, 1.0], 5.0)
    i0, i1, j0, j1 = win.box
    # by hand: foci 4 m apart, sum 5 m -> semi-axes 2.5 and 1.5 m round (3, 1); nodes at 0.05 + 0.1 k
    assert (j0, j1) == (4, 56) and (i0, i1) == (0, 26)
    x = 0.05 + 0.1 * np.arange(j0, j1)
    y = 0.05 + 0.1 * np.arange(i0, i1)
    X, Y = np.meshgrid(x, y)
    assert np.array_equal(win.inside, np.hypot(X - 1, Y - 1) + np.hypot(X - 5, Y - 1) <= 5.0)
    assert routing.ellipse_window(cs, sp, [1.0, 1.0], [5.0, 1.0], 30.0) is None  # the whole map then
    whole = seeding._lattice_paths(pb, sp, pb.radius_m, np.random.default_rng(3), 5, 1.3)
    # first window 4.5 m: the route over the wall, about 2 x sqrt(2^2 + 2.4^2) = 6.2 m,
    # is longer than 4.5 / 1.3, so the window grows to 1.3 x the route (still not the map)
    small = seeding._lattice_paths(pb, sp, pb.radius_m, np.random.default_rng(3), 5, 1.3, 4.5)
    assert 6.2 < whole[2] < 7.5 and small[2] == whole[2]
    assert [whole[0].xy_m[p].tolist() for p in whole[1]] == [small[0].xy_m[p].tolist() for p in small[1]]
    assert small[0].xy_m.shape[0] < 0.6 * whole[0].xy_m.shape[0]


def test_a_group_taken_a_share_at_a_time_is_the_whole_bit_for_bit(monkeypatch):
    """Past `GROUP_SAMPLES` a group of individuals is evaluated a share at a time (to
    bound the memory of random individuals on huge maps): every term of every
    individual is the very float the whole group gives, down to one individual a share."""
    from gaplan_mj.planner import fitness

    scn = load_scenario(SCENARIOS / "depot_30m.yaml")
    pb = build_problem(scn)
    fit = PathFitness(pb, 40, scn.planner)
    genes = np.random.default_rng(3).uniform(fit.xl, fit.xu, (30, 80))
    monkeypatch.setattr(fitness, "GROUP_SAMPLES", 1 << 40)
    whole = fit.terms(genes)
    for budget in (1, 1 << 14):  # one individual a share; a few
        monkeypatch.setattr(fitness, "GROUP_SAMPLES", budget)
        part = fit.terms(genes)
        for k in whole:
            np.testing.assert_array_equal(part[k], whole[k], err_msg=f"{k} with GROUP_SAMPLES={budget}")
    assert (whole["hits"] > 0).all() and np.isfinite(whole["min_clearance"]).all()


def _random_pair(map_name: str, k: int):
    """The benchmark's random pair ``k`` of a shared map, on the pairs file's map and
    margin as `scripts/bench.py` plans it: ``(scenario, problem)``."""
    import yaml

    from gaplan_mj.benchmark import fixed_pair, random_pairs

    raw = fixed_pair(yaml.safe_load((SCENARIOS / "benchmark_pairs.yaml").read_text()), map_name, 0)
    cs = build_problem(parse_scenario(raw, source=map_name, base_dir=SCENARIOS)).cspace
    pair = random_pairs(cs, map_name, k + 1)[k]
    raw.update(start=list(pair.start_xy_m), goal=list(pair.goal_xy_m))
    scn = parse_scenario(raw, source=map_name, base_dir=SCENARIOS)
    return scn, build_problem(scn)


def test_on_a_slam_map_the_taut_route_keeps_its_4_mm_and_not_the_fallbacks_12():
    # tb3_world at 0.05 m (lattice error 8.8 mm): the planner's threshold tests are exact
    # there, so the taut route 4 mm beyond the radius passes them; read off the lattice
    # it failed on 59 of the 60 random SLAM pairs and the 12 mm route was taken
    from gaplan_mj.planner.seeding import TAUT_EXTRA_M
    from gaplan_mj.planner.tangent import shortest_path

    for k in (1, 2):
        scn, pb = _random_pair("tb3_world", k)
        r = plan(pb, scn.planner, np.random.default_rng(0), keep_population=False)
        clr = pb.cspace.clearance_exact(r.path_xy_m)
        assert r.feasible and clr.min() >= pb.radius_m - 1e-6
        assert clr.min() < pb.radius_m + TAUT_EXTRA_M[0] + 0.003 < pb.radius_m + TAUT_EXTRA_M[1]
        taut = shortest_path(pb.cspace, pb.start_xy_m, pb.goal_xy_m, radius_m=pb.radius_m + TAUT_EXTRA_M[0]).length_m
        assert r.length_m <= 1.0005 * taut


def test_the_taut_route_leaves_the_lattices_class_where_the_whole_graph_finds_a_shorter():
    # nav2_depot's random pair 16: the lattice's route (and the corridor round it) goes
    # 2.4 m from the geodesic, in another class, 2.2 % longer; few enough corners lie in
    # the ellipse of shorter paths for the whole tangent graph to be searched
    from gaplan_mj.planner import seeding
    from gaplan_mj.planner.tangent import shortest_path

    _, pb = _random_pair("nav2_depot", 16)
    routes = seeding.find_routes(pb, np.random.default_rng(0))
    taut = seeding.taut_route(pb, routes, 0.0)
    geodesic = shortest_path(pb.cspace, pb.start_xy_m, pb.goal_xy_m).length_m
    assert taut.length_m == pytest.approx(geodesic, rel=1e-9)
    assert seeding.routing.polyline_length(routes.shortest) > 1.02 * geodesic
