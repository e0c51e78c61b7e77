"""Digests of the runs whose behaviour a refactor must keep: s1-s3, every fault the
tests stage, and the depot errand. Each run is planned and driven as the CLI does
(`gaplan_mj.run.plan_and_drive`); its summary, without wall-clock fields, is hashed.

    python scripts/digests.py                       # writes docs/results/digests.json
    python scripts/digests.py --check               # runs again, compares, exit 1 on a change
    python scripts/digests.py --check --only s2     # cases whose name contains "s2"
    python scripts/digests.py --check --set controller.rotate_first=false   # an override on every case

A changed digest lists the case's status, reach time, crosstrack and replans before
and after, so a deliberate change can be stated with its figures. ``trajectory`` is a
second, stricter digest (the true pose at every log tick to 1e-6 m): it moves with
float-level noise that the summary's rounding hides.

Digests hold on one machine and one set of library builds: a closed-loop run is
chaotic in its float rounding, and another CPU (its SIMD paths in numpy, OpenBLAS and
MuJoCo) or another numpy or MuJoCo release moves trajectories, then outcomes. The file
records the machine that wrote it (``_machine``); on another, ``--check`` says so and
the way to check a refactor is a baseline written there from the commit before it:

    git worktree add /tmp/base HEAD~1 && (cd /tmp/base && python scripts/digests.py --file /tmp/base.json)
    python scripts/digests.py --check --file /tmp/base.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import platform
import sys
from importlib.metadata import version
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SC = ROOT / "scenarios"
OUT = ROOT / "docs" / "results" / "digests.json"

#: as tests/test_faults.py stages them
STAGED = ["planner.taut=false", "planner.mutation_rate=0.25", "planner.mutation_width_m=0.08", "planner.min_generations=25"]
SPEC_FAULTS = {
    "odometry_error_0.0075": "faults.odometry_error=0.0075",
    "wheel_radius_+5%": "faults.wheel_radius_error=0.05",
    "wheel_radius_-5%": "faults.wheel_radius_error=-0.05",
    "floor_friction_0.3": "faults.floor_friction=0.3",
    "shove_2Ns": "faults.push={time_s: 5.0, impulse_Ns: [0.0, 2.0]}",
    "sonar_noise_0.02": "faults.sonar_noise_m=0.02",
}
SHOVE = "faults.push={time_s: 5.0, impulse_Ns: [0.0, 2.0]}"


def cases() -> dict[str, tuple[str, list[str], bool]]:
    """name -> (scenario, overrides, replanning on)."""
    out: dict[str, tuple[str, list[str], bool]] = {k: (k, [], True) for k in ("s1", "s2", "s3", "depot_30m")}
    for s in ("s1", "s2", "s3"):
        for f, o in SPEC_FAULTS.items():
            out[f"{s}+{f}"] = (s, [o], True)
    out.update({
        "s1+wheel+5%+no_localisation": ("s1", ["faults.wheel_radius_error=0.05", "controller.localisation=none"], True),
        "s2+thrown_-4Ns": ("s2", ["faults.push={time_s: 5.0, impulse_Ns: [0.0, -4.0]}"], True),
        "s3+leaves_path_no_replan": ("s3", ["controller.pose_source=truth", "faults.push={time_s: 2.0, impulse_Ns: [0.0, -12.0]}"], False),
        "s3+no_localisation": ("s3", ["controller.localisation=none"], True),
        "s3+sonar_noise_0.05+no_localisation": ("s3", ["faults.sonar_noise_m=0.05", "controller.localisation=none"], True),
        "s1+shove+no_localisation(staged)": ("s1", [SHOVE, "controller.localisation=none", *STAGED], True),
        "s1+shove+no_localisation+gyro(staged)": ("s1", [SHOVE, "controller.localisation=none", "controller.heading_source=gyro", *STAGED], True),
        "s3+gyro": ("s3", ["controller.heading_source=gyro"], True),
        "s1+kidnap": ("s1", ["faults.kidnap={time_s: 5.0, offset: [0.5, 0.0, 90.0]}"], True),
        "s3+wheel+10%(staged)": ("s3", ["faults.wheel_radius_error=0.1", *STAGED], True),
        "s3+wheel-10%(staged)": ("s3", ["faults.wheel_radius_error=-0.1", *STAGED], True),
        "s1+wheel-20%": ("s1", ["faults.wheel_radius_error=-0.2"], True),
        "s1+ice(staged)": ("s1", ["faults.floor_friction=0.05", *STAGED], True),
        "s2+box(staged)": ("s2", ["faults.obstacles=[[5.1, 8.6, 5.5, 9.0]]", *STAGED], True),
    })
    return out


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()[:16]


def machine() -> dict:
    """What a digest depends on besides the code: the CPU and the numeric libraries."""
    cpu = platform.processor() or platform.machine()
    try:
        cpu = next(ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines() if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cpu": cpu, "python": platform.python_version(), "numpy": np.__version__, "mujoco": version("mujoco")}


def one(item: tuple[str, tuple[str, list[str], bool]]) -> tuple[str, dict]:
    name, (scen, overrides, replanning) = item
    from gaplan_mj.config import load_scenario
    from gaplan_mj.planner.search import plan
    from gaplan_mj.planner.problem import build_problem
    from gaplan_mj.run import WALL_CLOCK, plan_and_drive
    from gaplan_mj.sim import simulate
    from gaplan_mj.output.summary import plan_section, sim_section

    scn = load_scenario(SC / f"{scen}.yaml", overrides)
    if replanning:
        pb, pr, sim = plan_and_drive(scn)
    else:
        pb = build_problem(scn)
        rng = np.random.default_rng(scn.planner.seed)
        pr = plan(pb, scn.planner, rng, keep_population=False)
        sim = simulate(scn, pb.cspace, pr.path_xy_m, pb.goal_xy_m, rng=rng)

    def strip(d):
        if isinstance(d, dict):
            return {k: strip(v) for k, v in d.items() if k not in WALL_CLOCK}
        return [strip(v) for v in d] if isinstance(d, list) else d

    doc = strip({"plan": plan_section(pr, pb.cspace.stats()), "sim": None if sim is None else sim_section(sim)})
    traj = None if sim is None or sim.log is None else np.round(sim.log.true_pose, 6).tolist()
    s = doc["sim"] or {}
    return name, {"summary": _digest(doc), "trajectory": _digest(traj), "status": "planned" if sim is None else sim.status,
                  "reach_time_s": s.get("reach_time_s"), "max_crosstrack_m": s.get("max_crosstrack_m"),
                  "replans": s.get("replans"), "collisions": s.get("collisions"), "length_m": doc["plan"]["length_m"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare against --file instead of writing it")
    ap.add_argument("--file", type=Path, default=OUT)
    ap.add_argument("--only", default="", help="only the cases whose name contains this")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="an override added to every case")
    a = ap.parse_args()
    todo = {k: (v[0], v[1] + a.set, v[2]) for k, v in cases().items() if a.only in k}
    with ProcessPoolExecutor(a.workers) as pool:
        got = dict(pool.map(one, todo.items()))
    got = {k: got[k] for k in todo}
    if not a.check:
        a.file.parent.mkdir(parents=True, exist_ok=True)
        a.file.write_text(json.dumps({"_machine": machine(), **got}, indent=1) + "\n")
        print(f"{len(got)} digests written to {a.file}")
        return 0
    before = json.loads(a.file.read_text())
    here, there = machine(), before.pop("_machine", None)
    if here != there:
        print(f"{a.file} was written on {there or 'an unrecorded machine'}; this is {here}: float rounding differs, "
              "so trajectories may move and outcomes with them (compare against a baseline written here from the commit before: see the top of scripts/digests.py)")
    changed = 0
    for k, now in got.items():
        was = before.get(k)
        if was is None:
            print(f"{k}: new")
            continue
        if was["summary"] != now["summary"]:
            changed += 1
            figs = ("status", "reach_time_s", "max_crosstrack_m", "replans", "collisions", "length_m")
            same = "trajectory identical" if was["trajectory"] == now["trajectory"] else "trajectory changed"
            print(f"{k}: summary changed ({same}): " + ", ".join(f"{f} {was[f]} -> {now[f]}" for f in figs))
        elif was["trajectory"] != now["trajectory"]:
            print(f"{k}: summary kept, trajectory moved (float noise)")
    print(f"{len(got) - changed} of {len(got)} summaries identical")
    return 1 if changed else 0


if __name__ == "__main__":
    sys.exit(main())
