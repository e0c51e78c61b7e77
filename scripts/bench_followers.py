"""The path followers side by side in MuJoCo, and the rotation shim after a replan.

    python scripts/bench_followers.py            # docs/results/bench_followers.json, docs/img/s2_shim_swing.png

1. ``pid`` and ``rpp`` (Regulated Pure Pursuit) on s1-s3 and the depot errand, each on
   the path gaplan plans for the scenario (same seed, same path for both): status,
   collisions, crosstrack (max, RMS, of the truth) and reach time.
2. s2 shoved by -4 N s at 5 s (thrown 0.3 m off towards the partition; the robot stops,
   relocalises and replans): the swing after the replan — the truth's largest distance
   from the replanned path once the robot moves off again — and the reach time, with
   the rotation shim (``controller.rotate_first``) off and on, and a picture of both.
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
SHOVE = "faults.push={time_s: 5.0, impulse_Ns: [0.0, -4.0]}"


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
    off again (the log's crosstrack is measured against the path being followed)."""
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


def picture(path: Path, pb, runs: dict) -> None:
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
        ax.set_title(f"{label}: swing after the replan {s['max_distance_from_replanned_path_m']:.3f} m, "
                     f"reached in {r.reach_time_s:.1f} s", fontsize=9)
        ax.set_xlim(rp[:, 0].min() - 1.0, rp[:, 0].max() + 1.0)
        ax.set_ylim(rp[:, 1].min() - 1.0, rp[:, 1].max() + 1.0)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.legend(loc="lower right", fontsize=7)
    axes[0].set_ylabel("y [m]")
    fig.suptitle("s2 shoved by 4 N s at 5 s, stopped, replanned: without and with the rotation shim", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "bench_followers.json")
    ap.add_argument("--img", type=Path, default=ROOT / "docs" / "img" / "s2_shim_swing.png")
    a = ap.parse_args()
    out: dict = {"followers": {}, "shim": {}}
    for name in ("s1", "s2", "s3", "depot_30m"):
        for kind in ("pid", "rpp"):
            _, _, r = drive(name, [f"controller.type={kind}"])
            out["followers"][f"{name}/{kind}"] = row(r)
            print(name, kind, out["followers"][f"{name}/{kind}"], flush=True)
    runs = {}
    for label, on in (("rotate_first: false", "false"), ("rotate_first: true", "true")):
        pb, pr, r = drive("s2", [SHOVE, f"controller.rotate_first={on}"])
        runs[label] = (pr, r)
        out["shim"][label] = swing_after_replan(r)
        print(label, out["shim"][label], flush=True)
    picture(a.img, pb, runs)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(out, indent=1) + "\n")
    print(f"written {a.out} and {a.img}")


if __name__ == "__main__":
    main()
