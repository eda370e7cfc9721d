"""mc_udp client backend: drive a robot whose control server speaks mc_udp (the HRP robots' bridge to
mc_rtc), position-controlled, through the safety layer.

Scenario: ``backend: {type: plugin, name: mcudp, options: {host: 192.168.0.10, port: 4444, robot: jvrc1}}``
or ``mcret run S --backend mcudp``.

Per control tick: wait for the server's next sensors message (the server paces the loop), then answer
it with one control message carrying the same id, the integrated QP state (q, q̇) in the robot
module's reference joint order (locked joints at their locked values), filtered by
:class:`~mcret.backends.safety.CommandSafety`. The controller runs on its own integrated state
(``closed_loop = False``); encoders and the floating-base estimate are read back for monitoring.

Before anything is commanded, the first sensors message (the answer to Hello) is checked against the
robot module: robot name and encoder count must match, or the connection is refused with a message
naming both. No sensors for ``watchdog`` periods stops commanding and fails the run.
"""

from __future__ import annotations

import socket
import time

import numpy as np
import pinocchio as pin

from mcret.backends.base import BackendState, Command
from mcret.backends.mcudp_protocol import (
    HELLO,
    INIT,
    ProtocolError,
    RobotControl,
    RobotSensors,
    decode_sensors,
    encode_control,
)
from mcret.backends.safety import CommandSafety
from mcret.environment.scene import Scene
from mcret.errors import InputError, RunFailed
from mcret.robots.model import RobotModel


def hardware_joints(robot: RobotModel) -> list[str]:
    """Every movable joint in the robot module's reference order (locked ones included)."""
    if robot.module.reference_joint_order == "urdf":
        return list(robot.urdf_order)
    return list(robot.module.reference_joint_order)


class McUdpBackend:
    """A position-controlled robot behind an mc_udp server.

    Args:
        host: server address.
        port: server port (mc_udp's default 4444).
        robot: the robot's name in the server's messages (default: the robot module's name).
        timeout: how long to wait for the answer to Hello [s].
        watchdog: control periods without sensors after which commanding stops.
        soft_start: blend time from the measured encoders to the first commands [s].
        velocities: also send encoder velocities (the server may ignore them).
    """

    name = "mcudp"
    closed_loop = False

    def __init__(self, host: str = "127.0.0.1", port: int = 4444, robot: str | None = None, timeout: float = 2.0,
                 watchdog: int = 20, soft_start: float = 2.0, velocities: bool = True) -> None:
        if not 0 < int(port) < 65536:
            raise InputError(f"mcudp backend: port must be 1–65535, got {port}")
        if watchdog < 1:
            raise InputError(f"mcudp backend: watchdog must be at least 1 period, got {watchdog}")
        self.address = (str(host), int(port))
        self.robot_name = robot
        self.timeout = float(timeout)
        self.watchdog = int(watchdog)
        self.soft_start = float(soft_start)
        self.velocities = bool(velocities)
        self.sock: socket.socket | None = None
        self.last: RobotSensors | None = None
        self.received = 0
        self.sent = 0
        self.ignored = 0  # datagrams that were not a valid sensors message for our robot
        self.answered_newer = 0  # controls that answered a message newer than the tick's read
        self.no_base_estimate = 0  # sensors messages without a floating-base estimate
        self._answered = True  # no sensors message is waiting for its control

    # ------------------------------------------------------------------------------ connection
    def connect(self, robot: RobotModel, scene: Scene, q0: np.ndarray, dt: float) -> None:
        """Hello → check the robot → Init; the robot is commanded from its measured encoders on."""
        self.robot, self.dt = robot, dt
        self.name_on_wire = self.robot_name or robot.name
        self.joints = hardware_joints(robot)
        full = robot.full_model
        idx_q = [full.idx_qs[full.getJointId(n)] for n in self.joints]
        idx_v = [full.idx_vs[full.getJointId(n)] for n in self.joints]
        self._model_index = [robot.joint_names.index(n) if n in robot.joint_names else -1 for n in self.joints]
        self._locked = np.array([robot.locked_joints.get(n, 0.0) for n in self.joints])
        self.safety = CommandSafety(self.joints, full.lowerPositionLimit[idx_q].copy(),
                                    full.upperPositionLimit[idx_q].copy(), full.velocityLimit[idx_v].copy(), dt,
                                    self.soft_start)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect(self.address)
        self.sock.send(HELLO)
        first = self._receive(self.timeout, f"no answer to Hello from {self.address[0]}:{self.address[1]} within "
                                            f"{self.timeout} s")
        self._check(first)
        self.last = first[self.name_on_wire]
        self.safety.begin(self.last.encoders)
        self.sock.send(INIT)
        self.t0 = time.perf_counter()

    def _check(self, sensors: dict[str, RobotSensors]) -> None:
        if self.name_on_wire not in sensors:
            raise InputError(f"mcudp: the server at {self.address[0]}:{self.address[1]} drives robot(s) "
                             f"{', '.join(sensors) or '(none)'}, not {self.name_on_wire!r}; refusing to command it")
        n = sensors[self.name_on_wire].encoders.size
        if n != len(self.joints):
            raise InputError(f"mcudp: robot {self.name_on_wire!r} reports {n} encoders but the robot module "
                             f"{self.robot.name} has {len(self.joints)} joints in its reference order; refusing "
                             "to command it")

    def _receive(self, wait: float, silence: str) -> dict[str, RobotSensors]:
        """The newest valid sensors message within ``wait`` seconds (older queued ones are skipped)."""
        assert self.sock is not None
        newest: dict[str, RobotSensors] | None = None
        deadline = time.perf_counter() + wait
        self.sock.settimeout(wait)
        while True:
            try:
                data = self.sock.recv(65536)
            except (TimeoutError, BlockingIOError):
                data = None
            except ConnectionRefusedError:
                raise RunFailed(f"mcudp: {self.address[0]}:{self.address[1]} refused the connection") from None
            if data is not None:
                try:
                    newest = decode_sensors(data)
                    self.received += 1
                except ProtocolError:
                    self.ignored += 1
                self.sock.settimeout(0.0)  # drain whatever else is queued, then answer the newest
                continue
            if newest is not None:
                return newest
            remaining = deadline - time.perf_counter()
            if remaining <= 0:
                raise RunFailed(f"mcudp: {silence}; stopped commanding")
            self.sock.settimeout(remaining)

    def _next(self) -> RobotSensors:
        msg = self._receive(self.watchdog * self.dt, f"no sensors for {self.watchdog} control periods "
                                                     f"({self.watchdog * self.dt * 1000:.0f} ms) — watchdog")
        if self.name_on_wire not in msg:
            self.ignored += 1
            return self._next()
        self.last = msg[self.name_on_wire]
        self._answered = False
        return self.last

    # ------------------------------------------------------------------------------------ ticks
    def read(self) -> BackendState:
        """Wait for the next sensors message; encoders → q (model order), floating-base estimate."""
        s = self._next()
        return self._state(s)

    def _state(self, s: RobotSensors) -> BackendState:
        robot = self.robot
        q = robot.half_sitting()
        v = np.zeros(robot.nv)
        q[:3] = s.floating_base_position
        R = pin.rpy.rpyToMatrix(np.asarray(s.floating_base_rpy, dtype=float))
        q[3:7] = pin.Quaternion(R).coeffs()
        v[:3] = R.T @ s.floating_base_velocity[:3]  # Pinocchio's free-flyer velocity is in the base frame
        v[3:6] = R.T @ s.floating_base_velocity[3:]
        for k, i in enumerate(self._model_index):
            if i >= 0:
                q[7 + i] = s.encoders[k]
                if s.encoder_velocities.size == len(self.joints):
                    v[6 + i] = s.encoder_velocities[k]
        # a server without a floating-base estimate (mc_udp's dummy) reports exact zeros: not a base on the floor
        estimate = np.concatenate([np.ravel(s.floating_base_position), np.ravel(s.floating_base_rpy),
                                   np.ravel(s.floating_base_velocity)])
        measured = bool(np.any(estimate != 0.0))
        if not measured:
            self.no_base_estimate += 1
        return BackendState(time.perf_counter() - self.t0, q, v, base_measured=measured)

    def _drain(self) -> None:
        """Take the newest sensors message queued since the last read, without waiting: the server checks that a
        control answers the last sensors id it sent, and the QP may have taken a period."""
        assert self.sock is not None
        self.sock.settimeout(0.0)
        while True:
            try:
                data = self.sock.recv(65536)
            except (BlockingIOError, TimeoutError):
                return
            except ConnectionRefusedError:
                raise RunFailed(f"mcudp: {self.address[0]}:{self.address[1]} refused the connection") from None
            try:
                msg = decode_sensors(data)
            except ProtocolError:
                self.ignored += 1
                continue
            self.received += 1
            if self.name_on_wire in msg:
                if self.last is None or msg[self.name_on_wire].id != self.last.id:
                    self.answered_newer += 1
                self.last = msg[self.name_on_wire]

    def _send(self, q: np.ndarray, v: np.ndarray) -> None:
        """Answer the newest sensors message (waiting for one if the last was answered already)."""
        if self._answered:
            self._next()
        else:
            self._drain()
        assert self.sock is not None and self.last is not None
        desired = self._locked.copy()
        rate = np.zeros(len(self.joints))
        for k, i in enumerate(self._model_index):
            if i >= 0:
                desired[k] = q[7 + i]
                rate[k] = v[6 + i]
        cmd_q, cmd_v = self.safety.filter(desired, rate)
        control = RobotControl(self.last.id, cmd_q, cmd_v if self.velocities else np.zeros(0))
        self.sock.send(encode_control({self.name_on_wire: control}))
        self.sent += 1
        self._answered = True

    def write(self, command: Command) -> None:
        """Answer the last sensors message with the integrated state (q, v)."""
        self._send(command.q, command.v)

    def hold(self, q: np.ndarray, v: np.ndarray) -> None:
        """On the lifter: answer the next sensors message with (q, v)."""
        self._send(q, v)

    def lower(self, q: np.ndarray) -> None:
        """Hardware cannot be teleported: command q at rest (the operator lowers the lifter)."""
        self._send(q, np.zeros(self.robot.nv))

    def close(self) -> None:
        """Close the socket."""
        if self.sock is not None:
            self.sock.close()
            self.sock = None

    def stats(self) -> dict[str, object]:
        """Messages and safety-layer figures for the run summary."""
        return {"sensors_received": self.received, "controls_sent": self.sent, "datagrams_ignored": self.ignored,
                "answered_a_newer_message": self.answered_newer, "ticks_without_base_estimate": self.no_base_estimate,
                **self.safety.stats.as_dict()} if hasattr(self, "safety") else {}
