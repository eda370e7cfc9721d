"""mcret batch: every recording of the repository plus a corrupted file and a motion whose scenario fails,
through the CLI; resume; the robot-motion files against the run logs; the same batch on a local Ray cluster."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import numpy as np
import pytest

from mcret.app.cli import main
from mcret.robots import RobotState, load_robot

ROOT = Path(__file__).resolve().parents[1]
TEMPLATE = ROOT / "scenarios" / "batch" / "standing.yaml"
RECORDINGS = ROOT / "scenarios" / "batch" / "recordings.yaml"


def _bad_inputs(tmp_path: Path) -> Path:
    """A manifest of one corrupted BVH and one clip whose scenario fails (the robot is required to stand 2 m
    high: a fall at once)."""
    good = (ROOT / "scenarios" / "motions" / "cmu" / "14_10.bvh").read_text()
    corrupted = tmp_path / "corrupted.bvh"
    corrupted.write_text(good[: len(good) // 3] + "\n1.0 2.0 not-a-number\n")  # cut mid-frame
    manifest = tmp_path / "bad.yaml"
    manifest.write_text(f"""items:
  - motion: {corrupted}
  - motion: {ROOT / "scenarios" / "motions" / "cmu" / "14_36.bvh"}
    name: falls
    overrides: {{failure: {{base_height_min: 2.0}}}}
""")
    return manifest


def _index(out: Path) -> dict[str, dict[str, str]]:
    with (out / "index.csv").open() as f:
        return {row["name"]: row for row in csv.DictReader(f)}


@pytest.fixture(scope="module")
def batch(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, Path]:
    tmp = tmp_path_factory.mktemp("batch")
    manifest = _bad_inputs(tmp)
    out = tmp / "out"
    code = main(["batch", str(TEMPLATE), str(RECORDINGS), str(manifest), "--out", str(out), "--backend",
                 "kinematic", "--workers", "2", "--quiet"])
    return out, code, manifest


def test_every_good_item_done_the_bad_ones_listed_with_their_reasons(batch: tuple[Path, int, Path]) -> None:
    out, code, _ = batch
    assert code == 1  # some failed
    index = _index(out)
    assert len(index) == 10
    good = [n for n in index if n not in ("corrupted", "falls")]
    assert all(index[n]["result"] == "success" and index[n]["exit_code"] == "0" for n in good), index
    assert index["corrupted"]["result"] == "bad_input" and index["corrupted"]["exit_code"] == "2"
    assert "corrupted.bvh" in index["corrupted"]["reason"] and "frame" in index["corrupted"]["reason"]
    assert index["falls"]["result"] == "failed" and index["falls"]["exit_code"] == "1"
    assert "fall" in index["falls"]["reason"]
    for name in good:  # the index holds what each item's own run folder says
        item = json.loads((out / "items" / name / "item.json").read_text())
        summary = json.loads((out / "items" / name / "run" / "summary.json").read_text())
        assert summary["result"] == "success"
        assert float(index[name]["right_hand_rms_mm"]) == pytest.approx(
            1000 * summary["metrics"]["tracking"]["right_hand"]["rms_m"])
        assert int(index[name]["frames"]) == item["frames"] > 100
    batch_summary = json.loads((out / "batch.json").read_text())
    assert batch_summary["items"] == 10 and batch_summary["failed"] == 2


def test_resume_runs_nothing_already_done(batch: tuple[Path, int, Path]) -> None:
    out, _, manifest = batch
    before = {n: (out / "items" / n / "item.json").stat().st_mtime_ns for n in _index(out)}
    code = main(["batch", str(TEMPLATE), str(RECORDINGS), str(manifest), "--out", str(out), "--backend",
                 "kinematic", "--resume", "--quiet"])
    assert code == 1  # the failed items stay failed (same inputs, same verdict)
    after = {n: (out / "items" / n / "item.json").stat().st_mtime_ns for n in _index(out)}
    assert after == before
    assert json.loads((out / "batch.json").read_text())["skipped_resumed"] == 10


def test_robot_motion_files_replay_within_limits_and_with_the_logged_contacts(batch: tuple[Path, int, Path]) -> None:
    """Five lines of numpy load a file; replayed through the robot model its joints stay in their limits, its
    feet stay on the ground while flagged in contact, and the flags are the run log's."""
    out, _, _ = batch
    item = out / "items" / "14_10"
    data = np.load(item / "robot_motion.npz")
    fps, q, root_pos, root_quat = float(data["fps"]), data["joint_pos"], data["root_pos"], data["root_quat"]
    assert fps == pytest.approx(120.0, rel=1e-4) and q.shape[0] == data["time"].size > 600  # the BVH's own rate
    robot = load_robot(str(data["robot"]))
    assert list(data["joint_names"]) == robot.joint_names
    assert np.all(q >= robot.q_min[7:] - 1e-6) and np.all(q <= robot.q_max[7:] + 1e-6)
    state = RobotState(robot)
    links = list(data["link_names"])
    sole = {"right_foot": robot.surface("RightSole").frame_id, "left_foot": robot.surface("LeftSole").frame_id}
    for k in range(0, q.shape[0], 20):
        state.update(np.concatenate([root_pos[k], root_quat[k], q[k]]), np.zeros(robot.nv))
        for link, fid in sole.items():
            if data["contact"][k, links.index(link)]:
                assert abs(state.frame_position(fid)[2]) < 0.01
    log = np.load(item / "run" / "log.npz")
    running = (log["state"] != list(log["state_names"]).index("Init")) & (log["on_lifter"] == 0)
    t_log = log["time"][running] - log["time"][running][0]
    rows = np.clip(np.searchsorted(t_log, data["time"] + 1e-9, side="right") - 1, 0, t_log.size - 1)
    np.testing.assert_array_equal(data["contact"], log["in_contact"][running][rows].astype(bool))


def test_the_same_batch_on_a_local_ray_cluster(batch: tuple[Path, int, Path], tmp_path: Path) -> None:
    pytest.importorskip("ray", reason='Ray is not installed (pip install "mcret[ray]")')
    out_local, _, manifest = batch
    out = tmp_path / "ray"
    code = main(["batch", str(TEMPLATE), str(RECORDINGS), str(manifest), "--out", str(out), "--backend",
                 "kinematic", "--ray", "auto", "--workers", "2", "--quiet"])
    assert code == 1
    local, remote = _index(out_local), _index(out)
    assert {n: r["result"] for n, r in local.items()} == {n: r["result"] for n, r in remote.items()}
    # the same figures within solver noise (Ray's workers run BLAS on one thread: other rounding, which a
    # run's many ticks amplify to ~1e-4 here)
    for name, row in local.items():
        if row["result"] == "success":
            assert float(remote[name]["right_hand_rms_mm"]) == pytest.approx(float(row["right_hand_rms_mm"]),
                                                                              rel=1e-2)
            assert remote[name]["frames"] == row["frames"]


def test_bad_batch_input_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["batch", str(tmp_path / "missing.yaml"), "x.bvh", "--out", str(tmp_path / "o")]) == 2
    assert "missing.yaml" in capsys.readouterr().err
    os.environ.pop("MCRET_NOTHING", None)


def test_a_pybullet_batch_runs_at_the_control_rate(tmp_path: Path) -> None:
    """The dynamic batch: the template's backend (PyBullet) and control period; the robot motion is still
    written at the motion's frame rate."""
    out = tmp_path / "pb"
    code = main(["batch", str(TEMPLATE), str(ROOT / "scenarios" / "motions" / "cmu" / "82_17.bvh"), "--out", str(out),
                 "--backend", "pybullet", "--quiet"])
    assert code == 0
    run = out / "items" / "82_17" / "run"
    summary = json.loads((run / "summary.json").read_text())
    assert summary["backend"] == "pybullet" and summary["result"] == "success"
    log = np.load(run / "log.npz")
    assert np.median(np.diff(log["time"])) == pytest.approx(0.005)
    data = np.load(out / "items" / "82_17" / "robot_motion.npz")
    assert float(data["fps"]) == pytest.approx(120.0, rel=1e-4) and data["joint_pos"].shape[0] > 600
