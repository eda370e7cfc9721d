"""The environment of a run as plain geometry: floors, boxes and their named contact surfaces.

Built from a scenario by ``mcret.fsm``; read by backends (to simulate it), by states (to place links on
surfaces) and by the collision damper (as coal shapes). Knows nothing of files or of the controller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

_FACES = {"+x": (0, 1.0), "-x": (0, -1.0), "+y": (1, 1.0), "-y": (1, -1.0), "+z": (2, 1.0), "-z": (2, -1.0)}


@dataclass(frozen=True)
class SceneSurface:
    """A planar environment contact surface.

    Attributes:
        name: surface name.
        body: name of the body it belongs to.
        center: world position of its centre [m].
        normal: outward unit normal (world).
        axes: (2, 3) in-plane unit axes (world).
        half_extents: half side lengths along ``axes`` [m] (inf for a floor).
        friction: friction coefficient.
    """

    name: str
    body: str
    center: np.ndarray
    normal: np.ndarray
    axes: np.ndarray
    half_extents: np.ndarray
    friction: float

    def project(self, point: np.ndarray) -> np.ndarray:
        """Projection of a point onto the surface's plane along its normal [m]."""
        p = np.asarray(point, dtype=float)
        return p - self.normal * float((p - self.center) @ self.normal)

    def height_of(self, point: np.ndarray) -> float:
        """Signed distance [m] of a point above the surface's plane."""
        return float((np.asarray(point, dtype=float) - self.center) @ self.normal)

    def contains(self, point: np.ndarray, margin: float = 0.0) -> bool:
        """True if the projection of ``point`` lies inside the rectangle (shrunk by ``margin`` [m])."""
        d = np.asarray(point, dtype=float) - self.center
        return bool(np.all(np.abs(self.axes @ d) <= self.half_extents - margin))


@dataclass(frozen=True)
class SceneBox:
    """A fixed box: full side lengths [m], world pose of its centre, friction."""

    name: str
    size: np.ndarray
    pose: pin.SE3
    friction: float


@dataclass(frozen=True)
class ScenePlane:
    """An infinite horizontal floor at ``height`` [m]."""

    name: str
    height: float
    friction: float


@dataclass
class Scene:
    """All bodies and named surfaces of the environment."""

    planes: list[ScenePlane] = field(default_factory=list)
    boxes: list[SceneBox] = field(default_factory=list)
    surfaces: dict[str, SceneSurface] = field(default_factory=dict)

    @property
    def body_names(self) -> list[str]:
        """Names of every body."""
        return [p.name for p in self.planes] + [b.name for b in self.boxes]

    def add_plane(self, name: str, height: float, friction: float, surface: str) -> None:
        """Add a floor and its top surface."""
        self.planes.append(ScenePlane(name, height, friction))
        self.surfaces[surface] = SceneSurface(
            surface, name, np.array([0.0, 0.0, height]), np.array([0.0, 0.0, 1.0]),
            np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]), np.array([np.inf, np.inf]), friction)

    def add_box(self, name: str, size: tuple[float, float, float], xyz: tuple[float, float, float],
                rpy: tuple[float, float, float], friction: float, faces: dict[str, str]) -> None:
        """Add a box and its named face surfaces (``{surface name: face such as "+z"}``)."""
        R = pin.rpy.rpyToMatrix(np.asarray(rpy, dtype=float))
        pose = pin.SE3(R, np.asarray(xyz, dtype=float))
        half = np.asarray(size, dtype=float) / 2.0
        self.boxes.append(SceneBox(name, np.asarray(size, dtype=float), pose, friction))
        for surface, face in faces.items():
            axis, sign = _FACES[face]
            others = [i for i in range(3) if i != axis]
            normal = sign * R[:, axis]
            center = pose.translation + normal * half[axis]
            self.surfaces[surface] = SceneSurface(surface, name, center, normal,
                                                  np.vstack([R[:, others[0]], R[:, others[1]]]),
                                                  half[others], friction)
