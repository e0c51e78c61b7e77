"""What happened on a drive, as data: a kind, the time and the kind's own fields.

Components return events; the loop collects them. ``str(event)`` is the sentence the
summary's ``sim.events`` has always held, so readers of the JSON see no change, while
code (tests, the recording, a supervisor) matches on ``kind`` and reads the fields
instead of parsing text.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

#: kind -> the sentence, formatted with the event's fields and ``t`` (its time [s]).
TEMPLATES: dict[str, str] = {
    "left_path": "left the path by {crosstrack_m:.3f} m (> replan_distance {limit_m:g} m) at t = {t:.2f} s: stopping",
    "wheel_slip": "wheel slip at t = {t:.2f} s: the wheels turned {wheels_m:.3f} m, the robot moved {moved_m:.3f} m; "
                  "profile slowed to {speed:.2f} of planned",
    "localisation_untrusted": "localisation: {why} at t = {t:.2f} s: stopping",
    "guard_stop": "sonar guard: a wall {ahead_m:.3f} m ahead held the robot {held} at t = {t:.2f} s: stopping",
    "kidnapped": "kidnapped by ({dx_m:g} m, {dy_m:g} m, {dth_deg:g} deg) at t = {t:.2f} s, set down at ({x_m:.3f}, {y_m:.3f}) m",
    "shoved": "shoved with {fx_Ns:g}, {fy_Ns:g} N s at t = {t:.2f} s",
    "collision": "collision with a wall at t = {t:.2f} s, ({x_m:.3f}, {y_m:.3f}) m",
    "walker_collision": "touched a walker at t = {t:.2f} s (robot standing still: {robot_still})",
    "collisions_total": "... {count} collisions in all",
    "relocalised": "localisation: the sweeps at rest place the robot at ({x_m:.3f}, {y_m:.3f}) m at t = {t:.2f} s",
    "not_found": "localisation: not found within {reach_m:g} m, any heading, standing still at t = {t:.2f} s: stopped",
    "replans_exhausted": "stopped at t = {t:.2f} s after {replans} replans (max_replans {max_replans})",
    "marking_unmapped": "replan {n}: marking {count} sonar echoes of something the map does not hold ({cells} new cells)",
    "yielding": "a mover {range_m:.2f} m off (sonar {sonar}), coming at {approach_mps:.2f} m/s, at t = {t:.2f} s: stopping to let it pass",
    "replan_failed": "replan {n} from ({x_m:.3f}, {y_m:.3f}) m at t = {t:.2f} s found no feasible path: stopped",
    "replanned": "replan {n} from ({x_m:.3f}, {y_m:.3f}) m at t = {t:.2f} s: {remaining_m:.2f} m to the goal",
    "backing_up": "{room_m:.3f} m of room ahead to turn in place at t = {t:.2f} s: backing up {distance_m:.3f} m first",
    "docking": "at the end of the path {distance_m:.3f} m from the goal at t = {t:.2f} s: turning to it and creeping on",
    "false_goal": "the robot believes the goal is reached, but it is truly {distance_m:.3f} m from it",
    "false_heading": "the robot believes it faces the goal's heading, but it is truly {error_deg:.1f} deg off "
                     "(tolerance {tolerance_deg:g} deg)",
    "turning_to_heading": "on the goal at t = {t:.2f} s, {error_deg:.1f} deg off its heading: turning in place",
    "leg_reached": "leg {n} reached at t = {t:.2f} s, at ({x_m:.3f}, {y_m:.3f}) m by the robot's belief",
    "leg_planned": "leg {n} planned at t = {t:.2f} s: {length_m:.2f} m",
    "leg_plan_failed": "leg {n} could not be planned at t = {t:.2f} s ({status}): the mission stops",
}


@dataclass(frozen=True)
class Event:
    """One thing that happened: ``kind`` (a key of `TEMPLATES`), ``t_s`` [s] and the
    kind's fields (units in their names)."""

    kind: str
    t_s: float
    fields: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        if self.kind not in TEMPLATES:
            raise ValueError(f"event kind {self.kind!r} is not one of {', '.join(TEMPLATES)}")

    def __getitem__(self, key: str) -> Any:
        return self.fields[key]

    def __str__(self) -> str:
        return TEMPLATES[self.kind].format(t=self.t_s, **self.fields)


def event(kind: str, t_s: float, **fields: Any) -> Event:
    return Event(kind, float(t_s), fields)
