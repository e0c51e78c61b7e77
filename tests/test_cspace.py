"""C-space queries against brute force, dense against sparse, and reachability."""

import numpy as np
import pytest

from conftest import exact_clearance
from gaplan_mj.grid.cspace import CSpace, dilate_disc
from gaplan_mj.grid.maps import OccupancyGrid


def random_grid(h_m, seed=0, shape=(30, 40), p=0.08):
    rng = np.random.default_rng(seed)
    occ = np.where(rng.random(shape) < p, 100, 0).astype(np.int8)
    return OccupancyGrid(occ, h_m, (1.0, -2.0))


@pytest.mark.parametrize("h_m", [0.5, 0.25, 0.05, 0.02])
def test_clearance_within_a_quarter_cell_of_brute_force(h_m):
    g = random_grid(h_m)
    rng = np.random.default_rng(1)
    w, h = g.size_m
    pts = np.column_stack([rng.uniform(1.0, 1.0 + w, 4000), rng.uniform(-2.0, -2.0 + h, 4000)])
    ex = exact_clearance(g, pts)
    for rep in ("dense", "sparse"):
        cs = CSpace(g, 0.21, rep)
        assert np.abs(cs.clearance(pts) - ex).max() <= 0.25 * h_m, rep


def test_dense_exact_at_cell_centres_and_agrees_with_sparse():
    g = random_grid(0.5, seed=3)
    yy, xx = np.mgrid[0 : g.height, 0 : g.width]
    centres = g.cell_to_world(np.column_stack([xx.ravel(), yy.ravel()]))
    d, s = CSpace(g, 0.21, "dense"), CSpace(g, 0.21, "sparse")
    np.testing.assert_allclose(d.clearance(centres), exact_clearance(g, centres), atol=1e-6)
    assert (d.is_free(centres) == s.is_free(centres)).mean() == 1.0


def test_free_cells_exact_disc_overlap():
    g = random_grid(0.05, seed=5)
    cs = CSpace(g, 0.21)
    yy, xx = np.mgrid[0 : g.height, 0 : g.width]
    centres = g.cell_to_world(np.column_stack([xx.ravel(), yy.ravel()]))
    np.testing.assert_array_equal(cs.free_cells.ravel(), exact_clearance(g, centres) >= 0.21 - 1e-9)


def test_dilate_disc_by_hand():
    b = np.zeros((9, 9), bool)
    b[4, 4] = True
    # radius 1.2 cells: a centre at offset (1, 0) is 0.5 from the square -> hit; (1, 1) is 0.707 -> hit;
    # (2, 0) is 1.5 -> free; (2, 1) is hypot(1.5, 0.5) = 1.58 -> free
    d = dilate_disc(b, 1.2)
    assert d[4, 5] and d[5, 5] and not d[4, 6] and not d[5, 6] and d.sum() == 9


def test_outside_the_map_is_blocked():
    g = OccupancyGrid(np.zeros((10, 10), np.int8), 0.1)
    cs = CSpace(g, 0.21)
    assert not cs.is_free(np.array([[0.1, 0.5], [-1.0, 0.5]])).any()
    assert cs.is_free(np.array([[0.5, 0.5]]))[0]
    assert cs.clearance(np.array([[0.5, 0.5]]))[0] == pytest.approx(0.5, abs=0.02)


def door_map(door_cells):
    occ = np.zeros((40, 60), np.int8)
    occ[:, 29:31] = 100
    if door_cells:
        occ[20 : 20 + door_cells, 29:31] = 0
    return OccupancyGrid(occ, 0.05)


@pytest.mark.parametrize("door_cells, connected", [(0, False), (8, False), (9, True)])
def test_reachability_through_a_door(door_cells, connected):
    # disc diameter 0.42 m: an 8-cell (0.40 m) door is closed, a 9-cell (0.45 m) one is open
    cs = CSpace(door_map(door_cells), 0.21)
    assert cs.connected(np.array([0.5, 1.0]), np.array([2.5, 1.0])) is connected


def test_sparse_chosen_for_large_maps_and_memory_budget():
    from gaplan_mj.exceptions import ConfigError

    big = OccupancyGrid(np.zeros((4100, 4100), np.int8), 0.05)
    cs = CSpace(big, 0.21)
    assert cs.representation == "sparse"
    with pytest.raises(ConfigError, match="over map.max_memory_mb"):
        CSpace(big, 0.21, "dense", max_memory_mb=64)


@pytest.mark.parametrize("h_m", [0.5, 0.05])
def test_sparse_band_answers_like_the_exact_query(h_m):
    g = random_grid(h_m, seed=7, shape=(60, 80), p=0.05)
    cs = CSpace(g, 0.21, "sparse")
    rng = np.random.default_rng(2)
    w, h = g.size_m
    pts = np.column_stack([rng.uniform(0.9, 1.1 + w, 50_000), rng.uniform(-2.1, -1.9 + h, 50_000)])
    exact = cs.clearance(pts) < 0.21 - 1e-6
    np.testing.assert_array_equal(cs.collides(pts), exact)


def test_sparse_band_spares_most_queries_in_open_space():
    occ = np.zeros((200, 200), np.int8)
    occ[:, 100] = 100  # one wall: everything farther than R + half a cell diagonal is surely free
    cs = CSpace(OccupancyGrid(occ, 0.05), 0.21, "sparse")
    assert (cs._band == 0).mean() > 0.8


def test_exact_field_is_scipys_transform_bit_for_bit():
    """The C-space's distance field (seung-lab's edt, rooted in float64 a block of rows at
    a time) is scipy's exact EDT scaled and rounded once to float32, on a map with
    walls, specks and the blocked border."""
    from scipy import ndimage

    from gaplan_mj.grid.distance import exact_field_m

    rng = np.random.default_rng(3)
    free = rng.random((301, 517)) > 0.02
    free[100:104, 50:400] = False
    free[0, :] = False
    ref = (ndimage.distance_transform_edt(free) * 0.0125).astype(np.float32)
    got = exact_field_m(free, 0.0125, block_nodes=20_000)  # 38 rows a block, the last one short
    assert got.dtype == np.float32 and got.shape == free.shape
    assert np.array_equal(got, ref)


def test_near_queries_in_blocks_are_the_whole_query(monkeypatch):
    """`CSpace.clearance_near` answers a block of points at a time (a generation on a
    4000² map asks a million): the same floats as one query, blocks of a single point
    included; 0 in blocked squares, never short of the truth."""
    import gaplan_mj.grid.cspace as cspace_mod

    g = random_grid(0.05, seed=7)
    cs = CSpace(g, 0.21, "sparse")
    rng = np.random.default_rng(2)
    w, h = g.size_m
    pts = np.column_stack([rng.uniform(1.0, 1.0 + w, 3000), rng.uniform(-2.0, -2.0 + h, 3000)])
    monkeypatch.setattr(cspace_mod, "NEAR_BLOCK", 1 << 30)
    whole = cs.clearance_near(pts)
    for block in (1, 7, 1000):
        monkeypatch.setattr(cspace_mod, "NEAR_BLOCK", block)
        np.testing.assert_array_equal(cs.clearance_near(pts), whole, err_msg=f"NEAR_BLOCK={block}")
    ex = exact_clearance(g, pts)
    assert (whole >= ex - 1e-9).all() and (whole[ex == 0.0] == 0.0).all() and (ex == 0.0).sum() > 100


@pytest.mark.parametrize("h_m", [0.5, 0.05])
def test_exact_clearance_is_brute_force_and_the_same_floats_whatever_squares_it_asks_first(h_m, monkeypatch):
    """`CSpace.clearance_exact` against every blocked square, at random points and at
    points on the cells' edges and corners (where many squares tie): within rounding of
    the brute force, and bit for bit the same whether the tree is asked for 1, 4, 16 or
    64 squares before the ball query finds the rest (`EXACT_K`)."""
    import gaplan_mj.grid.cspace as cspace_mod

    g = random_grid(h_m, seed=5, p=0.15)
    cs = CSpace(g, 0.21, "sparse")
    rng = np.random.default_rng(4)
    w, h = g.size_m
    pts = np.column_stack([rng.uniform(1.0, 1.0 + w, 3000), rng.uniform(-2.0, -2.0 + h, 3000)])
    pts[:1000] = np.asarray(g.origin_xy_m) + np.round((pts[:1000] - g.origin_xy_m) / h_m) * h_m  # lattice corners
    pts[1000:1500, 0] = g.origin_xy_m[0] + np.round((pts[1000:1500, 0] - g.origin_xy_m[0]) / h_m) * h_m  # on cell edges
    got = {}
    for k in (1, 4, 16, 64):
        monkeypatch.setattr(cspace_mod, "EXACT_K", k)
        got[k] = cs.clearance_exact(pts)
    for k in (1, 16, 64):
        assert np.array_equal(got[k], got[4]), k
    ex = exact_clearance(g, pts)
    np.testing.assert_allclose(got[4], ex, rtol=0, atol=1e-12)
    assert (ex == 0.0).sum() > 200 and (ex > h_m).sum() > 100


def test_threshold_tests_are_exact_where_the_lattice_errs_by_more_than_the_taut_route_keeps():
    # a 0.05 m map's lattice reads up to 8.8 mm off: points 3 mm clear of the radius and
    # 3 mm inside it, placed beside a wall's face, are told apart by the exact clearance
    from gaplan_mj.grid.cspace import EXACT_ABOVE_M

    occ = np.zeros((40, 40), np.int8)
    occ[:, 20:] = 100  # the wall's face at x = 1.0 m
    cs = CSpace(OccupancyGrid(occ, 0.05), 0.21, "dense")
    assert cs.dense_error_m > EXACT_ABOVE_M
    y = np.linspace(0.5, 1.5, 401)
    misjudged = 0
    for off_m, free in ((0.003, True), (-0.003, False)):
        pts = np.column_stack([np.full(y.size, 1.0 - 0.21 - off_m), y])
        misjudged += int(((cs.clearance(pts) >= 0.21 - 1e-6) != free).sum())
        assert (cs.clear_of(pts, 0.21) == free).all(), off_m
    assert misjudged > 100  # what the lattice's readings alone would have said
    # the lab's 2 cm map reads within 3.5 mm: its lattice answers alone
    lab = CSpace(OccupancyGrid(occ, 0.02), 0.21, "dense")
    assert lab.dense_error_m <= EXACT_ABOVE_M
    q = np.array([[0.2, 0.3]])  # 0.2 m from the wall: a reading of 0.2105 is kept as read
    assert lab.refine(q, np.array([0.2105]), 0.21)[0] == 0.2105
