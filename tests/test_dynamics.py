"""Dynamic-mode QP solutions against Pinocchio's RNEA and point-force Jacobians (constraints 2–5)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mcret.robots import RobotModel, RobotState
from mcret.tasks import CoMTask, Contact, PositionTask, PostureTask, TaskStack, friction_generators


def _standing_stack(robot: RobotModel, formulation: str, hands: bool = False) -> tuple[TaskStack, RobotState]:
    state = RobotState(robot)
    stack = TaskStack(robot, mode="dynamic", formulation=formulation)  # type: ignore[arg-type]
    names = ["RightSole", "LeftSole", *(["RightHand", "LeftHand"] if hands else [])]
    for name in names:
        stack.add_contact(Contact(name, robot.surface(name)))
    com = stack.add_task(CoMTask("com", stiffness=10, weight=1000))
    com.set_target(state.com + np.array([0.03, -0.02, 0.0]))
    stack.add_task(PostureTask("posture", robot.nv, robot.half_sitting(), stiffness=1, weight=1))
    rh = stack.add_task(PositionTask("rh", robot.surface("RightHand").frame_id, stiffness=40, weight=100))
    rh.set_target(state.frame_pose(robot.surface("RightHand").frame_id).translation + np.array([0.1, 0, 0.1]))
    return stack, state


def _point_force_torques(robot: RobotModel, state: RobotState, stack: TaskStack, forces: dict) -> np.ndarray:
    """Σ J_cornerᵀ F_corner, from each corner's own point Jacobian (independent of the wrench map)."""
    total = np.zeros(robot.nv)
    for name, f in forces.items():
        contact = stack.contacts[name]
        pose = state.frame_pose(contact.frame_id)
        Jf = state.frame_jacobian(contact.frame_id)
        g = friction_generators(contact.mu) * np.array([[1.0], [1.0], [-1.0]])
        for i, corner in enumerate(contact.surface.corners):
            F = pose.rotation @ (g @ f[4 * i:4 * i + 4])
            r = pose.rotation @ corner
            J_point = Jf[:3] - pin.skew(r) @ Jf[3:]
            total += J_point.T @ F
    return total


@pytest.mark.parametrize("formulation", ["nullspace", "reduced", "full"])
@pytest.mark.parametrize("hands", [False, True])
def test_dynamics_residual_forces_and_torques(robot: RobotModel, formulation: str, hands: bool) -> None:
    stack, state = _standing_stack(robot, formulation, hands)
    rng = np.random.default_rng(7)
    for _ in range(3):
        v = 0.05 * rng.standard_normal(robot.nv)
        state.update(state.q, v)
        sol = stack.solve(state)
        assert sol.tau is not None
        rnea = pin.rnea(robot.model, robot.model.createData(), state.q, state.v, sol.qdd)  # M q̈ + N
        S_u = np.concatenate([np.zeros(6), sol.tau])
        residual = rnea - S_u - _point_force_torques(robot, state, stack, sol.forces)
        assert np.max(np.abs(residual)) < 1e-6
        for f in sol.forces.values():
            assert f.min() >= -1e-7
        assert np.all(np.abs(sol.tau) <= robot.tau_max + 1e-6)
        assert all(np.isfinite(sol.x))


def test_torque_limits_bind(robot: RobotModel) -> None:
    """With tight torque limits, |u| stays within them even when the tasks ask for more."""
    stack, state = _standing_stack(robot, "reduced")
    saved = robot.tau_max.copy()
    try:
        robot.tau_max[:] = np.maximum(saved * 0.0 + 60.0, 0)
        sol = stack.solve(state)
        assert sol.tau is not None
        assert np.max(np.abs(sol.tau)) <= 60.0 + 1e-6
    finally:
        robot.tau_max[:] = saved


@pytest.mark.parametrize("other", ["full", "nullspace"])
def test_formulations_agree(robot: RobotModel, other: str) -> None:
    reduced, state = _standing_stack(robot, "reduced", hands=True)
    second, _ = _standing_stack(robot, other, hands=True)
    a, b = reduced.solve(state), second.solve(state)
    np.testing.assert_allclose(a.qdd, b.qdd, atol=1e-4)
    assert a.tau is not None and b.tau is not None
    # N·m; both solved to eps_abs = 1e-7, the 4-contact internal forces set only by a weak regularisation
    np.testing.assert_allclose(a.tau, b.tau, atol=0.1)
    for name in a.wrenches:
        np.testing.assert_allclose(a.wrenches[name], b.wrenches[name], atol=5e-2)


def test_nullspace_formulation_holds_contacts_exactly(robot: RobotModel) -> None:
    stack, state = _standing_stack(robot, "nullspace", hands=True)
    sol = stack.solve(state)
    for c in stack.contacts.values():
        acc = state.frame_jacobian(c.frame_id) @ sol.qdd + state.frame_drift(c.frame_id)
        target = -stack.contact_gain * state.frame_velocity(c.frame_id)
        np.testing.assert_allclose(acc, target, atol=1e-9)


def test_wrenches_balance_gravity_at_rest(robot: RobotModel) -> None:
    """At rest with q̈ ≈ 0 tasks, the contact forces carry the robot's weight (Newton)."""
    state = RobotState(robot)
    stack = TaskStack(robot, mode="dynamic")
    for name in ("RightSole", "LeftSole"):
        stack.add_contact(Contact(name, robot.surface(name)))
    stack.add_task(PostureTask("posture", robot.nv, robot.half_sitting(), stiffness=1, weight=1))
    sol = stack.solve(state)
    total = sum(sol.wrenches.values())
    m_com_acc = robot.mass * (state.com_jacobian @ sol.qdd + state.com_drift)
    np.testing.assert_allclose(total[:3], m_com_acc + np.array([0, 0, robot.mass * 9.81]), atol=1e-3)


def test_softened_problem_solves_an_inconsistent_problem(robot: RobotModel) -> None:
    """A contact row repeated with another right-hand side is infeasible; softened, it solves, with the
    floating-base dynamics rows still exact and the box bounds (f ≥ 0) kept."""
    import copy

    from mcret.tasks.solver import ProxsuiteSolver, QPError
    from mcret.tasks.stack import softened_problem

    stack, state = _standing_stack(robot, "reduced")
    hard = stack.build(state)
    bad = copy.copy(hard)
    bad.A = np.vstack([hard.A, hard.A[6:7]])
    bad.b = np.concatenate([hard.b, hard.b[6:7] + 1.0])
    with pytest.raises(QPError):
        ProxsuiteSolver().solve(bad)
    soft = softened_problem(bad, 1e8)
    x = ProxsuiteSolver().solve(soft)[: bad.shape[0]]
    assert np.max(np.abs(bad.A[:6] @ x - bad.b[:6])) < 1e-6
    assert np.all(x >= bad.lb - 1e-7) and np.all(x <= bad.ub + 1e-7)
    # the two contradictory rows (1 apart) share the violation equally: residuals +0.5 and −0.5
    assert bad.A[6] @ x - bad.b[6] == pytest.approx(0.5, abs=1e-3)
    assert bad.A[-1] @ x - bad.b[-1] == pytest.approx(-0.5, abs=1e-3)


def test_minimal_problem_is_solvable_and_keeps_base_dynamics(robot: RobotModel) -> None:
    from mcret.tasks.solver import ProxsuiteSolver
    from mcret.tasks.stack import minimal_problem

    stack, state = _standing_stack(robot, "reduced", hands=True)
    hard = stack.build(state)
    x = ProxsuiteSolver().solve(minimal_problem(hard, 1e4))
    assert np.max(np.abs(hard.A[:6] @ x - hard.b[:6])) < 1e-6
    assert np.all(x >= hard.lb - 1e-7)
    # with the contact rows in the cost, the contacts are (nearly) held
    assert np.max(np.abs(hard.A[6:] @ x - hard.b[6:])) < 0.05


def test_a_new_contact_takes_its_load_over_the_engage_ramp(robot: RobotModel) -> None:
    """Both feet put down at once with the CoM held (they must carry the robot's weight): for the ramp's k-th
    tick each foot's force coefficients sum to at most k/N of the weight, and the ramp is lifted after N."""
    state = RobotState(robot)
    stack = TaskStack(robot, mode="dynamic")
    stack.add_task(PostureTask("posture", robot.nv, robot.half_sitting(), stiffness=1, weight=1))
    stack.add_task(CoMTask("com", axes="xyz", stiffness=10, weight=1000)).set_target(state.com)  # hold it up
    ticks, weight = 20, robot.mass * 9.81
    for name in ("RightSole", "LeftSole"):
        stack.add_contact(Contact(name, robot.surface(name)), engage=ticks * stack.dt)
    loads = []
    for _ in range(ticks + 2):
        sol = stack.solve(state)
        loads.append([float(np.sum(sol.forces[n])) for n in ("RightSole", "LeftSole")])
    for k, load in enumerate(loads[:ticks], start=1):
        assert max(load) <= weight * k / ticks * (1 + 1e-6) + 1e-4  # up to the solver's tolerance
    assert not stack.contacts["RightSole"].engaging
    assert sum(loads[0]) < 0.5 * sum(loads[ticks])  # the ramp really held the hands back at first
