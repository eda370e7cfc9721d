"""A fake mc_udp server for loopback tests, written from the wire format in issue 7 (not from mcret's
codec): Hello → one sensors message; Init → id reset to 0 and sensors every period; control messages are
parsed, recorded, and the fake robot's encoders follow them (a perfect position servo)."""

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
        body = [_u64(1), _str(self.robot), _u64(self._id), _vec(self.encoders), _vec(np.zeros(n)), _vec(np.zeros(n)),
                _u64(1), _str("RightFootForceSensor"), struct.pack("<6d", 0, 0, 300.0, 0, 0, 0)]
        body += [struct.pack("<3d", 0, 0, 0), struct.pack("<3d", 0, 0, 0), struct.pack("<3d", 0, 0, 9.81),
                 struct.pack("<3d", 0, 0, 0), struct.pack("<3d", *self.base_position), struct.pack("<3d", 0, 0, 0),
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
                self._id = 0
                self._initialized = True
                next_tick = time.perf_counter()
            elif data:
                try:
                    for msg in parse_control(data):
                        self.received.append(msg)
                        if msg.robot == self.robot and msg.encoders.size == self.encoders.size:
                            self.encoders = msg.encoders.copy()
                except (struct.error, ValueError, UnicodeDecodeError):
                    self.malformed += 1
            now = time.perf_counter()
            if self._initialized and self.streaming and now >= next_tick:
                self._send_sensors()
                self._id += 1
                next_tick += self.period
                if next_tick < now - self.period:  # fell far behind: do not burst
                    next_tick = now + self.period
