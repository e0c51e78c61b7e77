"""The AmigoBot's sensors as imperfect as they are (``robot.sensors``): the sonars
firing one transducer at a time with range noise, dropouts and specular misses, and
a gyro with white noise and a drifting bias. ``robot.sensors.ideal: true`` gives the
ideal sensors instead: all eight sonars every tick, exact, and the true yaw rate.

Sonar timing. ARCOS, the Pioneer's firmware, fires one disc per array every
`SONAR_PERIOD_S` (40 ms) by default, in the order 0..7, so each transducer reads every
320 ms (Pioneer 3 Operations Manual, "SONAR Polling Rate": the SonarCycle FLASH
parameter, "normally to the legacy 40 milliseconds"). We found no such figure for
AmigoSH, the AmigoBot's firmware. We take the same cycle and keep it in this one place
(`models/README.md` says so). A tick reads the transducers due since the last tick;
one that did not fire reads nan, which is "no new reading", not "no echo" (-1).

Sonar errors, each drawn from the run's sensor generator:

- Range noise: Gaussian, ``sonar_noise_m`` plus ``sonar_noise_per_m`` of the range.
  A Polaroid 6500 ranger is good to about 1 % of range.
- Dropouts: with probability ``sonar_dropout`` a reading is lost and reads no echo.
- Specular misses: a smooth wall met obliquely reflects the pulse away. The incidence
  on the hit face is found by casting the ray on the world's boxes. A miss becomes
  more likely from ``specular_from_deg`` and certain at ``specular_full_deg``; a missed
  pulse reads no echo.

The beam. A transducer hears the first echo from anywhere in its cone
(``sonar_cone_deg``, 30 deg): the nearest hit of rays cast by MuJoCo across it, at most
5 deg apart (`gaplan_mj.nav.raycast.cone_offsets`), and the incidence is that ray's on
the face it meets. So a wall is read at its square distance when its normal lies in the
cone, and a 12 cm box straight ahead, between the two front sonars' axes, is heard
(MobileSim's one ray on the axis misses it until the robot touches it). Ideal sensors,
or a cone of 0, cast the one ray.

Gyro. The rate is the true yaw rate, plus a bias and white noise. The bias is drawn
at the start with sigma ``gyro_bias_dps`` and then walks by ``gyro_bias_walk_dps`` per
root second. The white noise has density ``gyro_noise_dps`` per root hertz, drawn at
the physics rate. Encoders are quantised as before (`gaplan_mj.nav.control.TICK_M`).
"""

from __future__ import annotations

import math

import numpy as np

from ..nav.raycast import boxes_within, cast_rays, cone_offsets, sonar_rays

#: ARCOS's legacy firing period, one transducer at a time [s] (see the module's text).
SONAR_PERIOD_S = 0.04
#: Random numbers drawn at once for the gyro (a second of physics steps at 2 ms).
GYRO_CHUNK = 500


def reads_rangefinders(cfg) -> bool:
    """Whether the sonars' readings (``robot.sensors`` ``cfg``) come from MuJoCo's
    rangefinders, which a sensing step computes (ideal sensors, one ray a sonar), or,
    across a cone, from rays cast for the transducers that fired alone."""
    return bool(cfg.ideal) or len(cone_offsets(cfg.cone_half_rad)) == 1


def mujoco_senses(scn) -> bool:
    """Whether a run's tick steps compute MuJoCo's sensors: only where something reads
    its rangefinders (the sonars' one ray, ideal sensors, the walkers' look). Across a
    cone the sonars cast their own rays, and a step that computes eight rangefinders
    against every wall box costs a SLAM map's scene several plain steps."""
    return reads_rangefinders(scn.robot.sensors) or bool(scn.world.walkers)


class SonarModel:
    """What the sonars report at each tick.

    Args:
        cfg: ``robot.sensors``.
        mounts: ``(8, 3)`` x [m], y [m], heading [rad] in the robot frame.
        boxes_xyxy_m: ``(B, 4)`` every box of the world (for the incidence of a hit).
        range_m: The sonars' cutoff [m].
        rng: The run's sensor generator.
    """

    def __init__(self, cfg, mounts: np.ndarray, boxes_xyxy_m: np.ndarray, range_m: float, rng: np.random.Generator):
        self.cfg, self.rng = cfg, rng
        self.ideal = bool(cfg.ideal)
        self.m = np.asarray(mounts, float)
        self.n = len(self.m)
        self.boxes = np.asarray(boxes_xyxy_m, float).reshape(-1, 4)
        self.rmax = float(range_m)
        self.period = SONAR_PERIOD_S
        #: ``(K,)`` [rad] the rays across the cone, as turns off the axis (``[0]``: one ray)
        self.cone = cone_offsets(cfg.cone_half_rad)
        self.reads_rangefinders = reads_rangefinders(cfg)
        #: the firing order (``robot.sensors.polling``), the next place in it, and how
        #: many have fired
        self._seq = np.asarray(cfg.polling, int)
        self._next = 0
        self._fired = 0
        #: ``(8,)`` the latest reading of each transducer [m] (-1: no echo, or none yet).
        self.held = np.full(self.n, -1.0)
        self.misses = self.dropouts = 0
        lo, hi = math.radians(cfg.specular_from_deg), math.radians(cfg.specular_full_deg)
        self._spec = (lo, max(hi, lo + 1e-9))

    def read(self, t_s: float, raw_m: np.ndarray | None, pose, cone=None) -> np.ndarray:
        """``(8,)`` [m]: the readings of the transducers that fired by ``t_s`` since the
        last tick (nan for the others), from the simulator's exact ranges ``raw_m`` (-1:
        nothing; None where `reads_rangefinders` is false: it is not read) on the axes
        and the true ``pose``; or, with ``cone(idx) -> (range (k,),
        incidence (k,))`` (`Plant.sonar_cone` over `cone`), from what it hears across the
        cones of those that fired."""
        if self.ideal:
            return np.array(raw_m, float)
        due = int(math.floor(t_s / self.period + 1e-9)) + 1  # fires at 0, period, 2 period, ...
        out = np.full(self.n, np.nan)
        k = min(due - self._fired, len(self._seq))
        if k <= 0:
            return out
        idx = self._seq[(self._next + np.arange(k)) % len(self._seq)]
        self._next = int((self._next + k) % len(self._seq))
        self._fired = due
        if cone is not None and len(self.cone) > 1:
            r, inc = cone(idx)
            out[idx] = self._corrupt(r, inc)
        else:
            r = np.asarray(raw_m, float)[idx]
            out[idx] = self._corrupt(r, self._incidence(idx, pose, r) if (r > 0.0).any() else np.zeros(len(r)))
        return out

    def hold(self, readings_m: np.ndarray) -> np.ndarray:
        """Keep the fresh readings of a tick (nan: not fired) as each transducer's
        latest, and return those (for the log: what the robot last heard from each)."""
        fresh = np.isfinite(readings_m)
        self.held[fresh] = readings_m[fresh]
        return self.held.copy()

    def _corrupt(self, r: np.ndarray, inc: np.ndarray) -> np.ndarray:
        """The readings ``r (k,)`` [m] (-1: no echo), met at incidences ``inc (k,)``
        [rad], with the errors drawn on them."""
        c = self.cfg
        r = r.copy()
        echo = r > 0.0
        if echo.any():
            lo, hi = self._spec
            p_miss = np.clip((inc - lo) / (hi - lo), 0.0, 1.0)
            miss = echo & (self.rng.random(len(r)) < p_miss)
            self.misses += int(miss.sum())
            noisy = r + self.rng.normal(0.0, 1.0, len(r)) * (c.sonar_noise_m + c.sonar_noise_per_m * r)
            r = np.where(echo, np.clip(noisy, 0.0, self.rmax - 1e-6), r)
            r[miss] = -1.0
        drop = self.rng.random(len(r)) < c.sonar_dropout
        self.dropouts += int((drop & (r > 0.0)).sum())
        r[drop] = -1.0
        return r

    def _incidence(self, idx: np.ndarray, pose, r: np.ndarray) -> np.ndarray:
        """``(k,)`` [rad] the angle between each ray and the normal of the box face it
        hits, where the world's boxes explain the reading to 1 cm; else 0 (a walker, a
        round thing: it echoes back)."""
        o, a = sonar_rays(pose, self.m[idx])
        near = self.boxes[boxes_within(self.boxes, pose[0], pose[1], self.rmax + 0.5)]
        got, face = cast_rays(o, a, near, self.rmax)
        across = np.where(face == 0, np.abs(np.cos(a)), np.abs(np.sin(a)))
        inc = np.arccos(np.clip(across, 0.0, 1.0))
        return np.where((face >= 0) & (np.abs(got - r) < 0.01), inc, 0.0)


class GyroModel:
    """The gyro's yaw rate per physics step of ``dt_s``: the truth plus bias and noise."""

    def __init__(self, cfg, dt_s: float, rng: np.random.Generator):
        self.ideal = bool(cfg.ideal)
        self.dt = float(dt_s)
        self.rng = rng
        self.sigma = math.radians(cfg.gyro_noise_dps) / math.sqrt(self.dt)  # density -> per sample
        self.walk = math.radians(cfg.gyro_bias_walk_dps) * math.sqrt(self.dt)
        #: The bias now [rad/s].
        self.bias = 0.0 if self.ideal else float(rng.normal(0.0, math.radians(cfg.gyro_bias_dps)))
        self._chunk: list[list[float]] = []
        self._i = 0

    def rate(self, true_radps: float) -> float:
        if self.ideal:
            return true_radps
        if self._i >= len(self._chunk):
            # Python floats, the same values: a numpy row unpacked every step costs more
            self._chunk = self.rng.normal(0.0, 1.0, (GYRO_CHUNK, 2)).tolist()
            self._i = 0
        w, b = self._chunk[self._i]
        self._i += 1
        self.bias += self.walk * b
        return true_radps + self.bias + self.sigma * w


class Sensors:
    """The run's sonars and gyro, drawn from a generator spawned from the run's (so that
    switching them on or off leaves the planner's draws as they were), or from
    ``robot.sensors.seed`` (another noise on the same plan)."""

    def __init__(self, cfg, plant, boxes_xyxy_m: np.ndarray, rng: np.random.Generator):
        srng = rng.spawn(1)[0] if cfg.seed is None else np.random.default_rng(cfg.seed)
        self.sonar = SonarModel(cfg, plant.sonar_mounts, boxes_xyxy_m, plant.sonar_range_m, srng)
        self.gyro = GyroModel(cfg, plant.dt, srng)

    def sweep(self, t_s: float, plant, faults) -> np.ndarray:
        """A tick's readings ``(8,)`` [m] (nan: not fired), the faults' noise on them.
        The rangefinders are read only if the readings come from them (the plant's
        sensing step computed them then)."""
        cone = self.sonar.cone
        raw = plant.sonar() if self.sonar.reads_rangefinders else None
        heard = self.sonar.read(t_s, raw, plant.true_pose(), lambda idx: plant.sonar_cone(idx, cone))
        return faults.sonar(heard, plant.sonar_range_m)
