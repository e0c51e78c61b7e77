"""gaplan-sweep and gaplan-tune: the sweep file's trials, the engines (pool and a local
Ray give the same lines), resuming after Ctrl-C without redoing a trial, the report's
figures against the lines they come from, and a small Optuna study."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ctrl_c_reaches_child
from gaplan_mj.exceptions import ConfigError
from gaplan_mj.sweep.cli import main as sweep_main
from gaplan_mj.sweep.engines import PoolEngine
from gaplan_mj.sweep.report import aggregate, write_report
from gaplan_mj.sweep.runner import read_lines, run_sweep
from gaplan_mj.sweep.spec import load_sweep
from gaplan_mj.sweep.trial import TrialOptions, comparable, run_trial

ROOT = Path(__file__).resolve().parents[1]
SC = ROOT / "scenarios"


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.fixture
def small(tmp_path) -> Path:
    """Eight quick plan-only trials: s1 and one random pair on the lab map (the
    benchmark's pair: same map name, same generator) x two settings x two seeds."""
    return write(tmp_path / "small.yaml", f"""
scenarios: [{SC / 's1.yaml'}]
problems:
  - {{map: {SC / 'maps/lab.yaml'}, random: 1, name: lab}}
seeds: [1, 2]
settings: [[], [planner.population=30]]
set: [planner.max_generations=30]
sim: false
""")


def test_a_sweep_file_names_every_trial_once(tmp_path):
    f = write(tmp_path / "g.yaml", f"""
scenarios: [{SC / 's1.yaml'}, {SC / 's2.yaml'}]
seeds: {{count: 3, first: 7}}
grid: {{planner.preset: [default, seed], planner.population: [40, 80]}}
settings: [{{name: tight, set: [robot.margin=0.02]}}, []]
""")
    spec = load_sweep(f)
    trials = spec.trials()
    assert len(trials) == 2 * 3 * 4 * 2  # cases x seeds x grid x listed settings
    assert len({t.id for t in trials}) == len(trials)
    assert spec.seeds == (7, 8, 9)
    names = {t.setting.name for t in trials}
    assert "tight,planner.preset=seed,planner.population=80" in names
    assert "planner.preset=default,planner.population=40" in names
    t = next(t for t in trials if t.setting.name.startswith("tight,planner.preset=seed,planner.population=80") and t.seed == 8)
    assert t.overrides == ("robot.margin=0.02", "planner.preset=seed", "planner.population=80", "planner.seed=8")


def test_the_random_pairs_are_the_benchmarks(small):
    from gaplan_mj.benchmark.problems import random_pairs
    from gaplan_mj.config import load_scenario
    from gaplan_mj.planner.problem import build_problem

    case = load_sweep(small).cases[1]
    cs = build_problem(load_scenario(SC / "s1.yaml")).cspace  # s1 is on the lab map, same margin
    want = random_pairs(cs, "lab", 1)[0]
    assert case.name == "lab#r0" and case.raw["start"] == list(want.start_xy_m) and case.raw["goal"] == list(want.goal_xy_m)


@pytest.mark.parametrize("text, msg", [
    ("scenarios: [S1]\nseed: [1]\n", "seed: unknown key (did you mean 'seeds'?)"),
    ("scenarios: [nope.yaml]\n", "scenarios: 'nope.yaml' does not exist"),
    ("scenarios: [S1]\nseeds: [1, 1]\n", "repeats a seed"),
    ("scenarios: [S1]\ngrid: {planner.population: 40}\n", "grid.planner.population: 40 must be a non-empty list"),
    ("problems: [{map: LAB}]\n", "give exactly one of 'random: N' and 'scen: FILE'"),
    ("seeds: [1]\n", "nothing to run"),
])
def test_a_bad_sweep_file_is_one_line_naming_the_key(tmp_path, text, msg):
    f = write(tmp_path / "bad.yaml", text.replace("S1", str(SC / "s1.yaml")).replace("LAB", str(SC / "maps/lab.yaml")))
    with pytest.raises(ConfigError) as err:
        load_sweep(f)
    assert msg in str(err.value) and "\n" not in str(err.value)


def test_a_bad_override_stops_the_sweep_before_any_trial(tmp_path, capsys):
    f = write(tmp_path / "bad.yaml", f"scenarios: [{SC / 's1.yaml'}]\ngrid: {{planner.populaton: [40]}}\nsim: false\n")
    assert sweep_main([str(f), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "planner.populaton" in err and "did you mean 'population'" in err
    assert not (tmp_path / "o" / "trials.jsonl").exists()


def test_a_trial_is_seeded_by_its_key_not_its_order(small):
    """Run alone, in reverse order, the lines of a pool of two equal the ones of the
    sweep (only the wall clock and cache hits differ, and those are left out)."""
    spec = load_sweep(small)
    opts = TrialOptions(sim=False)
    pool = {ln["trial"]["id"]: comparable(ln) for ln in PoolEngine(2).run(spec.trials(), opts)}
    alone = {t.id: comparable(run_trial(t, opts)) for t in reversed(spec.trials())}
    assert len(pool) == 8 and pool == alone
    assert all(ln["status"] == "planned" for ln in pool.values())


def test_a_local_ray_gives_the_pools_lines(small, tmp_path):
    pytest.importorskip("ray", reason="Ray is not installed (pip install -e '.[ray]'); the Ray engine is not tested here")
    from gaplan_mj.sweep.engines import RayEngine

    spec = load_sweep(small)
    a = run_sweep(spec, PoolEngine(2), tmp_path / "pool", quiet=True)
    b = run_sweep(spec, RayEngine("auto", 2), tmp_path / "ray", quiet=True)
    assert a.ran == b.ran == 8 and not a.interrupted and not b.interrupted
    la = sorted((comparable(x) for x in read_lines(tmp_path / "pool" / "trials.jsonl")), key=lambda d: d["trial"]["id"])
    lb = sorted((comparable(x) for x in read_lines(tmp_path / "ray" / "trials.jsonl")), key=lambda d: d["trial"]["id"])
    assert la == lb


def _sweep_cmd(*args) -> list[str]:
    return [sys.executable, "-c", "import sys; from gaplan_mj.sweep.cli import main; sys.exit(main(sys.argv[1:]))", *args]


def test_resume_after_ctrl_c_redoes_no_trial(tmp_path):
    """Ctrl-C mid-sweep keeps the finished lines (exit 130); --resume runs only the
    others: every trial once, the first run's lines untouched."""
    f = write(tmp_path / "r.yaml", f"scenarios: [{SC / 's1.yaml'}]\nseeds: {{count: 8}}\nset: [planner.max_generations=30]\nsim: false\n")
    out = tmp_path / "out"
    lines_path = out / "trials.jsonl"
    proc = subprocess.Popen(_sweep_cmd(str(f), "--out", str(out), "--workers", "1", "--quiet"), stderr=subprocess.PIPE, text=True,
                            preexec_fn=ctrl_c_reaches_child)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not lines_path.exists() or lines_path.read_text().count("\n") < 2):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    first = lines_path.read_text()
    k = first.count("\n")
    assert 2 <= k < 8, f"{k} lines before the interrupt: make the trials slower or the poll faster"
    assert "--resume finishes the other" in err
    with lines_path.open("a") as fh:  # and a line torn by a kill mid-write
        fh.write('{"status": "planned", "trial": {"id": "s1|ba')
    res = subprocess.run(_sweep_cmd(str(f), "--out", str(out), "--workers", "2", "--resume"), capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert f"{8 - k} trials run, {k} already done, of 8" in res.stdout
    final = lines_path.read_text()
    assert final.startswith(first)
    ids = [json.loads(x)["trial"]["id"] for x in final.splitlines()]
    assert sorted(ids) == sorted(f"s1|base|seed={s}" for s in range(1, 9))
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["state"] == "finished" and meta["finished"] == 8


def test_an_output_is_not_overwritten_without_resume(small, tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "trials.jsonl").write_text('{"trial": {"id": "x"}}\n')
    assert sweep_main([str(small), "--out", str(out), "--quiet"]) == 2


def test_the_report_is_the_lines_medians(small, tmp_path):
    spec = load_sweep(small)
    run_sweep(spec, PoolEngine(2), tmp_path / "s", quiet=True)
    lines = read_lines(tmp_path / "s" / "trials.jsonl")
    files, text = write_report(tmp_path / "s")
    agg = json.loads((tmp_path / "s" / "report.json").read_text())["settings"]
    assert agg == json.loads(json.dumps(aggregate(lines)))
    for name, a in agg.items():
        mine = sorted(ln["plan"]["length_m"] / ln["trial"]["reference_m"] for ln in lines if ln["trial"]["setting"] == name)
        assert len(mine) == 4 and a["median_length_ratio"] == pytest.approx((mine[1] + mine[2]) / 2, abs=1e-4)
        assert a["success"] == 4 and 1.0 <= a["median_length_ratio"] < 1.5  # a true lower bound: never below 1
    assert "| planner.population=30 | 4 | 4/4 |" in text
    log = (tmp_path / "s" / "ompl_logs" / "s1.log").read_text()
    assert "2 planners" in log and log.count("2 runs") == 2 and "planner.population=30" in log
    assert (tmp_path / "s" / "report.png").stat().st_size > 10_000
    try:
        import ompl  # noqa: F401 - the dev extra ships OMPL's own log parser
    except ImportError:
        return
    db = tmp_path / "s1.db"
    subprocess.run([sys.executable, "-m", "ompl.ompl_benchmark_statistics", str(tmp_path / "s" / "ompl_logs" / "s1.log"), "-d", str(db)],
                   check=True, capture_output=True)
    import sqlite3

    con = sqlite3.connect(db)
    names = dict(con.execute("SELECT id, name FROM plannerConfigs").fetchall())
    assert sorted(names.values()) == ["base", "planner.population=30"]
    lengths = sorted(r[0] for r in con.execute("SELECT solution_length FROM runs"))
    assert lengths == sorted(ln["plan"]["length_m"] for ln in lines if ln["trial"]["case"] == "s1")


def test_a_small_study_finds_its_best_and_sets_it_against_default(tmp_path):
    pytest.importorskip("optuna", reason="Optuna is not installed (pip install -e '.[tune]'); gaplan-tune is not tested here")
    from gaplan_mj.sweep.tune import evaluate, load_tune, run_study

    f = write(tmp_path / "t.yaml", f"""
scenarios: [{SC / 's1.yaml'}]
seeds: [1]
set: [planner.preset=seed, planner.max_generations=40, planner.min_generations=10]
params: {{planner.population: {{int: [10, 40]}}, planner.mutation_width: {{float: [0.1, 1.0], log: true}}}}
trials: 4
compare: [[planner.preset=default]]
""")
    spec = load_tune(f)
    res = run_study(spec, tmp_path / "t", workers=2)
    data = json.loads((tmp_path / "t" / "tune.json").read_text())
    values = [t["value"] for t in data["trials"] if t["state"] == "COMPLETE"]
    assert len(data["trials"]) == 4 and res.best_value == min(values)
    again = evaluate(spec.problems, tuple(f"{k}={json.dumps(v)}" for k, v in res.best_params.items()), "median_ratio")
    assert again["value"] == pytest.approx(res.best_value, rel=1e-12)  # the study's figure is the plan's, reproducibly
    assert set(res.table["tuned"]) == {"best", "planner.preset=default"}
    assert 1.0 <= res.table["tuned"]["planner.preset=default"]["median_ratio"] < 1.05
