"""A run whose verdict is reached stops promptly and reports every condition that held (real PyBullet fall)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scenario_factory import scenario_dict, write

from mcret.app.cli import main
from mcret.app.runner import POST_VERDICT_TIME, POST_VERDICT_WALL

WEAK_LEGS = ["L_KNEE", "R_KNEE", "L_HIP_P", "R_HIP_P", "L_ANKLE_P", "R_ANKLE_P"]


def test_a_falling_robot_stops_within_half_a_second_of_wall_time(tmp_path: Path) -> None:
    """Legs limited to 2 N·m cannot carry 62 kg: the robot collapses after the put-down. The run must end
    ≤ 0.5 s (wall) after the fall is detected, with no QP solved after the verdict, the fall reported as a
    condition, and the simulator watched for a while after it (so later conditions are reported too)."""
    data = scenario_dict([], end=6.0, backend={"type": "pybullet", "physics_dt": 0.005},
                         torque_limits={j: 2.0 for j in WEAK_LEGS})
    code = main(["run", str(write(tmp_path, data)), "--out", str(tmp_path / "run"), "--quiet"])
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert code == 1 and s["result"] == "failed" and s["fall"]
    assert s["reason"].startswith("fall")
    assert s["conditions"][0]["condition"] == "fall"
    messages = [c["message"] for c in s["conditions"]]
    assert len(messages) == len(set(messages))  # the fall that aborted the machine is reported once
    assert s["verdict_to_exit_wall_s"] is not None and s["verdict_to_exit_wall_s"] <= 0.5
    assert POST_VERDICT_WALL < 0.5
    log = np.load(tmp_path / "run" / "log.npz")
    verdict = s["conditions"][0]["control_time_s"]
    after = log["time"] > verdict + 1e-9
    assert after.any() and log["time"][-1] <= verdict + POST_VERDICT_TIME + 1e-6
    # no QP after the verdict: the replayed command's solve time is the last solved tick's, every tick
    solved = log["solve_time"][~after][-1]
    assert np.all(log["solve_time"][after] == solved)
    assert s["ticks"] == len(log["time"])


def test_init_puts_the_robot_down_when_a_reference_is_out_of_reach(tmp_path: Path) -> None:
    """The right hand's first reference is 2.15 m high, above its reach: Init brings it as close as the
    joint limits allow, stops when it no longer converges (well before its timeout), reports the residual,
    and tracking starts from where the hand is (the blended reference starts there)."""
    data = scenario_dict([], end=2.0, init={"start": "half_sitting", "settle": 0.0, "lift": 0.0, "timeout": 14.0})
    data["motion"]["links"]["right_hand"] = [{"t": 0.0, "xyz": [0.05, -0.25, 2.15]}]
    code = main(["run", str(write(tmp_path, data)), "--out", str(tmp_path / "run"), "--quiet"])
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert code == 0, s["reason"]
    assert s["states_visited"][:2] == ["Init", "Track"]
    residual = s["metrics"]["init"]["residual_m"]
    assert residual["right_hand"] > 0.1 and residual["left_hand"] < 0.05
    log = np.load(tmp_path / "run" / "log.npz")
    lifter_time = float(log["time"][log["on_lifter"] == 1][-1])
    assert lifter_time < 10.0  # put down on the stall, not the 14 s timeout
    # no jump at the switch: the blended references start where the hands are
    first = int(np.flatnonzero(log["t"] > 0)[0])
    gap = np.linalg.norm(log["link_pos"][first:first + 3] - log["link_ref"][first:first + 3], axis=2)
    assert gap.max() < 0.005

