"""A mission: several goals visited in order in one drive. Each leg is planned from
where the robot believes it stopped at the leg before, then driven to within the goal
tolerance (and heading, where the goal has one); what each leg did is kept.

The mission owns the legs and their order; the supervisor of each leg owns its path,
stops and replans. The loop asks the mission for the next leg's supervisor when one
ends (`advance`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .control import wrap
from .events import event


@dataclass(frozen=True)
class Goal:
    """One place to reach: ``xy_m (2,)`` [m], the heading to face there [rad] or None,
    and how the scenario named it (a map name or ``[x, y]``)."""

    xy_m: np.ndarray
    heading_rad: float | None = None
    label: Any = None


@dataclass
class Leg:
    """What one leg did. Times are simulated seconds from the start of the run."""

    goal: Goal
    start_s: float
    #: The leg's `PlanResult` (the first leg's is the run's plan), or None.
    plan: Any = None
    status: str = "not_reached"
    reach_time_s: float | None = None
    final_distance_m: float | None = None
    heading_error_deg: float | None = None
    collisions: int = 0
    max_crosstrack_m: float = 0.0
    rms_crosstrack_m: float = 0.0
    replans: list[tuple[float, np.ndarray]] = field(default_factory=list)
    guard_stops: int = 0
    #: ``(t_s, path_xy_m (K, 2))`` the path planned for this leg, from when it was planned.
    path: tuple[float, np.ndarray] | None = None
    #: Whether the leg is over (driven to its end, or never driven: no plan).
    closed: bool = False

    @property
    def duration_s(self) -> float | None:
        return None if self.reach_time_s is None else self.reach_time_s - self.start_s


def judge(goal: Goal, true_pose, tolerance_m: float, heading_tolerance_rad: float) -> tuple[float, float | None, bool]:
    """The truth at a goal: ``(distance [m], heading error [deg] or None, within both)``."""
    d = math.hypot(true_pose[0] - float(goal.xy_m[0]), true_pose[1] - float(goal.xy_m[1]))
    if goal.heading_rad is None:
        return d, None, d <= tolerance_m
    e = wrap(true_pose[2] - goal.heading_rad)
    return d, math.degrees(e), d <= tolerance_m and abs(e) <= heading_tolerance_rad


class Mission:
    """Args:
        goals: The places, in order (at least one).
        plan_leg: ``(pose, goal_xy_m) -> (PlanResult | None, path (K, 2) | None)``: the
            next leg's plan from the believed pose.
        tolerance_m, heading_tolerance_rad: What reaching a goal means, in truth.
        first_plan: The first leg's `PlanResult` (planned before the drive).
    """

    def __init__(self, goals: list[Goal], plan_leg: Callable | None, tolerance_m: float, heading_tolerance_rad: float,
                 first_plan=None, first_path_xy_m: np.ndarray | None = None):
        if not goals:
            raise ValueError("a mission needs at least one goal")
        self.goals, self.plan_leg = list(goals), plan_leg
        self.tol, self.heading_tol = tolerance_m, heading_tolerance_rad
        self.legs = [Leg(self.goals[0], 0.0, first_plan, path=(0.0, first_path_xy_m) if first_path_xy_m is not None else None)]
        self._hits_at_start = 0

    @property
    def leg(self) -> Leg:
        return self.legs[-1]

    @property
    def goal(self) -> Goal:
        return self.leg.goal

    def close(self, t_s: float, sup, true_pose, collisions: int, track) -> Leg:
        """End the current leg at ``t_s``: its status from the supervisor, judged by the
        truth (``true_pose``) as the run is."""
        leg = self.leg
        d, he, ok = judge(leg.goal, true_pose, self.tol, self.heading_tol)
        leg.final_distance_m, leg.heading_error_deg = d, he
        leg.status = sup.status if not (sup.status == "reached" and not ok) else "not_reached"
        leg.reach_time_s = sup.reached_at_s if leg.status == "reached" else None
        leg.collisions = collisions - self._hits_at_start
        if leg.collisions and leg.status not in ("interrupted",):
            leg.status = "collision"
        leg.max_crosstrack_m, leg.rms_crosstrack_m = track.leg_max, track.leg_rms
        leg.replans, leg.guard_stops = list(sup.replans), sup.guard_stops
        leg.closed = True
        return leg

    def advance(self, t_s: float, sup, est_pose, true_pose, collisions: int, track, make_supervisor):
        """The leg ``sup`` drove has ended: close it and, if it reached its goal (by the
        robot's belief: it cannot know the truth) and goals remain, plan the next from
        ``est_pose`` and return its supervisor (``make_supervisor(goal, path, events)``,
        the events list carried on); else None."""
        self.close(t_s, sup, true_pose, collisions, track)
        if sup.status != "reached" or len(self.legs) == len(self.goals) or self.plan_leg is None:
            return None
        nxt = self.goals[len(self.legs)]
        sup.note(event("leg_reached", t_s, n=len(self.legs), x_m=est_pose[0], y_m=est_pose[1]))
        pr, path = self.plan_leg(est_pose, nxt.xy_m)
        new = Leg(nxt, t_s, pr)
        self.legs.append(new)
        self._hits_at_start = collisions
        track.new_leg()
        if path is None:
            new.status = getattr(pr, "status", None) or "plan_failed"
            new.closed = True
            sup.note(event("leg_plan_failed", t_s, n=len(self.legs), status=new.status))
            return None
        new.path = (t_s, np.asarray(path, float))
        sup.note(event("leg_planned", t_s, n=len(self.legs), length_m=float(np.sum(np.hypot(*np.diff(path, axis=0).T)))))
        return make_supervisor(nxt, new.path[1], sup.events)

    def status(self) -> str:
        """The mission's: the first failing leg's, else ``reached`` (every leg reached)."""
        for leg in self.legs:
            if leg.status != "reached":
                return leg.status
        return "reached" if len(self.legs) == len(self.goals) else "not_reached"
