"""Drive the AmigoBot along the planned path in MuJoCo, the controller every physics step.

Sensors (sonar rays, IMU, pose) are computed on log ticks only (``sim.log_hz``):
eight rays against every wall box each 2 ms step would triple the cost of a step and
nobody reads them that often. Between ticks the encoders are read straight from the
wheel joints — the very values the ``jointpos``/``jointvel`` sensors report.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field

import mujoco
import numpy as np

from .config import Scenario
from .control import (
    TICK_M, TRACK_M, WHEEL_RADIUS_M, GoalApproach, Odometry, PathTracker, PIDController, PLeaderController,
    RateLimiter, WheelPID, wheel_targets,
)
from .cspace import CSpace
from .localisation import LOST_TICKS, SCALE_RANGE
from .scene import Scene, build_scene
from .trajectory import Limits, PathProfile, limits_from, profile

SONAR_NAMES = [f"sonar_{i}" for i in range(8)]


@dataclass
class SimLog:
    """Samples at the log rate. Shapes ``(N,)`` or ``(N, k)``; units in the names."""

    t_s: np.ndarray
    true_pose: np.ndarray  # (N, 3) x [m], y [m], theta [rad]
    odom_pose: np.ndarray  # (N, 3) dead reckoning alone
    est_pose: np.ndarray  # (N, 3) what the controller steers by (odometry + sonar localisation)
    ghost_xy_m: np.ndarray  # (N, 2)
    crosstrack_m: np.ndarray
    heading_err_rad: np.ndarray
    v_cmd_mps: np.ndarray
    w_cmd_radps: np.ndarray
    wheel_cmd_radps: np.ndarray  # (N, 2) left, right
    wheel_meas_radps: np.ndarray  # (N, 2)
    wheel_angle_rad: np.ndarray  # (N, 2)
    sonar_m: np.ndarray  # (N, 8), -1 where nothing within 5 m
    gyro_z_radps: np.ndarray


@dataclass
class SimResult:
    status: str  # reached | not_reached | collision | interrupted
    reached: bool
    reach_time_s: float | None
    collisions: int
    max_crosstrack_m: float
    rms_crosstrack_m: float
    final_distance_m: float
    min_time_s: float
    sim_time_s: float
    wall_time_s: float
    steps: int
    min_clearance_m: float
    odometry_drift_m: float
    realtime_factor: float
    start_yaw_rad: float
    log: SimLog | None = None
    events: list[str] = field(default_factory=list)
    #: Final and worst distance between the pose the controller used and the truth [m].
    pose_error_m: float = 0.0
    max_pose_error_m: float = 0.0
    #: Wheel scale factors the localisation learnt ``(left, right)``; None without it.
    wheel_scales: tuple[float, float] | None = None
    sonar_used: int = 0
    sonar_rejected: int = 0
    relocalisations: int = 0
    #: ``(t_s, path_xy_m (K, 2))`` for each path driven after a replan.
    replans: list[tuple[float, np.ndarray]] = field(default_factory=list)
    guard_stops: int = 0


def sonar_poses(model: mujoco.MjModel) -> np.ndarray:
    """``(8, 3)`` sonar mountings in the robot frame: x [m], y [m], heading [rad] (the
    rangefinder looks along its site's z axis)."""
    out = []
    for name in SONAR_NAMES:
        site = model.site(name)
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, site.quat)
        z = mat.reshape(3, 3)[:, 2]
        out.append((float(site.pos[0]), float(site.pos[1]), math.atan2(z[1], z[0])))
    return np.asarray(out)


def start_yaw(scn: Scenario, prof: PathProfile) -> float:
    """``start_yaw_deg`` if given, else facing along the first 10 cm of the path."""
    if scn.start_yaw_deg is not None:
        return math.radians(scn.start_yaw_deg)
    j = min(len(prof.xy_m) - 1, max(1, int(round(0.1 / prof.ds_m))))
    d = prof.xy_m[j] - prof.xy_m[0]
    return math.atan2(d[1], d[0])


def _yaw(q) -> float:
    w, x, y, z = float(q[0]), float(q[1]), float(q[2]), float(q[3])
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _compose(a, b):
    """SE(2) ``a * b`` for poses ``(x, y, theta)``."""
    c, s_ = math.cos(a[2]), math.sin(a[2])
    return a[0] + c * b[0] - s_ * b[1], a[1] + s_ * b[0] + c * b[1], a[2] + b[2]


def _inverse(a):
    c, s_ = math.cos(a[2]), math.sin(a[2])
    return -c * a[0] - s_ * a[1], s_ * a[0] - c * a[1], -a[2]


#: The speed guard. A sonar's echo says something lies at that range somewhere in its
#: 30 degree cone, not on its axis: an echo counts if any point of its arc lies in the
#: corridor the body sweeps driving straight on (half-width plus a margin). The robot
#: keeps a gap it can stop within at half its deceleration, after GUARD_LATENCY_S of
#: driving on (a sweep's age, the wheels' lag), plus a buffer [m].
GUARD_SONARS = (1, 2, 3, 4)
GUARD_HALF_WIDTH_M = 0.14 + 0.03
GUARD_FRONT_M = 0.16
GUARD_BUFFER_M = 0.03
GUARD_LATENCY_S = 0.1
GUARD_DECEL_SHARE = 0.5
SONAR_HALF_CONE_RAD = math.radians(15.0)
#: Stopped because lost, the robot searches this far ([m], [rad]) once it has this many
#: sweeps taken at rest.
RELOC_WIDE = (1.0, math.pi)
RELOC_WIDE_SWEEPS = 5
#: ... where, if the filter was tracking when the robot stopped, an echo nearer than
#: the map says costs this share (it may be of something the map does not hold, like
#: what stopped the robot).
RELOC_WIDE_SHORT_WEIGHT = 0.1
#: Wheel slip: sweeps compared (0.2 s), the travel mismatch that counts, the least
#: travel it is judged on [m], and how the profile is slowed (factor, floor).
SLIP_WINDOW = 10
SLIP_RATIO = 0.25
SLIP_MIN_M = 0.08
SLIP_BACKOFF = 0.75
SLIP_SPEED_MIN = 0.35
#: At rest this long at the path's end but outside the goal tolerance, the robot
#: turns to the goal and creeps onto it [s].
DOCK_AFTER_S = 0.5
#: Speed limits while the localisation is in doubt [m/s], [rad/s].
DOUBT_V_MPS = 0.05
DOUBT_W_RADPS = 0.3
#: Contacts closer together than this are one collision [s].
COLLISION_GAP_S = 0.5
#: The guard holding the robot still this long counts as being stuck: stop and replan.
GUARD_STUCK_S = 2.0
#: Slowed by the guard below this [m/s] while more than this share of
#: ``replan_distance`` off the path for this long [s]: the robot follows a wall, not
#: its path, and stops to replan.
GUARD_SLOW_MPS = 0.05
GUARD_OFF_PATH_SHARE = 0.5
GUARD_OFF_PATH_S = 0.5
#: Echoes of what the map does not hold are kept this long for a replan [s].
UNMAPPED_WINDOW_S = 4.0


def guard_arcs(mounts: np.ndarray, n: int = 7) -> list[tuple[int, list[tuple[float, float, float, float]]]]:
    """Per guard sonar, ``n`` rays across its cone as ``(mount x, mount y, cos, sin)``
    in the robot frame."""
    out = []
    for i in GUARD_SONARS:
        mx, my, ma = (float(v) for v in mounts[i])
        out.append((i, [(mx, my, math.cos(a), math.sin(a)) for a in np.linspace(ma - SONAR_HALF_CONE_RAD, ma + SONAR_HALF_CONE_RAD, n)]))
    return out


def guard_gap(ranges_m, arcs) -> float:
    """How far ahead of the body's front [m] the nearest echo of the guard sonars may
    lie in the corridor it sweeps driving straight on (inf: nothing there)."""
    ahead = math.inf
    for i, rays in arcs:
        r = float(ranges_m[i])
        if r < 0:
            continue
        for mx, my, c, s_ in rays:
            hx, hy = mx + r * c, my + r * s_
            if hx > 0.0 and abs(hy) < GUARD_HALF_WIDTH_M and hx - GUARD_FRONT_M < ahead:
                ahead = hx - GUARD_FRONT_M
    return ahead


def _set_down(cspace: CSpace, x: float, y: float) -> tuple[float, float]:
    """Where a kidnapper puts the robot down: the asked point if the body, turning,
    clears every wall there, else the nearest point within 0.5 m that does — nobody
    sets a robot down inside a wall."""
    need = 0.25  # the body's corners reach 0.22 m from the axle centre
    if float(cspace.clearance(np.array([[x, y]]))[0]) >= need:
        return x, y
    a = np.linspace(0.0, 2.0 * math.pi, 72, endpoint=False)
    r = np.arange(1, 51) * 0.01
    cand = (np.array([x, y])[None, None] + r[:, None, None] * np.stack([np.cos(a), np.sin(a)], -1)[None]).reshape(-1, 2)
    ok = np.flatnonzero(cspace.clearance(cand) >= need)
    return (float(cand[ok[0], 0]), float(cand[ok[0], 1])) if len(ok) else (x, y)


def world_scene(scn: Scenario, grid, start_xy_m, yaw_rad: float) -> Scene:
    """The scene the robot drives in: the map's walls, and the faults that live in the
    world (the true left wheel, the floor's friction, boxes the map does not hold)."""
    f = scn.faults
    return build_scene(grid, start_xy_m, yaw_rad, timestep_s=scn.sim.timestep, floor_friction=f.floor_friction,
                       left_wheel_radius_scale=1.0 + f.wheel_radius_error, obstacles_xyxy_m=f.obstacles)


def simulate(
    scn: Scenario,
    cspace: CSpace,
    path_xy_m: np.ndarray,
    goal_xy_m: np.ndarray,
    *,
    on_progress=None,
    viewer: bool = False,
    scene: Scene | None = None,
    rng: np.random.Generator | None = None,
    replan=None,
) -> SimResult:
    """Run the closed loop until the goal is reached (and the robot nearly still) or
    ``sim.max_time`` passes. ``on_progress(t_s)`` is called about once a simulated second.

    Faults (``scenario.faults``) act in the simulated world or sensors, never in the
    controller's belief: the left wheel's true radius and the floor friction are in the
    scene; the odometry error is the encoders' (a per-run scale error, as MobileSim);
    the shove is an impulse on the body; sonar noise is on the readings. ``rng`` draws
    them (the run's generator, after planning).

    The controller steers by the odometry, corrected against the map by the sonar EKF
    (``controller.localisation: sonar``) 50 times a second; in between, the correction
    is held as a map-to-odometry transform, as ROS's ``map -> odom``. The sonar guard
    caps the speed so the robot can stop before what its front sonars see.

    If the robot believes it is more than ``controller.replan_distance`` off the path
    (or the guard holds it still for ``GUARD_STUCK_S``) it stops — ramping down, never
    driving on — and ``replan((x, y, theta)) -> path (K, 2) | None`` plans again from
    where it believes it is, up to ``controller.max_replans`` times; without a new path
    the run ends ``not_reached`` where it stopped.
    """
    rng = rng if rng is not None else np.random.default_rng(scn.planner.seed)
    c, s = scn.controller, scn.sim
    lim = limits_from(c)
    prof = profile(path_xy_m, lim)
    min_time = prof.min_time_s
    yaw0 = start_yaw(scn, prof)
    start = prof.xy_m[0]
    f = scn.faults
    if scene is None:
        scene = world_scene(scn, cspace.grid, start, yaw0)
    m = scene.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    dt = m.opt.timestep
    sensor_off = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    m.opt.disableflags |= sensor_off

    jl, jr = m.joint("left_wheel"), m.joint("right_wheel")
    ql, qr = int(jl.qposadr[0]), int(jr.qposadr[0])
    vl, vr = int(jl.dofadr[0]), int(jr.dofadr[0])
    walls_id = m.body("walls").id
    wall_geoms = np.flatnonzero(m.geom_bodyid == walls_id)
    g_lo, g_hi = (int(wall_geoms.min()), int(wall_geoms.max()) + 1) if wall_geoms.size else (0, 0)
    sonar_adr = [int(m.sensor(n).adr[0]) for n in SONAR_NAMES]
    gyro_adr = int(m.sensor("imu_gyro").adr[0]) + 2
    sonar_cutoff = float(m.sensor_cutoff[m.sensor(SONAR_NAMES[0]).id]) or 5.0

    e = f.odometry_error
    k_d, k_th = (1.0 + rng.uniform(-e, e), 1.0 + rng.uniform(-e, e)) if e > 0 else (1.0, 1.0)
    odom = Odometry((start[0], start[1], yaw0), WHEEL_RADIUS_M, TRACK_M, TICK_M, scale_dist=k_d, scale_rot=k_th)
    mounts = sonar_poses(m)
    arcs = guard_arcs(mounts)
    mount_cos, mount_sin = np.cos(mounts[:, 2]).tolist(), np.sin(mounts[:, 2]).tolist()
    ekf = None
    if c.localisation == "sonar" and c.pose_source != "truth":
        from .localisation import SonarEKF

        ekf = SonarEKF((start[0], start[1], yaw0), mounts, scene.walls_xyxy_m, TRACK_M, max_range_m=sonar_cutoff)
    # map -> odometry correction; the controller's pose is corr * odom.pose
    corr = (0.0, 0.0, 0.0)
    k_l = k_r = 1.0
    ekf_l = ekf_r = 0.0
    gyro_acc = 0.0
    base_id = m.body("base").id
    push_step = int(round(f.push.time_s / dt)) if f.push is not None else -1
    kidnap_step = int(round(f.kidnap.time_s / dt)) if f.kidnap is not None else -1
    push_force = (f.push.impulse_Ns[0] / dt, f.push.impulse_Ns[1] / dt) if f.push is not None else (0.0, 0.0)
    sonar_sigma = f.sonar_noise_m
    replan_d = c.replan_distance
    stopping = False
    lost: str | None = None  # why the localisation cannot be trusted, if it cannot
    still_since = 0.0
    n_replans = 0
    replans: list[tuple[float, np.ndarray]] = []

    def follow(p):
        return (PIDController(c, p, lim) if c.type == "pid" else PLeaderController(c, p, lim)), PathTracker(p)

    ctrl, truth = follow(prof)
    limiter = RateLimiter(lim)
    speed = 1.0  # the profile's time scale, lowered on slip
    approach = GoalApproach(goal_xy_m)
    docking = False
    end_rest_since = 0.0
    hist: list = []
    relocs_seen = 0
    slip_next = 0.0
    tau = float(m.actuator_ctrlrange[0, 1])
    wpid_l = WheelPID(c.wheel_kp, c.wheel_ki, c.wheel_kd, tau)
    wpid_r = WheelPID(c.wheel_kp, c.wheel_ki, c.wheel_kd, tau)
    use_truth = c.pose_source == "truth"
    use_gyro = c.heading_source == "gyro"
    guard = c.sonar_guard
    v_cap = math.inf
    w_cap = math.inf
    guard_held_s = 0.0
    guard_off_s = 0.0
    guard_stops = 0
    held_by_guard = False  # the last stop was the guard's: its replan marks what the sonars saw
    unmapped: deque[tuple[float, float, float]] = deque()  # (t [s], x [m], y [m]) of echoes no mapped wall explains
    gx, gy = float(goal_xy_m[0]), float(goal_xy_m[1])
    # The robot aims at half the tolerance by its own belief, so that a little odometry
    # drift does not leave it outside the tolerance in truth, which is what is judged.
    tol, still = 0.5 * s.goal_tolerance, s.stop_speed
    n_max = int(math.ceil(s.max_time / dt))
    every = max(1, int(round(1.0 / (s.log_hz * dt))))
    n_log = n_max // every + 2
    L = {k: np.zeros((n_log, w)) for k, w in (("true", 3), ("odom", 3), ("est", 3), ("ghost", 2), ("wcmd", 2), ("wmeas", 2), ("wang", 2), ("sonar", 8))}
    S = {k: np.zeros(n_log) for k in ("t", "ct", "he", "v", "w", "gyro")}
    k_log = 0
    ct_sq = 0.0
    ct_max = 0.0
    n_ct = 0
    pe_max = 0.0
    collisions = 0
    last_touch_s = -math.inf
    reached_at = None
    events: list[str] = []
    qpos, qvel, ctrl_arr, sd = d.qpos, d.qvel, d.ctrl, d.sensordata
    view = None
    if viewer:
        from mujoco import viewer as mj_viewer

        view = mj_viewer.launch_passive(m, d)
    next_progress = 1.0
    t0 = time.perf_counter()
    step = 0
    status = "not_reached"
    pose = odom.pose
    try:
        for step in range(n_max):
            t = step * dt
            phl, phr = float(qpos[ql]), float(qpos[qr])
            wl, wr = float(qvel[vl]), float(qvel[vr])
            # the gyro (body yaw rate; the IMU site is aligned with the body) read every step
            dth_g = float(qvel[5]) * dt
            gyro_acc += dth_g
            odom.update(phl, phr, dth_g if use_gyro else None)
            tx, ty = float(qpos[0]), float(qpos[1])
            tth = _yaw(qpos[3:7])
            pose = (tx, ty, tth) if use_truth else (_compose(corr, odom.pose) if ekf is not None else odom.pose)
            cmd = ctrl.command(pose, dt)
            if docking:
                cmd.v, cmd.w = approach.command(pose)
            if not stopping and abs(cmd.crosstrack) > replan_d:
                stopping = True
                events.append(f"left the path by {abs(cmd.crosstrack):.3f} m (> replan_distance {replan_d:g} m) at t = {t:.2f} s: stopping")
            if stopping:
                v, w = limiter(0.0, 0.0, dt)
            else:
                v, w = limiter(min(cmd.v, v_cap), max(-w_cap, min(w_cap, cmd.w)), dt)
            tl, tr = wheel_targets(v, w, scale_l=k_l, scale_r=k_r)
            ctrl_arr[0] = wpid_l(tl, wl, dt)
            ctrl_arr[1] = wpid_r(tr, wr, dt)
            _, ct_true, _, _ = truth.locate(tx, ty)
            act = abs(ct_true)
            ct_sq += act * act
            n_ct += 1
            if act > ct_max:
                ct_max = act
            tick = step % every == 0
            if tick:
                m.opt.disableflags &= ~sensor_off
            if step == kidnap_step:
                # the kidnapped robot: carried (wheels off the floor) to a new pose and
                # set down at rest; nothing the robot senses but its sonars says so
                kx, ky, kth = f.kidnap.offset
                qpos[0], qpos[1] = _set_down(cspace, qpos[0] + kx, qpos[1] + ky)
                yaw = _yaw(qpos[3:7]) + math.radians(kth)
                qpos[3:7] = (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))
                qvel[:] = 0.0
                mujoco.mj_forward(m, d)
                events.append(f"kidnapped by ({kx:g} m, {ky:g} m, {kth:g} deg) at t = {t:.2f} s, set down at ({qpos[0]:.3f}, {qpos[1]:.3f}) m")
            if step == push_step:
                d.xfrc_applied[base_id, 0:2] = push_force
                events.append(f"shoved with {f.push.impulse_Ns[0]:g}, {f.push.impulse_Ns[1]:g} N s at t = {t:.2f} s")
            mujoco.mj_step(m, d)
            if step == push_step:
                d.xfrc_applied[base_id, 0:2] = 0.0
            if tick:
                m.opt.disableflags |= sensor_off
                # the sensors were computed from the state at the start of this step,
                # the one the odometry read above
                sonar = np.array([sd[a] for a in sonar_adr])
                if sonar_sigma > 0:
                    hit = sonar >= 0
                    sonar[hit] = np.clip(sonar[hit] + rng.normal(0.0, sonar_sigma, int(hit.sum())), 0.0, sonar_cutoff)
                if ekf is not None:
                    ekf.predict(odom.left_m - ekf_l, odom.right_m - ekf_r, gyro_acc if use_gyro else None)
                    ekf_l, ekf_r = odom.left_m, odom.right_m
                    ekf.update(sonar)
                    corr = _compose(ekf.pose, _inverse(odom.pose))
                    pose = ekf.pose
                    if len(ekf.unmapped) and not ekf.lost_for:
                        # echoes of what the map does not hold, placed by a pose the
                        # filter vouches for: what a replan should go round
                        cp, sp = math.cos(pose[2]), math.sin(pose[2])
                        for i in ekf.unmapped.tolist():
                            bx, by = mounts[i, 0] + sonar[i] * mount_cos[i], mounts[i, 1] + sonar[i] * mount_sin[i]
                            unmapped.append((t, pose[0] + cp * bx - sp * by, pose[1] + sp * bx + cp * by))
                        while unmapped[0][0] < t - UNMAPPED_WINDOW_S:
                            unmapped.popleft()
                    # in doubt (the sweeps have disagreed for 0.1 s and a nearby pose does
                    # not explain them), creep until it agrees again or gives up
                    w_cap = DOUBT_W_RADPS if ekf.lost_for >= LOST_TICKS else math.inf
                    # drive by the wheels the filter has learnt, within what a wheel can be
                    k_l, k_r = (min(max(k, SCALE_RANGE[0]), SCALE_RANGE[1]) for k in ekf.scales)
                    # wheel slip: the wheels turned further than the robot moved (by the
                    # sonars) over the last 0.2 s; slow the whole profile so its
                    # accelerations fit the floor
                    if ekf.lost_for or ekf.relocalisations != relocs_seen:
                        # a jump of the estimate is not motion: judge slip only on a
                        # window the filter tracked throughout
                        hist.clear()
                        relocs_seen = ekf.relocalisations
                    hist.append((ekf.pose, odom.left_m, odom.right_m))
                    del hist[:-SLIP_WINDOW]
                    if len(hist) == SLIP_WINDOW and t >= slip_next:
                        (x0, y0, th0), l0, r0 = hist[0]
                        d_enc = 0.5 * (k_l * (odom.left_m - l0) + k_r * (odom.right_m - r0))
                        d_est = (pose[0] - x0) * math.cos(th0) + (pose[1] - y0) * math.sin(th0)
                        if abs(d_enc - d_est) > SLIP_RATIO * max(abs(d_enc), abs(d_est), SLIP_MIN_M):
                            speed = max(SLIP_SPEED_MIN, speed * SLIP_BACKOFF)
                            # the ghost only: the rate limiter keeps its full deceleration,
                            # which is the robot's ability to stop
                            ctrl.ghost.speed = speed
                            slip_next = t + 0.5
                            events.append(f"wheel slip at t = {t:.2f} s: the wheels turned {d_enc:.3f} m, the robot moved "
                                          f"{d_est:.3f} m; profile slowed to {speed:.2f} of planned")
                    if lost is None:
                        why = ekf.health(1.0 / (every * dt))
                        if why is not None:
                            # driving on a pose nobody can vouch for is how robots
                            # meet walls: stop, and only go on if a wider search,
                            # standing still, finds where it is
                            lost = "scales" if why.startswith("wheel scales") else "lost"
                            stopping = True
                            events.append(f"localisation: {why} at t = {t:.2f} s: stopping")
                gyro_acc = 0.0
                if guard:
                    ahead = guard_gap(sonar, arcs)
                    gap = ahead - GUARD_BUFFER_M - abs(v) * GUARD_LATENCY_S
                    v_cap = math.sqrt(2.0 * GUARD_DECEL_SHARE * lim.decel * max(0.0, gap))
                else:
                    v_cap = math.inf
                if w_cap < math.inf:
                    v_cap = min(v_cap, DOUBT_V_MPS)
                if guard:
                    held = None
                    if v_cap < 0.02 and not stopping and not ctrl.ghost.done:
                        guard_held_s += every * dt
                        if guard_held_s >= GUARD_STUCK_S:
                            held = f"for {guard_held_s:.1f} s"
                    else:
                        guard_held_s = 0.0
                    # held up while well off its path, the robot is not following the
                    # path any more but a wall: stop and plan again from here, rather than
                    # steering back along the wall
                    if v_cap < GUARD_SLOW_MPS and abs(cmd.crosstrack) > GUARD_OFF_PATH_SHARE * replan_d and not stopping:
                        guard_off_s += every * dt
                        if held is None and guard_off_s >= GUARD_OFF_PATH_S:
                            held = f"{abs(cmd.crosstrack):.3f} m off its path for {guard_off_s:.1f} s"
                    else:
                        guard_off_s = 0.0
                    if held is not None:
                        stopping = True
                        guard_stops += 1
                        held_by_guard = True
                        events.append(f"sonar guard: a wall {ahead:.3f} m ahead held the robot {held} at t = {t:.2f} s: stopping")
                pe = math.hypot(pose[0] - tx, pose[1] - ty)
                if pe > pe_max:
                    pe_max = pe
                L["true"][k_log] = (tx, ty, tth)
                L["odom"][k_log] = odom.pose
                L["est"][k_log] = pose
                gp = ctrl.tracker.point(ctrl.ghost.s_m)
                L["ghost"][k_log] = gp[:2]
                L["wcmd"][k_log] = (tl, tr)
                L["wmeas"][k_log] = (wl, wr)
                L["wang"][k_log] = (phl, phr)
                L["sonar"][k_log] = sonar
                S["t"][k_log], S["ct"][k_log], S["he"][k_log] = t, ct_true, cmd.heading_err
                S["v"][k_log], S["w"][k_log], S["gyro"][k_log] = v, w, sd[gyro_adr]
                k_log += 1
                if view is not None:
                    view.sync()
            if d.ncon and g_hi > g_lo:
                gg = d.contact.geom
                hit = bool(((gg >= g_lo) & (gg < g_hi)).any())
            else:
                hit = False
            if hit:
                # one collision per touch: a robot grinding along a wall makes and breaks
                # contact every few steps, which is one event, not hundreds
                if t - last_touch_s > COLLISION_GAP_S:
                    collisions += 1
                    if collisions <= 10:
                        events.append(f"collision with a wall at t = {t:.2f} s, ({tx:.3f}, {ty:.3f}) m")
                last_touch_s = t
            if t >= next_progress:
                next_progress += 1.0
                if on_progress is not None:
                    on_progress(t)
            if not (stopping and abs(wl) * WHEEL_RADIUS_M < still and abs(wr) * WHEEL_RADIUS_M < still):
                still_since = t
            if stopping and abs(wl) * WHEEL_RADIUS_M < still and abs(wr) * WHEEL_RADIUS_M < still:
                if ekf is not None and lost != "scales":
                    # before planning from where it believes it is, the robot checks that
                    # belief against sweeps taken at rest, searching 1 m and any heading
                    if not ekf.sweeps_at_rest(RELOC_WIDE_SWEEPS) and t - still_since < 1.0:
                        continue  # let the sweeps of the robot at rest come in
                    moved = ekf.relocalisations
                    if ekf.relocalise(*RELOC_WIDE, short_weight=RELOC_WIDE_SHORT_WEIGHT if lost is None else 1.0):
                        corr = _compose(ekf.pose, _inverse(odom.pose))
                        pose = ekf.pose
                        if lost is not None or ekf.relocalisations > moved:
                            events.append(f"localisation: the sweeps at rest place the robot at ({pose[0]:.3f}, {pose[1]:.3f}) m at t = {t:.2f} s")
                        lost = None
                    else:
                        events.append(f"localisation: not found within {RELOC_WIDE[0]:g} m, any heading, standing still at t = {t:.2f} s: stopped")
                        break
                if lost is not None or replan is None or n_replans >= c.max_replans:
                    if replan is not None and lost is None:
                        events.append(f"stopped at t = {t:.2f} s after {n_replans} replans (max_replans {c.max_replans})")
                    break
                n_replans += 1
                if held_by_guard and unmapped:
                    # held up by the guard, by something the map may not hold: plan round
                    # what the sonars saw nearer than the map's walls
                    seen = np.array([(x, y) for tt, x, y in unmapped if tt >= t - UNMAPPED_WINDOW_S])
                    events.append(f"replan {n_replans}: marking {len(seen)} sonar echoes of something the map does not hold")
                    new = replan(pose, seen)
                else:
                    new = replan(pose)
                held_by_guard = False
                if new is None or len(new) < 2:
                    events.append(f"replan {n_replans} from ({pose[0]:.3f}, {pose[1]:.3f}) m at t = {t:.2f} s found no feasible path: stopped")
                    break
                prof = profile(np.asarray(new, float), lim)
                ctrl, truth = follow(prof)
                ctrl.ghost.speed = speed
                docking = False
                replans.append((t, prof.xy_m.copy()))
                events.append(f"replan {n_replans} from ({pose[0]:.3f}, {pose[1]:.3f}) m at t = {t:.2f} s: {prof.s_m[-1]:.2f} m to the goal")
                stopping = False
                guard_held_s = guard_off_s = 0.0
                continue
            if ctrl.ghost.done and not stopping:
                bx, by, _ = pose
                at_rest = abs(wl) * WHEEL_RADIUS_M < still and abs(wr) * WHEEL_RADIUS_M < still
                if math.hypot(bx - gx, by - gy) <= tol and at_rest:
                    reached_at = t + dt
                    status = "reached"
                    break
                # p_leader stays the report's law to the end: its creeping finish is
                # what Table 4's gains give
                if not at_rest or docking or c.type != "pid":
                    end_rest_since = t
                elif t - end_rest_since >= DOCK_AFTER_S:
                    docking = True
                    events.append(f"at the end of the path {math.hypot(bx - gx, by - gy):.3f} m from the goal at t = {t:.2f} s: "
                                  "turning to it and creeping on")
    except KeyboardInterrupt:
        status = "interrupted"
    finally:
        if view is not None:
            view.close()
    wall = time.perf_counter() - t0
    steps = step + 1
    sim_t = steps * dt
    fx, fy = float(d.qpos[0]), float(d.qpos[1])
    final = math.hypot(fx - gx, fy - gy)
    if status == "reached" and final > s.goal_tolerance:
        status = "not_reached"
        events.append(f"the robot believes the goal is reached, but it is truly {final:.3f} m from it")
    if collisions > 10:
        events.append(f"... {collisions} collisions in all")
    if collisions and status != "interrupted":
        status = "collision"
    k = k_log
    log = SimLog(
        t_s=S["t"][:k], true_pose=L["true"][:k], odom_pose=L["odom"][:k], est_pose=L["est"][:k], ghost_xy_m=L["ghost"][:k],
        crosstrack_m=S["ct"][:k], heading_err_rad=S["he"][:k], v_cmd_mps=S["v"][:k], w_cmd_radps=S["w"][:k],
        wheel_cmd_radps=L["wcmd"][:k], wheel_meas_radps=L["wmeas"][:k], wheel_angle_rad=L["wang"][:k],
        sonar_m=L["sonar"][:k], gyro_z_radps=S["gyro"][:k],
    )
    min_clear = float(cspace.clearance(log.true_pose[:, :2]).min()) if k else float("nan")
    drift = math.hypot(odom.x - fx, odom.y - fy)
    return SimResult(
        status=status, reached=status == "reached", reach_time_s=reached_at, collisions=collisions,
        max_crosstrack_m=ct_max, rms_crosstrack_m=math.sqrt(ct_sq / max(n_ct, 1)), final_distance_m=final,
        min_time_s=min_time, sim_time_s=sim_t, wall_time_s=wall, steps=steps,
        min_clearance_m=min_clear, odometry_drift_m=drift, realtime_factor=sim_t / max(wall, 1e-9),
        start_yaw_rad=yaw0, log=log, events=events,
        pose_error_m=math.hypot(pose[0] - fx, pose[1] - fy), max_pose_error_m=max(pe_max, math.hypot(pose[0] - fx, pose[1] - fy)),
        wheel_scales=ekf.scales if ekf is not None else None,
        sonar_used=ekf.used if ekf is not None else 0, sonar_rejected=ekf.rejected if ekf is not None else 0,
        relocalisations=ekf.relocalisations if ekf is not None else 0,
        replans=replans, guard_stops=guard_stops,
    )
