"""The per-chain human → robot mapping of a scenario (``scale: auto``): limb length ratios, the robot
joints the limbs hang from, the person's heading from the hip line, and the box the arm targets keep out of.

Facts and choices are in ``docs/skeletons.md``.
"""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin

from mcret.motion.conventions import ARM, LEG, find_role, limb_of
from mcret.motion.mapping import Chain, KeepOut, SegmentPoint, point_trajectory
from mcret.motion.model import Motion
from mcret.robots.model import RobotModel
from mcret.robots.state import RobotState

HAND_CLEARANCE = 0.03  # [m] the keep-out box is inflated by this (a hand's half thickness plus a margin)


def polyline_length(points: list[np.ndarray]) -> float:
    """Length [m] of the polyline through the points."""
    return float(sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(points)))


def robot_chain(robot: RobotModel, roles: list[str], frame_id: int,
                state: RobotState | None = None) -> list[np.ndarray] | None:
    """World positions [m] of the robot frames at the skeleton ``roles`` and of the frame ``frame_id`` at its
    end, at ``state`` (default the reference posture); None when the robot module lacks one of the roles."""
    skeleton = robot.module.skeleton
    if not all(r in skeleton for r in roles):
        return None
    state = state if state is not None else RobotState(robot)
    return [state.frame_pose(robot.frame_id(f)).translation.copy() for f in [skeleton[r] for r in roles]] + [
        state.frame_pose(frame_id).translation.copy()]


def _roles_up_to(motion: Motion, limb: str, side: str, segment: str) -> list[str] | None:
    """The human segments of a limb's joints from its root down to the one ``segment`` hangs on."""
    roles = [f"{side}_{j}" for j in (ARM if limb == "arm" else LEG)]
    names = [find_role(motion.segments, r) for r in roles]
    if any(n is None for n in names):
        return None
    if segment in names:
        return roles[: names.index(segment) + 1]
    return roles  # a segment below the last joint (a hand, a finger, a toe): the whole limb


def body_scale(motion: Motion, robot: RobotModel, pelvis_scale: float | None) -> float:
    """s for the torso's own motion: the pelvis-height ratio when the person stands on the floor, else the
    ratio of leg lengths, else 1."""
    if pelvis_scale is not None:
        return pelvis_scale
    state = RobotState(robot)
    ratios = []
    for side in ("right", "left"):
        human = [find_role(motion.segments, f"{side}_{j}") for j in LEG]
        frames = [robot.module.skeleton.get(f"{side}_{j}") for j in LEG]
        if all(human) and all(frames):
            h = polyline_length([motion.positions[0, motion.index(n)] for n in human if n])
            r = polyline_length([state.frame_pose(robot.frame_id(f)).translation for f in frames if f])
            if h > 1e-3:
                ratios.append(r / h)
    return float(np.mean(ratios)) if ratios else 1.0


def limb_chains(motion: Motion, points: dict[str, SegmentPoint], targets: dict[str, int], robot: RobotModel,
                s_body: float) -> dict[str, Chain]:
    """A :class:`Chain` for every track (limbs by their length ratio, the rest by ``s_body``).

    Args:
        motion: the recording (frame 0 gives the person's limb lengths).
        points: track → its human point.
        targets: track → the robot frame id of its target point (the link's contact-surface frame).
        robot: the robot model (its ``skeleton`` frames at half-sitting).
        s_body: scale of the torso's motion.
    """
    state = RobotState(robot)
    chains: dict[str, Chain] = {}
    for track, point in points.items():
        chains[track] = Chain(None, None, s_body, s_body)
        limb = limb_of(point.segment)
        if limb is None:
            continue
        kind, side = limb
        roles = _roles_up_to(motion, kind, side, point.segment)
        frames = robot_chain(robot, roles, targets[track], state) if roles is not None else None
        if roles is None or frames is None:
            continue
        human = [motion.positions[0, motion.index(find_role(motion.segments, r) or "")] for r in roles]
        human.append(point_trajectory(motion, point)[0])
        h, r = polyline_length(human), polyline_length(frames)
        if h < 1e-3 or r < 1e-3:
            continue
        if kind == "arm":
            chains[track] = Chain(find_role(motion.segments, roles[0]), frames[0], s_body, r / h)
        else:
            chains[track] = Chain(None, None, s_body, r / h)
    return chains


def keep_out_box(robot: RobotModel) -> KeepOut | None:
    """The box around the robot's pelvis, legs and torso below the shoulders at half-sitting (collision hull
    vertices of the bodies outside the arms), inflated by :data:`HAND_CLEARANCE`; None without a skeleton."""
    skeleton = robot.module.skeleton
    shoulders = [skeleton[r] for r in ("right_shoulder", "left_shoulder") if r in skeleton]
    if not shoulders or not robot.hull_points:
        return None
    state = RobotState(robot)
    model = robot.model
    arm_joints = [model.frames[robot.frame_id(f)].parentJoint for f in shoulders]
    top = min(state.frame_pose(robot.frame_id(f)).translation[2] for f in shoulders)
    clouds = []
    for body, cloud in robot.hull_points.items():
        joint = model.frames[robot.frame_id(body)].parentJoint
        if any(a in model.supports[joint] for a in arm_joints):
            continue
        placement: pin.SE3 = state.data.oMi[joint]
        world = (placement.rotation @ cloud.T).T + placement.translation
        below = world[world[:, 2] < top]
        if below.size:
            clouds.append(below)
    if not clouds:
        return None
    allpts = np.vstack(clouds)
    return KeepOut(allpts.min(axis=0) - HAND_CLEARANCE, allpts.max(axis=0) + HAND_CLEARANCE)
