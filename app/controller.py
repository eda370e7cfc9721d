"""Assemble a controller from a loaded scenario: robot, stack, collisions, links, events, machine."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mcret.fsm.machine import RetargetingMachine, compile_scenario
from mcret.robots.model import RobotModel
from mcret.robots.module import CollisionPairSpec
from mcret.robots.state import RobotState
from mcret.scenario.loader import LoadedScenario, build_scene, motion_references
from mcret.scenario.schema import FileMotion, Scenario, StreamMotion
from mcret.states.base import State
from mcret.states.context import (
    ContactEvent,
    Context,
    LinkRuntime,
    References,
)
from mcret.states.segments import robot_segments, segment_references
from mcret.tasks.collision import CollisionAvoidance, box
from mcret.tasks.stack import TaskStack


@dataclass
class Controller:
    """A ready-to-run controller."""

    loaded: LoadedScenario
    robot: RobotModel
    ctx: Context
    machine: RetargetingMachine


def initial_configuration(robot: RobotModel, scenario: Scenario) -> np.ndarray:
    """Where the robot starts on the lifter: zero posture (or half-sitting), base at the nominal height."""
    q = robot.half_sitting()
    if scenario.init.start == "zero":
        q[7:] = 0.0
    q[2] += scenario.init.lift
    return q


def _track_name(s: Scenario, link: str) -> str:
    """The reference track of a link: a keyframe track (``human`` or the link's name); for a motion file,
    the link's own name (the references are per link, mapped from its human point)."""
    if isinstance(s.motion, FileMotion | StreamMotion):
        return link
    return s.links[link].human or link


def build_controller(loaded: LoadedScenario, robot: RobotModel, references: References | None = None,
                     overrides: dict[str, State] | None = None) -> Controller:
    """Build the context and the machine of a scenario (no backend involved)."""
    s = loaded.scenario
    if s.torque_limits:
        robot.set_torque_limits(s.torque_limits)
    scene = build_scene(s)
    refs = references if references is not None else motion_references(loaded, robot)
    state = RobotState(robot)
    stack = TaskStack(robot, dt=s.dt, mode="kinematic", solver=s.solver, contact_gain=s.contact_gain,
                      formulation=s.formulation)
    pairs: list[CollisionPairSpec] = []
    if s.self_collisions == "robot":
        pairs += list(robot.module.self_collisions)
    elif isinstance(s.self_collisions, list):
        pairs += s.self_collisions
    if s.collisions == "auto":
        dampers = robot.module.environment_collisions
        pairs += [CollisionPairSpec(body1=b, body2=box.name, **dampers.of(b).model_dump())
                  for box in scene.boxes for b in robot.collision_body_names]
    else:
        pairs += s.collisions
    env_bodies = [box(b.name, tuple(b.size), tuple(b.pose.translation),
                      tuple(pin.rpy.matrixToRpy(b.pose.rotation))) for b in scene.boxes]
    collisions = CollisionAvoidance(robot, pairs, env_bodies) if pairs else None
    stack.set_collisions(collisions)
    links: dict[str, LinkRuntime] = {}
    for name, spec in s.links.items():
        loi = robot.module.links_of_interest[spec.robot_link or name]
        surface = robot.surface(loi.surface)
        links[name] = LinkRuntime(name=name, surface=surface, frame_id=surface.frame_id,
                                  bodies=[*robot.bodies_moving_with(loi.frame),
                                          *(b for b in loi.contact_links if b in robot.collision_body_names)],
                                  track=_track_name(s, name) if spec.track else None, contact=spec.contact,
                                  touch_bodies=tuple(b for b in loi.contact_links if b in robot.collision_body_names))
    events = [ContactEvent(e.link, e.surface, e.t, e.type) for e in loaded.events]
    hs = robot.module.half_sitting.base
    nominal = pin.SE3(pin.rpy.rpyToMatrix(np.asarray(hs.rpy, dtype=float)), np.asarray(hs.xyz, dtype=float))
    ctx = Context(robot=robot, state=state, stack=stack, scene=scene, references=refs, links=links,
                  events=events, gains=s.resolved_gains(),
                  stabilize=s.stabilize, init=s.init, mu=s.mu, dt=s.dt, collisions=collisions, nominal_base=nominal,
                  release=s.release)
    spec = s.resolved_whole_body()
    human_segments = segment_references(refs, spec)
    if spec is not None and human_segments is not None:
        ctx.segment_references = human_segments
        ctx.segments = robot_segments(robot, spec, human_segments.names,
                                      {name: link.frame_id for name, link in links.items()})
    q0 = initial_configuration(robot, s)
    state.update(q0, np.zeros(robot.nv))
    spec = compile_scenario(loaded, robot.joint_names)
    return Controller(loaded, robot, ctx, RetargetingMachine(ctx, overrides, spec))
