"""The joint-limit bounds keep room to stop: a joint nears its limit no faster than it can brake."""

from __future__ import annotations

import numpy as np
import pytest

from mcret.robots import RobotModel, RobotState
from mcret.robots.state import integrate
from mcret.tasks import CoMTask, PostureTask, TaskStack
from mcret.tasks.contact import Contact
from mcret.tasks.limits import joint_acceleration_bounds

DT = 0.005


def _brakes_in_range(q: float, v: float, q_max: float, stop: float, dt: float) -> bool:
    """Simulate braking at ``stop`` from (q, v) with the same discrete integration: does q stay ≤ q_max (up
    to the ½·stop·Δt² a partial last step of the discrete braking can add to the continuous distance)?"""
    while v > 0:
        a = max(-stop, -v / dt)
        q, v = q + v * dt + 0.5 * a * dt * dt, v + a * dt
        if q > q_max + 0.5 * stop * dt * dt + 1e-12:
            return False
    return True


@pytest.mark.parametrize("stop", [5.0, 20.0, 80.0])
def test_after_the_largest_allowed_acceleration_the_joint_can_still_brake_before_its_limit(stop: float) -> None:
    rng = np.random.default_rng(3)
    q_max, q_min, v_max = 1.0, -1.0, 8.0
    checked = 0
    for _ in range(400):
        q = float(rng.uniform(0.0, 1.0))
        v = float(rng.uniform(-3.0, 6.0))
        lo, hi = joint_acceleration_bounds(np.array([q]), np.array([v]), np.array([q_min]), np.array([q_max]),
                                           np.array([v_max]), DT, stop)
        if not _brakes_in_range(q, v, q_max, stop, DT):
            # not viable already: the bound asks for braking at the reserve, no more
            assert hi[0] == pytest.approx(-stop)
            continue
        checked += 1
        assert lo[0] <= hi[0]
        a = hi[0]
        q1, v1 = q + v * DT + 0.5 * a * DT * DT, v + a * DT
        assert q1 <= q_max + 1e-9
        assert _brakes_in_range(q1, v1, q_max, stop, DT)
        # and the bound is not needlessly tight: a little more acceleration would not be stoppable
        a2 = a + 0.05 * stop + 1.0
        if a2 < (v_max - v) / DT and q_max - q > 0.05:
            q2, v2 = q + v * DT + 0.5 * a2 * DT * DT, v + a2 * DT
            assert not _brakes_in_range(q2, v2, q_max, stop * 0.999, DT)
    assert checked > 200


def test_a_joint_pushed_at_its_limit_comes_to_rest_on_it_braking_at_most_the_reserve() -> None:
    stop = 20.0
    q, v, q_max = 0.0, 0.0, 0.5
    accelerations = []
    for _ in range(int(4.0 / DT)):
        _, hi = joint_acceleration_bounds(np.array([q]), np.array([v]), np.array([-1.0]), np.array([q_max]),
                                           np.array([6.0]), DT, stop)
        a = min(float(hi[0]), 500.0)  # a task that always wants more
        accelerations.append(a)
        q, v = q + v * DT + 0.5 * a * DT * DT, v + a * DT
        assert q <= q_max + 1e-9
    assert q == pytest.approx(q_max, abs=1e-3) and abs(v) < 0.1
    assert min(accelerations) >= -stop - 1e-6


def test_the_dynamic_qp_brakes_a_joint_before_its_limit_within_the_reserve(robot: RobotModel) -> None:
    """Both feet in contact, balance and torque limits on, the right elbow driven hard towards a target beyond
    its stretched limit: it arrives there without ever being asked to decelerate harder than the robot's
    ``limit_deceleration`` (the one-tick bound alone asked for about −v/Δt, hundreds of rad/s², on the last
    tick before the limit)."""
    state = RobotState(robot)
    stack = TaskStack(robot, dt=DT, mode="dynamic")
    for foot in ("RightSole", "LeftSole"):
        stack.add_contact(Contact(foot, robot.surface(foot), mu=0.7))
    q, v = state.q.copy(), state.v.copy()
    state.update(q, v)
    com = stack.add_task(CoMTask("com", axes="xyz", stiffness=10, weight=10000))
    com.set_target(state.com.copy())
    elbow = robot.joint_index(robot.module.skeleton["right_elbow"])
    target = robot.half_sitting().copy()
    target[7 + elbow] = robot.q_max[7 + elbow] + 1.0
    stack.add_task(PostureTask("posture", robot.nv, target, stiffness=400, weight=10))
    braking, fastest = [], 0.0
    for _ in range(int(1.0 / DT)):
        state.update(q, v)
        sol = stack.solve(state)
        if v[6 + elbow] > 0:
            braking.append(sol.qdd[6 + elbow])
        q, v = integrate(robot.model, q, v, sol.qdd, DT)
        fastest = max(fastest, v[6 + elbow])
        assert q[7 + elbow] <= robot.q_max[7 + elbow] + 1e-9
    assert fastest > 3.0  # it really swung
    assert q[7 + elbow] == pytest.approx(robot.q_max[7 + elbow], abs=2e-3)
    assert min(braking) >= -robot.limit_deceleration - 1e-6
    assert stack.relaxed_ticks == stack.softened_ticks == 0
