"""The AmigoBot: its MJCF (``models/amigobot.xml``, shipped as package data) and the
numbers the robot's software uses, read from that file once, so that the model and the
software cannot disagree. Plain XML parsing: nothing here needs MuJoCo."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

#: The packaged models (top-level ``models/`` in the repository, mapped by pyproject).
MODEL_DIR = Path(__file__).resolve().parent / "models"


def model_path() -> Path:
    """``amigobot.xml``: packaged with gaplan_mj, or at the repository's top level."""
    packaged = MODEL_DIR / "amigobot.xml"
    if packaged.is_file():
        return packaged
    return Path(__file__).resolve().parents[3] / "models" / "amigobot.xml"


@dataclass(frozen=True)
class RobotNumbers:
    """Lengths in metres, in the body frame (x forward, y left, on the axle)."""

    wheel_radius_m: float
    track_m: float
    tick_m: float
    #: ARIA's RobotRadius: the planning disc before the margin
    robot_radius_m: float
    #: the collision outline: front and rear of the axle, half-width, farthest corner
    front_m: float
    rear_m: float
    half_width_m: float
    circumradius_m: float


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split()]


def read(path: Path) -> RobotNumbers:
    root = ET.parse(path).getroot()
    numeric = {n.get("name"): _floats(n.get("data"))[0] for n in root.iter("numeric")}
    wheel_geom = next(d.find("geom") for d in root.iter("default") if d.get("class") == "wheel")
    bodies = {b.get("name"): b for b in root.iter("body")}
    y_l = _floats(bodies["left_wheel"].get("pos"))[1]
    y_r = _floats(bodies["right_wheel"].get("pos"))[1]
    mesh = next(m for m in root.iter("mesh") if m.get("name") == "body_octagon")
    v = _floats(mesh.get("vertex"))
    xy = list(zip(v[0::3], v[1::3]))
    return RobotNumbers(
        wheel_radius_m=_floats(wheel_geom.get("size"))[0],
        # rounded to the MJCF's own precision: y_l - y_r in binary is not 2 * 0.0909
        track_m=round(y_l - y_r, 9),
        tick_m=numeric["aria_tick_m"],
        robot_radius_m=numeric["aria_robot_radius_m"],
        front_m=max(x for x, _ in xy),
        rear_m=-min(x for x, _ in xy),
        half_width_m=max(abs(y) for _, y in xy),
        circumradius_m=max(math.hypot(x, y) for x, y in xy),
    )


#: The AmigoBot's numbers, from its MJCF.
AMIGOBOT = read(model_path())
