"""The supervisor's state machine: driving -> stopping -> at rest -> (relocalise) ->
replan -> driving, or the end; at the path's end, docking onto the goal.

It owns the path being followed (the follower and the tracker the truth is measured
against), why the robot stopped, the replans and every event of the run. Components
report to it (`stop`); the loop asks it for the gated command (`gate`) and, after each
physics step, whether the run goes on (`settle`).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .control import WHEEL_RADIUS_M, Command, GoalApproach, PathTracker, wrap
from .profile import Limits, profile
from .estimator import UNMAPPED_WINDOW_S, PoseEstimator
from .events import Event, event
from .followers import BackUp, Follower, RotationShim, make_follower
from .monitors import OffPath
from .movers import MoverWatch
from .obstacle_layer import ObstacleLayer

#: At rest this long at the path's end but outside the goal tolerance, the robot
#: turns to the goal and creeps onto it [s].
DOCK_AFTER_S = 0.5
#: The robot calls the goal reached only within the tolerance less this many of its
#: position sigmas (it is judged by where it truly stands), but never asks itself for
#: nearer than `ARRIVE_FLOOR_M` [m], about as near as docking creeps (s1 with map
#: error stopped believing itself 2.1 cm from the goal, its estimate 3.8 cm off, and
#: stood 5.9 cm from it; docked to 0.3 cm, another stream reached it).
ARRIVE_SIGMAS = 2.0
ARRIVE_FLOOR_M = 0.01
#: Docking, and standing this long [s] within the tolerance, it can creep no nearer
#: (a centimetre's command is below what the wheels turn for): that is the goal.
ARRIVE_STALL_S = 2.0
#: Seconds at most the robot waits at rest for its estimate to settle over the sweeps
#: it relocalises with (five sweeps' worth of readings, 1.6 s when one transducer fires
#: every 40 ms); one at a time, the corrections seldom settle sooner, and what the
#: obstacle layer marks of what held the robot up comes in meanwhile.
REST_SWEEPS_WAIT_S = 2.5
#: On the goal by its belief, at rest, the robot calls it reached once its estimate has
#: stood still (2 mm, 2 mrad) over this many sweeps' worth of readings, or after this
#: long [s] (`Supervisor._confirmed`); off the goal by then, it docks onto it again.
GOAL_SETTLE_SWEEPS = 3
GOAL_SETTLE_MAX_S = 2.5
#: Turning in place onto a goal's heading: gain [1/s] and the least rate [rad/s] (the
#: wheels' PI does not move the robot below a few hundredths).
TURN_GAIN = 1.5
TURN_MIN_RADPS = 0.12
#: Before a new path, the room the body keeps to turn in place [m]: short of it, it
#: backs straight up (at most this far [m], at this speed [m/s], if the room behind is
#: that and this buffer [m]).
TURN_ROOM_M = 0.03
BACKUP_MAX_M = 0.15
BACKUP_MPS = 0.08
BACKUP_BEHIND_M = 0.05
#: The truth's tracker (what the crosstrack figures measure) looks along the whole path
#: when the local search finds the robot this far off it [m] (`PathTracker`).
TRUTH_REACQUIRE_M = 0.1


def turn_rate(err_rad: float, w_max: float) -> float:
    """The rate [rad/s] to turn in place by ``err_rad``: proportional, at least
    `TURN_MIN_RADPS`, at most ``w_max``."""
    w = TURN_GAIN * err_rad
    return math.copysign(min(w_max, max(TURN_MIN_RADPS, abs(w))), err_rad)


class Supervisor:
    """Args:
        ctrl: The controller config (type, replan_distance, max_replans).
        goal_xy_m: Where the run ends.
        tolerance_m: The robot aims at this distance from the goal by its own belief.
        stop_speed_mps: Wheel surface speed below which the robot is at rest.
        limits: For the profiles of new paths.
        replan: ``(pose[, echoes (K, 2)]) -> path (K, 2) | None``, or None.
        clearance_m: ``(x, y) -> [m]`` the body's distance to the walls, for followers
            that regulate their speed by it (rpp).
        heading_rad: The heading to face at the goal [rad], or None (any); the robot
            turns in place onto it within ``heading_tol_rad`` once it stands on the goal.
        events: The list the run's events go to (a mission's legs share one).
        obstacles: The run's `ObstacleLayer`: what held the robot up is marked into it
            before a replan, and every replan plans round its marks.
        movers: The run's `MoverWatch`: echoes of things seen moving are not marked.
        room: ``() -> (turn [m], behind [m]) | None``: the room the body has to turn in
            place and to back up (`gaplan_mj.nav.guard.SonarGuard.room_m`); short of
            `TURN_ROOM_M` to turn, a new path starts by backing up (`BackUp`).
    """

    def __init__(self, ctrl, goal_xy_m, tolerance_m: float, stop_speed_mps: float, limits: Limits, replan=None,
                 clearance_m=None, heading_rad: float | None = None, heading_tol_rad: float = math.radians(5.0),
                 events: list[Event] | None = None, obstacles: ObstacleLayer | None = None, movers: MoverWatch | None = None,
                 room: Callable[[], tuple[float, float] | None] | None = None):
        self.ctrl, self.lim, self.replan = ctrl, limits, replan
        self.obstacles, self.movers, self.room = obstacles, movers, room
        self.clearance_m = clearance_m
        self.gx, self.gy = float(goal_xy_m[0]), float(goal_xy_m[1])
        self.tol, self.still = tolerance_m, stop_speed_mps
        self.heading, self.heading_tol = heading_rad, heading_tol_rad
        self.turning = False
        self.approach = GoalApproach(goal_xy_m, arrive_m=0.5 * tolerance_m)
        self.off_path = OffPath(ctrl.replan_distance)
        self.events: list[Event] = events if events is not None else []
        self.stopping = False
        #: Why the localisation cannot be trusted ("lost", "scales"), if it cannot.
        self.lost: str | None = None
        self.docking = False
        self.status = "not_reached"
        self.reached_at_s: float | None = None
        self.replans: list[tuple[float, np.ndarray]] = []
        self.guard_stops = 0
        self.n_replans = 0  # asked for, found or not
        self._still_since = 0.0
        self._relocs_seen: int | None = None  # the estimator's relocalisations at the last check at rest
        self._end_rest_since = 0.0
        self._goal_since: float | None = None
        self._rest_since = 0.0  # at rest at the path's end since [s]
        self.follower: Follower
        self.truth: PathTracker
        self.cmd: Command

    def follow(self, prof, time_scale: float = 1.0) -> None:
        """Follow a new path (its profile ``prof``)."""
        self.follower = make_follower(self.ctrl, prof, self.lim, self.clearance_m, stop_within_m=self.tol)
        self.follower.time_scale = time_scale
        self.truth = PathTracker(prof, reacquire_m=TRUTH_REACQUIRE_M)

    def note(self, ev: Event | None) -> None:
        if ev is not None:
            self.events.append(ev)

    def stop(self, ev: Event, by_guard: bool = False, lost: str | None = None) -> None:
        """Stop (ramping down, never driving on) for the reason ``ev`` gives."""
        self.stopping = True
        self.note(ev)
        if by_guard:
            self.guard_stops += 1
        if lost is not None:
            self.lost = lost

    # ---------------------------------------------------------------- every step

    def command(self, pose, dt_s: float) -> Command:
        f = self.follower
        self.cmd = cmd = f.command(pose, dt_s)
        if (f.__class__ is RotationShim or f.__class__ is BackUp) and f.active is False:
            self.follower = f.inner  # turned (backed up): it stands aside for good, and costs no call
        if self.turning:
            cmd.v, cmd.w = 0.0, turn_rate(wrap(self.heading - pose[2]), self.lim.w_max)
        elif self.docking:
            cmd.v, cmd.w = self.approach.command(pose)
        return cmd

    def gate(self, t_s: float, v_cap_mps: float, w_cap_radps: float) -> tuple[float, float]:
        """The step's (v, w) targets: the command within the caps, or (0, 0) stopping."""
        cmd = self.cmd
        if not self.stopping:
            ev = self.off_path.check(t_s, cmd.crosstrack)
            if ev is not None:
                self.stop(ev)
        if self.stopping:
            return 0.0, 0.0
        return min(cmd.v, v_cap_mps), max(-w_cap_radps, min(w_cap_radps, cmd.w))

    def settle(self, t_s: float, dt_s: float, wheel_l_radps: float, wheel_r_radps: float, est: PoseEstimator,
               time_scale: float, on_replan: Callable[[], None]) -> bool:
        """After a physics step: reach, dock, or — stopped and at rest — relocalise and
        replan. Returns False when the run is over."""
        at_rest = abs(wheel_l_radps) * WHEEL_RADIUS_M < self.still and abs(wheel_r_radps) * WHEEL_RADIUS_M < self.still
        if not (self.stopping and at_rest):
            self._still_since = t_s
        if self.stopping and at_rest:
            return self._at_rest(t_s, est, time_scale, on_replan)
        if self.follower.done and not self.stopping:
            bx, by, bth = est.pose
            d = math.hypot(bx - self.gx, by - self.gy)
            # p_leader keeps the report's law, which never docks: its goal is the tolerance
            doubt = 0.0 if self.ctrl.type == "p_leader" else ARRIVE_SIGMAS * est.position_sigma_m
            accept = max(min(ARRIVE_FLOOR_M, self.tol), self.tol - doubt)
            self.approach.arrive = min(0.5 * self.tol, 0.5 * accept)
            if not at_rest:
                self._rest_since = t_s
            stalled = self.docking and d <= self.tol and t_s - self._rest_since >= ARRIVE_STALL_S
            if at_rest and (d <= accept or stalled):
                if self.heading is None or abs(wrap(self.heading - bth)) <= self.heading_tol:
                    if not self._confirmed(t_s, est):
                        self._end_rest_since = t_s  # off the goal after this, it docks DOCK_AFTER_S on
                        return True
                    self.reached_at_s, self.status = t_s + dt_s, "reached"
                    return False
                if not self.turning:
                    self.turning = True
                    self.note(event("turning_to_heading", t_s, error_deg=math.degrees(wrap(self.heading - bth))))
                return True
            self._goal_since = None  # off the goal, or moving: a settle starts again
            if self.turning:
                if d <= self.tol:
                    return True  # still turning
                self.turning = False  # the turn moved it off the goal: dock again, then turn
            # p_leader stays the report's law to the end: its creeping finish is what
            # Table 4's gains give
            if not at_rest or self.docking or self.ctrl.type == "p_leader":
                self._end_rest_since = t_s
            elif t_s - self._end_rest_since >= DOCK_AFTER_S:
                self.docking, self._rest_since = True, t_s
                self.note(event("docking", t_s, distance_m=d))
        return True

    def _confirmed(self, t: float, est: PoseEstimator) -> bool:
        """Whether the robot, standing on the goal by its belief since the first call,
        may call it reached: at once without a sonar filter; with one, once its estimate
        has settled at rest (`GOAL_SETTLE_SWEEPS`) or `GOAL_SETTLE_MAX_S` has passed.
        Driving, the filter corrects one reading at a time and the odometry's drift
        between them is in the pose it stops by; at rest every transducer reads the
        same walls again (s1 with map error and the cone: 4.6 cm off as it stopped,
        3.2 cm half a second later, and the goal 1 cm further than it had believed)."""
        if not est.can_relocalise:
            return True
        if self._goal_since is None:
            self._goal_since = t
        return est.settled_at_rest(GOAL_SETTLE_SWEEPS) or t - self._goal_since >= GOAL_SETTLE_MAX_S

    def _at_rest(self, t: float, est: PoseEstimator, time_scale: float, on_replan) -> bool:
        if est.can_relocalise and self.lost != "scales":
            # before planning from where it believes it is, the robot checks that belief
            # against sweeps taken at rest, searching 1 m and any heading
            if self._relocs_seen is not None and est.relocalisations != self._relocs_seen:
                # the filter relocalised while the robot stood, and dropped the sweeps it
                # had: the wait at rest begins again (s2 thrown, the check came 1 s after
                # such a move, on too few readings, and ended the run)
                self._still_since = t
            self._relocs_seen = est.relocalisations
            if not est.settled_at_rest() and t - self._still_since < REST_SWEEPS_WAIT_S:
                return True  # let the sweeps of the robot at rest come in
            found, moved = est.relocalise_wide(was_tracking=self.lost is None)
            if not found:
                self.note(event("not_found", t, reach_m=1.0))
                return False
            if self.lost is not None or moved:
                self.note(event("relocalised", t, x_m=est.pose[0], y_m=est.pose[1]))
            self.lost = None
        c = self.ctrl
        if self.lost is not None or self.replan is None or self.n_replans >= c.max_replans:
            if self.replan is not None and self.lost is None:
                self.note(event("replans_exhausted", t, replans=self.n_replans, max_replans=c.max_replans))
            return False
        self.n_replans = n = self.n_replans + 1
        pose = est.pose
        if est.unmapped and self.obstacles is not None:
            # plan round what the sonars saw nearer than the map's walls, but not round
            # people walking: held up by the guard, and for any other stop too. On
            # AMROffice a replan for leaving the path beside MobileSim's boxes, planned
            # without the echoes it had just heard, ran through a box's unheard face,
            # and the guard's next stop spent the last replan
            seen, readings = est.unmapped_since(t - UNMAPPED_WINDOW_S)
            if self.movers is not None:
                keep = self.movers.not_movers(seen)
                seen, readings = seen[keep], readings[keep]
            marked = self.obstacles.mark(t, seen, readings)
            # count readings, not points: a near echo is a point a ray of its cone
            self.note(event("marking_unmapped", t, n=n, count=len(np.unique(readings)), cells=marked))
        new = self.replan(pose, self.obstacles) if self.obstacles is not None else self.replan(pose)
        if new is None or len(new) < 2:
            self.note(event("replan_failed", t, n=n, x_m=pose[0], y_m=pose[1]))
            return False
        prof = profile(np.asarray(new, float), self.lim)
        self.follow(prof, time_scale)
        self._back_up_if_hemmed(t, prof)
        self.docking = False
        self.replans.append((t, prof.xy_m.copy()))
        self.note(event("replanned", t, n=n, x_m=pose[0], y_m=pose[1], remaining_m=prof.s_m[-1]))
        self.stopping = False
        on_replan()
        return True

    def _back_up_if_hemmed(self, t: float, prof) -> None:
        # stopped a few centimetres short of a box, the body's corners would sweep it
        # turning onto the new path: first back up what the turn lacks, if the room
        # behind allows (the way the robot came)
        room = self.room() if self.room is not None else None
        if room is None or room[0] >= TURN_ROOM_M:
            return
        back_m = min(TURN_ROOM_M - room[0], BACKUP_MAX_M)
        if room[1] < back_m + BACKUP_BEHIND_M:
            return
        self.follower = BackUp(self.follower, prof, back_m, BACKUP_MPS)
        self.note(event("backing_up", t, room_m=room[0], distance_m=back_m))
