"""The kinematic backend: integrates the QP's q̈ exactly (no physics), for fast deterministic runs.

So that a kinematic pass predicts a simulator pass, it reports what a simulator would see geometrically:
every robot collision hull that touches or penetrates an environment body (floor or box) is a contact, and
the runner then applies the same unwanted-contact check as with PyBullet. Having no physics, it cannot
fall; the runner checks static balance instead (``physics = False``).
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from mcret.backends.base import BackendState, Command, ContactReading
from mcret.environment.scene import Scene
from mcret.robots.model import RobotModel
from mcret.robots.state import integrate


class GeometricContacts:
    """Robot collision hulls against the environment's floors (half-spaces) and boxes, with coal.

    Args:
        robot: the robot model (its convex hulls).
        scene: the environment.
    """

    def __init__(self, robot: RobotModel, scene: Scene) -> None:
        self.robot = robot
        self.geom = pin.GeometryModel()
        for g in robot.collision_model.geometryObjects:
            self.geom.addGeometryObject(g)
        n = len(self.geom.geometryObjects)
        self.bodies: list[str] = []
        for plane in scene.planes:
            shape = coal.Halfspace(np.array([0.0, 0.0, 1.0]), plane.height)
            self.geom.addGeometryObject(pin.GeometryObject(plane.name, 0, 0, pin.SE3.Identity(), shape))
            self.bodies.append(plane.name)
        for b in scene.boxes:
            self.geom.addGeometryObject(pin.GeometryObject(b.name, 0, 0, b.pose, coal.Box(*b.size)))
            self.bodies.append(b.name)
        self.pairs: list[tuple[str, str]] = []
        for i in range(n):
            for k, body in enumerate(self.bodies):
                self.geom.addCollisionPair(pin.CollisionPair(i, n + k))
                self.pairs.append((self.geom.geometryObjects[i].name, body))
        self.data = robot.model.createData()
        self.gdata = pin.GeometryData(self.geom)
        for req in self.gdata.distanceRequests:
            req.enable_signed_distance = True

    def contacts(self, q: np.ndarray) -> list[ContactReading]:
        """Every hull touching or penetrating an environment body at q (normal force unknown: 0)."""
        if not self.pairs:
            return []
        pin.forwardKinematics(self.robot.model, self.data, q)
        pin.updateGeometryPlacements(self.robot.model, self.data, self.geom, self.gdata)
        # a collision query per pair (GJK stops once it separates the shapes), a distance only where they touch
        if not pin.computeCollisions(self.geom, self.gdata, False):
            return []
        out = []
        for k, ((link, body), res) in enumerate(zip(self.pairs, self.gdata.collisionResults, strict=True)):
            if res.isCollision():
                hit = pin.computeDistance(self.geom, self.gdata, k)
                if hit.min_distance <= 0.0:
                    out.append(ContactReading(link, body, 0.0, np.array(hit.getNearestPoint1())))
        return out


class KinematicBackend:
    """q⁺ = q ⊕ (q̇Δt + ½q̈Δt²), q̇⁺ = q̇ + q̈Δt: the integrator the QP's constraints assume."""

    name = "kinematic"
    closed_loop = True  # what it measures is the integrated state
    physics = False  # it cannot fall: the runner checks static balance

    def __init__(self, **options: object) -> None:
        if options:
            from mcret.errors import InputError

            raise InputError(f"the kinematic backend takes no options, got {', '.join(options)}")
        self.time = 0.0

    def connect(self, robot: RobotModel, scene: Scene, q0: np.ndarray, dt: float) -> None:
        """Start at q0, at rest."""
        self.robot, self.dt = robot, dt
        self.q, self.v = np.array(q0, dtype=float), np.zeros(robot.nv)
        self.geometry = GeometricContacts(robot, scene)

    def read(self) -> BackendState:
        """The integrated state, with the hulls that touch the environment."""
        return BackendState(self.time, self.q.copy(), self.v.copy(), self.geometry.contacts(self.q))

    def write(self, command: Command) -> None:
        """Integrate the command's q̈ over one period."""
        self.q, self.v = integrate(self.robot.model, self.q, self.v, command.qdd, self.dt)
        self.time += self.dt

    def hold(self, q: np.ndarray, v: np.ndarray) -> None:
        """Set the state (lifter)."""
        self.q, self.v = np.array(q, dtype=float), np.array(v, dtype=float)
        self.time += self.dt

    def lower(self, q: np.ndarray) -> None:
        """Set the state at rest."""
        self.q, self.v = np.array(q, dtype=float), np.zeros(self.robot.nv)

    def close(self) -> None:
        """Nothing to release."""
