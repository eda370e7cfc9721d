"""The backend plugin API for real: the out-of-tree example package is built and installed (into a
folder on the path, as pip puts it in site-packages), found through its ``mcret.backends`` entry point
and used by ``mcret run --backend servo``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from scenario_factory import install_example, reach_table_scenario, scenario_dict, write

EXAMPLE = Path(__file__).parents[1] / "examples" / "mcret-servo-backend"


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    return install_example(EXAMPLE, tmp_path_factory.mktemp("site"), "mcret_servo_backend")


def test_out_of_tree_backend_is_discovered(installed: dict[str, str]) -> None:
    code = ("from mcret.backends.registry import available_backends, backend_factory; "
            "print(available_backends()['servo']); print(backend_factory('servo').__name__)")
    out = subprocess.run([sys.executable, "-c", code], env=installed, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["mcret_servo_backend:ServoBackend", "ServoBackend"]


def test_out_of_tree_backend_runs_a_scenario(installed: dict[str, str], tmp_path: Path) -> None:
    path = reach_table_scenario(tmp_path)
    run = subprocess.run([sys.executable, "-m", "mcret.app.cli", "run", str(path), "--backend", "servo",
                          "--out", str(tmp_path / "run"), "--quiet"], env=installed, capture_output=True, text=True,
                         timeout=300)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert run.returncode == 0, (summary.get("reason"), run.stderr[-2000:])
    assert summary["backend"] == "servo" and summary["all_events_executed"]


def test_unknown_backend_lists_the_installed_ones(installed: dict[str, str], tmp_path: Path) -> None:
    path = write(tmp_path, scenario_dict([], end=1.0))
    run = subprocess.run([sys.executable, "-m", "mcret.app.cli", "run", str(path), "--backend", "srevo",
                          "--out", str(tmp_path / "run"), "--quiet"], env=installed, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 2
    assert "closest valid names: servo" in run.stderr
