"""The task contract: error, Jacobian and drift; the base class turns them into a QP cost.

A task τ with Jacobian J contributes ``w ‖diag(√ω)(J q̈ + J̇q̇ − τ̈ᵈ)‖²`` to the cost (1), with the
desired acceleration of the paper's eq. (9)/(10)::

    τ̈ᵈ = τ̈_ref + D (τ̇_ref − J q̇) + K e,      e = τ_ref ⊖ τ,   D = 2√K by default.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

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

    The numbers that change while a task runs live in one parameter block, ``params`` (float64):
    ``[w, max_error (inf: none), K (dim), D (dim), ω (dim), τ̇_ref (dim), τ̈_ref (dim), target..., extra...]``.
    The attributes are views into it, and the compiled task cost (:mod:`mcret._native`) reads it in place,
    so a task of a kind the kernel knows (``kind`` not None) costs no Python work per tick.
    """

    kind: ClassVar[int | None] = None  # the compiled kernel's task kind (native/tasks.hpp), None: Python only
    extra_size: ClassVar[int] = 0  # entries after the target in the parameter block

    def __init__(self, name: str, dim: int, *, stiffness: float | np.ndarray = 1.0,
                 damping: float | np.ndarray | None = None, weight: float = 1.0,
                 dim_weights: np.ndarray | list[float] | None = None, max_error: float | None = None,
                 target_shape: tuple[int, ...] = (0,)) -> None:
        self.name = name
        self.dim = dim
        target_size = int(np.prod(target_shape))
        self._target_shape = target_shape
        self.params = np.zeros(2 + 5 * dim + target_size + self.extra_size)
        views = [self.params[2 + i * dim:2 + (i + 1) * dim] for i in range(5)]
        self._K, self._D, self._omega, self._ref_v, self._ref_a = views
        self._target_block = self.params[2 + 5 * dim:2 + 5 * dim + target_size]
        self._extra_block = self.params[2 + 5 * dim + target_size:]
        self.max_error = max_error
        self.weight = weight
        omega = np.ones(dim) if dim_weights is None else np.asarray(dim_weights, dtype=float)
        if omega.shape != (dim,) or (omega < 0).any():
            raise ValueError(f"task {name}: dim_weights must be {dim} non-negative numbers")
        self._omega[:] = omega
        self.set_gains(stiffness, damping)

    # ------------------------------------------------------------------ the parameter block's views
    @property
    def weight(self) -> float:
        """w, the task's weight in the cost."""
        return float(self.params[0])

    @weight.setter
    def weight(self, value: float) -> None:
        self.params[0] = float(value)

    @property
    def max_error(self) -> float | None:
        """The error norm the feedback is clipped to, or None."""
        value = float(self.params[1])
        return None if value == np.inf else value

    @max_error.setter
    def max_error(self, value: float | None) -> None:
        self.params[1] = np.inf if value is None else float(value)

    @property
    def target(self) -> np.ndarray:
        """The task's reference (a view into the parameter block; its shape is the task's)."""
        return self._target_block.reshape(self._target_shape)

    @target.setter
    def target(self, value: np.ndarray) -> None:
        self._target_block.reshape(self._target_shape)[...] = value

    @property
    def stiffness(self) -> np.ndarray:
        """K [1/s²], one per dimension."""
        return self._K

    @stiffness.setter
    def stiffness(self, value: float | np.ndarray) -> None:
        self._K[:] = value

    @property
    def damping(self) -> np.ndarray:
        """D [1/s], one per dimension."""
        return self._D

    @damping.setter
    def damping(self, value: float | np.ndarray) -> None:
        self._D[:] = value

    @property
    def dim_weights(self) -> np.ndarray:
        """ω, the per-dimension weights."""
        return self._omega

    @dim_weights.setter
    def dim_weights(self, value: np.ndarray | list[float]) -> None:
        self._omega[:] = value

    @property
    def ref_velocity(self) -> np.ndarray:
        """τ̇_ref, the feed-forward velocity."""
        return self._ref_v

    @ref_velocity.setter
    def ref_velocity(self, value: np.ndarray) -> None:
        self._ref_v[:] = value

    @property
    def ref_acceleration(self) -> np.ndarray:
        """τ̈_ref, the feed-forward acceleration."""
        return self._ref_a

    @ref_acceleration.setter
    def ref_acceleration(self, value: np.ndarray) -> None:
        self._ref_a[:] = value

    def set_gains(self, stiffness: float | np.ndarray, damping: float | np.ndarray | None = None) -> None:
        """Set K [1/s²] and D [1/s] (D defaults to 2√K)."""
        K = np.broadcast_to(np.asarray(stiffness, dtype=float), (self.dim,))
        if (K < 0).any():
            raise ValueError(f"task {self.name}: stiffness must be >= 0")
        self._K[:] = K
        self._D[:] = 2.0 * np.sqrt(K) if damping is None else np.broadcast_to(np.asarray(damping, dtype=float),
                                                                              (self.dim,))

    def set_reference_derivatives(self, velocity: np.ndarray | None = None,
                                  acceleration: np.ndarray | None = None) -> None:
        """Feed-forward τ̇_ref and τ̈_ref of eq. (9); zero for a fixed target (10)."""
        self._ref_v[:] = 0.0 if velocity is None else velocity
        self._ref_a[:] = 0.0 if acceleration is None else acceleration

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
