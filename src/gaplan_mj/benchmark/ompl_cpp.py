"""OMPL's C++ planners on gaplan's C-space: the bitmap, the build and the runner of
``bench/ompl_grid`` (a bench-only program; see its CMakeLists.txt)."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from ..grid.cspace import EPS_M, CSpace, subcell_for

PLANNERS = ("bitstar", "abitstar", "aitstar", "rrtstar", "informed_rrtstar", "rrtconnect")
#: Largest bitmap written [nodes]
MAX_NODES = 64_000_000


@dataclass(frozen=True)
class Bitmap:
    """A C-space bitmap: ``free (ny, nx)`` uint8 at nodes ``origin + (j, i) * spacing``.

    Attributes:
        shrink_m: How much the free set was shrunk [m] so that every point a node
            stands for keeps the radius to within the judge's tolerance (0 where the
            nodes are fine enough).
    """

    free: np.ndarray
    origin_m: np.ndarray
    spacing_m: float
    shrink_m: float

    def write(self, path: Path) -> Path:
        ny, nx = self.free.shape
        with open(path, "wb") as f:
            f.write(f"GRID {nx} {ny}\n".encode())
            f.write(np.ascontiguousarray(self.free, np.uint8).tobytes())
        return Path(path)


def cspace_bitmap(cs: CSpace, tolerance_m: float) -> Bitmap:
    """The free C-space on a lattice aligned with the cell corners, as gaplan's dense
    C-space builds it (an exact EDT at the nodes). On fine maps this is gaplan's own
    lattice (a quarter cell); on coarse maps the nodes are made fine enough that the
    nearest-node reading is within ``tolerance_m`` (half a node diagonal), or, where that
    would exceed `MAX_NODES`, the free set is shrunk by the excess."""
    h = cs.resolution_m
    bp = cs.blocked_padded
    s = subcell_for(h, cs.radius_m)
    need = int(math.ceil(h / (math.sqrt(2.0) * tolerance_m)))
    s = max(s, need + (need % 2))
    while s > 2 and (bp.shape[0] * s + 1) * (bp.shape[1] * s + 1) > MAX_NODES:
        s -= 2
    node = h / s
    err = 0.5 * math.sqrt(2.0) * node
    fine = np.repeat(np.repeat(bp, s, axis=0), s, axis=1)
    pad = np.pad(fine, 1, constant_values=False)
    marked = pad[:-1, :-1] | pad[1:, :-1] | pad[:-1, 1:] | pad[1:, 1:]
    field = ndimage.distance_transform_edt(~marked) * node
    shrink = max(0.0, err - tolerance_m)
    free = (field >= cs.radius_m + shrink - EPS_M).astype(np.uint8)
    return Bitmap(free, cs.origin_padded_m, node, shrink)


def build(src_dir: Path, build_dir: Path) -> tuple[Path | None, str]:
    """Build ``ompl_grid`` (cmake, Release) if missing or older than its source.
    Returns the binary, or None and the reason."""
    exe = build_dir / "ompl_grid"
    src = src_dir / "ompl_grid.cpp"
    if exe.exists() and exe.stat().st_mtime >= src.stat().st_mtime:
        return exe, "built"
    if shutil.which("cmake") is None:
        return None, "cmake not found (apt-get install cmake g++ libompl-dev libboost-serialization-dev libboost-filesystem-dev)"
    try:
        subprocess.run(["cmake", "-S", str(src_dir), "-B", str(build_dir), "-DCMAKE_BUILD_TYPE=Release"], check=True, capture_output=True, text=True)
        subprocess.run(["cmake", "--build", str(build_dir), "-j2"], check=True, capture_output=True, text=True)
    except subprocess.CalledProcessError as e:
        tail = (e.stderr or e.stdout or "").strip().splitlines()[-1:] or ["?"]
        return None, f"building bench/ompl_grid failed ({tail[0][:160]}); needs apt-get install libompl-dev libboost-serialization-dev libboost-filesystem-dev cmake g++"
    return (exe, "built") if exe.exists() else (None, "build produced no binary")


def run(exe: Path, bitmap_path: Path, bm: Bitmap, queries, *, budgets, planners, seeds, motion_step_m: float, work_dir: Path, tag: str) -> list[dict]:
    """Run the planners on ``queries`` (``[(id, start_xy, goal_xy), ...]``); one dict
    per (query, planner, seed, budget) as the program writes it."""
    work_dir.mkdir(parents=True, exist_ok=True)
    job = work_dir / f"{tag}.job"
    out = work_dir / f"{tag}.jsonl"
    lines = [
        f"bitmap {bitmap_path}",
        f"origin {float(bm.origin_m[0])!r} {float(bm.origin_m[1])!r}",
        f"spacing {float(bm.spacing_m)!r}",
        f"motion_step {float(motion_step_m)!r}",
        "budgets " + " ".join(repr(float(b)) for b in budgets),
        "planners " + " ".join(planners),
        "seeds " + " ".join(str(int(s)) for s in seeds),
    ]
    lines += [f"query {qid} " + " ".join(repr(float(v)) for v in (*a, *b)) for qid, a, b in queries]
    job.write_text("\n".join(lines) + "\n")
    subprocess.run([str(exe), str(job), str(out)], check=True, capture_output=True, text=True)
    rows = [json.loads(line) for line in out.read_text().splitlines() if line.strip()]
    job.unlink()
    out.unlink()
    return rows
