"""``gaplan-tune TUNE.yaml``: an Optuna study over the planner's keys (the report's
Table 2 question, asked of a sampler rather than by hand).

A tune file is a sweep file (its ``scenarios``, ``problems``, ``seeds`` and ``set`` are
the problem set every Optuna trial plans on) plus:

    params:                                   # the search space, dotted scenario keys
      planner.population: {int: [10, 120]}
      planner.mutation_width: {float: [0.05, 2.0], log: true}
      planner.init: {choice: [random, routes]}
    objective: median_ratio                   # median_ratio | traversal_time | success_rate
    trials: 30                                # Optuna trials (over all workers)
    sampler_seed: 0                           # TPE's seed
    compare: [[planner.preset=default], [planner.preset=seed]]   # settings the best is set against
    holdout: {seeds: {count: 5, first: 101}, problems: [...]}     # another problem set, reported, never tuned on

Every Optuna trial plans each (case, seed) in turn, as ``gaplan-run --no-sim`` would (the
same generator from the same seed). The objectives are ratios to true lower bounds, so
that problems of every size weigh alike: ``median_ratio`` is the median plan length over
the exact shortest path of the disc; ``traversal_time`` the median minimum traversal time
of the plan over that shortest length at the top speed (``v_max``); a plan that fails
counts as ``FAIL_RATIO``. ``success_rate`` (maximised) is the share of feasible plans.

Pruning is on the best fitness per generation (``median_ratio`` only, where the fitness
is a length): every ``REPORT_EVERY`` generations the trial reports the mean, over the
problems planned so far, of best fitness / reference, the current problem at its
generation; Optuna's median pruner stops a trial that is worse than the median of the
others at that same problem and generation. The study lives in ``DIR/study.db`` (SQLite),
which every worker process shares, so ``--workers 2`` is two processes on one study
(Optuna's own way of running in parallel) and running the command again goes on with it.
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import ConfigError
from ..grid.cache import default_dir
from ..nav.profile import Limits
from ..planner.problem import build_problem
from ..planner.search import plan
from .spec import Setting, SweepSpec, Trial, assignment, parse_settings, read_yaml, sweep_from_raw
from .trial import reference_m, scenario_of

OBJECTIVES = {"median_ratio": "minimize", "traversal_time": "minimize", "success_rate": "maximize"}
TUNE_KEYS = ("params", "objective", "trials", "sampler_seed", "compare", "holdout")
FAIL_RATIO = 10.0
REPORT_EVERY = 10


@dataclass(frozen=True)
class Param:
    key: str
    kind: str  # int | float | choice
    low: float | None = None
    high: float | None = None
    log: bool = False
    choices: tuple = ()


@dataclass(frozen=True)
class TuneSpec:
    name: str
    path: Path
    problems: SweepSpec
    params: tuple[Param, ...]
    objective: str
    n_trials: int
    sampler_seed: int
    compare: tuple[Setting, ...]
    holdout: SweepSpec | None


def _param(key: str, v, where: str) -> Param:
    if not isinstance(v, dict) or len(set(v) - {"log"}) != 1:
        raise ConfigError(f"{where}: params.{key}: {v!r} must be {{int: [lo, hi]}}, {{float: [lo, hi], log: true}} or {{choice: [...]}}")
    kind = next(k for k in v if k != "log")
    if kind == "choice":
        if not isinstance(v["choice"], list) or len(v["choice"]) < 2:
            raise ConfigError(f"{where}: params.{key}.choice: {v['choice']!r} must list at least two values")
        return Param(key, "choice", choices=tuple(v["choice"]))
    rng = v[kind]
    if kind not in ("int", "float") or not (isinstance(rng, list) and len(rng) == 2 and all(isinstance(x, (int, float)) for x in rng)
                                            and rng[0] < rng[1]):
        raise ConfigError(f"{where}: params.{key}: {v!r}: give int or float with [low, high], low < high")
    if v.get("log") and rng[0] <= 0:
        raise ConfigError(f"{where}: params.{key}: a log range must be positive, got {rng}")
    return Param(key, kind, rng[0], rng[1], bool(v.get("log", False)))


def load_tune(path: str | Path, n_trials: int | None = None) -> TuneSpec:
    """Read and check a tune file (its problem sets posed, as a sweep's are)."""
    p = Path(path)
    raw = read_yaml(p, "tune")
    where = str(p)
    sweep_raw = {k: v for k, v in raw.items() if k not in TUNE_KEYS}
    problems = sweep_from_raw({**sweep_raw, "sim": False}, p, extra_keys=())
    params = raw.get("params")
    if not isinstance(params, dict) or not params:
        raise ConfigError(f"{where}: params: give the search space, e.g. {{planner.population: {{int: [10, 120]}}}}")
    objective = raw.get("objective", "median_ratio")
    if objective not in OBJECTIVES:
        raise ConfigError(f"{where}: objective: {objective!r} is not one of {sorted(OBJECTIVES)}")
    n = n_trials if n_trials is not None else raw.get("trials", 30)
    if not isinstance(n, int) or n < 1:
        raise ConfigError(f"{where}: trials: {n!r} must be a positive integer")
    compare = parse_settings(None, raw.get("compare") or [["planner.preset=default"]], where)
    holdout = None
    if raw.get("holdout") is not None:
        h = raw["holdout"]
        if not isinstance(h, dict):
            raise ConfigError(f"{where}: holdout: {h!r} must be a mapping of sweep keys (scenarios, problems, seeds)")
        holdout = sweep_from_raw({"set": raw.get("set") or [], **h, "sim": False}, p)
    return TuneSpec(str(raw.get("name") or p.stem), p.resolve(), problems, tuple(_param(str(k), v, where) for k, v in params.items()),
                    objective, n, int(raw.get("sampler_seed", 0)), compare, holdout)


def scores(plans: list[tuple[bool, float, float, float | None, float]], objective: str) -> dict:
    """The objective and its companions over ``(feasible, length_m, min_time_s,
    reference_m, plan_s)`` per plan (a failed plan, or one without a reference, counts
    `FAIL_RATIO`)."""
    ratios, times = [], []
    for ok, length, t, ref, _ in plans:
        good = bool(ok and ref)
        ratios.append(length / ref if good else FAIL_RATIO)
        times.append(t / (ref / Limits().v_max) if good and t is not None and math.isfinite(t) else FAIL_RATIO)
    success = sum(p[0] for p in plans) / len(plans)
    out = {"median_ratio": statistics.median(ratios), "median_traversal_ratio": statistics.median(times), "success_rate": success,
           "median_plan_s": statistics.median(p[4] for p in plans), "problems": len(plans)}
    out["value"] = {"median_ratio": out["median_ratio"], "traversal_time": out["median_traversal_ratio"], "success_rate": success}[objective]
    return out


def evaluate(problems: SweepSpec, overrides: tuple[str, ...], objective: str, on_progress=None) -> dict:
    """Plan every (case, seed) of ``problems`` with ``overrides``, in turn, in this
    process: the objective and its companions (`scores`). ``on_progress(step, value)``
    is called every `REPORT_EVERY` generations with the running mean of best fitness /
    reference (it may raise to stop the trial)."""
    plans: list[tuple[bool, float, float, float | None, float]] = []
    built: dict = {}
    trials = [Trial(c, Setting("tune", problems.common + overrides), s) for c in problems.cases for s in problems.seeds]
    for k, t in enumerate(trials):
        scn, _ = scenario_of(t)
        key = (t.case.name, scn.robot.margin)
        if key not in built:
            built[key] = build_problem(scn, cache_dir=default_dir())
        pb = built[key]
        ref = reference_m(pb)
        cb = None
        if on_progress is not None and ref:
            g_max = max(scn.planner.max_generations, 1)
            done = [min(p[1] / p[3], FAIL_RATIO) if p[0] and p[3] else FAIL_RATIO for p in plans]

            def cb(g, X, F, k=k, ref=ref, g_max=g_max, done=done):
                if g % REPORT_EVERY == 0:
                    now = min(float(F.min()) / ref, FAIL_RATIO)
                    on_progress(k * (g_max + 1) + min(g, g_max), (sum(done) + now) / (len(done) + 1))
        pr = plan(pb, scn.planner, np.random.default_rng(scn.planner.seed), keep_population=False, on_generation=cb)
        plans.append((bool(pr.feasible), pr.length_m, pr.min_time_s, ref, pr.time_s))
    return scores(plans, objective)


def compare(problems: SweepSpec, settings: list[tuple[str, tuple[str, ...]]], objective: str, workers: int) -> dict:
    """Each setting on every (case, seed) of ``problems``, as plan-only trials of the
    sweep engine on ``workers`` processes: ``{label: scores}``. The same plans as
    `evaluate` (the same seeds, the same generator), in parallel."""
    from .engines import PoolEngine
    from .trial import TrialOptions

    trials = [Trial(c, Setting(label, problems.common + ovs), s) for label, ovs in settings for c in problems.cases for s in problems.seeds]
    lines = {ln["trial"]["id"]: ln for ln in PoolEngine(workers).run(trials, TrialOptions(sim=False))}
    out = {}
    for label, _ in settings:
        plans = []
        for t in trials:
            if t.setting.name != label:
                continue
            ln = lines[t.id]
            if ln["status"] in ("error", "bad_input"):
                raise ConfigError(f"{problems.path}: {t.id}: {ln.get('error')}")
            p = ln.get("plan") or {}
            plans.append((bool(p.get("feasible")), p.get("length_m"), p.get("min_time_s"), ln["trial"].get("reference_m"), p.get("time_s", 0.0)))
        out[label] = scores(plans, objective)
    return out


def _objective(spec: TuneSpec):
    import optuna

    def fn(trial: optuna.Trial) -> float:
        ovs = []
        for prm in spec.params:
            if prm.kind == "int":
                v = trial.suggest_int(prm.key, int(prm.low), int(prm.high), log=prm.log)
            elif prm.kind == "float":
                v = trial.suggest_float(prm.key, float(prm.low), float(prm.high), log=prm.log)
            else:
                v = trial.suggest_categorical(prm.key, list(prm.choices))
            ovs.append(assignment(prm.key, v))

        def progress(step, value):
            trial.report(value, step)
            if trial.should_prune():
                raise optuna.TrialPruned(f"at step {step}: {value:.4f}")
        res = evaluate(spec.problems, tuple(ovs), spec.objective, progress if spec.objective == "median_ratio" else None)
        for k in ("median_ratio", "median_traversal_ratio", "success_rate"):
            trial.set_user_attr(k, res[k])
        return res["value"]
    return fn


def _study(spec: TuneSpec, db: Path, seed: int):
    import optuna

    storage = optuna.storages.RDBStorage(f"sqlite:///{db}", engine_kwargs={"connect_args": {"timeout": 60}})
    return optuna.create_study(study_name=spec.name, storage=storage, load_if_exists=True, direction=OBJECTIVES[spec.objective],
                               sampler=optuna.samplers.TPESampler(seed=seed, n_startup_trials=8),
                               pruner=optuna.pruners.MedianPruner(n_startup_trials=5, n_warmup_steps=REPORT_EVERY))


def _worker(spec: TuneSpec, db: Path, n: int, seed: int) -> None:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = _study(spec, db, seed)
    study.optimize(_objective(spec), n_trials=n)


@dataclass
class StudyOutcome:
    best_params: dict
    best_value: float
    table: dict
    text: str
    out_dir: Path


def run_study(spec: TuneSpec, out_dir: Path, *, workers: int = 1, quiet: bool = False) -> StudyOutcome:
    """Optimise (``workers`` processes on one SQLite study), then set the best against
    the ``compare`` settings on the tuning problems and on the holdout."""
    try:
        import optuna
    except ImportError:
        raise ConfigError("gaplan-tune: Optuna is not installed; pip install -e \".[tune]\" (or pip install optuna)") from None
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    db = out_dir / "study.db"
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = _study(spec, db, spec.sampler_seed)  # made here first: the workers then only load it
    left = spec.n_trials - sum(t.state.is_finished() for t in study.trials)
    t0 = time.perf_counter()
    if left > 0:
        shares = [left // workers + (i < left % workers) for i in range(workers)]
        if workers == 1:
            _worker(spec, db, left, spec.sampler_seed)
        else:
            ctx = mp.get_context("spawn")
            procs = [ctx.Process(target=_worker, args=(spec, db, n, spec.sampler_seed + i)) for i, n in enumerate(shares) if n]
            for pr in procs:
                pr.start()
            for pr in procs:
                pr.join()
    study = _study(spec, db, spec.sampler_seed)
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    if not done:
        raise ConfigError(f"{spec.path}: no Optuna trial completed; see {db}")
    best = study.best_trial
    best_ovs = tuple(assignment(k, v) for k, v in best.params.items())
    settings = [("best", best_ovs)] + [(c.name, c.overrides) for c in spec.compare]
    table = {"tuned": compare(spec.problems, settings, spec.objective, workers)}
    if spec.holdout is not None:
        table["holdout"] = compare(spec.holdout, settings, spec.objective, workers)
    pruned = sum(t.state == optuna.trial.TrialState.PRUNED for t in study.trials)
    lines = [f"study {spec.name}: {len(done)} complete, {pruned} pruned, in {time.perf_counter() - t0:.0f} s; "
             f"objective {spec.objective} ({OBJECTIVES[spec.objective]})", f"best: {best.params} -> {best.value:.4f}"]
    for part, rows in table.items():
        for label, r in rows.items():
            lines.append(f"  {part:8s} {label:28s} median ratio {r['median_ratio']:.4f}, traversal ratio {r['median_traversal_ratio']:.4f}, "
                         f"success {r['success_rate']:.3f} over {r['problems']} plans, median plan {r['median_plan_s']:.2f} s")
    result = {"study": spec.name, "objective": spec.objective, "best_params": best.params, "best_value": best.value,
              "complete": len(done), "pruned": pruned, "table": table,
              "trials": [{"number": t.number, "state": t.state.name, "value": t.value, "params": t.params, **t.user_attrs}
                         for t in study.trials]}
    (out_dir / "tune.json").write_text(json.dumps(result, indent=1) + "\n")
    return StudyOutcome(best.params, best.value, table, "\n".join(lines), out_dir)
