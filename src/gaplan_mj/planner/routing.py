"""Shortest routes on a lattice over the free C-space, and string pulling.

Used to seed the GA with free-space routes (variable-size individuals, report §6.1),
and as the 8-connected A*/Dijkstra baseline. `scipy.sparse.csgraph.dijkstra` does the
search in C; the lattice is built with array shifts, no Python loop over cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ..grid.cspace import EPS_M, CSpace

_NEIGHBOURS = ((0, 1), (1, 0), (1, 1), (1, -1))


@dataclass
class Lattice:
    """Free lattice nodes at ``spacing_m`` with 8-connected edges (no corner cutting).

    Attributes:
        xy_m: ``(N, 2)`` node positions [m].
        ids: ``(ny, nx)`` node id per lattice point, -1 where blocked.
        graph: ``(N, N)`` CSR edge lengths [m].
    """

    xy_m: np.ndarray
    ids: np.ndarray
    graph: object
    origin_m: np.ndarray
    spacing_m: float

    def nearest_free(self, xy_m: np.ndarray, cs: CSpace, clearance_m: float, max_ring: int = 3) -> int | None:
        """Id of the nearest node reachable from ``xy_m`` by a straight free segment."""
        q = (np.asarray(xy_m) - self.origin_m) / self.spacing_m
        i0, j0 = int(round(q[1])), int(round(q[0]))
        ny, nx = self.ids.shape
        for ring in range(max_ring + 1):
            ii, jj = np.mgrid[i0 - ring : i0 + ring + 1, j0 - ring : j0 + ring + 1]
            ii, jj = ii.ravel(), jj.ravel()
            ok = (ii >= 0) & (ii < ny) & (jj >= 0) & (jj < nx)
            ii, jj = ii[ok], jj[ok]
            cand = self.ids[ii, jj]
            cand = cand[cand >= 0]
            if cand.size == 0:
                continue
            d = np.linalg.norm(self.xy_m[cand] - xy_m, axis=1)
            for c in cand[np.argsort(d)]:
                if segment_free(cs, np.asarray(xy_m), self.xy_m[c], clearance_m):
                    return int(c)
        return None


def segment_free(cs: CSpace, a, b, clearance_m: float, step_m: float | None = None) -> bool:
    step = step_m or 0.5 * min(cs.resolution_m, cs.radius_m)
    n = max(2, int(np.ceil(np.linalg.norm(np.asarray(b) - a) / step)) + 1)
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * (np.asarray(b) - a)
    return bool(cs.clear_of(pts, clearance_m).all())


def _lattice_extent(cs: CSpace, spacing_m: float) -> tuple[np.ndarray, int, int]:
    """The whole lattice at ``spacing_m``: its first node [m] and its ``nx``, ``ny``."""
    g = cs.grid
    lo = np.asarray(g.origin_xy_m) + 0.5 * spacing_m
    nx = max(1, int(np.floor(g.size_m[0] / spacing_m)))
    ny = max(1, int(np.floor(g.size_m[1] / spacing_m)))
    return lo, nx, ny


def _lattice_geometry(cs: CSpace, spacing_m: float, box: tuple[int, int, int, int] | None = None):
    """Node positions of a lattice over the map, or over the index window ``box`` =
    ``(i0, i1, j0, j1)`` (rows, columns, half-open) of it, and (dense C-space only) the
    clearance at every node and every edge midpoint, so that lattices at several
    clearances share one set of queries. Cached on the C-space per spacing; a window
    inside a cached one is sliced from it (and windows inside a new one are dropped)."""
    lo, nx, ny = _lattice_extent(cs, spacing_m)
    i0, i1, j0, j1 = box if box is not None else (0, ny, 0, nx)
    cache = cs.__dict__.setdefault("_lattice_cache", {}).setdefault(round(spacing_m, 9), [])
    for (c0, c1, d0, d1), (xy, clr, mids) in cache:
        if c0 <= i0 and i1 <= c1 and d0 <= j0 and j1 <= d1:
            w = d1 - d0
            rows, cols = slice(i0 - c0, i1 - c0), slice(j0 - d0, j1 - d0)
            xy = xy.reshape(c1 - c0, w, 2)[rows, cols].reshape(-1, 2)
            if clr is not None:
                clr, mids = clr[rows, cols], {k: m[rows, cols] for k, m in mids.items()}
            return lo + np.array([j0, i0]) * spacing_m, j1 - j0, i1 - i0, xy, clr, mids
    h, w = i1 - i0, j1 - j0
    jj, ii = np.meshgrid(np.arange(j0, j1), np.arange(i0, i1))
    xy = lo + np.column_stack([jj.ravel(), ii.ravel()]) * spacing_m
    clr = mids = None
    if cs.representation == "dense":
        clr = cs.clearance(xy).reshape(h, w)
        # the edge from node (i, j) towards (i + dy, j + dx) has its midpoint half a step
        # along; indexed by its source node, like the masks in `build_lattice`
        mids = {(dy, dx): cs.clearance(xy + 0.5 * spacing_m * np.array([dx, dy])).reshape(h, w) for dy, dx in _NEIGHBOURS}
    cache[:] = [e for e in cache if not (i0 <= e[0][0] and e[0][1] <= i1 and j0 <= e[0][2] and e[0][3] <= j1)]
    cache.append(((i0, i1, j0, j1), (xy, clr, mids)))
    return lo + np.array([j0, i0]) * spacing_m, w, h, xy, clr, mids


@dataclass(frozen=True)
class Window:
    """The lattice nodes that a path from ``a`` to ``b`` no longer than some length can
    use: those of the ellipse ``|x - a| + |x - b| <=`` that length. ``box`` is the ellipse's
    bounding window ``(i0, i1, j0, j1)`` in lattice indices, ``inside`` ``(i1 - i0,
    j1 - j0)`` bool its nodes in the ellipse."""

    box: tuple[int, int, int, int]
    inside: np.ndarray


def ellipse_window(cs: CSpace, spacing_m: float, a_xy_m, b_xy_m, sum_m: float) -> Window | None:
    """The `Window` of paths from ``a_xy_m`` to ``b_xy_m`` of at most ``sum_m`` [m], or
    None where the ellipse's box leaves out less than a quarter of the map's lattice
    (the whole lattice then costs about as much)."""
    a, b = np.asarray(a_xy_m, float), np.asarray(b_xy_m, float)
    lo, nx, ny = _lattice_extent(cs, spacing_m)
    c, half = 0.5 * (a + b), 0.5 * float(np.linalg.norm(b - a))
    big = 0.5 * sum_m
    small = math.sqrt(max(big * big - half * half, 0.0))
    phi = math.atan2(b[1] - a[1], b[0] - a[0]) if half > 0 else 0.0
    ex = math.hypot(big * math.cos(phi), small * math.sin(phi))
    ey = math.hypot(big * math.sin(phi), small * math.cos(phi))
    j0, j1 = (int(v) for v in np.clip([np.floor((c[0] - ex - lo[0]) / spacing_m), np.ceil((c[0] + ex - lo[0]) / spacing_m) + 1], 0, nx))
    i0, i1 = (int(v) for v in np.clip([np.floor((c[1] - ey - lo[1]) / spacing_m), np.ceil((c[1] + ey - lo[1]) / spacing_m) + 1], 0, ny))
    if (i1 - i0) * (j1 - j0) > 0.75 * nx * ny or i1 <= i0 or j1 <= j0:
        return None
    jj, ii = np.meshgrid(np.arange(j0, j1), np.arange(i0, i1))
    x, y = lo[0] + jj * spacing_m, lo[1] + ii * spacing_m
    inside = np.hypot(x - a[0], y - a[1]) + np.hypot(x - b[0], y - b[1]) <= sum_m
    return Window((i0, i1, j0, j1), inside)


def build_lattice(cs: CSpace, spacing_m: float, clearance_m: float, window: Window | None = None) -> Lattice:
    """Nodes where ``clearance >= clearance_m``; an edge also needs its midpoint free and,
    on a diagonal, both side nodes (no corner cutting). With a ``window``, only its
    nodes: their ids keep the whole lattice's order."""
    lo, nx, ny, xy, clr, mids = _lattice_geometry(cs, spacing_m, None if window is None else window.box)
    if clr is not None:
        free = clr >= clearance_m - EPS_M
    else:
        free = cs.clear_of(xy, clearance_m).reshape(ny, nx)
    if window is not None:
        free = free & window.inside
    # int32 ids: the edge lists of a 4000² map's lattice are half the size (scipy keeps
    # int32 indices in the graph either way)
    ids = -np.ones((ny, nx), np.int32 if nx * ny < 2**31 else np.int64)
    ids[free] = np.arange(int(free.sum()))
    pad = np.pad(ids, 1, constant_values=-1)
    node_xy = xy[free.ravel()]
    rows, cols, w = [], [], []
    for dy, dx in _NEIGHBOURS:
        a = pad[1:-1, 1:-1]
        b = pad[1 + dy : ny + 1 + dy, 1 + dx : nx + 1 + dx]
        m = (a >= 0) & (b >= 0)
        if dx and dy:  # no corner cutting: both side nodes must be free too
            m &= (pad[1 + dy : ny + 1 + dy, 1:-1] >= 0) & (pad[1:-1, 1 + dx : nx + 1 + dx] >= 0)
        if mids is not None:
            m &= mids[(dy, dx)] >= clearance_m - EPS_M
        ra, rb = a[m], b[m]
        if mids is None and ra.size:
            ok = cs.clear_of(0.5 * (node_xy[ra] + node_xy[rb]), clearance_m)
            ra, rb = ra[ok], rb[ok]
        rows.append(ra)
        cols.append(rb)
        w.append(np.full(ra.size, spacing_m * np.hypot(dx, dy)))
    n = node_xy.shape[0]
    graph = coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    return Lattice(node_xy, ids, graph, lo, spacing_m)


def shortest_from(lat: Lattice, sources: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Distances ``(len(sources), N)`` [m] and predecessors from each source."""
    d, p = dijkstra(lat.graph, directed=False, indices=sources, return_predecessors=True)
    return np.atleast_2d(d), np.atleast_2d(p)


def walk(pred: np.ndarray, source: int, target: int) -> list[int]:
    """Node ids from ``source`` to ``target`` along a predecessor array."""
    out = [target]
    while out[-1] != source:
        nxt = int(pred[out[-1]])
        if nxt < 0:
            return []
        out.append(nxt)
    return out[::-1]


def string_pull(cs: CSpace, pts: np.ndarray, clearance_m: float, window: int = 48) -> np.ndarray:
    """Greedy shortcutting: from each kept vertex jump to the farthest of the next
    ``window`` vertices in straight free sight (a longer straight run just keeps a
    collinear vertex). All candidate segments of one vertex are checked in one query."""
    step = 0.5 * min(cs.resolution_m, cs.radius_m)
    out = [pts[0]]
    i, n = 0, len(pts)
    while i < n - 1:
        js = np.arange(i + 1, min(n, i + 1 + window))
        seg = pts[js] - pts[i]
        lens = np.linalg.norm(seg, axis=1)
        k = np.maximum(2, np.ceil(lens / step).astype(int) + 1)
        owner = np.repeat(np.arange(js.size), k)
        first = np.cumsum(k) - k
        u = (np.arange(owner.size) - first[owner]) / (k[owner] - 1)
        samples = pts[i] + u[:, None] * seg[owner]
        bad = cs.clearance(samples) < clearance_m - EPS_M
        blocked = np.zeros(js.size, bool)
        np.logical_or.at(blocked, owner, bad)
        visible = np.flatnonzero(~blocked)
        j = int(js[visible.max()]) if visible.size else i + 1
        out.append(pts[j])
        i = j
    return np.asarray(out)


def polyline_length(p: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def resample_polyline(p: np.ndarray, n: int, fractions: np.ndarray | None = None) -> np.ndarray:
    """``n`` points ``(n, 2)`` strictly inside the polyline at the given arc-length
    ``fractions`` ``(n,)`` in (0, 1) (default: evenly spaced)."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    if fractions is None:
        fractions = np.linspace(0.0, 1.0, n + 2)[1:-1]
    t = np.asarray(fractions) * s[-1]
    return np.column_stack([np.interp(t, s, p[:, 0]), np.interp(t, s, p[:, 1])])
