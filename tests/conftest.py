"""Shared fixtures: the real JVRC-1 model and seeded random states."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mcret.robots import RobotModel, RobotState, load_robot


@pytest.fixture(scope="session")
def robot() -> RobotModel:
    return load_robot("jvrc1")


def _random_state(robot: RobotModel, rng: np.random.Generator, speed: float = 1.0) -> RobotState:
    """A random configuration inside the joint limits, with a random velocity."""
    q = pin.neutral(robot.model)
    q[:3] = rng.uniform(-0.5, 0.5, 3) + np.array([0, 0, 0.8])
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(rng.uniform(-0.6, 0.6, 3))).coeffs()
    lo, hi = robot.q_min[7:], robot.q_max[7:]
    q[7:] = lo + (hi - lo) * rng.uniform(0.1, 0.9, robot.na)
    v = speed * rng.standard_normal(robot.nv)
    state = RobotState(robot)
    state.update(q, v)
    return state


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20161115)


@pytest.fixture(scope="session")
def random_state():  # type: ignore[no-untyped-def]
    """``random_state(robot, rng, speed=1.0)``: a random in-limits configuration and velocity."""
    return _random_state
