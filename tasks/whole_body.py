"""Whole-body tasks: centre of mass and joint posture."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from mcret.robots.state import RobotState
from mcret.tasks.base import Task


class CoMTask(Task):
    """Centre of mass [m]: its ground projection (``axes="xy"``, the paper's c) or the full 3D point."""

    kind = 5
    frames = (-1, -1)

    def __init__(self, name: str, *, axes: Literal["xy", "xyz"] = "xy", **kw: Any) -> None:
        self.rows = [0, 1] if axes == "xy" else [0, 1, 2]
        super().__init__(name, len(self.rows), target_shape=(len(self.rows),), **kw)


    def set_target(self, position: np.ndarray, velocity: np.ndarray | None = None,
                   acceleration: np.ndarray | None = None) -> None:
        """CoM target [m]: its first len(position) axes (an xy target leaves a z target as it was)."""
        p = np.asarray(position, dtype=float)[: len(self.rows)]
        self.target[: p.size] = p
        self.set_reference_derivatives(velocity, acceleration)

    def compute_error(self, state: RobotState) -> np.ndarray:
        return self.target - state.com[self.rows]

    def compute_jacobian(self, state: RobotState) -> np.ndarray:
        return state.com_jacobian[self.rows]

    def compute_velocity(self, state: RobotState) -> np.ndarray:
        return state.com_velocity[self.rows]

    def compute_drift(self, state: RobotState) -> np.ndarray:
        return state.com_drift[self.rows]

    def least_squares(self, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
        """The base-class rows with the CoM terms fetched once (this task runs every control tick)."""
        n = len(self.rows)
        com, velocity, drift, J = state.com_terms()
        return self.weighted_rows(J[:n], self.target - com[:n], velocity[:n], drift[:n])


class PostureTask(Task):
    """Actuated-joint posture [rad] (the paper's low-weight q → q⁰ task, default half-sitting)."""

    kind = 6
    frames = (-1, -1)

    def __init__(self, name: str, nv: int, target: np.ndarray, **kw: Any) -> None:
        super().__init__(name, nv - 6, target_shape=(nv - 6,), **kw)
        self._J = np.hstack([np.zeros((nv - 6, 6)), np.eye(nv - 6)])
        self.target = np.asarray(target, dtype=float)[-(nv - 6):]


    def set_target(self, joints: np.ndarray) -> None:
        """Target joint values (na,) [rad] or a full configuration (its actuated part is used)."""
        self.target = np.asarray(joints, dtype=float)[-self.dim:]

    def compute_error(self, state: RobotState) -> np.ndarray:
        return self.target - state.q[7:]

    def compute_jacobian(self, state: RobotState) -> np.ndarray:
        return self._J

    def compute_velocity(self, state: RobotState) -> np.ndarray:
        return state.v[6:]

    def compute_drift(self, state: RobotState) -> np.ndarray:
        return np.zeros(self.dim)

    def add_to_cost(self, state: RobotState, H: np.ndarray, g: np.ndarray) -> None:
        """J = [0 I]: the cost adds w·ω on the actuated diagonal of H and −w·ω·τ̈ᵈ to g."""
        w = self.weight * self.dim_weights
        diagonal = np.einsum("ii->i", H)[6:]  # a writable view
        diagonal += w
        g[6:] -= w * self.desired_acceleration(state)
