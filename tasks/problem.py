"""The assembled QP of one tick, in proxsuite's form, and its solution.

    min ½ xᵀHx + gᵀx   s.t.   A x = b,   l ≤ C x ≤ u,   lb ≤ x ≤ ub
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class VariableLayout:
    """Where each block of variables sits in x.

    Attributes:
        nv: number of acceleration variables (first block): q̈ (nv), or z in the null-space formulation.
        n_torque: number of u variables (0 in kinematic mode and in the torque-eliminated formulation).
        forces: slice of each contact's force coefficients in x, by contact name.
    """

    nv: int
    n_torque: int = 0
    forces: dict[str, slice] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Total number of variables."""
        return self.nv + self.n_torque + sum(s.stop - s.start for s in self.forces.values())

    @property
    def torque(self) -> slice:
        """Slice of u in x (empty when torques are eliminated)."""
        return slice(self.nv, self.nv + self.n_torque)


@dataclass
class QPProblem:
    """One tick's QP, inspectable before it is solved (see the module docstring for the form)."""

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray  # noqa: E741
    u: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    layout: VariableLayout
    mode: str
    JtW: np.ndarray | None = None  # (nv, nf) J_Cᵀ Λ_C of eq. (2), dynamic mode only
    Z: np.ndarray | None = None  # null-space formulation: q̈ = qdd_offset + Z x[:Z.shape[1]]
    qdd_offset: np.ndarray | None = None
    diagonal_from: int | None = None  # k with H[k:, k:] diagonal and H[k:, :k] = 0 (structure for solvers)

    def accelerations(self, x: np.ndarray) -> np.ndarray:
        """q̈ from a solution x of this problem."""
        if self.Z is None:
            return x[: self.layout.nv]
        assert self.qdd_offset is not None
        return self.qdd_offset + self.Z @ x[: self.Z.shape[1]]

    @property
    def shape(self) -> tuple[int, int, int]:
        """(variables, equality rows, inequality rows)."""
        return self.H.shape[0], self.A.shape[0], self.C.shape[0]

    def violation(self, x: np.ndarray) -> float:
        """Largest constraint violation of x (∞-norm over all rows and bounds)."""
        worst = 0.0
        if self.A.shape[0]:
            worst = max(worst, float(np.max(np.abs(self.A @ x - self.b))))
        if self.C.shape[0]:
            cx = self.C @ x
            worst = max(worst, float(np.max(np.maximum(self.l - cx, 0.0))),
                        float(np.max(np.maximum(cx - self.u, 0.0))))
        worst = max(worst, float(np.max(np.maximum(self.lb - x, 0.0))),
                    float(np.max(np.maximum(x - self.ub, 0.0))))
        return worst


@dataclass
class Solution:
    """What the controller computed at one tick.

    Attributes:
        qdd: joint-space acceleration q̈ (nv,).
        tau: actuated torques u (na,) [N·m] (dynamic mode), else None.
        forces: force coefficients f ≥ 0 of each contact, by name.
        wrenches: each contact's wrench [N, N·m] at its surface origin, world axes, by name.
        x: the raw QP solution.
        build_time: time spent assembling the QP [s].
        solve_time: time spent in the solver [s].
        iterations: solver iterations.
        relaxed: the collision rows needed slack this tick (see ``TaskStack``).
    """

    qdd: np.ndarray
    tau: np.ndarray | None
    forces: dict[str, np.ndarray]
    wrenches: dict[str, np.ndarray]
    x: np.ndarray
    build_time: float = 0.0
    solve_time: float = 0.0
    iterations: int = 0
    relaxed: bool = False
