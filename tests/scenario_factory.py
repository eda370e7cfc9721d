"""Build small scenario files for tests (the tests make their own files)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import yaml

from mcret.robots import RobotState, load_robot

BASE = {
    "robot": "jvrc1",
    "backend": {"type": "kinematic"},
    "environment": {
        "floor": {"type": "plane", "surface": "ground"},
        "table": {"type": "box", "size": [0.5, 1.0, 0.04], "pose": {"xyz": [0.53, 0.0, 0.70]},
                  "surfaces": [{"name": "table_top", "face": "+z"}]},
    },
    "links": {
        "right_foot": {"contact": "ground", "track": False},
        "left_foot": {"contact": "ground", "track": False},
        "right_hand": {},
        "left_hand": {},
    },
    "init": {"start": "half_sitting", "settle": 0.0, "lift": 0.0},
    "stabilize": {"t_epsilon": 1.0, "handoff": 0.0},
}


def rest_positions() -> dict[str, list[float]]:
    """World positions of the hand surfaces at half-sitting."""
    robot = load_robot("jvrc1")
    state = RobotState(robot)
    return {name: [round(float(x), 6) for x in state.frame_pose(robot.surface(surface).frame_id).translation]
            for name, surface in (("right_hand", "RightHand"), ("left_hand", "LeftHand"))}


def scenario_dict(events: list[dict], end: float = 10.0, **overrides: object) -> dict:
    """A scenario with hands resting at half-sitting (keyframes) and the given events."""
    rest = rest_positions()
    data = {**BASE, "motion": {"type": "keyframes", "end": end,
                               "links": {n: [{"t": 0.0, "xyz": p}] for n, p in rest.items()}},
            "events": events}
    data.update(overrides)
    return data


def write(tmp_path: Path, data: dict, name: str = "scenario.yaml") -> Path:
    """Write a scenario dict as YAML and return its path."""
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def reach_table_scenario(tmp_path: Path) -> Path:
    """The right hand reaches over the table and is put on it at t = 1.5 s (kinematic backend, 2 s)."""
    events = [{"link": "right_hand", "surface": "table_top", "t": 1.5, "type": "enter"}]
    data = scenario_dict(events, end=2.0)
    rest = data["motion"]["links"]["right_hand"][0]["xyz"]
    data["motion"]["links"]["right_hand"] = [{"t": 0.0, "xyz": rest}, {"t": 1.0, "xyz": [0.38, -0.22, 0.78]},
                                             {"t": 1.5, "xyz": [0.38, -0.22, 0.72]}]
    data["stabilize"] = {"t_epsilon": 0.5, "handoff": 0.05}
    return write(tmp_path, data)


def install_example(example: Path, target: Path, dist: str) -> dict[str, str]:
    """Build and install an example package of ``examples/`` into ``target`` (as pip puts it in site-packages)
    and return an environment whose Python finds it; ``dist`` is its distribution name (with underscores)."""
    build = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                            "--target", str(target), str(example)], capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stderr
    assert list(target.glob(f"{dist}-*.dist-info/entry_points.txt"))
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(target), env.get("PYTHONPATH", "")])
    return env
