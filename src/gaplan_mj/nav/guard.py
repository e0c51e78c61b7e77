"""The sonar guard: a speed cap from what the front sonars see, and the judgement that
the robot is held up (stuck behind something, or following a wall instead of its path).

A sonar's echo says something lies at that range somewhere in its 30 degree cone, not on
its axis: an echo counts if any point of its arc lies in the corridor the body sweeps
driving straight on (half-width plus a margin). Where the filter explains an echo by a
mapped wall, it knows where across the cone that wall was met (the ray its prediction
came from): that point alone counts, so a wall beside the corridor heard at the cone's
edge does not slow the robot as if it stood ahead. The robot keeps a gap it can stop within
at half its deceleration, after `GUARD_LATENCY_S` of driving on (a sweep's age, the
wheels' lag), plus a buffer.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from .events import Event, event
from .raycast import to_robot, to_world

GUARD_SONARS = (1, 2, 3, 4)
GUARD_HALF_WIDTH_M = 0.14 + 0.03
GUARD_FRONT_M = 0.16
GUARD_BUFFER_M = 0.03
GUARD_LATENCY_S = 0.1
GUARD_DECEL_SHARE = 0.5
SONAR_HALF_CONE_RAD = math.radians(15.0)
#: The guard holding the robot still this long counts as being stuck: stop and replan.
GUARD_STUCK_S = 2.0
#: Held still this long [s] while something near has moved (a wait for a person to
#: pass), the hold counts towards a replan after all: a way that stays blocked is
#: planned round, and sonar noise taken for a person does not hold the robot for good
#: (the depot with map error stood 100 s beside a box, a far wall's noise read as
#: something coming and going).
GUARD_MAX_WAIT_S = 10.0
#: Echoes nearer than this [m] are remembered where they were, in the world, this long
#: [s]: one ray stands for a 30 degree cone, so a small box close ahead falls between
#: two rays as the robot nears it and the next reading, 0.32 s later when one
#: transducer fires at a time, sees the wall behind it instead.
GUARD_MEMORY_M = 1.0
GUARD_MEMORY_S = 1.0
#: Slowed by the guard below this [m/s] while more than this share of
#: ``replan_distance`` off the path for this long [s]: the robot follows a wall, not
#: its path, and stops to replan.
GUARD_SLOW_MPS = 0.05
GUARD_OFF_PATH_SHARE = 0.5
GUARD_OFF_PATH_S = 0.5
#: Slowed below `GUARD_SLOW_MPS` for `GUARD_MAX_WAIT_S` plus ``wait_s`` in all, waiting
#: or not, with no stretch of `GUARD_FREE_S` [s] at speed between, the robot is held up
#: too, though never still for long: s1 with map error, sensor stream 18, crept 32 s
#: along a clutter box heard at a cone's edge (15 cm in all, cap 0 but for a sweep
#: now and then, the box's echoes read as moving half the time) while the filter
#: drifted 9 cm from the truth beside it.
GUARD_FREE_S = 1.0


def guard_arcs(mounts: np.ndarray, n: int = 7) -> list[tuple[int, list[tuple[float, float, float, float]]]]:
    """Per guard sonar, ``n`` rays across its cone as ``(mount x, mount y, cos, sin)``
    in the robot frame."""
    out = []
    for i in GUARD_SONARS:
        mx, my, ma = (float(v) for v in mounts[i])
        out.append((i, [(mx, my, math.cos(a), math.sin(a)) for a in np.linspace(ma - SONAR_HALF_CONE_RAD, ma + SONAR_HALF_CONE_RAD, n)]))
    return out


def guard_gap(ranges_m, arcs, mounts=None, leads_rad=None) -> float:
    """How far ahead of the body's front [m] the nearest echo of the guard sonars may
    lie in the corridor it sweeps driving straight on (inf: nothing there). With
    ``leads_rad (8,)`` (nan: not known) and the ``mounts``, 8 rows ``(x [m], y [m],
    heading [rad])`` of Python floats, an echo known to come from that far off its
    sonar's axis lies there alone."""
    ahead = math.inf
    # Python floats read once (every sweep: numpy's scalars cost more than the sums)
    ranges = np.asarray(ranges_m, float).tolist()
    leads = None if leads_rad is None else np.asarray(leads_rad, float).tolist()
    for i, rays in arcs:
        r = ranges[i]
        if r < 0:
            continue
        if leads is not None and not math.isnan(leads[i]):
            mx, my, ma = mounts[i]
            a = ma + leads[i]
            rays = [(mx, my, math.cos(a), math.sin(a))]
        for mx, my, c, s_ in rays:
            hx, hy = mx + r * c, my + r * s_
            if hx > 0.0 and abs(hy) < GUARD_HALF_WIDTH_M and hx - GUARD_FRONT_M < ahead:
                ahead = hx - GUARD_FRONT_M
    return ahead


class SonarGuard:
    """Per sweep: `cap` the speed by the gap ahead, then `judge` whether the robot is
    held up. ``decel_mps2`` is the robot's braking limit; ``replan_distance_m`` scales
    the off-path rule; held still ``wait_s`` (``controller.wait_s``), it gives up: what is
    ahead did not move on."""

    def __init__(self, sonar_mounts: np.ndarray, decel_mps2: float, replan_distance_m: float, wait_s: float = GUARD_STUCK_S):
        self.arcs = guard_arcs(sonar_mounts)
        self._mounts = np.asarray(sonar_mounts, float)
        self._mount_rows = self._mounts.tolist()  # as `guard_gap` reads them, every sweep
        self.decel = decel_mps2
        self.replan_d = replan_distance_m
        self.wait_s = float(wait_s)
        #: The gap ahead at the last sweep [m] (inf: nothing seen).
        self.ahead_m = math.inf
        self._held = np.full(len(sonar_mounts), -1.0)  # each transducer's last reading [m], and when [s]
        self._held_t = np.zeros(len(sonar_mounts))
        self._held_lead = np.full(len(sonar_mounts), np.nan)
        self._held_s = 0.0
        self._still_s = 0.0  # held still by the cap, in a row, waiting or not [s]
        self._off_s = 0.0
        self._slow_s = self._free_s = 0.0  # slowed by the cap in all, and at speed since [s]
        # the near echoes' arcs, world frame: per reading, its time [s] and (7, 2) [m]
        self._mem: deque[tuple[float, np.ndarray]] = deque()
        # every sonar's arc, robot frame (the guard sonars' for the memory, all of them
        # for the room around the body), and the last readings and leads `cap` used
        m = self._mounts
        a = m[:, 2:3] + np.linspace(-SONAR_HALF_CONE_RAD, SONAR_HALF_CONE_RAD, 7)[None, :]
        self._all_o = np.broadcast_to(m[:, None, :2], a.shape + (2,))
        self._all_u = np.stack([np.cos(a), np.sin(a)], axis=-1)
        self._arc_o = {i: self._all_o[i] for i, _ in self.arcs}
        self._arc_u = {i: self._all_u[i] for i, _ in self.arcs}
        self._z = np.full(len(m), -1.0)
        self._z_lead: np.ndarray | None = None

    def cap(self, sonar_m, v_mps: float, t_s: float | None = None, pose=None, unmapped=None, leads_rad=None) -> float:
        """The highest speed [m/s] from which the robot stops short of the echo ahead.
        ``sonar_m (8,)``: the tick's readings, nan for a transducer that did not fire
        (one at a time): its last reading stands in, shortened by how far the robot
        may have driven towards it since (``t_s``: the tick's time [s]). With the
        believed ``pose``, echoes nearer than `GUARD_MEMORY_M` count where they were
        for `GUARD_MEMORY_S`: those of ``unmapped (8,) bool`` (None: all), the things
        the map does not hold (its walls the path keeps clear of already).
        ``leads_rad (8,)``: where across its cone each fresh echo's mapped wall lies
        (`PoseEstimator.explained_leads`; nan, or None: anywhere)."""
        z = np.asarray(sonar_m, float)
        lead = None if leads_rad is None else np.asarray(leads_rad, float)
        if np.isnan(z).any() and t_s is not None:
            fresh = np.isfinite(z)
            self._held[fresh], self._held_t[fresh] = z[fresh], t_s
            if lead is not None:
                self._held_lead[fresh] = lead[fresh]
                lead = self._held_lead
            age = t_s - self._held_t
            if pose is not None:
                keep = fresh if unmapped is None else fresh & np.asarray(unmapped, bool)
                self._remember(t_s, np.where(keep, z, np.nan), pose)
            z = np.where(self._held > 0.0, np.maximum(self._held - abs(v_mps) * age, 0.01), self._held)
        self.ahead_m = guard_gap(z, self.arcs, self._mount_rows, lead)
        self._z, self._z_lead = z, lead  # kept, not copied: read only until the next sweep
        if self._mem and pose is not None:
            self.ahead_m = min(self.ahead_m, self._remembered_gap(pose))
        gap = self.ahead_m - GUARD_BUFFER_M - abs(v_mps) * GUARD_LATENCY_S
        return math.sqrt(2.0 * GUARD_DECEL_SHARE * self.decel * max(0.0, gap))

    def room_m(self, rear_m: float, half_width_m: float, circumradius_m: float) -> tuple[float, float]:
        """``(turn, behind)`` [m] by the last readings of all the sonars: the room the
        body has to turn in place short of what lies ahead of its axle (the nearest
        point any echo's arc may lie at there, from its centre, less its
        ``circumradius_m``), and to back straight up (how far
        behind its rear, ``rear_m`` from the centre, the nearest such point lies in the
        corridor of ``half_width_m`` plus `GUARD_BUFFER_M`). inf: nothing there. An echo
        the filter explains lies where its wall was met alone, as for `cap`."""
        z = self._z
        p = self._all_o + self._all_u * np.where(z > 0.0, z, np.nan)[:, None, None]
        known = np.zeros(0, int) if self._z_lead is None else np.flatnonzero(np.isfinite(self._z_lead) & (z > 0.0))
        if len(known):  # the lead's ray, its point repeated across the arc
            a = self._mounts[known, 2] + self._z_lead[known]
            p[known] = (self._mounts[known, :2] + np.column_stack([np.cos(a), np.sin(a)]) * z[known, None])[:, None, :]
        p = p.reshape(-1, 2)
        p = p[np.isfinite(p[:, 0])]
        if not len(p):
            return math.inf, math.inf
        ahead = p[:, 0] > 0.0  # what backing up moves away from
        turn = float(np.hypot(p[ahead, 0], p[ahead, 1]).min()) - circumradius_m if ahead.any() else math.inf
        back = (p[:, 0] < -rear_m) & (np.abs(p[:, 1]) < half_width_m + GUARD_BUFFER_M)
        return turn, float(-p[back, 0].max() - rear_m) if back.any() else math.inf

    def _remember(self, t_s: float, z: np.ndarray, pose) -> None:
        while self._mem and self._mem[0][0] < t_s - GUARD_MEMORY_S:
            self._mem.popleft()
        zs = np.asarray(z, float).tolist()
        for i, _ in self.arcs:
            r = zs[i]
            if 0.0 < r < GUARD_MEMORY_M:  # the arc at range r, robot frame, kept in the world's
                self._mem.append((t_s, to_world(pose, self._arc_o[i] + self._arc_u[i] * r)))

    def _remembered_gap(self, pose) -> float:
        """How far ahead of the body's front [m] the nearest remembered echo lies in the
        corridor it sweeps (inf: none)."""
        p = to_robot(pose, np.concatenate([q for _, q in self._mem]))
        fx, fy = p[:, 0], p[:, 1]
        inside = (fx > 0.0) & (np.abs(fy) < GUARD_HALF_WIDTH_M)
        return float(fx[inside].min()) - GUARD_FRONT_M if inside.any() else math.inf

    def judge(self, t_s: float, dt_s: float, v_cap_mps: float, crosstrack_m: float, stopping: bool, path_done: bool,
              waiting: bool = False) -> Event | None:
        """A ``guard_stop`` event once the cap has held the robot still for ``wait_s``,
        or slowed it well off its path for `GUARD_OFF_PATH_S`; else None. ``dt_s`` is the
        time since the last sweep. ``waiting``: something near has moved lately (a
        person crossing): the hold is a wait for it to pass and does not count, until
        the robot has been held still `GUARD_MAX_WAIT_S` in all."""
        held = None
        still = v_cap_mps < 0.02 and not stopping and not path_done
        self._still_s = self._still_s + dt_s if still else 0.0
        if waiting and self._still_s < GUARD_MAX_WAIT_S:
            self._held_s = 0.0
        elif still:
            self._held_s += dt_s
            if self._held_s >= self.wait_s:
                held = f"for {self._held_s:.1f} s"
        else:
            self._held_s = 0.0
        # held up while well off its path, the robot is not following the path any more
        # but a wall: stop and plan again from here, rather than steering back along it
        if v_cap_mps < GUARD_SLOW_MPS and abs(crosstrack_m) > GUARD_OFF_PATH_SHARE * self.replan_d and not stopping:
            self._off_s += dt_s
            if held is None and self._off_s >= GUARD_OFF_PATH_S:
                held = f"{abs(crosstrack_m):.3f} m off its path for {self._off_s:.1f} s"
        else:
            self._off_s = 0.0
        held = held or self._creeping(dt_s, v_cap_mps < GUARD_SLOW_MPS and not stopping and not path_done)
        return None if held is None else event("guard_stop", t_s, ahead_m=self.ahead_m, held=held)

    def _creeping(self, dt_s: float, slow: bool) -> str | None:
        """How long the robot has crept, once that is `GUARD_MAX_WAIT_S` plus ``wait_s``:
        slow sweeps add up, `GUARD_FREE_S` at speed in a row starts again."""
        self._free_s = 0.0 if slow else self._free_s + dt_s
        if self._free_s >= GUARD_FREE_S:
            self._slow_s = 0.0
        self._slow_s += dt_s if slow else 0.0
        if self._slow_s < GUARD_MAX_WAIT_S + self.wait_s - 1e-9:  # summed sweeps, to rounding
            return None
        crept, self._slow_s = self._slow_s, 0.0  # said once: the stop that follows is not slow
        return f"creeping for {crept:.1f} s"

    def reset(self) -> None:
        """A new path: the timers start again."""
        self._held_s = self._off_s = self._still_s = self._slow_s = self._free_s = 0.0
