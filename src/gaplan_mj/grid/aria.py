"""ARIA/MobileSim maps (``2D-Map``, ``2D-Map-Ex*``: what Mapper3 writes), in millimetres.

A map file is a header (``Key: value`` lines, in any order: ``MinPos``, ``MaxPos``,
``Resolution``, ``MapInfo``, ``Cairn`` ...) and point sections (``LINES``: ``x1 y1 x2 y2``
per line; ``DATA``: ``x y``; a sensor's own ``...LINES``/``...DATA`` as well), in either
order. World metres = ARIA millimetres / 1000.

A ``Cairn:`` line is ``KIND x y th "description" ICON "name" [x1 y1 x2 y2]`` (mm,
degrees; quoted fields may hold spaces). What is used:

* ``ForbiddenLine``: the segment ``x1 y1 -> x2 y2``.
* ``ForbiddenArea``: the rectangle ``x1 y1 x2 y2`` rotated by ``th`` about ``x y``.
  (ARIA's ``ArMapObject::setFromTo`` rotates about the global origin; the rotated areas
  Mapper3 writes have their pose at ``0 0``, where the two agree.)
* ``Goal``, ``GoalWithHeading``, ``Dock``, ``RobotHome`` and the goal and dock types a
  map declares (``MapInfo: GoalType Name=...``, ``DockType Name=...``): named places.
  A ``...WithHeading`` kind and a dock carry their ``th``; a place given as a
  rectangle is its centre.
* ``Sim.BoxObstacle``: a box MobileSim puts in its simulated world.

Every other kind is checked and counted, not used. A cairn that does not parse is an
error naming its line.
"""

from __future__ import annotations

import math
import shlex
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import MapError
from .features import DOCK_KINDS, GOAL_KINDS, HOME_KINDS, MapFeatures, Place, rectangle_corners
from .maps import OCCUPIED, OccupancyGrid, positive_resolution

BOUND_KEYS = ("MinPos", "MaxPos", "LineMinPos", "LineMaxPos")
#: Cairn kinds that are rectangles (from/to required).
RECT_KINDS = ("ForbiddenArea", "Sim.BoxObstacle")
SIM_BOX = "Sim.BoxObstacle"


class _Reader:
    """One pass over the file's lines, collecting what each holds."""

    def __init__(self, where: str):
        self.where = where
        self.points: list[tuple[float, float]] = []
        self.segs: list[tuple[float, float, float, float]] = []
        self.bounds: list[tuple[float, float]] = []
        self.resolution_mm: float | None = None
        self.declared = {"goal": set(GOAL_KINDS), "dock": set(DOCK_KINDS)}
        self.cairns: list[tuple[int, list[str]]] = []

    def fail(self, n: int, what: str) -> MapError:
        return MapError(f"{self.where}: line {n}: {what}")

    def header(self, n: int, key: str, rest: str) -> None:
        if key in BOUND_KEYS:
            try:
                x, y = (float(v) for v in rest.split()[:2])
            except ValueError:
                raise self.fail(n, f"{key} needs two numbers, got {rest.strip()!r}") from None
            self.bounds.append((x, y))
        elif key == "Resolution":
            try:
                self.resolution_mm = float(rest.split()[0])
            except (ValueError, IndexError):
                raise self.fail(n, f"Resolution needs a number of millimetres, got {rest.strip()!r}") from None
        elif key == "MapInfo":
            self._map_info(rest)
        elif key == "Cairn":
            try:
                tokens = shlex.split(rest, posix=True)
            except ValueError as exc:
                raise self.fail(n, f"Cairn {rest.strip()!r} does not parse ({exc}); expected "
                                   'KIND x y th "description" ICON "name" [x1 y1 x2 y2]') from None
            self.cairns.append((n, tokens))

    def _map_info(self, rest: str) -> None:
        # MapInfo: GoalType Name=SpecialGoal ... declares a custom goal kind
        try:
            tokens = shlex.split(rest, posix=True)
        except ValueError:
            return  # MapInfo is display metadata; a broken one does not change the map
        if not tokens or tokens[0] not in ("GoalType", "DockType"):
            return
        for t in tokens[1:]:
            if t.startswith("Name="):
                self.declared["goal" if tokens[0] == "GoalType" else "dock"].add(t[5:])

    def body(self, n: int, section: str, ln: str) -> None:
        try:
            vals = [float(v) for v in ln.split()]
        except ValueError:
            raise self.fail(n, f"{ln!r} is not numbers in the {section} section") from None
        if section.endswith("DATA") and len(vals) == 2:
            self.points.append((vals[0], vals[1]))
        elif section.endswith("LINES") and len(vals) == 4:
            self.segs.append((vals[0], vals[1], vals[2], vals[3]))
        else:
            raise self.fail(n, f"{ln!r} does not fit the {section} section (DATA: x y; LINES: x1 y1 x2 y2)")


def _read(path: Path, where: str) -> _Reader:
    lines = path.read_text(errors="replace").splitlines()
    if not lines or not lines[0].strip().startswith("2D-Map"):
        raise MapError(f"{where}: first line must start with '2D-Map'")
    r = _Reader(where)
    section: str | None = None
    for n, raw in enumerate(lines[1:], start=2):
        ln = raw.strip()
        if not ln or ln.startswith(";"):
            continue
        first = ln.split()[0]
        if first.endswith(":"):
            section = None
            key, _, rest = ln.partition(":")
            r.header(n, key.strip(), rest)
        elif len(ln.split()) == 1 and (first.endswith("DATA") or first.endswith("LINES")):
            section = first
        elif section is None:
            raise r.fail(n, f"{ln!r} is neither a 'Key: value' header line nor in a DATA or LINES section")
        else:
            r.body(n, section, ln)
    return r


def _cairn(r: _Reader, n: int, tok: list[str], out: dict) -> None:
    """One cairn into ``out`` (lines, areas, places, boxes, ignored)."""
    fmt = 'KIND x y th "description" ICON "name" [x1 y1 x2 y2]'
    if len(tok) < 7:
        raise r.fail(n, f"Cairn has {len(tok)} fields; expected at least 7: {fmt}")
    kind = tok[0]
    try:
        x, y, th = (float(v) for v in tok[1:4])
        rect = [float(v) for v in tok[7:11]] if len(tok) >= 11 else None
    except ValueError:
        raise r.fail(n, f"Cairn {kind}: pose or from/to {tok[1:4] + tok[7:11]} is not numbers; expected {fmt}") from None
    if not all(math.isfinite(v) for v in [x, y, th] + (rect or [])):
        raise r.fail(n, f"Cairn {kind}: pose or from/to is not finite")
    name = tok[6]
    needs_rect = kind in RECT_KINDS or kind == "ForbiddenLine"
    if needs_rect and rect is None:
        raise r.fail(n, f"Cairn {kind} needs its from/to corners 'x1 y1 x2 y2' after the name; expected {fmt}")
    if rect is not None and kind in RECT_KINDS and (rect[0] == rect[2] or rect[1] == rect[3]):
        raise r.fail(n, f"Cairn {kind}: rectangle {rect} has no area; expected two opposite corners x1 y1 x2 y2")
    m = 1e-3
    if kind == "ForbiddenLine":
        out["lines"].append([[rect[0] * m, rect[1] * m], [rect[2] * m, rect[3] * m]])
    elif kind in RECT_KINDS:
        poly = rectangle_corners((rect[0] * m, rect[1] * m), (rect[2] * m, rect[3] * m), (x * m, y * m), math.radians(th))
        out["areas" if kind == "ForbiddenArea" else "boxes"].append(poly)
    elif kind in r.declared["goal"] or kind in r.declared["dock"] or kind in HOME_KINDS or kind.endswith("WithHeading"):
        if rect is not None:
            xy = rectangle_corners((rect[0] * m, rect[1] * m), (rect[2] * m, rect[3] * m), (x * m, y * m), math.radians(th)).mean(0)
        else:
            xy = np.array([x * m, y * m])
        heading = kind.endswith("WithHeading") or kind in r.declared["dock"]
        out["places"].append(Place(name, kind, (float(xy[0]), float(xy[1])), math.radians(th) if heading else None, n))
    else:
        out["ignored"][kind] = out["ignored"].get(kind, 0) + 1


def read_features(r: _Reader) -> MapFeatures:
    out: dict = {"lines": [], "areas": [], "places": [], "boxes": [], "ignored": {}}
    for n, tok in r.cairns:
        _cairn(r, n, tok, out)
    dup = sorted({p.name for p in out["places"] if p.name and sum(q.name == p.name for q in out["places"]) > 1})
    if dup:
        lines = [p.line for p in out["places"] if p.name == dup[0]]
        raise MapError(f"{r.where}: place name {dup[0]!r} is given to more than one cairn (lines {lines}); names must be unique")
    return MapFeatures(
        forbidden_lines_m=np.asarray(out["lines"], float).reshape(-1, 2, 2),
        forbidden_areas_m=np.asarray(out["areas"], float).reshape(-1, 4, 2),
        places=tuple(out["places"]),
        sim_boxes_m=np.asarray(out["boxes"], float).reshape(-1, 4, 2),
        ignored=out["ignored"],
    )


def rasterise_segments(seg_xy: np.ndarray, lo_xy: np.ndarray, cell: float, shape: tuple[int, int]) -> np.ndarray:
    """``(H, W)`` bool: the cells segments ``(S, 4)`` (``x1 y1 x2 y2``, same unit as
    ``lo_xy`` and ``cell``) pass through, sampled every quarter cell so that none is
    skipped, clipped to the grid."""
    out = np.zeros(shape, bool)
    seg = np.asarray(seg_xy, float).reshape(-1, 4)
    if not len(seg):
        return out
    lengths = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
    n_s = np.maximum(2, np.ceil(lengths / (0.25 * cell)).astype(int) + 1)
    u = np.concatenate([np.linspace(0, 1, k) for k in n_s])
    s = seg[np.repeat(np.arange(len(seg)), n_s)]
    pts = s[:, :2] + u[:, None] * (s[:, 2:] - s[:, :2])
    c = np.floor((pts - lo_xy) / cell).astype(int)
    ok = (c[:, 0] >= 0) & (c[:, 0] < shape[1]) & (c[:, 1] >= 0) & (c[:, 1] < shape[0])
    out[c[ok, 1], c[ok, 0]] = True
    return out


def load_aria(path: Path, resolution: Any, *, where: str | None = None) -> OccupancyGrid:
    """An ARIA map rasterised at ``resolution`` [m/cell] (None: its ``Resolution:`` line).

    A cell is occupied where a DATA point falls or a LINE passes; everything else is
    free. The grid spans every point, line, bound (``MinPos`` ...) and cairn, one cell
    beyond, with its origin at the lower-left corner. The cairns are the grid's
    `features`; the forbidden cells are laid on it by `gaplan_mj.grid.zones`.
    """
    where = where or str(path)
    r = _read(path, where)
    if resolution is None and r.resolution_mm is None:
        raise MapError(f"{where}: resolution: missing; this ARIA map has no 'Resolution:' line, so set map.resolution in metres, e.g. 0.05")
    res = positive_resolution(where, resolution if resolution is not None else r.resolution_mm / 1000.0)
    feats = read_features(r)
    pts = np.array(r.points, float).reshape(-1, 2)
    seg = np.array(r.segs, float).reshape(-1, 4)
    extent = [pts, seg[:, :2], seg[:, 2:], np.array(r.bounds, float).reshape(-1, 2),
              1000.0 * feats.forbidden_lines_m.reshape(-1, 2), 1000.0 * feats.forbidden_areas_m.reshape(-1, 2),
              1000.0 * feats.sim_boxes_m.reshape(-1, 2), 1000.0 * np.array([p.xy_m for p in feats.places]).reshape(-1, 2)]
    every = np.vstack(extent)
    if not len(pts) and not len(seg):
        raise MapError(f"{where}: no DATA points and no LINES; nothing to rasterise")
    res_mm = res * 1000.0
    lo = every.min(axis=0) - res_mm
    hi = every.max(axis=0) + res_mm
    w, h = (np.ceil((hi - lo) / res_mm).astype(int) + 1).tolist()
    occ = np.where(rasterise_segments(seg, lo, res_mm, (h, w)), OCCUPIED, 0).astype(np.int8)
    cells = np.floor((pts - lo) / res_mm).astype(int)
    occ[cells[:, 1], cells[:, 0]] = OCCUPIED
    origin = (float(lo[0]) / 1000.0, float(lo[1]) / 1000.0)
    meta = {"format": "aria", "points": int(len(pts)), "lines": int(len(seg)), "places": len(feats.places),
            "forbidden_lines": int(len(feats.forbidden_lines_m)), "forbidden_areas": int(len(feats.forbidden_areas_m)),
            "sim_boxes": int(len(feats.sim_boxes_m))}
    return OccupancyGrid(occ, res, origin, False, str(path), meta, features=feats)
