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

import numpy as np

from ..config import PlannerConfig
from ..grid.bounds import lattice_bounds
from ..grid.cspace import EPS_M, NEAR_BLOCK
from ..nav import profile as trajectory
from . import bspline
from .problem import PlanningProblem

#: With ``objective: time`` the collision penalty is alpha / this speed [m/s]: every
#: collision-free path drives its length faster than 1 cm/s on average.
TIME_FLOOR_MPS = 0.01
#: Samples of one group of individuals evaluated at once (each of a dozen float32
#: arrays then holds 4 MB).
GROUP_SAMPLES = 1 << 20


class PathFitness:
    """Eq. 2 for a whole population at once; with ``objective: time``, the path length
    is replaced by its minimum traversal time [s] under the controller's limits
    (`gaplan_mj.nav.profile.min_time_batch`, the ghost's forward-backward profile).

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
        self.refine = self._lat is not None and self.cs.refines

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
            # a group's samples by its individuals (B's rows by idx) are several arrays at
            # once: past GROUP_SAMPLES (random individuals of 400 control points on a 4000²
            # map, 400,000 samples each) they are taken a share of the group at a time,
            # the same values column for column
            share = max(1, GROUP_SAMPLES // B.shape[0])
            for part in (idx,) if len(idx) <= share else np.array_split(idx, -(-len(idx) // share)):
                out = self._group(ctrl[part], B, dB, per_span, unit, r_coll, extra)
                length[part], coll_len[part], t_min[part], min_clr[part] = out[:4]
                penalty[part] += out[4]
        hits = np.ceil(coll_len / self.max_step_m - 1e-9).astype(np.int64)
        cost = length if self.objective == "length" else t_min
        F = cost + self.alpha * hits + penalty
        return {"fitness": F, "length": length, "time": t_min, "hits": hits, "min_clearance": min_clr}

    def _group(self, ctrl: np.ndarray, B, dB, per_span: tuple[int, ...], unit: float, r_coll: np.float32,
               extra: bool) -> tuple[np.ndarray, ...]:
        """`terms` for individuals ``ctrl (k, n_ctrl, 2)`` (in lattice units with the
        dense C-space) sampled on one basis ``B``, ``dB`` (`bspline.span_basis32` of
        ``per_span``): ``(k,)`` length [m], arc length in collision [m], minimum time [s]
        (0 for ``length``), minimum clearance [m] (nan without ``extra``) and penalty."""
        k = ctrl.shape[0]
        # GEMMs per group and coordinate: (M, n_ctrl) @ (n_ctrl, k)
        cx = ctrl[:, :, 0].T.astype(np.float32)
        cy = ctrl[:, :, 1].T.astype(np.float32)
        x, y = B @ cx, B @ cy
        seg = np.hypot(dB @ cx, dB @ cy)
        clr = self._clearance(x, y, unit, r_coll, extra)
        length = seg.sum(axis=0, dtype=np.float64) * unit
        t_min, min_clr, penalty = np.zeros(k), np.full(k, np.nan), np.zeros(k)
        if self.objective == "time":
            # curvature from differences of float32 samples would be noise: float64
            B64 = bspline.span_basis64(ctrl.shape[1], self.degree, per_span)
            c64 = ctrl * unit
            t_min = trajectory.min_time_batch(B64 @ c64[:, :, 0].T, B64 @ c64[:, :, 1].T, self.limits)
        # Eq. 2 counts points "at uniform intervals" in collision: that is the arc length
        # in collision over the sample interval, rounded up — >= 1 iff any sample collides,
        # and independent of how this evaluation happened to spread its samples.
        coll = (clr < r_coll).view(np.uint8)
        w = coll[1:] + coll[:-1]  # 0, 1 or 2 ends of each step in collision
        coll_len = 0.5 * np.einsum("ij,ij->j", w, seg, dtype=np.float64) * unit if w.any() else np.zeros(k)
        if extra:
            min_clr = clr.min(axis=0)
        if self.clearance_weight > 0:
            short = np.maximum(0.0, self.radius + self.clearance_target - clr[1:])
            penalty += self.clearance_weight * (short * seg * unit).sum(axis=0)
        if self.curvature_weight > 0:
            ang = np.arctan2(np.diff(y, axis=0), np.diff(x, axis=0))
            turn = np.abs(np.angle(np.exp(1j * np.diff(ang, axis=0))))
            penalty += self.curvature_weight * turn.sum(axis=0)
        return length, coll_len, t_min, min_clr, penalty

    def _clearance(self, x: np.ndarray, y: np.ndarray, unit: float, r_coll: np.float32, extra: bool) -> np.ndarray:
        """Clearance [m] (float32) of samples ``x, y (M, k)``, in lattice units with the
        dense C-space (one gather), in metres with the sparse one; where only collisions
        matter (``extra`` false, sparse), 0 or inf."""
        if self._lat is not None:
            field, origin, _, row = self._lat
            flat = (y + np.float32(0.5)).astype(np.int32)
            flat *= np.int32(row)
            flat += (x + np.float32(0.5)).astype(np.int32)
            clr = field[flat]
            # readings within the field's error of the radius are made exact
            amb = np.abs(clr - r_coll) < np.float32(self.cs.dense_error_m)
            if self.refine and amb.any():
                # a block at a time: on a 4000² map a generation re-queries millions of
                # samples, and their metres and the tree's answers taken at once were the
                # plan's peak (a 290 MB transient)
                ii = np.flatnonzero(amb)
                clr = clr.ravel()  # a view of the gather's own array, not of the field
                xs, ys = x.ravel(), y.ravel()
                for a in range(0, len(ii), NEAR_BLOCK):
                    jj = ii[a : a + NEAR_BLOCK]
                    q = np.column_stack([xs[jj], ys[jj]]).astype(np.float64)
                    if not extra:
                        # only the collision test is read: where the four nodes around a
                        # sample settle it, it is settled (5-9x fewer tree queries)
                        lo, hi = lattice_bounds(field, row, q, unit)
                        free, hit = lo >= r_coll, hi < r_coll
                        clr[jj[free]] = np.maximum(clr[jj[free]], r_coll)
                        clr[jj[hit]] = 0.0
                        open_ = ~(free | hit)
                        jj, q = jj[open_], q[open_]
                    clr[jj] = self.cs.clearance_near(q * unit + origin).astype(np.float32)
                clr = clr.reshape(x.shape)
            return clr
        if extra:
            return self.cs.clearance(np.column_stack([x.ravel(), y.ravel()])).reshape(x.shape).astype(np.float32)
        # sparse, hot path: the band grid answers most samples without the tree
        hit = self.cs.collides(np.column_stack([x.ravel(), y.ravel()])).reshape(x.shape)
        return np.where(hit, np.float32(0.0), np.float32(np.inf))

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
        coll = (~fit.cs.clear_of(pts, fit.radius)).astype(float)  # exact near the radius, as `terms`
        hits = np.ceil((0.5 * (coll[1:] + coll[:-1]) * seg).sum() / fit.max_step_m - 1e-9)
        L = seg.sum()
        out.append((L + fit.alpha_m * hits, L, hits))
    return np.asarray(out)


# ---------------------------------------------------------------- the planner
