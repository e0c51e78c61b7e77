"""People walking (``world.walkers``): scripted, as MRPB's actors are, or (``behaviour:
social_force``) keeping to their schedule but giving way to the robot; either way a run
is the same every time. Each is a MuJoCo mocap body (a cylinder the sonars see and the robot's
body can touch) moved along its polyline every physics step; the map, the planner and
the filter know nothing of it.

Separation is measured between the robot's disc (ARIA's 0.18 m radius) and the
walker's, edge to edge, at the sensor rate: its minimum, and how long it stays within
0.45 m and 1.2 m (intimate and personal space, Hall's proxemics, as crowd-navigation
benchmarks report them). A touch is one collision per contact episode, counted apart
when the robot stood still (the walker walked into it).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ..nav.events import Event, event
from .log import COLLISION_GAP_S

#: A walker's height [m] (the sonars, 9 cm up, meet it whatever its shape above).
WALKER_HEIGHT_M = 1.7
#: Separations reported: the time within each [m].
SEPARATIONS_M = (0.45, 1.2)
WALKER_PREFIX = "walker_"
#: Helbing's social force (``behaviour: social_force``), as accelerations: relaxation
#: time [s], the robot's repulsion [m/s^2] and its range [m] (Helbing & Molnar 1995's
#: 0.3 m), and how far ahead on its route a walker aims [s].
SOCIAL_TAU_S = 0.5
SOCIAL_A_MPS2 = 5.0
SOCIAL_B_M = 0.3
SOCIAL_AHEAD_S = 0.5
ROBOT_RADIUS_M = 0.18


class Route:
    """One walker's position as a function of time (a pure function, vectorised).

    Args:
        path_xy_m: ``(K, 2)`` polyline [m], K >= 2.
        speed_mps, start_s, wait_s, loop: as ``world.walkers`` says.
    """

    def __init__(self, path_xy_m, speed_mps: float, start_s: float = 0.0, wait_s: float = 0.0, loop: bool = True):
        p = np.asarray(path_xy_m, float).reshape(-1, 2)
        self.p = p
        self.s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
        self.length_m = float(self.s[-1])
        self.v, self.t0, self.wait, self.loop = float(speed_mps), float(start_s), float(wait_s), bool(loop)

    def at(self, t_s) -> np.ndarray:
        """Positions ``(..., 2)`` [m] at times ``t_s`` (scalar or array) [s]."""
        t = np.maximum(np.asarray(t_s, float) - self.t0, 0.0)
        L = self.length_m
        if L <= 0.0:
            return np.broadcast_to(self.p[0], np.shape(t) + (2,)).copy()
        walk = L / self.v
        if not self.loop:
            s = np.minimum(t * self.v, L)
        else:
            # out (walk), wait, back (walk), wait: a period of 2 (walk + wait)
            period = 2.0 * (walk + self.wait)
            u = np.mod(t, period)
            s = np.where(u < walk, u * self.v,
                         np.where(u < walk + self.wait, L,
                                  np.where(u < 2 * walk + self.wait, L - (u - walk - self.wait) * self.v, 0.0)))
        x = np.interp(s, self.s, self.p[:, 0])
        y = np.interp(s, self.s, self.p[:, 1])
        return np.stack([x, y], axis=-1)


def add_walkers(spec: mujoco.MjSpec, radii_m, xy_m: np.ndarray, contype: int) -> None:
    """Mocap bodies ``walker_i`` at ``xy_m (W, 2)``: cylinders of ``radii_m`` that the
    robot's body touches (``contype``: the walls' bits) and the sonars see."""
    spec.add_material(name="walker_blue", rgba=[0.2, 0.45, 0.85, 1.0])
    for i, (r, (x, y)) in enumerate(zip(radii_m, np.asarray(xy_m, float).tolist())):
        b = spec.worldbody.add_body(name=f"{WALKER_PREFIX}{i}", mocap=True, pos=[x, y, 0.5 * WALKER_HEIGHT_M])
        b.add_geom(name=f"{WALKER_PREFIX}{i}", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[float(r), 0.5 * WALKER_HEIGHT_M, 0.0],
                   material="walker_blue", contype=contype, conaffinity=contype)


class Walkers:
    """The run's walkers: where they are, and how near the robot came.

    Args:
        cfgs: ``world.walkers`` entries.
        stop_speed_mps: Wheel surface speed below which the robot stands still.
        wheel_radius_m: To turn wheel rates into surface speeds.
    """

    #: Steps whose positions are computed at once (a second at 2 ms).
    CHUNK = 500

    def __init__(self, cfgs, dt_s: float, stop_speed_mps: float, wheel_radius_m: float):
        self.routes = [Route(c.path, c.speed_mps, c.start_s, c.wait_s, c.loop) for c in cfgs]
        self.social = np.array([c.behaviour == "social_force" for c in cfgs], bool)
        self._speeds = np.array([c.speed_mps for c in cfgs], float)
        self._p = self._v = None  # social walkers' own state, from their first step
        self.dt = float(dt_s)
        self._chunk_at, self._chunk = -1, np.zeros((0, len(self.routes), 2))
        self.radii = np.array([c.radius_m for c in cfgs], float)
        self._still_radps = stop_speed_mps / wheel_radius_m
        self.collisions = 0
        self.collisions_stopped = 0
        self.min_separation_m = math.inf
        self.time_within_s = {d: 0.0 for d in SEPARATIONS_M}
        self._last_touch_s = -math.inf
        self.t_log: list[float] = []
        self.xy_log: list[np.ndarray] = []

    def at_step(self, step: int) -> np.ndarray:
        """``(W, 2)`` [m] at physics step ``step``: from positions computed a second at a
        time (a walker is a pure function of time; per step it would cost more than
        the physics)."""
        k = step // self.CHUNK
        if k != self._chunk_at:
            t = (k * self.CHUNK + np.arange(self.CHUNK)) * self.dt
            self._chunk = np.stack([r.at(t) for r in self.routes], axis=1)
            self._chunk_at = k
        return self._chunk[step - k * self.CHUNK]

    def step(self, step: int, plant, tick_s: float | None, wl_radps: float, wr_radps: float, x_m: float, y_m: float) -> Event | None:
        """One physics step: move the walkers to where they are at it, count a touch,
        and at a sensor tick (``tick_s``: its period) measure the separation."""
        t_s = step * self.dt
        xy = self.at_step(step)
        if self.social.any():
            xy = xy.copy()
            xy[self.social] = self._social(t_s, x_m, y_m, xy[self.social])
        plant.move_walkers(xy)
        ev = None
        if plant.touching_walkers():
            still = abs(wl_radps) < self._still_radps and abs(wr_radps) < self._still_radps
            ev = self._touch(t_s, still)
        if tick_s is not None:
            self._tick(t_s, tick_s, x_m, y_m, xy)
        return ev

    def _social(self, t_s: float, x_m: float, y_m: float, scripted_xy: np.ndarray) -> np.ndarray:
        """Helbing's social force for the walkers that react (``behaviour: social_force``):
        each is drawn along its own schedule (towards where its route is `SOCIAL_AHEAD_S`
        ahead, as fast as that needs, at most 1.3 times its speed) and pushed off the
        robot, ``A exp((r_w + r_robot - d) / B)`` along the line between them and as much
        again sideways (away from the robot's side: the pure push stalls a walker
        head-on), relaxing to the wanted velocity in `SOCIAL_TAU_S`. Walls do not push (the routes keep walkers
        off them; a push can bring one nearer a wall by at most the robot's reach)."""
        idx = np.flatnonzero(self.social)
        if self._p is None:
            self._p, self._v = scripted_xy.copy(), np.zeros_like(scripted_xy)
        p, v = self._p, self._v
        target = np.array([self.routes[i].at(t_s + SOCIAL_AHEAD_S) for i in idx])
        d = target - p
        dist = np.hypot(d[:, 0], d[:, 1])
        v0 = self._speeds[idx]
        want = d / np.maximum(dist, 1e-9)[:, None] * np.minimum(1.3 * v0, dist / SOCIAL_AHEAD_S)[:, None]
        rel = p - np.array([x_m, y_m])
        dr = np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-6)
        push = SOCIAL_A_MPS2 * np.exp((self.radii[idx] + ROBOT_RADIUS_M - dr) / SOCIAL_B_M)
        n = rel / dr[:, None]
        # head-on, the push alone stalls a walker against the robot: as people do, it also
        # steps sideways, away from the side the robot is on (to its right on a tie)
        side = np.sign(want[:, 0] * n[:, 1] - want[:, 1] * n[:, 0])
        side[side == 0] = -1.0
        lateral = side[:, None] * np.column_stack([-want[:, 1], want[:, 0]]) / np.maximum(np.hypot(want[:, 0], want[:, 1]), 1e-9)[:, None]
        a = (want - v) / SOCIAL_TAU_S + push[:, None] * (n + lateral)
        v += a * self.dt
        speed = np.hypot(v[:, 0], v[:, 1])
        v *= np.minimum(1.0, 1.5 * v0 / np.maximum(speed, 1e-9))[:, None]
        p += v * self.dt
        return p

    def _touch(self, t_s: float, robot_still: bool) -> Event | None:
        """A new contact episode (`COLLISION_GAP_S` apart) is one collision, counted
        apart when the robot stood still (the walker walked into it)."""
        ev = None
        if t_s - self._last_touch_s > COLLISION_GAP_S:
            if robot_still:
                self.collisions_stopped += 1
            else:
                self.collisions += 1
            ev = event("walker_collision", t_s, robot_still=robot_still)
        self._last_touch_s = t_s
        return ev

    def _tick(self, t_s: float, dt_s: float, x_m: float, y_m: float, xy_m: np.ndarray) -> None:
        sep = np.hypot(xy_m[:, 0] - x_m, xy_m[:, 1] - y_m) - self.radii - ROBOT_RADIUS_M
        m = float(sep.min()) if len(sep) else math.inf
        self.min_separation_m = min(self.min_separation_m, m)
        for d in SEPARATIONS_M:
            if m < d:
                self.time_within_s[d] += dt_s
        self.t_log.append(t_s)
        self.xy_log.append(xy_m)
