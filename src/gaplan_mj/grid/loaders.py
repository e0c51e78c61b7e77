"""Map loaders: every input CONTRACT §2 names, each into an `OccupancyGrid`.

* ROS map_server YAML + PGM/PNG (every key: image, resolution, origin, negate,
  occupied_thresh, free_thresh, mode trinary/scale/raw),
* MovingAI ``.map`` (``type octile``; resolution from the scenario),
* ARIA/MobileSim ``.map`` (``2D-Map``: LINES and DATA in millimetres, rasterised, and its
  cairns: `gaplan_mj.grid.aria`),
* a plain image or ``.npy`` array plus a resolution,
* inline ``grid`` rows.

Image-like inputs (PGM, PNG, npy, inline rows, MovingAI) have row 0 at the top and are
flipped once here (the grid's row 0 is at the bottom).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..exceptions import MapError
from .aria import load_aria
from .maps import positive_resolution as _positive_resolution
from .maps import FREE, IMAGE_SUFFIXES, MOVINGAI_BLOCKED, MOVINGAI_PASSABLE, OCCUPIED, ROS_DEFAULTS, UNKNOWN, OccupancyGrid


def _read_image(path: Path, where: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Grey levels ``(H, W)`` in [0, 255] (row 0 = top) and alpha ``(H, W)`` or None."""
    from PIL import Image, UnidentifiedImageError

    if not path.is_file():
        raise MapError(f"{where}: image file '{path}' does not exist")
    try:
        with Image.open(path) as im:
            im.load()
            mode = im.mode
            if mode in ("I;16", "I;16B", "I;16L", "I"):
                arr = np.asarray(im, dtype=np.float64)
                peak = 65535.0 if arr.max(initial=0) > 255 else 255.0
                return arr * (255.0 / peak), None
            if mode == "P":
                im = im.convert("RGBA" if "transparency" in im.info else "RGB")
                mode = im.mode
            if mode == "1":
                im = im.convert("L")
                mode = "L"
            arr = np.asarray(im, dtype=np.float64)
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise MapError(f"{where}: image '{path.name}' cannot be read ({exc}); expected a complete PGM/PNG file") from None
    if arr.ndim == 2:
        return arr, None
    if mode in ("LA", "RGBA"):
        return arr[..., :-1].mean(axis=2), arr[..., -1]
    return arr.mean(axis=2), None


def classify_grey(
    grey: np.ndarray,
    alpha: np.ndarray | None,
    *,
    negate: int,
    occupied_thresh: float,
    free_thresh: float,
    mode: str,
) -> np.ndarray:
    """Grey levels (0-255) to occupancy values, as ROS map_server's image loader does.

    ``p = (255 - v) / 255`` (``v / 255`` with ``negate``); ``p > occupied_thresh`` is
    occupied, ``p < free_thresh`` free, the rest unknown (``trinary``), graded 1..99
    (``scale``; a fully transparent pixel is unknown). ``raw`` takes the pixel value as
    the occupancy percentage itself, classified by the same thresholds, values above
    100 unknown.
    """
    out = np.full(grey.shape, UNKNOWN, dtype=np.int8)
    if mode == "raw":
        v = np.rint(grey)
        p = v / 100.0
        known = v <= 100
        out[known & (p > occupied_thresh)] = OCCUPIED
        out[known & (p < free_thresh)] = FREE
        mid = known & (p <= occupied_thresh) & (p >= free_thresh)
        out[mid] = np.clip(v[mid], 1, 99).astype(np.int8)
        return out
    v = 255.0 - grey if negate else grey
    p = (255.0 - v) / 255.0
    occ = p > occupied_thresh
    free = p < free_thresh
    out[occ] = OCCUPIED
    out[free] = FREE
    if mode == "scale":
        mid = ~occ & ~free
        if alpha is not None:
            mid &= alpha > 0
        ratio = (p[mid] - free_thresh) / max(occupied_thresh - free_thresh, 1e-12)
        out[mid] = np.clip(np.rint(99 * ratio), 1, 99).astype(np.int8)
    return out


def _check_thresholds(where: str, occ: float, free: float) -> None:
    if not (0.0 <= free <= 1.0 and 0.0 <= occ <= 1.0):
        raise MapError(f"{where}: thresholds must lie in [0, 1] (free_thresh={free}, occupied_thresh={occ})")
    if free > occ:
        raise MapError(f"{where}: free_thresh {free} is above occupied_thresh {occ}; expected free_thresh <= occupied_thresh")


def load_ros_yaml(path: Path, *, unknown_free: bool = False) -> OccupancyGrid:
    """Load a ROS map_server map (YAML + image), honouring every key."""
    where = str(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise MapError(f"{where}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(doc, dict):
        raise MapError(f"{where}: a ROS map YAML must be a mapping with at least 'image' and 'resolution'")
    known = {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"}
    unknown = set(doc) - known
    if unknown:
        raise MapError(f"{where}: unknown key(s) {sorted(unknown)} in ROS map YAML; expected {sorted(known)}")
    if "image" not in doc:
        raise MapError(f"{where}: image: missing; a ROS map YAML names its image file, e.g. image: map.pgm")
    res = _positive_resolution(f"{where}: resolution", doc.get("resolution"))
    origin = doc.get("origin", [0.0, 0.0, 0.0])
    if not (isinstance(origin, (list, tuple)) and len(origin) in (2, 3)):
        raise MapError(f"{where}: origin: {origin!r} must be [x, y, yaw]")
    try:
        ox, oy = float(origin[0]), float(origin[1])
        yaw = float(origin[2]) if len(origin) == 3 else 0.0
    except (TypeError, ValueError):
        raise MapError(f"{where}: origin: {origin!r} must be three numbers [x, y, yaw]") from None
    if not all(math.isfinite(v) for v in (ox, oy, yaw)):
        raise MapError(f"{where}: origin: {origin!r} must be finite numbers")
    if abs(yaw) > 1e-9:
        raise MapError(
            f"{where}: origin: yaw {yaw} is not supported; gaplan_mj needs an axis-aligned map (yaw 0) — "
            "rotate the image instead"
        )
    mode = str(doc.get("mode", ROS_DEFAULTS["mode"]))
    if mode not in ("trinary", "scale", "raw"):
        raise MapError(f"{where}: mode: {mode!r} is not one of 'trinary', 'scale', 'raw'")
    try:
        negate = int(doc.get("negate", ROS_DEFAULTS["negate"]))
        occ_t = float(doc.get("occupied_thresh", ROS_DEFAULTS["occupied_thresh"]))
        free_t = float(doc.get("free_thresh", ROS_DEFAULTS["free_thresh"]))
    except (TypeError, ValueError):
        raise MapError(f"{where}: negate/occupied_thresh/free_thresh must be numbers") from None
    _check_thresholds(where, occ_t, free_t)
    image_path = (path.parent / str(doc["image"])).resolve()
    grey, alpha = _read_image(image_path, f"{where}: image")
    occ = classify_grey(grey, alpha, negate=negate, occupied_thresh=occ_t, free_thresh=free_t, mode=mode)
    return OccupancyGrid(
        occupancy=np.ascontiguousarray(occ[::-1]),
        resolution_m=res,
        origin_xy_m=(ox, oy),
        unknown_free=unknown_free,
        source=str(path),
        meta={"format": "ros", "mode": mode, "negate": negate, "occupied_thresh": occ_t, "free_thresh": free_t},
    )


def load_image(
    path: Path,
    resolution: Any,
    *,
    origin_xy_m: tuple[float, float] = (0.0, 0.0),
    unknown_free: bool = False,
    negate: int = 0,
    occupied_thresh: float = ROS_DEFAULTS["occupied_thresh"],
    free_thresh: float = ROS_DEFAULTS["free_thresh"],
    mode: str = "trinary",
) -> OccupancyGrid:
    """A plain image, read with ROS map_server's rules and defaults (dark = occupied)."""
    res = _positive_resolution(f"{path}: resolution", resolution)
    _check_thresholds(str(path), occupied_thresh, free_thresh)
    grey, alpha = _read_image(path, str(path))
    occ = classify_grey(grey, alpha, negate=negate, occupied_thresh=occupied_thresh, free_thresh=free_thresh, mode=mode)
    return OccupancyGrid(np.ascontiguousarray(occ[::-1]), res, origin_xy_m, unknown_free, str(path), {"format": "image"})


def load_npy(path: Path, resolution: Any, *, origin_xy_m=(0.0, 0.0), unknown_free: bool = False) -> OccupancyGrid:
    """A ``.npy`` array, row 0 = top: bool (True = blocked), or occupancy values
    (0..100 percent, negative = unknown, classified by ROS's default thresholds)."""
    res = _positive_resolution(f"{path}: resolution", resolution)
    try:
        arr = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise MapError(f"{path}: cannot read .npy array ({exc})") from None
    if arr.ndim != 2 or arr.size == 0:
        raise MapError(f"{path}: expected a 2-D array, got shape {arr.shape}")
    if arr.dtype == bool:
        occ = np.where(arr, OCCUPIED, FREE).astype(np.int8)
    elif np.issubdtype(arr.dtype, np.number):
        a = arr.astype(float)
        occ = np.full(a.shape, UNKNOWN, np.int8)
        occ[(a >= 0) & (a / 100 > ROS_DEFAULTS["occupied_thresh"])] = OCCUPIED
        occ[(a >= 0) & (a / 100 < ROS_DEFAULTS["free_thresh"])] = FREE
    else:
        raise MapError(f"{path}: array dtype {arr.dtype} is neither bool nor numeric")
    return OccupancyGrid(np.ascontiguousarray(occ[::-1]), res, tuple(origin_xy_m), unknown_free, str(path), {"format": "npy"})


def parse_inline_grid(rows: list[str], resolution: Any, *, where: str, origin_xy_m=(0.0, 0.0), unknown_free=False) -> OccupancyGrid:
    """Inline rows: '#' blocked, '.' free, '?' unknown; row 0 = top."""
    res = _positive_resolution(f"{where}.resolution", resolution)
    if not rows or not all(isinstance(r, str) for r in rows):
        raise MapError(f"{where}.grid: expected a non-empty list of strings such as ['#####', '#...#', '#####']")
    width = len(rows[0])
    lut = {"#": OCCUPIED, ".": FREE, "?": UNKNOWN}
    occ = np.empty((len(rows), width), np.int8)
    for i, row in enumerate(rows):
        if len(row) != width:
            raise MapError(f"{where}.grid[{i}]: row has {len(row)} characters, row 0 has {width}; all rows must be equally long")
        bad = sorted(set(row) - set(lut))
        if bad:
            raise MapError(f"{where}.grid[{i}]: unknown character(s) {bad}; use '#' blocked, '.' free, '?' unknown")
        occ[i] = [lut[c] for c in row]
    return OccupancyGrid(np.ascontiguousarray(occ[::-1]), res, tuple(origin_xy_m), unknown_free, f"{where}.grid", {"format": "inline"})


def load_movingai(path: Path, resolution: Any, *, origin_xy_m=(0.0, 0.0), where: str | None = None) -> OccupancyGrid:
    """A MovingAI benchmark map (``type octile``): '.', 'G', 'S' passable; '@', 'O', 'T', 'W' blocked."""
    where = where or str(path)
    res = _positive_resolution(f"{where}: resolution (MovingAI maps carry none; set map.resolution)", resolution)
    lines = path.read_text(errors="replace").splitlines()
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != "map":
        parts = lines[i].split()
        if len(parts) != 2:
            raise MapError(f"{where}: line {i + 1}: {lines[i]!r} is not a MovingAI header line ('type octile', 'height N', 'width N', 'map')")
        header[parts[0].lower()] = parts[1]
        i += 1
    if i == len(lines):
        raise MapError(f"{where}: no 'map' line; a MovingAI file has 'type', 'height', 'width' then 'map'")
    try:
        h, w = int(header["height"]), int(header["width"])
    except (KeyError, ValueError):
        raise MapError(f"{where}: header needs integer 'height' and 'width', got {header}") from None
    if header.get("type") != "octile" or h <= 0 or w <= 0:
        raise MapError(f"{where}: header type={header.get('type')!r} height={h} width={w}; expected 'type octile' and positive sizes")
    body = [ln.rstrip("\r\n") for ln in lines[i + 1 : i + 1 + h]]
    if len(body) != h or any(len(r) < w for r in body):
        raise MapError(f"{where}: header says {h} rows of {w} cells but the body has {len(body)} rows (shortest {min((len(r) for r in body), default=0)})")
    chars = np.array([list(r[:w]) for r in body])
    bad = set(np.unique(chars)) - MOVINGAI_PASSABLE - MOVINGAI_BLOCKED
    if bad:
        raise MapError(f"{where}: unknown terrain character(s) {sorted(bad)}; expected . G S @ O T W")
    occ = np.where(np.isin(chars, list(MOVINGAI_BLOCKED)), OCCUPIED, FREE).astype(np.int8)
    return OccupancyGrid(np.ascontiguousarray(occ[::-1]), res, tuple(origin_xy_m), False, str(path), {"format": "movingai"})


def load_map_file(path: Path, *, resolution: Any = None, unknown_free: bool = False, origin_xy_m=None, image_opts=None, where: str | None = None) -> OccupancyGrid:
    """Dispatch on the file: ``.yaml`` (ROS), ``.map`` (MovingAI or ARIA, told by the
    first line), an image, or ``.npy``."""
    where = where or str(path)
    if not path.is_file():
        raise MapError(f"{where}: map file '{path}' does not exist")
    suffix = path.suffix.lower()
    origin = tuple(origin_xy_m) if origin_xy_m is not None else (0.0, 0.0)
    if suffix in (".yaml", ".yml"):
        grid = load_ros_yaml(path, unknown_free=unknown_free)
        return grid
    if suffix == ".map":
        with path.open(errors="replace") as fh:
            first = fh.readline().strip()
        if first.startswith("2D-Map"):
            return load_aria(path, resolution, where=where)
        if first.lower().startswith("type"):
            g = load_movingai(path, resolution, origin_xy_m=origin, where=where)
            return OccupancyGrid(g.occupancy, g.resolution_m, g.origin_xy_m, unknown_free, g.source, g.meta)
        raise MapError(f"{where}: first line {first!r} is neither 'type octile' (MovingAI) nor '2D-Map' (ARIA/MobileSim)")
    if suffix in IMAGE_SUFFIXES:
        return load_image(path, resolution, origin_xy_m=origin, unknown_free=unknown_free, **(image_opts or {}))
    if suffix == ".npy":
        return load_npy(path, resolution, origin_xy_m=origin, unknown_free=unknown_free)
    raise MapError(f"{where}: unsupported map file type '{suffix}'; expected .yaml (ROS), .map (MovingAI/ARIA), an image or .npy")
