"""The mc_udp backend against a fake server written from the protocol spec (tests/mcudp_fake.py)."""

from __future__ import annotations

import itertools
import json
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcudp_fake import FakeMcUdpServer

from mcret.app.cli import main
from mcret.backends.base import Command
from mcret.backends.mcudp import McUdpBackend, hardware_joints
from mcret.backends.mcudp_protocol import (
    RobotControl,
    RobotSensors,
    decode_control,
    decode_sensors,
    encode_control,
    encode_sensors,
)
from mcret.environment.scene import Scene
from mcret.errors import InputError, RunFailed
from mcret.robots import RobotModel

REPO = Path(__file__).parents[1]


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    from mcret.robots import load_robot

    return load_robot("jvrc1")


def _reference(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """q's joints in the reference (URDF) order, locked joints at their locked values."""
    values = {**robot.locked_joints, **robot.joint_map(q)}
    return np.array([values[n] for n in hardware_joints(robot)])


@pytest.fixture
def server(robot: RobotModel):
    fake = FakeMcUdpServer(encoders=_reference(robot, robot.half_sitting())).start()
    yield fake
    fake.stop()


def _eventually(condition, timeout: float = 1.0) -> bool:
    """Poll a condition on the server thread's records."""
    deadline = time.perf_counter() + timeout
    while not condition():
        if time.perf_counter() > deadline:
            return False
        time.sleep(0.002)
    return True


def _connect(robot: RobotModel, fake: FakeMcUdpServer, **options: object) -> McUdpBackend:
    backend = McUdpBackend(port=fake.port, **options)  # type: ignore[arg-type]
    backend.connect(robot, Scene(), robot.half_sitting(), 0.005)
    return backend


def test_codec_round_trip() -> None:
    s = RobotSensors(7, np.arange(5.0), np.ones(5), -np.ones(5), {"LF": np.arange(6.0)},
                     floating_base_position=np.array([0.1, 0.2, 0.8]), floating_base_velocity=np.arange(6.0))
    back = decode_sensors(encode_sensors({"jvrc1": s}))["jvrc1"]
    assert back.id == 7 and np.array_equal(back.encoders, s.encoders)
    assert np.array_equal(back.force_sensors["LF"], np.arange(6.0))
    assert np.array_equal(back.floating_base_velocity, np.arange(6.0))
    c = decode_control(encode_control({"a": RobotControl(3, np.array([1.5, -2.0]))}))["a"]
    assert c.id == 3 and c.encoders.tolist() == [1.5, -2.0] and c.encoder_velocities.size == 0


def test_handshake_then_id_echo_and_joint_order(robot: RobotModel, server: FakeMcUdpServer) -> None:
    backend = _connect(robot, server, soft_start=0.0)
    assert _eventually(lambda: server.handshake == ["hello", "init"])
    q = robot.half_sitting()
    rng = np.random.default_rng(0)
    answered = []
    for _ in range(40):
        backend.read()
        answered.append(backend.last.id)  # type: ignore[union-attr]
        q_cmd = q.copy()
        q_cmd[7:] += rng.uniform(-0.002, 0.002, robot.na)  # small moves: no clamping
        backend.write(Command(np.zeros(robot.nv), None, q_cmd, np.zeros(robot.nv)))
    assert _eventually(lambda: len(server.received) == 40)
    backend.close()
    got = [c for c in server.received if c.robot == "jvrc1"]
    sent_ids = [i for _, i in server.sent]
    assert [c.id for c in got] == answered  # each control echoes the sensors message it answered
    assert all(c.id in sent_ids for c in got) and answered == sorted(answered)
    # joint order: the last command, decoded by joint name in the URDF order, is what was commanded
    assert np.allclose(got[-1].encoders, _reference(robot, q_cmd), atol=1e-12)
    finger = hardware_joints(robot).index("R_UTHUMB")
    assert got[-1].encoders[finger] == robot.locked_joints["R_UTHUMB"]


def test_commands_are_clamped_and_soft_started(robot: RobotModel, server: FakeMcUdpServer) -> None:
    backend = _connect(robot, server, soft_start=0.2)
    names = hardware_joints(robot)
    full = robot.full_model
    q_min = np.array([full.lowerPositionLimit[full.idx_qs[full.getJointId(n)]] for n in names])
    q_max = np.array([full.upperPositionLimit[full.idx_qs[full.getJointId(n)]] for n in names])
    v_max = np.array([full.velocityLimit[full.idx_vs[full.getJointId(n)]] for n in names])
    start = server.encoders.copy()
    wild = robot.half_sitting()
    wild[7:] = np.where(np.arange(robot.na) % 2, 10.0, -10.0)  # far beyond every limit
    for _ in range(120):
        backend.read()
        backend.write(Command(np.zeros(robot.nv), None, wild, np.full(robot.nv, 50.0)))
    assert _eventually(lambda: len(server.received) == 120)
    backend.close()
    sent = np.array([c.encoders for c in server.received])
    vel = np.array([c.velocities for c in server.received])
    assert np.all(sent >= q_min - 1e-12) and np.all(sent <= q_max + 1e-12)
    steps = np.abs(np.diff(np.vstack([start, sent]), axis=0))
    assert np.all(steps <= v_max * 0.005 + 1e-12)  # including the very first command
    assert np.all(np.abs(vel) <= v_max + 1e-12)
    stats = backend.stats()
    assert stats["position_clamped"] > 0 and stats["controls_sent"] == 120


def test_watchdog_stops_commanding(robot: RobotModel, server: FakeMcUdpServer) -> None:
    backend = _connect(robot, server, watchdog=10)
    backend.read()
    backend.write(Command(np.zeros(robot.nv), None, robot.half_sitting(), np.zeros(robot.nv)))
    server.streaming = False
    time.sleep(0.02)
    t0 = time.perf_counter()
    with pytest.raises(RunFailed, match="no sensors for 10 control periods"):
        for _ in range(50):
            backend.read()
    assert time.perf_counter() - t0 < 0.5
    n = len(server.received)
    time.sleep(0.05)
    assert len(server.received) == n  # nothing is sent after the watchdog fired
    backend.close()


@pytest.mark.parametrize(("fake", "message"), [
    ({"robot": "hrp2"}, r"drives robot\(s\) hrp2, not 'jvrc1'"),
    ({"encoders": np.zeros(40)}, "reports 40 encoders but the robot module jvrc1 has 44 joints"),
])
def test_mismatch_is_refused_before_anything_is_sent(robot: RobotModel, fake: dict, message: str) -> None:
    server = FakeMcUdpServer(**fake).start()
    try:
        with pytest.raises(InputError, match=message):
            _connect(robot, server)
        time.sleep(0.03)
        assert server.handshake == ["hello"] and not server.received  # no Init, no control
    finally:
        server.stop()


def test_non_finite_command_is_refused(robot: RobotModel, server: FakeMcUdpServer) -> None:
    backend = _connect(robot, server)
    backend.read()
    q = robot.half_sitting()
    q[7 + robot.joint_index("R_KNEE")] = np.nan
    with pytest.raises(RunFailed, match="non-finite command for joint R_KNEE"):
        backend.write(Command(np.zeros(robot.nv), None, q, np.zeros(robot.nv)))
    time.sleep(0.02)
    assert not server.received
    backend.close()


def test_unreachable_server_fails_the_run(robot: RobotModel) -> None:
    backend = McUdpBackend(port=9, timeout=0.2)  # discard port: nobody answers
    with pytest.raises(RunFailed, match=r"no answer to Hello|refused"):
        backend.connect(robot, Scene(), robot.half_sitting(), 0.005)


def _run_hands_free(port: int, tmp_path: Path) -> int:
    """``mcret run`` of hands_free on the mcudp backend at ``port`` for 10 s of tracking (run folder tmp/run)."""
    data = yaml.safe_load((REPO / "scenarios" / "hands_free.yaml").read_text())
    data["motion"]["file"] = str(REPO / "scenarios" / "motions" / "hands_free.mvnx")
    data["backend"] = {"type": "mcudp", "port": port, "soft_start": 1.0}
    data["init"] = {"start": "half_sitting", "lift": 0.0, "settle": 0.5}
    path = tmp_path / "hands_free_mcudp.yaml"
    path.write_text(yaml.safe_dump(data))
    return main(["run", str(path), "--out", str(tmp_path / "run"), "--duration", "10", "--quiet"])


def test_hands_free_run_through_mcudp(robot: RobotModel, server: FakeMcUdpServer, tmp_path: Path) -> None:
    """``mcret run`` of a hands-free scenario against the fake server for 10 s of tracking."""
    code = _run_hands_free(server.port, tmp_path)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert code == 0, summary["reason"]
    assert summary["backend"] == "mcudp" and summary["tracking_time_s"] >= 10.0
    got = server.received
    sent = dict((i, t) for t, i in server.sent)
    # one control per tick (plus the one that lowers the robot, a tick without a QP)
    assert summary["ticks"] <= len(got) <= summary["ticks"] + 1
    ids = [c.id for c in got]
    bad = [(k, a, b) for k, (a, b) in enumerate(itertools.pairwise(ids)) if b <= a]
    assert all(i in sent for i in ids) and not bad, (bad[:5], len(ids))
    assert all(c.time >= sent[c.id] for c in got)  # each answers a message already sent
    names = hardware_joints(robot)
    full = robot.full_model
    q_min = np.array([full.lowerPositionLimit[full.idx_qs[full.getJointId(n)]] for n in names])
    q_max = np.array([full.upperPositionLimit[full.idx_qs[full.getJointId(n)]] for n in names])
    enc = np.array([c.encoders for c in got])
    assert np.all(enc >= q_min - 1e-12) and np.all(enc <= q_max + 1e-12) and np.all(np.isfinite(enc))
    assert summary["backend_stats"]["controls_sent"] == len(got)


def test_hands_free_against_a_server_that_behaves_as_mc_udps_dummy(robot: RobotModel, tmp_path: Path) -> None:
    """mc_udp's dummy server (issue 18): no floating-base estimate (zeros), 4 force sensors, 11 torques beside 44
    encoders, ids from 1 after Init, ~185 Hz, every control's id checked against the last sensors id. 10 s of
    hands_free run to the end on the controller's own base state (said in the summary), and at most 1 % of
    the controls answer an older id."""
    fake = FakeMcUdpServer(encoders=_reference(robot, robot.half_sitting()), dummy=True).start()
    try:
        code = _run_hands_free(fake.port, tmp_path)
    finally:
        fake.stop()
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert code == 0, summary["reason"]
    assert summary["tracking_time_s"] >= 10.0 and not fake.aborted
    assert summary["base_estimate"].startswith("the controller's own")
    assert summary["backend_stats"]["ticks_without_base_estimate"] > 0
    assert fake.controls_checked > 1000
    print(f"dummy server: {fake.id_mismatches} of {fake.controls_checked} controls answered an older id")
    assert fake.id_mismatches <= 0.01 * fake.controls_checked, (fake.id_mismatches, fake.controls_checked)
