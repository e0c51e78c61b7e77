"""An on-disk cache of built C-spaces, as Nav2 builds a costmap once per map.

The key is a SHA-256 of everything the C-space depends on: the blocked cells (so the
map's content after its thresholds and unknown-cell rule, not its file name or
date), the map's size, resolution and origin, the disc radius (ARIA's radius plus the
margin), the representation and the lattice refinement, and `CACHE_VERSION`. A changed
map, radius or margin therefore never meets a stale entry: it has another key.

An entry is a folder of ``.npy`` files written to a temporary name and renamed into
place, so a reader sees a whole entry or none; the dense field is read back
memory-mapped. An entry that cannot be read (truncated, another version) counts as a
miss and is rebuilt over.

Where: ``$GAPLAN_CACHE_DIR``, else ``$XDG_CACHE_HOME/gaplan_mj/cspace``, else
``~/.cache/gaplan_mj/cspace``.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import numpy as np

#: Bump when what an entry holds, or how a C-space is built, changes.
CACHE_VERSION = 1
_ARRAYS = ("free_cells", "labels", "field")


def default_dir() -> Path:
    """The cache folder (not created here)."""
    env = os.environ.get("GAPLAN_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "gaplan_mj" / "cspace"


def cache_key(blocked: np.ndarray, resolution_m: float, origin_xy_m, radius_m: float, representation: str, subcell: int) -> str:
    """Hex key of a C-space: the blocked cells ``(H, W)`` and every parameter of the build."""
    h = hashlib.sha256()
    h.update(f"gaplan-cspace v{CACHE_VERSION} {blocked.shape} {float(resolution_m)!r} {float(origin_xy_m[0])!r} "
             f"{float(origin_xy_m[1])!r} {float(radius_m)!r} {representation} {int(subcell)}".encode())
    h.update(np.packbits(np.ascontiguousarray(blocked, bool)).tobytes())
    return h.hexdigest()


def load(folder: Path, key: str) -> dict[str, np.ndarray] | None:
    """The arrays of entry ``key``, or None if there is none that reads whole."""
    d = Path(folder) / key
    if not d.is_dir():
        return None
    try:
        out = {}
        for name in _ARRAYS:
            f = d / f"{name}.npy"
            if f.exists():
                out[name] = np.load(f, mmap_mode="r" if name == "field" else None, allow_pickle=False)
        meta = np.load(d / "meta.npy", allow_pickle=False)
        if "free_cells" not in out or "labels" not in out or int(meta[0]) != CACHE_VERSION:
            return None
        out["n_components"] = int(meta[1])
        return out
    except (OSError, ValueError, EOFError):
        return None


def store(folder: Path, key: str, arrays: dict[str, np.ndarray], n_components: int) -> bool:
    """Write entry ``key`` atomically. False (and nothing left behind) if it could not
    be written: a cache that cannot be written is no reason to fail a run."""
    folder = Path(folder)
    tmp = folder / f".{key}.{os.getpid()}.tmp"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp.mkdir(exist_ok=True)
        for name, a in arrays.items():
            if a is not None:
                np.save(tmp / f"{name}.npy", np.ascontiguousarray(a), allow_pickle=False)
        np.save(tmp / "meta.npy", np.array([CACHE_VERSION, int(n_components)], np.int64), allow_pickle=False)
        dest = folder / key
        if dest.exists():  # an unreadable entry (or another writer's): replace it
            shutil.rmtree(dest, ignore_errors=True)
        os.replace(tmp, dest)
        return True
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        return False
