"""How a sweep scales with workers: the same sweep on 1 and on 2 workers, side by side.

    python scripts/bench_sweep.py                       # scenarios/sweeps/planners.yaml, 3 pairs
    python scripts/bench_sweep.py --reps 5 --workers 1,2 --out docs/results/bench_sweep.json

Each run is the whole command a user types (``gaplan-sweep SWEEP --workers N``, a fresh
process, its output folder new), timed from outside; the two worker counts alternate
within a pair (1 then 2, then 2 then 1) so a busy spell of a shared machine falls on
both. The speed-up is the median over pairs of t(1 worker) / t(N workers), and each
pair's lines are checked equal (what the wall clock decides left out): more workers,
the same results.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import tempfile
from pathlib import Path

from gaplan_mj.benchmark import timed_process
from gaplan_mj.sweep.runner import read_lines
from gaplan_mj.sweep.trial import comparable

ROOT = Path(__file__).resolve().parents[1]


def _run(sweep: Path, workers: int, out: Path) -> tuple[float, list[dict]]:
    cmd = [sys.executable, "-m", "gaplan_mj.sweep.cli", str(sweep), "--workers", str(workers), "--out", str(out), "--quiet"]
    wall, _, rc = timed_process(cmd)
    if rc != 0:
        raise SystemExit(f"bench_sweep: {' '.join(cmd)} exited {rc}")
    lines = sorted((comparable(x) for x in read_lines(out / "trials.jsonl")), key=lambda d: d["trial"]["id"])
    return wall, lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sweep", type=Path, default=ROOT / "scenarios" / "sweeps" / "planners.yaml")
    ap.add_argument("--reps", type=int, default=3, help="pairs of runs (default 3)")
    ap.add_argument("--workers", default="1,2", help="the two worker counts, base first (default 1,2)")
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "bench_sweep.json")
    args = ap.parse_args(argv)
    w_base, w_many = (int(x) for x in args.workers.split(","))
    pairs = []
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        for rep in range(args.reps):
            order = (w_base, w_many) if rep % 2 == 0 else (w_many, w_base)
            got = {}
            for w in order:
                got[w] = _run(args.sweep, w, Path(tmp) / f"r{rep}-w{w}")
                print(f"pair {rep + 1}/{args.reps}: {w} worker(s) {got[w][0]:.1f} s, {len(got[w][1])} lines", flush=True)
            same = got[w_base][1] == got[w_many][1]
            pairs.append({"t_base_s": round(got[w_base][0], 3), "t_many_s": round(got[w_many][0], 3),
                          "speedup": round(got[w_base][0] / got[w_many][0], 4), "lines": len(got[w_base][1]), "same_lines": same})
            if not same:
                print("bench_sweep: the two runs' lines differ", file=sys.stderr)
    res = {"sweep": str(args.sweep.relative_to(ROOT) if args.sweep.is_relative_to(ROOT) else args.sweep), "workers": [w_base, w_many],
           "reps": args.reps, "pairs": pairs,
           "median_t_base_s": statistics.median(p["t_base_s"] for p in pairs), "median_t_many_s": statistics.median(p["t_many_s"] for p in pairs),
           "median_speedup": statistics.median(p["speedup"] for p in pairs), "all_lines_same": all(p["same_lines"] for p in pairs),
           "machine": {"cpus": __import__("os").cpu_count(), "python": platform.python_version(), "node": platform.node()},
           "command": "python scripts/bench_sweep.py " + " ".join(argv if argv is not None else sys.argv[1:])}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=1) + "\n")
    print(f"median over {args.reps} pairs: {w_base} worker(s) {res['median_t_base_s']:.1f} s, {w_many} workers {res['median_t_many_s']:.1f} s, "
          f"speed-up {res['median_speedup']:.2f}x; lines the same in every pair: {res['all_lines_same']}; wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
