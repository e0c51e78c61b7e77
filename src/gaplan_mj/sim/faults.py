"""Faults that act in the simulated world or the sensors, never in the robot's belief
(``scenario.faults``). The left wheel's true radius, the floor's friction and boxes the
map does not hold are in the scene (`world_scene`); here are the ones that happen in
time: the shove, the kidnap, noise on the sonar readings, and the encoders' scale error
(drawn once per run, as MobileSim does)."""

from __future__ import annotations

import math

import numpy as np

from ..nav.events import Event, event
from .plant import Plant, yaw_of
from .scene import Scene, build_scene
from .sensors import mujoco_senses
from . import map_error
from .walkers import Route

#: Where a kidnapper may set the robot down: this far from every wall [m] (the body's
#: corners reach 0.19 m from the axle centre, turning).
SET_DOWN_CLEARANCE_M = 0.25


def unmapped_boxes(scn, grid) -> np.ndarray:
    """``(K, 4)`` boxes ``x0, y0, x1, y1`` [m] in the world but not in the map: the
    scenario's ``world.obstacles`` and ``faults.obstacles`` (their old home), then the
    map's simulator boxes (ARIA ``Sim.BoxObstacle``, unless ``map.sim_boxes: false``)."""
    own = np.asarray(list(scn.world.obstacles) + list(scn.faults.obstacles), float).reshape(-1, 4)
    if not scn.map.sim_boxes:
        return own
    return np.vstack([own, grid.features.sim_boxes_xyxy_m()])


def world_scene(scn, grid, start_xy_m, yaw_rad: float, *, viewer: bool = False, keep_clear_xy_m=()) -> Scene:
    """The scene the robot drives in: the map's walls (not its forbidden zones: nothing
    physical is there; shifted by ``world.map_error``), and what lives in the world only
    (the true left wheel, the floor's friction, boxes the map does not hold, people, the
    map error's clutter, kept clear of the start and ``keep_clear_xy_m``, the goals). A
    big map's walls are pooled (`gaplan_mj.sim.walls`), unless a viewer shows them; in
    a run that never reads MuJoCo's rangefinders, with the sonar cone's rays apart."""
    f = scn.faults
    walkers = [(w.radius_m, tuple(Route(w.path, w.speed_mps, w.start_s, w.wait_s, w.loop).at(0.0))) for w in scn.world.walkers]
    boxes, walls = unmapped_boxes(scn, grid), None
    me = scn.world.map_error
    if me is not None:
        rng = np.random.default_rng(me.seed)
        keep = np.vstack([np.asarray(start_xy_m, float).reshape(1, 2), np.asarray(keep_clear_xy_m, float).reshape(-1, 2)])
        boxes = np.vstack([boxes, map_error.clutter(grid, me.clutter, rng, keep)])

        def walls(xyxy):  # a generator of its own on every call: a rebuilt scene gets the same walls
            return map_error.shifted(xyxy, me.wall_shift_m, np.random.default_rng([me.seed, 1]))
    return build_scene(grid, start_xy_m, yaw_rad, timestep_s=scn.sim.timestep, floor_friction=f.floor_friction,
                       left_wheel_radius_scale=1.0 + f.wheel_radius_error, obstacles_xyxy_m=boxes,
                       pool=False if viewer else None, walkers=walkers, world_walls=walls, rays_apart=not mujoco_senses(scn))


def set_down(cspace, x: float, y: float) -> tuple[float, float]:
    """Where a kidnapper puts the robot down: the asked point if the body, turning,
    clears every wall there, else the nearest point within 0.5 m that does — nobody
    sets a robot down inside a wall."""
    need = SET_DOWN_CLEARANCE_M
    if float(cspace.clearance(np.array([[x, y]]))[0]) >= need:
        return x, y
    a = np.linspace(0.0, 2.0 * math.pi, 72, endpoint=False)
    r = np.arange(1, 51) * 0.01
    cand = (np.array([x, y])[None, None] + r[:, None, None] * np.stack([np.cos(a), np.sin(a)], -1)[None]).reshape(-1, 2)
    ok = np.flatnonzero(cspace.clearance(cand) >= need)
    return (float(cand[ok[0], 0]), float(cand[ok[0], 1])) if len(ok) else (x, y)


class FaultSchedule:
    """The run's timed faults on a plant stepped at ``dt_s``; ``rng`` draws them."""

    def __init__(self, faults, dt_s: float, rng: np.random.Generator, cspace):
        f = self.f = faults
        self.rng, self.cspace = rng, cspace
        e = f.odometry_error
        #: The encoders' (distance, rotation) scale error of this run.
        self.odometry_scales = (1.0 + rng.uniform(-e, e), 1.0 + rng.uniform(-e, e)) if e > 0 else (1.0, 1.0)
        self._push_step = int(round(f.push.time_s / dt_s)) if f.push is not None else -1
        self._kidnap_step = int(round(f.kidnap.time_s / dt_s)) if f.kidnap is not None else -1
        self._push_force = (f.push.impulse_Ns[0] / dt_s, f.push.impulse_Ns[1] / dt_s) if f.push is not None else (0.0, 0.0)
        self._sigma = f.sonar_noise_m
        #: The steps at which something happens: the loop asks only then.
        self.steps = frozenset(k for k in (self._push_step, self._kidnap_step) if k >= 0)

    def before_step(self, step: int, t_s: float, plant: Plant) -> list[Event]:
        out = []
        if step == self._kidnap_step:
            # the kidnapped robot: carried (wheels off the floor) to a new pose and set
            # down at rest; nothing the robot senses but its sonars says so
            kx, ky, kth = self.f.kidnap.offset
            q = plant.data.qpos
            x, y = set_down(self.cspace, q[0] + kx, q[1] + ky)
            plant.carry(x, y, yaw_of(q[3:7]) + math.radians(kth))
            out.append(event("kidnapped", t_s, dx_m=kx, dy_m=ky, dth_deg=kth, x_m=float(q[0]), y_m=float(q[1])))
        if step == self._push_step:
            plant.push(self._push_force)
            out.append(event("shoved", t_s, fx_Ns=self.f.push.impulse_Ns[0], fy_Ns=self.f.push.impulse_Ns[1]))
        return out

    def after_step(self, step: int, plant: Plant) -> None:
        if step == self._push_step:
            plant.push((0.0, 0.0))

    def sonar(self, ranges_m: np.ndarray, cutoff_m: float) -> np.ndarray:
        """Readings with the sonar noise fault on the echoes (in place)."""
        if self._sigma > 0:
            hit = ranges_m >= 0
            ranges_m[hit] = np.clip(ranges_m[hit] + self.rng.normal(0.0, self._sigma, int(hit.sum())), 0.0, cutoff_m)
        return ranges_m
