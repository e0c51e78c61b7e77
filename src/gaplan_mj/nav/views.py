"""A sonar distrusted for what it saw is distrusted for a view.

`SonarTrust` keeps each sonar's reject rate (the share of its recent echoes that failed
the filter's gate, a moving average over about 20) and leaves out the sonars whose
rate is high (`DISTRUST_ON`) until it falls again (`DISTRUST_OFF`): the floor, heard
from a body rolled by a wrong wheel, or a box the map lacks, fails the gate reading
after reading, and the rare reading that passes it by coincidence is not to be trusted
either. But a box stays where it is. Once the robot has moved `TRUST_VIEW_M` or turned
`TRUST_VIEW_RAD` from where a sonar was left out, the sonar is trusted again, and left
out again only if it goes on failing (the floor does, within 10 readings).

Traced on s3 with map error (sensor stream 12): the robot stood 12 s before a clutter
box, and six sonars' rejected echoes ran their rates up. Driving on, their good
readings went unused for 3 s at 0.75 m/s, the heading's sigma grew to 12 degrees, and
the body met a wall's corner: a rate at 0.6 takes some 20 passing readings to fall
below 0.2, six seconds of one sonar in eight firing.
"""

from __future__ import annotations

import math

import numpy as np

from .control import wrap

#: The reject rate's moving average weight (about 20 readings), and the rates at which
#: a sonar is left out and taken back (hysteresis).
REJECT_EMA = 0.05
DISTRUST_ON = 0.5
DISTRUST_OFF = 0.2
#: A sonar left out at one view is trusted again this far [m] or turned this far [rad]
#: from it.
TRUST_VIEW_M = 0.3
TRUST_VIEW_RAD = math.radians(30.0)


class SonarTrust:
    """Per sonar, the share of its recent echoes that failed the gate, and whether it is
    left out for it. ``n``: the sonars."""

    def __init__(self, n: int):
        #: ``(n,)`` the moving share of judged echoes that failed.
        self.reject_rate = np.zeros(n)
        #: ``(n,) bool`` the sonars left out.
        self.distrusted = np.zeros(n, bool)
        self._at = np.full((n, 3), np.nan)  # where each distrusted sonar came to be: x, y [m], theta [rad]

    def judge(self, judged: np.ndarray, failed: np.ndarray, pose) -> np.ndarray:
        """Count the echoes ``judged (n,) bool`` (the readings the gate judged), ``failed``
        those of them that failed it, from the believed ``pose``; returns `distrusted`."""
        self.reject_rate[judged] += REJECT_EMA * (failed[judged].astype(float) - self.reject_rate[judged])
        was = self.distrusted
        self.distrusted = np.where(self.reject_rate > DISTRUST_ON, True, np.where(self.reject_rate < DISTRUST_OFF, False, was))
        x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
        a = self._at
        a[self.distrusted & ~was] = (x, y, th)
        turned = np.abs(wrap(th - a[:, 2]))
        left = self.distrusted & ((np.hypot(x - a[:, 0], y - a[:, 1]) > TRUST_VIEW_M) | (turned > TRUST_VIEW_RAD))
        self.reject_rate[left] = DISTRUST_OFF  # taken back: 10 failures in a row take it out again
        self.distrusted = self.distrusted & ~left
        a[~self.distrusted] = np.nan
        return self.distrusted
