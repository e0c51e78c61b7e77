"""The minimum-time profile: the vectorised passes against the plain loop, the batch
against the single-path profile, closed forms, and the tight-bend report."""

import math

import numpy as np
import pytest

from gaplan_mj.nav import profile as tj

LIM = tj.Limits()


def loop_passes(cap, ds, lim):
    """The textbook forward-backward pass, one sample at a time (the reference)."""
    v = cap.copy()
    v[0] = 0.0
    for i in range(1, len(v)):
        v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + 2 * lim.accel * ds[i - 1]))
    v[-1] = 0.0
    for i in range(len(v) - 2, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2 * lim.decel * ds[i]))
    return v


def test_cumulative_minimum_passes_equal_the_loop():
    rng = np.random.default_rng(0)
    cap = rng.uniform(0.05, 0.75, size=(400, 3))
    ds = rng.uniform(0.001, 0.03, size=(399, 3))
    v = tj.speed_passes(cap, ds, LIM)
    for j in range(3):
        np.testing.assert_allclose(v[:, j], loop_passes(cap[:, j].copy(), ds[:, j], LIM), rtol=1e-12, atol=1e-12)


def test_straight_line_time_is_the_trapezoid_closed_form():
    # 5 m from rest to rest: accelerate at 0.3 to 0.75 m/s (0.9375 m), cruise, brake at 0.75 (0.375 m)
    L = 5.0
    t_exact = 0.75 / 0.3 + 0.75 / 0.75 + (L - 0.75**2 / 0.6 - 0.75**2 / 1.5) / 0.75
    xy = np.column_stack([np.linspace(0, L, 11), np.zeros(11)])
    assert tj.profile(xy, LIM).min_time_s == pytest.approx(t_exact, rel=2e-3)
    assert tj.min_time_batch(xy[:, :1], xy[:, 1:], LIM)[0] == pytest.approx(t_exact, rel=2e-3)


def test_a_circle_is_driven_at_the_rotational_limit():
    # radius 0.5 m: w_max * R = 0.435 m/s, sqrt(lat * R) = 0.387 m/s -> the lateral limit binds
    R, th = 0.5, np.linspace(0, 3 * math.pi, 3000)
    xy = R * np.column_stack([np.cos(th), np.sin(th)])
    p = tj.profile(xy, LIM)
    mid = p.v_mps[len(p.v_mps) // 3 : 2 * len(p.v_mps) // 3]
    np.testing.assert_allclose(mid, math.sqrt(LIM.lat_accel * R), rtol=5e-3)


def test_batch_equals_profile_and_padding_adds_nothing():
    th = np.linspace(0, math.pi / 2, 200)
    bend = np.vstack([np.column_stack([np.linspace(0, 2, 100), np.zeros(100)]),
                      np.column_stack([2 + 0.3 * np.sin(th), 0.3 - 0.3 * np.cos(th)])[1:],
                      np.column_stack([np.full(100, 2.3), np.linspace(0.3, 3.0, 100)])[1:]])
    line = np.column_stack([np.linspace(0, 7, 300), np.zeros(300)])
    n = max(len(bend), len(line))
    cols = [np.vstack([c, np.repeat(c[-1:], n - len(c), axis=0)]) for c in (bend, line)]
    X = np.column_stack([c[:, 0] for c in cols])
    Y = np.column_stack([c[:, 1] for c in cols])
    both = tj.min_time_batch(X, Y, LIM)
    alone = [tj.min_time_batch(c[:, :1], c[:, 1:], LIM)[0] for c in cols]
    # a short path beside a long one: only the last 5 cm's one-sided differences differ
    np.testing.assert_allclose(both, alone, rtol=5e-4)
    assert both[0] == pytest.approx(tj.profile(bend, LIM).min_time_s, rel=1e-3)


def test_resample_batch_keeps_each_path_and_its_step():
    t = np.linspace(0, 1, 50)
    x, y = np.column_stack([t, 2 * t]), np.zeros((50, 2))
    xr, yr, ds = tj.resample_batch(x, y, 0.1)
    np.testing.assert_allclose(xr[:11, 0], np.arange(11) * 0.1, atol=1e-12)
    np.testing.assert_allclose(xr[:, 1], np.arange(21) * 0.1, atol=1e-12)
    assert xr[11:, 0].max() - 1.0 < 1e-5  # the short path creeps on past its end by nothing


def test_tight_bends_names_the_corner_and_its_radius():
    th = np.linspace(0, math.pi / 2, 100)
    r = 0.1  # tighter than 0.15 m
    xy = np.vstack([np.column_stack([np.linspace(0, 1, 50), np.zeros(50)]),
                    np.column_stack([1 + r * np.sin(th), r - r * np.cos(th)])[1:],
                    np.column_stack([np.full(50, 1 + r), np.linspace(r, 1, 50)])[1:]])
    bends = tj.tight_bends(tj.profile(xy))
    assert len(bends) == 1
    assert bends[0]["radius_m"] == pytest.approx(r, rel=0.1)
    assert np.hypot(bends[0]["xy_m"][0] - 1 - r * math.sin(math.pi / 4), bends[0]["xy_m"][1] - r * (1 - math.cos(math.pi / 4))) < 0.05
    wide = np.vstack([xy[:50], np.column_stack([1 + 0.3 * np.sin(th), 0.3 - 0.3 * np.cos(th)])[1:]])
    assert tj.tight_bends(tj.profile(wide)) == []


@pytest.mark.parametrize("size", [1, 2, 5, 6])
def test_moving_mean_is_ndimages_uniform_filter(size):
    from scipy.ndimage import uniform_filter1d

    a = np.random.default_rng(size).normal(size=(40, 3))
    np.testing.assert_allclose(tj.moving_mean(a, size), uniform_filter1d(a, size, axis=0, mode="nearest"), atol=1e-12)
