"""Tasks on robot frames: position (world or relative to the base), orientation, contact normal."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from mcret.robots.spatial import cross, skew
from mcret.robots.state import RobotState
from mcret.tasks.base import Task


class PositionTask(Task):
    """Position of a frame origin [m].

    With ``relative_to`` = a base frame id, the task is the position of the frame with respect to the
    base, in the base's axes: x = R_bᵀ (p − p_b) (the paper's link task, relative to the waist link).

    Args:
        frame_id: Pinocchio frame id (a link or surface frame).
        relative_to: None for world coordinates, or the id of the base frame.
    """

    def __init__(self, name: str, frame_id: int, *, relative_to: int | None = None, **kw: Any) -> None:
        super().__init__(name, 3, target_shape=(3,), **kw)
        self.frame_id = frame_id
        self.relative_to = relative_to

    @property
    def kind(self) -> int:
        return 0 if self.relative_to is None else 1

    @property
    def frames(self) -> tuple[int, int]:
        """The frames the compiled kernel reads: the frame, and the base frame (or -1)."""
        return self.frame_id, -1 if self.relative_to is None else self.relative_to


    def set_target(self, position: np.ndarray, velocity: np.ndarray | None = None,
                   acceleration: np.ndarray | None = None) -> None:
        """Reference position [m] (and its derivatives) in world or base coordinates."""
        self.target = np.asarray(position, dtype=float).copy()
        self.set_reference_derivatives(velocity, acceleration)

    def value(self, state: RobotState) -> np.ndarray:
        """Current task value [m]."""
        p = state.frame_pose(self.frame_id).translation
        if self.relative_to is None:
            return p.copy()
        base = state.frame_pose(self.relative_to)
        return base.rotation.T @ (p - base.translation)

    def compute_error(self, state: RobotState) -> np.ndarray:
        return self.target - self.value(state)

    def compute_jacobian(self, state: RobotState) -> np.ndarray:
        J = state.frame_jacobian(self.frame_id)[:3]
        if self.relative_to is None:
            return J
        base = state.frame_pose(self.relative_to)
        Jb = state.frame_jacobian(self.relative_to)
        d = state.frame_pose(self.frame_id).translation - base.translation
        return base.rotation.T @ (J - Jb[:3] + skew(d) @ Jb[3:])

    def compute_velocity(self, state: RobotState) -> np.ndarray:
        vp = state.frame_velocity(self.frame_id)[:3]
        if self.relative_to is None:
            return vp
        return self.compute_jacobian(state) @ state.v

    def least_squares(self, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
        """The base-class rows; in world coordinates with the frame terms fetched once."""
        if self.relative_to is not None:
            return super().least_squares(state)
        fid = self.frame_id
        return self.weighted_rows(state.frame_jacobian(fid)[:3], self.target - state.frame_pose(fid).translation,
                                  state.frame_velocity(fid)[:3], state.frame_drift(fid)[:3])

    def compute_drift(self, state: RobotState) -> np.ndarray:
        ap = state.frame_drift(self.frame_id)[:3]
        if self.relative_to is None:
            return ap
        base = state.frame_pose(self.relative_to)
        vb = state.frame_velocity(self.relative_to)
        ab = state.frame_drift(self.relative_to)
        vp = state.frame_velocity(self.frame_id)[:3]
        w, alpha = vb[3:], ab[3:]
        d = state.frame_pose(self.frame_id).translation - base.translation
        dv = vp - vb[:3]
        y = dv - cross(w, d)
        return base.rotation.T @ (ap - ab[:3] - cross(alpha, d) - cross(w, dv) - cross(w, y))


class OrientationTask(Task):
    """Orientation of a frame in the world; error e = log₃(R_ref R_ᵀ) [rad], velocities are ω."""

    kind = 2

    def __init__(self, name: str, frame_id: int, **kw: Any) -> None:
        super().__init__(name, 3, target_shape=(3, 3), **kw)
        self.frame_id = frame_id
        self.frames = (frame_id, -1)
        self.target = np.eye(3)


    def set_target(self, rotation: np.ndarray, angular_velocity: np.ndarray | None = None,
                   angular_acceleration: np.ndarray | None = None) -> None:
        """Reference rotation matrix (world), with optional ω_ref [rad/s] and α_ref [rad/s²]."""
        self.target = np.asarray(rotation, dtype=float).copy()
        self.set_reference_derivatives(angular_velocity, angular_acceleration)

    def compute_error(self, state: RobotState) -> np.ndarray:
        return pin.log3(self.target @ state.frame_pose(self.frame_id).rotation.T)

    def compute_jacobian(self, state: RobotState) -> np.ndarray:
        return state.frame_jacobian(self.frame_id)[3:]

    def compute_velocity(self, state: RobotState) -> np.ndarray:
        return state.frame_velocity(self.frame_id)[3:]

    def compute_drift(self, state: RobotState) -> np.ndarray:
        return state.frame_drift(self.frame_id)[3:]


class ContactNormalTask(Task):
    """Contact orientation: turn a robot surface to face an environment surface (eqs. 11 and 17), two dimensions.

    ν_link is the surface frame's z axis (out of the robot) and ν_env the environment surface's outward
    normal; the surfaces face each other when ν_link = m = −ν_env, i.e. φ = ⟨ν_link | m⟩ = 1 (the paper's
    φ, see :meth:`value`). The task is the paper's φ → 1 written as the rotation that takes ν_link onto
    m: error e = T θ a, with θ the angle between ν_link and m, a = ν_link × m / |ν_link × m| the axis
    that turns one onto the other and T (2, 3) an orthonormal basis of the plane normal to m. Its
    velocity is T ω (the frame's angular velocity; the turn about m leaves the normals as they are).
    Unlike the scalar 1 − φ ≈ θ²/2, whose Jacobian vanishes with sin θ, this error is linear in θ with a
    Jacobian of full rank at alignment, so the last degrees converge at the task's own gains instead of
    stalling against the posture task (docs/robustness.md).

    Args:
        frame_id: the robot surface frame.
        env_normal: outward normal of the environment surface (world).
    """

    kind = 3
    extra_size = 9  # m (3), then the tangent basis T (2 × 3)

    def __init__(self, name: str, frame_id: int, env_normal: np.ndarray | list[float], **kw: Any) -> None:
        super().__init__(name, 2, **kw)
        self.frame_id = frame_id
        self.frames = (frame_id, -1)
        self.m = self._extra_block[:3]
        self.tangent = self._extra_block[3:].reshape(2, 3)
        self.set_normal(env_normal)

    def set_normal(self, env_normal: np.ndarray | list[float]) -> None:
        """Set the environment surface's outward normal (normalised here)."""
        n = np.asarray(env_normal, dtype=float)
        self.m[:] = -n / np.linalg.norm(n)
        helper = np.eye(3)[int(np.argmin(np.abs(self.m)))]
        t1 = cross(self.m, helper)
        t1 /= np.linalg.norm(t1)
        self.tangent[:] = np.vstack([t1, cross(self.m, t1)])

    def value(self, state: RobotState) -> np.ndarray:
        """φ in [−1, 1] (1: the surfaces face each other)."""
        return np.array([state.frame_pose(self.frame_id).rotation[:, 2] @ self.m])

    def compute_error(self, state: RobotState) -> np.ndarray:
        n = state.frame_pose(self.frame_id).rotation[:, 2]
        axis = cross(n, self.m)
        s = float(np.linalg.norm(axis))
        theta = math.atan2(s, float(n @ self.m))
        if s < 1e-12:  # aligned (θ = 0), or facing away (θ = π: any axis in the tangent plane turns it)
            return np.array([theta, 0.0])
        return self.tangent @ axis * (theta / s)

    def compute_jacobian(self, state: RobotState) -> np.ndarray:
        return self.tangent @ state.frame_jacobian(self.frame_id)[3:]

    def compute_velocity(self, state: RobotState) -> np.ndarray:
        return self.tangent @ state.frame_velocity(self.frame_id)[3:]

    def compute_drift(self, state: RobotState) -> np.ndarray:
        return self.tangent @ state.frame_drift(self.frame_id)[3:]


class DirectionTask(Task):
    """Direction of the segment from one frame origin to another (an upper arm: shoulder → elbow), unitless.

    Value u = (p_b − p_a) / |p_b − p_a|, error e = u_ref − u (the chord, ≈ the angle [rad] for small angles),
    velocity u̇ = P (v_b − v_a) / L with P = I − u uᵀ and L = |p_b − p_a|.

    Args:
        frame_a: the frame the segment starts at.
        frame_b: the frame it ends at.
    """

    kind = 4

    def __init__(self, name: str, frame_a: int, frame_b: int, **kw: Any) -> None:
        super().__init__(name, 3, target_shape=(3,), **kw)
        self.frame_a, self.frame_b = frame_a, frame_b
        self.frames = (frame_a, frame_b)
        self.target = np.array([0.0, 0.0, -1.0])


    def set_target(self, direction: np.ndarray, rate: np.ndarray | None = None) -> None:
        """Reference direction (normalised here) and its rate u̇_ref [1/s]."""
        d = np.asarray(direction, dtype=float)
        self.target = d / np.linalg.norm(d)
        self.set_reference_derivatives(rate)

    def _terms(self, state: RobotState) -> tuple[np.ndarray, np.ndarray, float]:
        d = state.frame_pose(self.frame_b).translation - state.frame_pose(self.frame_a).translation
        length = float(np.linalg.norm(d))
        u = d / length
        return u, np.eye(3) - np.outer(u, u), length

    def value(self, state: RobotState) -> np.ndarray:
        """u, the unit direction from frame a to frame b (world)."""
        return self._terms(state)[0]

    def compute_error(self, state: RobotState) -> np.ndarray:
        return self.target - self.value(state)

    def compute_jacobian(self, state: RobotState) -> np.ndarray:
        _, P, length = self._terms(state)
        Jd = state.frame_jacobian(self.frame_b)[:3] - state.frame_jacobian(self.frame_a)[:3]
        return P @ Jd / length

    def compute_drift(self, state: RobotState) -> np.ndarray:
        u, P, length = self._terms(state)
        dd = state.frame_velocity(self.frame_b)[:3] - state.frame_velocity(self.frame_a)[:3]
        ad = state.frame_drift(self.frame_b)[:3] - state.frame_drift(self.frame_a)[:3]
        du = P @ dd / length
        # d/dt (P / L) ḋ = −(u̇ uᵀ + u u̇ᵀ) ḋ / L − P ḋ (u·ḋ) / L²
        return P @ ad / length - (du * (u @ dd) + u * (du @ dd)) / length - du * (u @ dd) / length
