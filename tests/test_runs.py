"""End-to-end runs through the CLI: the table scenario on PyBullet, and the kinematic backend."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from conftest import g1_missing
from scenario_factory import reach_table_scenario, scenario_dict, write

from mcret.app.cli import main
from mcret.backends.registry import available_backends, make_backend
from mcret.environment.scene import Scene
from mcret.errors import UnknownNameError
from mcret.robots import RobotModel, load_robot

TABLE = Path(__file__).parents[1] / "scenarios" / "table.yaml"

# The full scenario runs on PyBullet (10–25 s each) are opt-in, so the default suite stays deterministic:
# MCRET_SCENARIO_RUNS=1 python -m pytest tests/test_runs.py. Measured on this machine (session 2): table.yaml
# 15 of 15 runs at its 200 Hz physics step and 12 of 12 at 1 kHz; runs are not bit-reproducible (the
# simulator and solver round differently from run to run), so a rare failure cannot be excluded.
scenario_runs = pytest.mark.skipif(os.environ.get("MCRET_SCENARIO_RUNS") != "1",
                                   reason="full PyBullet scenario runs are opt-in: set MCRET_SCENARIO_RUNS=1")
SIX = [("right_hand", "enter"), ("right_hand", "leave"), ("right_hand", "enter"), ("left_hand", "enter"),
       ("left_hand", "leave"), ("right_hand", "leave")]


def _summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


G1 = pytest.mark.skipif(g1_missing() is not None, reason=str(g1_missing()))


@scenario_runs
@pytest.mark.parametrize("name", ["table", "table_keyframes", pytest.param("g1/table", marks=G1)])
def test_table_scenario_on_pybullet(tmp_path: Path, name: str) -> None:
    """Acceptance (issues 3–5): all 6 events in order, no fall, no self-collision, no unwanted robot–table
    contact; placement ≤ 1 cm and 5°, hand RMS ≤ 3 cm in free phases, foot slip ≤ 5 mm, CoM inside the
    support at every tick, no QP failure."""
    code = main(["run", str(TABLE.parent / f"{name}.yaml"), "--out", str(tmp_path / "run"), "--quiet"])
    s = _summary(tmp_path / "run")
    assert code == 0, s["reason"]
    assert s["result"] == "success" and s["backend"] == "pybullet"
    assert s["all_events_executed"] and [(e["link"], e["type"]) for e in s["events_executed"]] == SIX
    assert not s["fall"] and s["unwanted_contact_count"] == 0
    assert s["min_self_collision_distance_m"] > 0
    assert s["qp_softened_ticks"] == 0 and s["qp_held_ticks"] == 0
    for e in s["events_executed"]:
        if e["type"] == "enter":
            assert e["placement_error_m"] <= 0.01 and e["placement_angle_deg"] <= 5.0
    m = s["metrics"]
    assert all(t["rms_m"] <= 0.03 for t in m["tracking"].values())
    assert m["slip_m"]["right_foot"] <= 0.005 and m["slip_m"]["left_foot"] <= 0.005
    assert m["com_margin"]["ticks_outside"] == 0 and m["com_margin"]["min_m"] > 0
    if name != "table_keyframes":  # whole-body tracking (issue 13): torso, head within 10°, free upper arms 15°
        seg = m["segments"]
        assert seg["torso"]["all_rms_deg"] <= 10 and seg.get("head", {"all_rms_deg": 0})["all_rms_deg"] <= 10
        assert seg["right_upper_arm"]["tracked_rms_deg"] <= 15 and seg["left_upper_arm"]["tracked_rms_deg"] <= 15
    log = np.load(tmp_path / "run" / "log.npz")
    assert len(log["time"]) == s["ticks"]
    # the simulator carried the robot: feet forces sum to its weight while standing still at the end
    weight = load_robot(s["robot"]).mass * 9.81
    assert abs(log["sim_normal_force"][-1].sum() - weight) < 0.1 * weight


@scenario_runs
def test_a_hold_inserted_between_init_and_track(tmp_path: Path) -> None:
    """Issue 14: table.yaml's content with a 1 s Hold state between Init and Track: the same 6 events."""
    data = yaml.safe_load(TABLE.read_text())
    data["motion"]["file"] = str(TABLE.parent / data["motion"]["file"])
    data["states"] = {"Rest": {"base": "Hold", "duration": 1.0}}
    data["transitions"] = [["Init", "initialized", "Rest"], ["Rest", "done", "Track", "start_clock"]]
    path = tmp_path / "table_hold.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    code = main(["run", str(path), "--out", str(tmp_path / "run"), "--quiet"])
    s = _summary(tmp_path / "run")
    assert code == 0, s["reason"]
    assert s["states_visited"][:3] == ["Init", "Rest", "Track"]
    assert s["all_events_executed"] and [(e["link"], e["type"]) for e in s["events_executed"]] == SIX


@scenario_runs
def test_hands_free_in_real_time(tmp_path: Path) -> None:
    """Experiment 1 paced in real time: it keeps up, tracks, balances, no contact change."""
    code = main(["run", str(TABLE.parent / "hands_free.yaml"), "--realtime", "--out", str(tmp_path / "run"),
                 "--quiet"])
    s = _summary(tmp_path / "run")
    assert code == 0, s["reason"]
    assert s["realtime"]["paced"] and s["realtime"]["late_ticks"] <= 0.01 * s["ticks"]
    assert 0.97 <= s["real_time_factor"] <= 1.03
    m = s["metrics"]
    assert all(t["rms_m"] <= 0.03 for t in m["tracking"].values()) and m["com_margin"]["ticks_outside"] == 0
    assert s["unwanted_contact_count"] == 0 and s["min_self_collision_distance_m"] > 0


@scenario_runs
@G1
def test_g1_hands_free_on_pybullet(tmp_path: Path) -> None:
    """Issue 15: the G1 module's hands_free (the same recording and gains as JVRC-1's): Done, hands RMS ≤ 3 cm, CoM
    inside the support every tick, no unwanted contact, no self-collision, torso within 10°."""
    code = main(["run", str(TABLE.parent / "g1" / "hands_free.yaml"), "--out", str(tmp_path / "run"), "--quiet"])
    s = _summary(tmp_path / "run")
    assert code == 0, s["reason"]
    assert s["robot"] == "g1" and not s["fall"]
    m = s["metrics"]
    assert all(t["rms_m"] <= 0.03 for t in m["tracking"].values()) and m["com_margin"]["ticks_outside"] == 0
    assert s["unwanted_contact_count"] == 0 and s["min_self_collision_distance_m"] > 0
    assert m["segments"]["torso"]["all_rms_deg"] <= 10


@scenario_runs
def test_scenario_written_from_the_guide_runs(tmp_path: Path) -> None:
    """Another table height and position, left hand first, a named gain profile: no code involved."""
    path = TABLE.parent / "table_low_left_first.yaml"
    code = main(["run", str(path), "--out", str(tmp_path / "run"), "--quiet"])
    s = _summary(tmp_path / "run")
    assert code == 0, s["reason"]
    assert s["all_events_executed"] and not s["fall"] and s["unwanted_contact_count"] == 0


@pytest.fixture(scope="module")
def kinematic_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short run on the kinematic backend: the right hand reaches the table and is put on it."""
    tmp_path = tmp_path_factory.mktemp("kinematic")
    path = reach_table_scenario(tmp_path)
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--quiet"]) == 0
    return tmp_path / "run"


def test_kinematic_backend_run_and_run_folder(kinematic_run: Path) -> None:
    s = _summary(kinematic_run)
    assert s["result"] == "success", s["reason"]
    assert s["backend"] == "kinematic" and s["all_events_executed"]
    assert (kinematic_run / "scenario.yaml").is_file()
    m = s["metrics"]
    assert m["com_margin"]["ticks_outside"] == 0 and m["com_margin"]["min_m"] > 0.02
    assert m["slip_m"]["right_foot"] < 1e-3  # the kinematic backend integrates exactly: feet do not move
    assert set(m["tracking"]) == {"right_hand", "left_hand"}


def test_report_figures_page_and_video(kinematic_run: Path, tmp_path: Path) -> None:
    from PIL import Image

    gif = tmp_path / "replay.gif"
    assert main(["report", str(kinematic_run), "--video", str(gif)]) == 0
    for name in ("hands", "com_margin", "contact_forces", "task_errors", "timing"):
        png = kinematic_run / f"{name}.png"
        with Image.open(png) as im:
            assert im.format == "PNG" and im.size[0] >= 600
        assert f'src="{name}.png"' in (kinematic_run / "report.html").read_text()
    duration = _summary(kinematic_run)["control_time_s"]
    with Image.open(gif) as im:
        assert abs(im.n_frames - duration * 30) <= 2
        im.seek(0)
        first = np.asarray(im.convert("RGB"), dtype=float)
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("RGB"), dtype=float)
    assert np.abs(first - last).mean() > 0.5  # the robot moved between the first and last frame


def test_report_video_is_an_mp4_linked_from_the_page_wherever_it_is(kinematic_run: Path, tmp_path: Path) -> None:
    """The default video format: an MP4 container (ftyp box) of H.264 frames, one per 1/30 s of the run, and the
    HTML page links it by its path relative to the run folder even outside it."""
    import imageio_ffmpeg

    out = tmp_path / "elsewhere" / "replay.mp4"
    assert main(["report", str(kinematic_run), "--video", str(out)]) == 0
    head = out.read_bytes()[:12]
    assert head[4:8] == b"ftyp"  # ISO base media file (MP4)
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(out))
    duration = _summary(kinematic_run)["control_time_s"]
    assert abs(frames - duration * 30) <= 2
    page = (kinematic_run / "report.html").read_text()
    rel = os.path.relpath(out, kinematic_run)
    assert f'<video controls loop src="{rel}">' in page and (kinematic_run / rel).resolve() == out.resolve()
    assert main(["report", str(kinematic_run), "--video", str(tmp_path / "replay.avi")]) == 2


def test_report_of_a_folder_that_is_not_a_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["report", str(tmp_path)]) == 2
    assert "not a run folder (missing summary.json, log.npz, scenario.yaml)" in capsys.readouterr().err


def test_failed_run_writes_its_reason(tmp_path: Path) -> None:
    """An unreachable contact: the run fails (exit 1) and the folder says why."""
    events = [{"link": "right_hand", "surface": "table_top", "t": 0.5, "type": "enter"}]
    data = scenario_dict(events, end=1.0, stabilize={"t_epsilon": 0.3, "completion": {"timeout": 0.2}})
    data["environment"]["table"]["pose"] = {"xyz": [2.0, 0.0, 0.70]}  # far out of reach
    code = main(["run", str(write(tmp_path, data)), "--out", str(tmp_path / "run"), "--quiet"])
    s = _summary(tmp_path / "run")
    assert code == 1
    assert s["result"] == "failed" and "not positioned" in s["reason"]
    assert (tmp_path / "run" / "log.npz").is_file()


def test_pybullet_state_round_trip_and_mass(robot: RobotModel) -> None:
    """Pinocchio ↔ PyBullet conversion of q and v (base frame conventions) is exact; masses agree."""
    scene = Scene()
    scene.add_plane("floor", 0.0, 0.8, "ground")
    backend = make_backend("pybullet")
    backend.connect(robot, scene, robot.half_sitting(), 0.005)
    try:
        rng = np.random.default_rng(1)
        q = robot.half_sitting()
        q[:3] = [0.1, 0.2, 1.5]
        q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(np.array([0.1, -0.2, 0.3]))).coeffs()
        q[7:] += 0.1 * rng.standard_normal(robot.na)
        v = rng.standard_normal(robot.nv)
        backend.hold(q, v)
        state = backend.read()
        np.testing.assert_allclose(state.q, q, atol=1e-12)
        np.testing.assert_allclose(state.v, v, atol=1e-12)
        p = backend.p
        mass = sum(p.getDynamicsInfo(backend.body, i, physicsClientId=backend.client)[0]
                   for i in range(-1, p.getNumJoints(backend.body, physicsClientId=backend.client)))
        assert mass == pytest.approx(robot.mass, abs=1e-3)
    finally:
        backend.close()


def test_backend_registry() -> None:
    assert {"kinematic", "pybullet"} <= set(available_backends())
    with pytest.raises(UnknownNameError, match="closest valid names: pybullet"):
        make_backend("pybulet")


@scenario_runs
def test_one_hand_table_without_a_collision_list_on_pybullet(tmp_path: Path) -> None:
    """A hand-written one-hand table scenario with no `collisions:` block (collisions: auto): both events,
    no fall, no unwanted contact, placement ≤ 1 cm / 5°."""
    path = TABLE.parent / "one_hand_table.yaml"
    assert "collisions" not in path.read_text().split("# every robot")[1].split("\n", 1)[1]
    code = main(["run", str(path), "--out", str(tmp_path / "run"), "--quiet"])
    s = _summary(tmp_path / "run")
    assert code == 0, s["reason"]
    assert s["all_events_executed"] and not s["fall"] and s["unwanted_contact_count"] == 0
    enter = s["events_executed"][0]
    assert enter["placement_error_m"] <= 0.01 and enter["placement_angle_deg"] <= 5.0


REAL = sorted((TABLE.parent / "real").glob("*.yaml"))
# clips whose person moves a hand faster than the robot's arm can in the first second (the shoulders at their
# velocity and position limits; with whole-body tracking the arm's direction tasks share the arm too), so the
# hand lags its reference by more than the 2 cm goal; strict: the test fails as soon as one meets it
TOO_FAST = {"cmu_14_10": "the right hand rises 1 m in 0.5 s; R_SHOULDER_P saturates at 8.9 rad/s (lag 36 mm)",
            "cmu_79_09": "both hands rise at 1.5 m/s at 0.75-1 s; shoulders at their limits (lag 28-33 mm)"}


@scenario_runs
@pytest.mark.parametrize("path", REAL, ids=[p.stem for p in REAL])
def test_real_recordings_run_to_done_on_pybullet(tmp_path: Path, path: Path, request: pytest.FixtureRequest) -> None:
    """Every real-recording scenario (untuned): Done, no fall, no unwanted contact; every link within 2 cm of
    its blended reference from the start of tracking to 1 s after it (the goal of issue 12)."""
    code = main(["run", str(path), "--out", str(tmp_path / "run"), "--quiet"])
    s = _summary(tmp_path / "run")
    assert code == 0, s["reason"]
    assert s["final_state"] == "Done" and not s["fall"] and s["unwanted_contact_count"] == 0
    if path.stem in TOO_FAST:
        request.applymarker(pytest.mark.xfail(reason=TOO_FAST[path.stem], strict=True))
    assert all(d <= 0.02 for d in s["metrics"]["init"]["start_deviation_max_m"].values()), \
        s["metrics"]["init"]["start_deviation_max_m"]


def test_fig4_draws_each_links_own_events_and_the_put_down() -> None:
    """Each hand's subplot shows that hand's contact changes only, and the put-down is marked."""
    from mcret.app.report import _events, _put_down

    class Axes:
        def __init__(self) -> None:
            self.lines: list[float] = []

        def axvline(self, x: float, **_: object) -> None:
            self.lines.append(x)

        def annotate(self, *_: object, **__: object) -> None:
            pass

    summary = {"events_executed": [{"link": "right_hand", "type": "enter", "control_time": 1.0},
                                   {"link": "left_hand", "type": "enter", "control_time": 2.0},
                                   {"link": "right_hand", "type": "leave", "control_time": 3.0}]}
    right, left, every = Axes(), Axes(), Axes()
    _events(right, summary, "right_hand")
    _events(left, summary, "left_hand")
    _events(every, summary)
    assert right.lines == [1.0, 3.0] and left.lines == [2.0] and every.lines == [1.0, 2.0, 3.0]
    marks = Axes()
    _put_down(marks, np.arange(6) * 0.5, {"on_lifter": np.array([1, 1, 1, 0, 0, 0])})
    assert marks.lines == [1.5]
