"""A fake mc_udp server for loopback tests, written from the wire format in issue 7 (not from mcret's
codec): Hello → one sensors message; Init → id reset to 0 and sensors every period; control messages are
parsed, recorded, and the fake robot's encoders follow them (a perfect position servo).

``dummy=True`` behaves as mc_udp's own dummy server was measured to (issue 18): Init restarts the ids at 1;
sensors go to whoever sent the last datagram, every ``period`` of sleep plus its own work; 4 force sensors
(rfsensor, lfsensor, rhsensor, lhsensor), a torque vector of 11 values beside the encoders, a floating-base
position, orientation, velocity and acceleration of zeros (no estimate); each control's id is checked against
the last sensors id sent (``id_mismatches``); a control naming an unknown robot in the first message aborts it."""

from __future__ import annotations

import socket
import struct
import threading
import time
from dataclasses import dataclass, field

import numpy as np

HELLO, INIT = b"\xff" * 4, b"\xff" * 8


def _u64(x: int) -> bytes:
    return struct.pack("<Q", x)


def _vec(values: np.ndarray) -> bytes:
    return _u64(len(values)) + struct.pack(f"<{len(values)}d", *values)


def _str(text: str) -> bytes:
    return _u64(len(text.encode())) + text.encode()


@dataclass
class ReceivedControl:
    """A control message as the fake parsed it."""

    time: float
    robot: str
    id: int
    encoders: np.ndarray
    velocities: np.ndarray


def parse_control(data: bytes) -> list[ReceivedControl]:
    """Control datagram → messages (raises struct.error / ValueError on a malformed one)."""
    at = 0

    def u64() -> int:
        nonlocal at
        (x,) = struct.unpack_from("<Q", data, at)
        at += 8
        return int(x)

    def vec() -> np.ndarray:
        nonlocal at
        n = u64()
        out = np.array(struct.unpack_from(f"<{n}d", data, at))
        at += 8 * n
        return out

    out = []
    for _ in range(u64()):
        n = u64()
        name = data[at:at + n].decode()
        at += n
        out.append(ReceivedControl(time.perf_counter(), name, u64(), vec(), vec()))
    if at != len(data):
        raise ValueError("trailing bytes")
    return out


@dataclass
class FakeMcUdpServer:
    """Run with ``start()``; ``stop()`` at the end. ``streaming = False`` silences it (watchdog tests)."""

    robot: str = "jvrc1"
    encoders: np.ndarray = field(default_factory=lambda: np.zeros(44))
    period: float = 0.005
    base_position: tuple[float, float, float] = (0.0, 0.0, 0.8275)
    received: list[ReceivedControl] = field(default_factory=list)
    sent: list[tuple[float, int]] = field(default_factory=list)  # (time, id) of every sensors message
    handshake: list[str] = field(default_factory=list)  # "hello" / "init" in arrival order
    streaming: bool = True
    malformed: int = 0
    dummy: bool = False
    id_mismatches: int = 0
    controls_checked: int = 0
    aborted: bool = False

    def __post_init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.sock.settimeout(self.period / 4)
        self._id = 0
        self._client: tuple[str, int] | None = None
        self._run = False
        self._initialized = False
        self._thread = threading.Thread(target=self._serve, daemon=True)

    def start(self) -> FakeMcUdpServer:
        self._run = True
        self._thread.start()
        return self

    def stop(self) -> None:
        self._run = False
        self._thread.join(timeout=2.0)
        self.sock.close()

    def sensors(self) -> bytes:
        n = len(self.encoders)
        torques = np.zeros(11 if self.dummy else n)
        if self.dummy:
            forces = [_str(name) + struct.pack("<6d", 0, 0, 150.0 if "f" in name[1:] else 0.0, 0, 0, 0)
                      for name in ("rfsensor", "lfsensor", "rhsensor", "lhsensor")]
            base = (0.0, 0.0, 0.0)
        else:
            forces = [_str("RightFootForceSensor") + struct.pack("<6d", 0, 0, 300.0, 0, 0, 0)]
            base = self.base_position
        body = [_u64(1), _str(self.robot), _u64(self._id), _vec(self.encoders), _vec(np.zeros(n)), _vec(torques),
                _u64(len(forces)), *forces]
        body += [struct.pack("<3d", 0, 0, 0), struct.pack("<3d", 0, 0, 0), struct.pack("<3d", 0, 0, 9.81),
                 struct.pack("<3d", 0, 0, 0), struct.pack("<3d", *base), struct.pack("<3d", 0, 0, 0),
                 struct.pack("<6d", *([0.0] * 6)), struct.pack("<6d", *([0.0] * 6))]
        return b"".join(body)

    def _send_sensors(self) -> None:
        assert self._client is not None
        self.sock.sendto(self.sensors(), self._client)
        self.sent.append((time.perf_counter(), self._id))

    def _serve(self) -> None:
        next_tick = time.perf_counter()
        while self._run:
            try:
                data, addr = self.sock.recvfrom(65536)
            except (TimeoutError, OSError):
                data = b""
            if data == HELLO:
                self._client = addr
                self.handshake.append("hello")
                self._send_sensors()
            elif data == INIT:
                self._client = addr
                self.handshake.append("init")
                self._id = 1 if self.dummy else 0
                self._initialized = True
                next_tick = time.perf_counter()
            elif data:
                if self.dummy:
                    self._client = addr  # it answers whoever sent the last datagram
                try:
                    for msg in parse_control(data):
                        if self.dummy and not self.received and msg.robot != self.robot:
                            self.aborted = True  # the dummy aborts on an unknown robot in the first control
                            self._run = False
                        self.received.append(msg)
                        if self.dummy:
                            self.controls_checked += 1
                            self.id_mismatches += msg.id != self._id - 1  # the last sensors id it sent
                        if msg.robot == self.robot and msg.encoders.size == self.encoders.size:
                            self.encoders = msg.encoders.copy()
                except (struct.error, ValueError, UnicodeDecodeError):
                    self.malformed += 1
            now = time.perf_counter()
            if self._initialized and self.streaming and now >= next_tick:
                self._send_sensors()
                self._id += 1
                if self.dummy:  # a sleep of one period after its own work: a little slower than 1/period
                    next_tick = time.perf_counter() + self.period
                else:
                    next_tick += self.period
                    if next_tick < now - self.period:  # fell far behind: do not burst
                        next_tick = now + self.period
