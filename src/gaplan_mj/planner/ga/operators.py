"""GA operators for minimisation, each a pure function of arrays and a Generator.

Shapes: a population ``X: (n_pop, n_var)``, fitness ``F: (n_pop,)`` (lower is better),
parents ``A, B: (n_pairs, n_var)``, bounds ``xl, xu: (n_var,)``.
"""

from __future__ import annotations

import numpy as np

# ------------------------------------------------------------------ selection


def select_tournament(F: np.ndarray, n: int, k: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` indices, each the fittest of ``k`` drawn uniformly with replacement."""
    cand = rng.integers(0, len(F), size=(n, k))
    return cand[np.arange(n), np.argmin(F[cand], axis=1)]


def select_roulette(F: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Fitness-proportionate selection for minimisation: weight ``max(F) - F_i`` plus a
    small floor so the worst individual keeps a non-zero chance."""
    w = F.max() - F
    span = float(w.max())
    w = w + (1e-3 * span if span > 0 else 1.0)
    return rng.choice(len(F), size=n, p=w / w.sum())


def select_rank(F: np.ndarray, n: int, rng: np.random.Generator, pressure: float = 2.0) -> np.ndarray:
    """Linear ranking (Baker): the best has weight ``pressure``, the worst ``2 - pressure``."""
    m = len(F)
    ranks = np.empty(m)
    ranks[np.argsort(F, kind="stable")] = np.arange(m)  # 0 = best
    w = pressure - (2 * pressure - 2) * ranks / max(m - 1, 1)
    w = np.maximum(w, 1e-12)
    return rng.choice(m, size=n, p=w / w.sum())


# ------------------------------------------------------------------ crossover


def _crossed(n_pairs: int, rate: float, rng: np.random.Generator) -> np.ndarray:
    return rng.random(n_pairs) < rate


def cross_single_point(A, B, rate, rng, block: int = 2):
    """Single-point crossover (report Fig. 2) with the cut at a waypoint boundary
    (a multiple of ``block`` genes), so no waypoint is split between parents."""
    n_pairs, n_var = A.shape
    C1, C2 = A.copy(), B.copy()
    n_blocks = n_var // block
    if n_blocks < 2:
        return C1, C2
    do = _crossed(n_pairs, rate, rng)
    cut = rng.integers(1, n_blocks, size=n_pairs) * block
    right = np.arange(n_var)[None, :] >= cut[:, None]
    swap = right & do[:, None]
    C1[swap], C2[swap] = B[swap], A[swap]
    return C1, C2


def cross_blend(A, B, rate, rng, alpha: float = 0.5):
    """BLX-alpha: each child gene uniform in ``[min - alpha d, max + alpha d]``."""
    lo, hi = np.minimum(A, B), np.maximum(A, B)
    d = hi - lo
    lo, hi = lo - alpha * d, hi + alpha * d
    C1 = lo + rng.random(A.shape) * (hi - lo)
    C2 = lo + rng.random(A.shape) * (hi - lo)
    do = _crossed(len(A), rate, rng)[:, None]
    return np.where(do, C1, A), np.where(do, C2, B)


def cross_sbx(A, B, rate, rng, eta: float = 15.0, xl=None, xu=None, gene_prob: float = 0.5):
    """Simulated binary crossover (Deb & Agrawal 1995), unbounded spread form with
    clipping; each gene of a crossed pair takes part with ``gene_prob``."""
    u = rng.random(A.shape)
    beta = np.where(u <= 0.5, (2 * u) ** (1 / (eta + 1)), (1 / (2 * (1 - u))) ** (1 / (eta + 1)))
    mean, half = 0.5 * (A + B), 0.5 * (B - A)
    C1, C2 = mean - beta * half, mean + beta * half
    # Swap children gene-wise half of the time, as pymoo does, so children are unbiased.
    flip = rng.random(A.shape) < 0.5
    C1, C2 = np.where(flip, C2, C1), np.where(flip, C1, C2)
    take = (rng.random(A.shape) < gene_prob) & _crossed(len(A), rate, rng)[:, None]
    C1, C2 = np.where(take, C1, A), np.where(take, C2, B)
    if xl is not None:
        C1, C2 = np.clip(C1, xl, xu), np.clip(C2, xl, xu)
    return C1, C2


def cross_arithmetic(A, B, rate, rng):
    """Whole arithmetic crossover: ``c1 = l A + (1 - l) B``, ``c2 = (1 - l) A + l B``, ``l ~ U(0, 1)`` per pair."""
    lam = rng.random((len(A), 1))
    do = _crossed(len(A), rate, rng)[:, None]
    C1, C2 = lam * A + (1 - lam) * B, (1 - lam) * A + lam * B
    return np.where(do, C1, A), np.where(do, C2, B)


# ------------------------------------------------------------------ mutation


def mutate_uniform(X, rate, width, xl, xu, rng):
    """Each gene with probability ``rate`` moves by ``U(-width, +width)`` (EO's
    eoUniformMutation), then is clipped to the bounds."""
    hit = rng.random(X.shape) < rate
    step = rng.uniform(-1.0, 1.0, X.shape) * width
    return np.clip(np.where(hit, X + step, X), xl, xu)


def mutate_gaussian(X, rate, sigma, xl, xu, rng):
    """Each gene with probability ``rate`` moves by ``N(0, sigma^2)``, clipped."""
    hit = rng.random(X.shape) < rate
    return np.clip(np.where(hit, X + rng.normal(0.0, 1.0, X.shape) * sigma, X), xl, xu)


def mutate_nonuniform(X, rate, generation, max_generations, xl, xu, rng, b: float = 2.0):
    """Michalewicz's non-uniform mutation: the step towards a bound shrinks as
    ``1 - r^((1 - g/G)^b)``, so search narrows as generations pass."""
    hit = rng.random(X.shape) < rate
    frac = (1.0 - min(generation / max(max_generations, 1), 1.0)) ** b
    shrink = 1.0 - rng.random(X.shape) ** frac
    up = rng.random(X.shape) < 0.5
    Y = np.where(up, X + (xu - X) * shrink, X - (X - xl) * shrink)
    return np.clip(np.where(hit, Y, X), xl, xu)
