"""The active-set shortcut (tasks/kkt.py) against proxsuite and against the KKT conditions themselves."""

from __future__ import annotations

import numpy as np
import pytest

from mcret.robots import RobotModel, RobotState
from mcret.tasks import CoMTask, Contact, PositionTask, PostureTask, TaskStack
from mcret.tasks.kkt import ActiveSet, KKTPoint, solve_on_active_set
from mcret.tasks.problem import QPProblem, VariableLayout
from mcret.tasks.solver import ProxsuiteSolver


def _random_qp(rng: np.random.Generator, n: int = 14, k: int | None = 9, n_eq: int = 3, n_in: int = 6) -> QPProblem:
    """A strictly convex QP whose H is dense on its first k variables and diagonal after (k=None: dense)."""
    dense = n if k is None else k
    R = rng.standard_normal((dense, dense))
    H = np.zeros((n, n))
    H[:dense, :dense] = R @ R.T + 0.1 * np.eye(dense)
    H[np.arange(dense, n), np.arange(dense, n)] = rng.uniform(0.5, 2.0, n - dense)
    g = 3.0 * rng.standard_normal(n)
    A = rng.standard_normal((n_eq, n))
    b = rng.standard_normal(n_eq)
    C = rng.standard_normal((n_in, n))
    l = np.where(rng.uniform(size=n_in) < 0.5, -np.inf, -0.5)  # noqa: E741
    u = np.full(n_in, 0.8)
    lb, ub = np.full(n, -0.6), np.full(n, 0.7)
    lb[::4] = -np.inf
    return QPProblem(H, g, A, b, C, l, u, lb, ub, VariableLayout(nv=n), "kinematic", diagonal_from=k)


def _reference(problem: QPProblem) -> tuple[np.ndarray, ActiveSet]:
    solver = ProxsuiteSolver(eps_abs=1e-10, hot_start=False)
    x = solver.solve(problem)
    assert solver._last is not None
    return x, ActiveSet.from_multipliers(solver._last.z, problem.C.shape[0])


def _kkt_residuals(p: QPProblem, point: KKTPoint, active: ActiveSet) -> dict[str, float]:
    """Each KKT condition's violation, computed from the problem data alone."""
    n_in = p.C.shape[0]
    zc, zb = point.z[:n_in], point.z[n_in:]
    x = point.x
    cx = p.C @ x
    stationarity = p.H @ x + p.g + p.A.T @ point.y + p.C.T @ zc + zb
    primal = max(np.abs(p.A @ x - p.b).max(), (p.lb - x).max(), (x - p.ub).max(), (p.l - cx).max(),
                 (cx - p.u).max(), 0.0)
    # complementarity: a nonzero multiplier only on a constraint that holds with equality
    comp = max(np.abs(zc * np.where(zc < 0, cx - p.l, np.where(zc > 0, p.u - cx, 0.0))).max(),
               np.abs(zb * np.where(zb < 0, x - p.lb, np.where(zb > 0, p.ub - x, 0.0))).max())
    signs = max(zc[active.rows_lower].max(initial=0.0), -zc[active.rows_upper].min(initial=0.0),
                zb[active.box_lower].max(initial=0.0), -zb[active.box_upper].min(initial=0.0))
    return {"stationarity": float(np.abs(stationarity).max()), "primal": float(primal),
            "complementarity": float(comp), "signs": float(signs)}


@pytest.mark.parametrize("k", [9, None, 0])
def test_shortcut_on_the_true_active_set_is_the_optimum(k: int | None) -> None:
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(30):
        problem = _random_qp(rng, k=k)
        x_ref, active = _reference(problem)
        point = solve_on_active_set(problem, active)
        if active.size == 0:
            assert point is not None
        if point is None:
            continue  # a degenerate reference active set (e.g. more rows than free variables)
        checked += 1
        np.testing.assert_allclose(point.x, x_ref, atol=1e-6)
        res = _kkt_residuals(problem, point, active)
        assert res["stationarity"] < 1e-8
        assert res["primal"] < 1e-7
        assert res["complementarity"] < 1e-6
        assert res["signs"] <= 1e-7
    assert checked >= 25
    assert any(_reference(_random_qp(np.random.default_rng(s), k=k))[1].size for s in range(5))


def test_a_missing_active_constraint_is_rejected() -> None:
    rng = np.random.default_rng(5)
    rejected = 0
    for _ in range(20):
        problem = _random_qp(rng)
        _, active = _reference(problem)
        if not active.size:
            continue
        empty = ActiveSet(np.zeros_like(active.rows_lower), np.zeros_like(active.rows_upper),
                          np.zeros_like(active.box_lower), np.zeros_like(active.box_upper))
        assert solve_on_active_set(problem, empty) is None  # its minimiser violates a constraint
        rejected += 1
    assert rejected >= 10


def test_a_wrongly_active_bound_is_rejected_by_its_multiplier_sign() -> None:
    """min ½‖x − c‖² on 0 ≤ x ≤ 1 with c inside: holding x₀ at 0 is feasible but has the wrong sign."""
    n = 3
    c = np.array([0.5, 0.2, 0.9])
    problem = QPProblem(np.eye(n), -c, np.zeros((0, n)), np.zeros(0), np.zeros((0, n)), np.zeros(0),
                        np.zeros(0), np.zeros(n), np.ones(n), VariableLayout(nv=n), "kinematic")
    none = np.zeros(n, dtype=bool)
    at_zero = np.array([True, False, False])
    wrong = ActiveSet(np.zeros(0, bool), np.zeros(0, bool), at_zero, none)
    assert solve_on_active_set(problem, wrong) is None
    right = solve_on_active_set(problem, ActiveSet(np.zeros(0, bool), np.zeros(0, bool), none, none))
    assert right is not None
    np.testing.assert_allclose(right.x, c, atol=1e-12)
    # moved outside the box, the bound becomes right: x₀ = 0 with multiplier −(x₀ − c₀) < 0 (lower)
    problem.g = -np.array([-0.4, 0.2, 0.9])
    point = solve_on_active_set(problem, wrong)
    assert point is not None
    assert point.x[0] == 0.0 and point.z[0] == pytest.approx(-0.4)


def test_singular_guesses_are_rejected() -> None:
    rng = np.random.default_rng(11)
    problem = _random_qp(rng, n_in=0)
    problem.A = np.vstack([problem.A, problem.A[:1]])  # a repeated equality row
    problem.b = np.concatenate([problem.b, problem.b[:1]])
    none_in, none_box = np.zeros(0, bool), np.zeros(problem.g.size, bool)
    assert solve_on_active_set(problem, ActiveSet(none_in, none_in, none_box, none_box)) is None
    problem = _random_qp(rng, n_in=0)
    problem.H[-1, -1] = 0.0  # the diagonal tail is not positive definite
    assert solve_on_active_set(problem, ActiveSet(none_in, none_in, none_box, none_box)) is None


def _four_contact_stack(robot: RobotModel, hot_start: bool) -> TaskStack:
    stack = TaskStack(robot, mode="dynamic")
    assert isinstance(stack.solver, ProxsuiteSolver)
    stack.solver.hot_start = hot_start
    for name in ("RightSole", "LeftSole"):
        stack.add_contact(Contact(name, robot.surface(name)))
    stack.add_task(CoMTask("com", stiffness=10, weight=1000))
    stack.add_task(PostureTask("posture", robot.nv, robot.half_sitting(), stiffness=1, weight=1))
    stack.add_task(PositionTask("rh", robot.surface("RightHand").frame_id, stiffness=40, weight=100))
    return stack


def test_hot_started_stack_matches_proxsuite_through_active_set_changes(robot: RobotModel, random_state) -> None:  # type: ignore[no-untyped-def]
    """A sequence of ticks whose torque limits start and stop binding: both paths run, the answers agree."""
    rng = np.random.default_rng(17)
    hot, cold = _four_contact_stack(robot, True), _four_contact_stack(robot, False)
    saved = robot.tau_max.copy()
    try:
        robot.tau_max[:] = 45.0
        state = random_state(robot, rng, speed=0.05)
        base = state.frame_pose(robot.surface("RightHand").frame_id).translation.copy()
        for k in range(40):
            target = base + 0.3 * np.array([np.sin(0.3 * k), np.cos(0.2 * k), 0.5 * np.sin(0.1 * k)])
            for stack in (hot, cold):
                stack.tasks["rh"].set_target(target)  # type: ignore[attr-defined]
                stack.tasks["com"].set_target(state.com[:2] + 0.02 * np.array([np.cos(0.3 * k), 0.0]))  # type: ignore[attr-defined]
            a, b = hot.solve(state), cold.solve(state)
            np.testing.assert_allclose(a.qdd, b.qdd, atol=1e-4)
            assert a.tau is not None and b.tau is not None
            np.testing.assert_allclose(a.tau, b.tau, atol=1e-2)
            assert np.all(np.abs(a.tau) <= robot.tau_max + 1e-6)
    finally:
        robot.tau_max[:] = saved
    assert isinstance(hot.solver, ProxsuiteSolver)
    assert hot.solver.shortcut_solves > 10 and hot.solver.solver_solves > 3
    assert hot.solver.shortcut_solves + hot.solver.solver_solves == 40


def test_rate_regularization_enters_the_cost_only_with_the_same_contacts(robot: RobotModel) -> None:
    """The second tick's cost adds ρ‖f − f₋₁‖²: ρ on the force diagonal, −ρf₋₁ in g; a changed contact
    set drops it."""
    stack = _four_contact_stack(robot, True)
    stack.rate_regularization = rho = 1e-3
    state = RobotState(robot)
    first = stack.build(state)
    sol = stack.solve(state)
    second = stack.build(state)
    n, nv = first.H.shape[0], robot.nv
    expected = np.zeros((n, n))
    expected[np.arange(nv, n), np.arange(nv, n)] = rho
    np.testing.assert_allclose(second.H - first.H, expected, atol=1e-12)
    np.testing.assert_allclose(second.g - first.g, -rho * np.concatenate([np.zeros(nv), sol.x[nv:]]), atol=1e-12)
    assert np.any(sol.x[nv:] > 1.0)
    stack.remove_contact("LeftSole")
    stack.add_contact(Contact("LeftSole", robot.surface("LeftSole")))  # same size, same names: kept
    np.testing.assert_allclose(stack.build(state).H, second.H, atol=1e-12)
    stack.remove_contact("LeftSole")
    stack.add_contact(Contact("RightHand", robot.surface("RightHand")))  # same size, other contact
    np.testing.assert_allclose(stack.build(state).H, first.H, atol=1e-12)
