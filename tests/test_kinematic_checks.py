"""The kinematic backend as an honest pre-check: the same geometric verdicts a simulator would give."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from robot_bodies import link_body
from scenario_factory import scenario_dict, write

from mcret.app.cli import main
from mcret.backends.kinematic import GeometricContacts
from mcret.environment.scene import Scene
from mcret.robots.model import RobotModel
from mcret.robots.state import RobotState


def _run(tmp_path: Path, data: dict) -> dict:
    code = main(["run", str(write(tmp_path, data)), "--out", str(tmp_path / "run"), "--quiet"])
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    s["exit_code"] = code
    return s


def test_geometric_contacts_match_the_hull_distances(robot: RobotModel) -> None:
    """Half-sitting 2 mm up, only a box around the right hand's surface touches (the hand's hull); 1 cm lower
    the soles touch the floor too."""
    scene = Scene()
    scene.add_plane("floor", 0.0, 0.8, "ground")
    state = RobotState(robot)
    centre = state.frame_pose(robot.surface(robot.module.links_of_interest["right_hand"].surface).frame_id)
    at = tuple(centre.translation + np.array([0.0, 0.0, 0.002]))
    scene.add_box("block", (0.1, 0.1, 0.1), at, (0.0, 0.0, 0.0), 0.7, {})
    contacts = GeometricContacts(robot, scene)
    q = state.q.copy()
    q[2] += 0.002
    touching = {(c.link, c.body) for c in contacts.contacts(q)}
    assert touching == {(link_body(robot, "right_hand"), "block")}
    q[2] -= 0.012  # the soles at ~ −1 cm
    touching = {(c.link, c.body) for c in contacts.contacts(q)}
    assert {(link_body(robot, "right_foot"), "floor"), (link_body(robot, "left_foot"), "floor")} <= touching
    assert {b for _, b in touching} == {"floor", "block"}


def test_a_hand_driven_through_the_table_is_an_unwanted_contact_on_the_kinematic_backend(tmp_path: Path) -> None:
    data = scenario_dict([], end=3.0, collisions=[], self_collisions="none")
    rest = data["motion"]["links"]["right_hand"][0]["xyz"]
    data["motion"]["links"]["right_hand"] = [{"t": 0.0, "xyz": rest}, {"t": 1.0, "xyz": [0.38, -0.22, 0.85]},
                                             {"t": 2.0, "xyz": [0.38, -0.22, 0.60]}]
    s = _run(tmp_path, data)
    assert s["exit_code"] == 1 and s["reason"].startswith("unwanted collision: R_WRIST_Y_S touches table")


def test_leaning_out_of_the_support_fails_on_the_kinematic_backend(tmp_path: Path) -> None:
    """Both hands pulled 1.2 m forward: the kinematic robot leans until its CoM leaves the support polygon,
    which would be a fall in a simulator."""
    data = scenario_dict([], end=4.0)
    for name, y in (("right_hand", -0.2), ("left_hand", 0.2)):
        rest = data["motion"]["links"][name][0]["xyz"]
        data["motion"]["links"][name] = [{"t": 0.0, "xyz": rest}, {"t": 2.0, "xyz": [1.4, y, 0.9]}]
    data["gains"] = {"com": {"stiffness": 10, "weight": 10}, "track": {"stiffness": 40, "weight": 1000}}
    data["environment"] = {k: v for k, v in data["environment"].items() if k != "table"}  # (BASE is shared)
    s = _run(tmp_path, data)
    assert s["exit_code"] == 1 and s["fall"]
    assert any("outside the support" in c["message"] for c in s["conditions"]), s["conditions"]
    log = np.load(tmp_path / "run" / "log.npz")
    assert log["time"][-1] < 4.0 + 1.5
