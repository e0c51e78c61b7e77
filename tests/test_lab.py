"""The stand-in lab is as hard as the report's: Table 5 within 10 %, straight lines blocked."""

import numpy as np
import pytest

from conftest import SCENARIOS
from gaplan_mj.config import load_scenario
from gaplan_mj.planner.tangent import shortest_path
from gaplan_mj.planner.problem import build_problem

TABLE5 = {"s1": 434.59, "s2": 478.47, "s3": 351.656}


@pytest.mark.parametrize("name", sorted(TABLE5))
def test_shortest_path_within_ten_percent_of_table5(name):
    pb = build_problem(load_scenario(SCENARIOS / f"{name}.yaml"))
    g = pb.grid
    assert (g.width, g.height, g.resolution_m) == (441, 539, 0.02)
    L_cells = shortest_path(pb.cspace, pb.start_xy_m, pb.goal_xy_m).length_m / g.resolution_m
    assert abs(L_cells / TABLE5[name] - 1.0) <= 0.10
    line = pb.start_xy_m + np.linspace(0, 1, 500)[:, None] * (pb.goal_xy_m - pb.start_xy_m)
    assert not pb.cspace.is_free(line).all()


def test_generator_reproduces_the_committed_map(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_lab_map", SCENARIOS.parent / "scripts" / "make_lab_map.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.write(tmp_path)
    assert (tmp_path / "lab.pgm").read_bytes() == (SCENARIOS / "maps" / "lab.pgm").read_bytes()
