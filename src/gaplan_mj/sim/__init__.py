"""The simulated world: the scene compiled from the map, the plant (the only user of
MuJoCo's ``MjData``), the faults, and the closed loop that runs the robot's software
(`gaplan_mj.nav`) against them."""

from .faults import world_scene
from .log import SimLog, SimResult
from .loop import mujoco_senses, simulate, start_yaw
from .plant import SONAR_NAMES, sonar_poses

__all__ = ["SONAR_NAMES", "SimLog", "SimResult", "mujoco_senses", "simulate", "sonar_poses", "start_yaw", "world_scene"]
