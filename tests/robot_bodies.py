"""Robot-independent names for tests that run on every robot: the collision body that carries a frame."""

from __future__ import annotations

from mcret.robots import RobotModel


def body_of(robot: RobotModel, frame: str) -> str:
    """The collision body (hull) moving with ``frame``: the one on the same joint."""
    joint = robot.model.frames[robot.frame_id(frame)].parentJoint
    for body in robot.collision_body_names:
        if robot.model.frames[robot.frame_id(body)].parentJoint == joint:
            return body
    raise LookupError(f"no collision body of {robot.name} moves with {frame}")


def link_body(robot: RobotModel, link: str) -> str:
    """The collision body of a link of interest (``right_hand``, ``left_foot``, ...)."""
    return body_of(robot, robot.module.links_of_interest[link].frame)


def role_body(robot: RobotModel, role: str) -> str:
    """The collision body of a skeleton role (``chest``, ``right_knee``, ...): the body its joint moves."""
    frame = robot.model.frames[robot.frame_id(robot.module.skeleton[role])]
    for body in robot.collision_body_names:
        if robot.model.frames[robot.frame_id(body)].parentJoint == frame.parentJoint:
            return body
    raise LookupError(f"no collision body of {robot.name} moves with its {role}")
