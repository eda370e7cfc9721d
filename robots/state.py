"""Per-tick kinematics and dynamics of a robot: one Pinocchio pass, then cached queries.

All Jacobians, velocities and drifts are in the LOCAL_WORLD_ALIGNED convention (origin at the frame,
axes of the world); the free-flyer velocity v[:6] is Pinocchio's (base frame).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from mcret.robots.model import RobotModel
from mcret.robots.spatial import cross

_LWA = pin.LOCAL_WORLD_ALIGNED


class RobotState:
    """Kinematic and dynamic quantities of a RobotModel at (q, v).

    Call :meth:`update` once per control tick; every query afterwards is computed at most once.

    Attributes:
        q: configuration (nq,).
        v: velocity (nv,) [rad/s, m/s].
    """

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.q = robot.half_sitting()
        self.v = np.zeros(robot.nv)
        self._cache: dict[tuple[str, int], np.ndarray] = {}
        self._com: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._M: np.ndarray | None = None
        self._lower = np.tri(robot.nv, k=-1, dtype=bool)  # strictly lower triangle
        self.update(self.q, self.v)

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Run the Pinocchio pass at (q, v): kinematics, Jacobians, bias accelerations, M, nle."""
        self.q = np.asarray(q, dtype=float)
        self.v = np.asarray(v, dtype=float)
        pin.computeAllTerms(self.model, self.data, self.q, self.v)  # also fills data.a with q̈ = 0
        pin.updateFramePlacements(self.model, self.data)
        self._cache.clear()
        self._com = None
        self._M = None

    # --------------------------------------------------------------------------------------- frames
    def frame_pose(self, fid: int) -> pin.SE3:
        """World pose of a frame."""
        return self.data.oMf[fid]

    def frame_jacobian(self, fid: int) -> np.ndarray:
        """(6, nv) frame Jacobian, linear rows first."""
        key = ("J", fid)
        if key not in self._cache:
            self._cache[key] = pin.getFrameJacobian(self.model, self.data, fid, _LWA)
        return self._cache[key]

    def frame_velocity(self, fid: int) -> np.ndarray:
        """(6,) frame velocity: linear velocity of the origin [m/s], angular velocity [rad/s]."""
        key = ("v", fid)
        if key not in self._cache:
            self._cache[key] = pin.getFrameVelocity(self.model, self.data, fid, _LWA).vector.copy()
        return self._cache[key]

    def frame_drift(self, fid: int) -> np.ndarray:
        """(6,) J̇ q̇ of the frame: classical linear and angular acceleration at q̈ = 0."""
        key = ("a", fid)
        if key not in self._cache:
            self._cache[key] = pin.getFrameClassicalAcceleration(self.model, self.data, fid, _LWA).vector.copy()
        return self._cache[key]

    def joint_jacobian(self, jid: int) -> np.ndarray:
        """(6, nv) Jacobian of a joint frame (origin at the joint)."""
        key = ("Jj", jid)
        if key not in self._cache:
            self._cache[key] = pin.getJointJacobian(self.model, self.data, jid, _LWA)
        return self._cache[key]

    def joint_motion(self, jid: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """World-aligned (v, ω, a_classical, α) of a joint frame origin at q̈ = 0."""
        key = ("m", jid)
        if key not in self._cache:
            R = self.data.oMi[jid].rotation
            vel = self.data.v[jid]
            acc = self.data.a[jid]
            lin, ang = vel.linear, vel.angular
            a_cls = acc.linear + cross(ang, lin)
            self._cache[key] = np.concatenate([R @ lin, R @ ang, R @ a_cls, R @ acc.angular])
        m = self._cache[key]
        return m[0:3], m[3:6], m[6:9], m[9:12]

    # ------------------------------------------------------------------------------------------ CoM
    def com_terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(CoM [m], its velocity [m/s], its drift [m/s²], its (3, nv) Jacobian), computed once per tick."""
        if self._com is None:
            # from the kinematics computeAllTerms left in data (data.a is the acceleration at q̈ = 0)
            pin.centerOfMass(self.model, self.data, pin.KinematicLevel.ACCELERATION, False)
            self._com = (self.data.com[0].copy(), self.data.vcom[0].copy(), self.data.acom[0].copy(),
                         self.data.Jcom)
        return self._com

    @property
    def com(self) -> np.ndarray:
        """Centre of mass [m]."""
        return self.com_terms()[0]

    @property
    def com_velocity(self) -> np.ndarray:
        """CoM velocity [m/s]."""
        return self.com_terms()[1]

    @property
    def com_drift(self) -> np.ndarray:
        """CoM acceleration at q̈ = 0 [m/s²]."""
        return self.com_terms()[2]

    @property
    def com_jacobian(self) -> np.ndarray:
        """(3, nv) CoM Jacobian."""
        return self.com_terms()[3]

    # ------------------------------------------------------------------------------------- dynamics
    @property
    def mass_matrix(self) -> np.ndarray:
        """(nv, nv) joint-space inertia matrix M(q), symmetric."""
        if self._M is None:
            M = self.data.M  # computeAllTerms fills the upper triangle
            np.copyto(M, M.T, where=self._lower)
            self._M = M
        return self._M

    @property
    def nonlinear_effects(self) -> np.ndarray:
        """(nv,) N(q, v) = Coriolis, centrifugal and gravity terms [N, N·m]."""
        return self.data.nle


def integrate(model: pin.Model, q: np.ndarray, v: np.ndarray, qdd: np.ndarray,
              dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One step of the integrator the joint-limit constraint (6) assumes.

    q⁺ = q ⊕ (q̇Δt + ½q̈Δt²), q̇⁺ = q̇ + q̈Δt (⊕ is Pinocchio's integration on the configuration manifold).
    """
    q_next = pin.integrate(model, q, v * dt + 0.5 * qdd * dt * dt)
    return q_next, v + qdd * dt
