"""Things that move, from the sonars alone, and the rule that gives way to them.

`MoverWatch` is the perception half. A sonar reads a range and nothing else. A person
crossing its cone shows up as an echo the map does not explain, and the range closes
faster than the robot's own motion accounts for. For each sonar, the rate of its readings of one unmapped thing (each
less than `SAME_THING_M` from the last) is compensated for the motion of the sonar
itself. What remains is how fast the thing comes towards
the robot along the beam (``approach``, m/s); a static box reads about 0 (a static
face does not: see `YieldRule`). Only this radial part is measured: a ray's hit point
slides along whatever it meets as the robot moves, so its sideways motion would be an
artefact.

`YieldRule` is the decision half, the pedestrian rule. A mover that approaches ahead
of the robot, far enough that braking now still stops the robot short of it, means
stop and wait. A mover that is already beside the robot, too near to stop short of,
means drive on: stopping would leave the robot standing in the walker's way. The rule
lets go `RELEASE_S` after the last such echo. While anything has moved in the last
`MOVED_MEMORY_S`, the robot is waiting, not stuck, so the guard does not count the
time towards a replan, and the echoes of movers are not marked into the map.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from .events import Event, event
from .raycast import to_world

#: Two readings of a sonar are of the same thing if they differ by less than this [m],
#: or, further apart in time, by less than this speed [m/s] times the time between them:
#: one transducer at a time reads every 0.32 s, in which a person walking at 1.2 m/s
#: towards a robot at 0.6 m/s closes 0.58 m.
SAME_THING_M = 0.3
SAME_THING_MPS = 2.0
#: The rate is the least-squares slope of a sonar's readings of one thing over this
#: window [s], once they span `RATE_MIN_SPAN_S` (at 50 Hz, 2 cm of noise is then
#: ~0.04 m/s; one sonar firing every 0.32 s gives two readings in it).
RATE_WINDOW_S = 0.4
RATE_MIN_SPAN_S = 0.15
#: Approach speeds [m/s] above this are a mover (people walk at 0.5-1.5 m/s; a static
#: point reads 0, a static face seen obliquely while driving more: `YieldRule` looks).
MOVER_MPS = 0.25
#: A mover's echoes, kept this long [s], are not marked into the map.
MOVED_MEMORY_S = 2.0
#: Movers beyond this sideways [m] or this far ahead of the stopping point [m] do not
#: make the robot yield.
YIELD_SIDE_M = 2.0
YIELD_AHEAD_M = 2.5
#: The body's front [m] from its centre, and the gap it keeps short of a walker [m].
FRONT_M = 0.16
KEEP_M = 0.12
#: The reaction time allowed for before braking [s] (a sweep's age, the wheels' lag).
LATENCY_S = 0.1
#: Waiting, a thing moving either way this near sideways [m] ahead keeps it waiting.
HOLD_SIDE_M = 1.0
#: ... as does one moving within this of its centre [m], unless behind it.
HOLD_NEAR_M = 1.0
#: ... or whose echo fell that near in the last this long [s]: beside the body, or
#: touching it, a person is where no sonar reads.
NEAR_MEMORY_S = 1.0
#: After the last mover that called for it, the yield holds this long [s].
RELEASE_S = 0.6
#: Standing this long [s] (below `REST_MPS`) in a yield is a look; what it saw still is
#: static for `STATIC_MEMORY_S` [s] within `STATIC_NEAR_M` [m].
LOOK_S = 0.3
REST_MPS = 0.02
STATIC_MEMORY_S = 10.0
STATIC_NEAR_M = 0.6


def near_any(xy_m: np.ndarray, points_m, radius_m: float) -> np.ndarray:
    """``(K,) bool``: which rows of ``xy_m (K, 2)`` [m] lie within ``radius_m`` of any of
    ``points_m`` (at least one ``(x, y)``)."""
    p = np.asarray(points_m, float).reshape(-1, 2)
    d2 = ((np.asarray(xy_m, float)[:, None, :] - p[None, :, :]) ** 2).sum(axis=-1).min(axis=1)
    return d2 < radius_m * radius_m


class MoverWatch:
    """Per-sonar approach speeds of unmapped echoes.

    Args:
        sonar_mounts: ``(8, 3)`` x [m], y [m], heading [rad] in the robot frame.
    """

    def __init__(self, sonar_mounts: np.ndarray):
        m = np.asarray(sonar_mounts, float)
        self.mx, self.my = m[:, 0].copy(), m[:, 1].copy()
        self.ux, self.uy = np.cos(m[:, 2]), np.sin(m[:, 2])
        n = len(m)
        #: per sonar, ``(t [s], range less the static motion since the first [m], range
        #: [m])`` of the thing it sees now, over the last `RATE_WINDOW_S`
        self._hist: list[deque[tuple[float, float, float]]] = [deque() for _ in range(n)]
        self._static_m = np.zeros(n)
        #: ``(8,)`` approach speed [m/s] of what each sonar last saw unmapped (nan: none).
        self.approach = np.full(n, np.nan)
        #: ``(8,)`` robot-frame ``(x, y)`` [m] of each sonar's last echo.
        self.point_xy = np.zeros((n, 2))
        #: ``(t [s], x [m], y [m])``, world frame, of the echoes of movers.
        self.moved: deque[tuple[float, float, float]] = deque()
        self.last_moved_s = -math.inf
        self._last: tuple[float, float, float, float] | None = None

    def update(self, t_s: float, ranges_m: np.ndarray, unmapped: np.ndarray, pose) -> None:
        """One sensor tick. ``ranges_m (8,)``: -1 no echo, nan not fired this tick;
        ``unmapped (8,) bool``: the echoes no mapped wall explains; ``pose`` the belief
        ``(x, y, theta)``, whose change since the last tick is the robot's own motion
        (not what the wheels were told: on ice they differ)."""
        v_mps, w_radps = self._own_motion(t_s, pose)
        r = np.asarray(ranges_m, float)
        fired = np.isfinite(r)
        new = fired & unmapped & (r > 0.0)
        for i in np.flatnonzero(fired & ~new).tolist():
            self._hist[i].clear()
            self.approach[i] = np.nan
        if not new.any():
            return
        # the sonar's own velocity in the robot frame: the base's, plus the turn's at its mount
        vox, voy = v_mps - w_radps * self.my, w_radps * self.mx
        moving = []
        for i in np.flatnonzero(new).tolist():
            h = self._hist[i]
            if h and abs(r[i] - h[-1][2]) >= max(SAME_THING_M, SAME_THING_MPS * (t_s - h[-1][0])):
                h.clear()  # another thing
            # the static part is taken off each reading as it comes (the robot's speed
            # changes within the window): what is left is the thing's own approach
            self._static_m[i] = (self._static_m[i] if h else 0.0) - (self.ux[i] * vox[i] + self.uy[i] * voy[i]) * (t_s - (h[-1][0] if h else t_s))
            h.append((t_s, r[i] - self._static_m[i], r[i]))
            while t_s - h[0][0] > RATE_WINDOW_S:
                h.popleft()
            self.point_xy[i] = (self.mx[i] + r[i] * self.ux[i], self.my[i] + r[i] * self.uy[i])
            if len(h) < 2 or h[-1][0] - h[0][0] < RATE_MIN_SPAN_S:
                self.approach[i] = np.nan
                continue
            tt = np.array([e[0] for e in h])
            rr = np.array([e[1] for e in h])
            tc = tt - tt.mean()
            self.approach[i] = a = -float(tc @ (rr - rr.mean()) / (tc @ tc))
            if abs(a) > MOVER_MPS:
                moving.append(i)
        if moving:
            self.last_moved_s = t_s
            self.moved.extend((t_s, px, py) for px, py in to_world(pose, self.point_xy[moving]).tolist())
        while self.moved and self.moved[0][0] < t_s - MOVED_MEMORY_S:
            self.moved.popleft()

    def _own_motion(self, t_s: float, pose) -> tuple[float, float]:
        """The robot's speed [m/s] along its heading and turn rate [rad/s] since the
        last tick, by the belief."""
        last, self._last = self._last, (t_s, float(pose[0]), float(pose[1]), float(pose[2]))
        if last is None or t_s <= last[0]:
            return 0.0, 0.0
        dt = t_s - last[0]
        th = last[3]
        v = ((pose[0] - last[1]) * math.cos(th) + (pose[1] - last[2]) * math.sin(th)) / dt
        w = ((pose[2] - th + math.pi) % (2.0 * math.pi) - math.pi) / dt
        return v, w

    def moved_recently(self, t_s: float) -> bool:
        """Has anything moved in the last `MOVED_MEMORY_S`?"""
        return t_s - self.last_moved_s <= MOVED_MEMORY_S

    def moved_near(self, t_s: float, xy_m, within_s: float, radius_m: float) -> bool:
        """Has an echo of a mover fallen within ``radius_m`` of ``xy_m`` [m] in the last
        ``within_s``? (One so near may be beside the body, where no sonar looks.)"""
        x, y = float(xy_m[0]), float(xy_m[1])
        r2 = radius_m * radius_m
        return any(t_s - tt <= within_s and (px - x) ** 2 + (py - y) ** 2 < r2 for tt, px, py in reversed(self.moved))

    def not_movers(self, xy_m: np.ndarray, near_m: float = 0.5) -> np.ndarray:
        """``(K,) bool``: the rows of ``xy_m (K, 2)`` [m] farther than ``near_m`` from every
        echo of a mover kept: what may be marked into the map."""
        xy = np.asarray(xy_m, float).reshape(-1, 2)
        if not self.moved or not len(xy):
            return np.ones(len(xy), bool)
        return ~near_any(xy, [(x, y) for _, x, y in self.moved], near_m)


class YieldRule:
    """Stop for a mover ahead while stopping still keeps the robot short of it; drive on
    for one beside it. ``decel_mps2``: the braking the drive can give.

    A single ray cannot tell a person walking along a line from a static face along
    that line: while the robot drives, the ray's hit point slides along a face it does
    not have on its map, and the range closes faster than a point would. So a yield
    is also a look. Stopped, the robot sees true motion only. If nothing moved while it
    stood (`LOOK_S`), the echoes it stopped for are recorded as static, and for
    `STATIC_MEMORY_S` no echo within `STATIC_NEAR_M` of them stops it again.
    """

    def __init__(self, decel_mps2: float):
        self.decel = decel_mps2
        self.yielding = False
        self.waits = 0
        self.wait_time_s = 0.0
        self._last_call_s = -math.inf
        self._rest_s = 0.0
        self._static: deque[tuple[float, float, float]] = deque()

    def cap(self, t_s: float, dt_s: float, watch: MoverWatch, v_mps: float, pose) -> tuple[float, Event | None]:
        """The speed cap [m/s] (0 while yielding, else inf) and a ``yielding`` event when
        a wait begins. ``pose``: the believed ``(x, y, theta)``."""
        v = max(0.0, v_mps)
        stop_m = v * LATENCY_S + v * v / (2.0 * self.decel)
        # nan (no approach known) fails every comparison below, as 0 would: no
        # nan_to_num, which cost more than the rest of the rule (approaches are finite)
        a = watch.approach
        x, y = watch.point_xy[:, 0], watch.point_xy[:, 1]
        ahead = x - stop_m - FRONT_M
        hit = (a > MOVER_MPS) & (ahead > KEEP_M) & (ahead < YIELD_AHEAD_M) & (np.abs(y) < YIELD_SIDE_M)
        # one coming at it from right beside (where the rays leave gaps, a person is seen
        # late): stopping now is the one move that cannot make it worse
        beside = (x > -FRONT_M) & (np.hypot(x, y) < HOLD_NEAR_M)
        hit |= (a > MOVER_MPS) & beside
        while self._static and self._static[0][0] < t_s - STATIC_MEMORY_S:
            self._static.popleft()
        if self.yielding:
            # waiting, it waits for whatever moves near its way ahead to be clear of it,
            # not only to stop coming: a person who crossed may turn back
            # or who is still right beside it
            moving = np.abs(a) > MOVER_MPS
            hit |= moving & (((x > 0.0) & (ahead < YIELD_AHEAD_M) & (np.abs(y) < HOLD_SIDE_M)) | beside)
        if self.yielding and not hit.any() and watch.moved_near(t_s, pose, NEAR_MEMORY_S, HOLD_NEAR_M):
            self._last_call_s = t_s  # someone moving was right here a moment ago: wait on
        if hit.any() and self._static:
            hit &= ~near_any(to_world(pose, watch.point_xy), [(px, py) for _, px, py in self._static], STATIC_NEAR_M)
        ev = None
        if hit.any():
            call = int(np.argmin(np.where(hit, x, np.inf)))
            self._last_call_s = t_s
            if not self.yielding:
                self.yielding, self._rest_s = True, 0.0
                self.waits += 1
                ev = event("yielding", t_s, sonar=call, range_m=float(math.hypot(*watch.point_xy[call])), approach_mps=float(a[call]))
        elif self.yielding and t_s - self._last_call_s >= RELEASE_S:
            self.yielding = False
            if self._rest_s >= LOOK_S:
                # it stood and looked, and nothing came on: what it saw ahead is static
                seen = np.isfinite(watch.approach) & (np.abs(a) <= MOVER_MPS) & (x > 0.0)
                self._static.extend((t_s, px, py) for px, py in to_world(pose, watch.point_xy[seen]).tolist())
        if self.yielding:
            self.wait_time_s += dt_s
            if v < REST_MPS:
                self._rest_s += dt_s
            return 0.0, ev
        return math.inf, ev
