"""Acceptance 3: kinematic-mode integration respects joint/velocity limits and keeps bodies apart."""

from __future__ import annotations

import copy

import coal
import numpy as np
import pinocchio as pin
import pytest
from robot_bodies import link_body, role_body

from mcret.errors import InputError
from mcret.robots import RobotModel, RobotState
from mcret.robots.module import CollisionPairSpec
from mcret.robots.state import integrate
from mcret.tasks import CollisionAvoidance, PositionTask, PostureTask, TaskStack, box
from mcret.tasks.collision import TOUCH_SECURITY

DT = 0.005


def _independent_distance(robot: RobotModel, state: RobotState, body: str, other: coal.CollisionGeometry,
                          other_pose: pin.SE3) -> float:
    """coal.distance on the hull, placed from the joint pose (not through CollisionAvoidance)."""
    geom = robot.collision_model.geometryObjects[robot.collision_body(body)]
    pose = state.data.oMi[geom.parentJoint] * geom.placement
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    return coal.distance(geom.geometry, coal.Transform3s(pose.rotation, pose.translation), other,
                         coal.Transform3s(other_pose.rotation, other_pose.translation), req, res)


def test_joint_and_velocity_limits_hold_toward_unreachable_targets(robot: RobotModel) -> None:
    """Posture and hand targets far beyond the limits: joints stay inside their position and velocity bounds
    and reach both. The velocity bounds are capped at 5 rad/s, which a joint can reach inside its range under
    the braking reserve (G1's 20-37 rad/s cannot be: braking from 37 rad/s at 20 rad/s² takes 34 rad)."""
    robot = copy.copy(robot)
    robot.v_max = np.minimum(robot.v_max, np.r_[np.full(6, np.inf), np.full(robot.na, 5.0)])
    state = RobotState(robot)
    stack = TaskStack(robot, dt=DT, mode="kinematic")
    beyond = np.where(np.arange(robot.na) % 2 == 0, robot.q_max[7:] + 0.7, robot.q_min[7:] - 0.7)
    stack.add_task(PostureTask("posture", robot.nv, beyond, stiffness=400, weight=1))
    hand = stack.add_task(PositionTask("rh", robot.surface("RightHand").frame_id, stiffness=400, weight=10))
    hand.set_target(np.array([2.0, -2.0, 3.0]))
    q, v = state.q.copy(), state.v.copy()
    saw_limit = saw_speed = False
    for _ in range(int(3.0 / DT)):
        state.update(q, v)
        sol = stack.solve(state)
        q, v = integrate(robot.model, q, v, sol.qdd, DT)
        assert np.all(q[7:] >= robot.q_min[7:] - 1e-9) and np.all(q[7:] <= robot.q_max[7:] + 1e-9)
        assert np.all(np.abs(v[6:]) <= robot.v_max[6:] + 1e-9)
        saw_limit |= bool(np.any(np.isclose(q[7:], robot.q_max[7:], atol=1e-6)))
        saw_speed |= bool(np.any(np.abs(v[6:]) > 0.9 * robot.v_max[6:]))
    assert saw_limit and saw_speed  # the test really pushed against both limits


def _drive_hand(robot: RobotModel, target: np.ndarray, pairs: list[CollisionPairSpec], environment: list,
                check, touching: tuple[str, str] | None = None) -> float:
    state = RobotState(robot)
    stack = TaskStack(robot, dt=DT, mode="kinematic")
    stack.set_fixed_base(True)
    stack.add_task(PostureTask("posture", robot.nv, robot.half_sitting(), stiffness=1, weight=0.1))
    hand = stack.add_task(PositionTask("rh", robot.surface("RightHand").frame_id, stiffness=40, weight=100))
    hand.set_target(target)
    collisions = CollisionAvoidance(robot, pairs, environment)
    if touching is not None:
        assert collisions.set_touching(*touching, True) == 1
    stack.set_collisions(collisions)
    q, v = state.q.copy(), state.v.copy()
    closest = np.inf
    for _ in range(int(3.0 / DT)):
        state.update(q, v)
        closest = min(closest, check(state))
        sol = stack.solve(state)
        q, v = integrate(robot.model, q, v, sol.qdd, DT)
    state.update(q, v)
    return min(closest, check(state))


def test_hand_driven_into_the_torso_stays_at_the_security_distance(robot: RobotModel) -> None:
    pairs = [p for p in robot.module.self_collisions if p.body1 == link_body(robot, "right_hand")]
    torso = robot.collision_model.geometryObjects[robot.collision_body(role_body(robot, "chest"))]
    ref = RobotState(robot)
    target = (ref.data.oMi[torso.parentJoint] * torso.placement).translation + np.array([0.05, 0.0, 0.15])

    def check(state: RobotState) -> float:
        pose = state.data.oMi[torso.parentJoint] * torso.placement
        return _independent_distance(robot, state, link_body(robot, "right_hand"), torso.geometry, pose)

    d_s = next(p.d_s for p in pairs if p.body2 == role_body(robot, "chest"))
    closest = _drive_hand(robot, target, pairs, [], check)
    assert closest >= d_s - 1e-3
    assert closest < d_s + 0.01  # it was really pushed against the torso


def test_hand_driven_into_a_table_stays_at_the_security_distance(robot: RobotModel) -> None:
    # top at z = 0.50 m, 15 cm below the hanging fingertips; the hand starts above the table
    table = box("table", (0.6, 1.0, 0.05), (0.40, -0.2, 0.475))
    pair = CollisionPairSpec(body1=link_body(robot, "right_hand"), body2="table", d_i=0.08, d_s=0.02, xi=0.5)
    target = np.array([0.35, -0.30, 0.35])  # 15 cm into the table

    def check(state: RobotState) -> float:
        return _independent_distance(robot, state, link_body(robot, "right_hand"), table.shape, table.placement)

    closest = _drive_hand(robot, target, [pair], [table], check)
    assert closest >= pair.d_s - 1e-3
    assert closest < pair.d_s + 0.01


def test_a_touching_pair_touches_but_does_not_go_through(robot: RobotModel) -> None:
    """A contact link's pair in touching mode (a forearm on the table its hand is put on): driven into the
    table, the body comes to the surface (within TOUCH_SECURITY) and no further; switched back, the pair's configured
    security distance returns."""
    table = box("table", (0.6, 1.0, 0.05), (0.40, -0.2, 0.475))
    pair = CollisionPairSpec(body1=link_body(robot, "right_hand"), body2="table", d_i=0.08, d_s=0.02, xi=0.5)

    def check(state: RobotState) -> float:
        return _independent_distance(robot, state, link_body(robot, "right_hand"), table.shape, table.placement)

    closest = _drive_hand(robot, np.array([0.35, -0.30, 0.35]), [pair], [table], check,
                          touching=("table", link_body(robot, "right_hand")))
    assert TOUCH_SECURITY - 1e-3 <= closest < TOUCH_SECURITY + 0.004
    ca = CollisionAvoidance(robot, [pair], [table])
    ca.set_touching(link_body(robot, "right_hand"), "table", True)
    assert (ca.d_i[0], ca.d_s[0]) == (pair.d_i, TOUCH_SECURITY)
    ca.set_touching(link_body(robot, "right_hand"), "table", False)
    assert (ca.d_i[0], ca.d_s[0]) == (pair.d_i, pair.d_s)


def test_collision_distance_jacobian_matches_finite_differences(robot: RobotModel, random_state) -> None:
    """Each row's Jd q̇ is the time derivative of the distance it stands for (hull pairs, box vertices)."""
    rng = np.random.default_rng(3)
    table = box("table", (0.6, 1.0, 0.05), (0.45, -0.2, 0.70), rpy=(0.1, -0.2, 0.3))
    hand, torso = link_body(robot, "right_hand"), role_body(robot, "chest")
    knees = role_body(robot, "right_knee"), role_body(robot, "left_knee")
    pairs = [CollisionPairSpec(body1=hand, body2=torso, d_i=5.0, d_s=0.0),
             CollisionPairSpec(body1=knees[0], body2=knees[1], d_i=5.0, d_s=0.0),
             CollisionPairSpec(body1=link_body(robot, "left_hand"), body2="table", d_i=5.0, d_s=0.0)]
    ca = CollisionAvoidance(robot, pairs, [table], box_points=4)  # rows: 2 hull pairs, box witness + 4 vertices
    for req in ca.gdata.distanceRequests:  # GJK stops within 1e-6 m by default (G1's hulls have ~1000 vertices):
        req.gjk_tolerance = 1e-10          # difference distances exact to ~1e-9 m instead
    checked_vertices = 0
    eps = 1e-5
    for _ in range(6):
        state = random_state(robot, rng)
        ca.update(state)
        if np.any(ca.distances() < 0.01):
            continue
        Jd, _ = ca.rows(state, DT)
        vertices = [r.vertex for r in ca._box_vertex_readings(state, 2)]
        direction = rng.standard_normal(robot.nv)
        plus, minus = RobotState(robot), RobotState(robot)
        plus.update(pin.integrate(robot.model, state.q, eps * direction), state.v)
        minus.update(pin.integrate(robot.model, state.q, -eps * direction), state.v)
        ca.update(plus)
        dp, vp = ca.distances(), ca.vertex_distances(plus, 2)[2]
        ca.update(minus)
        dm, vm = ca.distances(), ca.vertex_distances(minus, 2)[2]
        np.testing.assert_allclose(Jd[:3] @ direction, (dp - dm) / (2 * eps), atol=1e-4, rtol=1e-3)
        for row, vertex in zip(Jd[3:], vertices, strict=True):
            if np.any(row):  # rows repeating the witness row are left empty
                np.testing.assert_allclose(row @ direction, (vp[vertex] - vm[vertex]) / (2 * eps), atol=1e-4,
                                           rtol=1e-3)
                checked_vertices += 1
    assert checked_vertices >= 4


def test_a_pair_listed_twice_is_refused(robot: RobotModel) -> None:
    pair = CollisionPairSpec(body1=role_body(robot, "right_knee"), body2=role_body(robot, "left_knee"))
    swapped = CollisionPairSpec(body1=role_body(robot, "left_knee"), body2=role_body(robot, "right_knee"), d_i=0.1)
    with pytest.raises(InputError, match=f"{swapped.body1} ↔ {swapped.body2} is listed twice"):
        CollisionAvoidance(robot, [pair, swapped])
