"""Live loopback runs on PyBullet: ``mcret stream`` (in a thread) into ``mcret run`` of a live hands-free
scenario. Real time (about 20 s each), so opt-in like the other full scenario runs:
MCRET_SCENARIO_RUNS=1 python -m pytest tests/test_live_runs.py"""

from __future__ import annotations

import json
import os
import socket
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml

from mcret.app.cli import main
from mcret.motion.files import read_motion
from mcret.motion.mvn_stream import StreamOptions, stream_motion

REPO = Path(__file__).parents[1]
HOLD = 7.0  # [s] the performer stands still while the robot initialises

pytestmark = pytest.mark.skipif(os.environ.get("MCRET_SCENARIO_RUNS") != "1",
                                reason="live PyBullet runs are opt-in: set MCRET_SCENARIO_RUNS=1")


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _live_run(tmp_path: Path, options: StreamOptions, duration: float = 12.0) -> tuple[dict, dict]:
    port = _free_port()
    data = yaml.safe_load((REPO / "scenarios" / "hands_free_live.yaml").read_text())
    data["motion"]["url"] = f"udp://127.0.0.1:{port}"
    path = tmp_path / "live.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    motion = read_motion(REPO / "scenarios" / "motions" / "hands_free.mvnx")
    stop = threading.Event()
    sender = threading.Thread(target=stream_motion, args=(motion, "127.0.0.1", port, options, stop), daemon=True)
    sender.start()
    try:
        code = main(["run", str(path), "--duration", str(duration), "--out", str(tmp_path / "run"), "--quiet"])
    finally:
        stop.set()
        sender.join(timeout=5)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert code == 0, summary["reason"]
    with np.load(tmp_path / "run" / "log.npz") as log:
        return summary, {k: log[k] for k in log.files}


@pytest.fixture(scope="module")
def offline(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("offline") / "run"
    assert main(["run", str(REPO / "scenarios" / "hands_free.yaml"), "--out", str(out), "--quiet"]) == 0
    with np.load(out / "log.npz") as log:
        return {k: log[k] for k in log.files}


def _rms_vs_offline(live: dict, offline: dict, hold: float) -> dict[str, float]:
    """Robot hand positions live (at the streamed sample's motion time) vs offline (at the same time)."""
    t_off = offline["t"]
    run = t_off > 0
    motion_t = live["stream_time"] - hold
    ok = (live["t"] > 0) & np.isfinite(motion_t) & (motion_t > 0) & (motion_t < t_off.max())
    out = {}
    offline_names = [str(n) for n in offline["link_names"]]
    for i, name in enumerate(str(n) for n in live["link_names"]):
        if "hand" in name:
            j = offline_names.index(name)
            ref = np.column_stack([np.interp(motion_t[ok], t_off[run], offline["link_pos"][run, j, a])
                                   for a in range(3)])
            out[name] = float(np.sqrt(np.mean(np.linalg.norm(live["link_pos"][ok, i] - ref, axis=1) ** 2)))
    return out


def test_live_loopback_tracks_like_offline(tmp_path: Path, offline: dict) -> None:
    summary, log = _live_run(tmp_path, StreamOptions(hold_first=HOLD, max_items=12))
    rms = _rms_vs_offline(log, offline, HOLD)
    assert rms and all(v <= 0.04 for v in rms.values()), rms
    assert summary["stream"]["latency_median_ms"] <= summary["stream"]["control_period_ms"]
    assert summary["realtime"]["late_ticks"] <= 0.02 * summary["ticks"]
    assert not summary["fall"] and summary["stream"]["receiver"]["malformed"] == 0


def test_live_with_loss_and_jitter(tmp_path: Path, offline: dict) -> None:
    summary, log = _live_run(tmp_path, StreamOptions(hold_first=HOLD, drop=0.1, jitter=0.005, seed=3))
    assert not summary["fall"] and summary["qp_softened_ticks"] == 0
    rms = _rms_vs_offline(log, offline, HOLD)
    assert rms and all(v <= 0.04 for v in rms.values()), rms


def test_live_pause_holds_then_resumes(tmp_path: Path) -> None:
    summary, log = _live_run(tmp_path, StreamOptions(hold_first=HOLD, pause_at=HOLD + 5.0, pause_for=1.0), 13.0)
    assert summary["stream"]["stalls"] == 1 and not summary["fall"]
    stalled = log["stream_stalled"] == 1
    assert 0.6 <= stalled.sum() * 0.005 <= 1.0  # the 1 s gap, less the 0.2 s of silence it takes to notice
    hands = [i for i, n in enumerate(log["link_names"]) if "hand" in str(n)]
    refs = log["link_ref"][:, hands]
    assert np.ptp(refs[stalled], axis=0).max() == 0.0  # the targets freeze: the robot holds
    after = np.flatnonzero(stalled)[-1] + 1
    steps = np.linalg.norm(np.diff(refs[after - 1:after + 100], axis=0), axis=2)
    assert steps.max() < 0.005  # and resume smoothly (no jump of the targets)
