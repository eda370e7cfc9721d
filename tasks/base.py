"""The task contract: error, Jacobian and drift; the base class turns them into a QP cost.

A task τ with Jacobian J contributes ``w ‖diag(√ω)(J q̈ + J̇q̇ − τ̈ᵈ)‖²`` to the cost (1), with the
desired acceleration of the paper's eq. (9)/(10)::

    τ̈ᵈ = τ̈_ref + D (τ̇_ref − J q̇) + K e,      e = τ_ref ⊖ τ,   D = 2√K by default.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from mcret.robots.state import RobotState


class Task(ABC):
    """A weighted acceleration-level task.

    Args:
        name: unique name in the stack.
        dim: task dimension.
        stiffness: K [1/s²], scalar or one per dimension.
        damping: D [1/s], scalar or one per dimension; default 2√K (critical damping).
        weight: w, the task's weight in the cost.
        dim_weights: per-dimension weights ω (default all 1).
        max_error: the error's norm is clipped to this in the feedback K e (None: no clipping), so that
            a reference out of reach asks for a bounded acceleration instead of one that grows with the
            distance (and pulls the whole robot after the link).
    """

    def __init__(self, name: str, dim: int, *, stiffness: float | np.ndarray = 1.0,
                 damping: float | np.ndarray | None = None, weight: float = 1.0,
                 dim_weights: np.ndarray | list[float] | None = None, max_error: float | None = None) -> None:
        self.name = name
        self.max_error = max_error
        self.dim = dim
        self.weight = float(weight)
        self.dim_weights = np.ones(dim) if dim_weights is None else np.asarray(dim_weights, dtype=float)
        if self.dim_weights.shape != (dim,) or (self.dim_weights < 0).any():
            raise ValueError(f"task {name}: dim_weights must be {dim} non-negative numbers")
        self.set_gains(stiffness, damping)
        self.ref_velocity = np.zeros(dim)
        self.ref_acceleration = np.zeros(dim)

    def set_gains(self, stiffness: float | np.ndarray, damping: float | np.ndarray | None = None) -> None:
        """Set K [1/s²] and D [1/s] (D defaults to 2√K)."""
        K = np.broadcast_to(np.asarray(stiffness, dtype=float), (self.dim,)).copy()
        if (K < 0).any():
            raise ValueError(f"task {self.name}: stiffness must be >= 0")
        self.stiffness = K
        self.damping = 2.0 * np.sqrt(K) if damping is None else np.broadcast_to(
            np.asarray(damping, dtype=float), (self.dim,)).copy()

    def set_reference_derivatives(self, velocity: np.ndarray | None = None,
                                  acceleration: np.ndarray | None = None) -> None:
        """Feed-forward τ̇_ref and τ̈_ref of eq. (9); zero for a fixed target (10)."""
        self.ref_velocity = np.zeros(self.dim) if velocity is None else np.asarray(velocity, dtype=float)
        self.ref_acceleration = (np.zeros(self.dim) if acceleration is None
                                 else np.asarray(acceleration, dtype=float))

    # ----------------------------------------------------------------------------- the contract
    @abstractmethod
    def compute_error(self, state: RobotState) -> np.ndarray:
        """e = target ⊖ current value, shape (dim,)."""

    @abstractmethod
    def compute_jacobian(self, state: RobotState) -> np.ndarray:
        """J = ∂τ/∂q (in the velocity space), shape (dim, nv)."""

    @abstractmethod
    def compute_drift(self, state: RobotState) -> np.ndarray:
        """J̇ q̇, shape (dim,)."""

    # ------------------------------------------------------------------------------- derived
    def compute_velocity(self, state: RobotState) -> np.ndarray:
        """τ̇ = J q̇."""
        return self.compute_jacobian(state) @ state.v

    def desired_acceleration(self, state: RobotState) -> np.ndarray:
        """τ̈ᵈ of eq. (9)."""
        return self._desired(self.compute_error(state), self.compute_velocity(state))

    def _desired(self, error: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """τ̈ᵈ = τ̈_ref + D (τ̇_ref − τ̇) + K e from the task's error and velocity (e clipped to ``max_error``)."""
        if self.max_error is not None:
            norm = float(np.linalg.norm(error))
            if norm > self.max_error:
                error = error * (self.max_error / norm)
        return self.ref_acceleration + self.damping * (self.ref_velocity - velocity) + self.stiffness * error

    def weighted_rows(self, J: np.ndarray, error: np.ndarray, velocity: np.ndarray,
                      drift: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(A, r) of the cost ‖A q̈ − r‖² from the task's Jacobian, error, velocity and drift: A = √(wω) J,
        r = √(wω) (τ̈ᵈ − J̇q̇). Subclasses with cheaper ways to the four terms call this directly."""
        s = np.sqrt(self.weight * self.dim_weights)
        return s[:, None] * J, s * (self._desired(error, velocity) - drift)

    def least_squares(self, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
        """(A, r) such that the task's cost is ‖A q̈ − r‖² (weights folded in)."""
        return self.weighted_rows(self.compute_jacobian(state), self.compute_error(state),
                                  self.compute_velocity(state), self.compute_drift(state))

    def add_to_cost(self, state: RobotState, H: np.ndarray, g: np.ndarray) -> None:
        """Accumulate the task's cost into the QP cost ``½ q̈ᵀ H q̈ + gᵀ q̈`` (in place).

        ‖A q̈ − r‖² = q̈ᵀ(AᵀA)q̈ − 2(Aᵀr)ᵀq̈ + const, i.e. H += AᵀA and g −= Aᵀr up to the factor 2 that
        every task shares. Tasks with a sparse Jacobian override this to skip the dense product; the
        stack stacks the (A, r) rows of every task that does not, and forms one product for all.
        """
        A, r = self.least_squares(state)
        H += A.T @ A
        g -= A.T @ r
