"""People walking (``world.walkers``): scripted, as MRPB's actors are, or (``behaviour:
social_force``) keeping to their schedule but giving way to the robot; either way a run
is the same every time. Each is a MuJoCo mocap body (a cylinder the sonars see, but
that pushes nothing, as Gazebo's actors: see `add_walkers`) moved along its polyline
every physics step; the map, the planner and the filter know nothing of it. The
robot touches one when their discs overlap (ARIA's 0.18 m radius).

Separation is measured between the robot's disc (ARIA's 0.18 m radius) and the
walker's, edge to edge, at the sensor rate: its minimum, and how long it stays within
0.45 m and 1.2 m (intimate and personal space, Hall's proxemics, as crowd-navigation
benchmarks report them). A touch is one collision per contact episode, counted apart
when the robot stood still (commanded still: the walker walked into it).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ..nav.control import TRACK_M
from ..nav.events import Event, event
from ..nav.raycast import sonar_rays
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
HALF_TRACK_M = 0.5 * TRACK_M
#: Judging whether a touch could have been avoided by stopping: the time to see that
#: something moves and to start braking [s], and how long out of every sonar's view
#: [s] starts a new sighting.
REACT_S = 0.3
LOST_SIGHT_S = 1.0
#: A walker moving faster than this [m/s] is walking (a sighting starts then).
WALKING_MPS = 0.1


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


def add_walkers(spec: mujoco.MjSpec, radii_m, xy_m: np.ndarray) -> None:
    """Mocap bodies ``walker_i`` at ``xy_m (W, 2)``: cylinders of ``radii_m`` that the
    sonars see (a rangefinder's ray meets any geom) but that make no contact, as
    Gazebo's actors, which MRPB's scripted people are: a kinematic body of infinite
    mass that the physics let touch the robot would bulldoze it into the walls, where a
    person who bumps into something stops. Touches are judged by geometry instead."""
    spec.add_material(name="walker_blue", rgba=[0.2, 0.45, 0.85, 1.0])
    for i, (r, (x, y)) in enumerate(zip(radii_m, np.asarray(xy_m, float).tolist())):
        b = spec.worldbody.add_body(name=f"{WALKER_PREFIX}{i}", mocap=True, pos=[x, y, 0.5 * WALKER_HEIGHT_M])
        b.add_geom(name=f"{WALKER_PREFIX}{i}", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[float(r), 0.5 * WALKER_HEIGHT_M, 0.0],
                   material="walker_blue", contype=0, conaffinity=0)


def seen_too_late(touch_s: float, seen_s: float, v_seen_mps: float, decel_mps2: float) -> bool:
    """Whether a walker first seen walking at ``seen_s`` [s], the robot then at
    ``v_seen_mps``, touched it at ``touch_s`` sooner than the robot could have stopped:
    `REACT_S` to see it and start braking, then ``v / decel`` to rest. Never seen
    walking (nan): too late."""
    if math.isnan(seen_s):
        return True
    return touch_s - seen_s < v_seen_mps / decel_mps2 + REACT_S


class Walkers:
    """The run's walkers: where they are, and how near the robot came.

    Args:
        cfgs: ``world.walkers`` entries.
        stop_speed_mps: Commanded speed below which the robot stands still [m/s].
        decel_mps2: The robot's braking (judging whether a touch was avoidable).
        sonar_mounts: ``(8, 3)`` the sonars (who saw a walker when); None: no judging.
        cone_rad: ``(K,)`` the rays across a sonar's cone (`gaplan_mj.nav.raycast.cone_offsets`).
    """

    #: Steps whose positions are computed at once (a second at 2 ms).
    CHUNK = 500

    def __init__(self, cfgs, dt_s: float, stop_speed_mps: float, decel_mps2: float = 0.75, sonar_mounts: np.ndarray | None = None,
                 cone_rad: np.ndarray = np.zeros(1)):
        self.routes = [Route(c.path, c.speed_mps, c.start_s, c.wait_s, c.loop) for c in cfgs]
        self.social = np.array([c.behaviour == "social_force" for c in cfgs], bool)
        self._speeds = np.array([c.speed_mps for c in cfgs], float)
        self._p = self._v = None  # social walkers' own state, from their first step
        self.dt = float(dt_s)
        self._chunk_at, self._chunk = -1, np.zeros((0, len(self.routes), 2))
        self.radii = np.array([c.radius_m for c in cfgs], float)
        self._still_mps, self._decel = stop_speed_mps, decel_mps2
        self._mounts = None if sonar_mounts is None else np.asarray(sonar_mounts, float)
        self._cone = np.asarray(cone_rad, float).reshape(-1)
        # per walker: since when a sonar has seen it (nan: not in view), the robot's
        # speed then [m/s], and when it was last seen [s]
        n = len(self.routes)
        self._seen_since, self._v_seen, self._seen_last = np.full(n, np.nan), np.zeros(n), np.full(n, -np.inf)
        self._xy_prev, self._t_prev = None, 0.0
        self.collisions = 0
        self.collisions_unavoidable = 0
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

    def step(self, step: int, plant, tick_s: float | None, v_mps: float, w_radps: float, x_m: float, y_m: float) -> Event | None:
        """One physics step: move the walkers to where they are at it, count a touch,
        and at a sensor tick (``tick_s``: its period) measure the separation. ``v_mps``,
        ``w_radps``: what the robot drives at (its drive's rate-limited command): a
        robot commanded still that a walker shoves is standing, though its wheels turn."""
        t_s = step * self.dt
        xy = self.at_step(step)
        if self.social.any():
            xy = xy.copy()
            xy[self.social] = self._social(t_s, x_m, y_m, xy[self.social])
        plant.move_walkers(xy)
        ev = None
        if self._touching(x_m, y_m, xy):
            still = abs(v_mps) < self._still_mps and abs(w_radps) * HALF_TRACK_M < self._still_mps
            ev = self._touch(t_s, still, self._too_late(t_s, x_m, y_m, xy))
        if tick_s is not None:
            self._tick(t_s, tick_s, x_m, y_m, xy)
            if self._mounts is not None:
                self._look(t_s, plant.sonar(), plant.true_pose(), xy, v_mps)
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

    def _touching(self, x_m: float, y_m: float, xy_m: np.ndarray) -> bool:
        """Whether a walker's disc overlaps the robot's (ARIA's radius)."""
        d2 = (xy_m[:, 0] - x_m) ** 2 + (xy_m[:, 1] - y_m) ** 2
        return bool((d2 < (self.radii + ROBOT_RADIUS_M) ** 2).any())

    def _look(self, t_s: float, sonar_m: np.ndarray, pose, xy_m: np.ndarray, v_mps: float) -> None:
        """Which walkers a sonar reads, by the truth: a sonar whose range is where its
        cone's rays first meet the walker's circle (to 1 cm) sees it."""
        o, a = sonar_rays(pose, self._mounts)
        a = a[:, None] + self._cone[None, :]  # (8, K)
        ux, uy = np.cos(a)[..., None], np.sin(a)[..., None]
        dx, dy = xy_m[None, None, :, 0] - o[:, 0, None, None], xy_m[None, None, :, 1] - o[:, 1, None, None]  # (8, 1, W)
        along = dx * ux + dy * uy  # (8, K, W)
        perp2 = dx * dx + dy * dy - along * along
        disc = self.radii[None, None, :] ** 2 - perp2
        hit_m = np.where((disc >= 0.0) & (along > 0.0), along - np.sqrt(np.maximum(disc, 0.0)), np.inf).min(axis=1)  # inf: missed
        r = np.asarray(sonar_m, float)
        seen = ((r[:, None] > 0.0) & (hit_m > 0.0) & (np.abs(hit_m - r[:, None]) < 0.01)).any(axis=0)
        # a sighting starts when the walker is seen walking: a person standing still
        # beside the path is no reason to stop, until they set off
        prev = self._xy_prev if self._xy_prev is not None else xy_m
        walking = np.hypot(*(xy_m - prev).T) > WALKING_MPS * max(t_s - self._t_prev, 1e-9)
        self._xy_prev, self._t_prev = xy_m.copy(), t_s
        self._seen_since[~walking] = np.nan
        new = seen & walking & (np.isnan(self._seen_since) | (t_s - self._seen_last > LOST_SIGHT_S))
        self._seen_since[new], self._v_seen[new] = t_s, abs(v_mps)
        self._seen_last[seen & walking] = t_s

    def _too_late(self, t_s: float, x_m: float, y_m: float, xy_m: np.ndarray) -> bool:
        """Whether the walker touched (the nearest) was first seen walking by a sonar too
        late for any robot to stop: later than the robot's braking time at full
        deceleration from its speed then, plus `REACT_S`, before the touch. Without sonar mounts:
        never (every touch while moving counts)."""
        if self._mounts is None:
            return False
        k = int(np.argmin(np.hypot(xy_m[:, 0] - x_m, xy_m[:, 1] - y_m) - self.radii))
        if t_s - self._seen_last[k] > LOST_SIGHT_S:
            return True  # not in view lately: it came from where no sonar looks
        return seen_too_late(t_s, float(self._seen_since[k]), float(self._v_seen[k]), self._decel)

    def _touch(self, t_s: float, robot_still: bool, too_late: bool = False) -> Event | None:
        """A new contact episode (`COLLISION_GAP_S` apart) is one collision, counted
        apart when the robot stood still (the walker walked into it); one while it moved
        is also counted as unavoidable when the walker came into view too late for
        stopping to avoid it."""
        ev = None
        if t_s - self._last_touch_s > COLLISION_GAP_S:
            if robot_still:
                self.collisions_stopped += 1
            else:
                self.collisions += 1
                self.collisions_unavoidable += int(too_late)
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
