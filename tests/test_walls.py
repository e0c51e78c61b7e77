"""The wall pool (`gaplan_mj.sim.walls`): a big map's scene with only the boxes in reach
steps exactly as the scene with every box does."""

import mujoco
import numpy as np
import pytest

from conftest import SCENARIOS
from gaplan_mj.config import load_scenario
from gaplan_mj.planner.problem import load_grid
from gaplan_mj.sim import walls
from gaplan_mj.sim.plant import Plant
from gaplan_mj.sim.scene import build_scene


def _depot():
    return load_grid(load_scenario(SCENARIOS / "depot_30m.yaml"))


def _rangefinders(plant: Plant) -> np.ndarray:
    return np.concatenate([plant.sonar(), [plant.gyro_logged()]])


def _cone(plant: Plant) -> np.ndarray:
    """What the default sonar cone hears (`Plant.sonar_cone`): ranges, then incidences."""
    import math

    from gaplan_mj.nav.raycast import cone_offsets

    return np.concatenate(plant.sonar_cone(np.arange(8), cone_offsets(math.radians(15.0))))


def _drive(plant: Plant, torques, carry_at: dict, steps: int, every: int = 10, hear=_rangefinders):
    """Step with the given torques ``(steps, 2)``, hearing every ``every``-th step (MuJoCo's
    sensors computed in it when ``hear`` reads the rangefinders); carry the robot where
    ``carry_at[step]`` says. Returns qpos per step and ``hear(plant)`` per sensed step."""
    q, sensed = [], []
    for k in range(steps):
        if k in carry_at:
            plant.carry(*carry_at[k])
        plant.actuate(*torques[k])
        tick = k % every == 0
        plant.step(sense=tick and hear is _rangefinders)
        if tick:
            sensed.append(hear(plant))
        q.append(plant.data.qpos.copy())
    return np.array(q), np.array(sensed)


def test_pooled_depot_steps_bit_for_bit_like_the_whole_map(monkeypatch):
    """Driven into the walls, carried across the map into a denser part (the pool grows
    and recompiles mid-run), the pooled scene's positions, sonars and gyro are the
    whole map's, bit for bit; and it holds a fraction of the boxes."""
    grid = _depot()
    start = np.array([1.5, 1.5])
    from gaplan_mj.sim import scene as scene_mod

    # start with no headroom at all, so that the pool must grow as the robot drives
    monkeypatch.setattr(scene_mod, "initial_slots", lambda b, x, y, r: len(walls.boxes_within(b, x, y, r)))
    pooled = Plant(build_scene(grid, start, 0.3))
    whole = Plant(build_scene(grid, start, 0.3, pool=False))
    assert pooled.pool is not None and whole.pool is None
    n0 = len(pooled.scene.pool_slots)
    assert n0 < len(pooled.scene.boxes_xyxy_m) // 4
    rng = np.random.default_rng(5)
    steps = 3000
    torques = np.repeat(rng.uniform(-0.06, 0.12, (steps // 100, 2)), 100, axis=0)
    carry_at = {1500: (14.0, 9.0, 1.0), 2200: (5.0, 12.0, -2.0)}
    grew_on_tick = []
    grow, step = Plant._refill, Plant.step
    sensing = [False]

    def stepped(self, sense=False):
        sensing[0] = sense
        step(self, sense=sense)
        sensing[0] = False

    def watched(self, x, y):  # the growth the loop meets: inside a sensing step
        n = len(self.scene.pool_slots)
        grow(self, x, y)
        if len(self.scene.pool_slots) > n and sensing[0]:
            grew_on_tick.append(n)

    monkeypatch.setattr(Plant, "step", stepped)
    monkeypatch.setattr(Plant, "_refill", watched)
    # sensing every step, so that a pool that grows as the robot drives does so in the
    # middle of a sensor step, as it may in the loop
    qa, sa = _drive(pooled, torques, carry_at, steps, every=1)
    qb, sb = _drive(whole, torques, carry_at, steps, every=1)
    assert len(pooled.scene.pool_slots) > n0  # it grew
    assert grew_on_tick  # at least once while a sensor step was under way
    assert np.array_equal(qa, qb)
    assert np.array_equal(sa, sb)
    assert (sb[:, :8] > 0).sum() > 1000  # the sonars saw walls
    assert pooled.pool.refreshes >= 3


def test_contacts_with_pooled_walls_are_counted():
    """The robot pushed into a wall touches a slot geom: MuJoCo's contact, counted."""
    grid = _depot()
    plant = Plant(build_scene(grid, np.array([1.5, 1.5]), np.pi))
    plant.push((-40.0, 0.0))
    touched = False
    for _ in range(1500):
        plant.step()
        touched |= plant.touching_walls()
    assert touched


@pytest.mark.parametrize("rays_apart", [False, True])
def test_a_wall_touched_before_the_next_refresh_collides_as_in_the_whole_map(rays_apart):
    """The robot pushed 0.45 m into a wall that stood 0.6 m from its axle when the slots
    were filled, never driving far enough for another refresh: the slot kept the walls'
    collision bits (`walls.TOUCH_M`), so it stops at the wall exactly as the scene with
    every box does; one left out would let it through. With the rays apart the body's
    pool alone holds the walls it can touch, and the same holds."""
    grid = _depot()
    start = np.array([0.15 + 0.6, 2.0])  # the depot's west wall's face is x = 0.15 there
    pooled = Plant(build_scene(grid, start, np.pi, rays_apart=rays_apart))
    whole = Plant(build_scene(grid, start, np.pi, pool=False))
    assert (pooled.rays is not None) == rays_apart
    touched = [False, False]
    q = []
    for i, plant in enumerate((pooled, whole)):
        plant.push((-40.0, 0.0))
        for _ in range(1500):
            plant.step()
            touched[i] |= plant.touching_walls()
        q.append(plant.data.qpos.copy())
    assert touched == [True, True]
    assert pooled.pool.refreshes == 1  # the slots were filled once, at the start
    assert q[0][0] > 0.15 + 0.15  # stopped at the wall, not through it
    assert np.array_equal(q[0], q[1])


def test_initial_slots_by_hand():
    boxes = np.array([[0, 0, 1, 1], [10, 0, 11, 1], [0, 3, 1, 4]], float)
    assert walls.boxes_within(boxes, 0.5, 0.5, 2.6).tolist() == [0, 2]
    assert walls.boxes_within(boxes, 5.5, 0.5, 4.5).tolist() == [0, 1]
    assert walls.initial_slots(boxes, 0.5, 0.5, 2.6) == 3  # min(all, max(MIN_SLOTS, ceil(1.25 x 2)))


def test_lab_is_not_pooled_and_export_writes_every_wall(tmp_path):
    lab = build_scene(load_grid(load_scenario(SCENARIOS / "s1.yaml")), np.array([2.5, 5.0]), 0.0)
    assert lab.pool_slots is None
    depot = build_scene(_depot(), np.array([1.5, 1.5]), 0.0)
    assert depot.pool_slots is not None
    path = tmp_path / "depot.xml"
    path.write_text(depot.to_xml())
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.ngeom > depot.model.ngeom and m.geom("wall_0").id >= 0


def test_with_the_rays_apart_the_depot_steps_and_hears_bit_for_bit_like_the_whole_map(monkeypatch):
    """Only the boxes the body can touch in the physics, the rest in the rays' own model
    (`gaplan_mj.sim.ray_walls`): driven into the walls and carried into a denser part
    (both pools grow), the positions and what the sonar cone hears (ranges and
    incidences) are the whole map's, bit for bit, with a fraction of the boxes in reach
    in the physics."""
    from gaplan_mj.sim import ray_walls, scene as scene_mod

    grid = _depot()
    start = np.array([1.5, 1.5])
    tight = lambda b, x, y, r: len(walls.boxes_within(b, x, y, r))  # noqa: E731 - no headroom: both pools must grow
    monkeypatch.setattr(scene_mod, "initial_slots", tight)
    monkeypatch.setattr(ray_walls, "initial_slots", tight)
    apart = Plant(build_scene(grid, start, 0.3, rays_apart=True))
    whole = Plant(build_scene(grid, start, 0.3, pool=False))
    assert apart.rays is not None and Plant(build_scene(grid, start, 0.3)).rays is None and whole.pool is None
    n_touch, n_rays = len(apart.scene.pool_slots), len(apart.rays.slots)
    rng = np.random.default_rng(5)
    steps = 3000
    torques = np.repeat(rng.uniform(-0.06, 0.12, (steps // 100, 2)), 100, axis=0)
    # carried beside cluttered walls (30 and 27 boxes within the body's reach there)
    carry_at = {1000: (15.16, 4.37, 1.0), 2000: (12.9, 12.56, -2.0)}
    qa, ha = _drive(apart, torques, carry_at, steps, hear=_cone)
    qb, hb = _drive(whole, torques, carry_at, steps, hear=_cone)
    assert np.array_equal(qa, qb)
    assert np.array_equal(ha, hb)
    assert len(apart.scene.pool_slots) > n_touch and len(apart.rays.slots) > n_rays  # both grew
    r = hb[:, :8]
    assert (r > walls.TOUCH_M).sum() > 500 and ((r > 0) & (r <= walls.TOUCH_M)).sum() > 50  # far walls and near ones heard
    assert (hb[:, 8:] > 0).sum() > 500  # incidences off the walls
    assert 5 * len(apart.scene.pool_slots) < len(apart.rays.slots)  # the physics holds a fraction of the boxes in reach


def test_a_scene_with_the_rays_apart_is_refused_to_a_run_that_reads_the_rangefinders():
    """Ideal sensors read MuJoCo's rangefinders, which see only the physics' walls: a
    scene built for the cone, handed to such a run, would hear nothing past 0.75 m."""
    from gaplan_mj.planner.problem import build_problem
    from gaplan_mj.sim import simulate, world_scene

    scn = load_scenario(SCENARIOS / "depot_30m.yaml")
    pb = build_problem(scn)
    scene = world_scene(scn, pb.grid, pb.start_xy_m, 0.0)
    assert scene.rays_apart
    ideal = load_scenario(SCENARIOS / "depot_30m.yaml", ["robot.sensors.ideal=true"])
    assert not world_scene(ideal, pb.grid, pb.start_xy_m, 0.0).rays_apart
    path = np.array([pb.start_xy_m, pb.start_xy_m + [0.5, 0.0]])
    with pytest.raises(ValueError, match="rays_apart"):
        simulate(ideal, pb.cspace, path, path[-1], scene=scene)
