"""Per-tick kinematics and dynamics of a robot: one kinematics pass, then cached queries.

All Jacobians, velocities and drifts are in the LOCAL_WORLD_ALIGNED convention (origin at the frame,
axes of the world); the free-flyer velocity v[:6] is Pinocchio's (base frame).

The kinematics (placements, Jacobians, velocities, drifts, centre of mass) come from the compiled tree
kernel (:mod:`mcret.robots.tree`) when the model is made of joints it covers, else from Pinocchio; the
mass matrix and the nonlinear effects always come from Pinocchio, computed when first asked for, and
Pinocchio's ``data`` (for geometry placements) is brought up to date when it is read.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from mcret.robots.model import RobotModel
from mcret.robots.spatial import cross
from mcret.robots.tree import native_kinematics

_LWA = pin.LOCAL_WORLD_ALIGNED


class RobotState:
    """Kinematic and dynamic quantities of a RobotModel at (q, v).

    Call :meth:`update` once per control tick; every query afterwards is computed at most once.

    Args:
        robot: the robot model.
        compiled: use the compiled kinematics where the model allows it (False: Pinocchio only, the
            reference the compiled kernel is tested against).

    Attributes:
        q: configuration (nq,).
        v: velocity (nv,) [rad/s, m/s].
        kinematics: the compiled kinematics, or None.
    """

    def __init__(self, robot: RobotModel, compiled: bool = True) -> None:
        self.robot = robot
        self.model = robot.model
        self._data = robot.model.createData()
        self.kinematics = native_kinematics(robot.model) if compiled else None
        self.q = robot.half_sitting()
        self.v = np.zeros(robot.nv)
        self._cache: dict[tuple[str, int], object] = {}
        self._com: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._M: np.ndarray | None = None
        self._nle: np.ndarray | None = None
        self._data_fresh = False
        self._placements_fresh = False
        self._lower = np.tri(robot.nv, k=-1, dtype=bool)  # strictly lower triangle
        self.update(self.q, self.v)

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Run the kinematics pass at (q, v); dynamics and Pinocchio's data follow on demand."""
        self.q = np.asarray(q, dtype=float)
        self.v = np.asarray(v, dtype=float)
        self._cache.clear()
        self._com = None
        self._M = None
        self._nle = None
        if self.kinematics is not None:
            self.kinematics.update(self.q, self.v)
            self._data_fresh = self._placements_fresh = False
        else:
            pin.computeAllTerms(self.model, self._data, self.q, self.v)  # also fills data.a with q̈ = 0
            pin.updateFramePlacements(self.model, self._data)
            self._data_fresh = True

    def placement_data(self) -> pin.Data:
        """Pinocchio's data with at least the joint placements of q up to date (for geometry placements)."""
        if not (self._data_fresh or self._placements_fresh):
            pin.forwardKinematics(self.model, self._data, self.q)
            self._placements_fresh = True
        return self._data

    @property
    def data(self) -> pin.Data:
        """Pinocchio's data with the joint and frame placements, velocities and drifts (q̈ = 0) of (q, v)."""
        if not self._data_fresh:
            pin.forwardKinematics(self.model, self._data, self.q, self.v, np.zeros(self.model.nv))
            pin.updateFramePlacements(self.model, self._data)
            self._data_fresh = True
        return self._data

    # --------------------------------------------------------------------------------------- frames
    def frame_pose(self, fid: int) -> pin.SE3:
        """World pose of a frame."""
        if self.kinematics is None:
            return self._data.oMf[fid]
        key = ("X", fid)
        pose = self._cache.get(key)
        if pose is None:
            k = self.kinematics
            pose = self._cache[key] = pin.SE3(k.frame_rot[fid].reshape(3, 3), k.frame_pos[fid])
        return pose

    def frame_position(self, fid: int) -> np.ndarray:
        """World position of a frame origin [m]."""
        if self.kinematics is None:
            return self._data.oMf[fid].translation.copy()
        return self.kinematics.frame_pos[fid].copy()

    def frame_rotation(self, fid: int) -> np.ndarray:
        """World rotation (3, 3) of a frame."""
        if self.kinematics is None:
            return self._data.oMf[fid].rotation.copy()
        return self.kinematics.frame_rot[fid].reshape(3, 3).copy()

    def frame_jacobian(self, fid: int) -> np.ndarray:
        """(6, nv) frame Jacobian, linear rows first."""
        key = ("J", fid)
        if key not in self._cache:
            self._cache[key] = (pin.getFrameJacobian(self.model, self._data, fid, _LWA) if self.kinematics is None
                                else self.kinematics.frame_jacobian(fid))
        return self._cache[key]  # type: ignore[return-value]

    def frame_velocity(self, fid: int) -> np.ndarray:
        """(6,) frame velocity: linear velocity of the origin [m/s], angular velocity [rad/s]."""
        if self.kinematics is not None:
            return self.kinematics.frame_motion[fid, :6].copy()
        key = ("v", fid)
        if key not in self._cache:
            self._cache[key] = pin.getFrameVelocity(self.model, self._data, fid, _LWA).vector.copy()
        return self._cache[key]  # type: ignore[return-value]

    def frame_drift(self, fid: int) -> np.ndarray:
        """(6,) J̇ q̇ of the frame: classical linear and angular acceleration at q̈ = 0."""
        if self.kinematics is not None:
            return self.kinematics.frame_motion[fid, 6:].copy()
        key = ("a", fid)
        if key not in self._cache:
            self._cache[key] = pin.getFrameClassicalAcceleration(self.model, self._data, fid, _LWA).vector.copy()
        return self._cache[key]  # type: ignore[return-value]

    def joint_jacobian(self, jid: int) -> np.ndarray:
        """(6, nv) Jacobian of a joint frame (origin at the joint)."""
        key = ("Jj", jid)
        if key not in self._cache:
            self._cache[key] = (pin.getJointJacobian(self.model, self._data, jid, _LWA) if self.kinematics is None
                                else self.kinematics.joint_jacobian(jid))
        return self._cache[key]  # type: ignore[return-value]

    def joint_motion(self, jid: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """World-aligned (v, ω, a_classical, α) of a joint frame origin at q̈ = 0."""
        key = ("m", jid)
        if key not in self._cache and self.kinematics is not None:
            self._cache[key] = self.kinematics.joint_motion(jid)
        elif key not in self._cache:
            R = self._data.oMi[jid].rotation
            vel = self._data.v[jid]
            acc = self._data.a[jid]
            lin, ang = vel.linear, vel.angular
            a_cls = acc.linear + cross(ang, lin)
            self._cache[key] = np.concatenate([R @ lin, R @ ang, R @ a_cls, R @ acc.angular])
        m = self._cache[key]
        assert isinstance(m, np.ndarray)
        return m[0:3], m[3:6], m[6:9], m[9:12]

    # ------------------------------------------------------------------------------------------ CoM
    def com_terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(CoM [m], its velocity [m/s], its drift [m/s²], its (3, nv) Jacobian), computed once per tick."""
        if self._com is None and self.kinematics is not None:
            c, vc, ac = self.kinematics.com_terms()
            self._com = (c, vc, ac, self.kinematics.com_jacobian)
        elif self._com is None:
            # from the kinematics computeAllTerms left in data (data.a is the acceleration at q̈ = 0)
            pin.centerOfMass(self.model, self._data, pin.KinematicLevel.ACCELERATION, False)
            self._com = (self._data.com[0].copy(), self._data.vcom[0].copy(), self._data.acom[0].copy(),
                         self._data.Jcom)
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
    def _compiled_dynamics(self) -> None:
        """M and N of this tick from the compiled recursions (once)."""
        assert self.kinematics is not None
        M, N = np.empty((self.robot.nv, self.robot.nv)), np.empty(self.robot.nv)
        self.kinematics.dynamics(M, N)
        self._M, self._nle = M, N

    @property
    def mass_matrix(self) -> np.ndarray:
        """(nv, nv) joint-space inertia matrix M(q), symmetric."""
        if self._M is None:
            if self.kinematics is not None:
                self._compiled_dynamics()
            else:
                M = self._data.M  # computeAllTerms fills the upper triangle
                np.copyto(M, M.T, where=self._lower)
                self._M = M
        assert self._M is not None
        return self._M

    @property
    def nonlinear_effects(self) -> np.ndarray:
        """(nv,) N(q, v) = Coriolis, centrifugal and gravity terms [N, N·m]."""
        if self._nle is None:
            if self.kinematics is not None:
                self._compiled_dynamics()
            else:
                self._nle = self._data.nle
        assert self._nle is not None
        return self._nle


def integrate(model: pin.Model, q: np.ndarray, v: np.ndarray, qdd: np.ndarray,
              dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One step of the integrator the joint-limit constraint (6) assumes.

    q⁺ = q ⊕ (q̇Δt + ½q̈Δt²), q̇⁺ = q̇ + q̈Δt (⊕ is Pinocchio's integration on the configuration manifold).
    """
    q_next = pin.integrate(model, q, v * dt + 0.5 * qdd * dt * dt)
    return q_next, v + qdd * dt
