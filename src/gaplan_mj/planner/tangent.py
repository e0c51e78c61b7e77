"""The exact shortest path of a disc among square cells: a tangent graph.

A disc of radius ``rho`` is free where its centre keeps ``rho`` from every blocked cell
square and from the map's outside. For the centre, each square grows by ``rho`` into a
rounded square: straight edges, and arcs of radius ``rho`` about the square's corners.
A shortest path among such obstacles is a taut string: straight segments tangent to
those arcs, joined by pieces of the arcs (never touching a straight edge except along
a tangent that runs on it). So the graph here has, as vertices, tangent points on the
circles of radius ``rho`` about the *convex* corners of the blocked region (a lattice
point with one blocked cell of four around it, or two diagonal ones) and, as edges,
the free common tangents between circles, the free tangents from start and goal, and
the free arcs between consecutive tangent points of a circle. Dijkstra on it gives the
length; the path is its chain of segments and arcs.

Error bound. Every test that could drop a truly free piece is made lenient, so the
result is never longer than the true shortest length (a lower bound): a tangent point
is kept if its exact clearance is within `EPS_M` of ``rho``; an arc if its samples
every ``ARC_STEP_M`` along it are within ``ARC_STEP_M / 2`` (the clearance is
1-Lipschitz); a segment if, after bisection down to ``SEG_STEP_M``, no sample lies
nearer than ``rho - EPS_M`` and every piece longer than that is certified free by its
ends' clearance. What the leniency can let through is a dip of at most about
``ARC_STEP_M / 2`` below ``rho`` along an arc and ``SEG_STEP_M**2 / (8 rho)`` between
segment samples: with the defaults, 2.5 mm and a few microns. Measured against
closed-form cases (``tests/test_tangent.py``) the length is exact to 1e-9 relative.

Cost. Candidate circles and tangents are pruned by an ellipse: with an upper bound
``U`` on the length (a string-pulled lattice route), a piece of path that cannot lie
on any start-goal path of length at most ``U`` is dropped. If the answer came out
above ``U`` the pruning could have cut the optimum, so the search is redone without it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from . import routing
from ..grid.cspace import CSpace
from .tangent_geometry import (  # noqa: F401 (the error bounds are stated with these)
    ARC_STEP_M, EPS_M, SEG_STEP_M, Clearance, arc_masks, bitangents, convex_corners, point_tangents, segments_free,
)
#: Pairs of circles looked at per chunk (memory: ~ 40 floats each).
PAIR_CHUNK = 400_000


@dataclass(frozen=True)
class ShortestPath:
    """The shortest free path of the disc.

    Attributes:
        length_m: Its length [m]; ``inf`` when start and goal are not joined.
        xy_m: ``(M, 2)`` the path, start to goal, arcs sampled every 1 cm [m].
        radius_m: The disc radius it was found for [m].
        circles: Convex-corner circles kept after pruning.
        edges: Graph edges searched.
        pruned: Whether the ellipse pruning was in force for the answer.
    """

    length_m: float
    xy_m: np.ndarray
    radius_m: float
    circles: int
    edges: int
    pruned: bool


def _route_bound(cs: CSpace, a: np.ndarray, b: np.ndarray, rho: float) -> float:
    """An upper bound [m] on the shortest length: a string-pulled lattice route at the
    full C-space radius (free at rho too), with slack for its lattice approximations."""
    h = cs.resolution_m
    sp = h * max(1, int(math.floor(0.5 * cs.radius_m / h)))
    for s in dict.fromkeys([sp, h]):
        lat = routing.build_lattice(cs, s, cs.radius_m)
        if lat.xy_m.shape[0] == 0:
            continue
        ia = lat.nearest_free(a, cs, cs.radius_m)
        ib = lat.nearest_free(b, cs, cs.radius_m)
        if ia is None or ib is None:
            continue
        d, pred = routing.shortest_from(lat, [ia])
        if not np.isfinite(d[0, ib]):
            continue
        pts = np.vstack([a, lat.xy_m[routing.walk(pred[0], ia, ib)], b])
        return 1.03 * routing.polyline_length(routing.string_pull(cs, pts, cs.radius_m)) + 0.05
    return math.inf


def shortest_path(cs: CSpace, start_xy_m, goal_xy_m, radius_m: float | None = None, upper_bound_m: float | None = None,
                  corridor: tuple[np.ndarray, float] | None = None) -> ShortestPath:
    """The shortest path of a disc of ``radius_m`` (default: the C-space's) from
    start to goal among the blocked cells of ``cs.grid``.

    Args:
        cs: The C-space (its grid, and its clearance queries).
        start_xy_m, goal_xy_m: ``(2,)`` [m]; both must be free for the disc.
        radius_m: Disc radius [m]; may be smaller than ``cs.radius_m`` (a reference
            for paths judged with a tolerance), not larger.
        upper_bound_m: A known path length [m] to prune with; found if not given.
        corridor: ``(polyline (P, 2) [m], width_m)``: only the circles whose centres lie
            within ``radius + width_m`` of the polyline are used. The answer is then the
            shortest path near that route (free, but no longer a lower bound); with a
            route found some other way, a fast way to make it taut.
    """
    rho = float(cs.radius_m if radius_m is None else radius_m)
    s = np.asarray(start_xy_m, float).reshape(2)
    g = np.asarray(goal_xy_m, float).reshape(2)
    clr = Clearance(cs)
    if clr.exact(np.vstack([s, g])).min() < rho - EPS_M:
        raise ValueError("start or goal is not free for the disc")
    if corridor is not None:
        route, width = np.asarray(corridor[0], float), float(corridor[1])
        U = routing.polyline_length(route) * (1 + 1e-6) + 1e-6 if upper_bound_m is None else float(upper_bound_m)
        return _search(cs, clr, s, g, rho, U, near=(route, rho + width))
    U = _route_bound(cs, s, g, rho) if upper_bound_m is None else float(upper_bound_m)
    res = _search(cs, clr, s, g, rho, U)
    if math.isfinite(U) and not res.length_m <= U * (1 + 1e-9):
        res = _search(cs, clr, s, g, rho, math.inf)
    return res


def distance_to_polyline(p: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """``(N,)`` distance [m] of points ``p (N, 2)`` to the polyline ``poly (P, 2)``."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    L2 = np.maximum((ab * ab).sum(axis=1), 1e-18)
    t = np.clip(((p[:, None, :] - a[None]) * ab[None]).sum(axis=2) / L2[None], 0.0, 1.0)
    q = a[None] + t[..., None] * ab[None]
    return np.sqrt(((p[:, None, :] - q) ** 2).sum(axis=2)).min(axis=1)


@dataclass
class _Graph:
    """The tangent graph being built. Node 0 is the start, 1 the goal, and node
    ``2 + k`` the ``k``-th tangent point: on circle ``circle[k]`` at ``xy[k]``, travelled
    with orientation ``orient[k]`` (+1 ccw, -1 cw). Directed edges carry lengths [m].

    Attributes:
        C: ``(K, 2)`` circle centres [m]; masks: ``(K, n_ang)`` free arc samples.
    """

    C: np.ndarray
    masks: np.ndarray
    n_ang: int
    rho: float
    clr: Clearance
    _circ: list = field(default_factory=list)
    _xy: list = field(default_factory=list)
    _orient: list = field(default_factory=list)
    _edges: list = field(default_factory=list)
    n_nodes: int = 2

    def add_points(self, circ: np.ndarray, xy: np.ndarray, orient: np.ndarray) -> np.ndarray:
        """New tangent-point nodes; returns their ids."""
        ids = self.n_nodes + np.arange(len(circ))
        self._circ.append(circ)
        self._xy.append(xy)
        self._orient.append(orient)
        self.n_nodes += len(circ)
        return ids

    def add_edges(self, src: np.ndarray, dst: np.ndarray, length_m: np.ndarray) -> None:
        self._edges.append((np.asarray(src, np.int64), np.asarray(dst, np.int64), np.asarray(length_m, float)))

    def points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All tangent points so far: circle ``(P,)``, position ``(P, 2)``, orientation ``(P,)``."""
        if not self._circ:
            return np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros(0)
        return np.concatenate(self._circ), np.concatenate(self._xy), np.concatenate(self._orient)

    def edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not self._edges:
            return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
        return tuple(np.concatenate(parts) for parts in zip(*self._edges))

    def on_free_arc(self, circ: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Whether each tangent point ``q (N, 2)`` lies on the free part of its circle."""
        ang = np.mod(np.arctan2(q[:, 1] - self.C[circ, 1], q[:, 0] - self.C[circ, 0]), 2 * math.pi)
        k = np.rint(ang / (2 * math.pi / self.n_ang)).astype(np.int64) % self.n_ang
        ok = self.masks[circ, k]
        # only where the arc's sample is free: about a quarter of a corner's circle is,
        # and the exact query is most of the graph's cost
        on = np.flatnonzero(ok)
        ok[on] = self.clr.exact(q[on]) >= self.rho - EPS_M
        return ok


def _end_tangents(G: _Graph, s: np.ndarray, g: np.ndarray, U: float) -> None:
    """Free tangents from the start to every circle, and from every circle to the goal."""
    K = len(G.C)
    for which, p in ((0, s), (1, g)):
        q, o, ex = point_tangents(p, G.C, G.rho)
        circ = np.repeat(np.arange(K), 2)
        q, o, ex = q.reshape(-1, 2), o.reshape(-1), np.repeat(ex, 2)
        other = g if which == 0 else s
        ex &= np.linalg.norm(q - p, axis=1) + np.linalg.norm(q - other, axis=1) <= U
        idx = np.flatnonzero(ex)
        idx = idx[G.on_free_arc(circ[idx], q[idx])]
        idx = idx[segments_free(G.clr, np.repeat(p[None], idx.size, 0), q[idx], G.rho)]
        L = np.linalg.norm(q[idx] - p, axis=1)
        if which == 0:  # start -> q, arriving with orientation o
            G.add_edges(np.zeros(idx.size, np.int64), G.add_points(circ[idx], q[idx], o[idx]), L)
        else:  # q -> goal, leaving: travel q -> g is the reverse of g -> q
            G.add_edges(G.add_points(circ[idx], q[idx], -o[idx]), np.ones(idx.size, np.int64), L)


def _circle_tangents(G: _Graph, s: np.ndarray, g: np.ndarray, U: float) -> None:
    """Free common tangents between circles, pair by pair in chunks."""
    C, rho = G.C, G.rho
    K = len(C)
    if K < 2:
        return
    iu, ju = np.triu_indices(K, k=1)
    ds = np.linalg.norm(C - s, axis=1)
    dg = np.linalg.norm(C - g, axis=1)
    for k0 in range(0, iu.size, PAIR_CHUNK):
        i, j = iu[k0 : k0 + PAIR_CHUNK], ju[k0 : k0 + PAIR_CHUNK]
        dij = np.linalg.norm(C[j] - C[i], axis=1)
        m = np.minimum(ds[i] + dg[j], ds[j] + dg[i]) + dij - 4 * rho <= U
        i, j = i[m], j[m]
        if not i.size:
            continue
        q1, q2, o1, o2, ex = bitangents(C[i], C[j], rho)
        ci, cj = np.repeat(i, 4), np.repeat(j, 4)
        q1, q2, o1, o2, ex = q1.reshape(-1, 2), q2.reshape(-1, 2), o1.reshape(-1), o2.reshape(-1), ex.reshape(-1)
        L = np.linalg.norm(q2 - q1, axis=1)
        ls1, lg1 = np.linalg.norm(q1 - s, axis=1), np.linalg.norm(q1 - g, axis=1)
        ls2, lg2 = np.linalg.norm(q2 - s, axis=1), np.linalg.norm(q2 - g, axis=1)
        ex &= np.minimum(ls1 + lg2, ls2 + lg1) + L <= U
        idx = np.flatnonzero(ex)
        if not idx.size:
            continue
        idx = idx[G.on_free_arc(ci[idx], q1[idx])]
        idx = idx[G.on_free_arc(cj[idx], q2[idx])]
        idx = idx[segments_free(G.clr, q1[idx], q2[idx], rho)]
        if not idx.size:
            continue
        # forward q1 -> q2: leave circle i with o1, arrive at j with o2; backward
        # q2 -> q1 flips both orientations. Four tangent-point nodes per segment.
        f1 = G.add_points(ci[idx], q1[idx], o1[idx])
        f2 = G.add_points(cj[idx], q2[idx], o2[idx])
        b2 = G.add_points(cj[idx], q2[idx], -o2[idx])
        b1 = G.add_points(ci[idx], q1[idx], -o1[idx])
        G.add_edges(f1, f2, L[idx])
        G.add_edges(b2, b1, L[idx])


def _arc_edges(G: _Graph) -> None:
    """On each circle and orientation, free arcs between consecutive tangent points."""
    pc, pxy, po = G.points()
    if not pc.size:
        return
    C, K, n_ang = G.C, len(G.C), G.n_ang
    ang = np.mod(np.arctan2(pxy[:, 1] - C[pc, 1], pxy[:, 0] - C[pc, 0]), 2 * math.pi)
    # blocked samples per circle, prefix-summed over two turns so an arc never wraps
    twice = np.concatenate([~G.masks, ~G.masks], axis=1)
    prefix = np.concatenate([np.zeros((K, 1), np.int64), np.cumsum(twice, axis=1)], axis=1)
    step = 2 * math.pi / n_ang
    for o in (1.0, -1.0):
        sel = np.flatnonzero(po == o)
        if sel.size < 2:  # no circle with two tangent points of this orientation
            continue
        order = sel[np.lexsort((ang[sel], pc[sel]))]
        circ = pc[order]
        first = np.r_[True, circ[1:] != circ[:-1]]
        last = np.r_[circ[1:] != circ[:-1], True]
        nxt = np.arange(order.size) + 1
        nxt[last] = np.flatnonzero(first)  # wrap round the circle
        a_i, b_i = order, order[nxt]
        two = a_i != b_i
        a_i, b_i = a_i[two], b_i[two]
        span = np.mod(ang[b_i] - ang[a_i], 2 * math.pi)
        # the samples strictly inside the arc a -> b (increasing angle) must be free
        ka = np.ceil(ang[a_i] / step - 1e-9).astype(np.int64)
        kb = np.minimum(np.floor((ang[a_i] + span) / step + 1e-9).astype(np.int64), 2 * n_ang - 1)
        cc = pc[a_i]
        nb = np.where(kb >= ka, prefix[cc, kb + 1] - prefix[cc, np.minimum(ka, kb + 1)], 0)
        free = nb == 0
        # ccw travels a -> b by increasing angle; cw the same arc b -> a
        src, dst = (a_i, b_i) if o > 0 else (b_i, a_i)
        G.add_edges(src[free] + 2, dst[free] + 2, G.rho * span[free])


def _search(cs: CSpace, clr: Clearance, s: np.ndarray, g: np.ndarray, rho: float, U: float, near=None) -> ShortestPath:
    pruned = math.isfinite(U)
    if float(np.linalg.norm(g - s)) <= U and segments_free(clr, s[None], g[None], rho)[0]:
        return ShortestPath(float(np.linalg.norm(g - s)), np.vstack([s, g]), rho, 0, 1, pruned)
    C = convex_corners(cs)
    if pruned:
        C = C[np.linalg.norm(C - s, axis=1) + np.linalg.norm(C - g, axis=1) - 2 * rho <= U]
    if near is not None and len(C):
        C = C[distance_to_polyline(C, near[0]) <= near[1]]
    masks, n_ang = arc_masks(clr, C, rho)
    keep = masks.any(axis=1)
    G = _Graph(C[keep], masks[keep], n_ang, rho, clr)
    K = len(G.C)
    _end_tangents(G, s, g, U)
    _circle_tangents(G, s, g, U)
    _arc_edges(G)
    A, B, W = G.edges()
    if not A.size:
        return ShortestPath(math.inf, np.zeros((0, 2)), rho, K, 0, pruned)
    # zero-length arcs (two tangents meeting at one point) must stay edges
    n = G.n_nodes
    M = coo_matrix((np.maximum(W, 1e-12), (A, B)), shape=(n, n)).tocsr()
    dist, pred = dijkstra(M, directed=True, indices=0, return_predecessors=True)
    L = float(dist[1])
    if not math.isfinite(L):
        return ShortestPath(math.inf, np.zeros((0, 2)), rho, K, int(A.size), pruned)
    chain = [1]
    while chain[-1] != 0:
        chain.append(int(pred[chain[-1]]))
    pc, pxy, po = G.points()
    return ShortestPath(L, _polyline(chain[::-1], pc, pxy, po, G.C, rho, s, g), rho, K, int(A.size), pruned)


def _polyline(chain, pc, pxy, po, C, rho, s, g) -> np.ndarray:
    """Points of the node chain: straight between circles, arcs sampled every 1 cm."""
    out = [s]
    for a, b in zip(chain[:-1], chain[1:]):
        if a >= 2 and b >= 2 and pc[a - 2] == pc[b - 2]:
            c = C[pc[a - 2]]
            t0 = math.atan2(pxy[a - 2, 1] - c[1], pxy[a - 2, 0] - c[0])
            t1 = math.atan2(pxy[b - 2, 1] - c[1], pxy[b - 2, 0] - c[0])
            arc = (t1 - t0) % (2 * math.pi) if po[a - 2] > 0 else -((t0 - t1) % (2 * math.pi))
            m = max(2, int(math.ceil(abs(arc) * rho / 0.01)) + 1)
            th = t0 + np.linspace(0.0, arc, m)
            out.extend(c + rho * np.column_stack([np.cos(th), np.sin(th)])[1:])
        else:
            out.append(s if b == 0 else g if b == 1 else pxy[b - 2])
    return np.asarray(out)
