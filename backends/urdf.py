"""Prepare a robot module's URDF for a simulator: absolute mesh paths, a negligible inertial for links that
have none (PyBullet would give each 1 kg: 77.4 kg instead of 62.4 kg for JVRC-1), and collision shapes copied
from the visual meshes of the module's ``collision_from_visual`` links."""

from __future__ import annotations

import copy
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from mcret.errors import InputError
from mcret.robots.model import RobotModel, find_mesh


def _absolute_mesh(robot: RobotModel, uri: str) -> str:
    path = find_mesh(uri, robot.urdf_path, robot.package_dirs)
    if path is None:  # the model's loading checked every mesh: only a file removed since gets here
        raise InputError(f"{robot.urdf_path}: mesh {uri} not found under {', '.join(map(str, robot.package_dirs))}")
    return str(path)


def simulator_urdf(robot: RobotModel, out_dir: Path | None = None) -> Path:
    """Write the fixed URDF to ``out_dir`` (a temporary folder by default) and return its path."""
    tree = ET.parse(robot.urdf_path)
    root = tree.getroot()
    mass = robot.module.pybullet.missing_inertial_mass
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        mesh.set("filename", _absolute_mesh(robot, name))  # the fixed URDF is written to another folder
    from_visual = set(robot.module.collision_from_visual)
    for link in root.findall("link"):
        if link.get("name") in from_visual and link.find("collision") is None:
            for visual in link.findall("visual"):
                collision = copy.deepcopy(visual)
                collision.tag = "collision"
                for material in collision.findall("material"):
                    collision.remove(material)
                link.append(collision)
        if link.find("inertial") is None:
            inertial = ET.SubElement(link, "inertial")
            ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
            ET.SubElement(inertial, "mass", value=repr(mass))
            ET.SubElement(inertial, "inertia", ixx=repr(mass * 1e-3), ixy="0", ixz="0", iyy=repr(mass * 1e-3),
                          iyz="0", izz=repr(mass * 1e-3))
    folder = Path(out_dir) if out_dir is not None else Path(tempfile.mkdtemp(prefix="mcret-urdf-"))
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{robot.name}_simulator.urdf"
    tree.write(path)
    return path
