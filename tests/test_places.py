"""ARIA cairns and Nav2 keepout masks: forbidden lines and areas, named places, the
simulator's boxes, goals with a heading, and missions through several goals.

Every map here is written by the test: a 6 m x 4 m room split by a wall at x = 3 m
with two doors, the lower one (y 0.3..1.3 m) on the straight line from the start
(1, 0.8) to the goal (5, 0.8), the upper one at y 2.7..3.7 m.
"""

import json
import math
import re

import numpy as np
import pytest

from gaplan_mj.cli import main
from gaplan_mj.config import parse_scenario
from gaplan_mj.exceptions import ConfigError, MapError
from gaplan_mj.grid.features import MapFeatures, rectangle_corners
from gaplan_mj.grid.loaders import load_map_file
from gaplan_mj.grid.maps import OCCUPIED, OccupancyGrid
from gaplan_mj.grid.zones import keepout_cells
from gaplan_mj.planner.problem import build_problem
from gaplan_mj.planner.search import plan
from gaplan_mj.planner.tangent import shortest_path
from gaplan_mj.grid.cspace import THRESHOLD_TOLERANCE_M
from gaplan_mj.run import plan_and_drive

WALLS = ["0 0 6000 0", "6000 0 6000 4000", "6000 4000 0 4000", "0 4000 0 0",
         "3000 0 3000 300", "3000 1300 3000 2700", "3000 3700 3000 4000"]
#: Any path from the start to the goal that keeps out of the lower door must cross
#: x = 3 m at y >= 2.7 + 0.21 (the upper jamb and the robot's 0.18 + 0.03 m): at
#: least this long, by the triangle inequality.
DETOUR_LOWER_BOUND_M = 2 * math.hypot(2.0, 2.7 + 0.21 - 0.8)


def aria_map(path, cairns=(), header="2D-Map", lines_last=False):
    """Write the room as an ARIA map with extra ``Cairn:`` lines (mm, degrees)."""
    lines = "LINES\n" + "\n".join(WALLS) + "\n"
    data = "DATA\n100 100\n"
    body = (data + lines) if lines_last else (lines + data)
    text = f"{header}\nMinPos: 0 0\nMaxPos: 6000 4000\n" + "".join(f"Cairn: {c}\n" for c in cairns) + body
    path.write_text(text)
    return path


def scenario(tmp_path, cairns=(), **keys):
    aria_map(tmp_path / "room.map", cairns)
    raw = {"map": {"file": "room.map", "resolution": 0.05}, "units": "metres", "start": [1.0, 0.8], "goal": [5.0, 0.8]}
    for k, v in keys.items():
        if isinstance(v, dict) and isinstance(raw.get(k), dict):
            raw[k] = {**raw[k], **v}
        else:
            raw[k] = v
    return parse_scenario(raw, source=str(tmp_path / "s.yaml"), base_dir=tmp_path)


def crosses(path_xy: np.ndarray, a, b) -> bool:
    """Whether the polyline ``(K, 2)`` crosses the segment ``a-b``."""
    p, q = path_xy[:-1], path_xy[1:]
    a, b = np.asarray(a, float), np.asarray(b, float)

    def side(u, v, w):
        return np.sign((v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0]))

    return bool(np.any((side(p, q, a) != side(p, q, b)) & (side(a, b, p) != side(a, b, q))))


# ------------------------------------------------------------------ parsing


def test_every_cairn_kind_parsed(tmp_path):
    cairns = [
        'ForbiddenLine 3000 300 0 "" ICON "" 3000 300 3000 1300',
        'ForbiddenArea 4500 3000 90 "a note" ICON "pen" 4000 2800 5000 3200',
        'Goal 5000 800 45 "" ICON "east end"',
        'GoalWithHeading 5000 3200 90 "" ICON "north"',
        'Dock 1000 800 180 "" ICON "charger"',
        'RobotHome 1500 3000 0 "" ICON "home base"',
        'Sim.BoxObstacle 0 0 0 "" ICON "" 1500 2500 1900 2900',
        'SlowSector 0 0 0 "" ICON "slow" 100 100 400 400',
        'Special 2000 2000 0 "" ICON "custom goal"',
    ]
    p = aria_map(tmp_path / "r.map", cairns, header="2D-Map-Ex4", lines_last=True)
    text = p.read_text().replace("Cairn: ForbiddenLine", 'MapInfo: GoalType Name=Special "Label=Special"\nCairn: ForbiddenLine')
    p.write_text(text)
    g = load_map_file(p, resolution=0.05)
    f = g.features
    np.testing.assert_allclose(f.forbidden_lines_m, [[[3.0, 0.3], [3.0, 1.3]]])
    # rotated 90 deg about (4.5, 3.0): the 1.0 x 0.4 m rectangle stands up, 0.4 x 1.0 m
    area = f.forbidden_areas_m[0]
    np.testing.assert_allclose(area.min(0), [4.3, 2.5], atol=1e-12)
    np.testing.assert_allclose(area.max(0), [4.7, 3.5], atol=1e-12)
    by = {pl.name: pl for pl in f.places}
    assert set(by) == {"east end", "north", "charger", "home base", "custom goal"}
    assert by["east end"].heading_rad is None  # a Goal's th is ignored, as ARIA does
    assert by["north"].heading_rad == pytest.approx(math.pi / 2)
    assert by["charger"].heading_rad == pytest.approx(math.pi)  # a dock has its heading
    assert by["custom goal"].kind == "Special" and by["custom goal"].xy_m == pytest.approx((2.0, 2.0))
    assert f.home().name == "home base"  # RobotHome before any dock
    np.testing.assert_allclose(f.sim_boxes_xyxy_m(), [[1.5, 2.5, 1.9, 2.9]])
    assert f.ignored == {"SlowSector": 1}
    assert g.meta["forbidden_lines"] == 1 and g.meta["sim_boxes"] == 1
    # the walls are the walls whatever order the sections come in
    np.testing.assert_array_equal(g.solid, load_map_file(aria_map(tmp_path / "s.map"), resolution=0.05).solid)


def test_rotated_box_staircase_within_a_step():
    poly = rectangle_corners((-0.3, -0.1), (0.3, 0.1), (0.0, 0.0), math.radians(30.0))
    f = MapFeatures(sim_boxes_m=poly[None])
    boxes = f.sim_boxes_xyxy_m(step_m=0.01)
    # every cell centre of the cover lies in the rotated box; the covered area is its 0.12 m^2 within a cell's rim
    area = float(np.sum((boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])))
    perimeter = 2 * (0.6 + 0.2)
    assert abs(area - 0.12) <= perimeter * 0.01


@pytest.mark.parametrize("cairn, match", [
    ('Goal 1000 800', "line 4: Cairn has 3 fields; expected at least 7"),
    ('Goal 1000 x 0 "" ICON "a"', "line 4: Cairn Goal: pose or from/to"),
    ('Goal 1000 800 0 "" ICON "unclosed', "line 4: Cairn .* does not parse"),
    ('ForbiddenLine 0 0 0 "" ICON ""', "line 4: Cairn ForbiddenLine needs its from/to corners"),
    ('ForbiddenArea 0 0 0 "" ICON "" 100 100 100 900', "line 4: Cairn ForbiddenArea: rectangle .* has no area"),
])
def test_malformed_cairn_names_its_line(tmp_path, cairn, match):
    p = aria_map(tmp_path / "bad.map", [cairn])
    with pytest.raises(MapError, match=match):
        load_map_file(p, resolution=0.05)


def test_resolution_from_the_map_when_not_given(tmp_path):
    p = aria_map(tmp_path / "r.map")
    p.write_text(p.read_text().replace("MinPos: 0 0", "Resolution: 100\nMinPos: 0 0"))
    g = load_map_file(p, resolution=None)
    assert g.resolution_m == pytest.approx(0.1) and (g.width, g.height) == (63, 43)
    with pytest.raises(MapError, match="has no 'Resolution:' line, so set map.resolution"):
        load_map_file(aria_map(tmp_path / "s.map"), resolution=None)


def test_duplicate_place_names_refused(tmp_path):
    p = aria_map(tmp_path / "d.map", ['Goal 1000 800 0 "" ICON "a"', 'Goal 2000 800 0 "" ICON "a"'])
    with pytest.raises(MapError, match=r"place name 'a' is given to more than one cairn \(lines \[4, 5\]\)"):
        load_map_file(p, resolution=0.05)


# ------------------------------------------------------------------ forbidden zones


def exact_m(pb) -> float:
    """The exact shortest length of the disc (tangent graph) with the planner's tolerance."""
    return shortest_path(pb.cspace, pb.start_xy_m, pb.goal_xy_m, radius_m=pb.radius_m - THRESHOLD_TOLERANCE_M).length_m


def _plan(scn):
    pb = build_problem(scn)
    return pb, plan(pb, scn.planner, np.random.default_rng(scn.planner.seed), keep_population=False)


def test_forbidden_line_is_gone_round(tmp_path):
    line = 'ForbiddenLine 3000 300 0 "" ICON "" 3000 300 3000 1300'
    pb, pr = _plan(scenario(tmp_path, [line]))
    assert pr.feasible
    assert pr.length_m >= DETOUR_LOWER_BOUND_M  # a true bound: round by the upper door
    ref = exact_m(pb)
    assert DETOUR_LOWER_BOUND_M <= ref <= pr.length_m <= 1.01 * ref  # the exact forbidden-aware length: met within 1 %
    assert pr.length_m <= 1.05 * DETOUR_LOWER_BOUND_M + 0.3  # and not a wander
    assert not crosses(pr.path_xy_m, (3.0, 0.3), (3.0, 1.3))
    # nothing physical is there: the scene's walls are the map's alone, none in the door
    from gaplan_mj.sim import world_scene

    assert pb.grid.forbidden.sum() > 0
    walls = world_scene(pb.scenario, pb.grid, pb.start_xy_m, 0.0).walls_xyxy_m
    in_door = (walls[:, 0] < 3.05) & (walls[:, 2] > 2.95) & (walls[:, 1] < 1.15) & (walls[:, 3] > 0.45)
    assert not in_door.any()
    assert len(walls) == len(world_scene(pb.scenario, load_map_file(tmp_path / "room.map", resolution=0.05), pb.start_xy_m, 0.0).walls_xyxy_m)
    _, free = _plan(scenario(tmp_path, [line], map={"forbidden": False}))
    assert free.length_m < 4.3 and crosses(free.path_xy_m, (3.0, 0.3), (3.0, 1.3))


def test_rotated_forbidden_area_about_its_pose(tmp_path):
    # a 1.0 x 0.4 m area centred on its pose, turned upright over the lower door
    area = 'ForbiddenArea 3000 800 90 "" ICON "" 2500 600 3500 1000'
    pb, pr = _plan(scenario(tmp_path, [area]))
    np.testing.assert_allclose(pb.grid.features.forbidden_areas_m[0].min(0), [2.8, 0.3], atol=1e-12)
    assert pr.feasible and DETOUR_LOWER_BOUND_M <= exact_m(pb) <= pr.length_m <= 1.01 * exact_m(pb)
    assert not crosses(pr.path_xy_m, (3.0, 0.3), (3.0, 1.3))


def write_keepout(tmp_path, origin=(-0.5, -0.5), res=0.1, box=(2.8, 0.3, 3.2, 1.3)):
    """A Nav2 keepout mask (map_server YAML + PGM): occupied (black) over ``box`` [m]."""
    w, h = 80, 60
    img = np.full((h, w), 254, np.uint8)
    x0, y0 = int(round((box[0] - origin[0]) / res)), int(round((box[1] - origin[1]) / res))
    x1, y1 = int(round((box[2] - origin[0]) / res)), int(round((box[3] - origin[1]) / res))
    img[h - y1:h - y0, x0:x1] = 0  # image row 0 is the top
    (tmp_path / "keepout.pgm").write_bytes(f"P5\n{w} {h}\n255\n".encode() + img.tobytes())
    (tmp_path / "keepout.yaml").write_text(f"image: keepout.pgm\nresolution: {res}\norigin: [{origin[0]}, {origin[1]}, 0.0]\n"
                                           "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n")


def test_keepout_mask_is_gone_round(tmp_path):
    write_keepout(tmp_path)
    pb, pr = _plan(scenario(tmp_path, map={"keepout": "keepout.yaml"}))
    assert pr.feasible and DETOUR_LOWER_BOUND_M <= exact_m(pb) <= pr.length_m <= 1.01 * exact_m(pb)
    assert not crosses(pr.path_xy_m, (3.0, 0.3), (3.0, 1.3))
    # the mask's 0.1 m cells land on the map's 0.05 m cells: 0.4 x 1.0 m at least
    assert pb.grid.forbidden.sum() * 0.05 ** 2 >= 0.4 * 1.0 - 1e-9


def test_keepout_cells_by_hand():
    occ = np.zeros((3, 4), np.int8)
    occ[1, 2] = OCCUPIED
    occ[0, 0] = 50  # graded: restricts nothing (Nav2 marks only 100 as keepout)
    mask = OccupancyGrid(occ, 0.2, (1.0, 1.0))
    # on its own grid it gives back exactly its cells
    np.testing.assert_array_equal(keepout_cells(mask, mask), occ == OCCUPIED)
    # the keepout square [1.4, 1.6] x [1.2, 1.4] on a 0.1 m grid from (1.05, 1.0): cells
    # x 3..5 (a partial overlap counts), y 2..3 (edges shared with y = 1.2, 1.4 do not)
    fine = OccupancyGrid(np.zeros((8, 10), np.int8), 0.1, (1.05, 1.0))
    got = np.argwhere(keepout_cells(fine, mask))
    assert sorted(map(tuple, got)) == [(y, x) for y in (2, 3) for x in (3, 4, 5)]


def test_only_a_forbidden_route_is_no_path(tmp_path):
    cairns = ['ForbiddenLine 3000 300 0 "" ICON "" 3000 300 3000 1300', 'ForbiddenLine 3000 2700 0 "" ICON "" 3000 2700 3000 3700']
    _, pr = _plan(scenario(tmp_path, cairns))
    assert pr.status == "no_path"


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize("case, match", [
    ("unknown name", r"goal: no place named 'nroth' in the map \(did you mean 'north'\?\); its places: 'home', 'north', 'charger', 'in pen'"),
    ("goal in area", r"goal: 'in pen' is inside a forbidden zone"),
    ("start in area", r"start: \[4.5, 3.0\] \(metres\) is inside a forbidden zone"),
    ("goal by a line", r"goal: \[2.9, 0.8\] \(metres\) is within 0.210 m of a forbidden zone"),
    ("malformed cairn", r"line 4: Cairn has 2 fields"),
    ("keepout missing", r"map.keepout: 'nowhere.yaml' does not exist"),
    ("keepout broken", r"keepout.pgm' cannot be read"),
])
def test_bad_places_exit_2_nothing_written(tmp_path, capsys, case, match):
    cairns = ['ForbiddenLine 3000 300 0 "" ICON "" 3000 300 3000 1300', 'ForbiddenArea 4500 3000 0 "" ICON "pen" 4000 2800 5000 3200',
              'GoalWithHeading 5000 3500 90 "" ICON "north"', 'Dock 1000 800 0 "" ICON "charger"', 'Goal 4500 3000 0 "" ICON "in pen"']
    extra = {"unknown name": "goal: nroth\n", "goal in area": "goal: in pen\n", "start in area": "start: [4.5, 3.0]\ngoal: north\n",
             "goal by a line": "goal: [2.9, 0.8]\n", "malformed cairn": "goal: north\n",
             "keepout missing": "goal: north\nmap: {file: room.map, resolution: 0.05, keepout: nowhere.yaml}\n",
             "keepout broken": "goal: north\nmap: {file: room.map, resolution: 0.05, keepout: keepout.yaml}\n"}[case]
    if case == "malformed cairn":
        cairns = ["Goal 10"]
    if case == "keepout broken":
        write_keepout(tmp_path)
        (tmp_path / "keepout.pgm").write_bytes(b"P5\n80 60\n255\n\x00")
    aria_map(tmp_path / "room.map", cairns)
    keys = {"map": "map: {file: room.map, resolution: 0.05}\n", "units": "units: metres\n", "start": "start: [1.0, 0.8]\n", "goal": ""}
    for line in extra.splitlines(keepends=True):
        keys[line.split(":")[0]] = line
    (tmp_path / "s.yaml").write_text("".join(keys.values()))
    summ = tmp_path / "out.json"
    code = main([str(tmp_path / "s.yaml"), "--summary", str(summ), "--no-rrd", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "Traceback" not in err[0]
    assert re.search(match, err[0]), err[0]
    assert not summ.exists()


def test_names_are_world_metres_whatever_the_units(tmp_path):
    scn = scenario(tmp_path, ['Dock 1000 800 0 "" ICON "charger"', 'Goal 5000 800 0 "" ICON "east"'],
                   units="cells", start="charger", goal="east")
    pb = build_problem(scn)
    np.testing.assert_allclose(pb.start_xy_m, [1.0, 0.8])
    np.testing.assert_allclose(pb.goal_xy_m, [5.0, 0.8])
    assert pb.start_heading_rad == pytest.approx(0.0) and pb.targets[0].name == "east"
    with pytest.raises(ConfigError, match="no named places"):
        build_problem(scenario(tmp_path, [], goal="east"))


# ------------------------------------------------------------------ in MuJoCo


def test_sim_boxes_are_in_the_world_not_the_map(tmp_path):
    from gaplan_mj.sim import world_scene

    box = 'Sim.BoxObstacle 0 0 0 "" ICON "" 1500 2500 1900 2900'
    for on in (True, False):
        scn = scenario(tmp_path, [box], map={"sim_boxes": on})
        pb = build_problem(scn)
        assert not pb.grid.solid[int((2.7 - pb.grid.origin_xy_m[1]) / 0.05), int((1.7 - pb.grid.origin_xy_m[0]) / 0.05)]
        sc = world_scene(scn, pb.grid, pb.start_xy_m, 0.0)
        names = [sc.model.geom(i).name for i in range(sc.model.ngeom)]
        boxes = [n for n in names if n.startswith("unmapped_")]
        assert len(boxes) == (1 if on else 0)
        if on:
            g = sc.model.geom(boxes[0])
            np.testing.assert_allclose(g.pos[:2], [1.7, 2.7], atol=1e-9)
            np.testing.assert_allclose(g.size[:2], [0.2, 0.2], atol=1e-9)


def test_goal_with_heading_is_faced(tmp_path):
    scn = scenario(tmp_path, ['GoalWithHeading 5000 800 90 "" ICON "north"'], goal="north")
    _, pr, sim = plan_and_drive(scn)
    assert sim.status == "reached" and sim.collisions == 0
    assert abs(sim.final_heading_error_deg) <= 10.0 and sim.final_distance_m <= 0.05
    assert any(e.kind == "turning_to_heading" for e in sim.events)


def test_mission_in_one_run(tmp_path):
    # the upper door is forbidden: the leg back west goes by the lower one
    cairns = ['Dock 1000 800 0 "" ICON "charger"', 'Goal 5000 800 0 "" ICON "east"', 'Goal 5000 3200 0 "" ICON "north east"',
              'ForbiddenLine 3000 2700 0 "" ICON "" 3000 2700 3000 3700']
    aria_map(tmp_path / "room.map", cairns)
    (tmp_path / "m.yaml").write_text("map: {file: room.map, resolution: 0.05}\nstart: charger\n"
                                     "goals: [east, 'north east', [1.0, 3.2], home]\nunits: metres\n")
    summ, rrd = tmp_path / "m.json", tmp_path / "m.rrd"
    code = main([str(tmp_path / "m.yaml"), "--summary", str(summ), "--out", str(rrd), "--quiet"])
    d = json.loads(summ.read_text())
    assert code == 0 and d["status"] == "reached"
    assert [leg["goal"] for leg in d["legs"]] == ["east", "north east", [1.0, 3.2], "home"]
    assert [leg["status"] for leg in d["legs"]] == ["reached"] * 4
    t = 0.0
    for leg in d["legs"]:
        s = leg["sim"]
        assert leg["plan"]["feasible"] and s["final_distance_m"] <= 0.05 and s["collisions"] == 0
        assert s["start_time_s"] == pytest.approx(t, abs=1e-6)  # each leg starts where the last was reached
        t = s["reach_time_s"]
    assert d["sim"]["reach_time_s"] == pytest.approx(t)
    assert abs(d["legs"][-1]["sim"]["final_heading_error_deg"]) <= 10.0  # home is the dock: faced
    assert d["goal"]["name"] == "east" and [g.get("name") for g in d["goals"]] == ["east", "north east", None, "home"]
    assert d["map"]["forbidden_lines"] == 1 and d["map"]["places"] == ["home", "charger", "east", "north east"]
    # the recording holds the zone, the places, and each later leg from when it was planned
    from rerun.chunk import RrdReader

    paths = {line.split(" rows=")[0] for line in RrdReader(rrd).store().summary().splitlines()}
    assert {"/top/forbidden/cells", "/top/forbidden/outlines", "/world/forbidden", "/top/places", "/top/goals"} <= paths
    assert {"/top/legs/2", "/top/legs/3", "/top/legs/4"} <= paths


def test_mission_stops_at_an_unreachable_leg(tmp_path):
    # the third goal sits in a closet no door leads to
    walls = WALLS + ["4500 2000 5500 2000", "5500 2000 5500 2600", "5500 2600 4500 2600", "4500 2600 4500 2000"]
    text = ("2D-Map\nMinPos: 0 0\nMaxPos: 6000 4000\nCairn: Goal 5000 800 0 \"\" ICON \"east\"\n"
            "Cairn: Goal 5000 2300 0 \"\" ICON \"closet\"\nLINES\n" + "\n".join(walls) + "\nDATA\n100 100\n")
    (tmp_path / "room.map").write_text(text)
    (tmp_path / "m.yaml").write_text("map: {file: room.map, resolution: 0.05}\nunits: metres\nstart: [1.0, 0.8]\n"
                                     "goals: [east, closet, [1.0, 3.2]]\n")
    summ = tmp_path / "m.json"
    code = main([str(tmp_path / "m.yaml"), "--summary", str(summ), "--no-rrd", "--quiet"])
    d = json.loads(summ.read_text())
    assert [leg["status"] for leg in d["legs"]] == ["reached", "no_path", "not_attempted"]
    assert d["status"] == "no_path" and code == 3


def test_shipped_mission_scenario():
    """scenarios/mission_office.yaml, as the README runs it: its map's places and zones,
    and the first leg planned round the forbidden lower door (through the upper one)."""
    from conftest import SCENARIOS
    from gaplan_mj.config import load_scenario

    scn = load_scenario(SCENARIOS / "mission_office.yaml")
    pb, pr = _plan(scn)
    f = pb.grid.features
    assert f.names() == ["home", "charger", "lab", "office", "lounge"] and len(f.sim_boxes_m) == 1
    assert [t.name for t in pb.targets] == ["lab", "office", "lounge", "home"]
    assert pb.targets[1].heading_rad == pytest.approx(math.pi) and pb.start_heading_rad == pytest.approx(math.pi / 2)
    assert pr.feasible and not crosses(pr.path_xy_m, (4.0, 1.0), (4.0, 2.0)) and pr.path_xy_m[:, 1].max() > 5.5


def test_world_obstacles_is_the_new_home_of_faults_obstacles(tmp_path):
    from gaplan_mj.sim import world_scene
    from gaplan_mj.sim.faults import unmapped_boxes

    box = [[2.0, 2.0, 2.4, 2.4]]
    boxes = {}
    for key in ("world", "faults"):
        scn = scenario(tmp_path, **{key: {"obstacles": box}})
        pb = build_problem(scn)
        sc = world_scene(scn, pb.grid, pb.start_xy_m, 0.0)
        g = sc.model.geom("unmapped_0")
        boxes[key] = (unmapped_boxes(scn, pb.grid).tolist(), g.pos.tolist(), g.size.tolist())
    assert boxes["world"] == boxes["faults"] and boxes["world"][0] == box
