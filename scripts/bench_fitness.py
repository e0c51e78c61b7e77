"""Vectorised fitness against a straightforward per-individual loop (planner issue).

    python scripts/bench_fitness.py [--scenario s3] [--repeats 3]

Replays the batches one `seed`-preset run evaluates through both the vectorised
`PathFitness` and `fitness_loop`, side by side in one process, and prints the medians
and their ratio: ``ga`` for the GA's own 12,040 evaluations (the report's 40 + 300 x
40), ``init`` for as many of the random-initialisation candidates before them (long
random paths: per-sample work dominates and the loop's overhead matters less).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

from gaplan_mj.config import load_scenario
from gaplan_mj.planner.fitness import PathFitness, fitness_loop
from gaplan_mj.planner.search import plan
from gaplan_mj.planner.problem import build_problem

ROOT = Path(__file__).resolve().parents[1]


def capture(scenario: str):
    """Every batch one `seed`-preset run evaluates: ``(init genes, GA genes)``."""
    scn = load_scenario(ROOT / "scenarios" / f"{scenario}.yaml", ["planner.preset=seed"])
    pb = build_problem(scn)
    batches: list[np.ndarray] = []
    orig = PathFitness.__call__

    def spy(self, genes):
        batches.append(np.array(genes))
        return orig(self, genes)

    PathFitness.__call__ = spy
    try:
        r = plan(pb, scn.planner, np.random.default_rng(scn.planner.seed), keep_population=False)
    finally:
        PathFitness.__call__ = orig
    X = np.concatenate(batches)
    n_ga = scn.planner.population + r.generations * scn.planner.population  # the GA's own: 40 + 300 x 40
    return pb, scn, X[: len(X) - n_ga], X[len(X) - n_ga :]


def compare(fit, X, n_pop, repeats):
    batches = np.array_split(X, max(1, len(X) // n_pop))
    tv, tl = [], []
    for _ in range(repeats):
        t = time.perf_counter()
        Fv = np.concatenate([fit(b) for b in batches])
        tv.append(time.perf_counter() - t)
        t = time.perf_counter()
        Fl = np.concatenate([fitness_loop(fit, b)[:, 0] for b in batches])
        tl.append(time.perf_counter() - t)
    v, lo = statistics.median(tv), statistics.median(tl)
    return {
        "evaluations": int(len(X)), "vectorised_s": v, "loop_s": lo, "speedup": lo / v,
        "evals_per_s_vectorised": len(X) / v, "evals_per_s_loop": len(X) / lo,
        # a penetration shorter than one sample step can fall between one sampling's
        # samples and not the other's: count how often the two disagree on feasibility
        "feasibility_disagreements": int(((Fv < fit.alpha_m) != (Fl < fit.alpha_m)).sum()),
        "max_rel_length_diff": float(np.max(np.abs(fitness_loop(fit, X[:200])[:, 1] - fit.terms(X[:200])["length"]) / fit.terms(X[:200])["length"])),
    }


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="s3")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    pb, scn, X_init, X_ga = capture(args.scenario)
    fit = PathFitness(pb, X_ga.shape[1] // 2, scn.planner)
    res = {
        "scenario": args.scenario, "population": scn.planner.population,
        "ga": compare(fit, X_ga, scn.planner.population, args.repeats),
        "init": compare(fit, X_init[: len(X_ga)], scn.planner.population, args.repeats),
    }
    print(json.dumps(res, indent=1))
    if args.out:
        args.out.write_text(json.dumps(res, indent=1))
    return res


if __name__ == "__main__":
    main()
