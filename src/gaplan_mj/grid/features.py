"""What a map holds beyond its walls: forbidden lines and areas, named places, and the
boxes a simulator puts in its world (ARIA's ``Cairn:`` lines, a Nav2 keepout mask).

Forbidden zones are for planning only: nothing physical is there, so neither the
MuJoCo scene nor the sonars nor the filter see them. Everything is in world metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .rectangles import merge_rectangles

#: Cairn kinds that name a place a scenario can ask for (ARIA's standard ones; a map
#: declares more with ``MapInfo: GoalType Name=...`` / ``DockType Name=...``).
GOAL_KINDS = ("Goal", "GoalWithHeading")
DOCK_KINDS = ("Dock",)
HOME_KINDS = ("RobotHome",)
#: The name that always means the robot's home: the RobotHome, else the first dock.
HOME_NAME = "home"


@dataclass(frozen=True)
class Place:
    """A named pose of the map.

    Attributes:
        name: As written in the map (case kept).
        kind: The cairn's kind (``Goal``, ``GoalWithHeading``, ``Dock``, ``RobotHome``, a
            declared custom goal or dock type).
        xy_m: ``(x, y)`` world position [m].
        heading_rad: The pose's heading [rad] when the kind carries one (``...WithHeading``,
            docks), else None: any final heading will do.
        line: The map file's line it came from (for messages).
    """

    name: str
    kind: str
    xy_m: tuple[float, float]
    heading_rad: float | None = None
    line: int | None = None


def _empty(shape: tuple[int, ...]) -> np.ndarray:
    return np.zeros(shape, float)


@dataclass(frozen=True)
class MapFeatures:
    """The map's annotations.

    Attributes:
        forbidden_lines_m: ``(L, 2, 2)`` segments ``[[x0, y0], [x1, y1]]`` [m] the robot
            may not cross (ARIA ``ForbiddenLine``).
        forbidden_areas_m: ``(A, 4, 2)`` rectangles as corner polygons [m], rotation
            applied (ARIA ``ForbiddenArea``).
        places: Named places, in file order.
        sim_boxes_m: ``(B, 4, 2)`` boxes a simulator puts in its world (ARIA
            ``Sim.BoxObstacle`` sectors) as corner polygons [m]; not walls of the map.
        ignored: How many cairns of each other kind the map held (parsed, not used).
    """

    forbidden_lines_m: np.ndarray = field(default_factory=lambda: _empty((0, 2, 2)))
    forbidden_areas_m: np.ndarray = field(default_factory=lambda: _empty((0, 4, 2)))
    places: tuple[Place, ...] = ()
    sim_boxes_m: np.ndarray = field(default_factory=lambda: _empty((0, 4, 2)))
    ignored: dict[str, int] = field(default_factory=dict)

    @property
    def has_forbidden(self) -> bool:
        return len(self.forbidden_lines_m) > 0 or len(self.forbidden_areas_m) > 0

    def forbidden_outlines_m(self) -> list[np.ndarray]:
        """Every forbidden zone as a polyline ``(K, 2)`` [m] to draw: each line, and each
        area's outline closed on its first corner."""
        return list(self.forbidden_lines_m) + [np.vstack([a, a[:1]]) for a in self.forbidden_areas_m]

    def names(self) -> list[str]:
        """Every name a scenario may use, ``home`` first when the map has one."""
        out = [p.name for p in self.places if p.name]
        return ([HOME_NAME] if self.home() is not None and HOME_NAME not in out else []) + out

    def home(self) -> Place | None:
        """The RobotHome, else the first dock, else None."""
        for kinds in (HOME_KINDS, DOCK_KINDS):
            for p in self.places:
                if p.kind in kinds or (kinds is DOCK_KINDS and p.kind.startswith("Dock")):
                    return p
        return None

    def place(self, name: str) -> Place | None:
        """The place called ``name`` (exactly; ``home`` as `home`), else None."""
        for p in self.places:
            if p.name == name:
                return p
        return self.home() if name == HOME_NAME else None

    def sim_boxes_xyxy_m(self, step_m: float = 0.02) -> np.ndarray:
        """``(K, 4)`` axis-aligned boxes ``x0, y0, x1, y1`` [m] covering the sim boxes.

        An axis-aligned box is itself; a rotated one is covered by a staircase of boxes
        whose cells are ``step_m`` wide (its area within ``step_m`` of the rotated box),
        since every wall of the scene and the filter's ray caster are axis-aligned.
        """
        out = []
        for poly in self.sim_boxes_m:
            lo, hi = poly.min(axis=0), poly.max(axis=0)
            if _axis_aligned(poly):
                out.append([lo[0], lo[1], hi[0], hi[1]])
                continue
            n = np.maximum(1, np.ceil((hi - lo) / step_m).astype(int))
            xs = lo[0] + (np.arange(n[0]) + 0.5) * step_m
            ys = lo[1] + (np.arange(n[1]) + 0.5) * step_m
            gx, gy = np.meshgrid(xs, ys)
            inside = points_in_polygon(np.stack([gx.ravel(), gy.ravel()], 1), poly).reshape(gy.shape)
            r = merge_rectangles(inside).astype(float)
            out.extend((np.stack([lo[0] + r[:, 0] * step_m, lo[1] + r[:, 1] * step_m,
                                  lo[0] + r[:, 2] * step_m, lo[1] + r[:, 3] * step_m], 1)).tolist())
        return np.asarray(out, float).reshape(-1, 4)


def _axis_aligned(poly: np.ndarray, tol_m: float = 1e-9) -> bool:
    e = np.diff(np.vstack([poly, poly[:1]]), axis=0)
    return bool(np.all((np.abs(e[:, 0]) <= tol_m) | (np.abs(e[:, 1]) <= tol_m)))


def rectangle_corners(from_xy: tuple[float, float], to_xy: tuple[float, float], about_xy: tuple[float, float],
                      theta_rad: float) -> np.ndarray:
    """``(4, 2)`` corners of the rectangle spanned by ``from_xy``/``to_xy``, rotated by
    ``theta_rad`` about ``about_xy`` (counter-clockwise from the from-corner)."""
    (fx, fy), (tx, ty) = from_xy, to_xy
    c = np.array([[fx, fy], [tx, fy], [tx, ty], [fx, ty]], float)
    ca, sa = math.cos(theta_rad), math.sin(theta_rad)
    r = np.array([[ca, -sa], [sa, ca]])
    a = np.asarray(about_xy, float)
    return (c - a) @ r.T + a


def points_in_polygon(p_xy: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """``(N,)`` bool: which points ``(N, 2)`` lie inside the convex or simple polygon
    ``(V, 2)`` (even-odd rule, vectorised over the points)."""
    p = np.asarray(p_xy, float)
    inside = np.zeros(len(p), bool)
    x, y = p[:, 0], p[:, 1]
    for (x0, y0), (x1, y1) in zip(poly, np.roll(poly, -1, axis=0)):
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (x < xc)
    return inside
