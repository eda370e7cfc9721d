"""Online contact-event detection on the demo table motion, against the generator's ground truth and the
offline extractor."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mcret.app.cli import main
from mcret.environment.scene import Scene
from mcret.motion import demo
from mcret.motion.files import read_motion
from mcret.motion.mapping import point_trajectory, resolve_point
from mcret.motion.online_events import OnlineDetector
from mcret.robots import load_robot
from mcret.scenario.loader import robot_base_and_sole

REPO = Path(__file__).parents[1]
HANDS = {"right_hand": ("RightHand", "pRightHandPalm"), "left_hand": ("LeftHand", "pLeftHandPalm")}


@pytest.fixture(scope="module")
def table() -> demo.DemoMotion:
    base, sole = robot_base_and_sole(load_robot("jvrc1"))
    return demo.table_motion(demo.placement(base, sole))


@pytest.mark.parametrize("noise_seed", [None, 0, 1, 2])
def test_online_detector_finds_the_six_events(table: demo.DemoMotion, noise_seed: int | None) -> None:
    """All six events, each estimated within 150 ms of the truth, none spurious, decided causally: each
    decision comes at most 0.5 s after the change (the delay plus the distance hysteresis)."""
    motion = read_motion(REPO / "scenarios" / "motions" / "table.mvnx")
    rec = table.recording["table"]  # type: ignore[index]
    scene = Scene()
    scene.add_box("table", tuple(rec["size"]), tuple(rec["pose"]["xyz"]), (0.0, 0.0, 0.0), 0.7,  # type: ignore[index]
                  {"table_top": "+z"})
    points = {link: point_trajectory(motion, resolve_point(motion, seg, pt)) for link, (seg, pt) in HANDS.items()}
    if noise_seed is not None:
        rng = np.random.default_rng(noise_seed)
        points = {k: v + rng.normal(0.0, 0.005, v.shape) for k, v in points.items()}
    detector = OnlineDetector(dict(scene.surfaces), delay=0.1)
    decided = []
    for k, t in enumerate(motion.times):
        # the detector only ever sees samples up to now
        decided += [(e, float(t)) for e in detector.update(float(t), {n: p[k] for n, p in points.items()})]
    detected = detector.finish()
    segment_of = {seg: link for link, (seg, _) in HANDS.items()}
    truth = [(segment_of[str(e["segment"])], e["type"], float(e["t"])) for e in table.events]  # type: ignore[arg-type]
    assert [(d.event.link, d.event.type) for d in detected] == [(link, kind) for link, kind, _ in truth]
    assert max(abs(d.event.t - t) for d, (_, _, t) in zip(detected, truth, strict=True)) <= 0.150
    assert [e.t for e, _ in decided] == [d.detected_at for d in detected]
    assert all(-0.2 <= d.detected_at - t <= 0.5 for d, (_, _, t) in zip(detected, truth, strict=True))


def test_events_online_cli_compares_with_the_offline_extractor(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["events", str(REPO / "scenarios" / "motions" / "table.mvnx"), "--scenario",
                 str(REPO / "scenarios" / "table.yaml"), "--online", "--noise", "0.005", "--seed", "3"])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert result["precision"] == 1.0 and result["recall"] == 1.0 and result["matched"] == 6
    assert max(abs(x) for x in result["timing_errors_s"]) <= 0.150
