"""Robot modules (issue 15): every shipped module loads, stands in PyBullet and matches its URDF; a module with
an error gets a message naming the field."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml

from mcret.app.cli import main
from mcret.errors import InputError
from mcret.robots import RobotModel, RobotState
from mcret.robots.loader import load_robot_module
from mcret.robots.model import RobotModel as Model


def test_the_robot_check_stands_the_reference_posture(robot: RobotModel, capsys: pytest.CaptureFixture[str]) -> None:
    """`mcret robot check`: PyBullet's mass equals Pinocchio's after the module's fixes, the reference posture
    stands on its soles (inside the support polygon, no other link on the floor) for 2 s, exit 0."""
    assert main(["robot", "check", robot.name, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["problems"] == []
    assert report["simulator_mass"] == pytest.approx(robot.mass, abs=1e-3)
    assert sorted(report["standing"]) == ["LeftSole", "RightSole"]
    assert report["com_margin"] > 0.03 and report["min_margin"] > 0.03
    assert report["tilt"] < 5.0 and report["other_contacts"] == []
    assert sum(report["link_masses"].values()) == pytest.approx(robot.mass)


def test_torque_and_velocity_limits_come_from_the_module_or_the_urdf(robot: RobotModel) -> None:
    """Without a `torque_limits:` block the URDF's effort limits are the bounds (G1); velocity bounds are always
    the URDF's."""
    root = ET.parse(robot.urdf_path).getroot()
    limits = {j.get("name"): j.find("limit") for j in root.findall("joint") if j.find("limit") is not None}
    spec = robot.module.torque_limits
    for name in robot.joint_names:
        urdf = limits[name]
        assert robot.v_max[6 + robot.joint_index(name)] == pytest.approx(float(urdf.get("velocity")))
        expected = float(urdf.get("effort")) if spec is None else spec.joints.get(name, spec.default)
        assert robot.tau_max[robot.joint_index(name)] == pytest.approx(expected)


def test_the_soles_lie_on_the_floor_at_the_reference_posture(robot: RobotModel) -> None:
    """The module's base height puts both soles flat at z = 0 (within 1.5 mm, the figure its comment gives)."""
    state = RobotState(robot)
    for name in ("RightSole", "LeftSole"):
        pose = state.frame_pose(robot.surface(name).frame_id)
        assert abs(pose.translation[2]) < 1.5e-3
        assert pose.rotation[2] @ np.array([0.0, 0.0, -1.0]) > np.cos(np.radians(2.0))


def _broken(tmp_path: Path, robot: RobotModel, change) -> Path:  # type: ignore[no-untyped-def]
    data = yaml.safe_load((Path(__file__).parents[1] / "robots" / f"{robot.name}.yaml").read_text())
    if data["urdf"].get("package") or data["urdf"].get("distribution"):
        data["urdf"] = {"path": str(robot.urdf_path)}
    change(data)
    path = tmp_path / f"{robot.name}_broken.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _load(path: Path) -> Model:
    return Model(load_robot_module(path), source_dir=path.parent)


def test_an_unknown_link_is_named(tmp_path: Path, robot: RobotModel) -> None:
    def change(d: dict) -> None:
        d["links_of_interest"]["right_hand"]["frame"] = "right_hnad"

    with pytest.raises(InputError, match="unknown frame 'right_hnad'"):
        _load(_broken(tmp_path, robot, change))


def test_a_surface_off_its_link_is_named(tmp_path: Path, robot: RobotModel) -> None:
    """A hand surface moved 5 cm out along its normal: refused, naming the surface's field and the distance."""
    def change(d: dict) -> None:
        spec = d["surfaces"]["RightHand"]
        spec["center"] = [c + 0.05 * n for c, n in zip(spec["center"], spec["normal"], strict=True)]

    with pytest.raises(InputError, match=r"surfaces\.RightHand\.center lies \d+\.\d mm (outside|inside) the collision"):
        _load(_broken(tmp_path, robot, change))


def test_a_missing_mesh_is_named(tmp_path: Path, robot: RobotModel) -> None:
    """A URDF whose mesh file is not there: the link and the mesh are named (not Pinocchio's exception)."""
    tree = ET.parse(robot.urdf_path)
    mesh = next(tree.getroot().iter("mesh"))
    mesh.set("filename", mesh.get("filename", "").replace(".", "_missing.", 1) if "package://" not in
             mesh.get("filename", "") else mesh.get("filename", "") + ".missing")
    urdf = tmp_path / "robot.urdf"
    tree.write(urdf)
    path = tmp_path / "robot.yaml"
    data = yaml.safe_load((Path(__file__).parents[1] / "robots" / f"{robot.name}.yaml").read_text())
    data["urdf"] = {"path": str(urdf)}
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(InputError, match=r"names the mesh .*which is not there"):
        _load(path)


def test_a_missing_extra_names_the_extra() -> None:
    """A distribution that is not installed: the message names the extra that installs it."""
    from mcret.robots.module import UrdfSource

    source = UrdfSource(distribution="no-such-robot-data", extra="nosuch", path="robot.urdf")
    with pytest.raises(InputError, match=r'pip install "mcret\[nosuch\]"'):
        source.resolve()
