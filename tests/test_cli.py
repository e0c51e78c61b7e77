"""The command line of CONTRACT §1: exit codes, summary fields, the recording."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, SCENARIOS, ctrl_c_reaches_child
from gaplan_mj.cli import main

REQUIRED = {
    "schema": int, "scenario": str, "status": str, "seed": int, "map": dict, "start": dict, "goal": dict, "plan": (dict, type(None)),
    "sim": (dict, type(None)), "rrd": (str, type(None)),
}
PLAN = {"feasible": bool, "fitness": (float, type(None)), "length_m": float, "min_clearance_m": float, "generations": int,
        "evaluations": int, "stop_reason": str, "time_s": float, "waypoints_world": list, "path_world": list, "history": dict}
SIM = {"reached": bool, "reach_time_s": (float, type(None)), "collisions": int, "max_crosstrack_m": float, "rms_crosstrack_m": float,
       "final_distance_m": float, "min_time_s": float, "sim_time_s": float, "wall_time_s": float}


def check_types(doc, spec):
    for k, t in spec.items():
        assert k in doc, k
        assert isinstance(doc[k], t), (k, type(doc[k]))


@pytest.fixture(scope="module")
def s2_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("s2")
    code = main([str(SCENARIOS / "s2.yaml"), "--out", str(out / "s2.rrd"), "--summary", str(out / "s2.json"), "--quiet"])
    return code, out


def test_s2_summary(s2_run):
    code, out = s2_run
    assert code == 0
    doc = json.loads((out / "s2.json").read_text())
    check_types(doc, REQUIRED)
    check_types(doc["plan"], PLAN)
    check_types(doc["sim"], SIM)
    assert doc["schema"] == 1 and doc["status"] == "reached" and doc["scenario"] == "s2"
    assert doc["map"] == {**doc["map"], "width": 441, "height": 539, "resolution": 0.02, "origin": [0.0, 0.0]}
    assert doc["start"]["cell"] == [125.0, 250.0] and doc["start"]["world"] == [2.51, 5.01]
    assert doc["goal"]["world"] == [8.51, 8.51]
    h = doc["plan"]["history"]
    assert len(h["best"]) == len(h["mean"]) == len(h["evaluations"]) == doc["plan"]["generations"] + 1
    p = np.array(doc["plan"]["path_world"])
    assert np.allclose(p[0], [2.51, 5.01], atol=1e-3) and np.allclose(p[-1], [8.51, 8.51], atol=1e-3)
    assert doc["plan"]["length_m"] == pytest.approx(np.linalg.norm(np.diff(p, axis=0), axis=1).sum(), rel=1e-3)
    assert (out / "s2_plan.png").stat().st_size > 10_000 and (out / "s2_convergence.png").stat().st_size > 10_000


def test_s2_recording_reads_back(s2_run):
    from rerun.chunk import RrdReader

    _, out = s2_run
    r = RrdReader(out / "s2.rrd")
    assert len(r.recordings()) == 1 and len(r.blueprints()) == 1
    rows = {}
    for line in r.store().summary().splitlines():
        path, rest = line.split(" rows=")
        n = int(rest.split()[0]) if "static=False" in line else 0  # static rows carry styles only
        rows[path] = rows.get(path, 0) + n
        if path in ("/top/map", "/config/scenario", "/config/resolved", "/world/walls"):
            assert "static=True" in line
    doc = json.loads((out / "s2.json").read_text())
    gens, sim_s = doc["plan"]["generations"], doc["sim"]["sim_time_s"]
    assert rows["/plots/fitness/best"] == gens + 1
    assert rows["/top/plan/population"] == gens + 1
    assert rows["/top/robot"] == pytest.approx(sim_s * 50, abs=2)
    assert rows["/top/sonar"] == rows["/top/robot"] and rows["/world/robot"] == rows["/top/robot"]
    for e in ("/top/map", "/top/plan/smoothed", "/top/ghost", "/top/odometry", "/world/walls", "/world/map",
              "/plots/tracking/crosstrack_m", "/plots/wheels/left_cmd", "/plots/sonar/0", "/summary"):
        assert e in rows, e
    text = r.store().summary()
    assert "timelines=['generation']" in text and "timelines=['sim_time']" in text
    res = subprocess.run([sys.executable, "-m", "rerun", "rrd", "verify", str(out / "s2.rrd")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_config_document_reproduces_the_run(s2_run):
    """The resolved config stored in the recording is itself a valid scenario."""
    import yaml
    from rerun.chunk import RrdReader

    from gaplan_mj.config import parse_scenario

    _, out = s2_run
    r = RrdReader(out / "s2.rrd")
    texts = []
    for chunk in r.stream().to_chunks():
        if str(chunk.entity_path) == "/config/resolved":
            batch = chunk.to_record_batch()
            col = [c for c in batch.schema.names if c.endswith("TextDocument:text")][0]
            texts.append(batch.column(col).to_pylist()[0][0])
    assert texts
    scn = parse_scenario(yaml.safe_load(texts[0]), source="from-rrd", base_dir=SCENARIOS)
    assert scn.planner.seed == 1 and scn.name == "s2" and tuple(scn.goal) == (425.0, 425.0)


def cli(args, tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "run_scenario.py"), *args, "--quiet",
                          "--summary", str(tmp_path / "out.json"), "--out", str(tmp_path / "out.rrd")],
                         capture_output=True, text=True, cwd=tmp_path)
    return res


def test_exit_2_misspelt_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((SCENARIOS / "s2.yaml").read_text().replace("map: maps/lab.yaml", f"map: {SCENARIOS}/maps/lab.yaml").replace("seed: 1", "sed: 1"))
    res = cli([str(bad)], tmp_path)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [f"gaplan-run: error: {bad}: planner.sed: unknown key (did you mean 'seed'?)"]
    assert "Traceback" not in res.stderr and not (tmp_path / "out.json").exists() and not (tmp_path / "out.rrd").exists()


def test_exit_3_no_path(tmp_path):
    s = tmp_path / "walled.yaml"
    s.write_text("map: {grid: ['..........', '.....#....', '.....#....', '.....#....'], resolution: 0.5}\n"
                 "units: cells\nstart: [1, 1]\ngoal: [8, 1]\n")
    s.write_text(s.read_text().replace("'..........'", "'.....#....'"))
    res = cli([str(s)], tmp_path)
    assert res.returncode == 3
    doc = json.loads((tmp_path / "out.json").read_text())
    assert doc["status"] == "no_path" and doc["sim"] is None


def test_exit_4_plan_failed(tmp_path):
    rows = ["#" * 40] + ["#" + "." * 38 + "#"] * 3 + ["#" * 30 + "." * 9 + "#"] + ["#" + "." * 38 + "#"] * 3 + \
           ["#" + "." * 9 + "#" * 30] + ["#" + "." * 38 + "#"] * 3 + ["#" * 40]
    s = tmp_path / "zigzag.yaml"
    s.write_text(json.dumps({"map": {"grid": rows[::-1], "resolution": 0.2}, "units": "metres", "start": [0.5, 0.5], "goal": [0.5, 2.1],
                             "planner": {"preset": "seed", "waypoints": 1, "max_generations": 20, "min_generations": 5, "init_budget": 400}}))
    res = cli([str(s)], tmp_path)
    assert res.returncode == 4
    doc = json.loads((tmp_path / "out.json").read_text())
    assert doc["status"] == "plan_failed" and doc["plan"]["feasible"] is False and "tried" in doc["plan"]["message"]


def test_exit_1_not_reached_and_0_no_sim(tmp_path):
    res = cli([str(SCENARIOS / "s3.yaml"), "--set", "sim.max_time=2", "--no-rrd"], tmp_path)
    assert res.returncode == 1
    assert json.loads((tmp_path / "out.json").read_text())["status"] == "not_reached"
    res = cli([str(SCENARIOS / "s3.yaml"), "--no-sim", "--no-rrd", "--seed", "4", "--export-mjcf", str(tmp_path / "scene.xml")], tmp_path)
    assert res.returncode == 0
    doc = json.loads((tmp_path / "out.json").read_text())
    assert doc["status"] == "planned" and doc["sim"] is None and doc["seed"] == 4
    import mujoco

    assert mujoco.MjModel.from_xml_path(str(tmp_path / "scene.xml")).geom("wall_0").id >= 0


def test_exit_130_ctrl_c_leaves_a_valid_recording(tmp_path):
    import signal
    import threading
    import time

    proc = subprocess.Popen([sys.executable, str(ROOT / "scripts" / "run_scenario.py"), str(SCENARIOS / "s2.yaml"),
                             "--set", "controller.type=p_leader", "--set", "sim.max_time=900",
                             "--summary", str(tmp_path / "out.json"), "--out", str(tmp_path / "out.rrd")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=ctrl_c_reaches_child)
    # Interrupt once the drive is under way, as its progress bar on stderr shows, however
    # long planning took on a busy machine. os.read returns what has been written (a
    # buffered read(64) waits for 64 characters, and on a loaded machine the drive
    # was over before its progress bar had filled them)
    err: list[str] = []
    reader = threading.Thread(target=lambda: err.extend(b.decode(errors="replace") for b in iter(lambda: os.read(proc.stderr.fileno(), 4096), b"")),
                              daemon=True)
    reader.start()
    deadline = time.time() + 120
    while "drive" not in "".join(err) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.1)
    time.sleep(1.0)  # well into the slow p_leader drive
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=60)
    reader.join(timeout=10)
    assert proc.returncode == 130
    doc = json.loads((tmp_path / "out.json").read_text())
    assert doc["status"] == "interrupted" and doc["plan"]["feasible"]
    res = subprocess.run([sys.executable, "-m", "rerun", "rrd", "verify", str(tmp_path / "out.rrd")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_same_seed_same_run_different_seed_different_plan(tmp_path):
    def once(tag, seed):
        d = tmp_path / tag
        d.mkdir()
        code = main([str(SCENARIOS / "s3.yaml"), "--quiet", "--no-pictures", "--seed", str(seed),
                     "--out", str(d / "r.rrd"), "--summary", str(d / "r.json")])
        assert code == 0
        return json.loads((d / "r.json").read_text()), d / "r.rrd"

    def strip(doc):
        wall = {"wall_time_s", "time_s", "build_time_s", "realtime_factor", "rrd", "timing", "cspace_cache"}
        return {k: (strip(v) if isinstance(v, dict) else v) for k, v in doc.items() if k not in wall}

    a, ra = once("a", 3)
    b, rb = once("b", 3)
    c, _ = once("c", 4)
    assert strip(a) == strip(b)
    # another seed runs another GA (its population differs) even where the best it
    # finds is the same taut route
    assert a["plan"]["history"]["mean"] != c["plan"]["history"]["mean"]
    res = subprocess.run([sys.executable, "-m", "rerun", "rrd", "compare", str(ra), str(rb)], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout[-500:] + res.stderr[-500:]


def test_a_run_plans_and_drives_with_blas_on_one_thread(monkeypatch, tmp_path):
    """The CLI's run and the benches' `plan_and_drive` pin BLAS to one thread whatever
    the caller gave it, as a sweep's workers have it: the same seed is then the same run
    every way it is started (on two threads the depot with map error drove into a wall
    where a worker's run reached the goal). The planner, called inside, sees one."""
    from threadpoolctl import threadpool_info, threadpool_limits

    from gaplan_mj import run as run_mod
    from gaplan_mj.config import load_scenario

    seen = []
    real_plan = run_mod.plan

    def plan_probe(*args, **kwargs):
        seen.append([i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"])
        return real_plan(*args, **kwargs)

    monkeypatch.setattr(run_mod, "plan", plan_probe)
    scn = load_scenario(SCENARIOS / "s1.yaml", ["planner.max_generations=10", "planner.min_generations=2", "planner.population=8"])
    with threadpool_limits(limits=2, user_api="blas"):
        outside = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
        run_mod.run(scn, "", run_mod.RunOptions(rrd=None, summary=tmp_path / "s.json", no_sim=True, quiet=True, pictures=False))
        run_mod.plan_and_drive(load_scenario(SCENARIOS / "s1.yaml", ["planner.max_generations=10", "planner.min_generations=2", "planner.population=8",
                                                                      "sim.max_time=0.2"]))
        after = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
    assert seen == [[1] * len(outside)] * 2 and after == outside


def test_ctrl_c_while_planning_keeps_the_generations_so_far(tmp_path):
    import signal
    import time

    # a GA that would run for minutes: big population, many generations, no early stop
    proc = subprocess.Popen([sys.executable, str(ROOT / "scripts" / "run_scenario.py"), str(SCENARIOS / "s2.yaml"), "--quiet",
                             "--set", "planner.population=600", "--set", "planner.max_generations=20000",
                             "--set", "planner.min_generations=20000", "--no-pictures",
                             "--summary", str(tmp_path / "out.json"), "--out", str(tmp_path / "out.rrd")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=ctrl_c_reaches_child)
    deadline = time.time() + 60
    while not (tmp_path / "out.rrd").exists() and time.time() < deadline:
        time.sleep(0.1)
    time.sleep(4.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    doc = json.loads((tmp_path / "out.json").read_text())
    assert doc["status"] == "interrupted" and doc["sim"] is None
    plan = doc["plan"]
    assert plan["interrupted"] and 0 < plan["generations"] < 20000
    assert len(plan["history"]["best"]) == len(plan["history"]["generation"])
    assert all(b <= m for b, m in zip(plan["history"]["best"], plan["history"]["mean"]))
    res = subprocess.run([sys.executable, "-m", "rerun", "rrd", "verify", str(tmp_path / "out.rrd")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    printed = subprocess.run([sys.executable, "-m", "rerun", "rrd", "print", str(tmp_path / "out.rrd")], capture_output=True, text=True)
    assert "plots/fitness/best" in printed.stdout + printed.stderr


def test_summary_text_is_json_with_long_lists_on_one_line():
    """`summary.dumps` is ``json.dumps(indent=1)`` but for lists over 64 items, which
    the C encoder writes on one line (a path's 19k points took 0.45 s in pure Python)."""
    import json as _json

    from gaplan_mj.output.summary import dumps

    doc = {"plan": {"path_world": [[0.5 * i, -1.25] for i in range(200)], "waypoints_world": [[1.0, 2.0]] * 3,
                    "name": "a \u0000 b", "n": None}, "history": list(range(65)), "short": list(range(64))}
    text = dumps(doc)
    assert _json.loads(text) == doc
    assert '"history": [0, 1, 2,' in text  # 65 items: one line
    assert '"short": [\n  0,\n  1,' in text  # 64: as json.dumps(indent=1) writes it
    assert sum(1 for line in text.splitlines() if "[[0.0, -1.25], [0.5, -1.25]" in line) == 1


def test_two_recordings_of_one_scenario_line_up_apart(tmp_path):
    """Opened together in one viewer, pid and rpp on s1 are two recordings (their ids
    differ with the configuration) of one application and one layout, named by what
    tells them apart; the same run again is the same recording."""
    from rerun.chunk import RrdReader

    def record(tag, *sets):
        args = [str(SCENARIOS / "s1.yaml"), "--no-sim", "--quiet", "--no-pictures", "--out", str(tmp_path / f"{tag}.rrd"),
                "--summary", str(tmp_path / f"{tag}.json")]
        assert main(args + [a for s in sets for a in ("--set", s)]) == 0
        r = RrdReader(tmp_path / f"{tag}.rrd")
        (rec,) = r.recordings()
        names = [c.to_record_batch().column("RecordingInfo:name").to_pylist()[0][0]
                 for c in r.stream().to_chunks() if str(c.entity_path) == "/__properties"]
        return rec, names[0], len(r.blueprints())

    pid, pid_name, pid_bp = record("pid", "controller.type=pid")
    rpp, rpp_name, rpp_bp = record("rpp", "controller.type=rpp")
    again, _, _ = record("pid_again", "controller.type=pid")
    assert pid.application_id == rpp.application_id == "gaplan_mj" and pid_bp == rpp_bp == 1
    assert pid.recording_id != rpp.recording_id and again.recording_id == pid.recording_id
    assert pid_name == "s1 · seed 1 · default length · pid · realistic sensors" and rpp_name.replace("rpp", "pid") == pid_name


def test_the_pictures_go_beside_a_summary_in_a_folder_not_yet_made(tmp_path):
    # the recording elsewhere, the summary's folder not there: the pictures, written
    # before the summary, used to fail ("could not write the outputs", exit 1)
    summary = tmp_path / "new" / "deeper" / "s3.json"
    code = main([str(SCENARIOS / "s3.yaml"), "--no-sim", "--quiet", "--out", str(tmp_path / "s3.rrd"), "--summary", str(summary)])
    assert code == 0
    assert json.loads(summary.read_text())["status"] == "planned"
    assert (tmp_path / "new" / "deeper" / "s3_plan.png").stat().st_size > 0
    assert (tmp_path / "new" / "deeper" / "s3_convergence.png").stat().st_size > 0
