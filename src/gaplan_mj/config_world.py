"""The scenario's world beyond the map (people walking, map error) and the robot's
sensors: their sections of the scenario file."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field

from .config_base import Box, Finite, NonNeg, Positive, Rate, Strict


class SensorsConfig(Strict):
    """The AmigoBot's sensors as imperfect as they are (`gaplan_mj.sim.sensors`);
    ``ideal: true`` switches every error off and fires all sonars every tick."""

    ideal: bool = False
    sonar_noise_m: NonNeg = 0.005
    sonar_noise_per_m: NonNeg = 0.01
    sonar_dropout: Rate = 0.01
    specular_from_deg: Annotated[float, Field(ge=0.0, le=90.0, allow_inf_nan=False)] = 50.0
    specular_full_deg: Annotated[float, Field(ge=0.0, le=90.0, allow_inf_nan=False)] = 80.0
    #: The sonar's beam, full width [deg], heard across: the nearest echo within it
    #: (cast as rays at most 5 deg apart), the AmigoBot's 30 by default. 0 is one ray
    #: on the axis, as MobileSim casts it, which misses a small box between two axes.
    sonar_cone_deg: Annotated[float, Field(ge=0.0, le=60.0, allow_inf_nan=False)] = 30.0
    #: The transducers' firing order, one every 40 ms, repeated (ARCOS's POLLING
    #: command: up to 16 entries, repeats allowed, a transducer left out never fires);
    #: 0-based, 0 the left side, 1-4 the front, 5 the right, 6-7 the rear.
    polling: Annotated[list[Annotated[int, Field(ge=0, le=7)]], Field(min_length=1, max_length=16)] = [0, 1, 2, 3, 4, 5, 6, 7]
    gyro_noise_dps: NonNeg = 0.015
    gyro_bias_dps: NonNeg = 0.05
    gyro_bias_walk_dps: NonNeg = 0.002
    #: The sensors' own random stream; None: spawned from the run's generator.
    seed: int | None = None

    @property
    def cone_half_rad(self) -> float:
        """Half the beam the sonars are cast with [rad]; ideal sensors cast one ray."""
        return 0.0 if self.ideal else math.radians(self.sonar_cone_deg) / 2.0


class WalkerConfig(Strict):
    """A person walking a polyline ``path`` [[x, y], ...] (world metres) at ``speed_mps``,
    from ``start_s``; with ``loop`` back and forth, pausing ``wait_s`` at each end, else
    once (then standing at the end). Scripted: it ignores the robot."""

    path: Annotated[list[tuple[Finite, Finite]], Field(min_length=2)]
    speed_mps: Positive = 1.0
    radius_m: Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False)] = 0.25
    loop: bool = True
    start_s: NonNeg = 0.0
    wait_s: NonNeg = 0.0
    #: scripted: ignores the robot; social_force: Helbing's model, giving way to it
    behaviour: Literal["scripted", "social_force"] = "scripted"


class MapErrorConfig(Strict):
    wall_shift_m: Annotated[float, Field(ge=0.0, le=0.5, allow_inf_nan=False)] = 0.03
    clutter: Annotated[int, Field(ge=0, le=10000)] = 20
    seed: int = 0


class WorldConfig(Strict):
    """What the simulated world holds beyond the map (the map, the planner and the
    localisation do not know it)."""

    #: Boxes ``[x_min, y_min, x_max, y_max]`` in world metres whatever ``units`` says: a
    #: trolley left in the corridor (``faults.obstacles``, their old home, still works).
    obstacles: list[Box] = []
    walkers: list[WalkerConfig] = []
    #: The scene compiled from a perturbed copy of the map (the planner and the filter
    #: keep the map): walls shifted, clutter the map never saw.
    map_error: MapErrorConfig | None = None
