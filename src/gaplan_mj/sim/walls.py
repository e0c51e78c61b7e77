"""Only the walls within reach of the robot in the physics: a pool of wall-box slots.

MuJoCo spends time on every geom of a model every step — its position in the
kinematics, and a ray test per rangefinder on sensor steps — however far from the robot
it is: a SLAM map's 1,322 boxes cut the depot scene from 64 k to 20 k steps/s. Only the
boxes a sonar can reach (its 5 m cutoff from a transducer) or the body can touch matter,
so a big map's scene holds box slots in the world body, and `WallPool` moves the map's
boxes within reach into them whenever the robot has driven `REFRESH_M` from where they
were last chosen (a denser part of the map than the start's recompiles the scene
with more slots, carrying MuJoCo's whole integration state across). Reach covers the cutoff, the transducers'
offset from the axle and that travel, so every box a sonar could hit, or the body
touch, before the next refresh is in a slot: the readings and contacts are the ones the
whole map gives (`tests/test_walls.py` drives both scenes side by side, bit for bit).

The slots are static geoms that move, so the world body's compile-time bounding-volume
tree would be stale: a pooled scene turns MuJoCo's midphase off and its broadphase
pairs the world with each body, geom by geom, through the bitmask and bounding-sphere
filters. Of the hundreds of boxes a sonar can reach only the few within `TOUCH_M` of
the axle can meet the body before the next refresh, so only their slots keep the
walls' collision bits; the others are rays' alone (a rangefinder or ``mj_multiRay``
does not read the bits), and the bitmask test drops them first. On the linorobot lab
(985 slots) that halves MuJoCo's step; the contacts are the ones every box colliding
gives, bit for bit (`tests/test_walls.py`). Where nothing reads MuJoCo's
rangefinders, the physics' pool holds only those few, and the sonar cone's rays meet
the rest in a model of their own (`gaplan_mj.sim.ray_walls`).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ..nav.raycast import boxes_within

#: Maps with more wall boxes than this are pooled (a lab's dozen costs nothing).
POOL_MIN_BOXES = 128
#: The robot drives this far [m] before the boxes in reach are chosen again.
REFRESH_M = 0.5
#: Beyond the sonar cutoff: the transducers' largest offset from the axle (0.155 m)
#: rounded up, plus the refresh travel and a margin [m].
REACH_EXTRA_M = 0.2 + REFRESH_M + 0.05
#: Boxes within this of the axle when the slots are filled can be touched before the
#: next refresh: the body's circumradius (0.189 m) rounded up, plus the refresh travel
#: and a margin [m]. Farther ones are left out of collision detection.
TOUCH_M = 0.2 + REFRESH_M + 0.05
#: Where a slot with no box waits: far outside any map, under the floor [m].
PARKED_XYZ_M = (-1.0e4, -1.0e4, -10.0)
PARKED_HALF_M = 0.01
#: The fewest slots a pool starts with; it starts with, and on running short grows to,
#: this much more than it needs.
MIN_SLOTS = 64
GROWTH = 1.25


def reach_m(sonar_cutoff_m: float) -> float:
    """Distance [m] from the axle within which a box must be in a slot."""
    return float(sonar_cutoff_m) + REACH_EXTRA_M


def initial_slots(boxes_xyxy_m: np.ndarray, x_m: float, y_m: float, reach: float) -> int:
    """Slots for a pool starting at ``(x, y)``: `GROWTH` times what is in reach there,
    at least `MIN_SLOTS` (it grows if a denser part of the map needs more). Every slot
    costs a step what a box does, parked or not, so the headroom is kept small."""
    n = len(boxes_within(np.asarray(boxes_xyxy_m, float).reshape(-1, 4), x_m, y_m, reach))
    return int(min(len(boxes_xyxy_m), max(MIN_SLOTS, math.ceil(GROWTH * n))))


class WallPool:
    """Keeps the boxes within reach of the robot in a model's wall slots.

    Args:
        model: The compiled scene (its slot geoms are rewritten in place).
        slot_geoms: ``(K,)`` ids of the slot geoms.
        boxes_xyxy_m: ``(B, 4)`` every box of the world (the map's and those it does
            not hold), ``x0, y0, x1, y1`` [m].
        height_m: The boxes' height [m] (they stand on the floor).
        reach: Boxes within this of the axle are kept in slots [m].
    """

    def __init__(self, model: mujoco.MjModel, slot_geoms: np.ndarray, boxes_xyxy_m: np.ndarray, height_m: float, reach: float):
        self._bind(model, slot_geoms)
        b = np.asarray(boxes_xyxy_m, float).reshape(-1, 4)
        self._boxes = b
        half_z = 0.5 * float(height_m)
        self._pos = np.column_stack([0.5 * (b[:, 0] + b[:, 2]), 0.5 * (b[:, 1] + b[:, 3]), np.full(len(b), half_z)])
        self._half = np.column_stack([0.5 * (b[:, 2] - b[:, 0]), 0.5 * (b[:, 3] - b[:, 1]), np.full(len(b), half_z)])
        self._rbound = np.sqrt((self._half**2).sum(axis=1))
        self.reach = float(reach)
        self._at = (math.inf, math.inf)
        #: Indices (into the boxes) of those in slots, in slot order.
        self.active = np.zeros(0, int)
        self.refreshes = 0

    def due(self, x_m: float, y_m: float) -> bool:
        """Whether the robot, at ``(x, y)`` [m], has driven `REFRESH_M` from where the
        slots were filled (checked before every step)."""
        ax, ay = self._at
        dx, dy = x_m - ax, y_m - ay
        return dx * dx + dy * dy > REFRESH_M * REFRESH_M

    def needed(self, x_m: float, y_m: float) -> int:
        """How many slots a refresh at ``(x, y)`` [m] fills."""
        return len(boxes_within(self._boxes, x_m, y_m, self.reach))

    def grown_slots(self, x_m: float, y_m: float) -> int:
        """Slots for the model to grow to when a refresh at ``(x, y)`` [m] finds too few:
        what it fills, and at least `GROWTH` times as many as now."""
        return max(self.needed(x_m, y_m), int(GROWTH * len(self.slots)))

    def _bind(self, model: mujoco.MjModel, slot_geoms: np.ndarray) -> None:
        self._m = model
        self.slots = np.asarray(slot_geoms, int)
        # the walls' collision bits, as the scene compiled them (every slot alike)
        self._bits = (model.geom_contype[self.slots].max(initial=0), model.geom_conaffinity[self.slots].max(initial=0))

    def rebind(self, model: mujoco.MjModel, slot_geoms: np.ndarray) -> None:
        """Fill another model's slots from now on (a grown scene); refresh before stepping."""
        self._bind(model, slot_geoms)
        self._at = (math.inf, math.inf)

    def refresh(self, x_m: float, y_m: float) -> bool:
        """Put every box within `reach` of ``(x, y)`` [m] in a slot and park the rest;
        False (and nothing changed) if there are more such boxes than slots."""
        near = boxes_within(self._boxes, x_m, y_m, self.reach)
        if len(near) > len(self.slots):
            return False
        m, used, idle = self._m, self.slots[: len(near)], self.slots[len(near) :]
        m.geom_pos[used] = self._pos[near]
        m.geom_size[used] = self._half[near]
        m.geom_rbound[used] = self._rbound[near]
        m.geom_aabb[used, 3:] = self._half[near]
        m.geom_pos[idle] = PARKED_XYZ_M
        m.geom_size[idle] = PARKED_HALF_M
        m.geom_rbound[idle] = math.sqrt(3.0) * PARKED_HALF_M
        m.geom_aabb[idle, 3:] = PARKED_HALF_M
        touch = np.zeros(len(near), bool)
        touch[boxes_within(self._boxes[near], x_m, y_m, TOUCH_M)] = True
        m.geom_contype[used] = np.where(touch, self._bits[0], 0)
        m.geom_conaffinity[used] = np.where(touch, self._bits[1], 0)
        m.geom_contype[idle] = 0
        m.geom_conaffinity[idle] = 0
        self.active = near
        self._at = (x_m, y_m)
        self.refreshes += 1
        return True
