"""The kinematic backend: integrates the QP's q̈ exactly (no physics), for fast deterministic runs."""

from __future__ import annotations

import numpy as np

from mcret.backends.base import BackendState, Command
from mcret.robots.model import RobotModel
from mcret.robots.state import integrate
from mcret.scene import Scene


class KinematicBackend:
    """q⁺ = q ⊕ (q̇Δt + ½q̈Δt²), q̇⁺ = q̇ + q̈Δt: the integrator the QP's constraints assume."""

    name = "kinematic"
    closed_loop = True  # what it measures is the integrated state

    def __init__(self, **options: object) -> None:
        if options:
            from mcret.errors import InputError

            raise InputError(f"the kinematic backend takes no options, got {', '.join(options)}")
        self.time = 0.0

    def connect(self, robot: RobotModel, scene: Scene, q0: np.ndarray, dt: float) -> None:
        """Start at q0, at rest."""
        self.robot, self.dt = robot, dt
        self.q, self.v = np.array(q0, dtype=float), np.zeros(robot.nv)

    def read(self) -> BackendState:
        """The integrated state."""
        return BackendState(self.time, self.q.copy(), self.v.copy())

    def write(self, command: Command) -> None:
        """Integrate the command's q̈ over one period."""
        self.q, self.v = integrate(self.robot.model, self.q, self.v, command.qdd, self.dt)
        self.time += self.dt

    def hold(self, q: np.ndarray, v: np.ndarray) -> None:
        """Set the state (lifter)."""
        self.q, self.v = np.array(q, dtype=float), np.array(v, dtype=float)
        self.time += self.dt

    def lower(self, q: np.ndarray) -> None:
        """Set the state at rest."""
        self.q, self.v = np.array(q, dtype=float), np.zeros(self.robot.nv)

    def close(self) -> None:
        """Nothing to release."""
