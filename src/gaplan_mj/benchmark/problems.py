"""Problem sets: fixed pairs (`fixed_pair`, as scenarios), seeded random pairs, and MovingAI
``.scen`` files.

Random pairs are drawn from the free cell centres of a map's largest free component
(so the disc fits there and they are joined), with a blocked straight line between
them and a straight-line distance of at least ``min_m`` (hence a geodesic of at least
that). MovingAI scenarios are read as the format says (``version 1``; then bucket, map,
width, height, start x, start y, goal x, goal y, optimal length, tab-separated; y
counts rows from the top); pairs the disc cannot use are counted and skipped.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..grid.cspace import CSpace


@dataclass(frozen=True)
class Problem:
    """One start/goal query on a map.

    Attributes:
        name: Unique label, ``<map>#<set><k>``.
        map_name: The map it is posed on.
        problem_set: ``fixed`` | ``random`` | ``scen``.
        start_xy_m, goal_xy_m: World positions [m].
        octile_m: For ``.scen`` pairs, the file's optimal 8-connected length in [m].
    """

    name: str
    map_name: str
    problem_set: str
    start_xy_m: tuple[float, float]
    goal_xy_m: tuple[float, float]
    octile_m: float | None = None


def fixed_pair(spec: dict, map_name: str, pair: int | str) -> dict:
    """One fixed pair of a benchmark pairs file (``scenarios/benchmark_pairs.yaml``,
    loaded) as the mapping a scenario file holds: ``pair`` is its index in the map's
    list, or ``"longest"`` (by ``shortest_m``); the map's keys, and the file's units and
    margin (``margin_m``; 0.03 m unless it says). The map's ``file`` stays relative to
    the pairs file's folder: parse it with that folder as ``base_dir``."""
    m = spec["maps"][map_name]
    p = max(m["pairs"], key=lambda q: q["shortest_m"]) if pair == "longest" else m["pairs"][pair]
    return {"map": dict(m["map"]), "units": spec.get("units", "metres"), "start": p["start"], "goal": p["goal"],
            "robot": {"margin": spec.get("margin_m", 0.03)}}


def map_rng(map_name: str, seed: int = 2027) -> np.random.Generator:
    """A generator seeded by the map's name: the same pairs on every machine."""
    return np.random.default_rng([seed, zlib.crc32(map_name.encode())])


def _largest_component(cs: CSpace) -> tuple[np.ndarray, np.ndarray]:
    sizes = np.bincount(cs.labels.ravel())
    sizes[0] = 0
    ys, xs = np.nonzero(cs.labels == int(np.argmax(sizes)))
    return xs, ys


def random_pairs(cs: CSpace, map_name: str, n: int, *, min_m: float = 3.0, max_m: float = 30.0, tries: int = 20000) -> list[Problem]:
    """``n`` seeded start/goal pairs on free cell centres of the largest component,
    straight line blocked, straight-line distance in ``[min_m, min(max_m, 0.6 extent)]``."""
    rng = map_rng(map_name)
    g = cs.grid
    xs, ys = _largest_component(cs)
    extent = math.hypot(np.ptp(xs), np.ptp(ys)) * g.resolution_m
    hi = min(max_m, 0.6 * extent)
    out: list[Problem] = []
    for _ in range(tries):
        if len(out) >= n:
            break
        i, j = rng.integers(0, xs.size, 2)
        a = g.cell_to_world(np.array([xs[i], ys[i]]))
        b = g.cell_to_world(np.array([xs[j], ys[j]]))
        d = float(np.linalg.norm(b - a))
        if not (min_m <= d <= hi):
            continue
        seg = a + np.linspace(0.0, 1.0, max(2, int(d / (0.25 * g.resolution_m)) + 1))[:, None] * (b - a)
        if cs.is_free(seg).all():
            continue
        out.append(Problem(f"{map_name}#r{len(out)}", map_name, "random", (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))))
    return out


def read_scen(path: Path) -> list[tuple[int, str, int, int, int, int, int, int, float]]:
    """The rows of a MovingAI ``.scen`` file: ``(bucket, map, width, height, sx, sy,
    gx, gy, optimal)``, coordinates as in the file (y from the top)."""
    lines = Path(path).read_text().splitlines()
    if not lines or not lines[0].strip().startswith("version"):
        raise ValueError(f"{path}: line 1: expected 'version 1', got {lines[0][:40] if lines else ''!r}")
    rows = []
    for k, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        f = line.split("\t")
        if len(f) != 9:
            raise ValueError(f"{path}: line {k}: expected 9 tab-separated fields, got {len(f)}")
        rows.append((int(f[0]), f[1], int(f[2]), int(f[3]), int(f[4]), int(f[5]), int(f[6]), int(f[7]), float(f[8])))
    return rows


def scen_problems(cs: CSpace, map_name: str, path: Path, n: int, *, min_m: float = 3.0, max_m: float = 40.0) -> tuple[list[Problem], dict]:
    """Up to ``n`` pairs of a ``.scen`` file, spread evenly over those whose optimal
    octile length is in ``[min_m, max_m]``, skipping pairs infeasible for the disc.
    Returns the problems and counts ``{rows, in_band, infeasible, used}``."""
    g = cs.grid
    rows = read_scen(path)
    band = [r for r in rows if min_m <= r[8] * g.resolution_m <= max_m]
    feasible = []
    infeasible = 0
    for r in band:
        _, _, w, h, sx, sy, gx, gy, opt = r
        if (w, h) != (g.width, g.height):
            raise ValueError(f"{path}: scenario map is {w} x {h}, the map is {g.width} x {g.height}")
        a = g.cell_to_world(np.array([sx, h - 1 - sy]))
        b = g.cell_to_world(np.array([gx, h - 1 - gy]))
        ca, cb = (sx, h - 1 - sy), (gx, h - 1 - gy)
        la, lb = cs.labels[ca[1], ca[0]], cs.labels[cb[1], cb[0]]
        if la == 0 or lb == 0 or la != lb:
            infeasible += 1
            continue
        feasible.append((a, b, opt * g.resolution_m))
    pick = np.unique(np.linspace(0, len(feasible) - 1, min(n, len(feasible))).round().astype(int)) if feasible else []
    out = [Problem(f"{map_name}#s{k}", map_name, "scen", tuple(map(float, feasible[i][0])), tuple(map(float, feasible[i][1])), feasible[i][2])
           for k, i in enumerate(pick)]
    return out, {"rows": len(rows), "in_band": len(band), "infeasible_for_disc": infeasible, "used": len(out)}
