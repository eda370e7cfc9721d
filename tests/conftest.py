"""Shared fixtures: the real robot models (JVRC-1, and the Unitree G1 where its extra is installed) and seeded
random states. ``robot`` runs a test on every robot; ``jvrc1`` on JVRC-1 only (tests of its own module)."""

from __future__ import annotations

import importlib.metadata

import numpy as np
import pinocchio as pin
import pytest

from mcret.robots import RobotModel, RobotState, load_robot


def g1_missing() -> str | None:
    """Why the G1 tests cannot run here (None when they can)."""
    try:
        importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return 'the Unitree G1 model is not installed: pip install ".[g1]" (example-robot-data)'
    return None


ROBOTS = ["jvrc1", pytest.param("g1", marks=pytest.mark.skipif(g1_missing() is not None, reason=str(g1_missing())))]


@pytest.fixture(scope="session", params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> RobotModel:
    """Each shipped robot model in turn."""
    return load_robot(request.param)


@pytest.fixture(scope="session")
def jvrc1() -> RobotModel:
    """The JVRC-1 model (tests of its module's own figures)."""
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
