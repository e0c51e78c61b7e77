"""Simulation speed of this checkout against another, side by side: each case is driven
in a fresh process by A (this checkout) and B (``--base``, the ``src`` folder of another
checkout, e.g. a ``git worktree`` of the commit before a change), in turn A B A B ...,
and the real-time factors (simulated over wall seconds of `simulate` alone) are
compared pair by pair, so a machine whose speed drifts moves both.

    git worktree add /tmp/base <commit>
    python scripts/bench_sim_ab.py --base /tmp/base/src [--reps 3] [--cases s1,s2,s3,s1:p_leader]

Prints, per case, the median RTF of A and B and the median of the pair ratios A/B;
writes them to ``--out`` (default runs/bench_sim_ab.json). A case is ``scenario`` or
``scenario:controller``; recording off, planning excluded.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, time
import numpy as np
from gaplan_mj.config import load_scenario
try:
    from gaplan_mj.planner.search import plan
    from gaplan_mj.planner.problem import build_problem
except ImportError:  # before the drive-stack issue's folders
    from gaplan_mj.planner import plan
    from gaplan_mj.problem import build_problem
from gaplan_mj.sim import simulate
path, kind = sys.argv[1], sys.argv[2]
scn = load_scenario(path, [f"controller.type={kind}"])
pb = build_problem(scn)
pr = plan(pb, scn.planner, np.random.default_rng(scn.planner.seed), keep_population=False)
t = time.perf_counter()
r = simulate(scn, pb.cspace, pr.path_xy_m, pb.goal_xy_m)
wall = time.perf_counter() - t
print(json.dumps({"status": r.status, "sim_s": r.sim_time_s, "wall_s": wall, "rtf": r.sim_time_s / wall}))
"""


def once(src: Path, case: str) -> dict:
    name, _, kind = case.partition(":")
    env = dict(os.environ, PYTHONPATH=str(src))
    out = subprocess.run([sys.executable, "-c", CHILD, str(ROOT / "scenarios" / f"{name}.yaml"), kind or "pid"],
                         env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, required=True, help="the src folder of the checkout to compare against")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--cases", default="s1,s2,s3,s1:p_leader,s2:p_leader,s3:p_leader")
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_sim_ab.json")
    a = ap.parse_args()
    res = {}
    for case in a.cases.split(","):
        A, B = [], []
        for _ in range(a.reps):
            A.append(once(ROOT / "src", case))
            B.append(once(a.base, case))
        ratio = statistics.median(x["rtf"] / y["rtf"] for x, y in zip(A, B))
        res[case] = {"rtf_A": statistics.median(x["rtf"] for x in A), "rtf_B": statistics.median(y["rtf"] for y in B),
                     "ratio_A_over_B": ratio, "status_A": A[0]["status"], "status_B": B[0]["status"],
                     "sim_s_A": A[0]["sim_s"], "sim_s_B": B[0]["sim_s"]}
        print(f"{case}: A {res[case]['rtf_A']:.1f}x, B {res[case]['rtf_B']:.1f}x, A/B {ratio:.3f} (median of {a.reps} pairs)", flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps({"base": str(a.base), "reps": a.reps, "cases": res}, indent=1) + "\n")


if __name__ == "__main__":
    main()
