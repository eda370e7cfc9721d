"""Robot modules (data) and the Pinocchio model wrapper."""

from mcret.robots.loader import available_robots, load_robot, load_robot_module
from mcret.robots.model import RobotModel, Surface
from mcret.robots.state import RobotState

__all__ = ["RobotModel", "RobotState", "Surface", "available_robots", "load_robot", "load_robot_module"]
