"""Small 3-vector and rotation helpers: numpy's generic ``cross`` costs ~40 µs a call, these ~1 µs."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for two 3-vectors."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def tilt_deg(rotation: np.ndarray) -> float:
    """Angle [deg] between a body's z axis (the third column of its rotation matrix) and the world's."""
    return math.degrees(math.acos(min(1.0, max(-1.0, float(rotation[2, 2])))))


def skew(w: np.ndarray) -> np.ndarray:
    """The matrix [w]× with [w]× b = w × b."""
    w0, w1, w2 = float(w[0]), float(w[1]), float(w[2])
    return np.array([[0.0, -w2, w1], [w2, 0.0, -w0], [-w1, w0, 0.0]])


class Placement:
    """A rigid placement (rotation (3, 3), translation (3,)) read from the compiled kinematics: what
    ``RobotState.frame_pose`` returns; Pinocchio's SE3 operations are available through :meth:`se3`."""

    __slots__ = ("rotation", "translation")

    def __init__(self, rotation: np.ndarray, translation: np.ndarray) -> None:
        self.rotation = rotation
        self.translation = translation

    @property
    def homogeneous(self) -> np.ndarray:
        """(4, 4) homogeneous matrix."""
        out = np.eye(4)
        out[:3, :3], out[:3, 3] = self.rotation, self.translation
        return out

    def se3(self) -> pin.SE3:
        """The placement as a Pinocchio SE3."""
        return pin.SE3(self.rotation, self.translation)

    def __mul__(self, other: Placement | pin.SE3) -> pin.SE3:
        return self.se3() * (other.se3() if isinstance(other, Placement) else other)

    def inverse(self) -> pin.SE3:
        return self.se3().inverse()

    def act(self, x: np.ndarray) -> np.ndarray:
        """The placement applied to a point (3,)."""
        return self.rotation @ x + self.translation

    def actInv(self, x: np.ndarray) -> np.ndarray:
        """The inverse placement applied to a point (3,)."""
        return self.rotation.T @ (x - self.translation)
