"""B-spline decoding against scipy's own evaluation, and the sampling bound."""

import numpy as np
import pytest
from scipy.interpolate import BSpline

from gaplan_mj.planner import bspline


@pytest.mark.parametrize("n_ctrl, degree", [(7, 3), (4, 3), (3, 3), (12, 5), (5, 1), (9, 2)])
def test_matches_scipy(n_ctrl, degree):
    rng = np.random.default_rng(0)
    ctrl = rng.random((3, n_ctrl, 2))
    pts = bspline.evaluate(ctrl, degree, 101)
    k = bspline.effective_degree(n_ctrl, degree)
    t = bspline.clamped_knots(n_ctrl, k)
    u = np.linspace(0, 1, 101)
    for i in range(3):
        np.testing.assert_allclose(pts[i], BSpline(t, ctrl[i], k)(u), atol=1e-12)
        np.testing.assert_allclose(pts[i, 0], ctrl[i, 0])  # clamped: starts at S ...
        np.testing.assert_allclose(pts[i, -1], ctrl[i, -1])  # ... and ends at G


def test_greville_gives_uniform_speed_on_a_line():
    n = 9
    g = bspline.greville(n, 3)
    ctrl = np.column_stack([g * 10.0, np.zeros(n)])[None]
    pts = bspline.evaluate(ctrl, 3, 201)
    np.testing.assert_allclose(np.diff(pts[0, :, 0]), 10.0 / 200, atol=1e-9)


def test_sample_bound_holds():
    rng = np.random.default_rng(2)
    for _ in range(20):
        ctrl = rng.random((5, 8, 2)) * 10
        ctrl[:, 2:5] = ctrl[:, 2:3]  # repeated control points: very uneven speed
        for limit in (0.05, 0.01):
            pts = bspline.sample_dense_enough(ctrl, 3, limit)
            assert np.linalg.norm(np.diff(pts, axis=1), axis=2).max() <= limit + 1e-12
            speeds = bspline.span_speeds(ctrl, 3)
            per = bspline.span_counts(speeds.max(axis=0), limit)
            B = bspline.span_basis(8, 3, per)
            p2 = B @ ctrl
            assert np.linalg.norm(np.diff(p2, axis=1), axis=2).max() <= limit + 1e-12


def test_span_basis_rows_are_a_partition_of_unity():
    B = bspline.span_basis(10, 3, (3, 1, 4, 2, 5, 1, 2))
    np.testing.assert_allclose(B.sum(axis=1), 1.0)
    assert B.shape == (3 + 1 + 4 + 2 + 5 + 1 + 2 + 1, 10)


@pytest.mark.parametrize("n_ctrl,k", [(12, 3), (5, 3), (4, 3), (30, 2), (7, 5), (3, 1), (2, 1)])
def test_own_design_matrix_is_scipys(n_ctrl, k):
    from scipy.interpolate import BSpline

    kk = bspline.effective_degree(n_ctrl, k)
    t = bspline.clamped_knots(n_ctrl, kk)
    u = np.concatenate([np.linspace(0, 1, 101), np.random.default_rng(0).random(50), [0.0, 1.0]])
    np.testing.assert_allclose(bspline.design_matrix(u, t, kk), BSpline.design_matrix(u, t, kk).toarray(), atol=1e-13)


def test_span_blocks_placed_by_their_local_knots_are_the_whole_basis():
    from scipy.interpolate import BSpline

    for n_ctrl, k in ((12, 3), (5, 3), (30, 2), (7, 5)):
        kk = bspline.effective_degree(n_ctrl, k)
        t = bspline.clamped_knots(n_ctrl, kk)
        per = tuple(np.random.default_rng(n_ctrl).integers(1, 9, n_ctrl - kk).tolist())
        us = []
        for j, n in enumerate(per):
            u = np.linspace(t[kk + j], t[kk + j + 1], n + 1)
            us.append(u if j == len(per) - 1 else u[:-1])
        ref = BSpline.design_matrix(np.concatenate(us), t, kk).toarray()
        np.testing.assert_allclose(bspline.span_basis(n_ctrl, k, per), ref, atol=1e-13)


def test_basis_caches_are_bounded_by_bytes():
    """The basis caches keep at most their byte budget, least recently used out first,
    and hand back a value bigger than the budget without keeping it; what they return
    is what the function computes."""
    from gaplan_mj.planner.bspline import bytes_lru

    calls = []

    @bytes_lru(10, max_bytes=2400)
    def full(key, n=100):
        calls.append(key)
        return np.full(n, float(key))  # 8 n bytes

    for key in (1, 2, 3):  # 800 bytes apiece: the three fit
        full(key)
    assert full.cache_info() == (3, 2400)
    full(1)  # used again: now the newest, so 2 is the least recently used
    full(4, 50)  # 400 more bytes: 2 goes
    assert full.cache_info() == (3, 2000)
    n = len(calls)
    assert (full(1)[0], full(3)[0], full(4, 50)[0]) == (1.0, 3.0, 4.0)
    assert len(calls) == n  # 1, 3 and 4 still cached
    assert full(2)[0] == 2.0 and calls[-1] == 2  # evicted: computed again
    big = full(5, 1000)  # 8000 bytes: over the budget, returned but not kept
    assert big.shape == (1000,) and big[0] == 5.0 and full.cache_info()[1] <= 2400
    full(5, 1000)
    assert calls.count(5) == 2
    full.cache_clear()
    assert full.cache_info() == (0, 0)


def test_a_basis_too_big_to_cache_is_decoded_through_csr(monkeypatch):
    """`evaluate` builds no dense basis bigger than a cache's budget (a validated 4000²
    path's would be 290 MB): there it decodes through the CSR basis, and the samples
    are the dense product's to rounding."""
    rng = np.random.default_rng(4)
    ctrl = rng.uniform(0.0, 200.0, (3, 402, 2))
    m = bspline.BASIS_CACHE_BYTES // (8 * 402) + 10  # just past the budget
    dense = bspline.design_matrix(np.linspace(0.0, 1.0, m), bspline.clamped_knots(402, 3), 3) @ ctrl

    def no_dense(*args):
        raise AssertionError(f"a dense basis {args} was built")

    monkeypatch.setattr(bspline, "basis_matrix", no_dense)
    got = bspline.evaluate(ctrl, 3, m)
    assert got.shape == (3, m, 2) and got.flags.c_contiguous
    np.testing.assert_allclose(got, dense, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(got[:, [0, -1]], ctrl[:, [0, -1]])  # clamped: the ends are S and G
