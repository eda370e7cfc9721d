"""The state plugin API for real: the out-of-tree example package is built and installed (into a folder on
the path, as pip puts it in site-packages), found through its ``mcret.states`` entry point and run from a
scenario's ``states:`` block; an unknown ``base`` lists the installed state types."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from scenario_factory import install_example, scenario_dict, write

EXAMPLE = Path(__file__).parents[1] / "examples" / "mcret-wave-state"


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    return install_example(EXAMPLE, tmp_path_factory.mktemp("site"), "mcret_wave_state")


def _scenario(tmp_path: Path, base: str) -> Path:
    states = {"Greet": {"base": base, "joint": "R_SHOULDER_R", "amplitude": 0.3, "period": 0.5, "cycles": 2}}
    rows = [["Init", "initialized", "Greet"], ["Greet", "done", "Track", "start_clock"]]
    return write(tmp_path, scenario_dict([], end=1.0, states=states, transitions=rows))


def test_the_plugin_state_runs_in_a_scenario(installed: dict[str, str], tmp_path: Path) -> None:
    run = subprocess.run([sys.executable, "-m", "mcret.app.cli", "run", str(_scenario(tmp_path, "Wave")),
                          "--out", str(tmp_path / "run"), "--quiet"], env=installed, capture_output=True, text=True,
                         timeout=300)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert run.returncode == 0, (summary.get("reason"), run.stderr[-2000:])
    assert summary["states_visited"] == ["Init", "Greet", "Track", "Done"]


def test_an_unknown_base_lists_the_installed_state_types(installed: dict[str, str], tmp_path: Path) -> None:
    run = subprocess.run([sys.executable, "-m", "mcret.app.cli", "validate", str(_scenario(tmp_path, "Wav"))],
                         env=installed, capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    assert "unknown state type 'Wav'; installed state types: Init, Track, Stabilize, Release, Done, Failed, " \
           "Hold, Posture, Wave" in run.stderr
    assert "closest valid names: Wave" in run.stderr and "Traceback" not in run.stderr
