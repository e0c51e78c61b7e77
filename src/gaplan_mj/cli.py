"""``gaplan-run`` / ``scripts/run_scenario.py``: the command line of CONTRACT §1. Thin:
parse, load, call `gaplan_mj.run.run`, print, exit."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .exceptions import ConfigError

PROG = "gaplan-run"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line and exit 2, like every bad input
        self.exit(2, f"{PROG}: error: {message}\n")


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description="Plan a path with the GA + B-spline planner and drive an AmigoBot along it in MuJoCo.")
    p.add_argument("scenario", type=Path, help="scenario YAML (CONTRACT §2)")
    p.add_argument("--out", type=Path, help="rerun recording to write (default runs/<name>.rrd)")
    p.add_argument("--summary", type=Path, help="summary JSON (default runs/<name>.json)")
    p.add_argument("--seed", type=int, help="overrides planner.seed")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="dotted override, value parsed as YAML (repeatable)")
    p.add_argument("--no-sim", action="store_true", help="plan only")
    p.add_argument("--no-rrd", action="store_true", help="write no recording")
    p.add_argument("--spawn", action="store_true", help="also stream to a live rerun viewer")
    p.add_argument("--export-mjcf", type=Path, metavar="PATH.xml", help="also write the compiled MuJoCo scene")
    p.add_argument("--viewer", action="store_true", help="watch the run in MuJoCo's viewer (needs a display)")
    p.add_argument("--quiet", action="store_true", help="no progress bars or table")
    p.add_argument("--no-pictures", action="store_true", help="skip the two PNG pictures")
    p.add_argument("--no-cache", action="store_true",
                   help="build the C-space without reading or writing the on-disk cache ($GAPLAN_CACHE_DIR, else ~/.cache/gaplan_mj/cspace)")
    return p


def _table(out) -> str:
    s = out.summary
    rows = [("status", s["status"])]
    pl = s.get("plan")
    if pl:
        rows += [
            ("path length", f"{pl['length_m']:.3f} m   (fitness {pl['fitness']:.2f} cells)" if pl["fitness"] is not None else f"{pl['length_m']:.3f} m"),
            ("generations / evaluations", f"{pl['generations']} / {pl['evaluations']}   (stop: {pl['stop_reason']})"),
            ("plan time", f"{pl['time_s']:.3f} s   ({pl['n_waypoints']} waypoints, degree {pl['degree']})"),
            ("min clearance (plan)", f"{pl['min_clearance_m']:.3f} m"),
        ]
    sm = s.get("sim")
    if sm:
        rt = "-" if sm["reach_time_s"] is None else f"{sm['reach_time_s']:.2f} s"
        rows += [
            ("reach time / minimum", f"{rt} / {sm['min_time_s']:.2f} s"),
            ("crosstrack max / RMS", f"{sm['max_crosstrack_m']:.4f} / {sm['rms_crosstrack_m']:.4f} m"),
            ("collisions", str(sm["collisions"])),
            ("final distance to goal", f"{sm['final_distance_m']:.3f} m   (odometry drift {sm['odometry_drift_m']:.3f} m)"),
            ("pose error max / final", f"{sm['max_pose_error_m']:.4f} / {sm['pose_error_m']:.4f} m"
             + (f"   (sonar EKF, wheel scales {sm['localisation']['wheel_scales'][0]:.3f} / {sm['localisation']['wheel_scales'][1]:.3f})"
                if sm.get("localisation") else "")),
            *([("replans", f"{sm['replans']} (at {', '.join(f'{t:.2f}' for t in sm['replan_times_s'])} s)")] if sm["replans"] else []),
            *[("event", e) for e in sm["events"][:12]],
            ("simulation", f"{sm['sim_time_s']:.1f} s simulated in {sm['wall_time_s']:.2f} s ({sm['realtime_factor']:.0f}x real time)"),
        ]
    w = max(len(k) for k, _ in rows)
    lines = [f"  {k.ljust(w)}  {v}" for k, v in rows]
    lines += [f"  {'wrote'.ljust(w)}  {', '.join(str(f) for f in out.files)}"]
    return "\n".join(lines)


def _check_writable(path: Path) -> None:
    """Raise `ConfigError` unless ``path``'s folder exists or can be made and is writable:
    found before planning, not after a minute of it."""
    import os

    folder = path.parent if str(path.parent) else Path(".")
    probe = folder
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise ConfigError(f"{path}: cannot write there ({probe} is not a writable folder)")


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    from .config import load_scenario
    from .grid.cache import default_dir
    from .planner.problem import build_problem
    from .run import RunOptions, run

    overrides = list(args.set)
    if args.seed is not None:
        overrides.append(f"planner.seed={args.seed}")
    try:
        scn = load_scenario(args.scenario, overrides)
        problem = build_problem(scn, cache_dir=None if args.no_cache else default_dir())
        rrd = None if args.no_rrd else (args.out or Path("runs") / f"{scn.name}.rrd")
        summary = args.summary or Path("runs") / f"{scn.name}.json"
        for p in (rrd, summary, args.export_mjcf):
            if p is not None and p.exists() and p.is_dir():
                raise ConfigError(f"{p}: is a folder; give a file path")
            if p is not None:
                _check_writable(p)
        text = args.scenario.read_text(errors="replace")
    except ConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted before anything was written", file=sys.stderr)
        return 130
    opts = RunOptions(rrd=rrd, summary=summary, no_sim=args.no_sim, spawn=args.spawn, export_mjcf=args.export_mjcf,
                      viewer=args.viewer, quiet=args.quiet, pictures=not args.no_pictures)
    try:
        out = run(scn, text, opts, problem=problem)
    except OSError as exc:  # a disk that fills or a folder that goes away mid-run
        print(f"{PROG}: error: could not write the outputs: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(_table(out))
    if out.status in ("no_path", "plan_failed"):
        msg = out.summary["plan"]["message"] if out.summary.get("plan") else out.status
        print(f"{PROG}: {out.status}: {msg}", file=sys.stderr)
    return out.exit_code


if __name__ == "__main__":
    raise SystemExit(main())
