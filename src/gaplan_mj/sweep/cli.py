"""``gaplan-sweep`` and ``gaplan-tune``: the batch command lines of CONTRACT §1. Thin:
parse, load, call the runner, the report or the study, print, exit.

    gaplan-sweep SWEEP.yaml [--workers N] [--ray auto|ADDRESS] [--out DIR] [--resume] [--quiet]
    gaplan-sweep report DIR [--out DIR]
    gaplan-tune TUNE.yaml [--workers N] [--out DIR] [--trials N] [--quiet]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..exceptions import ConfigError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line and exit 2, like every bad input
        self.exit(2, f"{self.prog}: error: {message}\n")


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number of worker processes") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{n} workers: give at least 1")
    return n


def sweep_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="gaplan-sweep", description="Run every trial of a sweep file (one JSON line each), or report on a sweep's output.")
    p.add_argument("sweep", type=Path, help="sweep YAML (CONTRACT §1, 'Batch runs'); or 'report DIR'")
    p.add_argument("--workers", type=_workers, help="worker processes (default: the CPU count; with --ray auto, the local Ray's CPUs)")
    p.add_argument("--ray", metavar="auto|ADDRESS", help="run the trials as Ray tasks: 'auto' a local Ray, else a cluster's address")
    p.add_argument("--out", type=Path, help="output folder (default runs/sweeps/<sweep name>)")
    p.add_argument("--resume", action="store_true", help="skip the trials already in the output folder")
    p.add_argument("--quiet", action="store_true", help="no progress bar or table")
    return p


def report_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="gaplan-sweep report", description="Tables, plots and OMPL benchmark logs of a sweep's trials.jsonl.")
    p.add_argument("dir", type=Path, help="a sweep's output folder")
    p.add_argument("--out", type=Path, help="where to write report.md, the plots and logs (default: DIR)")
    return p


def _err(prog: str, exc: Exception) -> int:
    print(f"{prog}: error: {exc}", file=sys.stderr)
    return 2


def _report_main(argv: list[str]) -> int:
    from .report import write_report

    args = report_parser().parse_args(argv)
    try:
        files, text = write_report(args.dir, args.out)
    except ConfigError as exc:
        return _err("gaplan-sweep report", exc)
    print(text)
    print(f"wrote {', '.join(str(f) for f in files)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] == "report":
        return _report_main(argv[1:])
    args = sweep_parser().parse_args(argv)
    from .engines import PoolEngine, RayEngine
    from .runner import run_sweep
    from .spec import load_sweep

    try:
        spec = load_sweep(args.sweep)
        engine = RayEngine(args.ray, args.workers) if args.ray else PoolEngine(args.workers or os.cpu_count() or 1)
        out_dir = args.out or Path("runs") / "sweeps" / spec.name
        if out_dir.exists() and not out_dir.is_dir():
            raise ConfigError(f"--out {out_dir}: is a file; give a folder")
        res = run_sweep(spec, engine, out_dir, resume=args.resume, quiet=args.quiet)
    except ConfigError as exc:
        return _err("gaplan-sweep", exc)
    except KeyboardInterrupt:
        print("gaplan-sweep: interrupted before any trial started", file=sys.stderr)
        return 130
    msg = (f"gaplan-sweep: {res.ran} trials run, {res.skipped} already done, of {res.total}, in {res.wall_s:.1f} s on "
           f"{engine.workers} {engine.name} worker{'s' if engine.workers != 1 else ''}; {dict(sorted(res.statuses.items(), key=str))}; "
           f"lines in {res.out_dir / 'trials.jsonl'}")
    if res.interrupted:
        print(f"{msg}\ngaplan-sweep: interrupted; --resume finishes the other {res.total - res.skipped - res.ran}", file=sys.stderr)
        return 130
    if not args.quiet:
        print(msg)
    bad = res.statuses.get("error", 0)
    return 1 if bad else 0


def tune_main(argv: list[str] | None = None) -> int:
    p = _Parser(prog="gaplan-tune", description="An Optuna study (TPE, SQLite storage shared by the workers) over planner keys.")
    p.add_argument("tune", type=Path, help="tune YAML (README, 'Tuning')")
    p.add_argument("--workers", type=_workers, default=1, help="processes optimising the same study (default 1)")
    p.add_argument("--out", type=Path, help="output folder (default runs/tune/<name>)")
    p.add_argument("--trials", type=int, help="overrides the file's 'trials'")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    from .tune import load_tune, run_study

    try:
        spec = load_tune(args.tune, n_trials=args.trials)
        out_dir = args.out or Path("runs") / "tune" / spec.name
        res = run_study(spec, out_dir, workers=args.workers, quiet=args.quiet)
    except ConfigError as exc:
        return _err("gaplan-tune", exc)
    except KeyboardInterrupt:
        print("gaplan-tune: interrupted; the study so far is in its SQLite storage (run again to go on)", file=sys.stderr)
        return 130
    print(res.text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
