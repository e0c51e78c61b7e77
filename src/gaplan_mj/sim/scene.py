"""Occupancy grid -> MuJoCo scene: floor, light, the walls as static boxes of the world
body, and the AmigoBot (``models/amigobot.xml``) at the start pose.

Solid cells (not forbidden ones: nothing physical is there) are merged into
axis-aligned rectangles (`gaplan_mj.grid.rectangles`), so a map compiles into a few
geoms rather than one per cell.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..grid.maps import OccupancyGrid
from ..grid.rectangles import merge_rectangles
from ..robot import model_path as robot_model_path
from .walkers import add_walkers
from .walls import PARKED_HALF_M, PARKED_XYZ_M, POOL_MIN_BOXES, TOUCH_M, initial_slots, reach_m

WALL_HEIGHT_M = 0.5
#: The walls' colour (material ``wall_grey``).
WALL_RGBA = [0.45, 0.47, 0.5, 1.0]
#: Collision bits (``models/README.md``): bit 1 the floor and what rolls on it (wheels,
#: caster, skid), bit 2 the walls; the robot's body has both. A wheel inside the
#: outline never meets a wall before the body does, so that pair is never tested.
FLOOR_BITS = 1
WALL_BITS = 2
#: A slot's box before it holds one: ``x0, y0, x1, y1`` [m] far outside the map.
PARKED_BOX = (PARKED_XYZ_M[0] - PARKED_HALF_M, PARKED_XYZ_M[1] - PARKED_HALF_M, PARKED_XYZ_M[0] + PARKED_HALF_M, PARKED_XYZ_M[1] + PARKED_HALF_M)
#: The rangefinder whose cutoff sets a pool's reach (all eight share it).
SONAR_0 = "sonar_0"
#: Name prefixes of the wall geoms (the map's, and boxes it does not hold).
WALL_PREFIXES = ("wall_", "unmapped_")


@dataclass(frozen=True)
class Scene:
    """A compiled scene. ``walls_xyxy_m (K, 4)``: wall boxes as world rectangles [m]."""

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    walls_xyxy_m: np.ndarray
    n_blocked_cells: int
    #: Every box of the world ``(B, 4)`` [m]: the map's walls and the boxes it does not hold.
    boxes_xyxy_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    #: A pooled scene's slot geom ids ``(K,)`` (`gaplan_mj.sim.walls`); None when every
    #: box is a geom of its own.
    pool_slots: np.ndarray | None = None
    #: What rebuilds this scene with every box in place (for `to_xml` of a pooled one).
    rebuild: Callable[[], Scene] | None = field(default=None, repr=False, compare=False)
    #: A pooled scene's slots hold only the boxes the body can touch, and the sonar
    #: cone's rays meet the rest in a model of their own (`gaplan_mj.sim.ray_walls`).
    rays_apart: bool = False

    def to_xml(self) -> str:
        """The scene as MJCF, every wall in place (a pooled scene is written whole)."""
        if self.pool_slots is not None and self.rebuild is not None:
            return self.rebuild().to_xml()
        return self.spec.to_xml()


def _add_wall(wb, name: str, x0: float, y0: float, x1: float, y1: float, material: str) -> None:
    # In the world body, not a body of their own: MuJoCo's broadphase then leaves
    # them out of its per-step sweep (and its covariance over every moving geom)
    # and the midphase walks the world's compile-time tree of them, so a robot
    # meets only the boxes near it (a 1,322-box SLAM map: 8.3 k -> 18 k steps/s).
    wb.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.5 * WALL_HEIGHT_M],
        pos=[0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * WALL_HEIGHT_M], material=material,
        contype=WALL_BITS, conaffinity=WALL_BITS, group=0,
    )


def add_slots(spec: mujoco.MjSpec, first: int, count: int) -> None:
    """Add wall slots ``first .. first + count - 1`` to a scene's spec, parked."""
    for i in range(first, first + count):
        _add_wall(spec.worldbody, f"wall_slot_{i}", *PARKED_BOX, "wall_grey")


def slot_ids(model: mujoco.MjModel, count: int) -> np.ndarray:
    """Geom ids ``(count,)`` of a pooled scene's slots, in slot order."""
    return np.array([model.geom(f"wall_slot_{i}").id for i in range(count)], int)


def grown(scene: Scene, count: int) -> Scene:
    """A pooled scene recompiled with ``count`` slots (the spec gains the difference)."""
    have = len(scene.pool_slots)
    add_slots(scene.spec, have, count - have)
    model = scene.spec.compile()
    return dataclasses.replace(scene, model=model, pool_slots=slot_ids(model, count))


def _place_walls(spec: mujoco.MjSpec, walls_xyxy_m: np.ndarray, obstacles_xyxy_m: np.ndarray, pool_at_xy_m, rays_apart: bool) -> int:
    """Every box as a geom of its own, or (``pool_at_xy_m`` given) parked slots for
    those in reach of that start: of the sonars, or with ``rays_apart`` of the body.
    Returns the number of slots (0 unpooled)."""
    if pool_at_xy_m is not None:
        boxes = np.vstack([walls_xyxy_m, obstacles_xyxy_m])
        reach = TOUCH_M if rays_apart else reach_m(spec.sensor(SONAR_0).cutoff)
        n_slots = initial_slots(boxes, float(pool_at_xy_m[0]), float(pool_at_xy_m[1]), reach)
        add_slots(spec, 0, n_slots)
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)  # the slots move: no static tree
        return n_slots
    for i, box in enumerate(walls_xyxy_m.tolist()):
        _add_wall(spec.worldbody, f"wall_{i}", *box, "wall_grey")
    for i, box in enumerate(obstacles_xyxy_m.tolist()):
        _add_wall(spec.worldbody, f"unmapped_{i}", *box, "unmapped_orange")
    return 0


def _add_floor(wb, centre_xy_m: np.ndarray, half_xy_m: np.ndarray):
    """The floor plane, a metre beyond the map on every side."""
    floor = wb.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[float(half_xy_m[0]), float(half_xy_m[1]), 0.05],
        pos=[float(centre_xy_m[0]), float(centre_xy_m[1]), 0.0], material="floor_grey", condim=3,
        contype=FLOOR_BITS, conaffinity=FLOOR_BITS,
    )
    floor.friction = [1.0, 0.005, 0.0001]
    return floor


def _wheel_faults(spec: mujoco.MjSpec, floor, floor_friction: float | None, left_wheel_radius_scale: float) -> None:
    """The floor's friction (slip) and the true left wheel's radius, if they are faulted."""
    if floor_friction is not None:
        floor.friction = [float(floor_friction), 0.005, 0.0001]
        for name in ("left_wheel_collision", "right_wheel_collision"):
            spec.geom(name).friction = [float(floor_friction), 0.005, 0.0001]
    if left_wheel_radius_scale != 1.0:
        g = spec.geom("left_wheel_collision")
        r = 0.05 * float(left_wheel_radius_scale)
        g.size = [r, 0.0125, r]
        # the axle stays where it is, so the body rolls towards the smaller wheel, as a
        # real robot's would: 0.8 deg at +-5 % (the side sonars, 9 cm up, would meet the
        # floor beyond their 5 m), 1.6 deg at +-10 % (floor at 3.0-3.3 m), 3.2 deg at
        # +20 %; at -20 % it rocks onto its anti-tip skid and the right wheel lifts


def build_scene(
    grid: OccupancyGrid,
    start_xy_m: np.ndarray,
    start_yaw_rad: float,
    *,
    timestep_s: float = 0.002,
    floor_friction: float | None = None,
    left_wheel_radius_scale: float = 1.0,
    obstacles_xyxy_m=(),
    pool: bool | None = None,
    walkers=(),
    world_walls: Callable[[np.ndarray], np.ndarray] | None = None,
    rays_apart: bool = False,
) -> Scene:
    """Compile the map and the robot into one MuJoCo model.

    Args:
        grid: The occupancy grid (its blocked cells become walls).
        start_xy_m: Robot start position ``(2,)`` in [m].
        start_yaw_rad: Robot start heading in [rad].
        timestep_s: Physics timestep in [s].
        floor_friction: Sliding friction of wheels on the floor (None: the model's).
        left_wheel_radius_scale: True left wheel radius over nominal (a fault).
        obstacles_xyxy_m: ``(K, 4)`` boxes ``x0, y0, x1, y1`` [m] in the world but not in
            the map (a fault): walls too, so touching one is a collision, but not in ``Scene.walls_xyxy_m``, the map's walls the
            localisation knows.
        pool: Hold only the boxes within the robot's reach, in slots that
            `gaplan_mj.sim.walls.WallPool` refills as it drives (None: for maps of more
            than `POOL_MIN_BOXES` boxes; a viewer wants them all).
        walkers: ``[(radius_m, (x, y)), ...]``: people (`gaplan_mj.sim.walkers`), as
            mocap bodies where they start.
        world_walls: ``(K, 4) -> (K, 4)``: the world's walls from the map's rectangles
            (`gaplan_mj.sim.map_error`); ``Scene.walls_xyxy_m`` stays the map's, which
            is what the filter knows.
        rays_apart: Pooled, hold only the boxes the body can touch: for a run that
            never reads MuJoCo's rangefinders (the sonar cone's rays meet the walls in
            `gaplan_mj.sim.ray_walls.RayWalls`).
    """
    spec = mujoco.MjSpec.from_file(str(robot_model_path()))
    spec.modelname = "gaplan_scene"
    spec.option.timestep = float(timestep_s)
    wb = spec.worldbody
    lo = np.asarray(grid.origin_xy_m, float)
    size = np.asarray(grid.size_m, float)
    centre = lo + 0.5 * size
    spec.stat.center = [float(centre[0]), float(centre[1]), 0.0]
    spec.stat.extent = float(max(size.max(), 1.0))
    spec.add_material(name="floor_grey", rgba=[0.82, 0.82, 0.8, 1.0])
    spec.add_material(name="wall_grey", rgba=WALL_RGBA)
    spec.add_material(name="unmapped_orange", rgba=[0.9, 0.5, 0.15, 1.0])
    floor = _add_floor(wb, centre, 0.5 * size + 1.0)
    wb.add_light(name="sun", pos=[float(centre[0]), float(centre[1]), 6.0], dir=[0, 0, -1], type=int(mujoco.mjtLightType.mjLIGHT_DIRECTIONAL),
                 diffuse=[0.7, 0.7, 0.7], specular=[0.1, 0.1, 0.1], castshadow=0)
    rects = merge_rectangles(grid.solid)
    h = grid.resolution_m
    xyxy = np.column_stack([lo[0] + rects[:, 0] * h, lo[1] + rects[:, 1] * h, lo[0] + rects[:, 2] * h, lo[1] + rects[:, 3] * h])
    obstacles = np.asarray(obstacles_xyxy_m, float).reshape(-1, 4)
    physical = xyxy if world_walls is None else world_walls(xyxy)
    boxes = np.vstack([physical, obstacles])
    pooled = len(boxes) > POOL_MIN_BOXES if pool is None else bool(pool)
    rays_apart = pooled and bool(rays_apart)
    n_slots = _place_walls(spec, physical, obstacles, start_xy_m if pooled else None, rays_apart)
    if len(walkers):
        add_walkers(spec, [w[0] for w in walkers], np.array([w[1] for w in walkers], float))
    base = spec.body("base")
    base.pos = [float(start_xy_m[0]), float(start_xy_m[1]), 0.05]
    base.quat = [math.cos(0.5 * start_yaw_rad), 0.0, 0.0, math.sin(0.5 * start_yaw_rad)]
    _wheel_faults(spec, floor, floor_friction, left_wheel_radius_scale)
    model = spec.compile()
    slots = slot_ids(model, n_slots) if pooled else None

    def rebuild() -> Scene:
        return build_scene(grid, start_xy_m, start_yaw_rad, timestep_s=timestep_s, floor_friction=floor_friction,
                           left_wheel_radius_scale=left_wheel_radius_scale, obstacles_xyxy_m=obstacles_xyxy_m, pool=False,
                           walkers=walkers, world_walls=world_walls)

    return Scene(spec=spec, model=model, walls_xyxy_m=xyxy, n_blocked_cells=int(grid.solid.sum()), boxes_xyxy_m=boxes,
                 pool_slots=slots, rebuild=rebuild, rays_apart=rays_apart)
