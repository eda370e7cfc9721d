"""Whole-body tracking: the robot segments that follow the person's (torso, head, arms), their references and
tasks. The human side is :mod:`mcret.motion.segments`; choices and conventions are in ``docs/whole_body.md``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mcret.motion.blend import fade
from mcret.motion.mapping import HumanReferences
from mcret.motion.references import SegmentSource
from mcret.motion.segments import (
    DIRECTIONS,
    FRAMES,
    ROBOT_FRAMES,
    SEGMENTS,
    SegmentKind,
    SegmentReferences,
    kind_of,
    roles_needed,
)
from mcret.robots.model import RobotModel
from mcret.robots.state import RobotState
from mcret.scenario.schema import Gain, WholeBody
from mcret.tasks.base import Task
from mcret.tasks.link import DirectionTask, OrientationTask


@dataclass
class RobotSegment:
    """A robot segment that follows a human one.

    Attributes:
        name: the segment (a key of :data:`mcret.motion.segments.SEGMENTS`).
        kind: ``frame`` (the link's orientation) or ``direction`` (from one frame origin to another).
        frames: the link frame id (frame), or the two frame ids (direction).
        rest: the link's orientation with the robot upright in its zero posture (frame segments): the
            target of the link is the segment's rotation times this.
        gain: its task's gains.
        arm_of: the links of interest on this arm (direction segments): the task is dropped while one of them
            is put on a surface or in contact.
    """

    name: str
    kind: SegmentKind
    frames: tuple[int, ...]
    rest: np.ndarray
    gain: Gain
    arm_of: tuple[str, ...] = ()

    def make_task(self) -> Task:
        """The segment's task (named ``whole_body/<segment>``)."""
        g = self.gain
        name = f"whole_body/{self.name}"
        gains = {"stiffness": g.stiffness, "damping": g.damping, "weight": g.weight, "max_error": g.max_error}
        if self.kind == "frame":
            return OrientationTask(name, self.frames[0], **gains)
        return DirectionTask(name, self.frames[0], self.frames[1], **gains)

    def set_target(self, task: Task, value: np.ndarray, rate: np.ndarray) -> None:
        """Point the task at a segment reference (value, rate)."""
        if isinstance(task, OrientationTask):
            task.set_target(value @ self.rest, rate)
        elif isinstance(task, DirectionTask):
            task.set_target(value, rate)

    def value(self, state: RobotState) -> np.ndarray:
        """The robot segment now, comparable with a reference: a rotation (the link's, rest removed) or a
        unit vector."""
        if self.kind == "frame":
            return state.frame_rotation(self.frames[0]) @ self.rest.T
        d = state.frame_position(self.frames[1]) - state.frame_position(self.frames[0])
        return d / np.linalg.norm(d)


def robot_segments(robot: RobotModel, spec: WholeBody, names: list[str],
                   link_frames: dict[str, int]) -> list[RobotSegment]:
    """The robot segments of ``names`` that have a gain, from the robot module's skeleton.

    Args:
        link_frames: each link of interest's frame id (to find which links an arm carries).
    """
    skeleton = robot.module.skeleton
    upright = RobotState(robot)
    q = robot.half_sitting()
    q[3:7] = [0.0, 0.0, 0.0, 1.0]
    q[7:] = 0.0
    upright.update(q, np.zeros(robot.nv))
    out = []
    for name in names:
        gain = spec.gain_of(name)
        if gain is None or any(r not in skeleton for r in roles_needed([name])):
            continue  # a default group the robot has no links for (explicit ones are checked at load)
        if name in FRAMES:
            fid = robot.frame_id(skeleton[ROBOT_FRAMES[name]])
            out.append(RobotSegment(name, "frame", (fid,), upright.frame_pose(fid).rotation.copy(), gain))
        else:
            a, b = (robot.frame_id(skeleton[r]) for r in DIRECTIONS[name])
            end_joint = robot.model.frames[b].parentJoint
            carried = tuple(link for link, fid in link_frames.items()
                            if end_joint in robot.model.supports[robot.model.frames[fid].parentJoint])
            out.append(RobotSegment(name, "direction", (a, b), np.eye(3), gain, carried))
    return out


def segment_references(references: object, spec: WholeBody | None) -> SegmentReferences | None:
    """The human segment references of a recording's link references (None without whole-body tracking or
    for references that are not a recording's)."""
    if spec is None or not isinstance(references, HumanReferences):
        return None
    return SegmentReferences(references.motion, references.yaw, references.smoothing, SEGMENTS)


class BlendedSegments:
    """Segment references that start where the robot's segments are and blend into the person's over
    ``duration`` [s] (the same minimum-jerk s(τ) as the link references: geodesic for rotations and
    directions), so that no segment jumps when tracking starts.

    Args:
        inner: the person's segment references.
        start: segment → the robot segment's value at t = 0.
        duration: blend time T [s].
    """

    def __init__(self, inner: SegmentSource, start: dict[str, np.ndarray], duration: float) -> None:
        self.inner = inner
        self.start = {k: np.asarray(v, dtype=float).copy() for k, v in start.items()}
        self.duration = float(duration)

    def sample(self, name: str, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(value, rate) of a segment at tracking time t [s]."""
        value, rate = self.inner.sample(name, t)
        v0 = self.start.get(name)
        if v0 is None or self.duration <= 0.0 or t >= self.duration:
            return value, rate
        w, dw, _ = fade(t / self.duration)
        s, ds = 1.0 - w, -dw / self.duration  # the links' minimum-jerk profile s(t/T) and its time derivative
        if kind_of(name) == "frame":
            gap = pin.log3(value @ v0.T)  # the rotation from where the robot's segment was to the person's
            return pin.exp3(s * gap) @ v0, s * rate + ds * gap
        axis = np.cross(v0, value)
        sin, cos = float(np.linalg.norm(axis)), float(v0 @ value)
        if sin < 1e-9:
            return (value, s * rate) if cos > 0 else (v0, np.zeros(3))
        angle = np.arctan2(sin, cos)
        turn = axis / sin
        u = pin.exp3(s * angle * turn) @ v0
        return u, s * rate + ds * angle * np.cross(turn, u)
