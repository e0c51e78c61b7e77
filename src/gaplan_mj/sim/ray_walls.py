"""The walls the sonar cone's rays meet, in a model of their own.

A pooled scene's slots (`gaplan_mj.sim.walls`) hold every box a sonar can reach, 5 m
and more round the robot: hundreds on a SLAM map, and MuJoCo spends time on every one
of them every step (their poses in the kinematics, and a bitmask test against each of
the robot's bodies in the narrowphase) though only the few within `walls.TOUCH_M` can
meet the body. Where nothing reads MuJoCo's rangefinders (the default cone, no people:
`gaplan_mj.sim.sensors.mujoco_senses`), the physics' pool holds only those, and the
cone's rays are cast on this model instead: the scene's floor and slots that a pool of
the sonars' reach keeps filled, refreshed where and when the physics' pool is. That is
all a ray from a transducer can meet there (the robot's own body is left out of the
cast, and no people are about), the same boxes at the same places under the same ray
arithmetic: the readings are the whole map's (`tests/test_walls.py`, bit for bit).
"""

from __future__ import annotations

import mujoco
import numpy as np

from .scene import WALL_RGBA, add_slots, slot_ids
from .walls import WallPool, initial_slots


class RayWalls:
    """A walls-only MuJoCo model whose slots hold the boxes within ``reach`` [m].

    Args:
        boxes_xyxy_m: ``(B, 4)`` every box of the world, ``x0, y0, x1, y1`` [m].
        height_m: The boxes' height [m].
        reach: Boxes within this of the axle are kept in slots [m].
        x_m, y_m: Where the robot starts [m] (the first slots are counted there).
        floor: The scene's floor plane, ``(pos (3,), size (3,))`` [m], so that the rays
            meet all they would in the scene (the cone's are cast level today).
    """

    def __init__(self, boxes_xyxy_m: np.ndarray, height_m: float, reach: float, x_m: float, y_m: float, floor):
        self.spec = mujoco.MjSpec()
        self.spec.modelname = "gaplan_sonar_walls"
        self.spec.add_material(name="wall_grey", rgba=WALL_RGBA)
        self.spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)  # the slots move
        self.spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, pos=[float(v) for v in floor[0]],
                                     size=[float(v) for v in floor[1]])
        n = initial_slots(boxes_xyxy_m, x_m, y_m, reach)
        add_slots(self.spec, 0, n)
        self._compile(n)
        self.pool = WallPool(self.model, self.slots, boxes_xyxy_m, height_m, reach)

    def _compile(self, n_slots: int) -> None:
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        self.slots = slot_ids(self.model, n_slots)
        #: The slots' geom ids, one run ``[lo, hi)``: a hit there is a wall's.
        self.wall_ids = (int(self.slots.min()), int(self.slots.max()) + 1) if n_slots else (0, 0)
        assert self.wall_ids[1] - self.wall_ids[0] == n_slots

    def refresh(self, x_m: float, y_m: float) -> None:
        """Fill the slots with the boxes in reach of ``(x, y)`` [m], growing the model
        if they are too few, and place them (the kinematics the rays read)."""
        if not self.pool.refresh(x_m, y_m):
            have, n = len(self.slots), self.pool.grown_slots(x_m, y_m)
            add_slots(self.spec, have, n - have)
            self._compile(n)
            self.pool.rebind(self.model, self.slots)
            if not self.pool.refresh(x_m, y_m):  # pragma: no cover - grown to at least the need
                raise RuntimeError("sonar wall pool still short after growing")
        mujoco.mj_kinematics(self.model, self.data)

    def cast(self, pnt: np.ndarray, vec: np.ndarray, gid: np.ndarray, dist: np.ndarray, normal: np.ndarray, cutoff_m: float) -> None:
        """``mujoco.mj_multiRay`` from ``pnt (3,)`` along ``vec (3 K,)`` into ``gid (K,)``,
        ``dist (K,)`` [m] (-1: nothing within ``cutoff_m``) and ``normal (3 K,)``."""
        mujoco.mj_multiRay(self.model, self.data, pnt, vec, None, 1, -1, gid, dist, normal, len(dist), cutoff_m)
