"""Generate the stand-in for the report's Robita lab map: scenarios/maps/lab.pgm + lab.yaml.

The original map (539 x 441 cells from SONARNL) is not available. This one has the
same size at 0.02 m/cell (8.82 m x 10.78 m): outer walls, interior walls with
doorways, benches, desks, cabinets and pillars. Its layout is shaped so that in each of
the report's scenarios the straight line is blocked and the shortest collision-free
path of the robot disc is within 10 % of the report's best fitness (Table 5);
tests/test_lab.py checks that with a fast-marching reference.

Edit RECTS and run:  python scripts/make_lab_map.py
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

WIDTH, HEIGHT, RESOLUTION = 441, 539, 0.02
WALL = 4  # outer wall thickness [cells]

#: (name, x0, y0, x1, y1) in cells, x = column from the left, y = row from the bottom,
#: half-open [x0, x1) x [y0, y1).
RECTS: list[tuple[str, int, int, int, int]] = [
    # a partition splitting off the east room, doorway low down (y 60..110)
    ("partition_east_low", 330, WALL, 340, 60),
    ("partition_east", 330, 110, 340, 505),
    # the long lab bench across the south room (blocks s1's straight line)
    ("bench_south", 60, 150, 298, 166),
    # a wall with an opening at its east end (blocks s3's straight line)
    ("wall_north", WALL, 400, 220, 410),
    # furniture
    ("cabinet_west", WALL, 200, 34, 260),
    ("desk_east_1", 370, 180, 420, 215),
    ("desk_east_2", 370, 290, 420, 325),
    ("cabinet_north", 140, 500, 200, 535),
    ("pillar_1", 250, 250, 262, 262),
    ("pillar_2", 385, 440, 397, 452),
    ("shelf_south", 200, 60, 250, 80),
]


def build() -> np.ndarray:
    """``(HEIGHT, WIDTH)`` bool, row 0 at the bottom: True = occupied."""
    occ = np.zeros((HEIGHT, WIDTH), bool)
    occ[:WALL, :] = occ[-WALL:, :] = True
    occ[:, :WALL] = occ[:, -WALL:] = True
    for _, x0, y0, x1, y1 in RECTS:
        occ[y0:y1, x0:x1] = True
    return occ


def write(out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    occ = build()
    img = np.where(occ, 0, 254).astype(np.uint8)[::-1]  # image row 0 = top
    header = f"P5\n# gaplan_mj stand-in lab, scripts/make_lab_map.py\n{WIDTH} {HEIGHT}\n255\n".encode()
    (out_dir / "lab.pgm").write_bytes(header + img.tobytes())
    (out_dir / "lab.yaml").write_text(
        "image: lab.pgm\n"
        f"resolution: {RESOLUTION}\n"
        "origin: [0.0, 0.0, 0.0]\n"
        "negate: 0\n"
        "occupied_thresh: 0.65\n"
        "free_thresh: 0.196\n"
        "mode: trinary\n"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "scenarios" / "maps")
    write(ap.parse_args().out)


if __name__ == "__main__":
    main()
