"""The plant: the one owner of MuJoCo's ``MjData``. It reads what the robot's hardware
reports (wheel encoders and speeds, the gyro, the sonars on sensor ticks), applies the
motor torques, steps the physics, and answers the simulation's own questions (the true
pose, contacts with the walls) that no robot component may ask. With a pooled scene's
rays apart it also holds the walls the sonar cone's rays meet (`RayWalls`).

MuJoCo's sensors are computed on sensing steps only, which the loop asks for on the
ticks where something reads the rangefinders (`gaplan_mj.sim.sensors.mujoco_senses`: one
ray, ideal sensors, walkers): eight rays against every wall box each 2 ms step would
triple the cost of a step, and on a SLAM map's scene one sensing step costs several
plain ones.
The encoders are read straight from the wheel joints, the very values the
``jointpos``/``jointvel`` sensors report.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from .scene import WALL_HEIGHT_M, WALL_PREFIXES, Scene, grown
from .walkers import WALKER_PREFIX
from .ray_walls import RayWalls
from .walls import TOUCH_M, WallPool, reach_m

SONAR_NAMES = [f"sonar_{i}" for i in range(8)]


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


def yaw_of(q) -> float:
    """The yaw [rad] of a unit quaternion ``q (4,)`` ``w, x, y, z``."""
    return yaw_wxyz(float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def yaw_wxyz(w: float, x: float, y: float, z: float) -> float:
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class Plant:
    """The robot and its world in MuJoCo (``scene``), stepped at its own timestep."""

    def __init__(self, scene: Scene):
        self.scene = scene
        m = scene.model
        self._bind(m, mujoco.MjData(m))
        mujoco.mj_forward(m, self.data)
        self.dt = float(m.opt.timestep)
        jl, jr = m.joint("left_wheel"), m.joint("right_wheel")
        self._ql, self._qr = int(jl.qposadr[0]), int(jr.qposadr[0])
        self._vl, self._vr = int(jl.dofadr[0]), int(jr.dofadr[0])
        self._sonar_adr = [int(m.sensor(n).adr[0]) for n in SONAR_NAMES]
        self._gyro_adr = int(m.sensor("imu_gyro").adr[0]) + 2
        self._base = m.body("base").id
        self.sonar_range_m = float(m.sensor_cutoff[m.sensor(SONAR_NAMES[0]).id]) or 5.0
        self.sonar_mounts = sonar_poses(m)
        self.torque_limit_Nm = float(m.actuator_ctrlrange[0, 1])
        self._view = None
        self.pool = self.rays = None
        if scene.pool_slots is not None:
            x, y, reach = float(self._qpos[0]), float(self._qpos[1]), reach_m(self.sonar_range_m)
            if scene.rays_apart:
                fl = m.geom("floor")
                self.rays = RayWalls(scene.boxes_xyxy_m, WALL_HEIGHT_M, reach, x, y, (fl.pos.copy(), fl.size.copy()))
            self.pool = WallPool(m, scene.pool_slots, scene.boxes_xyxy_m, WALL_HEIGHT_M, TOUCH_M if scene.rays_apart else reach)
            self._refill(x, y)
            mujoco.mj_forward(self.model, self.data)

    def _bind(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Hold ``m``, ``d`` and what is read from them every step."""
        self.model, self.data = m, d
        self._sensor_off = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        m.opt.disableflags |= self._sensor_off
        wall_geoms = np.array([g for g in range(m.ngeom) if m.geom(g).name.startswith(WALL_PREFIXES)], int)
        self._g_lo, self._g_hi = (int(wall_geoms.min()), int(wall_geoms.max()) + 1) if wall_geoms.size else (0, 0)
        assert self._g_hi - self._g_lo == wall_geoms.size, "the wall geoms are one run of ids (the world body's, in order)"
        self._qpos, self._qvel, self._ctrl, self._sd = d.qpos, d.qvel, d.ctrl, d.sensordata
        self._sites = [int(m.site(n).id) for n in SONAR_NAMES]
        walkers = [b for b in range(m.nbody) if m.body(b).name.startswith(WALKER_PREFIX)]
        self._walker_mocap = np.array([int(m.body_mocapid[b]) for b in walkers], int)

    def _refill(self, x_m: float, y_m: float) -> None:
        """Refill the wall pool at ``(x, y)``; if it has too few slots, recompile the
        scene with more and carry MuJoCo's whole integration state (positions,
        velocities, warm start, controls, applied forces) across, so the run goes on
        exactly as if the slots had always been there. The rays' walls with them."""
        if self.rays is not None:
            self.rays.refresh(x_m, y_m)
        if self.pool.refresh(x_m, y_m):
            return
        scene = grown(self.scene, self.pool.grown_slots(x_m, y_m))
        spec = int(mujoco.mjtState.mjSTATE_INTEGRATION)
        old_m, old_d = self.model, self.data
        state = np.empty(mujoco.mj_stateSize(old_m, spec))
        mujoco.mj_getState(old_m, old_d, state, spec)
        d = mujoco.MjData(scene.model)
        mujoco.mj_setState(scene.model, d, state, spec)
        self.scene = scene
        self._bind(scene.model, d)
        self.pool.rebind(scene.model, scene.pool_slots)
        if not self.pool.refresh(x_m, y_m):  # pragma: no cover - grown to at least the need
            raise RuntimeError("wall pool still short after growing")

    # ---------------------------------------------------------------- the robot's view

    def read(self) -> tuple[float, float, float, float, float, float, float, float]:
        """One step's readings in one call (the loop's hot path): wheel angles [rad] and
        speeds [rad/s], the gyro's z rate [rad/s], and the true pose ``x, y`` [m],
        ``theta`` [rad] (the simulator's, for judging only)."""
        # ``item``: a Python float straight from the buffer, at half float(q[i])'s cost
        q, v = self._qpos.item, self._qvel.item
        return q(self._ql), q(self._qr), v(self._vl), v(self._vr), v(5), q(0), q(1), yaw_wxyz(q(3), q(4), q(5), q(6))

    def actuate(self, torque_l_Nm: float, torque_r_Nm: float) -> None:
        self._ctrl[0] = torque_l_Nm
        self._ctrl[1] = torque_r_Nm

    def step(self, sense: bool = False) -> None:
        """One physics step; with ``sense`` (a sensor tick) MuJoCo computes the sensors
        in it, which `sonar` and `gyro_logged` then read."""
        if self.pool is not None:
            q = self._qpos
            x, y = float(q[0]), float(q[1])
            if self.pool.due(x, y):
                self._refill(x, y)
        if sense:
            m = self.model
            m.opt.disableflags &= ~self._sensor_off
            mujoco.mj_step(m, self.data)
            m.opt.disableflags |= self._sensor_off
        else:
            mujoco.mj_step(self.model, self.data)

    def sonar(self) -> np.ndarray:
        """``(8,)`` ranges [m] of the last sensing step; -1 where nothing within range.

        MuJoCo's rangefinder reads its cutoff when the first thing on the ray lies
        beyond it and -1 when there is nothing at all: both are "no echo" to a sonar
        (ARIA's 5 m), and with a pooled scene (`gaplan_mj.sim.walls`) the boxes beyond
        reach are not there to tell them apart."""
        sd, cut = self._sd, self.sonar_range_m
        return np.array([r if r < cut else -1.0 for r in (sd[a] for a in self._sonar_adr)])

    def sonar_cone(self, idx: np.ndarray, offsets_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the sonars ``idx (k,)`` hear across their cones at the last sensing step:
        the nearest hit of the rays turned by ``offsets_rad (K,)`` off each axis (cast by
        MuJoCo on the scene, as its rangefinders are: the site's own body left out), as
        ``range (k,)`` [m] (-1: nothing within range) and the incidence there ``(k,)``
        [rad] (0 off anything but a wall box: a person echoes back)."""
        m, d, K = self.model, self.data, len(offsets_rad)
        r, inc = np.full(len(idx), -1.0), np.zeros(len(idx))
        gid, dist, normal = np.zeros(K, np.int32), np.zeros(K), np.zeros(3 * K)
        lo, hi = (self._g_lo, self._g_hi) if self.rays is None else self.rays.wall_ids
        for j, i in enumerate(np.asarray(idx, int)):
            s = self._sites[i]
            z = d.site_xmat[s][2::3]  # the site's z axis (the rangefinder's)
            a = math.atan2(z[1], z[0]) + offsets_rad
            u = np.column_stack([np.cos(a), np.sin(a), np.zeros(K)])
            if self.rays is None:
                mujoco.mj_multiRay(m, d, d.site_xpos[s], u.ravel(), None, 1, int(m.site_bodyid[s]), gid, dist, normal, K, self.sonar_range_m)
            else:  # all a ray can meet: the floor and every wall in reach, the robot left out
                self.rays.cast(d.site_xpos[s], u.ravel(), gid, dist, normal, self.sonar_range_m)
            got = (dist >= 0.0) & (dist < self.sonar_range_m)
            if not got.any():
                continue
            k = int(np.argmin(np.where(got, dist, np.inf)))
            r[j] = dist[k]
            if lo <= gid[k] < hi:
                inc[j] = math.acos(min(abs(float(u[k] @ normal[3 * k:3 * k + 3])), 1.0))
        return r, inc

    def gyro_logged(self) -> float:
        """The IMU gyro's z reading of the last sensing step [rad/s]."""
        return self._sd[self._gyro_adr]

    # ---------------------------------------------------------------- the simulator's view

    def true_pose(self) -> tuple[float, float, float]:
        q = self._qpos
        return float(q[0]), float(q[1]), yaw_of(q[3:7])

    def touching_walls(self) -> bool:
        """Whether any contact involves a wall geom (checked every step). Plain Python
        over the few contacts: numpy's comparisons on a (3, 2) array cost 9 us a step."""
        d = self.data
        if d.ncon and self._g_hi > self._g_lo:
            lo, hi = self._g_lo, self._g_hi
            for g1, g2 in d.contact.geom.tolist():
                if lo <= g1 < hi or lo <= g2 < hi:
                    return True
        return False

    def move_walkers(self, xy_m: np.ndarray) -> None:
        """Put the walkers (mocap bodies, in order) at ``xy_m (W, 2)`` [m]."""
        self.data.mocap_pos[self._walker_mocap, :2] = xy_m

    def push(self, force_xy_N: tuple[float, float]) -> None:
        """Apply a force on the body from now on (zero to release it)."""
        self.data.xfrc_applied[self._base, 0:2] = force_xy_N

    def carry(self, x_m: float, y_m: float, yaw_rad: float) -> None:
        """Lift the robot to a pose and set it down at rest."""
        q = self._qpos
        q[0], q[1] = x_m, y_m
        q[3:7] = (math.cos(0.5 * yaw_rad), 0.0, 0.0, math.sin(0.5 * yaw_rad))
        self._qvel[:] = 0.0
        if self.pool is not None:
            self._refill(x_m, y_m)
        mujoco.mj_forward(self.model, self.data)

    def open_viewer(self) -> None:
        from mujoco import viewer as mj_viewer

        self._view = mj_viewer.launch_passive(self.model, self.data)

    def sync_viewer(self) -> None:
        if self._view is not None:
            self._view.sync()

    def close(self) -> None:
        if self._view is not None:
            self._view.close()
            self._view = None
