"""Find and load robot modules by name (shipped YAML files) or by path."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from mcret.documents import yaml_source as config
from mcret.errors import UnknownNameError
from mcret.robots.model import RobotModel
from mcret.robots.module import RobotModule

_HERE = Path(__file__).parent


def available_robots() -> list[str]:
    """Names of the robot modules shipped with mcret."""
    return sorted(p.stem for p in _HERE.glob("*.yaml"))


def _module_path(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        return p
    shipped = _HERE / f"{name_or_path}.yaml"
    if not shipped.is_file():
        raise UnknownNameError("robot module", str(name_or_path), available_robots())
    return shipped


def load_robot_module(name_or_path: str | Path) -> RobotModule:
    """Read and validate a robot module (a shipped name such as ``jvrc1``, or a YAML path)."""
    return config.load(RobotModule, _module_path(name_or_path))


@lru_cache(maxsize=4)
def _cached(path: Path) -> RobotModel:
    module = config.load(RobotModule, path)
    return RobotModel(module, source_dir=path.parent)


def load_robot(name_or_path: str | Path) -> RobotModel:
    """Build (once per process, then shared) the RobotModel of a robot module."""
    return _cached(_module_path(name_or_path).resolve())
