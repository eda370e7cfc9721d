"""What a new user hits first, through the CLI: each rough edge gives a clear message and the right exit code."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from mcret.app.cli import main

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"


def test_schema_into_a_closed_pipe_is_not_a_traceback() -> None:
    """`mcret schema | head -1`: the reader leaves after one line; mcret exits 0 without a BrokenPipeError."""
    cmd = f"{sys.executable} -m mcret.app.cli schema | head -1"
    done = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, text=True, timeout=120)
    assert done.stdout.strip() == "{"
    assert "Traceback" not in done.stderr and "BrokenPipe" not in done.stderr
    assert done.returncode == 0


def test_a_nul_byte_in_yaml_names_file_line_and_column(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "nul.yaml"
    path.write_bytes(b"name: x\nrobot: jvrc1\x00\n")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}:2:13: invalid YAML: character 0x0000 is not allowed" in err


def test_validate_reports_every_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad1, bad2 = tmp_path / "a.yaml", tmp_path / "b.yaml"
    bad1.write_text("name: a\n")
    bad2.write_text("robot: [\n")
    assert main(["validate", str(bad1), str(bad2), str(SCENARIOS / "table.yaml")]) == 2
    out, err = capsys.readouterr()
    assert f"{bad1}: invalid" in out and f"{bad2}: invalid" in out and "table.yaml: ok" in out
    assert "1 of 3 scenario files valid" in out
    assert "missing required field" in err and "invalid YAML" in err


def test_a_misspelled_gain_phase_suggests_the_right_one(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = (SCENARIOS / "hands_free.yaml").read_text().replace("gains:\n", "gains:\n  trak: {stiffness: 1}\n", 1)
    path = tmp_path / "trak.yaml"
    path.write_text(text)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "gains.trak: unknown field 'trak'; closest valid names: track" in err
    assert "gains.str" not in err  # the union's other branch (a profile name) is not reported for a mapping


def test_a_motion_file_given_as_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(SCENARIOS / "motions" / "table.mvnx")]) == 2
    err = capsys.readouterr().err
    assert "this is a motion file (MVNX), not a scenario" in err and "YAML" in err
    assert main(["validate", str(SCENARIOS / "motions" / "cmu" / "14_10.bvh")]) == 2
    assert "this is a motion file (BVH)" in capsys.readouterr().err


def test_an_unknown_backend_lists_the_valid_ones(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["run", str(SCENARIOS / "hands_free.yaml"), "--backend", "foo", "--out", str(tmp_path / "r")])
    assert code == 2
    err = capsys.readouterr().err
    assert "unknown backend 'foo'; valid names:" in err
    assert "pybullet" in err and "kinematic" in err and "mcudp" in err


def test_gui_without_a_display_is_a_clear_error_and_leaves_no_running_summary(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-m", "mcret.app.cli", "run", str(SCENARIOS / "hands_free.yaml"), "--gui",
                           "--duration", "1", "--quiet", "--out", str(out)], capture_output=True, text=True,
                          env=env, timeout=300)
    assert done.returncode == 2
    assert "--gui needs a display" in done.stderr
    assert not (out / "summary.json").exists() or '"running"' not in (out / "summary.json").read_text()


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("mcret ")


def test_run_progress_into_a_file_is_plain_lines_with_eta(tmp_path: Path) -> None:
    """Off a terminal the progress is a plain line now and then (no carriage returns), with the amount, the
    percentage, the ETA and the state."""
    log = tmp_path / "stderr.txt"
    with log.open("w") as err:
        done = subprocess.run([sys.executable, "-m", "mcret.app.cli", "run", str(SCENARIOS / "real" / "cmu_14_10.yaml"),
                               "--backend", "kinematic", "--duration", "2", "--out", str(tmp_path / "run")],
                              stdout=subprocess.DEVNULL, stderr=err, timeout=300)
    assert done.returncode == 0
    text = log.read_text()
    assert "\r" not in text
    assert "cmu_14_10: " in text and " of 2 (" in text and "ETA" in text and "Track" in text
