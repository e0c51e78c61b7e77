"""The occupancy grid: cells, their world frame, and what counts as blocked.
Its loaders are in `gaplan_mj.grid.loaders`.

Supported inputs (CONTRACT §2):

* ROS map_server YAML + PGM/PNG (every key: image, resolution, origin, negate,
  occupied_thresh, free_thresh, mode trinary/scale/raw),
* MovingAI ``.map`` (``type octile``; resolution from the scenario),
* ARIA/MobileSim ``.map`` (``2D-Map``: LINES and DATA in millimetres, rasterised),
* a plain image or ``.npy`` array plus a resolution,
* inline ``grid`` rows.

Convention everywhere below this module: arrays are indexed ``[row, col]`` with
row 0 at the *bottom* (y up), so cell ``(x, y)`` is ``occupancy[y, x]``. Image-like
inputs (PGM, PNG, npy, inline rows, MovingAI) have row 0 at the top and are
flipped once here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..exceptions import MapError
from .features import MapFeatures


FREE = 0
OCCUPIED = 100
UNKNOWN = -1

#: ROS map_server defaults (ROS wiki map_server, "YAML format"), used where a key is absent.
ROS_DEFAULTS = {"negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196, "mode": "trinary"}
IMAGE_SUFFIXES = {".pgm", ".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".gif", ".ppm"}
MOVINGAI_PASSABLE = set(".GS")
MOVINGAI_BLOCKED = set("@OTW")


@dataclass(frozen=True)
class OccupancyGrid:
    """A 2-D occupancy grid in the ROS map_server convention.

    Attributes:
        occupancy: ``(H, W)`` int8, row 0 at the bottom: 0 free, 100 occupied,
            -1 unknown, 1..99 graded (``mode: scale``) — graded and unknown cells
            lie between the thresholds.
        resolution_m: Cell size in [m].
        origin_xy_m: World position in [m] of the lower-left corner of cell (0, 0).
        unknown_free: Whether unknown/graded cells count as free for planning.
        source: Where the grid came from, for messages and recordings.
        forbidden: ``(H, W)`` bool or None: cells the robot may not enter though nothing
            physical is there (forbidden lines and areas, a keepout mask). They block
            planning (`blocked`), not the simulated world (`solid`).
        features: The map's annotations (`gaplan_mj.grid.features`): forbidden zones as
            geometry, named places, simulator boxes.
    """

    occupancy: np.ndarray
    resolution_m: float
    origin_xy_m: tuple[float, float] = (0.0, 0.0)
    unknown_free: bool = False
    source: str = "<memory>"
    meta: dict[str, Any] = field(default_factory=dict, compare=False)
    forbidden: np.ndarray | None = field(default=None, compare=False)
    features: MapFeatures = field(default_factory=MapFeatures, compare=False)

    @property
    def height(self) -> int:
        return int(self.occupancy.shape[0])

    @property
    def width(self) -> int:
        return int(self.occupancy.shape[1])

    @property
    def size_m(self) -> tuple[float, float]:
        """Map extent ``(width, height)`` in [m]."""
        return self.width * self.resolution_m, self.height * self.resolution_m

    @property
    def diagonal_m(self) -> float:
        return math.hypot(*self.size_m)

    @cached_property
    def solid(self) -> np.ndarray:
        """``(H, W)`` bool: cells with something in them (or unknown, unless
        ``unknown_free``): the walls of the simulated world."""
        occ = self.occupancy
        if self.unknown_free:
            return occ == OCCUPIED
        return occ != FREE

    @cached_property
    def blocked(self) -> np.ndarray:
        """``(H, W)`` bool: cells the robot may not overlap: `solid` and `forbidden`."""
        return self.solid if self.forbidden is None else (self.solid | self.forbidden)

    def counts(self) -> dict[str, int]:
        occ = self.occupancy
        return {
            "free": int((occ == FREE).sum()),
            "occupied": int((occ == OCCUPIED).sum()),
            "unknown": int(((occ != FREE) & (occ != OCCUPIED)).sum()),
        }

    def contains(self, xy_m) -> bool:
        """Whether the world point ``(2,)`` [m] lies on the map (its edges included)."""
        w, lo = np.asarray(xy_m, float), np.asarray(self.origin_xy_m)
        return bool(np.all(w >= lo) and np.all(w <= lo + np.asarray(self.size_m)))

    def cell_to_world(self, cell_xy: np.ndarray) -> np.ndarray:
        """Cell coordinates ``(..., 2)`` (x = column, y = row from the bottom; may be
        fractional) to the world position of the cell centre ``(..., 2)`` in [m]."""
        c = np.asarray(cell_xy, dtype=float)
        return np.asarray(self.origin_xy_m) + (c + 0.5) * self.resolution_m

    def world_to_cell(self, xy_m: np.ndarray) -> np.ndarray:
        """World positions ``(..., 2)`` in [m] to the integer cell ``(..., 2)`` containing them."""
        p = (np.asarray(xy_m, dtype=float) - np.asarray(self.origin_xy_m)) / self.resolution_m
        return np.floor(p).astype(np.int64)

    def world_to_cell_float(self, xy_m: np.ndarray) -> np.ndarray:
        """Inverse of `cell_to_world`: fractional cell coordinates of world points."""
        return (np.asarray(xy_m, dtype=float) - np.asarray(self.origin_xy_m)) / self.resolution_m - 0.5


# ----------------------------------------------------------------------------- values


def positive_resolution(where: str, value: Any) -> float:
    """``value`` as a cell size [m]: a positive finite number, else a `MapError` naming
    ``where``."""
    if value is None:
        raise MapError(f"{where}: resolution: missing; give the cell size in metres, e.g. resolution: 0.05")
    try:
        res = float(value)
    except (TypeError, ValueError):
        raise MapError(f"{where}: resolution: {value!r} is not a number; expected metres per cell, e.g. 0.05") from None
    if not math.isfinite(res) or res <= 0:
        raise MapError(f"{where}: resolution: {value!r} must be a positive number of metres per cell")
    return res
