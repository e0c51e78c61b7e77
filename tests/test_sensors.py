"""The sensor model's timing and errors (`gaplan_mj.sim.sensors`), against hand-counted
firing orders and the error model's own statistics."""

import math

import numpy as np
import pytest

from conftest import SCENARIOS
from gaplan_mj.config import load_scenario
from gaplan_mj.config_world import SensorsConfig
from gaplan_mj.exceptions import ConfigError
from gaplan_mj.sim.sensors import SONAR_PERIOD_S, SonarModel

MOUNTS = np.array([[0.07, 0.10, math.pi / 2], [0.125, 0.075, 0.72], [0.144, 0.03, 0.26], [0.144, -0.03, -0.26],
                   [0.12, -0.075, -0.72], [0.07, -0.10, -math.pi / 2], [-0.146, -0.058, -2.53], [-0.146, 0.058, 2.53]])
QUIET = dict(sonar_noise_m=0.0, sonar_noise_per_m=0.0, sonar_dropout=0.0, specular_from_deg=90.0, specular_full_deg=90.0)


def fired_order(cfg: SensorsConfig, n_ticks: int, tick_s: float) -> list[list[int]]:
    """Which transducers report at each of ``n_ticks`` ticks ``tick_s`` apart."""
    model = SonarModel(cfg, MOUNTS, np.zeros((0, 4)), 5.0, np.random.default_rng(0))
    raw = np.arange(1, 9) * 0.5  # every transducer "sees" something, at a range of its own
    out = []
    for k in range(n_ticks):
        r = model.read(k * tick_s, raw, (0.0, 0.0, 0.0))
        out.append(np.flatnonzero(np.isfinite(r)).tolist())
        np.testing.assert_allclose(r[np.isfinite(r)], raw[np.isfinite(r)])  # quiet: exact
    return out


def test_default_fires_one_at_a_time_in_order():
    # ARCOS's legacy cycle: transducer k at k * 40 ms, each again 320 ms later
    got = fired_order(SensorsConfig(**QUIET), 16, SONAR_PERIOD_S)
    assert got == [[k % 8] for k in range(16)]


def test_ticks_between_firings_report_nothing_new():
    # a 20 ms sensor tick sees a firing every other tick
    got = fired_order(SensorsConfig(**QUIET), 8, SONAR_PERIOD_S / 2)
    assert got == [[0], [], [1], [], [2], [], [3], []]


def test_polling_sequence_repeats_and_leaves_out():
    # ARCOS's POLLING: the front pair twice per cycle; 0 and 5-7 never fire
    got = fired_order(SensorsConfig(polling=[2, 3, 1, 2, 3, 4], **QUIET), 9, SONAR_PERIOD_S)
    assert got == [[2], [3], [1], [2], [3], [4], [2], [3], [1]]


def test_ideal_fires_all_every_tick():
    got = fired_order(SensorsConfig(ideal=True, polling=[2]), 3, 0.02)
    assert got == [list(range(8))] * 3


@pytest.mark.parametrize("bad", ["[8]", "[]", "[" + ",".join(["1"] * 17) + "]", "[-1, 2]"])
def test_bad_polling_is_refused(bad):
    with pytest.raises(ConfigError, match="polling"):
        load_scenario(SCENARIOS / "s1.yaml", [f"robot.sensors.polling={bad}"])


def test_range_noise_is_as_configured():
    # sigma = 5 mm + 1 % of range: at 2 m, 25 mm (within 5 % over 4,000 draws)
    cfg = SensorsConfig(sonar_noise_m=0.005, sonar_noise_per_m=0.01, sonar_dropout=0.0, specular_from_deg=90.0, specular_full_deg=90.0)
    model = SonarModel(cfg, MOUNTS, np.zeros((0, 4)), 5.0, np.random.default_rng(1))
    raw = np.full(8, 2.0)
    r = np.concatenate([model.read(k * SONAR_PERIOD_S, raw, (0.0, 0.0, 0.0)) for k in range(4000)])
    r = r[np.isfinite(r)]
    assert len(r) == 4000
    assert abs(r.mean() - 2.0) < 0.002
    assert abs(r.std() - 0.025) < 0.05 * 0.025


# ---------------------------------------------------------------- the beam


def _room(obstacles=()):
    """A 6 x 4 m room (walls' inner faces at x = 0.1, 5.9 and y = 0.1, 3.9), the robot at
    (2, 2) facing -0.1 rad, settled by MuJoCo's forward pass (no step)."""
    from gaplan_mj.grid.loaders import parse_inline_grid
    from gaplan_mj.sim.plant import Plant
    from gaplan_mj.sim.scene import build_scene

    grid = parse_inline_grid(["#" * 60] + ["#" + "." * 58 + "#"] * 38 + ["#" * 60], 0.1, where="test")
    return Plant(build_scene(grid, np.array([2.0, 2.0]), -0.1, obstacles_xyxy_m=obstacles))


def test_cone_offsets_by_hand():
    from gaplan_mj.nav.raycast import cone_offsets

    np.testing.assert_allclose(np.degrees(cone_offsets(math.radians(15.0))), [-15, -10, -5, 0, 5, 10, 15], atol=1e-12)
    np.testing.assert_allclose(np.degrees(cone_offsets(math.radians(12.0))), [-12, -8, -4, 0, 4, 8, 12], atol=1e-12)
    assert cone_offsets(0.0).tolist() == [0.0]


def test_a_sonar_hears_the_wall_square_to_it_across_its_cone():
    """Sonar 2 (15 deg front-left) of a robot facing -0.1 rad looks 9.3 deg off the
    front wall's normal: of its rays at -15..15 deg, the one at -10 deg (0.73 deg off
    the normal) reads the wall first, (5.9 - x_mount) / cos(0.73 deg), where the axis
    reads (5.9 - x_mount) / cos(9.3 deg), 1.3 % more. MuJoCo's rays and the filter's
    prediction from the map's rectangles give that value, and so does the sensor model
    with its errors off."""
    from gaplan_mj.nav.localisation import SonarEKF
    from gaplan_mj.nav.raycast import cone_offsets

    plant = _room()
    cone = cone_offsets(math.radians(15.0))
    x, y, th = plant.true_pose()
    mx, my, ma = plant.sonar_mounts[2]
    ox = x + math.cos(th) * mx - math.sin(th) * my
    want = (5.9 - ox) / math.cos(th + ma - math.radians(10.0))
    assert abs(th + ma - math.radians(10.0)) < math.radians(1.0)
    r, inc = plant.sonar_cone(np.array([2]), cone)
    assert r[0] == pytest.approx(want, abs=1e-6)
    assert inc[0] == pytest.approx(abs(th + ma - math.radians(10.0)), abs=1e-6)
    axis, _ = plant.sonar_cone(np.array([2]), np.zeros(1))
    assert axis[0] == pytest.approx((5.9 - ox) / math.cos(th + ma), abs=1e-6) and axis[0] > 1.01 * want
    ekf = SonarEKF((x, y, th), plant.sonar_mounts, plant.scene.walls_xyxy_m, 0.28, cone_rad=cone)
    r_ekf, face, H = ekf.expected()[:3]
    assert r_ekf[2] == pytest.approx(want, abs=1e-9) and face[2] == 0
    assert H[2, 0] == pytest.approx(-1.0 / math.cos(th + ma - math.radians(10.0)))
    # every sonar: the filter's model of the beam is what MuJoCo's rays hear
    got, _ = plant.sonar_cone(np.arange(8), cone)
    np.testing.assert_allclose(np.where(got > 0, got, np.inf), r_ekf, atol=1e-6)
    model = SonarModel(SensorsConfig(sonar_cone_deg=30.0, **QUIET), plant.sonar_mounts, plant.scene.boxes_xyxy_m, 5.0, np.random.default_rng(0))
    heard = model.read(0.0, plant.sonar(), (x, y, th), lambda idx: plant.sonar_cone(idx, model.cone))
    assert heard[0] == pytest.approx(got[0]) and np.isnan(heard[1:]).all()  # transducer 0 fires first


def test_a_small_box_between_the_front_sonars_axes_is_heard():
    """A 12 cm box 0.7 m straight ahead lies between the two front sonars' axes (15 deg
    either side): MobileSim's one ray per sonar passes beside it, the cone hears it."""
    plant = _room(obstacles=[(2.84, 1.87, 2.96, 1.99)])
    x, y, th = plant.true_pose()
    from gaplan_mj.nav.raycast import cone_offsets

    axis, _ = plant.sonar_cone(np.array([2, 3]), np.zeros(1))
    cone, _ = plant.sonar_cone(np.array([2, 3]), cone_offsets(math.radians(15.0)))
    assert (axis > 3.0).all()  # the far wall
    assert (cone < 0.8).all()


def test_a_specular_miss_follows_the_incidence_the_cone_gives():
    cfg = SensorsConfig(sonar_noise_m=0.0, sonar_noise_per_m=0.0, sonar_dropout=0.0, specular_from_deg=10.0, specular_full_deg=20.0,
                        sonar_cone_deg=30.0)
    model = SonarModel(cfg, MOUNTS, np.zeros((0, 4)), 5.0, np.random.default_rng(0))
    for k, (inc_deg, want) in enumerate(((5.0, 1.5), (25.0, -1.0))):
        r = model.read(k * SONAR_PERIOD_S, np.full(8, 9.0), (0.0, 0.0, 0.0), lambda idx: (np.full(len(idx), 1.5), np.full(len(idx), math.radians(inc_deg))))
        assert r[k] == want and np.isnan(np.delete(r, k)).all()


def test_cone_plane_ranges_agree_with_casting_the_turned_cone():
    """On a face x = 3 m long enough to be the whole wall, what each cone turned by
    -+0.05 rad reads (cast ray by ray) is `cone_plane_ranges`'s, from the main cone's
    hit alone; one ray is `face_plane_ranges`."""
    from gaplan_mj.nav.raycast import cast_rays, cone_cast, cone_offsets, cone_plane_ranges, face_plane_ranges

    wall = np.array([[3.0, -100.0, 4.0, 100.0]])
    rng = np.random.default_rng(3)
    phi = rng.uniform(-1.1, 1.1, 40)
    o = rng.uniform(-0.5, 0.5, (40, 2))
    cone = cone_offsets(math.radians(15.0))
    cast = lambda oo, aa: cast_rays(oo, aa, wall, 100.0)  # noqa: E731
    r, face, hit = cone_cast(cast, o, phi, cone)
    assert (face == 0).all()
    across = np.cos(hit)
    got = cone_plane_ranges(r, across, face == 0, phi, cone, 0.05)
    for j, turn in enumerate((-0.05, 0.05)):
        np.testing.assert_allclose(got[j], cone_cast(cast, o, phi + turn, cone)[0], rtol=1e-12)
    one = cone_plane_ranges(r, across, face == 0, hit, np.zeros(1), 0.05)
    np.testing.assert_array_equal(one, face_plane_ranges(r, across, np.cos(hit), np.sin(hit), face == 0, 0.05))


def test_with_the_cone_heard_a_small_box_on_the_path_is_not_driven_into():
    """A 12 cm box the map does not hold, on the straight path of a 6 x 3 m room: one
    ray per sonar (the default, MobileSim's) passes beside it and the robot drives into
    it; with the 30 deg cone heard across, the guard stops the robot short of it and a
    replan goes round."""
    from gaplan_mj.config import parse_scenario
    from gaplan_mj.run import plan_and_drive

    grid = ["#" * 60] + ["#" + "." * 58 + "#"] * 28 + ["#" * 60]
    got = {}
    for cone in (0.0, 30.0):
        scn = parse_scenario({"map": {"grid": grid, "resolution": 0.1}, "units": "metres", "start": [1.0, 1.5], "goal": [5.0, 1.5],
                              "world": {"obstacles": [[3.0, 1.44, 3.12, 1.56]]},
                              "robot": {"sensors": {"sonar_cone_deg": cone, "seed": 0}}, "sim": {"max_time": 60}})
        got[cone] = plan_and_drive(scn)[2]
    assert got[0.0].collisions >= 1
    assert got[30.0].collisions == 0 and got[30.0].reached and got[30.0].replans


def _fixed_pair_run(map_name: str, pair):
    """A fixed pair of the shared maps (``"longest"`` or its index), planned and driven
    as the CLI does (the scenario's own sensor stream): ``(scenario, result)``."""
    import yaml

    from gaplan_mj.benchmark import fixed_pair
    from gaplan_mj.config import parse_scenario
    from gaplan_mj.run import plan_and_drive

    spec = yaml.safe_load((SCENARIOS / "benchmark_pairs.yaml").read_text())
    scn = parse_scenario(fixed_pair(spec, map_name, pair), base_dir=SCENARIOS)
    return scn, plan_and_drive(scn)[2]


def _assert_clean_reach(scn, r, max_pose_error_m: float = 0.06) -> None:
    assert r.status == "reached" and r.collisions == 0 and not r.replans
    assert r.final_distance_m <= scn.sim.goal_tolerance and r.max_pose_error_m < max_pose_error_m


def test_linorobot_lab_pair_0_is_reached_with_the_iterated_update():
    """linorobot_lab's first fixed pair, driven as the CLI drives it: reached untouched,
    no replan, the pose within 15 cm all the way. Before the iterated update (`Correction.
    _iterated`) it ran out of replans 0.4-0.54 m off: at 1.84 s one reading turned the
    heading 0.034 rad the wrong way, and every later reading of the wall 3.5 m out at
    15 degrees that would have turned it back failed the linear update's recheck. On
    the path of the exact threshold tests (1 cm shorter, 4 mm off the corners) the
    heading still goes 4.5 degrees wrong between 3 and 5 s and the pose 10.7 cm off
    at 5.4 s before the sweeps turn it back by 6 s (under 6 cm on the path before)."""
    scn, r = _fixed_pair_run("linorobot_lab", 0)
    _assert_clean_reach(scn, r, max_pose_error_m=0.15)


# strict: when a change mends them, this fails, and the README's "known failures" and
# this mark go together
@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known failures (README, 'On the shared maps'): the sonar "
                   "filter's estimate drifts beyond the path's 2 cm from the walls")
@pytest.mark.parametrize("map_name, pair", [("dao_arena", "longest")])
def test_the_shared_maps_known_failures_with_the_scenarios_own_stream(map_name, pair):
    """Fixed pairs of the shared maps, driven as the CLI drives them (the scenario's own
    sensor stream), reach the goal untouched with under 6 cm of pose error. Today one
    does not: on the dao arena's longest (16.4 m) the estimate walks 22 cm sideways along
    a staircase wall and the body touches it (22.1 s)."""
    _assert_clean_reach(*_fixed_pair_run(map_name, pair))


def test_the_depots_longest_pair_is_reached_on_the_path_4_mm_off_its_corners():
    """The depot's longest fixed pair (19.2 m) stopped 7.6 cm from the goal, believing it
    there, on the path 12 mm off the corners that the lattice's readings left; with the
    threshold tests exact on the SLAM maps it is reached untouched, 2.3 cm off at worst."""
    _assert_clean_reach(*_fixed_pair_run("nav2_depot", "longest"))
