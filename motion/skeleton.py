"""A joint hierarchy with fixed offsets, and its forward kinematics (Z-up world, metres).

Used to synthesise human motions (the demo generator) and to write them as BVH, where a skeleton plus
local joint rotations is the file's content.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin


@dataclass(frozen=True)
class Skeleton:
    """Segments in parent-before-child order.

    Attributes:
        names: segment names.
        parents: index of each segment's parent (−1 for the root).
        offsets: (S, 3) origin of each segment in its parent's frame [m] (the root's is unused).
        end_sites: (S, 3) end-site offset of leaf segments in their own frame [m] (zero elsewhere).
    """

    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray
    end_sites: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.names)
        if len(self.parents) != n or self.offsets.shape != (n, 3) or self.end_sites.shape != (n, 3):
            raise ValueError("names, parents, offsets and end_sites must describe the same segments")
        for i, p in enumerate(self.parents):
            if (i == 0) != (p < 0) or p >= i:
                raise ValueError(f"segment {self.names[i]}: the root must come first and parents before children")

    def index(self, name: str) -> int:
        """Position of a segment by name."""
        return self.names.index(name)

    def children(self, i: int) -> list[int]:
        """Indices of the segments whose parent is i."""
        return [k for k, p in enumerate(self.parents) if p == i]

    def forward(self, root_position: np.ndarray, local_rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World positions (S, 3) and rotation matrices (S, 3, 3) from the root position and the local
        rotation of every segment relative to its parent (the root's relative to the world)."""
        S = len(self.names)
        R = np.empty((S, 3, 3))
        p = np.empty((S, 3))
        for i, parent in enumerate(self.parents):
            if parent < 0:
                R[i] = local_rotations[i]
                p[i] = root_position
            else:
                R[i] = R[parent] @ local_rotations[i]
                p[i] = p[parent] + R[parent] @ self.offsets[i]
        return p, R


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """(…, 4) unit quaternions w, x, y, z (w ≥ 0) of (…, 3, 3) rotation matrices."""
    R = np.asarray(R, dtype=float)
    flat = R.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 4))
    for k, m in enumerate(flat):
        x, y, z, w = pin.Quaternion(m).coeffs()
        out[k] = np.array([w, x, y, z]) * (1.0 if w >= 0 else -1.0)
    return out.reshape(*R.shape[:-2], 4)


def axis_rotation(axis: str, angle: float) -> np.ndarray:
    """Rotation matrix about a principal axis ``"x"``, ``"y"`` or ``"z"`` by ``angle`` [rad]."""
    c, s = np.cos(angle), np.sin(angle)
    if axis == "x":
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    if axis == "y":
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    if axis == "z":
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    raise ValueError(f"axis must be x, y or z, got {axis!r}")


def euler_zxy(R: np.ndarray) -> np.ndarray:
    """Angles (z, x, y) [rad] with R = Rz(z) Rx(x) Ry(y) (intrinsic ZXY, BVH's 'Zrotation Xrotation
    Yrotation'); valid for |x| < 90°."""
    x = np.arcsin(np.clip(R[2, 1], -1.0, 1.0))
    y = np.arctan2(-R[2, 0], R[2, 2])
    z = np.arctan2(-R[0, 1], R[1, 1])
    return np.array([z, x, y])
