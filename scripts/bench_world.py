"""People crossing the robot's path as it passes: success, collision and timeout rates,
separation and the time lost, on s1-s3.

    python scripts/bench_world.py                          # 10 seeds, 1 and 3 walkers, s1-s3
    python scripts/bench_world.py --seeds 20 --walkers 1,3,5 --out FILE
    python scripts/bench_world.py --scenarios s1,s2,s3,depot_30m,linorobot_lab --map-error off,on

``--map-error on`` compiles every run's scene (the empty-world run's too) from the map
perturbed by ``world.map_error``'s defaults (walls shifted up to 3 cm, 20 unmapped
clutter boxes; seed 0). The 0-walker row is that one empty-world run per scenario,
from which the time lost is measured.

For each scenario the path is planned once (its own seed) and its minimum-time profile
says when the robot should be where. Each walker crosses the path at a point drawn
uniformly between 20 % and 80 % of its length, at right angles, at 0.5-1.2 m/s, timed
to be on the path when the robot is due there (+-1 s). It waits 0.8-1.5 m off the path
(a point without that room on either side is drawn again) and crosses as far as the
walls let it, up to 1.5 m; where the far side has no room to stand clear of the path
it steps back again (a person stepping into a corridor and out). Seeded, so a row is
the same every time. Scripted
walkers ignore the robot (MRPB's actors do), so some crossings cannot be avoided by any
robot that keeps to its path; a walker walking into the robot standing still is counted
apart. Writes ``docs/results/bench_world.json`` and prints a Markdown table.

Every run is a trial of the sweep engine (`gaplan_mj.sweep`): the CLI's run, on a pool of
``--workers`` processes, its outcome read from the run's summary.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
from pathlib import Path

import numpy as np

from gaplan_mj.config import load_scenario
from gaplan_mj.nav.profile import limits_from, profile
from gaplan_mj.planner.problem import build_problem
from gaplan_mj.planner.search import plan
from gaplan_mj.sweep.engines import run_all

ROOT = Path(__file__).resolve().parents[1]
SC = ROOT / "scenarios"
OUT = ROOT / "docs" / "results" / "bench_world.json"
HALF_M = 1.5
#: A walker's ends are at least this far from the path [m]: standing there, it leaves
#: the robot's disc room to pass (0.18 + 0.25 m, and a margin).
MIN_HALF_M = 0.8
MAP_ERROR = "world.map_error={wall_shift_m: 0.03, clutter: 20, seed: 0}"


def crossings(pb, path_xy: np.ndarray, limits, n: int, rng: np.random.Generator, behaviour: str = "scripted") -> list[dict]:
    """``n`` walkers, each crossing the path as the robot is due at the crossing."""
    prof = profile(path_xy, limits)
    s, t = prof.s_m, prof.t_s
    out = []
    along = np.linspace(0.0, 1.0, 16)[:, None]

    def reach(p, d):  # how far from p along d a walker's disc stays clear of the walls [m]
        h = HALF_M
        while h > 0.3 and pb.cspace.clearance(p + along * h * d).min() < 0.25:
            h -= 0.1
        return h

    for _ in range(n):
        # it waits at least MIN_HALF_M off the path (room for the robot to pass), steps
        # across as far as the walls let it (up to HALF_M), and back if the far side has
        # no room to stand clear: a person crossing a hall, or stepping into a corridor
        # and out again. Points without room on either side are drawn again.
        for _try in range(200):
            f = rng.uniform(0.2, 0.8)
            k = int(np.searchsorted(s, f * s[-1]))
            p, tan = prof.xy_m[k], prof.xy_m[min(k + 5, len(s) - 1)] - prof.xy_m[max(k - 5, 0)]
            nrm = np.array([-tan[1], tan[0]]) / max(np.hypot(*tan), 1e-9) * rng.choice([-1.0, 1.0])
            v = rng.uniform(0.5, 1.2)
            near, far = reach(p, -nrm), reach(p, nrm)
            if near < MIN_HALF_M and far >= MIN_HALF_M:
                nrm, near, far = -nrm, far, near
            if near >= MIN_HALF_M:
                break
        else:
            raise SystemExit(f"no crossing with {MIN_HALF_M} m clear of the path on {pb.scenario.name}")
        a, b = p - near * nrm, p + far * nrm
        path = [a, b] if far >= MIN_HALF_M else [a, b, a]
        t_cross = float(t[k]) + rng.uniform(-1.0, 1.0)
        out.append({"path": [q.round(3).tolist() for q in path], "speed_mps": round(float(v), 3),
                    "radius_m": 0.25, "loop": False, "start_s": round(max(0.0, t_cross - near / v), 3), "behaviour": behaviour})
    return out


def overrides(walkers: list[dict], extra: list[str] = ()) -> list[str]:
    """The run of a scenario with these walkers (and ``extra``), as ``--set`` overrides."""
    return ([f"world.walkers={json.dumps(walkers)}"] if walkers else []) + list(extra)


def outcome(line: dict, walkers: list[dict], goal_tolerance_m: float) -> dict:
    """What the table counts, from a trial's summary line. The goal is reached when the
    robot stopped on it believing so and truly stands within ``goal_tolerance_m`` of
    it (``sim.goal_tolerance``): a "collision" status says nothing of that, and a
    false goal keeps its reach time."""
    if line.get("status") in ("error", "bad_input"):
        raise SystemExit(f"bench_world: {line['trial']['id']}: {line.get('error')}")
    sim = line["sim"]
    walked = sim.get("walker_collisions", 0)
    wall_hits = sim["collisions"] - walked
    avoidable = walked - sim.get("walker_collisions_unavoidable", 0)
    goal = sim["reach_time_s"] is not None and sim["final_distance_m"] <= goal_tolerance_m
    return {"status": line["status"], "reach_time_s": sim["reach_time_s"], "collisions": sim["collisions"],
            "goal_reached": goal,
            # the success: the goal reached, no wall touched, no touch of a walker
            # the robot could have avoided by stopping
            "success": goal and wall_hits == 0 and avoidable == 0,
            "walker_collisions": walked, "walker_collisions_robot_still": sim.get("walker_collisions_robot_still", 0),
            "walker_collisions_unavoidable": sim.get("walker_collisions_unavoidable", 0), "avoidable_collisions": avoidable,
            "waits": sim["waits"], "wait_time_s": sim["wait_time_s"],
            "min_separation_m": sim.get("min_walker_separation_m"), "time_within_0_45_s": sim.get("time_within_0_45_m_s"),
            "time_within_1_2_s": sim.get("time_within_1_2_m_s"),
            "replans": sim["replans"], "guard_stops": sim["guard_stops"], "walkers": walkers}


def run_draws(scen: str, draws: list[list[dict]], extra: list[str] = (), workers: int = 2) -> list[dict]:
    """The outcome of ``scen`` with each draw of walkers, on a pool of ``workers``."""
    runs = [(SC / f"{scen}.yaml", overrides(w, extra)) for w in draws]
    tol = load_scenario(SC / f"{scen}.yaml").sim.goal_tolerance
    return [outcome(ln, w, tol) for ln, w in zip(run_all(runs, workers), draws)]


def row(scen: str, err: str, n: int, rows: list[dict], base: dict) -> str:
    """One Markdown row of the table: counts over ``rows``, medians of the rest."""
    k = len(rows)
    ok = [r for r in rows if r["success"]]
    lost = [r["reach_time_s"] - base["reach_time_s"] for r in ok if base["reach_time_s"] is not None]
    # the run's status is "collision" for any touch of a walker walking, "reached" else
    clean = sum(r["status"] == "reached" and not r["walker_collisions_robot_still"] for r in rows)

    def med(key, unit="", fmt=".2f"):
        vals = [r[key] for r in rows if r[key] is not None]
        return f"{statistics.median(vals):{fmt}}{unit}" if vals else "–"

    def count(test):
        return f"{sum(bool(test(r)) for r in rows)}/{k}"
    return (f"| {scen} | {err} | {n} | {len(ok)}/{k} | {clean}/{k} | {count(lambda r: r['avoidable_collisions'] > 0)} | "
            f"{count(lambda r: r['walker_collisions_unavoidable'] > 0)} | {count(lambda r: r['walker_collisions_robot_still'] > 0)} | "
            f"{count(lambda r: not r['goal_reached'])} | {count(lambda r: r['collisions'] > r['walker_collisions'])} | "
            f"{med('min_separation_m', ' m')} | {med('time_within_0_45_s', ' s')} | {med('time_within_1_2_s', ' s')} | "
            f"{med('waits', '', 'g')} | {med('replans', '', 'g')} | {statistics.median(lost) if lost else math.nan:.1f} s |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--walkers", default="1,3")
    ap.add_argument("--scenarios", default="s1,s2,s3")
    ap.add_argument("--map-error", default="off", help="off, on, or off,on: the world as the map, or perturbed")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--behaviour", default="scripted", choices=["scripted", "social_force"])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="an override for every run")
    ap.add_argument("--workers", type=int, default=2, help="processes (each run is seeded: the rows do not depend on it)")
    a = ap.parse_args()
    counts = [int(x) for x in a.walkers.split(",") if int(x) > 0]
    errors = a.map_error.split(",")
    if not set(errors) <= {"off", "on"}:
        raise SystemExit(f"--map-error: {a.map_error!r}; give off, on, or off,on")
    doc: dict = {"seeds": a.seeds, "behaviour": a.behaviour, "overrides": a.set, "rows": {}}
    plan_rows: list[tuple[str, str, int, str, list[list[dict]], list[str], float]] = []  # scenario, error, walkers, key, draws, extra, goal tolerance
    for scen in a.scenarios.split(","):
        scn = load_scenario(SC / f"{scen}.yaml")
        pb = build_problem(scn)
        pr = plan(pb, scn.planner, np.random.default_rng(scn.planner.seed), keep_population=False)
        for err in errors:
            extra = list(a.set) + ([MAP_ERROR] if err == "on" else [])
            tag = "" if err == "off" else " map_error"
            plan_rows.append((scen, err, 0, f"{scen}{tag} 0", [[]], extra, scn.sim.goal_tolerance))
            for n in counts:
                draws = [crossings(pb, pr.path_xy_m, limits_from(scn.controller), n, np.random.default_rng(1000 * n + seed), a.behaviour)
                         for seed in range(a.seeds)]
                plan_rows.append((scen, err, n, f"{scen}{tag} {n}", draws, extra, scn.sim.goal_tolerance))
    # every run of every row on one pool, in order
    lines = iter(run_all([(SC / f"{scen}.yaml", overrides(w, extra)) for scen, _, _, _, draws, extra, _ in plan_rows for w in draws], a.workers))
    print("| scenario | map error | walkers | success | reached, nothing touched | avoidable collision | touched, too late to stop | "
          "walked into, standing | not reached | wall touched | min separation (median) | time within 0.45 m (median) | "
          "time within 1.2 m (median) | waits (median) | replans (median) | time lost (median) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    base = None
    for scen, err, n, key, draws, _, tol in plan_rows:
        rows = [outcome(next(lines), w, tol) for w in draws]
        base = rows[0] if n == 0 else base
        doc["rows"][key] = rows
        print(row(scen, err, n, rows, base), flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"written {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
