"""The generational GA loop shared by the path planner and the Rastrigin check."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import operators as op


@dataclass(frozen=True)
class GAConfig:
    """Operator choices and stopping rules. Widths and sigmas are in gene units.

    ``mutation_decay`` shrinks the Gaussian/uniform step geometrically so that it is
    ``mutation_decay`` times its start value at ``max_generations`` (1.0 keeps it fixed).
    ``tolerance`` is relative: the run has converged when the best fitness improved by
    less than ``tolerance * |best|`` over the last ``stall_generations``.
    """

    population: int = 40
    crossover_rate: float = 0.8
    mutation_rate: float = 0.1
    selection: str = "tournament"
    tournament_size: int = 2
    crossover: str = "single_point"
    blx_alpha: float = 0.5
    sbx_eta: float = 15.0
    mutation: str = "uniform"
    mutation_width: float = 0.5
    mutation_decay: float = 1.0
    nonuniform_b: float = 2.0
    elitism: int = 0
    max_generations: int = 300
    min_generations: int = 100
    stall_generations: int = 20
    tolerance: float = 1e-4
    time_budget_s: float | None = None
    block: int = 2


@dataclass
class GAResult:
    x_best: np.ndarray
    f_best: float
    X: np.ndarray
    F: np.ndarray
    generations: int
    evaluations: int
    stop_reason: str
    time_s: float
    history: dict[str, np.ndarray] = field(default_factory=dict)


Evaluate = Callable[[np.ndarray], np.ndarray]
OnGeneration = Callable[[int, np.ndarray, np.ndarray], None]


def _select(F: np.ndarray, n: int, cfg: GAConfig, rng: np.random.Generator) -> np.ndarray:
    if cfg.selection == "tournament":
        return op.select_tournament(F, n, cfg.tournament_size, rng)
    if cfg.selection == "roulette":
        return op.select_roulette(F, n, rng)
    if cfg.selection == "rank":
        return op.select_rank(F, n, rng)
    raise ValueError(f"selection {cfg.selection!r}")


def _cross(A, B, cfg: GAConfig, xl, xu, rng):
    if cfg.crossover == "single_point":
        return op.cross_single_point(A, B, cfg.crossover_rate, rng, block=cfg.block)
    if cfg.crossover == "blend":
        return op.cross_blend(A, B, cfg.crossover_rate, rng, alpha=cfg.blx_alpha)
    if cfg.crossover == "sbx":
        return op.cross_sbx(A, B, cfg.crossover_rate, rng, eta=cfg.sbx_eta, xl=xl, xu=xu)
    if cfg.crossover == "arithmetic":
        return op.cross_arithmetic(A, B, cfg.crossover_rate, rng)
    raise ValueError(f"crossover {cfg.crossover!r}")


def _mutate(X, gen: int, cfg: GAConfig, xl, xu, rng):
    scale = cfg.mutation_decay ** (gen / max(cfg.max_generations, 1))
    if cfg.mutation == "uniform":
        return op.mutate_uniform(X, cfg.mutation_rate, cfg.mutation_width * scale, xl, xu, rng)
    if cfg.mutation == "gaussian":
        return op.mutate_gaussian(X, cfg.mutation_rate, cfg.mutation_width * scale, xl, xu, rng)
    if cfg.mutation == "nonuniform":
        return op.mutate_nonuniform(X, cfg.mutation_rate, gen, cfg.max_generations, xl, xu, rng, b=cfg.nonuniform_b)
    raise ValueError(f"mutation {cfg.mutation!r}")


def _offspring(X: np.ndarray, F: np.ndarray, n_parents: int, n_child: int, gen: int, cfg: GAConfig, xl: np.ndarray,
               xu: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One generation's children ``(n_child, n_var)``: selection, crossover of
    consecutive parents, mutation."""
    P = X[_select(F, n_parents, cfg, rng)]
    C1, C2 = _cross(P[0::2], P[1::2], cfg, xl, xu, rng)
    C = np.empty_like(P)
    C[0::2], C[1::2] = C1, C2
    return _mutate(C[:n_child], gen, cfg, xl, xu, rng)


def _stop(gen: int, t0: float, deadline: float | None, cfg: GAConfig, best_so_far: list[float], f_best: float) -> str | None:
    """Why the run stops after generation ``gen``, or None to go on."""
    if gen >= cfg.max_generations:
        return "max_generations"
    now = time.perf_counter()
    if cfg.time_budget_s is not None and now - t0 >= cfg.time_budget_s:
        return "time_budget"
    if deadline is not None and now >= deadline:
        return "time_budget"
    if gen >= cfg.min_generations and gen >= cfg.stall_generations:
        past = best_so_far[-1 - cfg.stall_generations]
        if past - f_best <= cfg.tolerance * max(abs(f_best), 1e-12):
            return "converged"
    return None


def run_ga(
    evaluate: Evaluate,
    X0: np.ndarray,
    xl: np.ndarray,
    xu: np.ndarray,
    cfg: GAConfig,
    rng: np.random.Generator,
    *,
    F0: np.ndarray | None = None,
    on_generation: OnGeneration | None = None,
    deadline: float | None = None,
) -> GAResult:
    """Minimise ``evaluate`` from the initial population ``X0: (n_pop, n_var)``.

    ``evaluate`` maps ``(m, n_var) -> (m,)`` for any m. The best individual ever seen is
    returned even without elitism. ``on_generation(g, X, F)`` is called after each
    generation (g = 0 for the initial population).
    """
    t0 = time.perf_counter()
    X = np.array(X0, dtype=float)
    F = np.asarray(evaluate(X), float) if F0 is None else np.asarray(F0, float)
    evals = 0 if F0 is not None else len(X)
    n_pop = len(X)
    n_elite = min(cfg.elitism, n_pop - 1)
    n_child = n_pop - n_elite
    n_parents = n_child + (n_child % 2)
    i_best = int(np.argmin(F))
    x_best, f_best = X[i_best].copy(), float(F[i_best])
    hist: dict[str, list[float]] = {k: [] for k in ("best", "mean", "worst", "evaluations", "diversity", "best_so_far")}

    def record():
        hist["best"].append(float(F.min()))
        hist["mean"].append(float(F.mean()))
        hist["worst"].append(float(F.max()))
        hist["evaluations"].append(float(evals))
        hist["diversity"].append(float(X.std(axis=0).mean()))
        hist["best_so_far"].append(f_best)

    record()
    if on_generation:
        on_generation(0, X, F)
    gen = 0
    stop = "max_generations"
    while gen < cfg.max_generations:
        gen += 1
        C = _offspring(X, F, n_parents, n_child, gen, cfg, xl, xu, rng)
        FC = np.asarray(evaluate(C), float)
        evals += len(C)
        if n_elite:
            keep = np.argsort(F, kind="stable")[:n_elite]
            X = np.concatenate([X[keep], C])
            F = np.concatenate([F[keep], FC])
        else:
            X, F = C, FC
        i = int(np.argmin(F))
        if F[i] < f_best:
            x_best, f_best = X[i].copy(), float(F[i])
        record()
        if on_generation:
            on_generation(gen, X, F)
        why = _stop(gen, t0, deadline, cfg, hist["best_so_far"], f_best)
        if why is not None:
            stop = why
            break
    return GAResult(
        x_best=x_best, f_best=f_best, X=X, F=F, generations=gen, evaluations=evals,
        stop_reason=stop, time_s=time.perf_counter() - t0,
        history={k: np.asarray(v) for k, v in hist.items()},
    )
