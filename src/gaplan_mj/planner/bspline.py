"""Clamped uniform B-splines evaluated for a whole population with one matrix product.

The control polygon of an individual is ``S, P1..Pn, G`` (report Fig. 5, Eq. 3). A
clamped knot vector makes the curve start at S and end at G. The basis matrix
``B: (n_samples, n_ctrl)`` comes from `design_matrix` (Cox-de Boor, vectorised over the
samples; held against `scipy.interpolate.BSpline.design_matrix` in the tests) and is
cached per sample count, so decoding ``(n_pop, n_ctrl, 2)`` control points is
``B @ ctrl`` -> ``(n_pop, n_samples, 2)``.
"""

from __future__ import annotations

import functools
from collections import OrderedDict
from functools import lru_cache

import numpy as np

#: What each basis cache below may hold [bytes]: on a 4000² map a 400-control-point
#: spline's matrices are megabytes apiece, and unbounded counts of them held 600 MB
#: after planning (small maps never reach it: every entry there is kilobytes).
BASIS_CACHE_BYTES = 48 * 2**20


def _nbytes(value) -> int:
    """Bytes held by a cached value: arrays, scipy CSR matrices, tuples of them."""
    if isinstance(value, tuple):
        return sum(_nbytes(v) for v in value)
    if isinstance(value, np.ndarray):
        return value.nbytes
    parts = [getattr(value, a, None) for a in ("data", "indices", "indptr")]
    return sum(p.nbytes for p in parts if isinstance(p, np.ndarray))


def bytes_lru(max_entries: int, max_bytes: int = BASIS_CACHE_BYTES):
    """`functools.lru_cache` for pure functions of hashable arguments, bounded by
    ``max_entries`` and by ``max_bytes`` of cached values (a value bigger than that is
    returned, not kept). ``cache_clear()`` and ``cache_info() -> (entries, bytes)`` as
    on lru_cache."""
    def deco(fn):
        cache: OrderedDict = OrderedDict()
        held = [0]

        @functools.wraps(fn)
        def cached(*args):
            hit = cache.get(args)
            if hit is not None:
                cache.move_to_end(args)
                return hit[0]
            value = fn(*args)
            n = _nbytes(value)
            if n > max_bytes:
                return value
            cache[args] = (value, n)
            held[0] += n
            while len(cache) > max_entries or held[0] > max_bytes:
                held[0] -= cache.popitem(last=False)[1][1]
            return value

        def cache_clear() -> None:
            cache.clear()
            held[0] = 0

        cached.cache_clear = cache_clear
        cached.cache_info = lambda: (len(cache), held[0])
        return cached
    return deco


def _nonzero_basis(u: np.ndarray, t: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, int]:
    """The ``k + 1`` nonzero B-splines of degree ``k`` on the knots ``t`` at each
    parameter ``u``: values ``(len(u), k + 1)``, the column of the first ``(len(u),)``
    and the number of basis functions. The Cox-de Boor triangle, one step per degree,
    each over all parameters at once."""
    u = np.asarray(u, float)
    t = np.asarray(t, float)
    n = len(t) - k - 1
    # the span t[i] <= u < t[i + 1], k <= i < n, with u == t[n] in the last non-empty one
    i = np.clip(np.searchsorted(t, u, side="right") - 1, k, n - 1)
    last = np.flatnonzero(t[k : n + 1] < t[n])
    i = np.minimum(i, k + (last[-1] if last.size else 0))
    N = np.zeros((len(u), k + 1))
    N[:, 0] = 1.0
    left = np.empty((len(u), k + 1))
    right = np.empty((len(u), k + 1))
    for j in range(1, k + 1):
        left[:, j] = u - t[i + 1 - j]
        right[:, j] = t[i + j] - u
        saved = np.zeros(len(u))
        for r in range(j):
            den = right[:, r + 1] + left[:, j - r]
            temp = np.divide(N[:, r], den, out=np.zeros(len(u)), where=den != 0)
            N[:, r] = saved + right[:, r + 1] * temp
            saved = left[:, j - r] * temp
        N[:, j] = saved
    return N, i - k, n


def design_matrix(u: np.ndarray, t: np.ndarray, k: int) -> np.ndarray:
    """Dense basis ``(len(u), len(t) - k - 1)``: the B-splines of degree ``k`` on the
    knots ``t`` at the parameters ``u`` (within ``[t[k], t[-k-1]]``; the right end
    belongs to the last non-empty span). scipy is not imported for it (its interpolate
    package costs a third of a second at start-up)."""
    N, first, n = _nonzero_basis(u, t, k)
    B = np.zeros((len(N), n))
    np.put_along_axis(B, first[:, None] + np.arange(k + 1)[None], N, axis=1)
    return B


def design_matrix_csr(u: np.ndarray, t: np.ndarray, k: int):
    """`design_matrix` as CSR, without the dense array: ``k + 1`` values a row."""
    from scipy.sparse import csr_matrix

    N, first, n = _nonzero_basis(u, t, k)
    cols = (first[:, None] + np.arange(k + 1)[None]).ravel()
    return csr_matrix((N.ravel(), cols, np.arange(len(N) + 1) * (k + 1)), shape=(len(N), n))


def effective_degree(n_ctrl: int, degree: int) -> int:
    """A B-spline of ``n_ctrl`` control points has degree at most ``n_ctrl - 1``."""
    return max(1, min(int(degree), n_ctrl - 1))


def clamped_knots(n_ctrl: int, degree: int) -> np.ndarray:
    """Clamped uniform knot vector on [0, 1], length ``n_ctrl + degree + 1``."""
    k = effective_degree(n_ctrl, degree)
    inner = np.linspace(0.0, 1.0, n_ctrl - k + 1)
    return np.concatenate([np.zeros(k), inner, np.ones(k)])


def greville(n_ctrl: int, degree: int) -> np.ndarray:
    """Greville abscissae ``(n_ctrl,)`` in [0, 1]: control points spaced along a line in
    these proportions make the curve trace the line at uniform parameter speed."""
    k = effective_degree(n_ctrl, degree)
    t = clamped_knots(n_ctrl, k)
    return np.array([t[i + 1 : i + k + 1].mean() for i in range(n_ctrl)])


@bytes_lru(128)
def basis_matrix(n_ctrl: int, degree: int, n_samples: int) -> np.ndarray:
    """``(n_samples, n_ctrl)`` basis at uniformly spaced parameters in [0, 1]; each row sums to 1."""
    k = effective_degree(n_ctrl, degree)
    t = clamped_knots(n_ctrl, k)
    u = np.linspace(0.0, 1.0, n_samples)
    B = design_matrix(u, t, k)
    B.setflags(write=False)
    return B


@lru_cache(maxsize=64)
def derivative_scale(n_ctrl: int, degree: int) -> np.ndarray:
    """``(n_ctrl - 1,)`` factors ``k / (t[i+k+1] - t[i+1])``: the derivative curve's
    control points are ``scale[i] * (P[i+1] - P[i])``, and by the convex-hull property
    the parameter speed never exceeds the largest of their norms."""
    k = effective_degree(n_ctrl, degree)
    t = clamped_knots(n_ctrl, k)
    i = np.arange(n_ctrl - 1)
    out = k / (t[i + k + 1] - t[i + 1])
    out.setflags(write=False)
    return out


def samples_needed(ctrl: np.ndarray, degree: int, max_step: float) -> np.ndarray:
    """``(n_pop,)`` sample counts guaranteeing consecutive samples at most ``max_step``
    apart, from the parameter-speed bound (uniform parameters on [0, 1])."""
    d = np.diff(ctrl, axis=1)
    speed = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2) * derivative_scale(ctrl.shape[1], degree)
    return np.ceil(speed.max(axis=1) / max_step).astype(np.int64) + 1


def span_speeds(ctrl: np.ndarray, degree: int) -> np.ndarray:
    """``(n_pop, n_spans)`` upper bounds of the parameter speed on each knot span: the
    largest derivative control point active there (``degree`` of them per span)."""
    n_ctrl = ctrl.shape[1]
    k = effective_degree(n_ctrl, degree)
    d = np.diff(ctrl, axis=1)
    q = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2) * derivative_scale(n_ctrl, k)
    n_spans = n_ctrl - k
    win = np.lib.stride_tricks.sliding_window_view(q, k, axis=1)[:, :n_spans]
    return win.max(axis=2)


@bytes_lru(4096)
def _local_block(local_knots: tuple[float, ...], degree: int, n: int, last: bool) -> np.ndarray:
    """``(n or n + 1, degree + 1)`` values of the ``degree + 1`` basis functions alive on
    one knot span, at ``n`` even parameters across it (and its end with ``last``). B-spline
    values are unchanged by shifting and scaling the knots, so the span's local knots
    are given normalised to [0, 1] on it: every interior span of a uniform knot vector
    shares one block."""
    t = np.asarray(local_knots)
    k = degree
    u = np.linspace(0.0, 1.0, n + 1)
    if not last:
        u = u[:-1]
    B = design_matrix(u, t, k)
    B.setflags(write=False)
    return B


@lru_cache(maxsize=256)
def _local_knots(n_ctrl: int, degree: int) -> tuple[tuple[float, ...], ...]:
    """Per knot span, its local knots normalised to [0, 1] on the span (see `_local_block`)."""
    k = effective_degree(n_ctrl, degree)
    t = clamped_knots(n_ctrl, k)
    out = []
    for j in range(n_ctrl - k):
        lo, hi = t[k + j], t[k + j + 1]
        out.append(tuple(np.round((t[j : j + 2 * k + 2] - lo) / (hi - lo), 12).tolist()))
    return tuple(out)


def span_basis_csr(n_ctrl: int, degree: int, per_span: tuple[int, ...], dtype=np.float64):
    """Basis ``(M, n_ctrl)`` as a CSR matrix at parameters spaced uniformly within each
    knot span, with ``per_span[j]`` intervals on span j (M = sum + 1). Span j's rows are
    nonzero in columns ``j .. j + degree`` only, so a row holds ``degree + 1`` values
    and decoding a population is a sparse product of cost M x (degree + 1) per
    coordinate, not M x n_ctrl. The values come from `_local_block`, shared by every
    span with the same local knots and count."""
    from scipy.sparse import csr_matrix

    data, span, k = _span_rows(n_ctrl, degree, per_span)
    cols = (span[:, None] + np.arange(k + 1)).ravel()
    M = len(span)
    return csr_matrix((data.astype(dtype).ravel(), cols, np.arange(M + 1) * (k + 1)), shape=(M, n_ctrl))


def _span_rows(n_ctrl: int, degree: int, per_span: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, int]:
    """The rows of `span_basis_csr`: values ``(M, k + 1)``, each row's span ``(M,)``
    (its first nonzero column) and the effective degree ``k``."""
    k = effective_degree(n_ctrl, degree)
    last = len(per_span) - 1
    local = _local_knots(n_ctrl, k)
    blocks = [_local_block(local[j], k, int(n), j == last) for j, n in enumerate(per_span)]
    span = np.repeat(np.arange(len(blocks)), [b.shape[0] for b in blocks])
    return np.concatenate(blocks), span, k


def span_basis(n_ctrl: int, degree: int, per_span: tuple[int, ...]) -> np.ndarray:
    """`span_basis_csr` as a dense array ``(M, n_ctrl)``."""
    return span_basis_csr(n_ctrl, degree, per_span).toarray()


# Bounded: a few generations' worth of reuse is all the hit rate there is.
@bytes_lru(48)
def span_basis32(n_ctrl: int, degree: int, per_span: tuple[int, ...]):
    """`span_basis_csr` and its row differences as float32 CSR, cached (the GA's hot
    path): ``diff(B @ C) == diff(B) @ C``, so step vectors come from a product, not a pass."""
    from scipy.sparse import csr_matrix

    data, span, k = _span_rows(n_ctrl, degree, per_span)
    data = data.astype(np.float32)
    # int32 indices throughout (what scipy keeps for them anyway): a random individual
    # of 400 control points on a 4000² map has 650,000 rows, and int64 temporaries
    # doubled the build's 150 MB transient
    span = span.astype(np.int32)
    M = len(span)
    cols = (span[:, None] + np.arange(k + 1, dtype=np.int32)).ravel()
    B = csr_matrix((data.ravel(), cols, np.arange(M + 1, dtype=np.int32) * np.int32(k + 1)), shape=(M, n_ctrl))
    del cols
    # Row i of diff(B) lives on columns span[i] .. span[i] + k + 1 (the next row is on the
    # same span or the one after): a band of k + 2, built directly rather than by
    # subtracting two sparse slices (a third of the GA's time on long routes).
    shift = span[1:] - span[:-1]
    band = np.zeros((M - 1, k + 2), np.float32)
    rows = np.arange(M - 1, dtype=np.int32)
    band[:, : k + 1] -= data[:-1]
    for c in range(k + 1):  # one column of the next row at a time: no index repeats
        band[rows, shift + c] += data[1:, c]
    del rows, shift, data
    dcols = (span[:-1, None] + np.arange(k + 2, dtype=np.int32)).ravel()
    keep = dcols < n_ctrl  # the band's last column is past the end on the last span
    indptr = np.concatenate([[0], np.cumsum(keep.reshape(M - 1, k + 2).sum(axis=1, dtype=np.int32), dtype=np.int32)]).astype(np.int32)
    dB = csr_matrix((band.ravel()[keep], dcols[keep], indptr), shape=(M - 1, n_ctrl))
    return B, dB


@bytes_lru(48)
def span_basis64(n_ctrl: int, degree: int, per_span: tuple[int, ...]):
    """`span_basis_csr` in float64, cached: what curvature is read from (the time
    objective), where float32 samples would be noise."""
    return span_basis_csr(n_ctrl, degree, per_span)


def span_counts(speeds: np.ndarray, max_step: float) -> tuple[int, ...]:
    """Intervals per span so that ``speed * span width / intervals <= max_step`` for the
    largest speed bound on each span ``(n_spans,)``; rounded up the `bucket` ladder."""
    n_spans = speeds.shape[-1]
    need = np.ceil(speeds / n_spans / max_step).astype(np.int64)
    return tuple(int(v) for v in ladder(np.maximum(need, 1)))


def ladder(n: np.ndarray) -> np.ndarray:
    """Round positive counts up a ladder of ratio 2**(1/4) (1, 2, 3, 4, 5, 6, 7, 8, 10, ...)."""
    n = np.asarray(n, float)
    k = np.ceil(4.0 * np.log2(np.maximum(n, 1.0)) - 1e-9)
    return np.maximum(np.ceil(2.0 ** (k / 4.0) - 1e-9), n).astype(np.int64)


def bucket(n: np.ndarray | float) -> np.ndarray:
    """Round sample counts up a ladder of ratio 2**(1/4) (16, 20, 23, 27, 32, ...), so a
    population needs only a few cached basis matrices and wastes at most 19 %."""
    k = np.ceil(4.0 * np.log2(np.maximum(np.asarray(n, float), 16.0)) - 1e-9)
    return np.ceil(2.0 ** (k / 4.0)).astype(np.int64)


def control_polygon(start_xy: np.ndarray, goal_xy: np.ndarray, genes: np.ndarray) -> np.ndarray:
    """Genes ``(n_pop, 2n)`` [m] -> control points ``(n_pop, n + 2, 2)`` [m] with S and G fixed."""
    g = np.asarray(genes, float)
    n_pop = g.shape[0]
    inner = g.reshape(n_pop, -1, 2)
    s = np.broadcast_to(np.asarray(start_xy, float), (n_pop, 1, 2))
    e = np.broadcast_to(np.asarray(goal_xy, float), (n_pop, 1, 2))
    return np.concatenate([s, inner, e], axis=1)


def evaluate(ctrl: np.ndarray, degree: int, n_samples: int) -> np.ndarray:
    """Spline samples ``(n_pop, n_samples, 2)`` of control points ``(n_pop, n_ctrl, 2)``.

    A dense basis bigger than a cache's budget is not built: a 120 m path of 400
    control points sampled at a quarter step (the validated path a planner hands on)
    would need a 290 MB matrix, the largest allocation of a whole 4000² plan. Such
    curves are decoded through the CSR basis instead (``degree + 1`` values a row; the
    same values to rounding, the sums being taken over the nonzeros alone)."""
    n_pop, n_ctrl = ctrl.shape[0], ctrl.shape[1]
    if n_samples * n_ctrl * 8 <= BASIS_CACHE_BYTES:
        return np.matmul(basis_matrix(n_ctrl, degree, n_samples), ctrl)
    k = effective_degree(n_ctrl, degree)
    B = design_matrix_csr(np.linspace(0.0, 1.0, n_samples), clamped_knots(n_ctrl, k), k)
    flat = np.ascontiguousarray(np.asarray(ctrl, float).transpose(1, 0, 2)).reshape(n_ctrl, 2 * n_pop)
    return np.ascontiguousarray((B @ flat).reshape(n_samples, n_pop, 2).transpose(1, 0, 2))


def sample_dense_enough(ctrl: np.ndarray, degree: int, max_step_m: float) -> np.ndarray:
    """Samples ``(n_pop, M, 2)`` of every individual with consecutive points at most
    ``max_step_m`` apart (M from the speed bound of the neediest individual)."""
    m = int(bucket(samples_needed(ctrl, degree, max_step_m).max()))
    return evaluate(ctrl, degree, m + 1)
