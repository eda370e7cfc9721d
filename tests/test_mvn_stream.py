"""The MVN network-stream protocol: codec against the spec, the receiver's robustness, live references."""

from __future__ import annotations

import struct
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from mcret.motion.files import read_motion
from mcret.motion.live import LiveReferences
from mcret.motion.mapping import SegmentPoint
from mcret.motion.mvn_stream import (
    MVN_SEGMENTS,
    MvnReceiver,
    StreamOptions,
    decode,
    encode_pose,
    mvn_order,
    stream_motion,
)

REPO = Path(__file__).parents[1]
S = len(MVN_SEGMENTS)


def _pose(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(S, 4))
    return rng.normal(size=(S, 3)), q / np.linalg.norm(q, axis=1, keepdims=True)


def test_datagram_layout_follows_the_spec() -> None:
    p, q = _pose()
    (data,) = encode_pose(513, 1234, p, q, character=2)
    assert data[:4] == b"MXTP" and data[4:6] == b"02"
    assert struct.unpack(">I", data[6:10]) == (513,)  # sample counter
    assert data[10] == 0x80 and data[11] == S  # last datagram of the sample, items
    assert struct.unpack(">I", data[12:16]) == (1234,)  # time code [ms]
    assert data[16] == 2 and data[17] == S  # character, body segments
    assert struct.unpack(">H", data[22:24]) == (S * 32,) and len(data) == 24 + S * 32
    seg, x, y, z, qw, qx, qy, qz = struct.unpack(">i3f4f", data[24:56])
    assert seg == 1 and np.allclose([x, y, z, qw, qx, qy, qz], [*p[0], *q[0]], atol=1e-6)
    back = decode(data)
    assert back.sample == 513 and back.last and back.items.shape == (S, 8)


def _feed_sample(rx: MvnReceiver, counter: int, p: np.ndarray, q: np.ndarray, chunks: int | None = None,
                 reverse: bool = False) -> None:
    grams = encode_pose(counter, counter * 10, p, q, max_items=chunks)
    for g in reversed(grams) if reverse else grams:
        rx.feed(g, time.time())


def test_receiver_assembles_split_samples_in_any_order_and_skips_duplicates_and_late_ones() -> None:
    rx = MvnReceiver("127.0.0.1", 0)
    try:
        p, q = _pose(1)
        _feed_sample(rx, 5, p, q, chunks=7, reverse=True)  # 4 datagrams, last one first
        got = rx.latest()
        assert got is not None and got.counter == 5
        assert np.allclose(got.positions, p, atol=1e-6) and np.allclose(got.quaternions, q, atol=1e-6)
        _feed_sample(rx, 5, p + 1, q)  # duplicate
        _feed_sample(rx, 4, p + 2, q)  # reordered: older than the newest
        assert rx.latest().counter == 5 and np.allclose(rx.latest().positions, p, atol=1e-6)  # type: ignore[union-attr]
        assert rx.stats.duplicates == 1 and rx.stats.late == 1
        grams = encode_pose(6, 60, p + 3, q, max_items=7)
        for g in grams[:-1]:  # sample 6 never completes ...
            rx.feed(g, time.time())
        _feed_sample(rx, 7, p + 4, q)  # ... and is superseded
        assert rx.latest().counter == 7 and rx.stats.incomplete == 1  # type: ignore[union-attr]
    finally:
        rx.close()


def _header(size: int, mtype: bytes = b"02", magic: bytes = b"MXTP", items: int = 1) -> bytes:
    return struct.pack(">4s2sIBBIBBBB2sH", magic, mtype, 1, 0x80, items, 0, 0, S, 0, 0, b"\0\0", size)


MALFORMED = {
    "short": b"MXTP02\x00",
    "wrong_magic": _header(32, magic=b"MXTQ") + bytes(32),
    "payload_size_field": _header(64) + bytes(32),
    "items_vs_payload": _header(32, items=3) + bytes(32),
    "nan": _header(32) + struct.pack(">i3f4f", 1, float("nan"), 0, 0, 1, 0, 0, 0),
    "inf": _header(32) + struct.pack(">i3f4f", 1, 0, float("inf"), 0, 1, 0, 0, 0),
}


def test_malformed_and_unknown_datagrams_are_counted_and_dropped() -> None:
    rx = MvnReceiver("127.0.0.1", 0)
    try:
        for data in MALFORMED.values():
            rx.feed(data, time.time())
        rx.feed(_header(8, mtype=b"13") + bytes(8), time.time())  # another message type (e.g. time code)
        assert rx.stats.malformed == len(MALFORMED) and rx.stats.unknown_type == 1 and rx.latest() is None
        p, q = _pose(2)
        _feed_sample(rx, 1, p, q)
        assert rx.latest() is not None and rx.stats.samples == 1
    finally:
        rx.close()


def test_malformed_datagrams_over_udp_never_stop_the_receiver() -> None:
    import socket

    rx = MvnReceiver("127.0.0.1", 0).start()
    try:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for data in MALFORMED.values():
            sock.sendto(data, ("127.0.0.1", rx.port))
        p, q = _pose(3)
        for g in encode_pose(9, 90, p, q, max_items=5):
            sock.sendto(g, ("127.0.0.1", rx.port))
        sample = rx.wait(2.0)
        assert sample is not None and sample.counter == 9
        assert rx.stats.malformed == len(MALFORMED)
        sock.close()
    finally:
        rx.close()


def test_stream_command_replays_a_recording_over_loopback() -> None:
    motion = read_motion(REPO / "scenarios" / "motions" / "hands_free.mvnx")
    rx = MvnReceiver("127.0.0.1", 0).start()
    seen: dict[int, np.ndarray] = {}
    stop = threading.Event()

    def collect() -> None:
        while not stop.is_set():
            s = rx.latest()
            if s is not None:
                seen[s.counter] = s.positions.copy()
            time.sleep(0.001)

    watcher = threading.Thread(target=collect)
    watcher.start()
    try:
        counts = stream_motion(motion, "127.0.0.1", rx.port, StreamOptions(rate=8.0, max_items=10, duration=0.5))
    finally:
        time.sleep(0.05)
        stop.set()
        watcher.join()
        rx.close()
    assert counts["sent"] > 100 and rx.stats.malformed == 0
    order = mvn_order(motion.segments)
    for counter, positions in list(seen.items())[:50]:
        assert np.allclose(positions, motion.positions[counter - 1][order], atol=1e-6)  # float32 on the wire


class _Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


def test_live_references_freeze_on_silence_and_resume_smoothly() -> None:
    rx = MvnReceiver("127.0.0.1", 0)
    clock = _Clock()
    try:
        p, q = _pose(4)
        p[0] = [0.0, 0.0, 0.95]  # pelvis standing
        q[:] = [1.0, 0.0, 0.0, 0.0]
        hand = MVN_SEGMENTS.index("RightHand")
        refs = LiveReferences(rx, {"right_hand": SegmentPoint("RightHand", np.zeros(3))}, np.array([0, 0, 0.8275]),
                              0.8275, silence=0.2, resume=0.5, clock=clock)

        def send(counter: int, x: float) -> None:
            p[hand] = [x, -0.3, 0.8]
            for g in encode_pose(counter, int(counter * 1000 / 60), p, q):
                rx.feed(g, clock.now)

        send(1, 0.30)
        refs.wait_first(0.1)
        scale = 0.8275 / 0.95
        assert refs.scale == pytest.approx(scale)
        start = refs.sample("right_hand", 0.0)[0]  # t = 0: the reference pose
        assert start == pytest.approx([0.30 * scale, -0.3 * scale, 0.8275 + (0.8 - 0.95) * scale], abs=1e-6)
        for k in range(2, 20):  # moving in x at 0.6 m/s (60 Hz)
            clock.now += 1 / 60
            send(k, 0.30 + 0.01 * (k - 1))
            pos, vel, _ = refs.sample("right_hand", 1.0)
        assert vel[0] == pytest.approx(0.6 * scale, rel=1e-3)
        frozen = pos.copy()
        clock.now += 0.25  # silence: frozen, zero velocity
        pos, vel, _ = refs.sample("right_hand", 1.0)
        assert refs.stalled and np.allclose(pos, frozen) and not vel.any()
        clock.now += 1.0
        send(100, 0.60)  # back, 12 cm further: blend from where it froze
        pos, _, _ = refs.sample("right_hand", 1.0)
        assert not refs.stalled and np.allclose(pos, frozen, atol=1e-9)
        for k in range(101, 116):  # the person holds still at the new place for 0.25 s
            clock.now += 1 / 60
            send(k, 0.60)
        mid = refs.sample("right_hand", 1.0)[0]
        live_x = 0.60 * scale
        assert frozen[0] + 0.2 * (live_x - frozen[0]) < mid[0] < live_x - 0.2 * (live_x - frozen[0])
        for k in range(116, 136):
            clock.now += 1 / 60
            send(k, 0.60)
        assert refs.sample("right_hand", 1.0)[0][0] == pytest.approx(live_x)
        assert refs.stalls == 1
    finally:
        rx.close()
