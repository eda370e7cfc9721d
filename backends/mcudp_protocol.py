"""The mc_udp wire format (mc_rtc's UDP bridge to robot control servers), little-endian.

Scalars: ``u64`` (8-byte unsigned), ``f64`` (8-byte double). A vector is a u64 count then that many f64;
a string is a u64 length then its bytes.

- client → server: Hello = 4 × 0xFF (the server answers with one sensors message); Init = 8 × 0xFF
  (the server resets its message id to 0 and streams sensors every control period).
- server → client, sensors: u64 number of robots, then per robot a string name and RobotSensors
  (u64 id; vectors encoders, encoder velocities, torques; u64 number of force sensors, each a string
  name and 6 f64 (force, couple); orientation RPY 3 f64; angular velocity 3; linear acceleration 3;
  position 3; floating-base position 3; floating-base RPY 3; floating-base velocity 6; floating-base
  acceleration 6).
- client → server, control: u64 number of robots, then per robot a string name and RobotControl
  (u64 id, echoing the sensors message it answers; vector encoders (desired joint positions); vector
  encoder velocities, possibly empty).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np

HELLO = b"\xff" * 4
INIT = b"\xff" * 8

_U64 = struct.Struct("<Q")


class ProtocolError(ValueError):
    """A datagram that does not follow the format."""


@dataclass
class RobotSensors:
    """One robot's sensors message."""

    id: int
    encoders: np.ndarray
    encoder_velocities: np.ndarray = field(default_factory=lambda: np.zeros(0))
    torques: np.ndarray = field(default_factory=lambda: np.zeros(0))
    force_sensors: dict[str, np.ndarray] = field(default_factory=dict)
    orientation: np.ndarray = field(default_factory=lambda: np.zeros(3))  # RPY [rad]
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    linear_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    floating_base_position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    floating_base_rpy: np.ndarray = field(default_factory=lambda: np.zeros(3))
    floating_base_velocity: np.ndarray = field(default_factory=lambda: np.zeros(6))
    floating_base_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(6))


@dataclass
class RobotControl:
    """One robot's control message."""

    id: int
    encoders: np.ndarray
    encoder_velocities: np.ndarray = field(default_factory=lambda: np.zeros(0))


class _Reader:
    def __init__(self, data: bytes) -> None:
        self.data = data
        self.at = 0

    def take(self, n: int, what: str) -> bytes:
        if self.at + n > len(self.data):
            raise ProtocolError(f"datagram of {len(self.data)} bytes ends inside {what} (byte {self.at})")
        out = self.data[self.at:self.at + n]
        self.at += n
        return out

    def u64(self, what: str) -> int:
        return int(_U64.unpack(self.take(8, what))[0])

    def f64s(self, n: int, what: str) -> np.ndarray:
        return np.frombuffer(self.take(8 * n, what), dtype="<f8").astype(float)

    def vector(self, what: str) -> np.ndarray:
        n = self.u64(f"{what} count")
        if n > (len(self.data) - self.at) // 8:
            raise ProtocolError(f"{what}: count {n} exceeds the datagram")
        return self.f64s(n, what)

    def string(self, what: str) -> str:
        n = self.u64(f"{what} length")
        if n > len(self.data) - self.at:
            raise ProtocolError(f"{what}: length {n} exceeds the datagram")
        try:
            return self.take(n, what).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ProtocolError(f"{what}: not UTF-8 ({exc})") from None

    def done(self) -> None:
        if self.at != len(self.data):
            raise ProtocolError(f"{len(self.data) - self.at} bytes left after the message")


def _u64(value: int) -> bytes:
    return _U64.pack(value)


def _vector(values: np.ndarray) -> bytes:
    a = np.asarray(values, dtype="<f8").reshape(-1)
    return _u64(a.size) + a.tobytes()


def _string(text: str) -> bytes:
    raw = text.encode("utf-8")
    return _u64(len(raw)) + raw


def encode_sensors(robots: dict[str, RobotSensors]) -> bytes:
    """A sensors datagram."""
    out = [_u64(len(robots))]
    for name, s in robots.items():
        out += [_string(name), _u64(s.id), _vector(s.encoders), _vector(s.encoder_velocities), _vector(s.torques),
                _u64(len(s.force_sensors))]
        for fname, wrench in s.force_sensors.items():
            out += [_string(fname), np.asarray(wrench, dtype="<f8").reshape(6).tobytes()]
        for block in (s.orientation, s.angular_velocity, s.linear_acceleration, s.position,
                      s.floating_base_position, s.floating_base_rpy):
            out.append(np.asarray(block, dtype="<f8").reshape(3).tobytes())
        out += [np.asarray(s.floating_base_velocity, dtype="<f8").reshape(6).tobytes(),
                np.asarray(s.floating_base_acceleration, dtype="<f8").reshape(6).tobytes()]
    return b"".join(out)


def decode_sensors(data: bytes) -> dict[str, RobotSensors]:
    """Parse a sensors datagram.

    Raises:
        ProtocolError: truncated, oversized counts, or trailing bytes.
    """
    r = _Reader(data)
    robots: dict[str, RobotSensors] = {}
    for i in range(r.u64("number of robots")):
        name = r.string(f"robot {i} name")
        s = RobotSensors(id=r.u64(f"{name}: id"), encoders=r.vector(f"{name}: encoders"))
        s.encoder_velocities = r.vector(f"{name}: encoder velocities")
        s.torques = r.vector(f"{name}: torques")
        for k in range(r.u64(f"{name}: number of force sensors")):
            fname = r.string(f"{name}: force sensor {k} name")
            s.force_sensors[fname] = r.f64s(6, f"{name}: force sensor {fname}")
        s.orientation = r.f64s(3, f"{name}: orientation")
        s.angular_velocity = r.f64s(3, f"{name}: angular velocity")
        s.linear_acceleration = r.f64s(3, f"{name}: linear acceleration")
        s.position = r.f64s(3, f"{name}: position")
        s.floating_base_position = r.f64s(3, f"{name}: floating-base position")
        s.floating_base_rpy = r.f64s(3, f"{name}: floating-base RPY")
        s.floating_base_velocity = r.f64s(6, f"{name}: floating-base velocity")
        s.floating_base_acceleration = r.f64s(6, f"{name}: floating-base acceleration")
        robots[name] = s
    r.done()
    return robots


def encode_control(robots: dict[str, RobotControl]) -> bytes:
    """A control datagram."""
    out = [_u64(len(robots))]
    for name, c in robots.items():
        out += [_string(name), _u64(c.id), _vector(c.encoders), _vector(c.encoder_velocities)]
    return b"".join(out)


def decode_control(data: bytes) -> dict[str, RobotControl]:
    """Parse a control datagram (what a server does; used by tools and tests)."""
    r = _Reader(data)
    robots: dict[str, RobotControl] = {}
    for i in range(r.u64("number of robots")):
        name = r.string(f"robot {i} name")
        robots[name] = RobotControl(r.u64(f"{name}: id"), r.vector(f"{name}: encoders"),
                                    r.vector(f"{name}: encoder velocities"))
    r.done()
    return robots
