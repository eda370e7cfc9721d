"""Every task's Jacobian and drift J̇q̇ against central finite differences on random JVRC-1 states."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from mcret.robots import RobotModel, RobotState
from mcret.tasks import CoMTask, ContactNormalTask, DirectionTask, OrientationTask, PositionTask, PostureTask, Task

EPS = 1e-6


def _moved(robot: RobotModel, state: RobotState, direction: np.ndarray, t: float) -> RobotState:
    moved = RobotState(robot)
    moved.update(pin.integrate(robot.model, state.q, t * direction), state.v)
    return moved


def _fd_derivative(robot: RobotModel, state: RobotState, direction: np.ndarray,
                   value: Callable[[RobotState], np.ndarray], lie: bool = False) -> np.ndarray:
    """d/dt value(q ⊕ t·direction) at t = 0 (for rotations: the world angular velocity)."""
    plus = value(_moved(robot, state, direction, EPS))
    minus = value(_moved(robot, state, direction, -EPS))
    if lie:
        return pin.log3(plus @ minus.T) / (2 * EPS)
    return (plus - minus) / (2 * EPS)


def _tasks(robot: RobotModel) -> list[tuple[Task, Callable[[Task, RobotState], np.ndarray], bool]]:
    rh = robot.surface("RightHand").frame_id
    lf = robot.surface("LeftSole").frame_id
    base = robot.base_frame_id
    pos_world = PositionTask("rh_world", rh)
    pos_base = PositionTask("rh_base", rh, relative_to=base)
    pos_foot = PositionTask("lf_base", lf, relative_to=base)
    ori = OrientationTask("rh_ori", rh)
    normal = ContactNormalTask("rh_normal", rh, env_normal=[0.3, -0.2, 1.0])
    shoulder, elbow = (robot.frame_id(robot.module.skeleton[r]) for r in ("right_shoulder", "right_elbow"))
    upper_arm = DirectionTask("upper_arm", shoulder, elbow)
    com_xy = CoMTask("com_xy")
    com_xyz = CoMTask("com_xyz", axes="xyz")
    posture = PostureTask("posture", robot.nv, robot.half_sitting())
    return [
        (pos_world, lambda t, s: t.value(s), False),
        (pos_base, lambda t, s: t.value(s), False),
        (pos_foot, lambda t, s: t.value(s), False),
        (ori, lambda t, s: s.frame_pose(t.frame_id).rotation, True),
        (normal, lambda t, s: s.frame_pose(t.frame_id).rotation, True),  # J q̇ = T ω: compared in the tangent
        (upper_arm, lambda t, s: t.value(s), False),
        (com_xy, lambda t, s: s.com[:2].copy(), False),
        (com_xyz, lambda t, s: s.com.copy(), False),
        (posture, lambda t, s: s.q[7:].copy(), False),
    ]


@pytest.mark.parametrize("seed", range(4))
def test_jacobian_matches_finite_differences(robot: RobotModel, seed: int, random_state) -> None:
    rng = np.random.default_rng(seed)
    state = random_state(robot, rng)
    for task, value, lie in _tasks(robot):
        J = task.compute_jacobian(state)
        assert J.shape == (task.dim, robot.nv)
        for _ in range(6):
            direction = rng.standard_normal(robot.nv)
            fd = _fd_derivative(robot, state, direction, lambda s, t=task, f=value: f(t, s), lie)
            if isinstance(task, ContactNormalTask):
                fd = task.tangent @ fd
            np.testing.assert_allclose(J @ direction, fd, atol=1e-6, rtol=1e-5, err_msg=task.name)
        np.testing.assert_allclose(task.compute_velocity(state), J @ state.v, atol=1e-9, err_msg=task.name)


@pytest.mark.parametrize("seed", range(4))
def test_drift_matches_finite_differences(robot: RobotModel, seed: int, random_state) -> None:
    """J̇q̇ = d/dt (J(q(t)) q̇) along q(t) = q ⊕ t q̇ (i.e. the task acceleration at q̈ = 0)."""
    rng = np.random.default_rng(100 + seed)
    state = random_state(robot, rng)
    for task, _, _ in _tasks(robot):
        fd = _fd_derivative(robot, state, state.v,
                            lambda s, t=task, v=state.v: t.compute_jacobian(s) @ v)
        np.testing.assert_allclose(task.compute_drift(state), fd, atol=2e-5, rtol=1e-4, err_msg=task.name)


def test_errors_point_toward_the_target(robot: RobotModel, rng: np.random.Generator, random_state) -> None:
    """A small step along J⁺e reduces every task's error (error sign and Jacobian agree)."""
    state = random_state(robot, rng, speed=0.0)
    for task, _, _ in _tasks(robot):
        if isinstance(task, PositionTask):
            task.set_target(task.value(state) + np.array([0.01, -0.02, 0.015]))
        elif isinstance(task, OrientationTask):
            task.set_target(pin.exp3(np.array([0.02, 0.01, -0.03])) @ state.frame_pose(task.frame_id).rotation)
        elif isinstance(task, CoMTask):
            task.set_target(state.com + 0.01)
        elif isinstance(task, ContactNormalTask):  # a surface normal 0.3 rad from the frame's z axis
            z = state.frame_pose(task.frame_id).rotation[:, 2]
            axis = np.cross(z, [0.0, 0.0, 1.0])
            task.set_normal(-(pin.exp3(0.3 * axis / np.linalg.norm(axis)) @ z))
        elif isinstance(task, DirectionTask):
            u = task.value(state)
            axis = np.cross(u, [0.0, 0.0, 1.0])
            task.set_target(pin.exp3(0.2 * axis / np.linalg.norm(axis)) @ u)
        elif isinstance(task, PostureTask):
            task.set_target(state.q[7:] + 0.01)
        e0 = task.compute_error(state)
        step = np.linalg.pinv(task.compute_jacobian(state)) @ e0
        after = RobotState(robot)
        after.update(pin.integrate(robot.model, state.q, 0.5 * step), state.v)
        assert np.linalg.norm(task.compute_error(after)) < 0.75 * np.linalg.norm(e0), task.name


@pytest.mark.parametrize("seed", range(3))
def test_cost_accumulation_equals_the_least_squares_form(robot: RobotModel, seed: int, random_state) -> None:
    """Tasks that accumulate their cost directly (fast paths) add exactly AᵀA and −Aᵀr of their
    ‖A q̈ − r‖² (A, r from the error/Jacobian/drift contract), with gains, weights and feed-forward."""
    rng = np.random.default_rng(200 + seed)
    state = random_state(robot, rng)
    for task, _, _ in _tasks(robot):
        task.weight = float(rng.uniform(0.5, 50.0))
        task.dim_weights = rng.uniform(0.1, 2.0, task.dim)
        task.set_gains(rng.uniform(1.0, 40.0, task.dim))
        task.set_reference_derivatives(rng.standard_normal(task.dim), rng.standard_normal(task.dim))
        if isinstance(task, CoMTask):
            task.set_target(state.com + rng.normal(0.0, 0.05, 3))
        H = np.zeros((robot.nv, robot.nv))
        g = np.zeros(robot.nv)
        task.add_to_cost(state, H, g)
        A, r = Task.least_squares(task, state)
        np.testing.assert_allclose(H, A.T @ A, atol=1e-9, rtol=1e-9, err_msg=task.name)
        np.testing.assert_allclose(g, -(A.T @ r), atol=1e-9, rtol=1e-9, err_msg=task.name)


def test_stack_cost_is_the_sum_of_the_task_costs(robot: RobotModel, random_state) -> None:
    """The stack's one product over stacked rows gives Σ AᵀA and −Σ Aᵀr of its tasks (plus its q̈
    regularisation), in kinematic mode where H is the task cost alone."""
    from mcret.tasks import TaskStack

    rng = np.random.default_rng(31)
    state = random_state(robot, rng)
    stack = TaskStack(robot, mode="kinematic", qdd_regularization=0.0)
    H_ref, g_ref = np.zeros((robot.nv, robot.nv)), np.zeros(robot.nv)
    for task, _, _ in _tasks(robot):
        task.weight = float(rng.uniform(0.5, 50.0))
        task.set_gains(rng.uniform(1.0, 40.0, task.dim))
        stack.add_task(task)
        A, r = Task.least_squares(task, state)
        H_ref += A.T @ A
        g_ref -= A.T @ r
    problem = stack.build(state)
    np.testing.assert_allclose(problem.H, H_ref, atol=1e-8, rtol=1e-10)
    np.testing.assert_allclose(problem.g, g_ref, atol=1e-8, rtol=1e-10)


def test_contact_normal_error_is_the_angle_between_the_surfaces(robot: RobotModel, rng: np.random.Generator,
                                                               random_state) -> None:
    """|e| = θ = acos φ for any angle, e lies along the turn ν_link → m, and the Jacobian keeps full rank
    at alignment (the scalar 1 − φ has a vanishing one there)."""
    state = random_state(robot, rng, speed=0.0)
    frame = robot.surface("RightHand").frame_id
    z = state.frame_pose(frame).rotation[:, 2]
    for angle in (0.0, 0.01, 0.5, 1.5, 2.5, 3.1):
        axis = np.cross(z, rng.standard_normal(3))
        axis /= np.linalg.norm(axis)
        m = pin.exp3(angle * axis) @ z  # m turned `angle` away from ν_link
        task = ContactNormalTask("n", frame, env_normal=-m)
        e = task.compute_error(state)
        assert task.value(state)[0] == pytest.approx(np.cos(angle), abs=1e-12)
        assert np.linalg.norm(e) == pytest.approx(angle, abs=1e-9)
        if angle > 0:  # the rotation about T^T e takes ν_link onto m
            turn = task.tangent.T @ e
            np.testing.assert_allclose(pin.exp3(turn) @ z, m, atol=1e-9)
        assert np.linalg.matrix_rank(task.compute_jacobian(state)) == 2
