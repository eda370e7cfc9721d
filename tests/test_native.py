"""The compiled per-tick kernels (mcret._native) against their references: Pinocchio's own algorithms for the
kinematics, and the numpy forms kept in the package for the task cost, the joint bounds, the QP assembly and
the active-set step."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mcret import _native
from mcret.benchmarks import qp as bench
from mcret.robots import RobotModel, RobotState
from mcret.robots.state import integrate
from mcret.tasks import CoMTask, ContactNormalTask, DirectionTask, OrientationTask, PositionTask, PostureTask
from mcret.tasks.kkt import ActiveSet, solve_on_active_set
from mcret.tasks.limits import joint_acceleration_bounds
from mcret.tasks.stack import TaskStack


def random_state(robot: RobotModel, seed: int, compiled: bool = True) -> RobotState:
    rng = np.random.default_rng(seed)
    state = RobotState(robot, compiled=compiled)
    q = robot.half_sitting()
    q[:3] = rng.normal(size=3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] = rng.uniform(robot.q_min[7:], robot.q_max[7:])
    state.update(q, rng.normal(size=robot.nv))
    return state


def test_kinematics_equal_pinocchio(robot: RobotModel) -> None:
    """Every frame's placement, Jacobian, velocity and drift, and the CoM terms, match Pinocchio's."""
    for seed in range(3):
        fast = random_state(robot, seed)
        ref = random_state(robot, seed, compiled=False)
        assert fast.kinematics is not None and ref.kinematics is None
        for fid in range(robot.model.nframes):
            assert np.allclose(fast.frame_pose(fid).homogeneous, ref.frame_pose(fid).homogeneous, atol=1e-12)
            assert np.allclose(fast.frame_jacobian(fid), ref.frame_jacobian(fid), atol=1e-12)
            assert np.allclose(fast.frame_velocity(fid), ref.frame_velocity(fid), atol=1e-11)
            assert np.allclose(fast.frame_drift(fid), ref.frame_drift(fid), atol=1e-10)
        for jid in range(1, robot.model.njoints):
            assert np.allclose(fast.joint_jacobian(jid), ref.joint_jacobian(jid), atol=1e-12)
            assert np.allclose(np.concatenate(fast.joint_motion(jid)), np.concatenate(ref.joint_motion(jid)),
                               atol=1e-10)
        for a, b in zip(fast.com_terms(), ref.com_terms(), strict=True):
            assert np.allclose(a, b, atol=1e-12)
        assert np.allclose(fast.mass_matrix, ref.mass_matrix, atol=1e-12)
        assert np.allclose(fast.nonlinear_effects, ref.nonlinear_effects, atol=1e-10)
        assert np.allclose(fast.data.oMi[3].homogeneous, ref.data.oMi[3].homogeneous, atol=1e-12)


def test_drift_is_the_time_derivative_of_the_jacobian_times_velocity(jvrc1: RobotModel) -> None:
    """Independent of Pinocchio: J̇q̇ of a frame by central finite differences of J(q(t)) q̇ along q̇."""
    state = random_state(jvrc1, 7)
    q, v = state.q.copy(), state.v.copy()
    fid = jvrc1.surface("RightHand").frame_id
    h = 1e-6
    plus, minus = RobotState(jvrc1), RobotState(jvrc1)
    plus.update(pin.integrate(jvrc1.model, q, v * h), v)
    minus.update(pin.integrate(jvrc1.model, q, -v * h), v)
    # the classical acceleration at q̈ = 0 is d/dt (J q̇) with q̇ constant
    fd = (plus.frame_jacobian(fid) @ v - minus.frame_jacobian(fid) @ v) / (2 * h)
    assert np.allclose(state.frame_drift(fid), fd, atol=1e-5)


def test_log3_matches_pinocchio_near_zero_and_pi() -> None:
    """The orientation task's error (the compiled log₃) equals pin.log3, also at angles near 0 and π."""
    rng = np.random.default_rng(3)
    angles = [1e-9, 1e-5, 0.3, 2.0, np.pi - 1e-2, np.pi - 1e-5, np.pi]
    for angle in angles:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R = pin.exp3(angle * axis)
        expected = pin.log3(R)
        task = OrientationTask("o", 0)
        task.target = R
        got = _task_error_through_kernel(task)
        # at exactly π the axis sign is arbitrary: compare the rotations
        assert np.allclose(pin.exp3(got), pin.exp3(expected), atol=1e-9)
        if angle < np.pi - 1e-6:
            assert np.allclose(got, expected, atol=1e-8)


def _task_error_through_kernel(task: OrientationTask) -> np.ndarray:
    """The error the kernel computes for an orientation task on a frame at the identity (weights 1, K = 1, D = 0,
    so that the row's right-hand side is the error)."""
    model = pin.Model()
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    model.addFrame(pin.Frame("f", 1, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    from mcret.robots.tree import native_kinematics

    kin = native_kinematics(model)
    assert kin is not None
    q = pin.neutral(model)
    kin.update(q, np.zeros(6))
    task.frames = (model.getFrameId("f"), -1)
    task.set_gains(1.0, 0.0)
    cost = _native.TaskCost(kin)
    cost.set_tasks([(task.kind, task.dim, *task.frames, task.params)])
    _, r = cost.rows(0, q, np.zeros(6))
    return r


def _stack_with_every_task(robot: RobotModel, state: RobotState) -> TaskStack:
    stack = TaskStack(robot, dt=0.005, mode="kinematic")
    rng = np.random.default_rng(11)
    hand = robot.surface("RightHand").frame_id
    other = robot.surface("LeftHand").frame_id
    base = robot.base_frame_id
    world = PositionTask("world", hand, stiffness=30.0, weight=5.0, dim_weights=[1.0, 0.5, 2.0])
    world.set_target(state.frame_pose(hand).translation + 0.1, velocity=rng.normal(size=3),
                     acceleration=rng.normal(size=3))
    clipped = PositionTask("clipped", other, stiffness=20.0, weight=2.0, max_error=0.01)
    clipped.set_target(state.frame_pose(other).translation + 0.2)
    relative = PositionTask("relative", other, relative_to=base, stiffness=10.0, weight=3.0)
    relative.set_target(rng.normal(size=3) * 0.1)
    orient = OrientationTask("orientation", hand, stiffness=15.0, weight=1.5)
    orient.set_target(pin.exp3(rng.normal(size=3)), rng.normal(size=3), rng.normal(size=3))
    normal = ContactNormalTask("normal", robot.surface("LeftSole").frame_id, [0.1, 0.2, 1.0], stiffness=8.0)
    direction = DirectionTask("direction", hand, other, stiffness=12.0, weight=0.7)
    direction.set_target(np.array([0.3, -0.2, -1.0]), rng.normal(size=3) * 0.1)
    com = CoMTask("com", axes="xyz", stiffness=9.0, weight=4.0)
    com.set_target(state.com + 0.02)
    posture = PostureTask("posture", robot.nv, robot.half_sitting(), stiffness=5.0, weight=0.3)
    for task in (world, clipped, relative, orient, normal, direction, com, posture):
        stack.add_task(task)
    return stack


def test_task_cost_equals_the_python_tasks(robot: RobotModel) -> None:
    """H and g of every task kind, compiled, equal the Python tasks' least-squares form."""
    state = random_state(robot, 5)
    stack = _stack_with_every_task(robot, state)
    H_fast, g_fast = stack._task_cost(state, robot.nv)
    stack.compiled = False
    H_ref, g_ref = stack._task_cost(state, robot.nv)
    assert np.allclose(H_fast, H_ref, rtol=1e-10, atol=1e-9)
    assert np.allclose(g_fast, g_ref, rtol=1e-10, atol=1e-8)
    assert np.abs(g_ref).max() > 1.0  # the comparison is not between zeros


def test_task_parameter_changes_reach_the_kernel(jvrc1: RobotModel) -> None:
    """The kernel reads the parameter block in place: a new target, gain or weight changes the next cost."""
    state = random_state(jvrc1, 2)
    stack = _stack_with_every_task(jvrc1, state)
    before = stack._task_cost(state, jvrc1.nv)[1].copy()
    task = stack.tasks["world"]
    assert isinstance(task, PositionTask)
    task.set_target(task.target + 0.05)
    task.weight = 9.0
    stack.tasks["posture"].set_gains(2.0)
    after = stack._task_cost(state, jvrc1.nv)[1]
    stack.compiled = False
    assert not np.allclose(before, after)
    assert np.allclose(after, stack._task_cost(state, jvrc1.nv)[1], atol=1e-8)


def test_joint_bounds_equal_the_numpy_form(jvrc1: RobotModel) -> None:
    """Inside, near and outside the joint range, with and without the braking reserve."""
    rng = np.random.default_rng(4)
    na = jvrc1.na
    lo, hi, vmax = jvrc1.q_min[7:], jvrc1.q_max[7:], jvrc1.v_max[6:]
    for _ in range(20):
        q = rng.uniform(lo - 0.05, hi + 0.05)
        v = rng.normal(size=na) * vmax
        for stop in (None, 30.0):
            ref = joint_acceleration_bounds(q, v, lo, hi, vmax, 0.005, stop)
            lower, upper = np.empty(na), np.empty(na)
            _native.joint_acceleration_bounds(q, v, lo, hi, vmax, 0.005,
                                              None if stop is None else np.full(na, stop), lower, upper)
            assert np.allclose(lower, ref[0]) and np.allclose(upper, ref[1])


@pytest.mark.parametrize("problem", ["kinematic", "dynamic_2_contacts", "dynamic_4_contacts"])
def test_assembled_problem_and_solution_equal_the_numpy_path(jvrc1: RobotModel, problem: str) -> None:
    """Along the benchmark's trajectories: the compiled QP equals the numpy-assembled one, and the compiled
    active-set step gives the numpy step's optimum."""
    state = RobotState(jvrc1)
    captured: list[TaskStack] = []
    original = TaskStack.solve

    def capture(self: TaskStack, s: RobotState):  # type: ignore[no-untyped-def]
        captured.append(self)
        return original(self, s)

    TaskStack.solve = capture  # type: ignore[method-assign]
    try:
        bench.PROBLEMS[problem](jvrc1, 40, 0)
    finally:
        TaskStack.solve = original  # type: ignore[method-assign]
    stack = captured[-1]
    state = RobotState(jvrc1)
    q, v = state.q, state.v
    ref_state = RobotState(jvrc1, compiled=False)
    if problem == "dynamic_4_contacts":
        start = bench.hands_on_table_state(jvrc1)
        q, v = start.q, start.v
    for _ in range(30):
        state.update(q, v)
        ref_state.update(q, v)
        stack.compiled = True
        fast = stack.build(state)
        stack.compiled = False
        ref = stack.build(ref_state)
        for name in ("H", "g", "A", "b", "C", "l", "u", "lb", "ub"):
            a, b = getattr(fast, name), getattr(ref, name)
            assert a.shape == b.shape, name
            assert np.allclose(a, b, rtol=1e-9, atol=1e-9, equal_nan=False), name
        active = ActiveSet(np.zeros(ref.C.shape[0], bool), np.zeros(ref.C.shape[0], bool),
                           np.zeros(ref.shape[0], bool), np.zeros(ref.shape[0], bool))
        fast_point = solve_on_active_set(fast, active)
        ref_point = solve_on_active_set(ref, active, compiled=False)
        assert (fast_point is None) == (ref_point is None)
        if fast_point is not None and ref_point is not None:
            assert np.allclose(fast_point.x, ref_point.x, atol=1e-6)
        stack.compiled = True
        sol = stack.solve(state)
        q, v = integrate(jvrc1.model, q, v, sol.qdd, 0.005)


def test_active_set_step_with_active_rows_and_bounds() -> None:
    """A random strictly convex QP with a known active set: the compiled step finds the optimum the numpy step
    finds, with the same multipliers, and rejects a wrong guess."""
    from mcret.tasks.problem import QPProblem, VariableLayout

    rng = np.random.default_rng(9)
    n, k = 12, 8
    M = rng.normal(size=(k, k))
    H = np.zeros((n, n))
    H[:k, :k] = M @ M.T + np.eye(k)
    H[np.arange(k, n), np.arange(k, n)] = rng.uniform(0.5, 2.0, n - k)
    g = rng.normal(size=n) * 5
    A = rng.normal(size=(2, n))
    b = rng.normal(size=2)
    C = rng.normal(size=(6, n))
    problem = QPProblem(H, g, A, b, C, np.full(6, -0.3), np.full(6, 0.3), np.full(n, -0.5), np.full(n, 0.5),
                        VariableLayout(nv=n), "kinematic", diagonal_from=k)
    import proxsuite

    solver = proxsuite.proxqp.dense.QP(n, 2, 6, True)
    solver.settings.eps_abs = 1e-10
    solver.init(H, g, A, b, C, problem.l, problem.u, problem.lb, problem.ub)
    solver.solve()
    active = ActiveSet.from_multipliers(np.array(solver.results.z), 6, rel_tol=1e-7)
    assert active.size > 0
    fast = solve_on_active_set(problem, active)
    ref = solve_on_active_set(problem, active, compiled=False)
    assert fast is not None and ref is not None
    assert np.allclose(fast.x, np.array(solver.results.x), atol=1e-6)
    assert np.allclose(fast.z, ref.z, atol=1e-6) and np.allclose(fast.y, ref.y, atol=1e-6)
    wrong = ActiveSet(~active.rows_lower & ~active.rows_upper, active.rows_upper, active.box_lower, active.box_upper)
    assert solve_on_active_set(problem, wrong) is None


def test_convex_hull_equals_qhull() -> None:
    """The compiled support-polygon hull has Qhull's vertices (same set, counter-clockwise), and refuses
    points without area as Qhull does."""
    from mcret.tasks.support import polygon_centroid, support_polygon, support_polygon_qhull

    rng = np.random.default_rng(12)
    for n in (3, 4, 8, 16, 40):
        for _ in range(20):
            pts = rng.normal(size=(n, 3))
            fast, ref = support_polygon(pts), support_polygon_qhull(pts)
            assert fast.shape == ref.shape
            assert {tuple(p) for p in np.round(fast, 12)} == {tuple(p) for p in np.round(ref, 12)}
            x, y = fast[:, 0], fast[:, 1]
            assert np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0  # counter-clockwise
            assert np.allclose(polygon_centroid(fast), polygon_centroid(ref))
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.0], [0.5, 0.5]])
    assert len(support_polygon(square)) == 4  # collinear and inner points dropped
    with pytest.raises(ValueError):
        support_polygon(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]))


def test_signed_margin_equals_the_numpy_form() -> None:
    """Inside, outside beside an edge and outside beyond a vertex of random convex polygons."""
    from mcret.tasks.support import signed_margin, signed_margin_numpy, support_polygon

    rng = np.random.default_rng(5)
    for _ in range(50):
        poly = support_polygon(rng.normal(size=(8, 2)))
        for p in rng.normal(size=(10, 2)) * 2.0:
            assert np.isclose(signed_margin(p, poly), signed_margin_numpy(p, poly), atol=1e-12)
