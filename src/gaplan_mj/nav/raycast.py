"""Rays against axis-aligned wall rectangles, vectorised over rays and boxes: what the
sonar EKF predicts each transducer should read. Casts of many rays (a relocalisation's
search) go to the same slab test compiled (`gaplan_mj.nav.raycast_jit`), the same
floats."""

from __future__ import annotations

import math
import time

import numpy as np


def to_world(pose, xy_robot_m) -> np.ndarray:
    """Points ``(k, 2)`` [m] given in the frame of a robot at ``pose`` ``(x, y, theta)``,
    in the world frame."""
    x, y, th = pose
    c, s_ = math.cos(th), math.sin(th)
    p = np.asarray(xy_robot_m, float).reshape(-1, 2)
    return np.column_stack([x + c * p[:, 0] - s_ * p[:, 1], y + s_ * p[:, 0] + c * p[:, 1]])


def to_robot(pose, xy_world_m) -> np.ndarray:
    """Points ``(k, 2)`` [m] in the world frame, in the frame of a robot at ``pose``
    ``(x, y, theta)``: the inverse of `to_world`."""
    x, y, th = pose
    c, s_ = math.cos(th), math.sin(th)
    p = np.asarray(xy_world_m, float).reshape(-1, 2) - (x, y)
    return np.column_stack([c * p[:, 0] + s_ * p[:, 1], -s_ * p[:, 0] + c * p[:, 1]])


def sonar_rays(pose, mounts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World origins ``(k, 2)`` [m] and headings ``(k,)`` [rad] of the sonars at
    ``mounts (k, 3)`` (x [m], y [m], heading [rad] in the robot frame) of a robot at
    ``pose``."""
    m = np.asarray(mounts, float).reshape(-1, 3)
    return to_world(pose, m[:, :2]), pose[2] + m[:, 2]


#: A ray turned off its main ray reading the main ray's face to within this [m] meets
#: no other face (a hit on the same plane reads it to rounding).
FACE_TOL_M = 0.005


def face_plane_ranges(r_m: np.ndarray, across: np.ndarray, cos_phi: np.ndarray, sin_phi: np.ndarray,
                      x_face: np.ndarray, turn_rad: float) -> np.ndarray:
    """``(2, k)`` [m]: what rays turned by ``-turn_rad`` and ``+turn_rad`` off each main
    ray (heading ``phi``, ``cos_phi`` and ``sin_phi`` ``(k,)``) would read off the face
    that ray meets at ``r_m (k,)``, were it the whole wall; ``across (k,)`` is the main
    ray's component across that face (cos on an x-face, ``x_face``; sin on a y-face).
    nan where a turned ray is parallel to the face or turned past it. The turned
    angles' cos and sin come by the addition formulas."""
    ct, st = math.cos(turn_rad), math.sin(turn_rad)
    a = np.empty((2, len(r_m)))
    a[0] = np.where(x_face, cos_phi * ct + sin_phi * st, sin_phi * ct - cos_phi * st)
    a[1] = np.where(x_face, cos_phi * ct - sin_phi * st, sin_phi * ct + cos_phi * st)
    return (r_m * across) / np.where(a * across > 1e-12, a, np.nan)


#: Rays across a sonar's cone lie at most this far apart [rad]: a 12 cm box 1.4 m off
#: falls on one; a wall square to a ray between two is read 0.1 % long.
CONE_STEP_RAD = math.radians(5.0)


def cone_offsets(half_rad: float, step_rad: float = CONE_STEP_RAD) -> np.ndarray:
    """``(K,)`` [rad] the rays that stand for a sonar's cone of half-angle ``half_rad``,
    as turns off its axis, evenly from ``-half_rad`` to ``+half_rad`` at most
    ``step_rad`` apart (K odd: the axis is one); ``[0]`` for a cone of 0 (one ray)."""
    if half_rad <= 0.0:
        return np.zeros(1)
    n = int(math.ceil(half_rad / step_rad - 1e-9))
    return np.linspace(-half_rad, half_rad, 2 * n + 1)


def cone_cast(cast, origins_xy_m: np.ndarray, phi_rad: np.ndarray, offsets_rad: np.ndarray):
    """A sonar reads the nearest echo within its cone: ``cast(origins (n, 2), angles
    (n,)) -> (range, face)`` on the rays ``offsets_rad (K,)`` across each cone (axis
    ``phi_rad (k,)``), and each cone's nearest hit. Returns ``range (k,)``, ``face
    (k,)`` and the heading of the ray that gave it ``(k,)`` [rad] (its Jacobian's).
    One ray (``K == 1``) is cast as it is."""
    if len(offsets_rad) == 1:
        r, face = cast(origins_xy_m, phi_rad)
        return r, face, phi_rad
    k, K = len(phi_rad), len(offsets_rad)
    r, face = cast(np.repeat(origins_xy_m, K, axis=0), (phi_rad[:, None] + offsets_rad[None, :]).ravel())
    r, face = r.reshape(k, K), face.reshape(k, K)
    j = np.argmin(r, axis=1)  # all inf: the first, and no hit either way
    rows = np.arange(k)
    return r[rows, j], face[rows, j], phi_rad + offsets_rad[j]


def cone_plane_ranges(r_m: np.ndarray, across: np.ndarray, x_face: np.ndarray, axis_rad: np.ndarray,
                      offsets_rad: np.ndarray, turn_rad: float) -> np.ndarray:
    """`face_plane_ranges` for cones: ``(2, k)`` [m] what each cone (axis ``axis_rad``)
    turned by ``-turn_rad`` and ``+turn_rad`` would read off the face its nearest ray met
    at ``r_m`` (``across``: that ray's component across the face), were it the whole
    wall: the nearest of its rays ``offsets_rad`` on that plane. nan where none meets it.
    One ray is `face_plane_ranges`, the axis being the ray."""
    if len(offsets_rad) == 1:
        return face_plane_ranges(r_m, across, np.cos(axis_rad), np.sin(axis_rad), x_face, turn_rad)
    psi = axis_rad[None, :, None] + offsets_rad[None, None, :] + np.array([-turn_rad, turn_rad])[:, None, None]
    comp = np.where(x_face[None, :, None], np.cos(psi), np.sin(psi))
    meets = comp * across[None, :, None] > 1e-12
    rng = np.where(meets, (r_m * across)[None, :, None] / np.where(meets, comp, 1.0), np.inf).min(axis=2)
    return np.where(np.isfinite(rng), rng, np.nan)


def boxes_within(boxes_xyxy_m: np.ndarray, x_m: float, y_m: float, reach_m: float) -> np.ndarray:
    """Indices of the rectangles ``(B, 4)`` within ``reach_m`` [m] of ``(x, y)``, in order."""
    b = boxes_xyxy_m
    dx = np.maximum(np.maximum(b[:, 0] - x_m, x_m - b[:, 2]), 0.0)
    dy = np.maximum(np.maximum(b[:, 1] - y_m, y_m - b[:, 3]), 0.0)
    return np.flatnonzero(dx * dx + dy * dy <= reach_m * reach_m)


def cast_rays(origins_xy_m: np.ndarray, angles_rad: np.ndarray, boxes_xyxy_m: np.ndarray, max_range_m: float):
    """First hit of each ray on a set of axis-aligned rectangles (the slab method).

    Args:
        origins_xy_m: ``(k, 2)`` ray origins.
        angles_rad: ``(k,)`` ray directions.
        boxes_xyxy_m: ``(B, 4)`` rectangles ``x0, y0, x1, y1``.
        max_range_m: Rays that hit nothing closer read no hit.

    Returns:
        ``range_m (k,)`` (``inf`` for no hit, ``0`` for an origin inside a box) and
        ``face (k,)``: 0 if the hit face is perpendicular to x, 1 if to y, -1 for no hit.
    """
    k = len(angles_rad)
    if len(boxes_xyxy_m) == 0:
        return np.full(k, np.inf), np.full(k, -1)
    u = np.column_stack([np.cos(angles_rad), np.sin(angles_rad)])
    # an axis-parallel ray: a tiny component instead of 0 keeps the slabs' inf/-inf
    # right without a branch (the hit moves by < 1e-9 m at 5 m)
    inv = (1.0 / np.where(np.abs(u) < 1e-12, 1e-12, u))[:, :, None]  # (k, 2, 1)
    o = origins_xy_m[:, :, None]
    B = boxes_xyxy_m.T  # (4, B): rows x0, y0, x1, y1
    ta, tb = (B[None, 0:2] - o) * inv, (B[None, 2:4] - o) * inv  # (k, 2, B) slab entries, x and y
    t0 = np.minimum(ta, tb)
    t_in = t0.max(axis=1)
    t_out = np.maximum(ta, tb).min(axis=1)
    t = np.where((t_in <= t_out) & (t_out >= 0.0), np.maximum(t_in, 0.0), np.inf)
    j = np.argmin(t, axis=1)
    rows = np.arange(k)
    r = t[rows, j]
    hit = r <= max_range_m
    face = np.where(t0[rows, 0, j] >= t0[rows, 1, j], 0, 1)
    return np.where(hit, r, np.inf), np.where(hit, face, -1)


#: Casts of at least this many rays go to the compiled kernels (`raycast_jit`): a
#: relocalisation's search. A sweep's handful stays in numpy (numba's import and a
#: kernel's first load cost more than a short run's whole drive).
COMPILED_MIN_RAYS = 20_000


#: The filter's casts (a sweep's few dozen rays, a thousand times a run) go to the
#: compiled kernels once numpy has spent this long [s] on them in this process: about
#: what numba's import and the kernels' first load cost. Renting until the rent has
#: paid the price costs at most twice what the better choice, made in hindsight, would:
#: a short run never pays for numba, a long run on a SLAM map (a cast through the
#: wall index is most of a millisecond in numpy) or a sweep's worker does once.
COMPILE_AFTER_S = 0.5
_rent_s = [0.0]  # numpy's time on `rented` casts so far, this process


def rented(numpy_cast, compiled_cast):
    """``(origins (k, 2), angles (k,)) -> (range, face)``: ``numpy_cast`` until this
    process has spent `COMPILE_AFTER_S` in such casts, then ``compiled_cast``, which
    must give the same floats (the kernels of `raycast_jit` do, bit for bit)."""
    def cast(origins_xy_m, angles_rad):
        if _rent_s[0] >= COMPILE_AFTER_S:
            return compiled_cast(origins_xy_m, angles_rad)
        t = time.perf_counter()
        out = numpy_cast(origins_xy_m, angles_rad)
        _rent_s[0] += time.perf_counter() - t
        return out
    return cast


def compiled_for(n_rays: int, compiled: bool | None = None) -> bool:
    """Whether a cast of ``n_rays`` in all goes to the compiled kernels: as ``compiled``
    says, or by the count where it says nothing."""
    return n_rays >= COMPILED_MIN_RAYS if compiled is None else compiled


def _compiled():
    from . import raycast_jit

    return raycast_jit


def _kernel_rays(origins_xy_m: np.ndarray, angles_rad: np.ndarray):
    """The compiled kernels' ray arguments ``ox, oy, cos, sin`` (contiguous ``(k,)``
    each; numpy's cosines, as `cast_rays` takes) and their outputs ``range, face``."""
    o = np.ascontiguousarray(origins_xy_m, float)
    k = len(angles_rad)
    return (o[:, 0].copy(), o[:, 1].copy(), np.cos(angles_rad), np.sin(angles_rad)), (np.empty(k), np.empty(k, np.int64))


def cast_rays_many(origins_xy_m: np.ndarray, angles_rad: np.ndarray, boxes_xyxy_m: np.ndarray, max_range_m: float,
                   compiled: bool | None = None):
    """`cast_rays`, the same floats, for many rays: compiled (a pass over the boxes per
    ray, without numpy's rays x boxes arrays) if ``compiled``, or by default when there
    are at least `COMPILED_MIN_RAYS` (a caller casting a big batch in parts says so)."""
    if not compiled_for(len(angles_rad), compiled) or len(boxes_xyxy_m) == 0:
        return cast_rays(origins_xy_m, angles_rad, boxes_xyxy_m, max_range_m)
    rays, (r, f) = _kernel_rays(origins_xy_m, angles_rad)
    _compiled().cast_all(*rays, np.ascontiguousarray(boxes_xyxy_m, float), float(max_range_m), r, f)
    return r, f


class WallIndex:
    """Wall rectangles bucketed on a uniform grid, so that a sweep's rays are cast
    against the boxes near them rather than every box within sonar range (a SLAM map
    holds hundreds there).

    Each ray is sampled every ``step_m`` out to its range; a box is registered in every
    bucket its rectangle grown by ``step_m / 2`` overlaps. A ray meets a box at some
    point within range only if a sample lies within half a step of that point, hence in
    one of the box's buckets: the boxes of the samples' buckets hold the first hit, and
    `cast` returns exactly what `cast_rays` over all the boxes does (the candidates keep
    their order, so even a tie at a seam resolves alike).

    Args:
        boxes_xyxy_m: ``(B, 4)`` rectangles ``x0, y0, x1, y1``.
        cell_m: Bucket edge [m].
        step_m: Sample spacing along a ray [m].
    """

    def __init__(self, boxes_xyxy_m: np.ndarray, cell_m: float = 0.5, step_m: float = 0.1):
        self.boxes = np.asarray(boxes_xyxy_m, float).reshape(-1, 4)
        self.cell_m, self.step_m = float(cell_m), float(step_m)
        pad = 0.5 * self.step_m
        grown = self.boxes + np.array([-pad, -pad, pad, pad])
        self.lo = grown[:, :2].min(axis=0) if len(grown) else np.zeros(2)
        hi = grown[:, 2:].max(axis=0) if len(grown) else np.ones(2)
        self.shape = tuple(int(v) for v in np.floor((hi - self.lo) / self.cell_m).astype(int)[::-1] + 1)  # (ny, nx)
        ny, nx = self.shape
        i0 = np.floor((grown[:, :2] - self.lo) / self.cell_m).astype(int)
        i1 = np.floor((grown[:, 2:] - self.lo) / self.cell_m).astype(int)
        # every (box, bucket) pair of every box's bucket range, without a loop over boxes
        wx, wy = i1[:, 0] - i0[:, 0] + 1, i1[:, 1] - i0[:, 1] + 1
        n = wx * wy
        box = np.repeat(np.arange(len(self.boxes)), n)
        k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
        bx = i0[box, 0] + k % wx[box]
        by = i0[box, 1] + k // wx[box]
        bucket = by * nx + bx
        order = np.lexsort((box, bucket))  # by bucket, boxes in index order within it
        self._members = box[order]
        counts = np.bincount(bucket, minlength=nx * ny)
        self._start = np.concatenate([[0], np.cumsum(counts)])

    def _samples(self, origins_xy_m: np.ndarray, angles_rad: np.ndarray, max_range_m: float):
        """Bucket of every sample ``(k, S)`` of the rays (-1 off the grid), whether it
        is on the grid, and the rays' direction cosines and sines ``(k,)``."""
        t = self._sample_ranges(max_range_m)
        c, s = np.cos(angles_rad), np.sin(angles_rad)
        ny, nx = self.shape
        ix = np.floor((origins_xy_m[:, 0:1] + c[:, None] * t - self.lo[0]) / self.cell_m).astype(np.intp)
        iy = np.floor((origins_xy_m[:, 1:2] + s[:, None] * t - self.lo[1]) / self.cell_m).astype(np.intp)
        inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        return np.where(inside, iy * nx + ix, -1), inside, c, s

    def _sample_ranges(self, max_range_m: float) -> np.ndarray:
        """``(S,)`` [m] where along each ray its buckets are looked up: every `step_m`
        from the origin to past ``max_range_m`` (numpy's and the compiled cast alike)."""
        return np.arange(0.0, max_range_m + self.step_m, self.step_m)

    def candidates(self, origins_xy_m: np.ndarray, angles_rad: np.ndarray, max_range_m: float) -> np.ndarray:
        """Sorted indices of the boxes in the buckets the rays ``(k, 2)``, ``(k,)`` cross."""
        b, inside, _, _ = self._samples(origins_xy_m, angles_rad, max_range_m)
        b = np.unique(b[inside])
        lo, hi = self._start[b], self._start[b + 1]
        n = hi - lo
        idx = np.repeat(lo - (np.cumsum(n) - n), n) + np.arange(int(n.sum()))
        return np.unique(self._members[idx])

    def cast(self, origins_xy_m: np.ndarray, angles_rad: np.ndarray, max_range_m: float):
        """`cast_rays` against the boxes, through the index."""
        return cast_rays(origins_xy_m, angles_rad, self.boxes[self.candidates(origins_xy_m, angles_rad, max_range_m)], max_range_m)

    def cast_each(self, origins_xy_m: np.ndarray, angles_rad: np.ndarray, max_range_m: float, compiled: bool | None = None):
        """`cast_rays` for many rays ``(k, 2)``, ``(k,)`` (a relocalisation's thousands),
        each against only the boxes of its own buckets: the slab test on (ray, box)
        pairs, then each ray's nearest hit — the lowest box index among equal ranges, as
        `cast_rays` breaks ties. Same values as `cast_rays` over every box."""
        k = len(angles_rad)
        out_r, out_f = np.full(k, np.inf), np.full(k, -1)
        if k == 0 or len(self.boxes) == 0:
            return out_r, out_f
        if compiled_for(k, compiled):
            return self._cast_each_compiled(origins_xy_m, angles_rad, max_range_m)
        b, inside, c, s = self._samples(origins_xy_m, angles_rad, max_range_m)
        # a ray crosses a (convex) bucket in one stretch: a bucket differing from the
        # previous sample's is a new (ray, bucket), without a sort
        new = inside.copy()
        new[:, 1:] &= b[:, 1:] != b[:, :-1]
        ray = np.broadcast_to(np.arange(k)[:, None], b.shape)[new]
        bucket = b[new]
        lo, hi = self._start[bucket], self._start[bucket + 1]
        n = hi - lo
        if int(n.sum()) == 0:
            return out_r, out_f
        idx = np.repeat(lo - (np.cumsum(n) - n), n) + np.arange(int(n.sum()))
        pr, pb = np.repeat(ray, n), self._members[idx]  # (ray, box) pairs grouped by ray; repeats are harmless
        tt, _ = _slabs(origins_xy_m[pr], c[pr], s[pr], self.boxes[pb])
        starts = np.flatnonzero(np.r_[True, pr[1:] != pr[:-1]])
        rays = pr[starts]
        r = np.minimum.reduceat(tt, starts)
        # among a ray's pairs at its least range, the lowest box index (`cast_rays`'s argmin)
        big = np.iinfo(np.int64).max
        box = np.minimum.reduceat(np.where(tt == np.repeat(r, np.diff(np.r_[starts, len(pr)])), pb, big), starts)
        hit = r <= max_range_m
        _, face = _slabs(origins_xy_m[rays], c[rays], s[rays], self.boxes[np.minimum(box, len(self.boxes) - 1)])
        out_r[rays] = np.where(hit, r, np.inf)
        out_f[rays] = np.where(hit, face, -1)
        return out_r, out_f

    def _cast_each_compiled(self, origins_xy_m: np.ndarray, angles_rad: np.ndarray, max_range_m: float):
        """`cast_each` by the compiled kernel: the same samples along each ray (those
        of `_samples`), buckets and slab test, one ray at a time."""
        rays, (r, f) = _kernel_rays(origins_xy_m, angles_rad)
        ny, nx = self.shape
        _compiled().cast_buckets(*rays, len(self._sample_ranges(max_range_m)), self.step_m, float(self.lo[0]),
                                 float(self.lo[1]), self.cell_m, nx, ny, np.asarray(self._start, np.int64),
                                 np.asarray(self._members, np.int64), self.boxes, float(max_range_m), r, f)
        return r, f


def _slabs(o: np.ndarray, c: np.ndarray, s: np.ndarray, B: np.ndarray):
    """`cast_rays`'s slab test on paired rays and boxes ``(n, 2)``, ``(n,)``, ``(n,)``,
    ``(n, 4)``: entry range (inf for a miss) and the face it enters by."""
    u = np.column_stack([c, s])
    inv = 1.0 / np.where(np.abs(u) < 1e-12, 1e-12, u)
    ta, tb = (B[:, 0:2] - o) * inv, (B[:, 2:4] - o) * inv
    t0 = np.minimum(ta, tb)
    t_in = t0.max(axis=1)
    t_out = np.maximum(ta, tb).min(axis=1)
    tt = np.where((t_in <= t_out) & (t_out >= 0.0), np.maximum(t_in, 0.0), np.inf)
    return tt, np.where(t0[:, 0] >= t0[:, 1], 0, 1)
