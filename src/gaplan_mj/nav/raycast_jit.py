"""`gaplan_mj.nav.raycast`'s slab test compiled with numba, for the casts of millions
of rays: a relocalisation's wide search casts every stored reading from every pose
of its grid (27,783 poses x 40 readings, seven rays each across a cone), which numpy's
arrays of rays x boxes make seconds to minutes of wall time on a SLAM map.

Imported only when such a cast comes (numba's import is half a second, which a short
run must not pay). The arithmetic is `raycast.cast_rays`'s, operation for operation
(the rays' cosines and sines come from numpy, whose ``cos`` need not be libm's: on
AVX-512 machines numpy has its own; on AVX2 ones it calls libm's), so the
ranges and faces are the same floats: `tests/test_localisation.py` checks them bit
for bit against `cast_rays` over every box.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_NO_BOX = np.iinfo(np.int64).max


@njit(cache=True, nogil=True)
def _slab(ox, oy, icx, icy, x0, y0, x1, y1):
    """Entry range of a ray (origin, inverse direction) into a rectangle (inf: a miss)
    and the face it enters by (0: across x, 1: across y): `cast_rays`'s test."""
    tax, tbx = (x0 - ox) * icx, (x1 - ox) * icx
    tay, tby = (y0 - oy) * icy, (y1 - oy) * icy
    t0x, t0y = min(tax, tbx), min(tay, tby)
    t_in = max(t0x, t0y)
    t_out = min(max(tax, tbx), max(tay, tby))
    # t_in > 0 or 0.0, not max(t_in, 0.0): numpy's maximum gives +0.0 for a -0.0 entry
    t = (t_in if t_in > 0.0 else 0.0) if (t_in <= t_out and t_out >= 0.0) else math.inf
    return t, 0 if t0x >= t0y else 1


@njit(cache=True, nogil=True)
def _inverse(u):
    # an axis-parallel ray: a tiny component instead of 0 (`cast_rays`'s)
    return 1.0 / (1e-12 if abs(u) < 1e-12 else u)


@njit(cache=True, nogil=True)
def cast_all(ox, oy, c, s, boxes, max_range, out_r, out_f):
    """Each ray ``(k,)`` (origin ``ox, oy``, direction ``c, s``) against every box
    ``(B, 4)``, in order: the first least range wins (numpy's argmin)."""
    for i in range(len(ox)):
        icx, icy = _inverse(c[i]), _inverse(s[i])
        best, face = math.inf, -1
        for b in range(boxes.shape[0]):
            t, f = _slab(ox[i], oy[i], icx, icy, boxes[b, 0], boxes[b, 1], boxes[b, 2], boxes[b, 3])
            if b == 0 or t < best:
                best, face = t, f
        if best <= max_range:
            out_r[i], out_f[i] = best, face
        else:
            out_r[i], out_f[i] = math.inf, -1


@njit(cache=True, nogil=True)
def cast_buckets(ox, oy, c, s, n_samples, step, lo_x, lo_y, cell, nx, ny, start, members, boxes, max_range,
                 out_r, out_f):
    """`WallIndex.cast_each`: each ray sampled every ``step`` (``n_samples`` of them,
    the first at its origin), the boxes of every bucket a sample falls in tested, and
    the least range kept, the lowest box index among equal ones. A ray stops two steps
    past its best hit: a box it meets sooner has a sample within half a step of that
    point, in one of the box's buckets (`WallIndex`), so it has been tested already."""
    for i in range(len(ox)):
        icx, icy = _inverse(c[i]), _inverse(s[i])
        best, best_box, prev = math.inf, _NO_BOX, -1
        for k in range(n_samples):
            t = k * step
            if t > best + 2.0 * step:
                break
            bx = math.floor((ox[i] + c[i] * t - lo_x) / cell)
            by = math.floor((oy[i] + s[i] * t - lo_y) / cell)
            if bx < 0 or bx >= nx or by < 0 or by >= ny:
                prev = -1
                continue
            bucket = by * nx + bx
            if bucket == prev:
                continue
            prev = bucket
            for m in range(start[bucket], start[bucket + 1]):
                b = members[m]
                tt, _ = _slab(ox[i], oy[i], icx, icy, boxes[b, 0], boxes[b, 1], boxes[b, 2], boxes[b, 3])
                if tt < best or (tt == best and b < best_box):
                    best, best_box = tt, b
        if best_box != _NO_BOX and best <= max_range:
            b = best_box
            out_r[i] = best
            out_f[i] = _slab(ox[i], oy[i], icx, icy, boxes[b, 0], boxes[b, 1], boxes[b, 2], boxes[b, 3])[1]
        else:
            out_r[i], out_f[i] = math.inf, -1
