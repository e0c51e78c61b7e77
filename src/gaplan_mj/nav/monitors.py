"""Monitors: small judges of the drive, each with one question and its own state.

`OffPath`: is the robot further from its path than a replan is worth? `SlipMonitor`:
did the wheels turn further than the robot moved?"""

from __future__ import annotations

import math

from .events import Event, event

#: Wheel slip: sweeps compared (0.2 s), the travel mismatch that counts, the least
#: travel it is judged on [m], and how the profile is slowed (factor, floor).
SLIP_WINDOW = 10
SLIP_RATIO = 0.25
SLIP_MIN_M = 0.08
SLIP_BACKOFF = 0.75
SLIP_SPEED_MIN = 0.35
#: After a slip, the next judgement waits this long [s].
SLIP_HOLDOFF_S = 0.5


class OffPath:
    """A ``left_path`` event when the crosstrack [m] exceeds ``replan_distance_m``."""

    def __init__(self, replan_distance_m: float):
        self.limit = replan_distance_m

    def check(self, t_s: float, crosstrack_m: float) -> Event | None:
        if abs(crosstrack_m) > self.limit:
            return event("left_path", t_s, crosstrack_m=abs(crosstrack_m), limit_m=self.limit)
        return None


class SlipMonitor:
    """Compares, over the last `SLIP_WINDOW` sweeps, the wheels' travel (by the learnt
    wheel scales) with the robot's along its heading (by the localisation). A mismatch
    slows the whole profile (`speed`, its time scale) so its accelerations fit the
    floor. Judged only on windows the filter tracked throughout: a jump of the estimate
    is not motion. ``resets`` counts the pose's jumps (relocalisations, and searches at
    rest that set it): a window across one is dropped (the depot with map error and the
    cone, sensor seed 9: the search at rest put the pose a step of its grid, 7.5 cm in
    x and in y, from where the filter had it, and 20 ms into the drive that was a 4.5
    cm "slip" of wheels that had not turned; three such slips left the profile at 0.35)."""

    def __init__(self):
        #: The profile's time scale (1: as planned).
        self.speed = 1.0
        self._hist: list = []
        self._resets_seen = 0
        self._next_s = 0.0

    def check(self, t_s: float, pose, wheel_travel_m: tuple[float, float], wheel_scales: tuple[float, float],
              tracking: bool, resets: int) -> Event | None:
        hist = self._hist
        if not tracking or resets != self._resets_seen:
            hist.clear()
            self._resets_seen = resets
        hist.append((pose, wheel_travel_m[0], wheel_travel_m[1]))
        del hist[:-SLIP_WINDOW]
        if len(hist) < SLIP_WINDOW or t_s < self._next_s:
            return None
        (x0, y0, th0), l0, r0 = hist[0]
        k_l, k_r = wheel_scales
        d_enc = 0.5 * (k_l * (wheel_travel_m[0] - l0) + k_r * (wheel_travel_m[1] - r0))
        d_est = (pose[0] - x0) * math.cos(th0) + (pose[1] - y0) * math.sin(th0)
        if abs(d_enc - d_est) <= SLIP_RATIO * max(abs(d_enc), abs(d_est), SLIP_MIN_M):
            return None
        self.speed = max(SLIP_SPEED_MIN, self.speed * SLIP_BACKOFF)
        self._next_s = t_s + SLIP_HOLDOFF_S
        return event("wheel_slip", t_s, wheels_m=d_enc, moved_m=d_est, speed=self.speed)
