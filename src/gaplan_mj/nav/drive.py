"""The drive base: (v, w) targets -> rate-limited (v, w) -> wheel speeds -> wheel PI
torques, as the AmigoBot's firmware does below ARIA. Every physics step: plain floats."""

from __future__ import annotations

from .control import TRACK_M, WHEEL_RADIUS_M
from .profile import Limits


class DriveBase:
    """``gains``: the controller config's ``wheel_kp``, ``wheel_ki``, ``wheel_kd``;
    ``torque_limit_Nm``: the motors' range."""

    def __init__(self, limits: Limits, gains, torque_limit_Nm: float):
        self.limiter = RateLimiter(limits)
        self.left = WheelPID(gains.wheel_kp, gains.wheel_ki, gains.wheel_kd, torque_limit_Nm)
        self.right = WheelPID(gains.wheel_kp, gains.wheel_ki, gains.wheel_kd, torque_limit_Nm)
        #: The last commanded body speeds [m/s], [rad/s] and wheel targets [rad/s].
        self.v = self.w = 0.0
        self.target_l = self.target_r = 0.0

    def __call__(self, v_mps: float, w_radps: float, wheel_l_radps: float, wheel_r_radps: float,
                 scales: tuple[float, float], dt_s: float) -> tuple[float, float]:
        """Targets and measured wheel speeds -> motor torques ``(left, right)`` [N m]."""
        v, w = self.limiter(v_mps, w_radps, dt_s)
        tl, tr = wheel_targets(v, w, scale_l=scales[0], scale_r=scales[1])
        self.v, self.w, self.target_l, self.target_r = v, w, tl, tr
        return self.left(tl, wheel_l_radps, dt_s), self.right(tr, wheel_r_radps, dt_s)


class RateLimiter:
    """Saturates (v, w) at the limits and ramps them at the (de)acceleration limits."""

    def __init__(self, limits: Limits):
        self.lim = limits
        self.v = 0.0
        self.w = 0.0
        # the frozen limits as plain floats: read every physics step
        self._v_max, self._w_max = limits.v_max, limits.w_max
        self._accel, self._decel, self._w_accel, self._w_decel = limits.accel, limits.decel, limits.w_accel, limits.w_decel

    def __call__(self, v: float, w: float, dt: float) -> tuple[float, float]:
        # max(-a, min(a, x)) as comparisons, the same values: every physics step
        vm, wm = self._v_max, self._w_max
        v = v if v < vm else vm
        v = v if v > -vm else -vm
        w = w if w < wm else wm
        w = w if w > -wm else -wm
        a = (self._accel if abs(v) > abs(self.v) else self._decel) * dt
        dv = v - self.v
        dv = dv if dv < a else a
        self.v += dv if dv > -a else -a
        a = (self._w_accel if abs(w) > abs(self.w) else self._w_decel) * dt
        dw = w - self.w
        dw = dw if dw < a else a
        self.w += dw if dw > -a else -a
        return self.v, self.w


class WheelPID:
    """Wheel angular-speed PI(D) -> motor torque, with the integral clamped so the
    torque limit is never wound past (anti-windup by clamping)."""

    def __init__(self, kp: float, ki: float, kd: float, torque_limit: float):
        self.kp, self.ki, self.kd = kp, ki, kd
        self.lim = torque_limit
        self.i = 0.0
        self.prev = None

    def __call__(self, target: float, measured: float, dt: float) -> float:
        e = target - measured
        d = 0.0 if self.prev is None else -(measured - self.prev) / dt
        self.prev = measured
        lim, pe, dd = self.lim, self.kp * e, self.kd * d
        u = pe + self.i + dd
        if -lim < u < lim or (u >= lim and e < 0) or (u <= -lim and e > 0):
            i = self.i + self.ki * e * dt
            i = i if i < lim else lim
            self.i = i if i > -lim else -lim
        # max(-lim, min(lim, u)) as comparisons, the same values: every physics step
        u = pe + self.i + dd
        u = u if u < lim else lim
        return u if u > -lim else -lim


def wheel_targets(v: float, w: float, radius_m: float = WHEEL_RADIUS_M, track_m: float = TRACK_M,
                  scale_l: float = 1.0, scale_r: float = 1.0) -> tuple[float, float]:
    """Differential-drive inverse kinematics: (v [m/s], w [rad/s]) -> wheel speeds [rad/s].
    ``scale_l`` / ``scale_r``: each wheel's true radius over ``radius_m``, as learnt."""
    return (v - 0.5 * w * track_m) / (radius_m * scale_l), (v + 0.5 * w * track_m) / (radius_m * scale_r)
