"""One run, end to end: scenario -> problem -> plan -> drive -> recording + pictures + summary.

Every outcome except bad input (a `ConfigError`, raised before anything is written)
ends with a summary JSON. Ctrl-C at any point closes the recording properly and
writes a summary with status ``interrupted``.
"""

from __future__ import annotations

import functools
import math
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from threadpoolctl import threadpool_limits

from .planner import bspline
from .config import Scenario
from .planner.fitness import PathFitness
from .planner.search import PlanResult, plan
from .planner.replan import replanner
from .planner.problem import PlanningProblem, Target, build_problem
from .nav.mission import Goal, Mission
from .output.summary import SCHEMA, leg_sim_section, place_section, plan_section, sim_section, write_json_atomic

EXIT = {"reached": 0, "planned": 0, "not_reached": 1, "collision": 1, "no_path": 3, "plan_failed": 4, "interrupted": 130}


@dataclass(frozen=True)
class RunOptions:
    rrd: Path | None
    summary: Path
    no_sim: bool = False
    spawn: bool = False
    export_mjcf: Path | None = None
    viewer: bool = False
    quiet: bool = False
    pictures: bool = True


@dataclass
class RunOutcome:
    status: str
    exit_code: int
    summary: dict
    plan: PlanResult | None = None
    sim: object | None = None
    problem: PlanningProblem | None = None
    files: list[Path] = field(default_factory=list)


def resolved_yaml(scn: Scenario) -> str:
    doc = scn.model_dump(mode="json", exclude={"base_dir", "source"})
    return yaml.safe_dump(doc, sort_keys=False)


def recording_label(scn: Scenario) -> str:
    """The recording's name in the viewer: what tells two runs of a scenario apart."""
    sensors = "ideal sensors" if scn.robot.sensors.ideal else "realistic sensors"
    return (f"{scn.name} · seed {scn.planner.seed} · {scn.planner.preset} {scn.planner.objective} · "
            f"{scn.controller.type} · {sensors}")


def _progress(total, desc, unit, quiet):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=quiet, leave=False, dynamic_ncols=True, mininterval=0.2)


def _sampler(problem: PlanningProblem, n_waypoints: int, degree: int):
    """Decode genes for display: ``(k, 2n)`` -> ``(k, POP_SAMPLES, 2)``."""
    from .output.recording import POP_SAMPLES

    def sample(X):
        ctrl = bspline.control_polygon(problem.start_xy_m, problem.goal_xy_m, X)
        return bspline.evaluate(ctrl, degree, POP_SAMPLES)

    return sample


def _population_sorted(problem: PlanningProblem, pr: PlanResult, cfg):
    """Per recorded generation, the population with its fittest member first."""
    if not pr.population_genes:
        return pr
    out = []
    cache: dict[int, PathFitness] = {}
    for g, X in pr.population_genes:
        n = X.shape[1] // 2
        fit = cache.setdefault(n, PathFitness(problem, n, cfg))
        order = np.argsort(fit.terms(X)["fitness"], kind="stable")
        out.append((g, X[order]))
    pr.population_genes = out
    return pr


def one_blas_thread(fn):
    """``fn`` with BLAS on one thread, as a sweep's workers have it: on more, the last
    bits differ and a long drive amplifies them (README "Reproducibility")."""
    @functools.wraps(fn)
    def pinned(*args, **kwargs):
        with threadpool_limits(limits=1, user_api="blas"):
            return fn(*args, **kwargs)
    return pinned


@one_blas_thread
def run(scn: Scenario, scenario_text: str, opts: RunOptions, problem: PlanningProblem | None = None) -> RunOutcome:
    t_start = time.perf_counter()
    problem = problem or build_problem(scn)
    grid = problem.grid
    seed = scn.planner.seed
    rng = np.random.default_rng(seed)
    rec = None
    if opts.rrd is not None or opts.spawn:
        from .output.recording import Recorder

        resolved = resolved_yaml(scn)
        rec = Recorder(opts.rrd, spawn=opts.spawn, grid=grid, name=scn.name, seed=seed, config_text=resolved, label=recording_label(scn),
                       drive=not opts.no_sim, focus_xy_m=problem.start_xy_m)
        rec.log_inputs(scenario_text, resolved, problem.start_xy_m, problem.goal_xy_m)
        rec.log_zones(problem.targets)
    summary = _summary_head(scn, problem, opts)
    pr = sim = None
    seen: list[tuple[int, float, float, np.ndarray]] = []
    files: list[Path] = []
    status = "interrupted"
    try:
        bar = _progress(scn.planner.max_generations, "GA", "gen", opts.quiet)
        last = [0]

        def on_gen(g, X, F):
            bar.update(max(0, g - last[0]))
            last[0] = g
            bar.set_postfix(best=f"{F.min() / grid.resolution_m:.1f}", refresh=False)
            # what Ctrl-C in the middle of planning leaves in the recording and summary
            row = (g, float(F.min()) / grid.resolution_m, float(np.mean(np.minimum(F, 1e9))) / grid.resolution_m,
                   X[int(np.argmin(F))].copy())
            seen.append(row)  # one append: a Ctrl-C cannot leave it half done

        try:
            pr = plan(problem, scn.planner, rng, keep_population=rec is not None or opts.pictures, on_generation=on_gen)
        finally:
            bar.close()
        summary["plan"] = plan_section(pr, problem.cspace.stats())
        status = pr.status
        if rec is not None:
            pr = _population_sorted(problem, pr, scn.planner)
            rec.log_plan(pr, _sampler(problem, pr.n_waypoints, pr.degree))
        if pr.feasible and opts.no_sim and rec is None and opts.export_mjcf is None:
            status = "planned"  # nothing below needs the MuJoCo scene: do not compile it
        elif pr.feasible:
            status, sim = _drive(scn, problem, pr, rng, opts, rec, summary, files)
            if status == "interrupted":
                raise KeyboardInterrupt
    except KeyboardInterrupt:
        status = "interrupted"
        if pr is None and seen:
            _interrupted_plan(summary, rec, problem, scn, seen)
    finally:
        _finish(summary, status, t_start, problem, pr, sim, rec, opts, scn, files)
    return RunOutcome(status, EXIT[status], summary, pr, sim, problem, files)


def _summary_head(scn: Scenario, problem: PlanningProblem, opts: RunOptions) -> dict:
    """The summary before planning: what was asked, on what map."""
    grid, seed = problem.grid, scn.planner.seed
    return {
        "schema": SCHEMA, "scenario": scn.name, "status": "interrupted", "seed": seed,
        "map": {"width": grid.width, "height": grid.height, "resolution": grid.resolution_m,
                "origin": [grid.origin_xy_m[0], grid.origin_xy_m[1]], "source": grid.source, **grid.counts(),
                **_features_summary(scn, grid), "cspace_cache": problem.cspace.cache_status},
        "start": place_section(_start_target(problem), grid),
        "goal": place_section(problem.targets[0], grid),
        **({"goals": [place_section(t, grid) for t in problem.targets]} if scn.goals is not None else {}),
        "robot": {"radius_m": problem.radius_m, "margin_m": scn.robot.margin},
        "planner": {"preset": scn.planner.preset},
        "controller": {"type": scn.controller.type, "pose_source": scn.controller.pose_source,
                       "heading_source": scn.controller.heading_source, "localisation": scn.controller.localisation},
        "plan": None, "sim": None,
        "rrd": str(opts.rrd) if opts.rrd is not None else None,
        "versions": _versions(),
    }


def _start_target(problem: PlanningProblem) -> Target:
    given = problem.scenario.start
    return Target(problem.start_xy_m, given if isinstance(given, str) else None, problem.start_heading_rad)


def _features_summary(scn: Scenario, grid) -> dict:
    """What the map holds beyond walls, as used: forbidden cells, places, boxes."""
    f = grid.features
    return {"forbidden_cells": int(grid.forbidden.sum()) if grid.forbidden is not None else 0,
            "forbidden_lines": int(len(f.forbidden_lines_m)) if scn.map.forbidden else 0,
            "forbidden_areas": int(len(f.forbidden_areas_m)) if scn.map.forbidden else 0,
            "places": f.names(), "sim_boxes": int(len(f.sim_boxes_m)) if scn.map.sim_boxes else 0}


def mission_of(problem: PlanningProblem, pr: PlanResult, planner) -> Mission:
    """The run's goals as a `Mission`: the first leg planned (``pr``), the later ones
    planned by ``planner.plan_leg`` (a `Replanner`) when the robot gets there."""
    s = problem.scenario.sim
    goals = [Goal(t.xy_m, t.heading_rad, t.describe()) for t in problem.targets]
    return Mission(goals, planner.plan_leg, s.goal_tolerance, math.radians(s.goal_heading_tolerance_deg), pr, pr.path_xy_m)


def _legs_section(problem: PlanningProblem, pr: PlanResult | None, sim) -> list[dict]:
    """Every goal of a mission: its plan and what the drive did (``not_attempted`` for
    the goals after the first failing leg)."""
    stats = problem.cspace.stats()
    legs = list(sim.legs) if sim is not None else []
    out = []
    for i, t in enumerate(problem.targets):
        if i < len(legs):
            leg = legs[i]
            out.append({"goal": t.describe(), "status": leg.status,
                        "plan": plan_section(leg.plan, stats) if leg.plan is not None else None, "sim": leg_sim_section(leg)})
        elif i == 0 and pr is not None:
            out.append({"goal": t.describe(), "status": pr.status if not pr.feasible else "planned",
                        "plan": plan_section(pr, stats), "sim": None})
        else:
            out.append({"goal": t.describe(), "status": "not_attempted", "plan": None, "sim": None})
    return out


def _drive(scn: Scenario, problem: PlanningProblem, pr: PlanResult, rng: np.random.Generator, opts: RunOptions, rec,
           summary: dict, files: list[Path]):
    """Compile the scene, export it if asked, and drive the plan (unless ``--no-sim``):
    ``(status, sim result or None)``; the summary's ``sim`` is filled in."""
    from .nav.profile import limits_from, profile
    from .sim import simulate, start_yaw, world_scene
    from .sim.scene import WALL_HEIGHT_M

    grid = problem.grid
    sim = None

    prof = profile(pr.path_xy_m, limits_from(scn.controller))
    yaw0 = start_yaw(scn, prof, problem.start_heading_rad)
    scene = world_scene(scn, grid, prof.xy_m[0], yaw0, viewer=opts.viewer, keep_clear_xy_m=[t.xy_m for t in problem.targets])
    if rec is not None:
        # the world's walls (shifted by a map error) and everything the map does not hold
        k = len(scene.walls_xyxy_m)
        rec.log_walls(scene.boxes_xyxy_m[:k], WALL_HEIGHT_M, unmapped_xyxy_m=scene.boxes_xyxy_m[k:])
    if opts.export_mjcf is not None:
        opts.export_mjcf.parent.mkdir(parents=True, exist_ok=True)
        opts.export_mjcf.write_text(scene.to_xml())
        files.append(opts.export_mjcf)
    if opts.no_sim:
        status = "planned"
    else:
        sbar = _progress(int(math.ceil(scn.sim.max_time)), "drive", "sim s", opts.quiet)
        try:
            replans: list[PlanResult] = []
            rp = replanner(problem, scn.planner, rng, log=replans)
            sim = simulate(scn, problem.cspace, pr.path_xy_m, problem.goal_xy_m, scene=scene, viewer=opts.viewer,
                           on_progress=lambda t: sbar.update(1), rng=rng, replan=rp,
                           mission=mission_of(problem, pr, rp), start_heading_rad=problem.start_heading_rad)
        finally:
            sbar.close()
        summary["sim"] = sim_section(sim)
        summary["sim"]["replan_plans"] = [
            {"status": q.status, "length_m": round(q.length_m, 4), "generations": q.generations,
             "evaluations": q.evaluations, "time_s": round(q.time_s, 4)} for q in replans]
        status = sim.status
        if rec is not None and sim.log is not None:
            from .sim import sonar_poses

            rec.log_sim(sim.log, sonar_poses(scene.model))
            rec.log_replans(sim.replans)
            if sim.walkers is not None:
                from .sim.walkers import WALKER_HEIGHT_M

                w = sim.walkers
                rec.log_walkers(w["t_s"], w["xy_m"], w["radii_m"], WALKER_HEIGHT_M)
            if len(sim.legs) > 1:
                rec.log_legs([(leg.path[0], leg.path[1], str(leg.goal.label)) for leg in sim.legs if leg.path is not None])
    return status, sim


def _finish(summary: dict, status: str, t_start: float, problem: PlanningProblem, pr, sim, rec, opts: RunOptions,
            scn: Scenario, files: list[Path]) -> None:
    """Whatever happened: the status and timings into the summary, the recording closed,
    the pictures and the summary written."""
    summary["status"] = status
    if scn.goals is not None:
        summary["legs"] = _legs_section(problem, pr, sim)
    summary["wall_time_s"] = round(time.perf_counter() - t_start, 4)
    pre = problem.timing_s
    summary["timing"] = {
        "load_s": round(pre.get("load_s", 0.0), 4), "cspace_s": round(pre.get("cspace_s", 0.0), 4),
        "plan_s": round(pr.time_s, 4) if pr is not None else None,
        "sim_s": round(sim.wall_time_s, 4) if sim is not None else None,
        # from loading the map to this summary; the interpreter's start and imports come before
        "total_s": round(pre.get("load_s", 0.0) + pre.get("cspace_s", 0.0) + time.perf_counter() - t_start, 4),
    }
    if rec is not None:
        import json

        rec.log_summary(json.dumps(_reproducible(summary), indent=1))
        rec.close()
        files.append(opts.rrd) if opts.rrd is not None else None
    if opts.pictures and pr is not None and len(pr.path_xy_m):
        files += _pictures(opts.summary, scn, problem, pr, sim)
    write_json_atomic(opts.summary, summary)
    files.append(opts.summary)


def _interrupted_plan(summary: dict, rec, problem: PlanningProblem, scn: Scenario, seen: list) -> None:
    """Planning was interrupted: keep the generations seen so far (fitness in cells, not
    validated: the best of an unfinished run may still collide)."""
    gens = [r[0] for r in seen]
    best = [round(r[1], 4) for r in seen]
    mean = [round(r[2], 4) for r in seen]
    summary["plan"] = {
        "feasible": None, "interrupted": True, "generations": gens[-1], "best_fitness_so_far": best[-1],
        "history": {"generation": gens, "best": best, "mean": mean},
    }
    if rec is not None:
        x = seen[-1][3]
        best_xy = _sampler(problem, len(x) // 2, scn.planner.degree)(x[None])[0]
        rec.log_partial_plan(np.asarray(gens), np.asarray(best), np.asarray(mean), best_xy)


@one_blas_thread
def plan_and_drive(scn: Scenario, problem: PlanningProblem | None = None):
    """Plan and drive without recording or pictures, as the CLI does (same generator,
    same replanning): ``(problem, plan, sim result or None)``. For tests and benchmarks."""
    from .sim import simulate

    problem = problem or build_problem(scn)
    rng = np.random.default_rng(scn.planner.seed)
    pr = plan(problem, scn.planner, rng, keep_population=False)
    if not pr.feasible:
        return problem, pr, None
    rp = replanner(problem, scn.planner, rng)
    sim = simulate(scn, problem.cspace, pr.path_xy_m, problem.goal_xy_m, rng=rng, replan=rp, mission=mission_of(problem, pr, rp),
                   start_heading_rad=problem.start_heading_rad)
    return problem, pr, sim


WALL_CLOCK = {"wall_time_s", "time_s", "build_time_s", "realtime_factor", "timing", "cspace_cache"}


def without_keys(doc, keys) -> object:
    """``doc`` (nested dicts and lists) without the entries named in ``keys``, at any depth."""
    if isinstance(doc, list):
        return [without_keys(v, keys) for v in doc]
    if isinstance(doc, dict):
        return {k: without_keys(v, keys) for k, v in doc.items() if k not in keys}
    return doc


def _reproducible(summary: dict) -> dict:
    """The summary as stored in the recording: without wall-clock fields and output
    paths (so two runs of one seed give equal recordings), and without the long arrays
    the recording holds anyway."""
    return without_keys(summary, WALL_CLOCK | {"rrd", "path_world", "history"})


def _pictures(summary_path: Path, scn: Scenario, problem: PlanningProblem, pr: PlanResult, sim) -> list[Path]:
    from .output.plots import convergence_png, plan_png
    from .sim.faults import unmapped_boxes

    base = summary_path.with_suffix("")
    p1, p2 = Path(f"{base}_plan.png"), Path(f"{base}_convergence.png")
    p1.parent.mkdir(parents=True, exist_ok=True)  # beside the summary, written after them
    pop = None
    if pr.population_genes:
        _, X = pr.population_genes[-1]
        pop = _sampler(problem, X.shape[1] // 2, pr.degree)(X)
    driven = sim.log.true_pose[:, :2] if sim is not None and sim.log is not None else None
    title = f"{scn.name}: length {pr.length_m:.2f} m, fitness {pr.fitness:.1f} cells, {pr.generations} generations, {pr.evaluations} evaluations"
    if scn.goals is not None:
        title = f"{scn.name}: mission of {len(scn.goals)} goals; leg 1 {pr.length_m:.2f} m, {pr.generations} generations"
    legs = [leg.path[1] for leg in sim.legs[1:] if leg.path is not None] if sim is not None else []
    plan_png(p1, problem.grid, pr, problem.start_xy_m, problem.goal_xy_m, pop, driven, title,
             replans=sim.replans if sim is not None else (), unmapped_xyxy_m=unmapped_boxes(scn, problem.grid),
             legs=legs, targets=[t.xy_m for t in problem.targets])
    convergence_png(p2, pr.history, f"{scn.name} ({scn.planner.preset} preset, seed {scn.planner.seed})")
    return [p1, p2]


def _versions() -> dict:
    """Versions of what made the run, read from the installed packages' metadata: importing
    rerun and mujoco only to ask costs a plan-only run over a second."""
    from importlib.metadata import PackageNotFoundError, version

    from . import __version__

    out = {"gaplan_mj": __version__, "python": platform.python_version(), "numpy": np.__version__}
    for key, dist in (("mujoco", "mujoco"), ("rerun", "rerun-sdk")):
        try:
            out[key] = version(dist)
        except PackageNotFoundError:
            pass
    return out
