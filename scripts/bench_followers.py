"""The path followers side by side in MuJoCo, and the rotation shim after a replan.

    python scripts/bench_followers.py            # docs/results/bench_followers.json, docs/img/shim_swing.png

1. ``pid`` and ``rpp`` (Regulated Pure Pursuit) on s1-s3 and the depot errand, each on
   the path gaplan plans for the scenario (same seed, same path for both): status,
   collisions, crosstrack (max, RMS, of the truth) and reach time.
2. The rotation shim (``controller.rotate_first``) off and on after a replan from a
   heading far off the new path: s1 kidnapped at 5 s (carried 0.5 m and turned 90°; the
   robot stops, finds itself at rest and replans), and s2 thrown by -4 N s at 5 s
   (0.3 m off towards the partition). For each: the swing after the (first) replan —
   the truth's largest distance from the replanned path once the robot moves off again
   — the status and the reach time; a picture of the kidnap's two runs.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from gaplan_mj.config import load_scenario
from gaplan_mj.planner.problem import build_problem
from gaplan_mj.planner.replan import replanner
from gaplan_mj.planner.search import plan
from gaplan_mj.sim import simulate

ROOT = Path(__file__).resolve().parents[1]
SC = ROOT / "scenarios"
#: The shim's cases: name -> (scenario, fault); the picture is the first's.
SHIM_CASES = {
    "s1 kidnapped (0.5 m, 90 deg at 5 s)": ("s1", "faults.kidnap={time_s: 5.0, offset: [0.5, 0.0, 90.0]}"),
    "s2 thrown (-4 N s at 5 s)": ("s2", "faults.push={time_s: 5.0, impulse_Ns: [0.0, -4.0]}"),
}


def drive(name: str, overrides: list[str]):
    scn = load_scenario(SC / f"{name}.yaml", overrides)
    pb = build_problem(scn)
    rng = np.random.default_rng(scn.planner.seed)
    pr = plan(pb, scn.planner, rng, keep_population=False)
    return pb, pr, simulate(scn, pb.cspace, pr.path_xy_m, pb.goal_xy_m, rng=rng, replan=replanner(pb, scn.planner, rng))


def row(r) -> dict:
    return {"status": r.status, "collisions": r.collisions, "reach_time_s": r.reach_time_s,
            "max_crosstrack_m": round(r.max_crosstrack_m, 4), "rms_crosstrack_m": round(r.rms_crosstrack_m, 4),
            "replans": len(r.replans), "realtime_factor": round(r.realtime_factor, 1)}


def swing_after_replan(r) -> dict:
    """The truth's largest distance [m] from the replanned path after the robot moves
    off again (the log's crosstrack is measured against the path being followed); the
    status alone if the run did not replan."""
    if not r.replans:
        return {"replan_t_s": None, "reach_time_s": r.reach_time_s, "status": r.status, "collisions": r.collisions}
    t_rep = r.replans[0][0]
    L = r.log
    after = L.t_s > t_rep
    moving = after & (np.abs(L.v_cmd_mps) > 0.02)
    t_go = float(L.t_s[moving][0]) if moving.any() else None
    ct = np.abs(L.crosstrack_m[after])
    # distance from the replanned path's polyline, exactly, for the picture's claim
    path = r.replans[0][1]
    xy = L.true_pose[after, :2]
    d = np.min(np.hypot(xy[:, None, 0] - path[None, ::5, 0], xy[:, None, 1] - path[None, ::5, 1]), axis=1)
    return {"replan_t_s": round(t_rep, 3), "moves_off_t_s": t_go, "max_crosstrack_after_m": round(float(ct.max()), 4),
            "max_distance_from_replanned_path_m": round(float(d.max()), 4), "reach_time_s": r.reach_time_s,
            "status": r.status, "collisions": r.collisions}


def picture(path: Path, title: str, pb, runs: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gaplan_mj.grid.maps import FREE, OCCUPIED

    g = pb.grid
    img = np.full(g.occupancy.shape, 0.75)
    img[g.occupancy == FREE] = 1.0
    img[g.occupancy == OCCUPIED] = 0.1
    ox, oy = g.origin_xy_m
    w, h = g.size_m
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.2), dpi=110, sharey=True)
    for ax, (label, (pr, r)) in zip(axes, runs.items()):
        ax.imshow(img, cmap="gray", vmin=0, vmax=1, origin="lower", extent=(ox, ox + w, oy, oy + h))
        ax.plot(pr.path_xy_m[:, 0], pr.path_xy_m[:, 1], color="tab:blue", lw=1.2, label="planned path")
        t_rep, rp = r.replans[0]
        ax.plot(rp[:, 0], rp[:, 1], color="tab:orange", lw=1.5, label=f"replanned at {t_rep:.1f} s")
        xy = r.log.true_pose[:, :2]
        ax.plot(xy[:, 0], xy[:, 1], color="tab:red", lw=1.0, label="driven (MuJoCo)")
        s = swing_after_replan(r)
        ending = f"reached in {r.reach_time_s:.1f} s" if r.reached else r.status.replace("_", " ")
        ax.set_title(f"{label}: swing after the replan {s['max_distance_from_replanned_path_m']:.3f} m, {ending}", fontsize=9)
        ax.set_xlim(rp[:, 0].min() - 1.0, rp[:, 0].max() + 1.0)
        ax.set_ylim(rp[:, 1].min() - 1.0, rp[:, 1].max() + 1.0)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.legend(loc="lower right", fontsize=7)
    axes[0].set_ylabel("y [m]")
    fig.suptitle(f"{title}: stopped, found itself, replanned; without and with the rotation shim", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "bench_followers.json")
    ap.add_argument("--img", type=Path, default=ROOT / "docs" / "img" / "shim_swing.png")
    a = ap.parse_args()
    out: dict = {"followers": {}, "shim": {}}
    for name in ("s1", "s2", "s3", "depot_30m"):
        for kind in ("pid", "rpp"):
            _, _, r = drive(name, [f"controller.type={kind}"])
            out["followers"][f"{name}/{kind}"] = row(r)
            print(name, kind, out["followers"][f"{name}/{kind}"], flush=True)
    pictured = None
    for case, (name, fault) in SHIM_CASES.items():
        runs = {}
        for label, on in (("rotate_first: false", "false"), ("rotate_first: true", "true")):
            pb, pr, r = drive(name, [fault, f"controller.rotate_first={on}"])
            runs[label] = (pr, r)
            out["shim"][f"{case} / {label}"] = swing_after_replan(r)
            print(case, label, out["shim"][f"{case} / {label}"], flush=True)
        pictured = pictured or (case, pb, runs)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(out, indent=1) + "\n")
    case, pb, runs = pictured
    if all(r.replans for _, r in runs.values()):
        picture(a.img, case, pb, runs)
    print(f"written {a.out} and {a.img}")


if __name__ == "__main__":
    main()
