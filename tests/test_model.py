"""The AmigoBot model and compiled scenes, menagerie style: every scene steps a second
under noisy controls with no MuJoCo warning."""

import mujoco
import numpy as np
import pytest

from conftest import SCENARIOS
from gaplan_mj.config import load_scenario, parse_scenario
from gaplan_mj.planner.problem import load_grid
from gaplan_mj.sim.scene import WALL_BITS, build_scene, merge_rectangles, robot_model_path

SCENES = {
    "lab": {"file": "maps/lab.yaml"},
    "linorobot_lab": {"file": "maps/ros_linorobot_lab/lab.yaml"},
    "nav2_depot": {"file": "maps/ros_nav2_depot/depot.yaml"},
    "tb3_world": {"file": "maps/ros_tb3_world/map.yaml"},
    "dao_arena": {"file": "maps/movingai_dao_arena/arena.map", "resolution": 0.5},
    "room-32-32-4": {"file": "maps/movingai_mapf_room-32-32-4/room-32-32-4.map", "resolution": 0.5},
}


def test_robot_model_compiles_with_its_numbers():
    m = mujoco.MjModel.from_xml_path(str(robot_model_path()))
    assert m.body_subtreemass[m.body("base").id] == pytest.approx(3.6)
    assert m.nu == 2 and m.actuator("left_wheel_motor").ctrlrange.tolist() == [-0.3, 0.3]
    assert abs(m.body("left_wheel").pos[1] - m.body("right_wheel").pos[1]) == pytest.approx(2 / 0.011 / 1000, abs=1e-4)
    assert m.geom("left_wheel_collision").size[0] == pytest.approx(0.05)
    names = [m.sensor(i).name for i in range(m.nsensor)]
    assert {"left_wheel_encoder", "right_wheel_encoder", "imu_gyro", "base_pos", "base_quat"} <= set(names)
    assert sum(n.startswith("sonar_") for n in names) == 8
    assert all(m.sensor(f"sonar_{i}").cutoff[0] == 5.0 for i in range(8))


def test_sonar_headings_match_aria():
    from gaplan_mj.sim import sonar_poses

    m = mujoco.MjModel.from_xml_path(str(robot_model_path()))
    p = sonar_poses(m)
    aria = np.array([(70, 100, 90), (125, 75, 41), (144, 30, 15), (144, -30, -15), (120, -75, -41), (70, -100, -90), (-146, -58, -145), (-146, 58, 145)], float)
    np.testing.assert_allclose(p[:, :2] * 1000, aria[:, :2], atol=1e-6)
    np.testing.assert_allclose(np.degrees(p[:, 2]), aria[:, 2], atol=1e-3)


def test_merge_rectangles_covers_exactly():
    rng = np.random.default_rng(0)
    b = rng.random((60, 70)) < 0.3
    b[10:30, 5:50] = True
    r = merge_rectangles(b)
    cover = np.zeros(b.shape, int)
    for x0, y0, x1, y1 in r:
        cover[y0:y1, x0:x1] += 1
    np.testing.assert_array_equal(cover, b.astype(int))  # every blocked cell once, nothing else


@pytest.mark.parametrize("name", sorted(SCENES))
def test_scene_steps_a_second_without_warnings(name):
    scn = parse_scenario({"map": SCENES[name], "start": [0, 0], "goal": [0, 0], "units": "metres"}, source=name, base_dir=SCENARIOS)
    grid = load_grid(scn)
    from gaplan_mj.grid.cspace import CSpace

    cs = CSpace(grid, 0.21)
    ys, xs = np.nonzero(cs.free_cells)
    start = grid.cell_to_world(np.array([xs[len(xs) // 2], ys[len(ys) // 2]]))
    sc = build_scene(grid, start, 0.7)
    if name == "lab":
        assert len(sc.walls_xyxy_m) * 10 <= sc.n_blocked_cells
    m = sc.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    for _ in range(int(1.0 / m.opt.timestep)):
        d.ctrl[:] = rng.uniform(-0.1, 0.1, m.nu)
        mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning), [mujoco.mjtWarning(i).name for i, w in enumerate(d.warning) if w.number]
    assert np.isfinite(d.qpos).all() and 0.03 < d.qpos[2] < 0.07  # still upright on its wheels


def test_export_opens_as_mjcf(tmp_path):
    scn = parse_scenario({"map": "maps/lab.yaml", "start": [0, 0], "goal": [0, 0], "units": "metres"}, source="x", base_dir=SCENARIOS)
    sc = build_scene(load_grid(scn), np.array([2.51, 5.01]), 0.0)
    path = tmp_path / "scene.xml"
    path.write_text(sc.to_xml())
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.ngeom == sc.model.ngeom and m.geom("wall_0").id >= 0


def test_unmapped_obstacles_are_walls_the_localisation_does_not_know():
    grid = load_grid(load_scenario(SCENARIOS / "s2.yaml"))
    plain = build_scene(grid, np.array([2.5, 5.0]), 0.0)
    sc = build_scene(grid, np.array([2.5, 5.0]), 0.0, obstacles_xyxy_m=[[5.1, 8.6, 5.5, 9.0]])
    assert np.array_equal(sc.walls_xyxy_m, plain.walls_xyxy_m)  # the map's walls only
    g = sc.model.geom("unmapped_0")
    assert sc.model.geom_bodyid[g.id] == 0 and sc.model.geom_contype[g.id] == WALL_BITS  # touching it is a collision
    assert sc.model.geom_pos[g.id][:2].tolist() == pytest.approx([5.3, 8.8])
    assert sc.model.geom_size[g.id][:2].tolist() == pytest.approx([0.2, 0.2])


def test_collision_bits_pair_the_body_with_walls_and_floor_and_the_wheels_with_the_floor_only():
    """MuJoCo's own filter (contype & conaffinity either way) on the compiled scene."""
    grid = load_grid(load_scenario(SCENARIOS / "s1.yaml"))
    m = build_scene(grid, np.array([2.5, 5.0]), 0.0).model

    def meet(a, b):
        ga, gb = m.geom(a).id, m.geom(b).id
        return bool((m.geom_contype[ga] & m.geom_conaffinity[gb]) or (m.geom_contype[gb] & m.geom_conaffinity[ga]))

    assert meet("body_collision", "wall_0") and meet("body_collision", "floor")
    for g in ("left_wheel_collision", "right_wheel_collision", "rear_caster", "front_skid"):
        assert meet(g, "floor") and not meet(g, "wall_0"), g
    walls = [g for g in range(m.ngeom) if m.geom(g).name.startswith("wall_")]
    assert set(m.geom_bodyid[walls].tolist()) == {0}  # static, in the world body's tree
