"""Map loaders against hand-computed values and the maps' own SOURCE.txt counts."""

import numpy as np
import pytest

from conftest import MAPS
from gaplan_mj.exceptions import MapError
from gaplan_mj.grid.maps import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from gaplan_mj.grid.loaders import classify_grey, load_map_file, load_movingai, load_ros_yaml, parse_inline_grid


def write_pgm(path, img: np.ndarray):
    h, w = img.shape
    path.write_bytes(f"P5\n{w} {h}\n255\n".encode() + img.astype(np.uint8).tobytes())


@pytest.mark.parametrize(
    "yaml_path, free, occupied, unknown",
    [
        # counts as stated in each map's SOURCE.txt, from the map's own thresholds
        ("ros_linorobot_lab/lab.yaml", 78691, 4682, 383571),
        ("ros_nav2_depot/depot.yaml", 179481, 5947, 0),
        ("ros_tb3_world/map.yaml", 7939, 795, 138722),
    ],
)
def test_ros_maps_match_their_sources(yaml_path, free, occupied, unknown):
    g = load_ros_yaml(MAPS / yaml_path)
    assert g.counts() == {"free": free, "occupied": occupied, "unknown": unknown}


def test_ros_origin_resolution_and_flip(tmp_path):
    img = np.full((3, 4), 254, np.uint8)
    img[0, 0] = 0  # top-left pixel occupied -> cell (0, 2) with y up
    write_pgm(tmp_path / "m.pgm", img)
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.5\norigin: [1.0, -2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    g = load_ros_yaml(tmp_path / "m.yaml")
    assert (g.width, g.height, g.resolution_m, g.origin_xy_m) == (4, 3, 0.5, (1.0, -2.0))
    assert g.occupancy[2, 0] == OCCUPIED and g.blocked.sum() == 1
    # CONTRACT §2: cell (x, y) centre = origin + (x + 0.5, y + 0.5) * resolution
    np.testing.assert_allclose(g.cell_to_world([0, 2]), [1.25, -0.75])
    np.testing.assert_array_equal(g.world_to_cell([[1.25, -0.75], [2.99, -0.51]]), [[0, 2], [3, 2]])


def test_ros_modes_by_hand():
    grey = np.array([[0.0, 100.0, 128.0, 200.0, 230.0, 254.0]])
    # p = (255 - v) / 255 = 1.0, 0.608, 0.498, 0.216, 0.098, 0.004
    tri = classify_grey(grey, None, negate=0, occupied_thresh=0.65, free_thresh=0.196, mode="trinary")
    np.testing.assert_array_equal(tri, [[OCCUPIED, UNKNOWN, UNKNOWN, UNKNOWN, FREE, FREE]])
    neg = classify_grey(grey, None, negate=1, occupied_thresh=0.65, free_thresh=0.196, mode="trinary")
    np.testing.assert_array_equal(neg, [[FREE, UNKNOWN, UNKNOWN, OCCUPIED, OCCUPIED, OCCUPIED]])
    sc = classify_grey(grey, None, negate=0, occupied_thresh=0.65, free_thresh=0.196, mode="scale")
    # graded: 99 * (p - free) / (occ - free), e.g. v = 100: 99 * (0.6078 - 0.196) / 0.454 = 89.8 -> 90
    assert sc[0, 0] == OCCUPIED and sc[0, 4] == FREE and sc[0, 1] == 90 and sc[0, 3] == 4
    raw = classify_grey(np.array([[0.0, 50.0, 70.0, 101.0, 255.0]]), None, negate=0, occupied_thresh=0.65, free_thresh=0.196, mode="raw")
    np.testing.assert_array_equal(raw, [[FREE, 50, OCCUPIED, UNKNOWN, UNKNOWN]])


def test_unknown_policy():
    occ = np.array([[FREE, UNKNOWN, OCCUPIED]], np.int8)
    assert OccupancyGrid(occ, 1.0).blocked.tolist() == [[False, True, True]]
    assert OccupancyGrid(occ, 1.0, unknown_free=True).blocked.tolist() == [[False, False, True]]


@pytest.mark.parametrize(
    "text, match",
    [
        ("resolution: 0.05\norigin: [0, 0, 0]\n", "image: missing"),
        ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0.3]\n", "yaw 0.3 is not supported"),
        ("image: m.pgm\nresolution: -1\n", "must be a positive number"),
        ("image: m.pgm\nresolution: 0.05\nmode: fancy\n", "mode: 'fancy'"),
        ("image: nothere.pgm\nresolution: 0.05\n", "does not exist"),
    ],
)
def test_ros_yaml_errors(tmp_path, text, match):
    write_pgm(tmp_path / "m.pgm", np.full((2, 2), 254))
    (tmp_path / "m.yaml").write_text(text)
    with pytest.raises(MapError, match=match):
        load_ros_yaml(tmp_path / "m.yaml")


def test_truncated_pgm_is_a_clear_error(tmp_path):
    (tmp_path / "m.pgm").write_bytes(b"P5\n100 100\n255\n" + bytes(500))
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.05\n")
    with pytest.raises(MapError, match="cannot be read"):
        load_ros_yaml(tmp_path / "m.yaml")


def test_movingai_counts_and_orientation():
    path = MAPS / "movingai_dao_arena" / "arena.map"
    g = load_movingai(path, 0.5)
    rows = path.read_text().splitlines()[4:]
    passable = sum(r.count(".") + r.count("G") + r.count("S") for r in rows)
    assert (g.width, g.height) == (49, 49)
    assert g.counts()["free"] == passable
    # first map line is the top row: it lands at y = height - 1
    assert list(g.blocked[-1]) == [c not in ".GS" for c in rows[0]]


def test_movingai_broken_header(tmp_path):
    (tmp_path / "b.map").write_text("type octile\nheight x\nwidth 3\nmap\n...\n")
    with pytest.raises(MapError, match="integer 'height' and 'width'"):
        load_map_file(tmp_path / "b.map", resolution=0.5)
    (tmp_path / "c.map").write_text("type octile\nheight 3\nwidth 3\nmap\n...\n")
    with pytest.raises(MapError, match="header says 3 rows"):
        load_map_file(tmp_path / "c.map", resolution=0.5)


def test_aria_map_rasterised_by_hand(tmp_path):
    text = "2D-Map\nMinPos: 0 0\nMaxPos: 1000 1000\nNumPoints: 1\nLineMinPos: 0 0\nLineMaxPos: 1000 0\nNumLines: 1\nLINES\n0 500 1000 500\nDATA\n250 900\n"
    (tmp_path / "a.map").write_text(text)
    g = load_map_file(tmp_path / "a.map", resolution=0.1)
    # grid starts one cell below MinPos: origin (-0.1, -0.1) m, 13 x 13 cells
    assert g.origin_xy_m == pytest.approx((-0.1, -0.1)) and (g.width, g.height) == (13, 13)
    # the line y = 500 mm from x = 0 to 1000 mm covers row 6, columns 1..11; the point (250, 900) is cell (3, 10)
    assert g.blocked[6, 1:12].all() and not g.blocked[6, 0] and not g.blocked[6, 12]
    assert g.blocked[10, 3]
    assert g.blocked.sum() == 12


def test_inline_grid_and_bad_character():
    g = parse_inline_grid(["###", "#.#", "#?#"], 0.1, where="s.yaml: map")
    assert g.occupancy[1, 1] == FREE and g.occupancy[0, 1] == UNKNOWN and g.occupancy[2, 1] == OCCUPIED
    with pytest.raises(MapError, match=r"unknown character\(s\) \['x'\]"):
        parse_inline_grid(["#x#"], 0.1, where="s.yaml: map")


def test_npy_and_image(tmp_path):
    arr = np.zeros((4, 5), bool)
    arr[0, :] = True  # top row
    np.save(tmp_path / "g.npy", arr)
    g = load_map_file(tmp_path / "g.npy", resolution=0.2)
    assert g.blocked[-1].all() and g.blocked.sum() == 5
    write_pgm(tmp_path / "g.pgm", np.where(arr, 0, 254))
    gi = load_map_file(tmp_path / "g.pgm", resolution=0.2)
    np.testing.assert_array_equal(gi.blocked, g.blocked)
