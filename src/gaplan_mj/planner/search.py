"""The planner: seed a population (random waypoints, lattice routes, the taut route),
run the GA on Eq. 2 (`gaplan_mj.planner.fitness`), validate the best at a finer
sampling, and return the path with its speed profile's figures (report §5.1, §6.1-6.2).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..config import PlannerConfig
from ..nav import profile as trajectory
from . import seeding
from .fitness import PathFitness
from .ga import GAConfig, run_ga
from .problem import PlanningProblem


@dataclass
class PlanResult:
    """What the planner returns (CONTRACT §3 ``plan``). Fitness values are in cells."""

    status: str  # planned | no_path | plan_failed
    feasible: bool
    message: str
    stop_reason: str
    waypoints_xy_m: np.ndarray  # (n, 2)
    path_xy_m: np.ndarray  # (M, 2) spline samples, start to goal
    fitness: float
    length_m: float
    min_clearance_m: float
    collisions: int
    generations: int
    evaluations: int
    time_s: float
    n_waypoints: int
    degree: int
    alpha_cells: float
    history: dict[str, np.ndarray] = field(default_factory=dict)
    #: genes of the whole population per recorded generation, for the recording
    population_genes: list[tuple[int, np.ndarray]] = field(default_factory=list)
    routes_xy_m: list[np.ndarray] = field(default_factory=list)
    tried: list[str] = field(default_factory=list)
    objective: str = "length"
    #: minimum traversal time of the path under the controller's limits [s]
    min_time_s: float = math.nan
    #: the path's tightest curvature [1/m], and where it bends tighter than 0.15 m
    max_curvature_per_m: float = math.nan
    tight_bends: list[dict] = field(default_factory=list)



def ga_config(cfg: PlannerConfig, h_m: float, time_budget_s: float | None) -> GAConfig:
    width = cfg.mutation_width_m if cfg.mutation_width_m is not None else cfg.mutation_width * h_m
    return GAConfig(
        population=cfg.population, crossover_rate=cfg.crossover_rate, mutation_rate=cfg.mutation_rate,
        selection=cfg.selection, tournament_size=cfg.tournament_size, crossover=cfg.crossover,
        blx_alpha=cfg.blx_alpha, sbx_eta=cfg.sbx_eta, mutation=cfg.mutation, mutation_width=width,
        mutation_decay=cfg.mutation_decay, nonuniform_b=cfg.nonuniform_b, elitism=cfg.elitism,
        max_generations=cfg.max_generations, min_generations=cfg.min_generations,
        stall_generations=cfg.stall_generations, tolerance=cfg.tolerance, time_budget_s=time_budget_s, block=2,
    )


def _validated_best(fit: PathFitness, X: np.ndarray, F: np.ndarray, x_best: np.ndarray, X0=None, F0=None):
    """The fittest individual whose spline is free at 4x the sampling density — checked
    both on the fitness's own sampling and on exactly the samples handed on. Candidates
    are tried best first, so usually one is checked (once per run, not a hot path);
    the initial population (``X0``, ``F0``) last, so that children grazing a wall
    between samples never leave the run worse than its seeds. Returns ``(genes, free,
    samples (M, 2) [m] at that density or None)``."""
    cand = [x_best[None], X[np.argsort(F)]]
    if X0 is not None:
        cand.append(X0[np.argsort(F0)])
    cand = np.vstack(cand)
    for x in cand:
        if fit.terms(x[None], density=4, details=False)["hits"][0] == 0:
            pts = fit.samples(x[None], density=4)[0]
            if fit.cs.clear_of(pts, fit.radius).all():
                return x, True, pts
    return cand[0], False, None


def plan(problem: PlanningProblem, cfg: PlannerConfig, rng: np.random.Generator, *, keep_population: bool = True, on_generation=None) -> PlanResult:
    """Plan a path. Never raises for an unsolvable problem: the status says what happened.

    ``no_path`` is decided by the reachability check before any search.
    """
    t0 = time.perf_counter()
    h = problem.grid.resolution_m
    tried: list[str] = []
    if not problem.cspace.connected(problem.start_xy_m, problem.goal_xy_m):
        return _empty(problem, cfg, "no_path", "start and goal lie in different components of the free configuration space", t0)
    deadline = None if cfg.time_budget_s is None else t0 + cfg.time_budget_s
    routes = seeding.find_routes(problem, rng) if cfg.init == "routes" else None
    n = seeding.waypoints_for(routes.corners, cfg) if routes is not None else cfg.waypoints
    taut = None
    if routes is not None and cfg.taut:
        taut = seeding.taut_seed(problem, routes, cfg, lambda k: PathFitness(problem, k, cfg))
        if taut is not None:
            n = taut[0].n
    pop_log: list[tuple[int, np.ndarray]] = []
    best = None
    evals_total = 0
    gens_total = 0
    hist_all: dict[str, list] = {}
    while True:
        # the taut individual belongs to its own genome size (not to a grown one)
        seeded = taut if taut is not None and taut[0].n == n else None
        fit = seeded[0] if seeded is not None else PathFitness(problem, n, cfg)
        X0, F0 = _initial_population(fit, routes, seeded, cfg, rng, tried)
        remaining = None if deadline is None else max(deadline - time.perf_counter(), 0.0)
        gcfg = ga_config(cfg, h, remaining)

        def _on_gen(g, X, F):
            if keep_population:
                pop_log.append((gens_total + g, X.copy()))
            if on_generation is not None:
                on_generation(gens_total + g, X, F)

        n_init = fit.n_evals  # evaluations spent on initialisation in this attempt
        res = run_ga(fit, X0, fit.xl, fit.xu, gcfg, rng, F0=F0, on_generation=_on_gen)
        for k, v in res.history.items():
            if k == "evaluations":
                v = v + evals_total + n_init
            elif k != "diversity":
                v = v * fit.report_scale
            hist_all.setdefault(k, []).extend(np.asarray(v, float).tolist())
        evals_total += fit.n_evals
        gens_total += res.generations
        x, ok, pts = _validated_best(fit, res.X, res.F, res.x_best, X0, F0)
        best = (fit, x, ok, res, pts)
        out_of_time = deadline is not None and time.perf_counter() >= deadline
        if ok or not cfg.grow_waypoints or n >= cfg.max_waypoints or out_of_time:
            break
        n = min(cfg.max_waypoints, 2 * n)
        if routes is None and cfg.init == "random":
            routes = seeding.find_routes(problem, rng)
            if routes is not None:
                n = max(n, seeding.waypoints_for(routes.corners, cfg))
    return _result(cfg, h, best, gens_total, evals_total, hist_all, pop_log, routes, tried, t0)


def _initial_population(fit: PathFitness, routes, seeded, cfg: PlannerConfig, rng: np.random.Generator,
                        tried: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """The first population ``(n_pop, 2n)`` and its fitness: the routes' share (the
    taut individual first), the rest random; or all random without routes."""
    n = fit.n
    if routes is None:
        X0, F0, _ = seeding.random_init(fit, cfg.population, cfg.init_budget, rng)
        tried.append(f"{n} waypoints, random feasible initialisation ({cfg.init_budget} evaluations budget)")
        return X0, F0
    n_routed = max(1, int(round(cfg.route_fraction * cfg.population)))
    first = [seeded[1]] if seeded is not None else []
    Xr = seeding.routes_init(fit, routes, n_routed, cfg.route_jitter_m, rng, first)
    budget = max(cfg.population - n_routed, 0) * 4
    X0, F0 = Xr, fit(Xr)
    if cfg.population - n_routed > 0:  # the rest random, already evaluated there
        Xq, Fq, _ = seeding.random_init(fit, cfg.population - n_routed, budget, rng)
        X0, F0 = np.vstack([Xr, Xq]), np.concatenate([F0, Fq])
    tried.append(f"{n} waypoints from {len(routes.polylines)} free-space routes (+{routes.inflation_m:.3f} m clearance)"
                 + (f" and the taut route ({seeded[2].length_m:.2f} m)" if seeded is not None else ""))
    return X0, F0


def _result(cfg: PlannerConfig, h: float, best, gens_total: int, evals_total: int, hist_all: dict, pop_log: list,
            routes, tried: list[str], t0: float) -> PlanResult:
    fit, x, ok, res, pts = best
    t = fit.terms(x[None], density=4)
    # hand on the samples at the validated 4x density: the chords the controller follows
    # then stray from the curve by (step/4)^2 kappa / 8, a fraction of a millimetre
    # (those validation sampled, if it found one: on a 4000² map a sampling is 0.3 s)
    pts = fit.samples(x[None], density=4)[0] if pts is None else pts
    prof = trajectory.profile(pts, fit.limits)
    status = "planned" if ok else "plan_failed"
    msg = "feasible path found" if ok else "no collision-free individual found; tried " + "; then ".join(tried)
    stop = res.stop_reason if ok else (res.stop_reason if res.stop_reason != "converged" else "converged_infeasible")
    return PlanResult(
        status=status, feasible=bool(ok), message=msg, stop_reason=stop,
        waypoints_xy_m=x.reshape(-1, 2), path_xy_m=pts,
        fitness=float(((t["length"] if fit.objective == "length" else t["time"])[0] + fit.alpha * t["hits"][0]) * fit.report_scale),
        length_m=float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()),
        min_clearance_m=float(t["min_clearance"][0]), collisions=int(t["hits"][0]),
        generations=gens_total, evaluations=evals_total, time_s=time.perf_counter() - t0,
        n_waypoints=fit.n, degree=fit.degree, alpha_cells=fit.alpha_m / h,
        history={k: np.asarray(v) for k, v in hist_all.items()}, population_genes=pop_log,
        routes_xy_m=list(routes.polylines) if routes is not None else [], tried=tried,
        objective=cfg.objective, min_time_s=prof.min_time_s, max_curvature_per_m=float(np.abs(prof.kappa).max()),
        tight_bends=trajectory.tight_bends(prof),
    )



def _empty(problem: PlanningProblem, cfg: PlannerConfig, status: str, msg: str, t0: float) -> PlanResult:
    z = np.zeros((0, 2))
    return PlanResult(
        status=status, feasible=False, message=msg, stop_reason=status, waypoints_xy_m=z, path_xy_m=z,
        fitness=math.inf, length_m=0.0, min_clearance_m=0.0, collisions=0, generations=0, evaluations=0,
        time_s=time.perf_counter() - t0, n_waypoints=0, degree=cfg.degree, alpha_cells=0.0, objective=cfg.objective,
    )
