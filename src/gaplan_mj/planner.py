"""The GA path planner with B-spline smoothing in the loop (report §5.1, §6.1-6.2).

A chromosome is ``2n`` reals: waypoints ``P1..Pn`` in world metres (start and goal are
not genes). The control polygon ``S, P1..Pn, G`` is decoded into a clamped B-spline and
the fitness of Eq. 2 is measured on its samples:

    F = PL + alpha * (samples in collision)

"Samples in collision" is measured as the report samples, at uniform intervals of
``max_step`` (half the smaller of cell size and robot radius): the spline's arc length
in collision over that interval, rounded up.

with ``alpha = (n + 1) * map diagonal``: no feasible spline can be longer than its
control polygon, whose ``n + 1`` segments each fit in the map, so every infeasible
individual ranks below every feasible one. Fitness is reported in cells, the report's
unit; inside, everything is metres.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from . import bspline, seeding, trajectory
from .config import PlannerConfig
from .cspace import EPS_M, THRESHOLD_TOLERANCE_M, CSpace
from .ga import GAConfig, run_ga
from .maps import OCCUPIED, OccupancyGrid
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


#: With ``objective: time`` the collision penalty is alpha / this speed [m/s]: every
#: collision-free path drives its length faster than 1 cm/s on average.
TIME_FLOOR_MPS = 0.01


class PathFitness:
    """Eq. 2 for a whole population at once; with ``objective: time``, the path length
    is replaced by its minimum traversal time [s] under the controller's limits
    (`trajectory.min_time_batch`, the ghost's forward-backward profile).

    Args:
        problem: The planning problem (C-space, start, goal).
        n_waypoints: Genes per individual are ``2 * n_waypoints``.
        cfg: Planner settings (degree and optional extra terms).
    """

    def __init__(self, problem: PlanningProblem, n_waypoints: int, cfg: PlannerConfig):
        self.cs = problem.cspace
        self.start = np.asarray(problem.start_xy_m, float)
        self.goal = np.asarray(problem.goal_xy_m, float)
        self.n = int(n_waypoints)
        self.degree = bspline.effective_degree(self.n + 2, cfg.degree)
        self.radius = problem.radius_m
        self.h = problem.grid.resolution_m
        self.max_step_m = 0.5 * min(self.h, self.radius)
        self.alpha_m = (self.n + 1) * problem.grid.diagonal_m
        self.clearance_weight = cfg.clearance_weight
        self.clearance_target = cfg.clearance_target_m
        self.curvature_weight = cfg.curvature_weight
        self.objective = cfg.objective
        self.limits = trajectory.limits_from(problem.scenario.controller)
        # time: every feasible path is faster than its length at TIME_FLOOR_MPS
        self.alpha = self.alpha_m if self.objective == "length" else self.alpha_m / TIME_FLOOR_MPS
        #: fitness [m] or [s] -> the reported unit: cells (the report's) or seconds
        self.report_scale = 1.0 / self.h if self.objective == "length" else 1.0
        lo = np.asarray(problem.grid.origin_xy_m, float)
        hi = lo + np.asarray(problem.grid.size_m)
        self.xl = np.tile(lo, self.n)
        self.xu = np.tile(hi, self.n)
        self.n_evals = 0
        self._lat = self.cs.lattice()
        self.refine = self._lat is not None and self.cs.dense_error_m > THRESHOLD_TOLERANCE_M

    def samples(self, genes: np.ndarray, density: int = 1) -> np.ndarray:
        """Spline samples ``(n_pop, M, 2)`` [m], consecutive samples <= max_step / density apart."""
        ctrl = bspline.control_polygon(self.start, self.goal, np.atleast_2d(genes))
        return bspline.sample_dense_enough(ctrl, self.degree, self.max_step_m / density)

    def terms(self, genes: np.ndarray, density: int = 1, details: bool = True) -> dict[str, np.ndarray]:
        """Per individual ``(n_pop,)``: length [m], samples in collision, minimum
        clearance [m] (with ``details``) and the fitness [m].

        Samples are spread over the knot spans in proportion to the bound on the
        parameter speed there (the derivative's control points), so every step is within
        the bound. Individuals of similar total need share one basis and one matrix
        product: a handful of groups per generation, no loop over individuals. With the
        dense C-space the control points are first mapped to lattice units — an affine
        map commutes with a B-spline, its basis rows summing to one — so clearance is a
        single gather, and no clipping is needed: the curve stays in the convex hull of
        control points that lie in the map. The samples are float32: lattice indices
        below 2**20 keep sub-millimetre precision, and memory traffic halves.
        """
        ctrl = bspline.control_polygon(self.start, self.goal, np.atleast_2d(genes))
        n_pop = ctrl.shape[0]
        if self._lat is not None:
            field, origin, unit, row = self._lat
            ctrl = (ctrl - origin) / unit
        else:
            unit = 1.0
        # time: curvature needs the curve itself, not chords of it (`trajectory.profile`'s 1 cm)
        step = self.max_step_m if self.objective == "length" else min(self.max_step_m, 0.01)
        limit = step / density / unit
        speeds = bspline.span_speeds(ctrl, self.degree)
        n_spans = speeds.shape[1]
        # Group individuals whose own sample needs are alike (sqrt(2) rungs), so that
        # nobody is sampled at a much wilder individual's density; a handful of groups.
        own = np.ceil(speeds / n_spans / limit).sum(axis=1) + 1
        rung = np.ceil(2.0 * np.log2(np.maximum(own, 1.0))).astype(np.int64)
        length = np.empty(n_pop)
        t_min = np.zeros(n_pop)
        coll_len = np.empty(n_pop)
        min_clr = np.full(n_pop, np.nan)
        penalty = np.zeros(n_pop)
        r_coll = np.float32(self.radius - EPS_M)
        extra = details or self.clearance_weight > 0 or self.curvature_weight > 0
        for r in np.unique(rung):
            idx = np.flatnonzero(rung == r)
            per_span = bspline.span_counts(speeds[idx].max(axis=0), limit)
            B, dB = bspline.span_basis32(ctrl.shape[1], self.degree, per_span)
            # GEMMs per group and coordinate: (M, n_ctrl) @ (n_ctrl, k)
            cx = ctrl[idx, :, 0].T.astype(np.float32)
            cy = ctrl[idx, :, 1].T.astype(np.float32)
            x, y = B @ cx, B @ cy
            seg = np.hypot(dB @ cx, dB @ cy)
            if self._lat is not None:
                flat = (y + np.float32(0.5)).astype(np.int32)
                flat *= np.int32(row)
                flat += (x + np.float32(0.5)).astype(np.int32)
                clr = field[flat]
                # readings within the field's error of the radius are made exact
                amb = np.abs(clr - r_coll) < np.float32(self.cs.dense_error_m)
                if self.refine and amb.any():
                    ii = np.nonzero(amb)
                    world = np.column_stack([x[ii], y[ii]]).astype(np.float64) * unit + origin
                    clr = clr.copy()
                    clr[ii] = self.cs._clearance_sparse(world).astype(np.float32)
            elif extra:
                clr = self.cs.clearance(np.column_stack([x.ravel(), y.ravel()])).reshape(x.shape).astype(np.float32)
            else:  # sparse, hot path: the band grid answers most samples without the tree
                hit = self.cs.collides(np.column_stack([x.ravel(), y.ravel()])).reshape(x.shape)
                clr = np.where(hit, np.float32(0.0), np.float32(np.inf))
            length[idx] = seg.sum(axis=0, dtype=np.float64) * unit
            if self.objective == "time":
                # curvature from differences of float32 samples would be noise: float64
                B64 = bspline.span_basis64(ctrl.shape[1], self.degree, per_span)
                c64 = ctrl[idx] * unit
                t_min[idx] = trajectory.min_time_batch(B64 @ c64[:, :, 0].T, B64 @ c64[:, :, 1].T, self.limits)
            # Eq. 2 counts points "at uniform intervals" in collision: that is the arc length
            # in collision over the sample interval, rounded up — >= 1 iff any sample collides,
            # and independent of how this evaluation happened to spread its samples.
            coll = (clr < r_coll).view(np.uint8)
            w = coll[1:] + coll[:-1]  # 0, 1 or 2 ends of each step in collision
            coll_len[idx] = 0.5 * np.einsum("ij,ij->j", w, seg, dtype=np.float64) * unit if w.any() else 0.0
            if extra:
                min_clr[idx] = clr.min(axis=0)
            if self.clearance_weight > 0:
                short = np.maximum(0.0, self.radius + self.clearance_target - clr[1:])
                penalty[idx] += self.clearance_weight * (short * seg * unit).sum(axis=0)
            if self.curvature_weight > 0:
                ang = np.arctan2(np.diff(y, axis=0), np.diff(x, axis=0))
                turn = np.abs(np.angle(np.exp(1j * np.diff(ang, axis=0))))
                penalty[idx] += self.curvature_weight * turn.sum(axis=0)
        hits = np.ceil(coll_len / self.max_step_m - 1e-9).astype(np.int64)
        cost = length if self.objective == "length" else t_min
        F = cost + self.alpha * hits + penalty
        return {"fitness": F, "length": length, "time": t_min, "hits": hits, "min_clearance": min_clr}

    def __call__(self, genes: np.ndarray) -> np.ndarray:
        self.n_evals += len(genes)
        return self.terms(genes, details=False)["fitness"]


def fitness_loop(fit: PathFitness, genes: np.ndarray) -> np.ndarray:
    """The same Eq. 2, computed the straightforward way: one individual at a time, each
    sampled uniformly with scipy's `BSpline` at its own speed bound. The reference that
    tests and ``scripts/bench_fitness.py`` hold the vectorised `PathFitness` against.
    Returns ``(n_pop, 3)``: fitness [m], length [m], samples in collision."""
    from scipy.interpolate import BSpline

    out = []
    for g in np.atleast_2d(genes):
        ctrl = np.vstack([fit.start, g.reshape(-1, 2), fit.goal])
        k = bspline.effective_degree(len(ctrl), fit.degree)
        spl = BSpline(bspline.clamped_knots(len(ctrl), k), ctrl, k)
        m = int(bspline.samples_needed(ctrl[None], k, fit.max_step_m)[0])
        pts = spl(np.linspace(0.0, 1.0, m + 1))
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        coll = (fit.cs.clearance(pts) < fit.radius - EPS_M).astype(float)
        hits = np.ceil((0.5 * (coll[1:] + coll[:-1]) * seg).sum() / fit.max_step_m - 1e-9)
        L = seg.sum()
        out.append((L + fit.alpha_m * hits, L, hits))
    return np.asarray(out)


# ---------------------------------------------------------------- the planner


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
    between samples never leave the run worse than its seeds."""
    cand = [x_best[None], X[np.argsort(F)]]
    if X0 is not None:
        cand.append(X0[np.argsort(F0)])
    cand = np.vstack(cand)
    for x in cand:
        if fit.terms(x[None], density=4, details=False)["hits"][0] == 0:
            pts = fit.samples(x[None], density=4)[0]
            if fit.cs.clear_of(pts, fit.radius).all():
                return x, True
    return cand[0], False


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
        if routes is not None:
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
        else:
            X0, F0, _ = seeding.random_init(fit, cfg.population, cfg.init_budget, rng)
            tried.append(f"{n} waypoints, random feasible initialisation ({cfg.init_budget} evaluations budget)")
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
        x, ok = _validated_best(fit, res.X, res.F, res.x_best, X0, F0)
        best = (fit, x, ok, res)
        out_of_time = deadline is not None and time.perf_counter() >= deadline
        if ok or not cfg.grow_waypoints or n >= cfg.max_waypoints or out_of_time:
            break
        n = min(cfg.max_waypoints, 2 * n)
        if routes is None and cfg.init == "random":
            routes = seeding.find_routes(problem, rng)
            if routes is not None:
                n = max(n, seeding.waypoints_for(routes.corners, cfg))
    fit, x, ok, res = best
    t = fit.terms(x[None], density=4)
    # hand on the samples at the validated 4x density: the chords the controller follows
    # then stray from the curve by (step/4)^2 kappa / 8, a fraction of a millimetre
    pts = fit.samples(x[None], density=4)[0]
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


#: A cell the sonars put something unmapped in must have had this many echoes.
SEEN_MIN_ECHOES = 5


def mark_seen(grid: OccupancyGrid, seen_xy_m: np.ndarray, min_echoes: int = SEEN_MIN_ECHOES) -> tuple[OccupancyGrid, int]:
    """The grid with the cells that at least ``min_echoes`` of the echoes
    ``seen_xy_m (N, 2)`` [m] fell in marked occupied, and how many were newly marked."""
    occ = grid.occupancy.copy()
    flat_occ = occ.reshape(-1)  # a view: occ is a fresh contiguous copy
    if len(seen_xy_m):
        c = grid.world_to_cell(np.asarray(seen_xy_m, float))
        inside = (c[:, 0] >= 0) & (c[:, 0] < grid.width) & (c[:, 1] >= 0) & (c[:, 1] < grid.height)
        flat = c[inside, 1] * grid.width + c[inside, 0]
        cells, n = np.unique(flat, return_counts=True)
        cells = cells[n >= min_echoes]
        new = cells[flat_occ[cells] != OCCUPIED]
        flat_occ[new] = OCCUPIED
        if len(new):
            return replace(grid, occupancy=occ), int(len(new))
    return grid, 0


def replanner(problem: PlanningProblem, cfg: PlannerConfig, rng: np.random.Generator, *, log: list | None = None):
    """A ``replan(pose, seen_xy_m=None) -> path (K, 2) | None`` for the simulation: the
    GA again, from where the robot believes it stopped, to the same goal, with the run's
    generator.

    ``seen_xy_m (N, 2)`` are sonar echoes [m] of things the map does not hold (what
    held the robot up); the cells enough of them fell in are marked occupied, the
    C-space is rebuilt, and what was learnt is kept for the replans after it, as a
    costmap's obstacle layer keeps what the sensors saw.

    A robot stopped beside a wall can be closer to it than the planning margin; it then
    plans from the nearest point of the free C-space within 0.15 m and backs onto it
    in a straight line (the robot's own disc is clear there, or it would be touching).
    ``log`` collects each replan's `PlanResult`.
    """
    state = {"problem": problem}

    def replan(pose, seen_xy_m=None):
        pb = state["problem"]
        if seen_xy_m is not None and len(seen_xy_m):
            grid, n_new = mark_seen(pb.grid, seen_xy_m)
            if n_new:
                cs = CSpace(grid, pb.radius_m, pb.cspace.representation, max_memory_mb=pb.scenario.map.max_memory_mb)
                pb = state["problem"] = replace(pb, grid=grid, cspace=cs)
                if not cs.is_free(pb.goal_xy_m[None])[0]:
                    return None  # what the sonars saw covers the goal
        cs = pb.cspace
        xy = np.asarray(pose[:2], float)
        lead = None
        if not cs.is_free(xy[None])[0]:
            a = np.linspace(0.0, 2.0 * math.pi, 48, endpoint=False)
            r = np.arange(1, 16) * 0.01
            cand = (xy[None, None, :] + r[:, None, None] * np.stack([np.cos(a), np.sin(a)], -1)[None]).reshape(-1, 2)
            free = cs.is_free(cand)
            if not free.any():
                return None
            lead, xy = xy, cand[int(np.argmax(free))]  # rings go outwards: the first free is the nearest
        pr = plan(replace(pb, start_xy_m=xy), cfg, rng, keep_population=False)
        if log is not None:
            log.append(pr)
        if not pr.feasible:
            return None
        path = pr.path_xy_m
        return path if lead is None else np.vstack([lead[None], path])

    return replan
