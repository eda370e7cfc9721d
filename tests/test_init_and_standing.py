"""Acceptance 4 (kinematic initialisation) and 5 (standing in dynamic mode), plus contact hand-off."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from mcret.robots import RobotModel, RobotState
from mcret.robots.state import integrate
from mcret.tasks import CoMTask, Contact, ContactNormalTask, PositionTask, PostureTask, TaskStack
from mcret.tasks.support import polygon_centroid, support_polygon

DT = 0.005
LINKS = {"right_foot": "RightSole", "left_foot": "LeftSole", "right_hand": "RightHand", "left_hand": "LeftHand"}


def test_kinematic_initialisation_from_zero_posture_reaches_half_sitting(robot: RobotModel) -> None:
    """QP (12) with K = 5: link tasks relative to the base, contact-orientation tasks on E1, posture."""
    reference = RobotState(robot)  # half-sitting: where the links of interest should end up
    state = RobotState(robot)
    q = pin.neutral(robot.model)
    q[2] = 1.0
    v = np.zeros(robot.nv)
    stack = TaskStack(robot, dt=DT, mode="kinematic")
    stack.set_fixed_base(True)  # on the lifter
    base = robot.base_frame_id
    tasks = []
    for name, surface in LINKS.items():
        fid = robot.surface(surface).frame_id
        task = PositionTask(name, fid, relative_to=base, stiffness=5, weight=100)
        task.set_target(PositionTask("ref", fid, relative_to=base).value(reference))
        tasks.append(stack.add_task(task))
    for name in ("right_foot", "left_foot"):
        stack.add_task(ContactNormalTask(f"{name}_normal", robot.surface(LINKS[name]).frame_id, [0, 0, 1],
                                         stiffness=5, weight=100))
    stack.add_task(PostureTask("posture", robot.nv, robot.half_sitting(), stiffness=5, weight=1))
    state.update(q, v)
    start = max(np.linalg.norm(t.compute_error(state)) for t in tasks)
    for _ in range(int(6.0 / DT)):
        state.update(q, v)
        q, v = integrate(robot.model, q, v, stack.solve(state).qdd, DT)
    state.update(q, v)
    assert start > 0.05  # it really started far away
    for task in tasks:
        assert np.linalg.norm(task.compute_error(state)) < 0.01, task.name
    assert np.max(np.abs(q[7:] - robot.half_sitting()[7:])) < 0.05
    assert np.max(np.abs(v)) < 0.05


def _feet_stack(robot: RobotModel) -> tuple[TaskStack, RobotState, CoMTask]:
    """Both feet in contact at half-sitting, the arms raised forward (shoulders at -1.5 rad: the CoM 3-7 cm
    ahead of the support centre), a CoM task to that centre and the posture task."""
    state = RobotState(robot)
    q = state.q.copy()
    for side in ("right", "left"):
        q[7 + robot.joint_index(robot.module.skeleton[f"{side}_shoulder"])] = -1.5
    state.update(q, np.zeros(robot.nv))
    stack = TaskStack(robot, dt=DT, mode="dynamic")
    for surface in ("RightSole", "LeftSole"):
        stack.add_contact(Contact(surface, robot.surface(surface)))
    corners = np.vstack([c.world_corners(state) for c in stack.contacts.values()])
    com = CoMTask("com", stiffness=10, weight=1000)
    com.set_target(polygon_centroid(support_polygon(corners)))
    stack.add_task(com)
    stack.add_task(PostureTask("posture", robot.nv, robot.half_sitting(), stiffness=1, weight=1))
    return stack, state, com


def test_standing_on_both_feet_converges_to_the_support_hull_centre(robot: RobotModel) -> None:
    stack, state, com = _feet_stack(robot)
    q, v = state.q.copy(), state.v.copy()
    first = float(np.linalg.norm(com.compute_error(state)))
    worst_contact_acc = 0.0
    for _ in range(int(3.0 / DT)):
        state.update(q, v)
        sol = stack.solve(state)
        for c in stack.contacts.values():
            acc = state.frame_jacobian(c.frame_id) @ sol.qdd + state.frame_drift(c.frame_id)
            # the stabilised constraint asks for −γ·(contact velocity), which is ≈ 0 here
            worst_contact_acc = max(worst_contact_acc, float(np.max(np.abs(acc))))
        q, v = integrate(robot.model, q, v, sol.qdd, DT)
    state.update(q, v)
    assert first > 0.02
    assert np.linalg.norm(com.compute_error(state)) < 1e-3
    assert worst_contact_acc < 1e-3
    for c in stack.contacts.values():
        assert np.max(np.abs(state.frame_velocity(c.frame_id))) < 1e-4


def test_contact_hand_off_ramps_the_force_to_zero_then_leaves_the_set(robot: RobotModel) -> None:
    stack, state, _ = _feet_stack(robot)
    hand = Contact("RightHand", robot.surface("RightHand"))
    stack.add_contact(hand)
    first = stack.solve(state)
    n_before = first.x.size
    stack.remove_contact("RightHand", handoff=0.05)
    bounds, totals = [], []
    while "RightHand" in stack.contacts:
        bounds.append(hand.force_upper_bound())
        sol = stack.solve(state)
        if "RightHand" in sol.forces:
            totals.append(float(sol.forces["RightHand"].max()))

            assert sol.forces["RightHand"].max() <= bounds[-1] + 1e-6
    assert len(bounds) == 11  # 0.05 s / 5 ms ticks, down to a zero bound
    assert bounds[-1] == 0.0 and np.all(np.diff(bounds) < 0)
    assert totals[-1] < 1e-6
    assert stack.solve(state).x.size == n_before - hand.n_forces
