"""Robot-independent names for tests that run on every robot: the collision body that carries a frame."""

from __future__ import annotations

from mcret.robots import RobotModel


def body_of(robot: RobotModel, frame: str) -> str:
    """The collision body (hull) moving with ``frame``: the one on the same joint."""
    bodies = robot.bodies_moving_with(frame)
    if not bodies:
        raise LookupError(f"no collision body of {robot.name} moves with {frame}")
    return bodies[0]


def link_body(robot: RobotModel, link: str) -> str:
    """The collision body of a link of interest (``right_hand``, ``left_foot``, ...)."""
    return body_of(robot, robot.module.links_of_interest[link].frame)


def role_body(robot: RobotModel, role: str) -> str:
    """The collision body of a skeleton role (``chest``, ``right_knee``, ...): the body its joint moves."""
    return body_of(robot, robot.module.skeleton[role])
