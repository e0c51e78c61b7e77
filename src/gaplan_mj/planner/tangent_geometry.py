"""The tangent graph's geometry: the convex corners of the blocked region, circles of
radius rho at them, which of their arcs and which segments are free, and the
tangents from a point and between two circles. See `gaplan_mj.planner.tangent`."""

from __future__ import annotations

import math

import numpy as np

from ..grid.bounds import lattice_bounds
from ..grid.cspace import CSpace

#: A tangent point is on the free boundary if its exact clearance is within this of rho [m].
EPS_M = 1e-6
#: Arc samples every this [m] of arc; a sample within half of it of rho counts as free.
ARC_STEP_M = 0.005
#: Segments are bisected down to pieces this long [m].
SEG_STEP_M = 0.005


class Clearance:
    """Lower and upper bounds of the clearance at points: from the dense lattice where
    there is one, the exact query otherwise (and wherever asked for)."""

    def __init__(self, cs: CSpace):
        self.cs = cs
        self.lattice = cs.lattice()  # None: sparse

    def bounds(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)``, each ``(N,)`` [m], for points ``p (N, 2)`` [m]: the lattice's
        four nodes around each (`gaplan_mj.grid.bounds`); any valid bounds give the same
        graph, tighter ones with fewer exact queries."""
        if self.lattice is None:
            c = self.cs.clearance_exact(p)
            return c, c
        f, origin, node_m, row = self.lattice
        return lattice_bounds(f, row, (np.asarray(p, np.float64).reshape(-1, 2) - origin) * (1.0 / node_m), node_m)

    def exact(self, p: np.ndarray) -> np.ndarray:
        return self.cs.clearance_exact(p)


def convex_corners(cs: CSpace) -> np.ndarray:
    """World positions ``(K, 2)`` [m] of the convex corners of the blocked region
    (the map's outside included): lattice points with exactly one blocked cell among
    the four around them, or two diagonal ones."""
    b = np.pad(cs.blocked_padded, 1, constant_values=True).astype(np.int8)
    # index (i, j) here is the lattice point between cells b[i..i+1, j..j+1]: the
    # lower-left corner of cell (i, j) of blocked_padded
    ll, lr, ul, ur = b[:-1, :-1], b[:-1, 1:], b[1:, :-1], b[1:, 1:]
    n = ll + lr + ul + ur
    convex = (n == 1) | ((n == 2) & (ll == ur))
    ii, jj = np.nonzero(convex)
    return cs.origin_padded_m + np.column_stack([jj, ii]) * cs.resolution_m


def arc_masks(clr: Clearance, centres: np.ndarray, rho: float) -> tuple[np.ndarray, int]:
    """Free samples ``(K, n_ang)`` of each circle, at ``n_ang`` even angles."""
    n_ang = max(16, int(math.ceil(2.0 * math.pi * rho / ARC_STEP_M)))
    ang = np.arange(n_ang) * (2.0 * math.pi / n_ang)
    u = np.column_stack([np.cos(ang), np.sin(ang)])
    out = np.zeros((len(centres), n_ang), bool)
    step = max(1, 2_000_000 // n_ang)
    half = 0.5 * rho * (2.0 * math.pi / n_ang)
    for k in range(0, len(centres), step):
        pts = (centres[k : k + step, None, :] + rho * u[None]).reshape(-1, 2)
        lo, hi = clr.bounds(pts)
        ok = lo >= rho - half
        amb = ~ok & (hi >= rho - half)
        if amb.any():
            ok[amb] = clr.exact(pts[amb]) >= rho - half
        out[k : k + step] = ok.reshape(-1, n_ang)
    return out, n_ang


def segments_free(clr: Clearance, a: np.ndarray, b: np.ndarray, rho: float) -> np.ndarray:
    """``(N,)`` bool: the segments ``a[i] -> b[i]`` (``(N, 2)`` [m]) keep clearance
    ``rho`` (leniently, see the module's error bound). Bisection: a piece is certified
    when its ends' clearance exceeds rho by half its length, refuted by a sample nearer
    than rho, and otherwise split, down to `SEG_STEP_M`."""
    n = len(a)
    ok = np.ones(n, bool)
    if n == 0:
        return ok
    d = b - a
    L = np.linalg.norm(d, axis=1)
    # coarse samples first: one nearer than rho refutes a segment at once
    ends_lo, ends_hi = clr.bounds(np.vstack([a, b]))
    lo_a, lo_b = ends_lo[:n], ends_lo[n:]
    bad = np.minimum(ends_hi[:n], ends_hi[n:]) < rho - EPS_M
    ok[bad] = False
    seg = np.flatnonzero(ok)
    t0 = np.zeros(seg.size)
    t1 = np.ones(seg.size)
    c0, c1 = lo_a[seg], lo_b[seg]
    while seg.size:
        ell = L[seg] * (t1 - t0)
        done = np.minimum(c0, c1) >= rho + 0.5 * ell
        short = ell <= SEG_STEP_M
        if short.any():  # at the finest step the ends decide, exactly
            s = np.flatnonzero(short & ~done)
            if s.size:
                pa = a[seg[s]] + t0[s, None] * d[seg[s]]
                pb = a[seg[s]] + t1[s, None] * d[seg[s]]
                e = clr.exact(np.vstack([pa, pb]))
                fail = np.minimum(e[: s.size], e[s.size :]) < rho - EPS_M
                ok[seg[s[fail]]] = False
        keep = ~done & ~short & ok[seg]
        seg, t0, t1, c0, c1 = seg[keep], t0[keep], t1[keep], c0[keep], c1[keep]
        if not seg.size:
            break
        tm = 0.5 * (t0 + t1)
        lo, hi = clr.bounds(a[seg] + tm[:, None] * d[seg])
        refuted = hi < rho - EPS_M
        ok[seg[refuted]] = False
        alive = ~refuted & ok[seg]
        seg, t0, t1, c0, c1, tm, lo = seg[alive], t0[alive], t1[alive], c0[alive], c1[alive], tm[alive], lo[alive]
        # both halves carry on
        seg = np.concatenate([seg, seg])
        t0, t1 = np.concatenate([t0, tm]), np.concatenate([tm, t1])
        c0, c1 = np.concatenate([c0, lo]), np.concatenate([lo, c1])
    return ok


def point_tangents(p: np.ndarray, centres: np.ndarray, rho: float):
    """Tangents from point ``p`` to each circle: tangent points ``(K, 2, 2)`` and the
    orientation of travel p -> q around the circle, +1 ccw / -1 cw, ``(K, 2)``."""
    v = centres - p
    dist = np.linalg.norm(v, axis=1)
    ok = dist > rho * (1 + 1e-9)
    phi = np.arctan2(v[:, 1], v[:, 0])
    beta = np.arcsin(np.clip(rho / np.maximum(dist, 1e-12), -1, 1))
    tl = np.sqrt(np.maximum(dist * dist - rho * rho, 0.0))
    q = np.empty((len(centres), 2, 2))
    o = np.empty((len(centres), 2))
    for k, sgn in enumerate((1.0, -1.0)):
        th = phi + sgn * beta
        t = np.column_stack([np.cos(th), np.sin(th)])
        q[:, k] = p + tl[:, None] * t
        w = centres - q[:, k]
        o[:, k] = np.sign(t[:, 0] * w[:, 1] - t[:, 1] * w[:, 0])
    return q, o, ok


def bitangents(c1: np.ndarray, c2: np.ndarray, rho: float):
    """The four common tangents of equal circles: tangent points ``(N, 4, 2)`` on each
    and the orientation at each end for travel c1 -> c2, and which exist ``(N, 4)``."""
    v = c2 - c1
    d = np.linalg.norm(v, axis=1)
    e = v / d[:, None]
    nrm = np.column_stack([-e[:, 1], e[:, 0]])
    q1 = np.empty((len(c1), 4, 2))
    q2 = np.empty((len(c1), 4, 2))
    exists = np.ones((len(c1), 4), bool)
    # outer tangents: parallel to the centre line, offset by rho either side
    for k, s in enumerate((1.0, -1.0)):
        q1[:, k] = c1 + s * rho * nrm
        q2[:, k] = c2 + s * rho * nrm
    # inner tangents: the line's unit normal m has m.(c1 - c2) = 2 rho
    a = np.clip(-2.0 * rho / d, -1.0, 1.0)
    b = np.sqrt(np.maximum(1.0 - a * a, 0.0))
    for k, s in enumerate((1.0, -1.0), start=2):
        m = a[:, None] * e + (s * b)[:, None] * nrm
        q1[:, k] = c1 - rho * m
        q2[:, k] = c2 + rho * m
        exists[:, k] = d > 2.0 * rho * (1 + 1e-9)
    t = q2 - q1
    t /= np.maximum(np.linalg.norm(t, axis=2, keepdims=True), 1e-12)

    def side(q, c):
        w = c[:, None, :] - q
        return np.sign(t[..., 0] * w[..., 1] - t[..., 1] * w[..., 0])

    return q1, q2, side(q1, c1), side(q2, c2), exists
