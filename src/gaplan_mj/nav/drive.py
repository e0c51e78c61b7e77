"""The drive base: (v, w) targets -> rate-limited (v, w) -> wheel speeds -> wheel PI
torques, as the AmigoBot's firmware does below ARIA."""

from __future__ import annotations

from .control import RateLimiter, WheelPID, wheel_targets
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
