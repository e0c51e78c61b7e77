from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"


def load_script(name: str):
    """A script of ``scripts/`` as a module (they are not a package), for the tests that
    check what a bench or tool does with its own code."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"gaplan_script_{name}", ROOT / "scripts" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
MAPS = SCENARIOS / "maps"


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


def exact_clearance(grid, pts: np.ndarray) -> np.ndarray:
    """Brute force: distance from each point to the nearest blocked square or the map's
    outside (a ring of blocked cells), by checking every blocked square."""
    b = np.pad(grid.blocked, 1, constant_values=True)
    rr, cc = np.nonzero(b)
    h = grid.resolution_m
    cen = np.asarray(grid.origin_xy_m) - h + (np.column_stack([cc, rr]) + 0.5) * h
    out = np.empty(len(pts))
    for i in range(0, len(pts), 512):
        e = np.maximum(np.abs(pts[i : i + 512, None, :] - cen[None]) - 0.5 * h, 0.0)
        out[i : i + 512] = np.sqrt((e * e).sum(axis=2)).min(axis=1)
    return out


@pytest.fixture(autouse=True, scope="session")
def _cspace_cache_in_a_temporary_folder(tmp_path_factory):
    """CLI runs in the tests cache C-spaces in a folder of their own, never the user's."""
    import os

    old = os.environ.get("GAPLAN_CACHE_DIR")
    os.environ["GAPLAN_CACHE_DIR"] = str(tmp_path_factory.mktemp("cspace_cache"))
    yield
    if old is None:
        os.environ.pop("GAPLAN_CACHE_DIR", None)
    else:
        os.environ["GAPLAN_CACHE_DIR"] = old


def ctrl_c_reaches_child() -> None:
    """``preexec_fn`` for a child a test interrupts: SIGINT as a terminal delivers it.
    A harness started in the background (``nohup ... &`` with no job control) hands its
    children SIGINT ignored, and a Python started so never raises KeyboardInterrupt:
    the Ctrl-C tests failed in such a CI run and passed in a foreground one."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)
