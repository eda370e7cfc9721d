"""The PyBullet backend: 1 kHz rigid-body dynamics with the scenario's environment.

Control modes:

- ``torque`` (default): the QP's actuated torques u are applied at every physics substep (PyBullet
  applies a torque for one step only), the default velocity motors switched off; an optional PD on the
  integrated QP state is added (``kp``, ``kd``).
- ``position``: PyBullet's joint servos track the integrated QP state (q, q̇) with the torque limits as
  maximum forces.

Locked joints (fingers) are held by position servos at their locked values. PyBullet reports the base at
its inertial frame with world-frame velocities; they are converted to Pinocchio's base frame here.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pinocchio as pin

from mcret.backends.base import BackendState, Command, ContactReading
from mcret.backends.urdf import simulator_urdf
from mcret.environment.scene import Scene
from mcret.errors import InputError
from mcret.robots.model import RobotModel


@contextmanager
def _quiet_c_output() -> Iterator[None]:
    """PyBullet prints from C to file descriptors 1 and 2 (its build banner, URDF warnings): send both
    to /dev/null meanwhile."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(devnull)
        for fd in saved:
            os.close(fd)


LOWER_SETTLE = 0.05  # [s] of servoed settling when the robot is put down


class PybulletBackend:
    """PyBullet simulation of the robot in its scene.

    Args:
        physics_dt: physics step [s].
        control: ``torque`` or ``position``.
        kp, kd: PD gains added in torque mode [N·m/rad, N·m·s/rad].
        gui: open the GUI instead of running headless (DIRECT).
    """

    name = "pybullet"

    def __init__(self, physics_dt: float = 0.001, control: str = "torque", kp: float = 0.0, kd: float = 0.0,
                 gui: bool = False) -> None:
        with _quiet_c_output():  # its import prints a build banner from C
            import pybullet

        if control not in ("torque", "position"):
            raise InputError(f"pybullet control must be 'torque' or 'position', got {control!r}")
        if gui and sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                              or os.environ.get("WAYLAND_DISPLAY")):
            # PyBullet's GUI would end the process from C (no X server), before anything is written
            raise InputError("--gui needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set: run without "
                             "--gui (headless), or under a virtual display (xvfb-run mcret run ... --gui)")
        self.p = pybullet
        self.physics_dt, self.control, self.kp, self.kd, self.gui = physics_dt, control, kp, kd, gui
        # torque control closes the loop on the measured state; joint servos follow the QP's own
        # integrated state, which the controller then keeps as its state (measurements only monitor)
        self.closed_loop = control == "torque"
        self.client = -1
        self.time = 0.0

    # ---------------------------------------------------------------------------------- set-up
    def connect(self, robot: RobotModel, scene: Scene, q0: np.ndarray, dt: float) -> None:
        """Start the simulator, load the robot (mass-fixed URDF) and the scene."""
        p = self.p
        self.robot, self.dt = robot, dt
        self.step_time = 0.0  # wall time of the last write's physics steps [s]
        self.substeps = round(dt / self.physics_dt)
        with _quiet_c_output():
            self.client = p.connect(p.GUI if self.gui else p.DIRECT)
        cid = self.client
        p.setGravity(0, 0, -9.81, physicsClientId=cid)
        p.setTimeStep(self.physics_dt, physicsClientId=cid)
        self._urdf = simulator_urdf(robot)
        with _quiet_c_output():
            self.body = p.loadURDF(str(self._urdf), basePosition=list(q0[:3]), baseOrientation=list(q0[3:7]),
                                   flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        n = p.getNumJoints(self.body, physicsClientId=cid)
        joint_index, self.link_names = {}, {-1: p.getBodyInfo(self.body, physicsClientId=cid)[0].decode()}
        for i in range(n):
            info = p.getJointInfo(self.body, i, physicsClientId=cid)
            self.link_names[i] = info[12].decode()
            if info[2] == p.JOINT_REVOLUTE:
                joint_index[info[1].decode()] = i
        missing = [j for j in robot.joint_names if j not in joint_index]
        if missing:
            raise InputError(f"the simulator model lacks joints {missing}")
        self.idx = [joint_index[j] for j in robot.joint_names]  # Pinocchio order → PyBullet index
        self.locked = {joint_index[j]: v for j, v in robot.locked_joints.items()}
        all_idx = list(joint_index.values())
        p.setJointMotorControlArray(self.body, all_idx, p.VELOCITY_CONTROL, forces=[0.0] * len(all_idx),
                                    physicsClientId=cid)
        if self.locked:
            p.setJointMotorControlArray(self.body, list(self.locked), p.POSITION_CONTROL,
                                        targetPositions=list(self.locked.values()), forces=[20.0] * len(self.locked),
                                        physicsClientId=cid)
        for link in range(-1, n):
            p.changeDynamics(self.body, link, lateralFriction=1.0, physicsClientId=cid)
        info = p.getDynamicsInfo(self.body, -1, physicsClientId=cid)
        self._inertial = pin.XYZQUATToSE3(np.array([*info[3], *info[4]]))  # base inertial frame in link frame
        self.scene_bodies: dict[int, str] = {}
        for plane in scene.planes:
            shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
            uid = p.createMultiBody(0, shape, basePosition=[0, 0, plane.height], physicsClientId=cid)
            p.changeDynamics(uid, -1, lateralFriction=plane.friction, physicsClientId=cid)
            self.scene_bodies[uid] = plane.name
        for box in scene.boxes:
            half = list(box.size / 2)
            shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
            visual = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.6, 0.45, 0.3, 1],
                                         physicsClientId=cid)
            quat = pin.Quaternion(box.pose.rotation).coeffs()
            uid = p.createMultiBody(0, shape, visual, basePosition=list(box.pose.translation),
                                    baseOrientation=list(quat), physicsClientId=cid)
            p.changeDynamics(uid, -1, lateralFriction=box.friction, physicsClientId=cid)
            self.scene_bodies[uid] = box.name
        self.hold(q0, np.zeros(robot.nv))
        self.time = 0.0

    # ------------------------------------------------------------------------------- state I/O
    def read(self) -> BackendState:
        """Base pose/velocity converted to Pinocchio's convention; joints in model order; contacts."""
        p, cid = self.p, self.client
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=cid)
        lin, ang = p.getBaseVelocity(self.body, physicsClientId=cid)
        M_com = pin.XYZQUATToSE3(np.array([*pos, *orn]))
        M_link = M_com * self._inertial.inverse()
        R = M_link.rotation
        w = np.asarray(ang)
        v_origin = np.asarray(lin) - np.cross(w, M_com.translation - M_link.translation)
        q = np.empty(self.robot.nq)
        q[:7] = pin.SE3ToXYZQUAT(M_link)
        v = np.empty(self.robot.nv)
        v[:3] = R.T @ v_origin
        v[3:6] = R.T @ w
        states = p.getJointStates(self.body, self.idx, physicsClientId=cid)
        q[7:] = [s[0] for s in states]
        v[6:] = [s[1] for s in states]
        return BackendState(self.time, q, v, self.contacts())

    def contacts(self) -> list[ContactReading]:
        """Every robot ↔ environment contact point that touches (distance ≤ 0 or a force), with its force.

        PyBullet also reports points within its contact margin that do not touch yet: those are skipped.
        """
        out = []
        for c in self.p.getContactPoints(bodyA=self.body, physicsClientId=self.client):
            other = self.scene_bodies.get(c[2])
            if other is None or (c[8] > 0.0 and c[9] <= 0.0):
                continue
            out.append(ContactReading(self.link_names.get(c[3], str(c[3])), other, float(c[9]),
                                      np.asarray(c[5])))
        return out

    def write(self, command: Command) -> None:
        """Apply the command over the control period (``substeps`` physics steps); ``step_time`` is the wall
        time [s] spent in the physics steps themselves (``stepSimulation``)."""
        p, cid = self.p, self.client
        self.step_time = 0.0
        if self.control == "position":
            p.setJointMotorControlArray(self.body, self.idx, p.POSITION_CONTROL, targetPositions=list(command.q[7:]),
                                        targetVelocities=list(command.v[6:]), forces=list(self.robot.tau_max),
                                        physicsClientId=cid)
            for _ in range(self.substeps):
                t0 = time.perf_counter()
                p.stepSimulation(physicsClientId=cid)
                self.step_time += time.perf_counter() - t0
        else:
            if command.tau is None:
                raise ValueError("torque control needs the QP's torques (dynamic mode)")
            tau_max = self.robot.tau_max
            for _ in range(self.substeps):
                tau = command.tau
                if self.kp or self.kd:
                    states = p.getJointStates(self.body, self.idx, physicsClientId=cid)
                    q = np.array([s[0] for s in states])
                    v = np.array([s[1] for s in states])
                    tau = tau + self.kp * (command.q[7:] - q) + self.kd * (command.v[6:] - v)
                p.setJointMotorControlArray(self.body, self.idx, p.TORQUE_CONTROL,
                                            forces=list(np.clip(tau, -tau_max, tau_max)), physicsClientId=cid)
                t0 = time.perf_counter()
                p.stepSimulation(physicsClientId=cid)
                self.step_time += time.perf_counter() - t0
        self.time += self.dt

    def hold(self, q: np.ndarray, v: np.ndarray) -> None:
        """Lifter: teleport the robot to (q, v) without simulating."""
        p, cid = self.p, self.client
        M_link = pin.XYZQUATToSE3(q[:7])
        M_com = M_link * self._inertial
        w = M_link.rotation @ v[3:6]
        v_com = M_link.rotation @ v[:3] + np.cross(w, M_com.translation - M_link.translation)
        p.resetBasePositionAndOrientation(self.body, list(M_com.translation),
                                          list(pin.SE3ToXYZQUAT(M_com)[3:]), physicsClientId=cid)
        p.resetBaseVelocity(self.body, list(v_com), list(w), physicsClientId=cid)
        for i, pb in enumerate(self.idx):
            p.resetJointState(self.body, pb, float(q[7 + i]), float(v[6 + i]), physicsClientId=cid)
        for pb, value in self.locked.items():
            p.resetJointState(self.body, pb, value, 0.0, physicsClientId=cid)
        self.time += self.dt

    def lower(self, q: np.ndarray) -> None:
        """Put the robot at rest at q (feet just above the ground) and let it settle onto its feet with the
        joints servoed at q for ``LOWER_SETTLE`` seconds, as a lifter lowers a robot whose joints hold their
        posture: the controller's first torques then act on feet that touch the ground (dropped from even
        half a millimetre, a foot is in the air for two control periods, and torques meant for a foot on
        the ground spin it up to several rad/s)."""
        p, cid = self.p, self.client
        self.hold(q, np.zeros(self.robot.nv))
        self.time -= self.dt
        p.setJointMotorControlArray(self.body, self.idx, p.POSITION_CONTROL, targetPositions=list(q[7:]),
                                    targetVelocities=[0.0] * len(self.idx), forces=list(self.robot.tau_max),
                                    physicsClientId=cid)
        for _ in range(max(1, round(LOWER_SETTLE / self.physics_dt))):
            p.stepSimulation(physicsClientId=cid)
        if self.control == "torque":  # hand the joints back to the controller's torques
            p.setJointMotorControlArray(self.body, self.idx, p.VELOCITY_CONTROL, forces=[0.0] * len(self.idx),
                                        physicsClientId=cid)

    def close(self) -> None:
        """Disconnect from the simulator and remove the temporary URDF."""
        if self.client >= 0:
            self.p.disconnect(physicsClientId=self.client)
            self.client = -1
        urdf = getattr(self, "_urdf", None)
        if isinstance(urdf, Path) and urdf.exists():
            urdf.unlink()
            urdf.parent.rmdir()
