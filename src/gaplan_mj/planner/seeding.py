"""Where the GA's population starts (report §6.1): random feasible individuals, free-space
routes, and the taut route.

* `random_init` — the report's: random waypoints, kept while collision-free.
* `find_routes` — string-pulled lattice routes: the shortest, and detours through random
  via nodes, so that the population starts in several homotopy classes.
* `taut_route` — the shortest route's class made taut: the exact shortest path of the
  disc near it (`gaplan_mj.planner.tangent` in a corridor round the route): straight tangents
  and arcs of radius ``radius`` round the corners, so it is length-optimal in that class
  and has no corner tighter than the robot's own radius.
* `fit_controls` — a route encoded as control points by least squares, with the points
  spaced by turning (dense where the route bends, sparse on straights), so the B-spline
  follows arcs to a millimetre without hundreds of genes.

Functions take the fitness object (`gaplan_mj.planner.PathFitness`) for its genome
layout (``n``, ``degree``, bounds) and its vectorised evaluation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import bspline
from . import routing
from . import tangent
from ..nav import profile as trajectory
from .problem import PlanningProblem

#: Clearance [m] the taut route keeps beyond the radius, for the B-spline fit's error
#: (a fit that still grazes is refitted at the next).
TAUT_EXTRA_M = (0.004, 0.012)
#: Control points: one per this much turning [rad] on bends ...
FIT_TURN_RAD = math.radians(7.5)
#: ... and one per this much length [m] on straights.
FIT_STRAIGHT_M = 0.3
#: The whole tangent graph is searched when at most this many corners could matter ...
TAUT_FULL_CIRCLES = 150
#: ... and again, after the corridor's answer, where at most this many could beat it on
#: a map whose lattice settles most of the graph's samples (errs by at most this [m]).
TAUT_SECOND_CIRCLES = 500
TAUT_SECOND_MAX_ERROR_M = 0.01


def random_init(fit, n_pop: int, budget: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, int]:
    """The report's initialisation: random waypoints, keeping individuals with fitness
    below alpha (collision-free) until ``n_pop`` are found or ``budget`` evaluations are
    spent; the rest is filled with the least infeasible seen. Waypoints are drawn
    uniformly over the free C-space cells (a point anywhere in such a cell), not over
    the whole rectangle, where most would sit inside walls."""
    free_idx = np.flatnonzero(fit.cs.free_cells.ravel())
    g = fit.cs.grid
    keep_x, keep_f = [], []
    spent = 0
    pool_x, pool_f = [], []
    batch = max(4 * n_pop, 64)
    while spent < budget and sum(len(k) for k in keep_x) < n_pop:
        m = min(batch, budget - spent)
        cells = free_idx[rng.integers(0, free_idx.size, size=m * fit.n)]
        cxy = np.column_stack([cells % g.width, cells // g.width]) + rng.random((m * fit.n, 2)) - 0.5
        X = np.clip(g.cell_to_world(cxy).reshape(m, -1), fit.xl, fit.xu)
        F = fit(X)
        spent += m
        ok = F < fit.alpha
        keep_x.append(X[ok])
        keep_f.append(F[ok])
        order = np.argsort(F[~ok])[:n_pop]
        pool_x.append(X[~ok][order])
        pool_f.append(F[~ok][order])
    X = np.concatenate(keep_x)[:n_pop]
    F = np.concatenate(keep_f)[:n_pop]
    if len(X) < n_pop:
        px, pf = np.concatenate(pool_x), np.concatenate(pool_f)
        order = np.argsort(pf)[: n_pop - len(X)]
        X, F = np.concatenate([X, px[order]]), np.concatenate([F, pf[order]])
    return X, F, spent


@dataclass(frozen=True)
class Routes:
    """Taut free-space routes from start to goal (string-pulled lattice paths)."""

    polylines: list[np.ndarray]
    inflation_m: float
    corners: int
    #: the shortest lattice route at the plain radius, string-pulled ``(P, 2)`` [m]
    shortest: np.ndarray


#: The first window a lattice search looks in: paths up to this many times the straight
#: line from start to goal, plus `WINDOW_EXTRA_M` (an office's doors and corridors add
#: 10-40 %); a longer route widens it (`_lattice_paths`).
WINDOW_FACTOR = 1.5
WINDOW_EXTRA_M = 2.0


def _windowed_lattice(problem, sp, clr, limit_m):
    """Whether the window is the whole map, and the lattice at clearance ``clr`` over the
    nodes of paths up to ``limit_m`` long (the whole map for inf) with its start and
    goal nodes, and the distances and predecessors from the start; or None where it
    has no node for either."""
    cs = problem.cspace
    # the ring search for the start and goal nodes (`Lattice.nearest_free`, 3 rings)
    # reaches 3 sqrt(2) spacings from them: the ellipse leaves room for both
    pad = 2.0 * 4.5 * sp
    win = None if not math.isfinite(limit_m) else routing.ellipse_window(cs, sp, problem.start_xy_m, problem.goal_xy_m, limit_m + pad)
    lat = routing.build_lattice(cs, sp, clr, win)
    if lat.xy_m.shape[0] == 0:
        return win is None, None
    a = lat.nearest_free(problem.start_xy_m, cs, problem.radius_m)
    b = lat.nearest_free(problem.goal_xy_m, cs, problem.radius_m)
    if a is None or b is None:
        return win is None, None
    d, pred = routing.shortest_from(lat, [a])
    return win is None, (lat, a, b, d, pred)


def _lattice_paths(problem, sp, clr, rng, n_via, slack, limit_m=math.inf):
    """Node paths on one lattice: the shortest, and via-node detours. None if the
    lattice does not join start and goal.

    Only the nodes of paths up to ``limit_m`` long are searched, at first: every node of
    a path no longer than that lies in the ellipse whose foci are start and goal. The
    answer is exact once ``slack`` times the shortest route is within the window (the
    via nodes are those of routes up to that long); otherwise the window grows to it,
    or, where nothing joins them in it, doubles, up to the whole map."""
    while True:
        whole, found = _windowed_lattice(problem, sp, clr, limit_m)
        if found is not None:
            lat, a, b, d0, pred0 = found
            total = float(d0[0, b])
            if whole or slack * total <= limit_m:
                break
            if math.isfinite(total):
                limit_m = slack * total
                continue
        if whole:
            return None
        limit_m = 2.0 * limit_m
    if not np.isfinite(total):
        return None
    d1, pred1 = routing.shortest_from(lat, [b])
    paths = [routing.walk(pred0[0], a, b)]
    cand = np.flatnonzero(d0[0] + d1[0] <= slack * total)
    if cand.size and n_via:
        for v in rng.choice(cand, size=min(n_via, cand.size), replace=False):
            p1 = routing.walk(pred0[0], a, int(v))
            p2 = routing.walk(pred1[0], b, int(v))[::-1]
            if p1 and p2:
                paths.append(p1 + p2[1:])
    return lat, paths, total, clr


def find_routes(problem: PlanningProblem, rng: np.random.Generator, n_via: int = 5, slack: float = 1.3) -> Routes | None:
    """The shortest lattice route plus up to ``n_via`` routes through random via nodes
    whose detour is within ``slack`` of the shortest: different homotopy classes for
    the population to start from.

    Routes keep an extra clearance (half the radius, then a fifth) only where that
    costs under 3 % of length: the spline then starts with room to round corners,
    and a narrow passage on the shortest route is never traded for a long way round.
    Only the chosen lattice's routes are string-pulled.
    """
    r = problem.radius_m
    h = problem.grid.resolution_m
    # About half a radius between lattice nodes on fine maps; the cells themselves on coarse ones.
    spacing = h * max(1, int(np.floor(0.5 * r / h)))
    plain = None
    first = WINDOW_FACTOR * float(np.linalg.norm(problem.goal_xy_m - problem.start_xy_m)) + WINDOW_EXTRA_M
    for sp in dict.fromkeys([spacing, h]):
        plain = _lattice_paths(problem, sp, r, rng, n_via, slack, first)
        if plain is not None:
            spacing = sp
            break
    if plain is None:
        return None
    chosen, extra_m = plain, 0.0
    for extra in (0.5 * r, 0.2 * r):
        # a wider route is taken only if within 3 % of the plain one's length
        wide = _lattice_paths(problem, spacing, r + extra, rng, n_via, slack, slack * 1.03 * plain[2])
        if wide is not None and wide[2] <= 1.03 * plain[2]:
            chosen, extra_m = wide, extra
            break
    lat, paths, _, clr = chosen
    polys = []
    for p in paths:
        pts = np.vstack([problem.start_xy_m, lat.xy_m[p], problem.goal_xy_m])
        polys.append(routing.string_pull(problem.cspace, pts, clr))
    if extra_m > 0:  # keep the tight shortest route too: it may be the better class
        lat0, paths0, _, _ = plain
        pts = np.vstack([problem.start_xy_m, lat0.xy_m[paths0[0]], problem.goal_xy_m])
        polys.append(routing.string_pull(problem.cspace, pts, r))
    return Routes(polys, extra_m, max(len(polys[0]) - 2, 0), polys[-1] if extra_m > 0 else polys[0])


def taut_route(problem: PlanningProblem, routes: Routes, extra_m: float) -> tangent.ShortestPath | None:
    """The shortest path of a disc of ``radius + extra_m`` in (or near) the shortest
    route's class, or None.

    Where few convex corners lie in the ellipse that any path as short as the route
    must stay in (`TAUT_FULL_CIRCLES`), the whole tangent graph is searched: the
    global optimum, whatever class the lattice chose. Otherwise only the corners within
    ``radius + 0.15 m`` of the route are
    used: tens of circles, so 0.01-0.15 s where the whole map's graph takes up to
    seconds; then, on fine maps, the whole graph again where at most
    `TAUT_SECOND_CIRCLES` corners could beat that answer. ``extra_m`` is capped by the
    clearance of start and goal, which may sit nearer a wall than that.
    """
    cs, r = problem.cspace, problem.radius_m
    s, g = np.asarray(problem.start_xy_m, float), np.asarray(problem.goal_xy_m, float)
    cap = float(cs.clearance_exact(np.vstack([s, g])).min()) - r - 1e-5
    if cap < 0:
        return None
    rho = r + min(extra_m, cap)
    U = 1.03 * routing.polyline_length(routes.shortest) + 0.05
    C = tangent.convex_corners(cs)
    # every path that rounds corner k is at least this long [m]: the ellipse, for either bound
    via_m = np.linalg.norm(C - s, axis=1) + np.linalg.norm(C - g, axis=1) - 2 * rho
    if int((via_m <= U).sum()) <= TAUT_FULL_CIRCLES:
        sp = tangent.shortest_path(cs, s, g, radius_m=rho, upper_bound_m=U)
        return sp if math.isfinite(sp.length_m) else None
    # A corridor that left out a corner the route needs gives a longer way round, or
    # none: it widens while the answer is no shorter than its route. The widened route
    # is tried too: on cluttered maps the tight lattice route may be in the wrong class.
    best = None
    for poly in _distinct([routes.shortest, routes.polylines[0]]):
        for width in (0.15, 0.5, 1.5):
            sp = tangent.shortest_path(cs, s, g, radius_m=rho, corridor=(poly, width))
            if math.isfinite(sp.length_m) and (best is None or sp.length_m < best.length_m):
                best = sp
            if math.isfinite(sp.length_m) and sp.length_m <= routing.polyline_length(poly) + 0.02:
                break
    if best is None or not (cs.representation == "dense" and cs.dense_error_m <= TAUT_SECOND_MAX_ERROR_M):
        return best
    # The corridor keeps the lattice's class, which can be the wrong one: a gap its nodes
    # (0.1 m apart) miss, or a class its octile metric ranks second. Where few corners
    # lie in the ellipse of paths shorter than the answer, the whole graph decides: on
    # the SLAM maps 0.01-0.11 s, up to 2.1 % shorter; on the 0.5 m MovingAI maps, whose
    # 35 mm lattice leaves most samples to exact queries, 0.1-0.6 s for 0-0.4 %.
    U2 = best.length_m * (1.0 + 1e-6) + 1e-6
    if int((via_m <= U2).sum()) <= TAUT_SECOND_CIRCLES:
        sp = tangent.shortest_path(cs, s, g, radius_m=rho, upper_bound_m=U2)
        if sp.length_m < best.length_m:
            best = sp
    return best


def _distinct(polys: list[np.ndarray]) -> list[np.ndarray]:
    out: list[np.ndarray] = []
    for p in polys:
        if not any(q.shape == p.shape and np.allclose(q, p) for q in out):
            out.append(p)
    return out


def fit_anchors(xy_m: np.ndarray, n_min: int, n_max: int, density: float = 1.0) -> tuple[np.ndarray, np.ndarray, int]:
    """Arc length of the densely sampled route ``xy_m (M, 2)``, and where along it
    ``(N,)`` [m] the control points go: one per `FIT_TURN_RAD` of turning and one per
    `FIT_STRAIGHT_M` of length, with the turning spread over 0.1 m so the spacing
    changes gradually (``density`` times as many). ``N - 2`` interior points, clamped to
    ``[n_min, n_max]``."""
    seg = np.linalg.norm(np.diff(xy_m, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    head = np.arctan2(np.diff(xy_m[:, 1]), np.diff(xy_m[:, 0]))
    turn = np.abs(np.angle(np.exp(1j * np.diff(head))))  # at interior samples
    # turning per metre, on a 1 cm grid of arc length, spread over +-5 cm
    grid = np.arange(0.0, s[-1] + 0.01, 0.01)
    dens = np.zeros(grid.size)
    np.add.at(dens, np.minimum(np.searchsorted(grid, s[1:-1]), grid.size - 1), turn)
    k = np.ones(11) / 11.0
    dens = np.convolve(dens, k, mode="same") / FIT_TURN_RAD + 0.01 / FIT_STRAIGHT_M
    D = np.concatenate([[0.0], np.cumsum(dens)])[:-1]
    D *= 1.0 / max(D[-1], 1e-12)
    total = density * float(np.sum(dens))
    n_int = int(np.clip(math.ceil(total) - 1, n_min, n_max))
    frac = np.linspace(0.0, 1.0, n_int + 2)
    anchors = np.interp(frac, D, grid)
    anchors[0], anchors[-1] = 0.0, s[-1]
    return s, anchors, n_int


def fit_controls(xy_m: np.ndarray, anchors_m: np.ndarray, s_m: np.ndarray, degree: int) -> np.ndarray:
    """Interior control points ``(N - 2, 2)`` of the clamped uniform B-spline that fits
    the route ``xy_m (M, 2)`` (arc lengths ``s_m``) best in least squares, start and end
    fixed. Control point i is tied to the route at arc length ``anchors_m[i]``: a
    sample's parameter is interpolated between the anchors' Greville abscissae."""
    n_ctrl = len(anchors_m)
    k = bspline.effective_degree(n_ctrl, degree)
    t = bspline.clamped_knots(n_ctrl, k)
    u = np.clip(np.interp(s_m, anchors_m, bspline.greville(n_ctrl, k)), 0.0, 1.0)
    B = bspline.design_matrix_csr(u, t, k)
    rhs = xy_m - B[:, [0]].toarray() * xy_m[0] - B[:, [n_ctrl - 1]].toarray() * xy_m[-1]
    Bi = B[:, 1:-1]
    # the normal equations: B has degree + 1 values a row, so B^T B is banded and small
    # (n_ctrl^2) where a dense least squares costs samples x n_ctrl^2
    return np.linalg.solve((Bi.T @ Bi).toarray(), Bi.T @ rhs)


def taut_seed(problem: PlanningProblem, routes: Routes, cfg, make_fit):
    """The taut route as one individual: ``(fit, genes (2 * fit.n,), path)`` with
    ``fit = make_fit(n_waypoints)`` sized for it, or None when no fit of it is free.

    The route keeps `TAUT_EXTRA_M` beyond the radius, and the fit strays from its arcs
    by a millimetre or two, mostly where a straight meets an arc (a cubic cannot jump
    in curvature). A fit that still grazes is refitted with control points twice as
    dense, then the route is found again with the larger clearance.
    """
    for extra in TAUT_EXTRA_M:
        path = taut_route(problem, routes, extra)
        if path is None:
            return None
        xy = trajectory.resample(path.xy_m, 0.01)
        for density in (1.0, 2.0):
            s, anchors, n_int = fit_anchors(xy, cfg.waypoints, cfg.max_waypoints, density)
            fit = make_fit(n_int)
            x = np.clip(fit_controls(xy, anchors, s, fit.degree).ravel(), fit.xl, fit.xu)
            if fit.terms(x[None], density=4, details=False)["hits"][0] == 0:
                return fit, x, path
    return None


def polyline_to_controls(poly: np.ndarray, n: int, multiplicity: int, degree: int = 3) -> np.ndarray:
    """``n`` interior control points ``(n, 2)`` along the polyline ``poly`` (start and
    goal excluded), at the Greville abscissae so the parameter speed is even.

    With ``multiplicity`` > 1, the point nearest each corner is moved onto it and
    repeated ``multiplicity`` times: a B-spline of that degree then passes through the
    corner and is straight between corners, i.e. it *is* the (collision-free) route.
    Falls back to the plain layout when the corners do not fit in ``n``.
    """
    corners = poly[1:-1]
    m = len(corners)
    distinct = n - (multiplicity - 1) * m if multiplicity > 1 else n
    if multiplicity <= 1 or m == 0 or distinct < m:
        return routing.resample_polyline(poly, n, bspline.greville(n + 2, degree)[1:-1])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))])
    frac = bspline.greville(distinct + 2, degree)[1:-1]
    corner_frac = s[1:-1] / s[-1]
    # snap one point per corner, in order, to the closest unused fraction
    take = np.searchsorted(frac, corner_frac)
    # corner i may use slots i .. distinct - m + i, which keeps them unique and ordered
    take = np.clip(take, np.arange(m), distinct - m + np.arange(m))
    for i in range(1, m):
        take[i] = max(take[i], take[i - 1] + 1)
    frac = frac.copy()
    frac[take] = corner_frac
    pts = routing.resample_polyline(poly, distinct, np.sort(frac))
    reps = np.ones(distinct, int)
    reps[take] = multiplicity
    return np.repeat(pts, reps, axis=0)


def routes_init(fit, routes: Routes, n_routed: int, jitter_m: float, rng, first: list[np.ndarray] = ()) -> np.ndarray:
    """``n_routed`` individuals seeded from the routes, after the genes in ``first``
    (the taut route's, when there is one).

    Each route is encoded evenly (at the Greville abscissae, so the spline rounds its
    corners and samples cheaply) or, where that form collides, with each corner
    repeated ``degree`` times (the spline is then the collision-free route itself).
    So the shortest route never loses to a feasible detour merely because its smooth
    form grazed a corner. The rest of the seeds are jittered copies, cycling over routes.
    """
    even = [polyline_to_controls(p, fit.n, 0, fit.degree).ravel() for p in routes.polylines]
    pinned = [polyline_to_controls(p, fit.n, fit.degree, fit.degree).ravel() for p in routes.polylines]
    both = np.asarray(even + pinned)
    F = fit(both)
    k = len(even)
    feasible = F < fit.alpha
    bases = list(first) + [both[i] if feasible[i] or not feasible[i + k] else both[i + k] for i in range(k)]
    k = len(bases)
    out = bases[: min(n_routed, k)]
    i = 0
    while len(out) < n_routed:
        base = bases[i % k]
        out.append(np.clip(base + rng.normal(0.0, 1.0, base.shape) * jitter_m, fit.xl, fit.xu))
        i += 1
    return np.asarray(out)


def waypoints_for(corners: int, cfg) -> int:
    """Waypoints a route with ``corners`` turns needs: a repeated control point per
    degree at each turn, and one more per turn to round it."""
    return int(min(cfg.max_waypoints, max(cfg.waypoints, (cfg.degree + 1) * corners + 1)))


