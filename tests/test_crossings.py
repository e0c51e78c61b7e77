"""README "People crossing the path": with the realistic sensor defaults, 3 walkers
crossing the robot's path as it passes, 20 seeded runs per scenario, at least 95 %
succeed (the goal reached, no wall touched, no collision stopping could have
avoided). The same crossings and judge as `scripts/bench_world.py`, which this loads;
each run is seeded, so the count is the bench's, not a sample of it."""

import numpy as np
import pytest

from conftest import SCENARIOS, load_script
from gaplan_mj.config import load_scenario
from gaplan_mj.nav.profile import limits_from
from gaplan_mj.planner.problem import build_problem
from gaplan_mj.planner.search import plan

SEEDS = 20
WALKERS = 3


def _bench():
    return load_script("bench_world")


@pytest.mark.parametrize("name", ["s1", "s2", "s3"])
def test_three_walkers_crossing_95_percent_succeed(name):
    bw = _bench()
    scn = load_scenario(SCENARIOS / f"{name}.yaml")
    pb = build_problem(scn)
    pr = plan(pb, scn.planner, np.random.default_rng(scn.planner.seed), keep_population=False)
    draws = [bw.crossings(pb, pr.path_xy_m, limits_from(scn.controller), WALKERS, np.random.default_rng(1000 * WALKERS + seed))
             for seed in range(SEEDS)]
    assert all(len(w) == WALKERS for w in draws)
    rows = bw.run_draws(name, draws, workers=2)  # the sweep engine's pool: each run is seeded, the count is the same
    ok = sum(r["success"] for r in rows)
    assert ok >= 0.95 * SEEDS, [(i, r["status"], r["walker_collisions"], r["avoidable_collisions"]) for i, r in enumerate(rows) if not r["success"]]
    # a run the robot could have saved by stopping is a failure, whatever else it did
    assert all(not r["success"] for r in rows if r["avoidable_collisions"] > 0)
