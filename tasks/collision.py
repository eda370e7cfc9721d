"""Collision avoidance by the velocity damper (8), on convex hulls, with Pinocchio/coal distances.

For a pair (b1, b2) with distance d, witness points p1, p2 and unit normal n from b1 to b2,
ḋ = nᵀ(ṗ2 − ṗ1) and, with witness points fixed on their bodies, d̈ ≈ nᵀ(J2 − J1) q̈ + nᵀ(J̇2 − J̇1) q̇.
Below the influence distance d_i the QP enforces (8):

    d̈ ≥ (1/Δt) (−ξ (d − d_s)/(d_i − d_s) − ḋ)

so that the approach speed after one tick is at most ξ (d − d_s)/(d_i − d_s).
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from mcret.errors import InputError, UnknownNameError
from mcret.robots.model import RobotModel
from mcret.robots.module import CollisionPairSpec
from mcret.robots.state import RobotState


@dataclass(frozen=True)
class EnvironmentBody:
    """A fixed body of the environment for distance queries.

    Attributes:
        name: body name, used by collision pairs.
        shape: a coal collision geometry (e.g. ``coal.Box(lx, ly, lz)``, full side lengths [m]).
        placement: world pose of the shape's centre.
    """

    name: str
    shape: coal.CollisionGeometry
    placement: pin.SE3


@dataclass
class PairReading:
    """Distance state of one pair at the current tick (world frame)."""

    distance: float
    point1: np.ndarray
    point2: np.ndarray
    normal: np.ndarray


class CollisionAvoidance:
    """All collision pairs of a stack, evaluated once per tick with one ``computeDistances`` call.

    Args:
        robot: robot model (its convex hulls).
        pairs: pairs of bodies (robot link names, or environment body names as body2).
        environment: fixed environment bodies.
    """

    def __init__(self, robot: RobotModel, pairs: list[CollisionPairSpec],
                 environment: list[EnvironmentBody] | None = None) -> None:
        self.robot = robot
        self.geom = pin.GeometryModel()
        for g in robot.collision_model.geometryObjects:
            self.geom.addGeometryObject(g)
        self.environment = list(environment or [])
        n_robot = len(self.geom.geometryObjects)
        for body in self.environment:
            if body.name in robot.collision_body_names:
                raise InputError(f"environment body {body.name!r} has the name of a robot body")
            self.geom.addGeometryObject(pin.GeometryObject(body.name, 0, 0, body.placement, body.shape))
        names = [g.name for g in self.geom.geometryObjects]
        self.pairs = list(pairs)
        self._joints: list[tuple[int, int]] = []
        for spec in self.pairs:
            if spec.body1 not in names[:n_robot]:
                raise UnknownNameError("robot collision body", spec.body1, names[:n_robot])
            if spec.body2 not in names:
                raise UnknownNameError("collision body", spec.body2, names)
            i1, i2 = names.index(spec.body1), names.index(spec.body2)
            self.geom.addCollisionPair(pin.CollisionPair(i1, i2))
            self._joints.append((self.geom.geometryObjects[i1].parentJoint,
                                 self.geom.geometryObjects[i2].parentJoint))
        self.gdata = pin.GeometryData(self.geom)
        for req in self.gdata.distanceRequests:
            req.enable_signed_distance = True
        self.d_i = np.array([p.d_i for p in self.pairs])
        self.d_s = np.array([p.d_s for p in self.pairs])
        self.xi = np.array([p.xi for p in self.pairs])
        self.readings: list[PairReading] = []

    def __len__(self) -> int:
        return len(self.pairs)

    def update(self, state: RobotState) -> None:
        """Compute every pair's distance and witness points at the state's configuration."""
        pin.updateGeometryPlacements(state.model, state.data, self.geom, self.gdata)
        pin.computeDistances(self.geom, self.gdata)
        self.readings = []
        for res in self.gdata.distanceResults:
            p1, p2 = res.getNearestPoint1().copy(), res.getNearestPoint2().copy()
            n = np.array(res.normal, dtype=float)
            norm = np.linalg.norm(n)
            n = n / norm if norm > 1e-12 else np.array([0.0, 0.0, 1.0])
            self.readings.append(PairReading(float(res.min_distance), p1, p2, n))

    def distances(self) -> np.ndarray:
        """Current distance of every pair [m] (negative when penetrating)."""
        return np.array([r.distance for r in self.readings])

    def _point(self, state: RobotState, jid: int, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J (3, nv), velocity, drift) of a world point fixed on joint ``jid``'s body."""
        if jid == 0:
            zero = np.zeros(3)
            return np.zeros((3, state.model.nv)), zero, zero
        Jj = state.joint_jacobian(jid)
        o = state.data.oMi[jid].translation
        r = p - o
        J = Jj[:3] - np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]]) @ Jj[3:]
        v_o, w, a_o, alpha = state.joint_motion(jid)
        vel = v_o + np.cross(w, r)
        acc = a_o + np.cross(alpha, r) + np.cross(w, np.cross(w, r))
        return J, vel, acc

    def rows(self, state: RobotState, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Rows of constraint (8): ``Jd q̈ ≥ lower`` for every pair (lower = −inf beyond d_i).

        Returns:
            (Jd (n_pairs, nv), lower (n_pairs,)).
        """
        n_pairs = len(self.pairs)
        Jd = np.zeros((n_pairs, state.model.nv))
        lower = np.full(n_pairs, -np.inf)
        for k, (reading, (j1, j2)) in enumerate(zip(self.readings, self._joints, strict=True)):
            if reading.distance >= self.d_i[k]:
                continue
            J1, v1, a1 = self._point(state, j1, reading.point1)
            J2, v2, a2 = self._point(state, j2, reading.point2)
            n = reading.normal
            Jd[k] = n @ (J2 - J1)
            d_dot = n @ (v2 - v1)
            drift = n @ (a2 - a1)
            d = reading.distance
            ratio = (d - self.d_s[k]) / (self.d_i[k] - self.d_s[k])
            lower[k] = (-self.xi[k] * ratio - d_dot) / dt - drift
        return Jd, lower


def box(name: str, size: tuple[float, float, float], xyz: tuple[float, float, float],
        rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> EnvironmentBody:
    """An environment box: full side lengths [m], centre position [m] and roll-pitch-yaw [rad]."""
    R = pin.rpy.rpyToMatrix(np.asarray(rpy, dtype=float))
    return EnvironmentBody(name, coal.Box(*size), pin.SE3(R, np.asarray(xyz, dtype=float)))
