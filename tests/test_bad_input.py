"""Every bad input the robustness issue lists: exit 2, one line naming the file, key and
value, no traceback, and no output file created or overwritten."""

import numpy as np
import pytest

from conftest import MAPS
from gaplan_mj.cli import main

LAB = str(MAPS / "lab.yaml")
OK = f"map: {LAB}\nstart: [125, 250]\ngoal: [425, 425]\n"


def pgm(path, w=20, h=20, truncate=False):
    body = np.full((h, w), 254, np.uint8).tobytes()
    path.write_bytes(f"P5\n{w} {h}\n255\n".encode() + (body[:50] if truncate else body))


CASES = {
    "missing file": (None, "does not exist"),
    "empty file": ("", "empty"),
    "not yaml": ("map: [oops\n", "not valid YAML"),
    "not a mapping": ("- a\n- b\n", "must be a YAML mapping"),
    "missing map": ("start: [1, 1]\ngoal: [2, 2]\n", "map: missing"),
    "missing map file": ("map: nowhere.yaml\nstart: [1, 1]\ngoal: [2, 2]\n", "nowhere.yaml' does not exist"),
    "unknown key": (OK + "sim:\n  max_tim: 3\n", "sim.max_tim: unknown key (did you mean 'max_time'?)"),
    "wrong type": (OK + "planner:\n  population: lots\n", "planner.population"),
    "population < 2": (OK + "planner:\n  population: 1\n", "planner.population"),
    "rate > 1": (OK + "planner:\n  crossover_rate: 1.2\n", "planner.crossover_rate"),
    "rate < 0": (OK + "planner:\n  mutation_rate: -0.2\n", "planner.mutation_rate"),
    "max < min generations": (OK + "planner:\n  max_generations: 5\n  min_generations: 10\n", "below min_generations"),
    "non-positive resolution": ("map: {grid: ['...'], resolution: 0}\nstart: [0, 0]\ngoal: [2, 0]\n", "map.resolution"),
    "non-positive timestep": (OK + "sim:\n  timestep: -0.001\n", "sim.timestep"),
    "start outside": (f"map: {LAB}\nstart: [900, 250]\ngoal: [425, 425]\n", "start: [900.0, 250.0] is outside the map"),
    "goal in obstacle": (f"map: {LAB}\nstart: [125, 250]\ngoal: [2, 2]\n", "goal: [2.0, 2.0] (cells) is in collision: clearance"),
    "start NaN": (f"map: {LAB}\nstart: [.nan, 250]\ngoal: [425, 425]\n", "start[0]: Input should be a finite number"),
    "goal infinite": (f"map: {LAB}\nstart: [125, 250]\ngoal: [.inf, 425]\n", "goal[0]: Input should be a finite number"),
    "start not two numbers": (f"map: {LAB}\nstart: [1, 2, 3]\ngoal: [425, 425]\n", "start"),
    "unknown units": (OK + "units: furlongs\n", "units: Input should be 'cells' or 'metres'"),
    "inline grid bad char": ("map: {grid: ['.x.'], resolution: 0.1}\nstart: [0, 0]\ngoal: [2, 0]\n", "unknown character(s) ['x']"),
    "ros yaml without image": ("ROS:resolution: 0.05\norigin: [0, 0, 0]\n", "image: missing"),
    "ros yaml with yaw": ("ROS:image: m.pgm\nresolution: 0.05\norigin: [0, 0, 1.57]\n", "yaw 1.57 is not supported"),
    "truncated pgm": ("ROS:image: t.pgm\nresolution: 0.05\n", "cannot be read"),
    "movingai broken header": ("MAI:type octile\nheight 4\nwidth\nmap\n....\n", "is not a MovingAI header line"),
    "map too large for budget": ("NPY:", "over map.max_memory_mb = 50"),
    "unknown localisation": (OK + "controller:\n  localisation: gps\n", "controller.localisation: Input should be 'sonar' or 'none'"),
    "kidnap offset not three numbers": (OK + "faults:\n  kidnap: {offset: [0.5, 0.0]}\n", "faults.kidnap.offset"),
    "negative max_replans": (OK + "controller:\n  max_replans: -1\n", "controller.max_replans"),
    "obstacle box inside out": (OK + "faults:\n  obstacles: [[3, 2, 1, 4]]\n", "faults.obstacles[0]: [3.0, 2.0, 1.0, 4.0] must be [x_min, y_min, x_max, y_max]"),
    "obstacle box of three numbers": (OK + "faults:\n  obstacles: [[3, 2, 1]]\n", "faults.obstacles[0]"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_exit_2(case, tmp_path, capsys):
    text, expect = CASES[case]
    scen = tmp_path / "scenario.yaml"
    pgm(tmp_path / "m.pgm")
    pgm(tmp_path / "t.pgm", truncate=True)
    if text is not None and text.startswith("ROS:"):
        (tmp_path / "map.yaml").write_text(text[4:])
        text = "map: map.yaml\nunits: metres\nstart: [0.5, 0.5]\ngoal: [0.7, 0.5]\n"
    elif text == "NPY:":
        np.save(tmp_path / "big.npy", np.zeros((3000, 3000), bool))
        text = "map: {file: big.npy, resolution: 0.05, max_memory_mb: 50}\nunits: metres\nstart: [1, 1]\ngoal: [5, 5]\n"
    elif text is not None and text.startswith("MAI:"):
        (tmp_path / "b.map").write_text(text[4:])
        text = "map: {file: b.map, resolution: 0.5}\nstart: [0, 0]\ngoal: [1, 0]\n"
    if text is not None:
        scen.write_text(text)
    out, summ = tmp_path / "o.rrd", tmp_path / "o.json"
    summ.write_text("previous run")  # must not be overwritten
    code = main([str(scen), "--out", str(out), "--summary", str(summ), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("gaplan-run: error: ") and "Traceback" not in err[0]
    assert expect in err[0], err[0]
    assert not out.exists() and summ.read_text() == "previous run"


def test_an_output_path_that_cannot_be_written_is_one_line_and_exit_2_before_planning(tmp_path, capsys):
    from conftest import SCENARIOS

    blocker = tmp_path / "a_file"
    blocker.write_text("")
    code = main([str(SCENARIOS / "s3.yaml"), "--no-sim", "--quiet", "--no-rrd", "--no-pictures", "--summary", str(blocker / "s3.json")])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1 and "cannot write" in err


@pytest.mark.skipif(not __import__("os").path.isdir("/proc/self"), reason="needs Linux's /proc to fail a write mid-run")
def test_a_write_that_fails_mid_run_is_one_line_and_exit_1(capsys):
    from conftest import SCENARIOS

    # /proc passes the pre-flight check for root (then mkdir fails mid-run: exit 1) and
    # fails it for anyone else (exit 2): either way, one line
    code = main([str(SCENARIOS / "s3.yaml"), "--no-sim", "--quiet", "--no-rrd", "--no-pictures", "--summary", "/proc/nope/s3.json"])
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert (code, "could not write" in err) in ((1, True), (2, False))
