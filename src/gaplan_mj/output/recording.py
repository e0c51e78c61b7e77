"""Everything gaplan_mj writes to rerun. The only module that imports rerun.

Layout of a recording (entity paths):

* ``top/...`` — the 2-D top view, in map pixels (x right, y down, row 0 = the image's
  top row, exactly as the PGM/PNG; one unit = one cell, the report's unit):
  ``top/map``, ``top/start``, ``top/goal``, ``top/plan/routes``,
  ``top/plan/population`` and ``top/plan/best`` (timeline ``generation``),
  ``top/plan/smoothed`` and ``top/plan/control_polygon``, and on timeline ``sim_time``
  ``top/robot`` (true pose), ``top/odometry``, ``top/ghost``, ``top/trail``, ``top/sonar``.
* ``world/...`` — the MuJoCo scene in metres (z up): ``world/map`` (grid map),
  ``world/walls`` (the wall boxes), ``world/robot`` with its body and wheels.
* ``plots/...`` — time series: fitness, evaluations and diversity per generation;
  crosstrack and heading error, wheel speed commands against encoder speeds, sonar.
* ``config/scenario``, ``config/resolved`` — the scenario file and the resolved
  configuration with the seed, as text documents, so a run can be reproduced from its
  recording alone; ``summary`` — the summary JSON.

Constant data is static; simulation data is at most ``sim.log_hz`` and sent in
columns, never one ``log`` call per physics step.
"""

from __future__ import annotations

import hashlib
import uuid
from pathlib import Path

import numpy as np
import rerun as rr

from ..grid.maps import FREE, OCCUPIED, OccupancyGrid
from ..robot import AMIGOBOT
from .recording_layout import LEGEND, blueprint

APP_ID = "gaplan_mj"
#: the GA's generations are drawn on sim_time over this span before the drive [s]
PLANNING_SPAN_S = 1.0
#: population splines are drawn with this many samples (display only)
POP_SAMPLES = 48


class Recorder:
    """Writes one run to an ``.rrd`` file (and optionally a live viewer).

    The recording id is derived from the scenario name, the seed and the resolved
    configuration, so the same run gives the same recording and two runs that differ
    in anything open side by side in one viewer instead of merging; ``label`` is the
    recording's name there (say what differs: scenario, seed, controller, ...). All
    share one application id and one layout, so two recordings line up.
    """

    def __init__(self, path: Path | None, *, spawn: bool, grid: OccupancyGrid, name: str, seed: int, config_text: str = "",
                 label: str | None = None, drive: bool = True, focus_xy_m=(0.0, 0.0)):
        digest = hashlib.sha1(config_text.encode()).hexdigest()[:16]
        rid = uuid.uuid5(uuid.NAMESPACE_URL, f"gaplan_mj/{name}/{seed}/{digest}")
        # Batch only on the explicit flush at close: chunk order then follows the code,
        # not the batcher thread's timing, and two runs of one seed give recordings
        # `rerun rrd compare` finds equal. A live viewer wants data as it comes.
        batcher = rr.ChunkBatcherConfig.DEFAULT() if spawn else rr.ChunkBatcherConfig.NEVER()
        self.rec = rr.RecordingStream(APP_ID, recording_id=rid, send_properties=False, batcher_config=batcher)
        self.grid = grid
        self.path = path
        sinks = []
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(path)))
        self.spawn = spawn
        if spawn:
            try:
                self.rec.spawn(connect=False)
                sinks.append(rr.GrpcSink())
            except Exception as exc:  # a missing viewer binary or display: the file still gets written
                import sys

                first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                print(f"gaplan-run: warning: could not start the rerun viewer ({first}); writing the file only", file=sys.stderr)
                self.spawn = False
        if sinks:
            self.rec.set_sinks(*sinks)
        self.rec.send_recording_name(label or f"{name} seed {seed}")
        self.rec.send_blueprint(blueprint(drive=drive, focus_xy_m=focus_xy_m))
        self.rec.log("legend", rr.TextDocument(LEGEND, media_type="text/markdown"), static=True)

    # ------------------------------------------------------------ coordinates

    def px(self, xy_m: np.ndarray) -> np.ndarray:
        """World [m] ``(..., 2)`` -> top-view pixels ``(..., 2)`` (y down, row 0 at the top)."""
        g = self.grid
        p = np.asarray(xy_m, float)
        u = (p[..., 0] - g.origin_xy_m[0]) / g.resolution_m
        v = g.height - (p[..., 1] - g.origin_xy_m[1]) / g.resolution_m
        return np.stack([u, v], axis=-1)

    # ------------------------------------------------------------ static

    def log_inputs(self, scenario_text: str, resolved_yaml: str, start_xy_m, goal_xy_m) -> None:
        rec, g = self.rec, self.grid
        occ = g.occupancy
        img = np.full(occ.shape, 205, np.uint8)
        img[occ == FREE] = 254
        img[occ == OCCUPIED] = 0
        rec.log("top/map", rr.Image(img[::-1].copy(), color_model="L"), static=True)
        rec.log("top/start", rr.Points2D(self.px(np.asarray(start_xy_m)[None]), radii=4.0, colors=[40, 170, 60], labels=["start"]), static=True)
        rec.log("top/goal", rr.Points2D(self.px(np.asarray(goal_xy_m)[None]), radii=4.0, colors=[210, 50, 40], labels=["goal"]), static=True)
        ros = np.full(occ.shape, 255, np.uint8)  # nav_msgs: 255 (-1) unknown
        ros[occ == FREE] = 0
        ros[occ == OCCUPIED] = 100
        rec.log(
            "world/map",
            rr.GridMap(
                data=ros.tobytes(), format=rr.components.ImageFormat(width=g.width, height=g.height, color_model="L", channel_datatype="U8"),
                cell_size=g.resolution_m, translation=[g.origin_xy_m[0], g.origin_xy_m[1], 0.0], colormap=rr.components.Colormap.RvizMap,
            ),
            static=True,
        )
        rec.log("config/scenario", rr.TextDocument(scenario_text, media_type="text/plain"), static=True)
        rec.log("config/resolved", rr.TextDocument(resolved_yaml, media_type="text/plain"), static=True)

    def log_zones(self, targets=()) -> None:
        """What the map holds beyond walls: its forbidden cells (red, over the top view),
        forbidden lines and areas (red outlines, on the top view and the 3-D floor), and
        its named places (labelled; ``targets`` are the run's goals, in order)."""
        rec, g = self.rec, self.grid
        if g.forbidden is not None:
            rgba = np.zeros(g.forbidden.shape + (4,), np.uint8)
            rgba[g.forbidden] = (220, 40, 40, 110)
            rec.log("top/forbidden/cells", rr.Image(rgba[::-1].copy(), color_model="RGBA"), static=True)
            lines = g.features.forbidden_outlines_m()
            if lines:
                rec.log("top/forbidden/outlines", rr.LineStrips2D([self.px(ln) for ln in lines], colors=[200, 20, 20], radii=0.7), static=True)
                rec.log("world/forbidden", rr.LineStrips3D([np.column_stack([ln, np.full(len(ln), 0.005)]) for ln in lines],
                                                            colors=[200, 20, 20], radii=0.015), static=True)
        places = [p for p in g.features.places if p.name]
        if places:
            xy = np.array([p.xy_m for p in places])
            rec.log("top/places", rr.Points2D(self.px(xy), radii=2.5, colors=[20, 120, 130], labels=[p.name for p in places]), static=True)
        if len(targets) > 1:
            xy = np.array([t.xy_m for t in targets])
            rec.log("top/goals", rr.Points2D(self.px(xy), radii=4.0, colors=[210, 50, 40],
                                             labels=[f"goal {i + 1}: {t.describe()}" for i, t in enumerate(targets)]), static=True)

    def log_legs(self, legs) -> None:
        """A mission's legs after the first, each shown from the moment it was planned:
        ``[(t_s, path_xy_m (K, 2), goal label), ...]``."""
        for k, (t_s, path, label) in enumerate(legs):
            if k == 0:
                continue  # the first leg is the plan itself
            self.rec.set_time("sim_time", duration=float(t_s))
            self.rec.log(f"top/legs/{k + 1}", rr.LineStrips2D([self.px(np.asarray(path))], colors=[30, 150, 200], radii=1.0,
                                                                labels=[f"leg {k + 1} to {label}"]))
        self.rec.reset_time()

    def log_walls(self, walls_xyxy_m: np.ndarray, height_m: float, unmapped_xyxy_m=()) -> None:
        """The scene's wall boxes; boxes the map does not hold (``faults.obstacles``)
        in orange, in 3-D and on the top view."""
        for path, boxes, colour in (("world/walls", walls_xyxy_m, [115, 120, 128]), ("world/unmapped", unmapped_xyxy_m, [230, 128, 40])):
            w = np.asarray(boxes, float).reshape(-1, 4)
            if len(w) == 0:
                continue
            centres = np.column_stack([0.5 * (w[:, 0] + w[:, 2]), 0.5 * (w[:, 1] + w[:, 3]), np.full(len(w), 0.5 * height_m)])
            half = np.column_stack([0.5 * (w[:, 2] - w[:, 0]), 0.5 * (w[:, 3] - w[:, 1]), np.full(len(w), 0.5 * height_m)])
            self.rec.log(path, rr.Boxes3D(centers=centres, half_sizes=half, colors=colour, fill_mode="solid"), static=True)
        u = np.asarray(unmapped_xyxy_m, float).reshape(-1, 4)
        if len(u):
            lo, hi = self.px(u[:, 0:2]), self.px(u[:, 2:4])
            self.rec.log("top/unmapped", rr.Boxes2D(mins=np.minimum(lo, hi), sizes=np.abs(hi - lo), colors=[230, 128, 40], radii=0.8), static=True)

    # ------------------------------------------------------------ plan

    def log_plan(self, plan, sample_population) -> None:
        """The GA: population and best per generation, convergence curves, final path.

        ``sample_population(genes (k, 2n)) -> (k, POP_SAMPLES, 2)`` decodes genes for display.
        """
        rec = self.rec
        for i, route in enumerate(plan.routes_xy_m):
            rec.log(f"top/plan/routes/{i}", rr.LineStrips2D([self.px(route)], colors=[120, 170, 230], radii=0.6), static=True)
        if plan.population_genes:
            gens = [g for g, _ in plan.population_genes]
            pops = [sample_population(X) for _, X in plan.population_genes]
            strips = np.concatenate([self.px(p) for p in pops])  # (sum k, S, 2)
            lengths = [len(p) for p in pops]
            rr.send_columns(
                "top/plan/population", indexes=[rr.TimeColumn("generation", sequence=gens)],
                columns=rr.LineStrips2D.columns(strips=list(strips)).partition(lengths), recording=rec,
            )
            rec.log("top/plan/population", rr.LineStrips2D.from_fields(colors=[150, 150, 150, 90], radii=0.4), static=True)
            best = [self.px(p[0]) for p in pops]  # sample_population puts the fittest first
            rr.send_columns(
                "top/plan/best", indexes=[rr.TimeColumn("generation", sequence=gens)],
                columns=rr.LineStrips2D.columns(strips=best), recording=rec,
            )
            rec.log("top/plan/best", rr.LineStrips2D.from_fields(colors=[240, 140, 20], radii=1.2), static=True)
        h = plan.history
        if "best" in h and len(h["best"]):
            g = np.arange(len(h["best"]))
            # also on sim_time, drawn over the second before the drive (recording_layout:
            # why, and how the GA's plots then read on sim_time); a fixed span, not the
            # planner's wall time, so two runs of one seed still give equal recordings
            t_s = -PLANNING_SPAN_S * (1.0 - g / max(g[-1], 1))
            idx = [rr.TimeColumn("generation", sequence=g), rr.TimeColumn("sim_time", duration=t_s)]
            for key in ("best", "mean", "worst"):
                rr.send_columns(f"plots/fitness/{key}", indexes=idx, columns=rr.Scalars.columns(scalars=np.minimum(h[key], 1e7)), recording=rec)
            rr.send_columns("plots/evaluations", indexes=idx, columns=rr.Scalars.columns(scalars=h["evaluations"]), recording=rec)
            rr.send_columns("plots/diversity", indexes=idx, columns=rr.Scalars.columns(scalars=h["diversity"]), recording=rec)
        if len(plan.path_xy_m):
            rec.log("top/plan/smoothed", rr.LineStrips2D([self.px(plan.path_xy_m)], colors=[30, 90, 220], radii=1.0), static=True)
            poly = np.vstack([plan.path_xy_m[0], plan.waypoints_xy_m, plan.path_xy_m[-1]])
            rec.log("top/plan/control_polygon", rr.LineStrips2D([self.px(poly)], colors=[200, 60, 200], radii=0.4), static=True)
            rec.log("top/plan/waypoints", rr.Points2D(self.px(plan.waypoints_xy_m), colors=[200, 60, 200], radii=2.0), static=True)
            z = np.full((len(plan.path_xy_m), 1), 0.005)
            rec.log("world/path", rr.LineStrips3D([np.hstack([plan.path_xy_m, z])], colors=[30, 90, 220], radii=0.01), static=True)

    def log_partial_plan(self, generations, best_cells, mean_cells, best_xy_m) -> None:
        """What an interrupted GA got to: its convergence so far and its best path."""
        rec = self.rec
        g = [rr.TimeColumn("generation", sequence=generations)]
        for key, v in (("best", best_cells), ("mean", mean_cells)):
            rr.send_columns(f"plots/fitness/{key}", indexes=g, columns=rr.Scalars.columns(scalars=np.minimum(v, 1e7)), recording=rec)
        rec.log("top/plan/best", rr.LineStrips2D([self.px(best_xy_m)], colors=[240, 140, 20], radii=1.2,
                                                 labels=["best when interrupted"]), static=True)

    # ------------------------------------------------------------ simulation

    def log_sim(self, log, sonar_poses) -> None:
        """The drive, at the log rate, in columns. ``sonar_poses``: ``(8, 3)`` sonar
        mounting (x [m], y [m], heading [rad]) in the robot frame."""
        rec = self.rec
        n = len(log.t_s)
        if n == 0:
            return
        tc = [rr.TimeColumn("sim_time", duration=log.t_s)]
        xy = log.true_pose[:, :2]
        th = log.true_pose[:, 2]
        rr.send_columns("top/robot", indexes=tc, columns=rr.Points2D.columns(positions=self.px(xy)), recording=rec)
        rec.log("top/robot", rr.Points2D.from_fields(radii=0.18 / self.grid.resolution_m, colors=[220, 40, 40, 110]), static=True)
        head = self.px(xy + 0.25 * np.column_stack([np.cos(th), np.sin(th)])) - self.px(xy)
        rr.send_columns("top/heading", indexes=tc, columns=rr.Arrows2D.columns(origins=self.px(xy), vectors=head), recording=rec)
        rec.log("top/heading", rr.Arrows2D.from_fields(colors=[220, 40, 40]), static=True)
        rr.send_columns("top/trail", indexes=tc, columns=rr.Points2D.columns(positions=self.px(xy)), recording=rec)
        rec.log("top/trail", rr.Points2D.from_fields(radii=0.8, colors=[220, 40, 40]), static=True)
        rr.send_columns("top/odometry", indexes=tc, columns=rr.Points2D.columns(positions=self.px(log.odom_pose[:, :2])), recording=rec)
        rec.log("top/odometry", rr.Points2D.from_fields(radii=2.0, colors=[250, 200, 30]), static=True)
        rr.send_columns("top/estimate", indexes=tc, columns=rr.Points2D.columns(positions=self.px(log.est_pose[:, :2])), recording=rec)
        rec.log("top/estimate", rr.Points2D.from_fields(radii=2.0, colors=[60, 120, 250]), static=True)
        rr.send_columns("top/ghost", indexes=tc, columns=rr.Points2D.columns(positions=self.px(log.ghost_xy_m)), recording=rec)
        rec.log("top/ghost", rr.Points2D.from_fields(radii=3.0, colors=[40, 200, 200, 160], labels=["ghost"]), static=True)
        # sonar rays: 8 strips a row, from each transducer to its echo (or 5 m)
        sp = np.asarray(sonar_poses, float)
        c, s = np.cos(th)[:, None], np.sin(th)[:, None]
        ox = xy[:, :1] + c * sp[None, :, 0] - s * sp[None, :, 1]
        oy = xy[:, 1:] + s * sp[None, :, 0] + c * sp[None, :, 1]
        ang = th[:, None] + sp[None, :, 2]
        rng_m = np.where(log.sonar_m < 0, 5.0, log.sonar_m)
        ex, ey = ox + rng_m * np.cos(ang), oy + rng_m * np.sin(ang)
        a = self.px(np.stack([ox, oy], -1).reshape(-1, 2))
        b = self.px(np.stack([ex, ey], -1).reshape(-1, 2))
        rays = np.stack([a, b], axis=1)  # (n*8, 2, 2)
        rr.send_columns("top/sonar", indexes=tc, columns=rr.LineStrips2D.columns(strips=list(rays)).partition([8] * n), recording=rec)
        rec.log("top/sonar", rr.LineStrips2D.from_fields(colors=[240, 200, 60, 90], radii=0.3), static=True)
        # and each ray's 30 degree cone out to its range: the wedge a sonar hears
        fan = np.linspace(-np.radians(15.0), np.radians(15.0), 5)
        arc = ang[..., None] + fan  # (n, 8, 5)
        wx, wy = ox[..., None] + rng_m[..., None] * np.cos(arc), oy[..., None] + rng_m[..., None] * np.sin(arc)
        o = np.stack([ox, oy], -1)[:, :, None, :]
        wedge = np.concatenate([o, np.stack([wx, wy], -1), o], axis=2)  # (n, 8, 7, 2)
        cones = self.px(wedge.reshape(-1, 2)).reshape(n * 8, 7, 2)
        rr.send_columns("top/sonar_cones", indexes=tc, columns=rr.LineStrips2D.columns(strips=list(cones)).partition([8] * n), recording=rec)
        rec.log("top/sonar_cones", rr.LineStrips2D.from_fields(colors=[240, 200, 60, 60], radii=0.25), static=True)
        # 3-D robot: pose and spinning wheels
        quat = np.column_stack([np.zeros(n), np.zeros(n), np.sin(0.5 * th), np.cos(0.5 * th)])  # xyzw
        trans = np.column_stack([xy, np.full(n, 0.05)])
        rr.send_columns("world/robot", indexes=tc, columns=rr.Transform3D.columns(translation=trans, quaternion=quat), recording=rec)
        rec.log("world/robot/body", rr.Boxes3D(centers=[[-0.01, 0.0, 0.035]], half_sizes=[[0.165, 0.1395, 0.055]], colors=[185, 20, 15], fill_mode="solid"), static=True)
        rec.log("world/robot/sonar_ring", rr.Points3D([[p[0], p[1], 0.04] for p in sp], radii=0.012, colors=[215, 190, 50]), static=True)
        rec.log("world/robot/heading", rr.Arrows3D(origins=[[0.0, 0.0, 0.1]], vectors=[[0.35, 0.0, 0.0]], colors=[250, 250, 250], radii=0.012),
                static=True)
        for k, (name, y) in enumerate((("left_wheel", 0.5 * AMIGOBOT.track_m), ("right_wheel", -0.5 * AMIGOBOT.track_m))):
            phi = log.wheel_angle_rad[:, k]
            wq = np.column_stack([np.zeros(n), np.sin(0.5 * phi), np.zeros(n), np.cos(0.5 * phi)])
            rr.send_columns(f"world/robot/{name}", indexes=tc,
                            columns=rr.Transform3D.columns(translation=np.tile([0.0, y, 0.0], (n, 1)), quaternion=wq), recording=rec)
            rec.log(f"world/robot/{name}/tyre", rr.Boxes3D(half_sizes=[[0.05, 0.0125, 0.05]], colors=[25, 25, 25], fill_mode="solid"), static=True)
            rec.log(f"world/robot/{name}/spoke", rr.LineStrips3D([[[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]]], colors=[230, 230, 230], radii=0.004), static=True)
        pe = np.hypot(*(log.est_pose[:, :2] - xy).T)
        series = {
            "plots/localisation/pose_error_m": pe,
            "plots/localisation/odometry_error_m": np.hypot(*(log.odom_pose[:, :2] - xy).T),
            "plots/tracking/crosstrack_m": log.crosstrack_m,
            "plots/tracking/heading_error_rad": log.heading_err_rad,
            "plots/wheels/left_cmd": log.wheel_cmd_radps[:, 0],
            "plots/wheels/left_encoder": log.wheel_meas_radps[:, 0],
            "plots/wheels/right_cmd": log.wheel_cmd_radps[:, 1],
            "plots/wheels/right_encoder": log.wheel_meas_radps[:, 1],
        }
        for i in range(log.sonar_m.shape[1]):
            series[f"plots/sonar/{i}"] = log.sonar_m[:, i]
        for path, values in series.items():
            rr.send_columns(path, indexes=tc, columns=rr.Scalars.columns(scalars=values), recording=rec)

    def log_walkers(self, t_s: np.ndarray, xy_m: np.ndarray, radii_m: np.ndarray, height_m: float) -> None:
        """People walking, at the log rate: discs on the top view (with the trail's time
        range), cylinders-as-boxes in 3-D. ``xy_m (N, W, 2)`` [m] at ``t_s (N,)``."""
        n, w = xy_m.shape[:2]
        if n == 0 or w == 0:
            return
        rec = self.rec
        tc = [rr.TimeColumn("sim_time", duration=t_s)]
        rr.send_columns("top/walkers", indexes=tc, columns=rr.Points2D.columns(positions=self.px(xy_m.reshape(-1, 2))).partition([w] * n),
                        recording=rec)
        rec.log("top/walkers", rr.Points2D.from_fields(radii=np.asarray(radii_m) / self.grid.resolution_m, colors=[50, 115, 215, 170],
                                                       labels=[f"walker {i}" for i in range(w)]), static=True)
        rr.send_columns("top/trail_walkers", indexes=tc, columns=rr.Points2D.columns(positions=self.px(xy_m.reshape(-1, 2))).partition([w] * n),
                        recording=rec)
        rec.log("top/trail_walkers", rr.Points2D.from_fields(radii=0.6, colors=[50, 115, 215]), static=True)
        centres = np.concatenate([xy_m.reshape(-1, 2), np.full((n * w, 1), 0.5 * height_m)], axis=1)
        rr.send_columns("world/walkers", indexes=tc, columns=rr.Boxes3D.columns(centers=centres).partition([w] * n), recording=rec)
        half = [[r, r, 0.5 * height_m] for r in np.asarray(radii_m, float)]
        rec.log("world/walkers", rr.Boxes3D.from_fields(half_sizes=half, colors=[50, 115, 215], fill_mode="solid"), static=True)

    def log_replans(self, replans) -> None:
        """Each path planned again mid-run, shown from the moment it was planned.
        ``replans``: ``[(t_s, path_xy_m (K, 2)), ...]``."""
        for k, (t_s, path) in enumerate(replans, 1):
            self.rec.set_time("sim_time", duration=float(t_s))
            self.rec.log("top/replans", rr.LineStrips2D([self.px(np.asarray(path))], colors=[250, 120, 30], radii=1.0,
                                                          labels=[f"replan {k}"]))
        self.rec.reset_time()

    def log_summary(self, summary_json: str) -> None:
        self.rec.log("summary", rr.TextDocument(summary_json, media_type="text/plain"), static=True)

    def close(self) -> None:
        """Flush and close. A live viewer that never came up (no display) is reported in
        one line; the file sink is written all the same."""
        try:
            self.rec.flush(timeout_sec=10.0 if self.spawn else 1e38)
        except RuntimeError as exc:
            if not self.spawn:
                raise
            import sys

            print(f"gaplan-run: warning: the live rerun viewer could not be reached ({str(exc).splitlines()[0]}); "
                  f"the recording file is complete", file=sys.stderr)
        self.rec.disconnect()
