"""A sonar distrusted for what it saw is distrusted for a view (nav/views.py): the
rates by hand, and a filter that left out the sonar a box stood before takes it back
once it has driven on."""

import math

import numpy as np
import pytest

import gaplan_mj.nav.views as views
from gaplan_mj.nav.control import TRACK_M
from gaplan_mj.nav.localisation import SonarEKF
from gaplan_mj.nav.views import DISTRUST_OFF, DISTRUST_ON, REJECT_EMA, TRUST_VIEW_M, TRUST_VIEW_RAD, SonarTrust
from test_localisation import MOUNTS, ROOM, sweep


def test_a_sonar_distrusted_at_one_view_is_trusted_again_at_another():
    """Failing every judged echo, a sonar's rate is 1 - 0.95^n: past `DISTRUST_ON` at
    the 14th (0.512; 0.488 at the 13th). Still distrusted 0.29 m on; 0.31 m on
    (`TRUST_VIEW_M` 0.3) trusted again at `DISTRUST_OFF`, and out again at the 10th
    failure in a row (1 - 0.8 * 0.95^10 = 0.521; 0.496 at the 9th). Turned 31 deg
    from where it was taken out, the same. Echoes not judged leave the rate alone."""
    assert (REJECT_EMA, DISTRUST_ON, DISTRUST_OFF) == (0.05, 0.5, 0.2)
    assert (TRUST_VIEW_M, TRUST_VIEW_RAD) == (0.3, pytest.approx(math.radians(30.0)))
    st = SonarTrust(2)
    one, fail, none = np.array([True, False]), np.array([True, False]), np.zeros(2, bool)
    out = [bool(st.judge(one, fail, (0.0, 0.0, 0.0))[0]) for _ in range(14)]
    assert out == [False] * 13 + [True]
    assert st.reject_rate[0] == pytest.approx(1.0 - 0.95**14)
    assert st.judge(none, fail, (0.29, 0.0, 0.0))[0]  # not judged, nearer than 0.3 m: as it was
    assert not st.judge(none, fail, (0.31, 0.0, 0.0))[0] and st.reject_rate[0] == DISTRUST_OFF
    out = [bool(st.judge(one, fail, (0.31, 0.0, 0.0))[0]) for _ in range(10)]
    assert out == [False] * 9 + [True]
    assert st.judge(none, fail, (0.31, 0.0, math.radians(29.0)))[0]
    assert not st.judge(none, fail, (0.31, 0.0, math.radians(31.0)))[0]
    assert st.reject_rate[1] == 0.0 and not st.distrusted[1]


def test_the_sonar_a_box_stood_before_is_used_again_once_the_robot_drives_on():
    """Standing, a box 0.3 m before sonar 2 fails the gate 20 times: the filter leaves
    the sonar out (its rate 0.64). Driven 0.35 m on along its heading, where sonar 2
    reads the room's wall as the map has it, the sonar is trusted again and its first
    reading is used; a filter that kept it out for that rate (the previous rule, here
    with `TRUST_VIEW_M` out of reach) would not use it for the next 20 readings or so."""
    truth = (1.2, 0.9, 0.0)

    def run(reach_m):
        ekf = SonarEKF(truth, MOUNTS, ROOM, TRACK_M)
        keep = views.TRUST_VIEW_M
        views.TRUST_VIEW_M = reach_m
        try:
            for _ in range(20):
                z = np.full(8, np.nan)
                z[2] = 0.3
                ekf.predict(0.0, 0.0)
                ekf.update(z)
            out = [bool(ekf.distrusted[2])]
            ekf.predict(0.35, 0.35)
            z = np.full(8, np.nan)
            z[2] = sweep((truth[0] + 0.35, truth[1], truth[2]))[2]
            used = ekf.used
            ekf.update(z)
            return out + [bool(ekf.distrusted[2]), ekf.used - used]
        finally:
            views.TRUST_VIEW_M = keep

    assert run(TRUST_VIEW_M) == [True, False, 1]
    assert run(1e9) == [True, True, 0]
