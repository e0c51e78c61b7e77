"""Scenario validation: every error one line naming file, key and value."""

import math

import pytest

from conftest import SCENARIOS
from gaplan_mj.config import PRESETS, load_scenario, parse_scenario
from gaplan_mj.exceptions import ConfigError
from gaplan_mj.planner.problem import build_problem

BASE = {"map": "maps/lab.yaml", "start": [125, 250], "goal": [425, 425]}


def parse(over: dict | None = None, overrides=()):
    raw = {**BASE, **(over or {})}
    return parse_scenario(raw, source="t.yaml", base_dir=SCENARIOS, overrides=overrides)


def test_misspelt_key_suggests_the_right_one():
    with pytest.raises(ConfigError) as e:
        parse({"planner": {"populaton": 80}})
    assert str(e.value) == "t.yaml: planner.populaton: unknown key (did you mean 'population'?)"


def test_unknown_top_level_key():
    with pytest.raises(ConfigError, match=r"t.yaml: stat: unknown key \(did you mean 'start'\?\)"):
        parse({"stat": [1, 2]})


@pytest.mark.parametrize(
    "over, match",
    [
        ({"planner": {"population": 1}}, r"planner.population: .*greater than or equal to 2.*\(got 1\)"),
        ({"planner": {"crossover_rate": 1.5}}, r"planner.crossover_rate: .*less than or equal to 1"),
        ({"planner": {"mutation_rate": -0.1}}, r"planner.mutation_rate: .*greater than or equal to 0"),
        ({"planner": {"max_generations": 10, "min_generations": 50}}, r"max_generations \(10\) is below min_generations \(50\)"),
        ({"sim": {"timestep": 0}}, r"sim.timestep: .*greater than 0"),
        ({"units": "inches"}, r"units: Input should be 'cells' or 'metres'"),
        ({"start": [1.0]}, r"start"),
        ({"start": [math.nan, 3]}, r"start\[0\]: Input should be a finite number"),
        ({"start": ""}, r"start: String should have at least 1 character"),
        ({"planner": {"population": "many"}}, r"planner.population: .*valid integer.*'many'"),
        ({"controller": {"type": "mpc"}}, r"controller.type: Input should be 'pid', 'p_leader' or 'rpp'"),
        ({"map": {"file": "x.map"}}, None),
    ],
)
def test_bad_values(over, match):
    if match is None:  # MovingAI without resolution is caught when the map loads
        scn = parse(over)
        with pytest.raises(ConfigError, match="does not exist"):
            build_problem(scn)
        return
    with pytest.raises(ConfigError, match=match):
        parse(over)


def test_missing_required_and_empty(tmp_path):
    with pytest.raises(ConfigError, match="goal: missing"):
        parse_scenario({"map": "maps/lab.yaml", "start": [1, 1]}, source="t.yaml")
    (tmp_path / "e.yaml").write_text("")
    with pytest.raises(ConfigError, match="empty"):
        load_scenario(tmp_path / "e.yaml")
    (tmp_path / "l.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="must be a YAML mapping"):
        load_scenario(tmp_path / "l.yaml")
    (tmp_path / "b.yaml").write_text("map: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_scenario(tmp_path / "b.yaml")


def test_presets_and_overrides():
    seed = parse({"planner": {"preset": "seed"}})
    for k, v in PRESETS["seed"].items():
        assert getattr(seed.planner, k) == v
    # Table 2, literally
    p = seed.planner
    assert (p.population, 2 * p.waypoints, p.crossover_rate, p.mutation_rate, p.tournament_size, p.mutation_width,
            p.max_generations, p.min_generations) == (40, 10, 0.8, 0.1, 2, 0.5, 300, 100)
    scn = parse(overrides=["planner.population=80", "sim.max_time=30", "map.unknown=free"])
    assert scn.planner.population == 80 and scn.sim.max_time == 30 and scn.map.unknown == "free"
    with pytest.raises(ConfigError, match="not KEY=VALUE"):
        parse(overrides=["planner.population"])


def test_start_goal_checked_against_the_map():
    with pytest.raises(ConfigError, match=r"start: \[500.0, 250.0\] is outside the map \(cells x in \[0, 440\]"):
        build_problem(parse({"start": [500, 250]}))
    with pytest.raises(ConfigError, match=r"goal: .* is in collision: clearance 0.000 m, the robot needs 0.210 m"):
        build_problem(parse({"goal": [1, 1]}))
    pb = build_problem(parse({"units": "metres", "start": [2.51, 5.01], "goal": [8.51, 8.51]}))
    assert pb.start_xy_m.tolist() == [2.51, 5.01]


def test_scenario_files_load():
    for name, start in (("s1", (125, 25)), ("s2", (125, 250)), ("s3", (90, 325))):
        scn = load_scenario(SCENARIOS / f"{name}.yaml")
        assert scn.name == name and tuple(scn.start) == start
