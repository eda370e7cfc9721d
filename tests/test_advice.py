"""`mcret validate` warnings: what will not work, with file:line:col, exit 0."""

from __future__ import annotations

from pathlib import Path

import pytest
from scenario_factory import reach_table_scenario, scenario_dict, write

from mcret.app.cli import main
from mcret.robots.model import RobotModel
from mcret.scenario.advice import warnings
from mcret.scenario.loader import load_scenario


def _warnings(path: Path) -> list[str]:
    loaded = load_scenario(path)
    return warnings(loaded, RobotModel(loaded.robot_module))


def test_a_reachable_scenario_gets_no_warning(tmp_path: Path) -> None:
    assert _warnings(reach_table_scenario(tmp_path)) == []


def test_out_of_reach_waypoint_and_contact_are_named_with_their_line(tmp_path: Path) -> None:
    events = [{"link": "right_hand", "surface": "table_top", "t": 2.0, "type": "enter"},
              {"link": "right_hand", "surface": "table_top", "t": 2.1, "type": "leave"}]
    data = scenario_dict(events, end=3.0)
    rest = data["motion"]["links"]["right_hand"][0]["xyz"]
    data["environment"] = {**data["environment"], "table": {
        "type": "box", "size": [0.5, 1.0, 0.04], "pose": {"xyz": [1.5, 0.0, 0.70]},
        "surfaces": [{"name": "table_top", "face": "+z"}]}}
    data["motion"]["links"]["right_hand"] = [{"t": 0.0, "xyz": rest}, {"t": 2.0, "xyz": [1.4, -0.22, 0.72]}]
    path = write(tmp_path, data)
    found = _warnings(path)
    lines = path.read_text().splitlines()
    reach = [w for w in found if "beyond the arm's reach" in w]
    waypoint = [w for w in found if "beyond the reach of right_hand" in w]
    dwell = [w for w in found if "only 0.10 s" in w]
    assert reach and waypoint and dwell, found
    for w in reach + waypoint + dwell:
        _, line, col = w.split(": ")[0].rsplit(":", 2)
        assert 1 <= int(line) <= len(lines) and int(col) >= 1
    assert "events.0" in reach[0] and "motion.links.right_hand.1.xyz" in waypoint[0]


def test_a_face_pointing_away_cannot_be_faced(tmp_path: Path) -> None:
    events = [{"link": "right_hand", "surface": "back", "t": 1.5, "type": "enter"}]
    data = scenario_dict(events, end=2.0)
    data["environment"] = {**data["environment"], "table": {
        "type": "box", "size": [0.5, 1.0, 0.04], "pose": {"xyz": [0.53, 0.0, 0.70]},
        "surfaces": [{"name": "table_top", "face": "+z"}, {"name": "back", "face": "+x"}]}}
    found = _warnings(write(tmp_path, data))
    assert any("points away from the robot" in w for w in found), found


def test_validate_prints_warnings_and_exits_0(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    events = [{"link": "right_hand", "surface": "table_top", "t": 1.0, "type": "enter"},
              {"link": "right_hand", "surface": "table_top", "t": 1.1, "type": "leave"}]
    path = write(tmp_path, scenario_dict(events, end=2.0))
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "warning:" in out and f"{path}:" in out and "only 0.10 s" in out
