"""The closed loop, as the robot works. Every physics step: read the plant -> odometry
-> pose estimate -> follower command -> supervisor gate -> drive base -> faults ->
``mj_step``. Every sensor tick: estimator update, monitors, guard, log row."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..config import Scenario
from ..grid.cspace import ARIA_ROBOT_RADIUS_M, CSpace
from ..robot import AMIGOBOT
from ..nav.estimator import PoseEstimator
from ..nav.events import event
from ..nav.guard import SonarGuard
from ..nav.monitors import SlipMonitor
from ..nav.mission import Goal, Mission
from ..nav.movers import MoverWatch, YieldRule
from ..nav.obstacle_layer import SEEN_MIN_ECHOES, SEEN_MIN_ECHOES_SEQUENTIAL, ObstacleLayer
from ..nav.supervisor import Supervisor
from ..nav.drive import DriveBase
from ..nav.profile import PathProfile, limits_from, profile
from .faults import FaultSchedule, world_scene
from .log import COLLISIONS_LISTED, Collisions, Crosstrack, SimResult, TickLog
from .plant import Plant
from .sensors import Sensors, mujoco_senses
from .walkers import Walkers
from .scene import Scene

#: Speed limits while the localisation is in doubt [m/s], [rad/s].
DOUBT_V_MPS = 0.05
DOUBT_W_RADPS = 0.3


def start_yaw(scn: Scenario, prof: PathProfile, start_heading_rad: float | None = None) -> float:
    """``start_yaw_deg`` if given, else the start place's heading (a dock's), else facing
    along the first 10 cm of the path."""
    if scn.start_yaw_deg is not None:
        return math.radians(scn.start_yaw_deg)
    if start_heading_rad is not None:
        return float(start_heading_rad)
    j = min(len(prof.xy_m) - 1, max(1, int(round(0.1 / prof.ds_m))))
    d = prof.xy_m[j] - prof.xy_m[0]
    return math.atan2(d[1], d[0])


def simulate(scn: Scenario, cspace: CSpace, path_xy_m: np.ndarray, goal_xy_m: np.ndarray, *, on_progress=None,
             viewer: bool = False, scene: Scene | None = None, rng: np.random.Generator | None = None, replan=None,
             mission: Mission | None = None, start_heading_rad: float | None = None) -> SimResult:
    """Run the closed loop until the goal is reached (and the robot nearly still) or
    ``sim.max_time`` passes. ``on_progress(t_s)`` is called about once a simulated second.

    Faults (``scenario.faults``) act in the world or the sensors, never in the robot's
    belief; ``rng`` draws them (the run's generator, after planning).

    If the robot believes it is more than ``controller.replan_distance`` off the path
    (or the guard holds it up) it stops — ramping down, never driving on — and
    ``replan((x, y, theta)[, echoes]) -> path (K, 2) | None`` plans again from where it
    believes it is, up to ``controller.max_replans`` times; without a new path the run
    ends ``not_reached`` where it stopped. ``mission`` (`gaplan_mj.nav.mission.Mission`):
    the goals in order, ``goal_xy_m`` first, each next leg planned when one is reached
    (None: ``goal_xy_m`` alone, any heading). ``start_heading_rad``: the start place's.
    """
    rng = rng if rng is not None else np.random.default_rng(scn.planner.seed)
    c, s, lim = scn.controller, scn.sim, limits_from(scn.controller)
    prof = profile(path_xy_m, lim)
    yaw0 = start_yaw(scn, prof, start_heading_rad)
    mission = mission or Mission([Goal(np.asarray(goal_xy_m, float))], None, s.goal_tolerance, math.radians(s.goal_heading_tolerance_deg))
    scene = _checked(scn, scene or world_scene(scn, cspace.grid, prof.xy_m[0], yaw0, viewer=viewer, keep_clear_xy_m=[g.xy_m for g in mission.goals]))
    plant = Plant(scene)
    dt = plant.dt
    faults, sensors = FaultSchedule(scn.faults, dt, rng, cspace), Sensors(scn.robot.sensors, plant, scene.boxes_xyxy_m, rng)
    est = PoseEstimator((prof.xy_m[0][0], prof.xy_m[0][1], yaw0), c.localisation, c.pose_source, c.heading_source,
                        plant.sonar_mounts, scene.walls_xyxy_m, plant.sonar_range_m, faults.odometry_scales, sensors.sonar.cone)
    sw = Software.of(c, lim, est, plant.sonar_mounts, cspace.grid, sensors.sonar.ideal)
    leg_supervisor = LegSupervisors(scn, lim, replan, _body_clearance(cspace) if c.type == "rpp" else None, prof, sw)
    sup, drive, track, hits = leg_supervisor(mission.goal), DriveBase(lim, c, plant.torque_limit_Nm), Crosstrack(), Collisions()
    n_max, every, log = _ticks(s, dt)
    on_replan = sw.guard.reset if sw.guard is not None else _nothing
    walkers = Walkers(scn.world.walkers, dt, s.stop_speed, lim.decel, plant.sonar_mounts, sensors.sonar.cone) if scn.world.walkers else None
    v_cap, w_cap, mj_sensing = math.inf, math.inf, mujoco_senses(scn)
    if viewer:
        plant.open_viewer()
    # looked up once, not every step: fixed for the run (not the supervisor: it changes with each leg)
    read, on_step, gyro_rate, actuate, add_crosstrack = plant.read, est.on_step, sensors.gyro.rate, plant.actuate, track.add
    t0, step, next_progress = time.perf_counter(), 0, 1.0
    try:
        for step in range(n_max):
            t = step * dt
            phl, phr, wl, wr, yaw_rate, tx, ty, tth = read()
            pose = on_step(phl, phr, gyro_rate(yaw_rate) * dt, (tx, ty, tth))
            cmd = sup.command(pose, dt)
            actuate(*drive(*sup.gate(t, v_cap, w_cap), wl, wr, est.drive_scales, dt))
            add_crosstrack(ct_true := sup.truth.locate(tx, ty)[1])
            tick = step % every == 0
            if walkers is not None:
                sup.note(walkers.step(step, plant, every * dt if tick else None, drive.v, drive.w, tx, ty))
            if step in faults.steps:
                for ev in faults.before_step(step, t, plant):
                    sup.note(ev)
            plant.step(sense=tick and mj_sensing)
            if step in faults.steps:
                faults.after_step(step, plant)
            if tick:
                sonar = sensors.sweep(t, plant, faults)
                v_cap, w_cap = _sweep(t, every * dt, sonar, sw, sup, drive.v)
                log.row(t, (tx, ty, tth), est.odom.pose, est.pose, sup.follower.reference_xy(), (drive.target_l, drive.target_r), (wl, wr), (phl, phr),
                        sensors.sonar.hold(sonar), ct_true, cmd.heading_err, drive.v, drive.w, yaw_rate)
                plant.sync_viewer()
            if plant.touching_walls():
                sup.note(hits.touch(t, tx, ty))
            if t >= next_progress and on_progress is not None:
                next_progress += 1.0
                on_progress(t)
            if not sup.settle(t, dt, wl, wr, est, sw.slip.speed, on_replan):
                nxt = mission.advance(t + dt, sup, est.pose, plant.true_pose(), _hits(hits, walkers), track, leg_supervisor)
                if nxt is None:
                    break
                sup = nxt
                on_replan()
    except KeyboardInterrupt:
        sup.status = "interrupted"
    finally:
        plant.close()
    wall_s = time.perf_counter() - t0
    return _result(sup, sw, plant, log, track, hits, prof, yaw0, cspace, (step + 1), wall_s, mission, walkers)


def _checked(scn: Scenario, scene: Scene) -> Scene:
    """``scene``, if it holds every wall this run's sensors can read."""
    if scene.rays_apart and mujoco_senses(scn):
        raise ValueError("simulate: the scene holds only the walls the body can touch (rays_apart), but this run reads "
                         "MuJoCo's rangefinders; build its scene with world_scene(scn, ...)")
    return scene


def _ticks(s, dt_s: float) -> tuple[int, int, TickLog]:
    """The run's step budget, the steps per sensor tick, and the log for its ticks."""
    n_max = int(math.ceil(s.max_time / dt_s))
    every = max(1, int(round(1.0 / (s.log_hz * dt_s))))
    return n_max, every, TickLog(n_max // every + 2)


@dataclass
class Software:
    """The robot's components that work on each sweep, each with its own interface: the
    pose estimate, the slip monitor, the sonar guard (None: off), the watch for things
    that move, the rule that gives way to them (None: off), and the obstacle layer."""

    est: PoseEstimator
    slip: SlipMonitor
    guard: SonarGuard | None
    movers: MoverWatch
    yielder: YieldRule | None
    obstacles: ObstacleLayer

    @classmethod
    def of(cls, c, lim, est: PoseEstimator, sonar_mounts: np.ndarray, grid, sonars_at_once: bool = True) -> "Software":
        guard = SonarGuard(sonar_mounts, lim.decel, c.replan_distance, c.wait_s) if c.sonar_guard else None
        decay = c.mark_decay_s if c.mark_decay_s is not None else math.inf
        return cls(est, SlipMonitor(), guard, MoverWatch(sonar_mounts), YieldRule(lim.decel) if c.yield_to_movers else None,
                   ObstacleLayer(grid, sonar_mounts, decay, SEEN_MIN_ECHOES if sonars_at_once else SEEN_MIN_ECHOES_SEQUENTIAL))

    def room(self) -> tuple[float, float] | None:
        """The AmigoBot's room to turn in place and to back up [m] by the guard's last
        readings (`SonarGuard.room_m`); None without the guard."""
        if self.guard is None:
            return None
        return self.guard.room_m(AMIGOBOT.rear_m, AMIGOBOT.half_width_m, AMIGOBOT.circumradius_m)


def _hits(hits: Collisions, walkers: Walkers | None) -> int:
    """Collisions so far: with walls, and with walkers while the robot moved."""
    return hits.count + (walkers.collisions if walkers is not None else 0)


class LegSupervisors:
    """Makes the supervisor of each leg with the run's settings: ``(goal, path (K, 2) or
    None for the first, events list to carry on) -> Supervisor`` following the path."""

    def __init__(self, scn: Scenario, lim, replan, clearance, first: PathProfile, sw: Software):
        self.c, self.s, self.lim, self.replan, self.clearance, self.first = scn.controller, scn.sim, lim, replan, clearance, first
        self.sw = sw

    def __call__(self, goal: Goal, path_m: np.ndarray | None = None, events=None) -> Supervisor:
        # The robot aims at half the tolerances by its own belief, so that a little
        # odometry drift does not leave it outside them in truth, which is what is judged.
        s = self.s
        sp = Supervisor(self.c, goal.xy_m, 0.5 * s.goal_tolerance, s.stop_speed, self.lim, self.replan, self.clearance,
                        goal.heading_rad, 0.5 * math.radians(s.goal_heading_tolerance_deg), events, self.sw.obstacles, self.sw.movers,
                        self.sw.room)
        sp.follow(self.first if path_m is None else profile(path_m, self.lim))
        return sp


def _body_clearance(cspace: CSpace):
    """``(x, y) -> [m]``: how far the robot's disc (ARIA's radius) is from the walls."""
    def clearance_m(x: float, y: float) -> float:
        return float(cspace.clearance(np.array([[x, y]]))[0]) - ARIA_ROBOT_RADIUS_M
    return clearance_m


def _nothing() -> None:
    pass


def _sweep(t: float, dt_s: float, sonar: np.ndarray, sw: Software, sup: Supervisor, v_mps: float) -> tuple[float, float]:
    """One sensor tick: correct the pose, judge slip and the pose's health, watch for
    movers, cap the speed by the guard and the yield rule. Returns the caps ``(v [m/s],
    w [rad/s])`` until the next."""
    est, slip, guard = sw.est, sw.slip, sw.guard
    est.on_sweep(t, sonar)
    # in doubt (the sweeps have disagreed for 0.1 s and a nearby pose does not explain
    # them), creep until it agrees again or gives up
    w_cap = DOUBT_W_RADPS if est.in_doubt else math.inf
    if est.can_relocalise:
        ev = slip.check(t, est.pose, est.wheel_travel_m(), est.drive_scales, est.tracking, est.resets)
        if ev is not None:
            # the ghost only: the rate limiter keeps its full deceleration, which is the
            # robot's ability to stop
            sup.follower.time_scale = slip.speed
            sup.note(ev)
        if sup.lost is None:
            why = est.health(1.0 / dt_s)
            if why is not None:
                # driving on a pose nobody can vouch for is how robots meet walls: stop,
                # and only go on if a wider search, standing still, finds where it is
                sup.stop(event("localisation_untrusted", t, why=why), lost="scales" if why.startswith("wheel scales") else "lost")
    unmapped = est.unmapped_mask(sonar)
    sw.movers.update(t, sonar, unmapped, est.pose)
    sw.obstacles.observe(t, est.pose, sonar)
    v_cap = guard.cap(sonar, v_mps, t, est.pose, unmapped, est.explained_leads()) if guard is not None else math.inf
    if sw.yielder is not None:
        y_cap, ev = sw.yielder.cap(t, dt_s, sw.movers, v_mps, est.pose)
        # giving way, it stands: no turning on the spot into the person passing
        v_cap, w_cap = min(v_cap, y_cap), min(w_cap, y_cap)
        sup.note(ev)
    if w_cap < math.inf:
        v_cap = min(v_cap, DOUBT_V_MPS)
    if guard is not None:
        # backing up (`BackUp`) the robot is not held up by what is ahead
        ev = guard.judge(t, dt_s, v_cap, sup.cmd.crosstrack, sup.stopping, sup.follower.done, sw.movers.moved_recently(t) or sup.cmd.v < 0.0)
        if ev is not None:
            sup.stop(ev, by_guard=True)
    return v_cap, w_cap


def _result(sup: Supervisor, sw: Software, plant: Plant, log: TickLog, track: Crosstrack, hits: Collisions,
            prof: PathProfile, yaw0: float, cspace: CSpace, steps: int, wall_s: float, mission: Mission, walkers=None) -> SimResult:
    sim_t = steps * plant.dt
    est = sw.est
    true = plant.true_pose()
    if not mission.leg.closed:  # interrupted, or out of time: the last leg ends here
        mission.close(sim_t, sup, true, _hits(hits, walkers), track)
    # the truth at the last goal driven to, as its leg was judged when it ended (a leg
    # that could not be planned was never driven)
    last = [leg for i, leg in enumerate(mission.legs) if i == 0 or leg.path is not None][-1]
    final, heading_err = last.final_distance_m, last.heading_error_deg
    status = sup.status
    if status == "reached" and final > mission.tol:
        status = "not_reached"
        sup.note(event("false_goal", sim_t, distance_m=final))
    elif status == "reached" and heading_err is not None and abs(heading_err) > math.degrees(mission.heading_tol):
        status = "not_reached"
        sup.note(event("false_heading", sim_t, error_deg=heading_err, tolerance_deg=math.degrees(mission.heading_tol)))
    if hits.count > COLLISIONS_LISTED:
        sup.note(event("collisions_total", sim_t, count=hits.count))
    walked_into = walkers.collisions if walkers is not None else 0  # not those of a robot standing still
    if (hits.count or walked_into) and status != "interrupted":
        status = "collision"
    if len(mission.legs) > 1 and status != "interrupted" and mission.status() != "reached":
        status = mission.status()  # a mission's is its first failing leg's
    lg = log.freeze()
    pose = est.pose
    fx, fy = true[0], true[1]
    pose_err = math.hypot(pose[0] - fx, pose[1] - fy)
    used, rejected = est.sonar_counts
    replans = [r for leg in mission.legs[:-1] for r in leg.replans] + list(sup.replans)
    return SimResult(
        status=status, reached=status == "reached", reach_time_s=sup.reached_at_s,
        collisions=hits.count + walked_into, max_crosstrack_m=track.max, rms_crosstrack_m=track.rms, final_distance_m=final,
        min_time_s=prof.min_time_s, sim_time_s=sim_t, wall_time_s=wall_s, steps=steps,
        min_clearance_m=float(cspace.clearance(lg.true_pose[:, :2]).min()) if log.k else float("nan"),
        odometry_drift_m=math.hypot(est.odom.x - fx, est.odom.y - fy), realtime_factor=sim_t / max(wall_s, 1e-9),
        start_yaw_rad=yaw0, log=lg, events=sup.events, pose_error_m=pose_err, max_pose_error_m=max(log.pose_err_max_m, pose_err),
        wheel_scales=est.wheel_scales, sonar_used=used, sonar_rejected=rejected, relocalisations=est.relocalisations,
        replans=replans, guard_stops=sum(leg.guard_stops for leg in mission.legs[:-1]) + sup.guard_stops,
        final_heading_error_deg=heading_err, legs=mission.legs, walkers=_walker_report(walkers),
        waits=sw.yielder.waits if sw.yielder is not None else 0, wait_time_s=sw.yielder.wait_time_s if sw.yielder is not None else 0.0,
        marks=len(sw.obstacles), marks_cleared=sw.obstacles.cleared, marks_decayed=sw.obstacles.decayed,
    )


def _walker_report(walkers: Walkers | None) -> dict | None:
    if walkers is None:
        return None
    return {"collisions": walkers.collisions, "collisions_robot_still": walkers.collisions_stopped,
            "collisions_unavoidable": walkers.collisions_unavoidable,
            "min_separation_m": walkers.min_separation_m, "time_within_s": dict(walkers.time_within_s),
            "t_s": np.asarray(walkers.t_log), "xy_m": np.asarray(walkers.xy_log).reshape(len(walkers.t_log), -1, 2),
            "radii_m": walkers.radii}
