"""The backend protocol: what the control loop needs from a simulator or a robot.

Units: SI (m, rad, s, N, N·m). Joint vectors are in the robot model's (Pinocchio) order; the
floating-base velocity is Pinocchio's (linear and angular velocity of the base frame, in the base
frame). Timing: :meth:`Backend.write` advances the backend by one control period.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from mcret.environment.scene import Scene
from mcret.robots.model import RobotModel


@dataclass
class ContactReading:
    """A contact between a robot link and an environment body, as the backend sees it.

    Attributes:
        link: robot link name.
        body: environment body name.
        normal_force: normal force [N].
        position: contact point (world) [m].
    """

    link: str
    body: str
    normal_force: float
    position: np.ndarray


@dataclass
class BackendState:
    """What the backend measures: time [s], configuration q (nq,), velocity v (nv,), contacts.

    ``base_measured`` is False when the backend has no estimate of the floating base (a position-controlled
    robot whose server reports zeros): q[:7] and v[:6] then mean nothing, and the runner uses the controller's
    own base state in their place.
    """

    time: float
    q: np.ndarray
    v: np.ndarray
    contacts: list[ContactReading] = field(default_factory=list)
    base_measured: bool = True


@dataclass
class Command:
    """What the controller sends every control period.

    Attributes:
        qdd: joint-space acceleration from the QP (nv,).
        tau: actuated torques (na,) [N·m], in dynamic mode.
        q: configuration integrated from the QP over one period (nq,), for position-controlled robots.
        v: velocity integrated from the QP over one period (nv,).
    """

    qdd: np.ndarray
    tau: np.ndarray | None
    q: np.ndarray
    v: np.ndarray


@runtime_checkable
class Backend(Protocol):
    """A simulator or a robot the controller drives.

    Attributes:
        name: backend name.
        closed_loop: True if the controller runs on the measured state (torque control); False for
            position-controlled robots, where the controller runs on its own integrated state and the
            measurements are only monitored (falls, contacts).
    """

    name: str
    closed_loop: bool

    def connect(self, robot: RobotModel, scene: Scene, q0: np.ndarray, dt: float) -> None:
        """Open the backend with the robot at q0 on its lifter; dt is the control period [s]."""

    def read(self) -> BackendState:
        """Measure the current state."""
        ...

    def write(self, command: Command) -> None:
        """Apply a command and advance one control period."""

    def hold(self, q: np.ndarray, v: np.ndarray) -> None:
        """While on the lifter: move the robot to (q, v) (a simulator teleports; hardware may follow)."""

    def lower(self, q: np.ndarray) -> None:
        """Put the robot at rest at q on the ground and release the lifter."""

    def close(self) -> None:
        """Release every resource."""
