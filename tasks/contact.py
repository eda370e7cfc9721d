"""Contacts: non-sliding surface contacts with linearised friction cones at the rectangle's corners.

Each contact carries 4 corners × ``n_generators`` force coefficients f ≥ 0 (constraint 4). The force at a
corner is Σ_j f_ij g_j, with g_j unit edges of a pyramid inscribed in the Coulomb cone of coefficient μ,
around −ν (the force the environment exerts pushes into the robot surface).
The contact wrench at the surface origin (world axes) is W f, and J_Cᵀ Λ_C f of eq. (2) equals J_sᵀ W f
with J_s the surface frame Jacobian.
"""

from __future__ import annotations

import math

import numpy as np

from mcret.robots.model import Surface
from mcret.robots.state import RobotState


def friction_generators(mu: float, n: int = 4) -> np.ndarray:
    """(3, n) unit generators of a pyramid inscribed in the friction cone |f_t| ≤ μ f_z (local z)."""
    if mu <= 0:
        raise ValueError(f"friction coefficient must be > 0, got {mu}")
    angles = 2.0 * math.pi * np.arange(n) / n
    g = np.vstack([mu * np.cos(angles), mu * np.sin(angles), np.ones(n)])
    return g / np.linalg.norm(g, axis=0)


class Contact:
    """An active (or releasing) contact between a robot surface and the environment.

    Args:
        name: unique name in the stack (e.g. the link of interest).
        surface: the robot surface in contact.
        mu: friction coefficient (default 0.7).
        n_generators: cone generators per corner (default 4).
    """

    def __init__(self, name: str, surface: Surface, *, mu: float = 0.7, n_generators: int = 4) -> None:
        self.name = name
        self.surface = surface
        self.frame_id = surface.frame_id
        self.mu = mu
        # the environment pushes the robot along −normal (the surface frame's z axis points out of the robot)
        g = friction_generators(mu, n_generators) * np.array([[1.0], [1.0], [-1.0]])
        cols = []
        for corner in surface.corners:
            cols.append(np.vstack([g, np.cross(corner[:, None].T, g.T).T]))
        self.W_local = np.hstack(cols)  # (6, 4 * n_generators), surface frame, about the origin
        self.n_forces = self.W_local.shape[1]
        self._W_halves = self.W_local.reshape(2, 3, self.n_forces)
        self.release_ticks_total = 0
        self.release_ticks_left = 0
        self.release_bound = math.inf
        self.engage_ticks_total = 0
        self.engage_ticks_done = 0
        self.engage_bound = math.inf

    @property
    def engaging(self) -> bool:
        """True while the force ramp of a contact just made is running."""
        return self.engage_ticks_done < self.engage_ticks_total

    def start_engage(self, ticks: int, total_force: float) -> None:
        """Ramp the force coefficients' upper bound linearly from ``total_force`` / (n_forces · ticks) to
        ``total_force`` / n_forces over ``ticks`` control ticks, then lift it: a link that touches its surface
        takes its load over the ramp instead of at once (a contact added within the touch tolerance of the
        surface may still be a millimetre above it)."""
        self.engage_ticks_total = max(1, ticks)
        self.engage_ticks_done = 0
        self.engage_bound = total_force / self.n_forces

    def advance(self) -> None:
        """One control tick of the engage ramp has passed."""
        if self.engaging:
            self.engage_ticks_done += 1

    @property
    def releasing(self) -> bool:
        """True while the force hand-off to zero is running."""
        return self.release_ticks_total > 0

    def start_release(self, ticks: int, current_forces: np.ndarray | None) -> None:
        """Ramp every force coefficient's upper bound linearly to 0 over ``ticks`` control ticks."""
        self.release_ticks_total = max(1, ticks)
        self.release_ticks_left = self.release_ticks_total
        peak = float(np.max(current_forces)) if current_forces is not None and current_forces.size else 0.0
        self.release_bound = max(peak, 1e-9)

    def force_upper_bound(self) -> float:
        """Current upper bound of the force coefficients [N] (inf when neither engaging nor releasing)."""
        if self.releasing:
            return self.release_bound * self.release_ticks_left / self.release_ticks_total
        if self.engaging:
            return self.engage_bound * (self.engage_ticks_done + 1) / self.engage_ticks_total
        return math.inf

    def wrench_matrix(self, state: RobotState) -> np.ndarray:
        """(6, n_forces) map from force coefficients to the wrench at the surface origin, world axes."""
        R = state.frame_pose(self.frame_id).rotation
        return np.matmul(R, self._W_halves).reshape(6, self.n_forces)  # force and moment rows rotated by R

    def world_corners(self, state: RobotState) -> np.ndarray:
        """(4, 3) corner positions in the world [m]."""
        return self.surface.world_corners(state.frame_pose(self.frame_id))
