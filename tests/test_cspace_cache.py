"""The on-disk C-space cache: a hit is the same C-space, a changed map, radius or
representation never reuses an entry, a broken entry is rebuilt, and the CLI's
``--no-cache`` writes nothing."""

import json

import numpy as np
import pytest

from conftest import SCENARIOS
from gaplan_mj.grid import cache as cspace_cache
from gaplan_mj.cli import main
from gaplan_mj.grid.cspace import CSpace
from gaplan_mj.grid.maps import OccupancyGrid


def _grid(flip=None):
    occ = np.zeros((60, 90), np.int8)
    occ[20:40, 30:50] = 100
    occ[0:60, 70:72] = 100
    occ[25:35, 70:72] = 0  # a door
    if flip is not None:
        occ[flip] = 100 - occ[flip]
    return OccupancyGrid(occ, 0.05)


def _same(a: CSpace, b: CSpace):
    assert np.array_equal(a.free_cells, b.free_cells)
    assert np.array_equal(a.labels, b.labels) and a.n_components == b.n_components
    pts = np.random.default_rng(0).uniform([0, 0], [4.5, 3.0], (5000, 2))
    assert np.array_equal(a.clearance(pts), b.clearance(pts))
    assert np.array_equal(a.is_free(pts), b.is_free(pts))


@pytest.mark.parametrize("representation", ["dense", "sparse"])
def test_a_hit_is_the_same_cspace(tmp_path, representation):
    built = CSpace(_grid(), 0.21, representation)
    first = CSpace(_grid(), 0.21, representation, cache_dir=tmp_path)
    again = CSpace(_grid(), 0.21, representation, cache_dir=tmp_path)
    assert (built.cache_status, first.cache_status, again.cache_status) == ("off", "miss", "hit")
    assert len(list(tmp_path.iterdir())) == 1
    _same(built, again)


def test_changed_map_radius_or_representation_is_a_miss(tmp_path):
    CSpace(_grid(), 0.21, "dense", cache_dir=tmp_path)
    assert CSpace(_grid(flip=(5, 5)), 0.21, "dense", cache_dir=tmp_path).cache_status == "miss"  # one cell
    assert CSpace(_grid(), 0.22, "dense", cache_dir=tmp_path).cache_status == "miss"  # margin + 1 cm
    assert CSpace(_grid(), 0.21, "sparse", cache_dir=tmp_path).cache_status == "miss"
    moved = OccupancyGrid(_grid().occupancy, 0.05, origin_xy_m=(1.0, 0.0))
    assert CSpace(moved, 0.21, "dense", cache_dir=tmp_path).cache_status == "miss"
    assert len(list(tmp_path.iterdir())) == 5
    # a changed cell really changes the answer, so reusing the entry would have been wrong
    a, b = CSpace(_grid(), 0.21, "dense"), CSpace(_grid(flip=(5, 5)), 0.21, "dense")
    assert not np.array_equal(a.free_cells, b.free_cells)


def test_a_broken_entry_is_rebuilt(tmp_path):
    CSpace(_grid(), 0.21, "dense", cache_dir=tmp_path)
    (entry,) = tmp_path.iterdir()
    (entry / "field.npy").write_bytes(b"\x93NUMPY truncated")
    cs = CSpace(_grid(), 0.21, "dense", cache_dir=tmp_path)
    assert cs.cache_status == "miss"
    _same(cs, CSpace(_grid(), 0.21, "dense"))
    assert CSpace(_grid(), 0.21, "dense", cache_dir=tmp_path).cache_status == "hit"


def test_an_unwritable_cache_does_not_fail_the_build(tmp_path):
    blocker = tmp_path / "cache"
    blocker.write_text("a file where the cache folder should be")
    cs = CSpace(_grid(), 0.21, "dense", cache_dir=blocker)
    assert cs.cache_status == "miss"
    _same(cs, CSpace(_grid(), 0.21, "dense"))


def test_cli_caches_by_default_and_no_cache_writes_nothing(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("GAPLAN_CACHE_DIR", str(cache))
    assert cspace_cache.default_dir() == cache
    args = [str(SCENARIOS / "s3.yaml"), "--no-sim", "--no-rrd", "--no-pictures", "--quiet", "--summary"]
    assert main(args + [str(tmp_path / "off.json"), "--no-cache"]) == 0
    assert not cache.exists()
    for name, status in (("miss", "miss"), ("hit", "hit")):
        assert main(args + [str(tmp_path / f"{name}.json")]) == 0
        s = json.loads((tmp_path / f"{name}.json").read_text())
        assert s["map"]["cspace_cache"] == status
        assert set(s["timing"]) == {"load_s", "cspace_s", "plan_s", "sim_s", "total_s"}
        assert s["timing"]["sim_s"] is None and s["timing"]["total_s"] >= s["timing"]["plan_s"]
    import mujoco
    import rerun

    # versions come from the package metadata (no import on the plan-only path), and agree
    assert (s["versions"]["mujoco"], s["versions"]["rerun"]) == (mujoco.__version__, rerun.__version__)
    off = json.loads((tmp_path / "off.json").read_text())
    hit = json.loads((tmp_path / "hit.json").read_text())
    assert off["map"]["cspace_cache"] == "off"
    assert off["plan"]["path_world"] == hit["plan"]["path_world"]  # same C-space, same seed, same plan
