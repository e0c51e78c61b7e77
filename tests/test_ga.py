"""GA operators' properties and the Rastrigin check (report §5.2, Table 1)."""

import numpy as np

from gaplan_mj.planner.ga import GAConfig, operators as op, run_ga


def rastrigin(X):
    return 10 * X.shape[1] + (X**2 - 10 * np.cos(2 * np.pi * X)).sum(axis=1)


def test_rastrigin_reaches_the_report_accuracy():
    rng = np.random.default_rng(0)
    xl, xu = np.full(2, -5.12), np.full(2, 5.12)
    cfg = GAConfig(population=40, crossover="sbx", mutation="gaussian", mutation_width=0.5, mutation_decay=1e-4,
                   mutation_rate=0.5, elitism=2, tournament_size=2, max_generations=300, min_generations=300, block=1)
    r = run_ga(rastrigin, rng.uniform(xl, xu, (40, 2)), xl, xu, cfg, rng)
    # report Table 1 reached f = 5.96e-5
    assert r.f_best < 1e-4 and np.abs(r.x_best).max() < 1e-3
    assert r.evaluations == 40 + 300 * 38


def test_same_seed_same_result():
    def once():
        rng = np.random.default_rng(7)
        xl, xu = np.full(4, -5.12), np.full(4, 5.12)
        return run_ga(rastrigin, rng.uniform(xl, xu, (20, 4)), xl, xu, GAConfig(population=20, max_generations=30, min_generations=30), rng)

    a, b = once(), once()
    np.testing.assert_array_equal(a.x_best, b.x_best)
    np.testing.assert_array_equal(a.history["mean"], b.history["mean"])


def test_single_point_cuts_at_waypoint_boundaries():
    rng = np.random.default_rng(0)
    A, B = np.zeros((500, 10)), np.ones((500, 10))
    C1, C2 = op.cross_single_point(A, B, 1.0, rng, block=2)
    for row in C1:
        cut = int(np.argmax(row > 0))
        assert cut % 2 == 0 and 2 <= cut <= 8 and (row[cut:] == 1).all() and (row[:cut] == 0).all()
    np.testing.assert_array_equal(C1 + C2, np.ones_like(C1))
    n1, _ = op.cross_single_point(A, B, 0.0, rng)
    assert (n1 == 0).all()


def test_sbx_and_arithmetic_preserve_the_parents_mean():
    rng = np.random.default_rng(1)
    A, B = rng.random((100, 6)), rng.random((100, 6))
    for C1, C2 in (op.cross_sbx(A, B, 1.0, rng, eta=5.0, gene_prob=1.0), op.cross_arithmetic(A, B, 1.0, rng)):
        np.testing.assert_allclose(C1 + C2, A + B, atol=1e-12)


def test_blend_range():
    rng = np.random.default_rng(2)
    A, B = np.zeros((2000, 1)), np.ones((2000, 1))
    C1, _ = op.cross_blend(A, B, 1.0, rng, alpha=0.5)
    assert C1.min() >= -0.5 and C1.max() <= 1.5 and C1.min() < -0.4 and C1.max() > 1.4


def test_selection_pressure():
    rng = np.random.default_rng(3)
    F = np.arange(10.0)
    assert (op.select_tournament(F, 100, 10_000, rng) == 0).all()  # huge tournament: always the best
    r = op.select_rank(F, 100_000, rng)
    share = np.bincount(r, minlength=10) / r.size
    # linear ranking with pressure 2: weights 2 .. 0 -> best 2/10, worst ~0
    assert abs(share[0] - 0.2) < 0.01 and share[-1] < 0.001
    w = op.select_roulette(F, 100_000, rng)
    assert np.bincount(w, minlength=10)[0] > np.bincount(w, minlength=10)[5]


def test_mutation_rates_and_widths():
    rng = np.random.default_rng(4)
    X = np.zeros((1000, 10))
    xl, xu = np.full(10, -1.0), np.full(10, 1.0)
    U = op.mutate_uniform(X, 0.1, 0.5, xl, xu, rng)
    assert abs((U != 0).mean() - 0.1) < 0.01 and np.abs(U).max() <= 0.5
    N = op.mutate_nonuniform(X, 1.0, 99, 100, xl, xu, rng)
    assert np.abs(N).max() < 0.05  # late generations: tiny steps
