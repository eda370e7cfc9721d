"""The Xsens MVN network streamer protocol (UDP, big-endian), message type 02: pose as position + quaternion.

Header, 24 bytes: ID string ``MXTP`` + 2-character message type; sample counter (u32); datagram counter
(u8, high bit set on the last datagram of a sample); number of items in this datagram (u8); time code
(u32, ms); character ID (u8); number of body segments (u8); number of props (u8); number of finger
segments (u8); reserved (2 bytes); payload size (u16). Type 02 payload: per item 32 bytes — segment ID
(i32, MVN's 1-based segment order), position x, y, z (3 × f32, metres, Z up), orientation quaternion
w, x, y, z (4 × f32).

A sample may be split over several datagrams (the items of each are concatenated in datagram-counter
order); the receiver (:class:`MvnReceiver`) assembles them, keeps the newest complete sample per
character, drops duplicates and late (reordered) samples by their sample counter, and counts what it
ignores: unknown message types, malformed datagrams (short, wrong magic, wrong payload size,
non-finite values).
"""

from __future__ import annotations

import math
import socket
import struct
import threading
import time
from dataclasses import dataclass, field
from urllib.parse import urlparse

import numpy as np

from mcret.errors import InputError

MAGIC = b"MXTP"
HEADER = struct.Struct(">4s2sIBBIBBBB2sH")
ITEM = struct.Struct(">i3f4f")
POSE = b"02"
LAST = 0x80

# MVN's segment order (segment IDs 1..23)
MVN_SEGMENTS = ("Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head", "RightShoulder", "RightUpperArm",
                "RightForeArm", "RightHand", "LeftShoulder", "LeftUpperArm", "LeftForeArm", "LeftHand",
                "RightUpperLeg", "RightLowerLeg", "RightFoot", "RightToe", "LeftUpperLeg", "LeftLowerLeg",
                "LeftFoot", "LeftToe")


class DatagramError(ValueError):
    """A datagram that is not a valid MVN message."""


@dataclass
class Datagram:
    """One parsed datagram."""

    message_type: bytes
    sample: int
    index: int  # datagram counter without the last-datagram bit
    last: bool
    time_code: int  # [ms]
    character: int
    body_segments: int
    items: np.ndarray  # (k, 8): segment id, x, y, z, qw, qx, qy, qz


def parse_url(url: str) -> tuple[str, int]:
    """``udp://host:port`` → (host, port)."""
    u = urlparse(url)
    if u.scheme != "udp" or u.port is None:
        raise InputError(f"stream address {url!r}: expected udp://HOST:PORT (e.g. udp://0.0.0.0:9763)")
    return u.hostname or "0.0.0.0", int(u.port)


def encode_pose(sample: int, time_code: int, positions: np.ndarray, quaternions: np.ndarray, character: int = 0,
                max_items: int | None = None) -> list[bytes]:
    """Type-02 datagrams of one sample (split into chunks of ``max_items`` segments, the last one flagged).

    Args:
        positions: (S, 3) segment positions [m], in MVN segment order.
        quaternions: (S, 4) orientations w, x, y, z.
    """
    S = positions.shape[0]
    chunk = max_items or S
    out = []
    for k, start in enumerate(range(0, S, chunk)):
        ids = range(start, min(S, start + chunk))
        payload = b"".join(ITEM.pack(i + 1, *positions[i], *quaternions[i]) for i in ids)
        last = start + chunk >= S
        head = HEADER.pack(MAGIC, POSE, sample & 0xFFFFFFFF, k | (LAST if last else 0), len(ids),
                           time_code & 0xFFFFFFFF, character, S, 0, 0, b"\x00\x00", len(payload))
        out.append(head + payload)
    return out


def decode(data: bytes) -> Datagram:
    """Parse a datagram (any message type; the items only for type 02).

    Raises:
        DatagramError: short, wrong magic, payload size not matching, items not finite.
    """
    if len(data) < HEADER.size:
        raise DatagramError(f"{len(data)} bytes: shorter than the {HEADER.size}-byte header")
    magic, mtype, sample, counter, n_items, tc, char, n_body, _, _, _, size = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise DatagramError(f"wrong magic {magic!r} (expected {MAGIC!r})")
    if len(data) - HEADER.size != size:
        raise DatagramError(f"payload size field says {size} bytes, the datagram carries {len(data) - HEADER.size}")
    items = np.zeros((0, 8))
    if mtype == POSE:
        if size != n_items * ITEM.size:
            raise DatagramError(f"{n_items} items need {n_items * ITEM.size} payload bytes, got {size}")
        items = np.array([ITEM.unpack_from(data, HEADER.size + k * ITEM.size) for k in range(n_items)], dtype=float)
        if items.size and not np.all(np.isfinite(items)):
            raise DatagramError("non-finite position or orientation")
    return Datagram(mtype, sample, counter & 0x7F, bool(counter & LAST), tc, char, n_body, items.reshape(-1, 8))


@dataclass
class Sample:
    """A complete pose sample."""

    counter: int
    time_code: int  # [ms]
    arrival: float  # wall-clock time (time.time()) its last datagram arrived [s]
    positions: np.ndarray  # (S, 3)
    quaternions: np.ndarray  # (S, 4) w, x, y, z


@dataclass
class ReceiverStats:
    """What the receiver saw."""

    datagrams: int = 0
    samples: int = 0
    malformed: int = 0
    unknown_type: int = 0
    duplicates: int = 0
    late: int = 0  # older than the newest sample (reordered)
    other_character: int = 0
    incomplete: int = 0  # samples superseded before all their datagrams arrived

    def as_dict(self) -> dict[str, int]:
        """For the run summary."""
        return dict(self.__dict__)


@dataclass
class MvnReceiver:
    """Listens on a UDP port in a thread; :meth:`latest` gives the newest complete sample.

    Args:
        host, port: where to listen.
        character: the character ID to follow.
    """

    host: str = "0.0.0.0"
    port: int = 9763
    character: int = 0
    stats: ReceiverStats = field(default_factory=ReceiverStats)

    def __post_init__(self) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((self.host, self.port))
        except OSError as exc:
            raise InputError(f"cannot listen on udp://{self.host}:{self.port}: {exc}") from None
        self.port = self._sock.getsockname()[1]
        self._sock.settimeout(0.05)
        self._lock = threading.Lock()
        self._latest: Sample | None = None
        self._partial: dict[int, dict[int, Datagram]] = {}
        self._running = False
        self._thread = threading.Thread(target=self._serve, daemon=True, name="mvn-receiver")

    def start(self) -> MvnReceiver:
        """Start listening."""
        self._running = True
        self._thread.start()
        return self

    def close(self) -> None:
        """Stop and release the port."""
        self._running = False
        if self._thread.is_alive():
            self._thread.join(timeout=1.0)
        self._sock.close()

    def latest(self) -> Sample | None:
        """The newest complete sample (None before the first)."""
        with self._lock:
            return self._latest

    def wait(self, timeout: float) -> Sample | None:
        """Block until a first sample arrives (or the timeout)."""
        deadline = time.perf_counter() + timeout
        while time.perf_counter() < deadline:
            s = self.latest()
            if s is not None:
                return s
            time.sleep(0.002)
        return self.latest()

    def _serve(self) -> None:
        # the kernel's receive timestamp (wall clock) is the datagram's true arrival time: this thread may
        # wait for Python's interpreter lock before it reads it
        stamp_option = getattr(socket, "SO_TIMESTAMPNS", None)
        stamped = stamp_option is not None
        if stamp_option is not None:
            self._sock.setsockopt(socket.SOL_SOCKET, stamp_option, 1)
        while self._running:
            try:
                data, ancillary, _, _ = self._sock.recvmsg(65536, 256)
            except (TimeoutError, OSError):
                continue
            arrival = time.time()
            for level, kind, value in ancillary:
                if stamped and level == socket.SOL_SOCKET and kind == stamp_option and len(value) >= 16:
                    sec, nsec = struct.unpack("qq", value[:16])
                    arrival = sec + nsec * 1e-9
            self.feed(data, arrival)

    def feed(self, data: bytes, arrival: float) -> None:
        """Process one datagram (the thread calls this; tests may too)."""
        self.stats.datagrams += 1
        try:
            d = decode(data)
        except DatagramError:
            self.stats.malformed += 1
            return
        if d.message_type != POSE:
            self.stats.unknown_type += 1
            return
        if d.character != self.character:
            self.stats.other_character += 1
            return
        newest = self._latest.counter if self._latest is not None else -1
        if d.sample == newest:
            self.stats.duplicates += 1
            return
        if d.sample < newest:
            self.stats.late += 1
            return
        parts = self._partial.setdefault(d.sample, {})
        if d.index in parts:
            self.stats.duplicates += 1
            return
        parts[d.index] = d
        if not self._complete(parts):
            return
        items = np.vstack([parts[k].items for k in sorted(parts)])
        del self._partial[d.sample]
        for old in [s for s in self._partial if s < d.sample]:
            del self._partial[old]
            self.stats.incomplete += 1
        n = d.body_segments or int(items[:, 0].max())
        positions = np.full((n, 3), np.nan)
        quats = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        for row in items:
            k = int(row[0]) - 1
            if 0 <= k < n:
                positions[k] = row[1:4]
                quats[k] = row[4:8]
        with self._lock:
            self._latest = Sample(d.sample, d.time_code, arrival, positions, quats)
        self.stats.samples += 1

    @staticmethod
    def _complete(parts: dict[int, Datagram]) -> bool:
        last = [k for k, p in parts.items() if p.last]
        return bool(last) and all(k in parts for k in range(last[0] + 1))


def time_code_ms(t: float) -> int:
    """Seconds → the streamer's millisecond time code."""
    return math.floor(t * 1000.0 + 0.5)


def mvn_order(segments: list[str]) -> list[int]:
    """Column of each MVN segment (ID order) in a motion; motions with other names keep their own order."""
    if all(name in segments for name in MVN_SEGMENTS):
        return [segments.index(name) for name in MVN_SEGMENTS]
    return list(range(len(segments)))


@dataclass
class StreamOptions:
    """How ``mcret stream`` sends a recording."""

    rate: float = 1.0  # playback speed
    loop: bool = False
    drop: float = 0.0  # probability of dropping a sample
    jitter: float = 0.0  # [s] uniform extra delay of each sample
    character: int = 0
    max_items: int | None = None  # segments per datagram (split samples)
    pause_at: float | None = None  # [s of wall time] stop sending for pause_for seconds
    pause_for: float = 0.0
    duration: float | None = None  # [s of wall time]
    seed: int = 0
    hold_first: float = 0.0  # [s] send the first frame at the recording rate this long before playing


def stream_motion(motion: object, host: str, port: int, options: StreamOptions | None = None,
                  stop: threading.Event | None = None) -> dict[str, int]:
    """Send a :class:`~mcret.motion.model.Motion` as MVN type-02 datagrams at its recording rate.

    Returns:
        counts of samples sent and dropped.
    """
    from mcret.motion.model import Motion

    assert isinstance(motion, Motion)
    opt = options or StreamOptions()
    if opt.rate <= 0:
        raise InputError(f"--rate must be > 0, got {opt.rate}")
    rng = np.random.default_rng(opt.seed)
    order = mvn_order(motion.segments)
    positions = motion.positions[:, order].astype(np.float32)
    quats = motion.orientations[:, order].astype(np.float32)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent = dropped = 0
    counter = 0
    start = time.perf_counter()
    paused_total = 0.0
    try:
        while time.perf_counter() - start < opt.hold_first:  # standing still in the first pose
            if stop is not None and stop.is_set():
                return {"sent": sent, "dropped": dropped}
            counter += 1
            stamp = time_code_ms(time.perf_counter() - start)
            for datagram in encode_pose(counter, stamp, positions[0], quats[0], opt.character, opt.max_items):
                sock.sendto(datagram, (host, port))
            sent += 1
            time.sleep(1.0 / motion.rate)
        paused_total = opt.hold_first
        first_pause_done = False
        loops = 0
        span = motion.duration + 1.0 / motion.rate  # one pass of the recording [s]
        while True:
            for k, t in enumerate(motion.times):
                if stop is not None and stop.is_set():
                    return {"sent": sent, "dropped": dropped}
                now = time.perf_counter() - start
                if opt.duration is not None and now >= opt.duration:
                    return {"sent": sent, "dropped": dropped}
                if opt.pause_at is not None and not first_pause_done and now >= opt.pause_at and opt.pause_for > 0:
                    time.sleep(opt.pause_for)  # the streamer stalls; the motion resumes where it was
                    paused_total += opt.pause_for
                    first_pause_done = True
                due = (float(t) + loops * span) / opt.rate + paused_total
                delay = due - (time.perf_counter() - start) + (rng.uniform(0.0, opt.jitter) if opt.jitter else 0.0)
                if delay > 0:
                    time.sleep(delay)
                counter += 1
                if opt.drop and rng.random() < opt.drop:
                    dropped += 1
                    continue
                stamp = time_code_ms(due)
                for datagram in encode_pose(counter, stamp, positions[k], quats[k], opt.character, opt.max_items):
                    sock.sendto(datagram, (host, port))
                sent += 1
            if not opt.loop:
                return {"sent": sent, "dropped": dropped}
            loops += 1
    finally:
        sock.close()

