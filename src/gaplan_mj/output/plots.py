"""The two PNG pictures written beside a recording: the plan over the map, and the
convergence curves (the report's Fig. 11 and 12). matplotlib, headless (Agg)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..grid.maps import FREE, OCCUPIED  # noqa: E402


def plan_png(path: Path, grid, plan, start_xy, goal_xy, population_xy=None, driven_xy=None, title: str = "",
             replans=(), unmapped_xyxy_m=(), legs=(), targets=()) -> None:
    """Map, its forbidden zones (red) and named places, the final population ghosted,
    the best control polygon, the smoothed path, any paths replanned mid-run
    ``[(t_s, (K, 2)), ...]``, a mission's later legs ``[(K, 2), ...]`` and its goals
    ``[(2,), ...]``, the driven trajectory if any, boxes the map does not hold
    ``(K, 4)`` (``faults.obstacles``, simulator boxes), start and goal. Axes in metres."""
    occ = grid.occupancy
    img = np.full(occ.shape, 0.75)
    img[occ == FREE] = 1.0
    img[occ == OCCUPIED] = 0.1
    ox, oy = grid.origin_xy_m
    w, h = grid.size_m
    fig, ax = plt.subplots(figsize=(6.4, 6.4 * min(max(h / w, 0.4), 1.6)), dpi=110)
    ax.imshow(img, origin="lower", cmap="gray", vmin=0, vmax=1, extent=(ox, ox + w, oy, oy + h), interpolation="nearest")
    _zones(ax, grid, (ox, ox + w, oy, oy + h))
    for k, (x0, y0, x1, y1) in enumerate(np.asarray(unmapped_xyxy_m, float).reshape(-1, 4)):
        ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, color="#e68028", alpha=0.9,
                                   label="not in the map" if k == 0 else None))
    if population_xy is not None:
        for p in population_xy:
            ax.plot(p[:, 0], p[:, 1], color="0.55", lw=0.5, alpha=0.35)
    if len(plan.path_xy_m):
        poly = np.vstack([plan.path_xy_m[0], plan.waypoints_xy_m, plan.path_xy_m[-1]])
        ax.plot(poly[:, 0], poly[:, 1], "--", color="#c03cc8", lw=0.8, marker="o", ms=2.5, label="control polygon (best)")
        ax.plot(plan.path_xy_m[:, 0], plan.path_xy_m[:, 1], color="#1e5adc", lw=1.8, label="B-spline path")
    for k, p in enumerate(legs):
        ax.plot(p[:, 0], p[:, 1], color="#1e96c8", lw=1.4, label="later legs" if k == 0 else None)
    for k, g in enumerate(targets[1:] if len(targets) > 1 else ()):
        ax.plot(*g, "*", color="#d23228", ms=9)
        ax.annotate(str(k + 2), g, fontsize=7, xytext=(3, 3), textcoords="offset points")
    for k, (t_s, p) in enumerate(replans):
        ax.plot(p[:, 0], p[:, 1], color="#f07814", lw=1.4, label=f"replanned at {t_s:.1f} s" if k < 3 else None)
    if driven_xy is not None and len(driven_xy):
        ax.plot(driven_xy[:, 0], driven_xy[:, 1], color="#dc2828", lw=0.9, label="driven (MuJoCo)")
    ax.plot(*start_xy, "o", color="#28aa3c", ms=7, label="start")
    ax.plot(*goal_xy, "*", color="#d23228", ms=11, label="goal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="best", fontsize=7, framealpha=0.85)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _zones(ax, grid, extent) -> None:
    """Forbidden cells as a red wash, forbidden lines and areas outlined, places named."""
    if grid.forbidden is not None:
        rgba = np.zeros(grid.forbidden.shape + (4,), float)
        rgba[grid.forbidden] = (0.85, 0.15, 0.15, 0.45)
        ax.imshow(rgba, origin="lower", extent=extent, interpolation="nearest")
        for k, ln in enumerate(grid.features.forbidden_outlines_m()):
            ax.plot(ln[:, 0], ln[:, 1], color="#d4145a", lw=2.0, ls=(0, (3, 1.5)), label="forbidden (planning only)" if k == 0 else None)
    for p in grid.features.places:
        if p.name:
            ax.plot(*p.xy_m, "s", color="#14787f", ms=3)
            ax.annotate(p.name, p.xy_m, fontsize=6, color="#14787f", xytext=(3, -8), textcoords="offset points")


def convergence_png(path: Path, history: dict, title: str = "") -> None:
    """Best and mean fitness [cells] against generation; evaluations against generation."""
    best = np.asarray(history.get("best", []), float)
    mean = np.asarray(history.get("mean", []), float)
    ev = np.asarray(history.get("evaluations", []), float)
    g = np.arange(len(best))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9.0, 3.4), dpi=110)
    a1.plot(g, best, label="best", color="#1e5adc")
    a1.plot(g, mean, label="mean", color="#e08c14", lw=0.9)
    # the mean carries the collision penalties of infeasible members: a log axis keeps
    # both it and the best (the path length of a feasible best) readable
    a1.set_yscale("log")
    a1.set_xlabel("generation")
    a1.set_ylabel("fitness [cells], log scale")
    a1.set_title("Fitness (report Fig. 11)", fontsize=9)
    a1.legend(fontsize=8)
    a2.plot(g, ev, color="#2a8a3a")
    a2.set_xlabel("generation")
    a2.set_ylabel("evaluations")
    a2.set_title("Evaluation count (report Fig. 12)", fontsize=9)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def sweep_png(path: Path, metrics: dict[str, dict[str, list[float]]], title: str = "") -> None:
    """One box plot per metric (``{metric label: {setting: values}}``), the settings side
    by side in each: a sweep's report (``gaplan-sweep report``)."""
    labels = list(metrics)
    fig, axes = plt.subplots(1, len(labels), figsize=(4.2 * len(labels), 4.0), dpi=110, squeeze=False)
    for ax, label in zip(axes[0], labels):
        per = metrics[label]
        names = list(per)
        data = [np.asarray(per[n], float) for n in names]
        keep = [k for k, d in enumerate(data) if d.size]
        if keep:
            ax.boxplot([data[k] for k in keep], showfliers=True)
            ax.set_xticks(range(1, len(keep) + 1), [names[k] for k in keep], rotation=20, ha="right", fontsize=7)
        else:
            ax.text(0.5, 0.5, "no values", ha="center", va="center", transform=ax.transAxes)
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
