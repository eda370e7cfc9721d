"""An out-of-tree mcret backend: a position-controlled robot whose joint servos follow the command
with a first-order lag (time constant ``tau`` seconds), the base held where the controller puts it.

Install it next to mcret (``pip install examples/mcret-servo-backend``) and run any scenario on it with
``mcret run SCENARIO --backend servo``, or ``backend: {type: plugin, name: servo, options: {tau: 0.02}}``.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from mcret.backends.base import BackendState, Command
from mcret.environment.scene import Scene
from mcret.robots.model import RobotModel


class ServoBackend:
    """Joint positions q_j⁺ = q_j + (1 − e^{−Δt/τ}) (q_cmd − q_j); the base follows the command."""

    name = "servo"
    closed_loop = False  # position-controlled: the controller runs on its own integrated state

    def __init__(self, tau: float = 0.02) -> None:
        if tau <= 0:
            raise ValueError(f"tau must be > 0, got {tau}")
        self.tau = float(tau)
        self.time = 0.0

    def connect(self, robot: RobotModel, scene: Scene, q0: np.ndarray, dt: float) -> None:
        self.robot, self.dt = robot, dt
        self.alpha = 1.0 - math.exp(-dt / self.tau)
        self.q = np.array(q0, dtype=float)
        self.v = np.zeros(robot.nv)

    def read(self) -> BackendState:
        return BackendState(self.time, self.q.copy(), self.v.copy())

    def write(self, command: Command) -> None:
        previous = self.q.copy()
        self.q[:7] = command.q[:7]
        self.q[7:] += self.alpha * (command.q[7:] - self.q[7:])
        self.v = pin.difference(self.robot.model, previous, self.q) / self.dt
        self.time += self.dt

    def hold(self, q: np.ndarray, v: np.ndarray) -> None:
        self.write(Command(np.zeros(self.robot.nv), None, q, v))

    def lower(self, q: np.ndarray) -> None:
        self.q, self.v = np.array(q, dtype=float), np.zeros(self.robot.nv)

    def close(self) -> None:
        pass
