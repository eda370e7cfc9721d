"""The demo motion generator, the MVNX/BVH writers, the human→robot mapping, Savitzky–Golay references
and the offline contact-event extraction."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from mcret.app.cli import main
from mcret.environment.scene import Scene
from mcret.motion import demo
from mcret.motion.events import extract_events
from mcret.motion.files import read_motion
from mcret.motion.mapping import SmoothingSpec, auto_scale, point_trajectory, resolve_point, smooth
from mcret.robots import load_robot
from mcret.robots.model import RobotModel
from mcret.scenario.loader import load_scenario, motion_references, robot_base_and_sole

REPO = Path(__file__).parents[1]
HANDS = {"right_hand": ("RightHand", "pRightHandPalm"), "left_hand": ("LeftHand", "pLeftHandPalm")}


@pytest.fixture(scope="module")
def placement() -> demo.Placement:
    base, sole = robot_base_and_sole(load_robot("jvrc1"))
    return demo.placement(base, sole)


@pytest.fixture(scope="module")
def table(placement: demo.Placement) -> demo.DemoMotion:
    return demo.table_motion(placement)


@pytest.fixture(scope="module")
def table_files(table: demo.DemoMotion, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    return demo.write_demo(table, tmp_path_factory.mktemp("demo"))


def test_mvnx_and_bvh_of_one_motion_read_back_the_same(table: demo.DemoMotion,
                                                       table_files: tuple[Path, Path]) -> None:
    mvnx, bvh = (read_motion(table_files[0]), read_motion(table_files[1], units="cm", up="y"))
    assert mvnx.segments == list(table.skeleton.names)
    order = [bvh.index(name) for name in mvnx.segments]  # BVH lists joints depth first
    assert mvnx.times.shape == bvh.times.shape == (table.positions.shape[0],)
    assert np.abs(mvnx.positions - bvh.positions[:, order]).max() < 1e-3
    assert np.abs(mvnx.positions - table.positions).max() < 1e-5  # what the generator computed
    dots = np.abs(np.einsum("tsi,tsi->ts", mvnx.orientations, bvh.orientations[:, order]))
    assert dots.min() > 1 - 1e-8
    assert mvnx.points["RightHand"]["pRightHandPalm"] == pytest.approx([0.0, -demo.PALM, 0.0])


def test_committed_demo_files_are_the_generators_output(table: demo.DemoMotion, placement: demo.Placement) -> None:
    """scenarios/motions holds what ``mcret demo-motions`` writes (regenerate them after changing it)."""
    committed = read_motion(REPO / "scenarios" / "motions" / "table.mvnx")
    assert np.abs(committed.positions - table.positions).max() < 2e-6
    free = read_motion(REPO / "scenarios" / "motions" / "hands_free.bvh", units="cm", up="y")
    generated = demo.hands_free_motion(placement)
    order = [free.index(n) for n in generated.skeleton.names]
    assert np.abs(free.positions[:, order] - generated.positions).max() < 2e-6


def test_demo_skeleton_is_rigid_and_feet_stay_put(table: demo.DemoMotion) -> None:
    sk = table.skeleton
    for i, parent in enumerate(sk.parents):
        if parent >= 0:
            lengths = np.linalg.norm(table.positions[:, i] - table.positions[:, parent], axis=1)
            assert np.ptp(lengths) < 1e-9 and lengths[0] == pytest.approx(np.linalg.norm(sk.offsets[i]))
    for foot in ("RightFoot", "LeftFoot", "RightToe", "LeftToe"):
        k = sk.index(foot)
        assert np.ptp(table.positions[:, k], axis=0).max() < 1e-9


def test_hands_rest_still_on_the_table_between_their_events(table: demo.DemoMotion,
                                                            table_files: tuple[Path, Path]) -> None:
    motion = read_motion(table_files[0])
    top = table.recording["table"]  # type: ignore[index]
    height = top["pose"]["xyz"][2] + top["size"][2] / 2  # type: ignore[index]
    truth = table.events
    for segment, point in HANDS.values():
        palm = point_trajectory(motion, resolve_point(motion, segment, point))
        mine = [e for e in truth if e["segment"] == segment]
        for enter, leave in zip(mine[::2], mine[1::2], strict=True):
            inside = (motion.times >= float(enter["t"]) + 0.02) & (motion.times <= float(leave["t"]) - 0.02)
            assert np.abs(palm[inside, 2] - height).max() < 2e-4  # touching the top (rounded file values)
            assert np.ptp(palm[inside], axis=0).max() < 1e-4  # and still
        # touches down and lifts off moving: a sharp event time
        speed = np.linalg.norm(np.diff(palm, axis=0), axis=1) * motion.rate
        for e in mine:
            k = round(float(e["t"]) * motion.rate)
            assert speed[k - 3 if e["type"] == "enter" else k + 2] > 0.05


def test_auto_scale_and_mapping_invert_the_generators_plan(table_files: tuple[Path, Path],
                                                           placement: demo.Placement) -> None:
    """The demo is planned in the robot's world and mapped into the human's; the scenario's mapping
    (scale auto) must bring the palm paths back onto the plan: rest, above the table, on the table."""
    loaded = load_scenario(REPO / "scenarios" / "table.yaml")
    loaded.motion = read_motion(table_files[0])
    robot = RobotModel(loaded.robot_module)
    base, sole = robot_base_and_sole(robot)
    assert auto_scale(loaded.motion, "Pelvis", base[2] - sole) == pytest.approx(
        (base[2] - sole) / loaded.motion.positions[0, 0, 2])
    refs = motion_references(loaded, robot)
    checks = {0.5: demo.REST["RightHand"], 2.5: (0.38, -0.22, 0.80), 4.2: (0.38, -0.22, demo.TABLE_TOP),
              12.2: (0.38, 0.22, demo.TABLE_TOP)}
    for t, expected in checks.items():
        link = "left_hand" if expected[1] > 0 else "right_hand"
        p, v, _ = refs.sample(link, t)
        assert p == pytest.approx(expected, abs=2e-3), (t, link)
        if t in (0.5, 4.2, 12.2):
            assert np.linalg.norm(v) < 0.01


def test_savitzky_golay_derivatives_match_the_analytic_ones() -> None:
    rate = 100.0
    t = np.arange(0, 3, 1 / rate)
    x = np.column_stack([np.sin(2 * t), 0.3 * t**2, np.cos(t)])
    p, v, a = smooth(x, rate, SmoothingSpec(window=0.21, order=4))
    inner = slice(20, -20)
    assert np.abs(p - x)[inner].max() < 1e-5
    assert np.abs(v - np.column_stack([2 * np.cos(2 * t), 0.6 * t, -np.sin(t)]))[inner].max() < 1e-3
    assert np.abs(a - np.column_stack([-4 * np.sin(2 * t), 0.6 + 0 * t, -np.cos(t)]))[inner].max() < 2e-2


def _surfaces(table: demo.DemoMotion) -> dict:
    rec = table.recording["table"]  # type: ignore[index]
    scene = Scene()
    scene.add_box("table", tuple(rec["size"]), tuple(rec["pose"]["xyz"]), (0.0, 0.0, 0.0), 0.7,  # type: ignore[index]
                  {"table_top": "+z"})
    return dict(scene.surfaces)


@pytest.mark.parametrize("noise_seed", [None, 0, 1, 2, 3])
def test_extraction_finds_the_six_events_within_50_ms(table: demo.DemoMotion, table_files: tuple[Path, Path],
                                                      noise_seed: int | None) -> None:
    """Exactly the generator's six events, each within 50 ms; also with 5 mm (σ, per axis) position noise."""
    motion = read_motion(table_files[0])
    points = {link: point_trajectory(motion, resolve_point(motion, seg, pt)) for link, (seg, pt) in HANDS.items()}
    if noise_seed is not None:
        rng = np.random.default_rng(noise_seed)
        points = {k: v + rng.normal(0.0, 0.005, v.shape) for k, v in points.items()}
    events, initial = extract_events(motion.times, motion.rate, points, _surfaces(table))
    assert initial == {}
    segment_of = {seg: link for link, (seg, _) in HANDS.items()}
    truth = [(segment_of[str(e["segment"])], e["type"], float(e["t"])) for e in table.events]  # type: ignore[arg-type]
    assert [(e.link, e.type) for e in events] == [(link, kind) for link, kind, _ in truth]
    errors = [abs(e.t - t) for e, (_, _, t) in zip(events, truth, strict=True)]
    assert max(errors) <= 0.050, errors
    if noise_seed is None:
        assert max(errors) <= 0.010, errors


def test_events_cli_prints_a_pasteable_event_list(table_files: tuple[Path, Path], table: demo.DemoMotion,
                                                  tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plot = tmp_path / "timeline.png"
    code = main(["events", str(table_files[0]), "--scenario", str(REPO / "scenarios" / "table.yaml"),
                 "--plot", str(plot), "--noise", "0.005", "--seed", "7"])
    assert code == 0
    events = yaml.safe_load(capsys.readouterr().out)["events"]
    assert [(e["link"], e["type"]) for e in events] == [
        ("right_hand", "enter"), ("right_hand", "leave"), ("right_hand", "enter"), ("left_hand", "enter"),
        ("left_hand", "leave"), ("right_hand", "leave")]
    assert max(abs(e["t"] - float(g["t"])) for e, g in zip(events, table.events, strict=True)) <= 0.05  # type: ignore[arg-type]
    assert plot.stat().st_size > 10_000


def test_events_auto_in_the_table_scenario() -> None:
    loaded = load_scenario(REPO / "scenarios" / "table.yaml")
    assert loaded.scenario.events == "auto"
    assert [(e.link, e.type) for e in loaded.events] == [
        ("right_hand", "enter"), ("right_hand", "leave"), ("right_hand", "enter"), ("left_hand", "enter"),
        ("left_hand", "leave"), ("right_hand", "leave")]


def test_savitzky_golay_equals_scipy() -> None:
    """The package's Savitzky–Golay filter (smoothing, first and second derivative, polynomial edges) equals
    scipy.signal.savgol_filter in its ``interp`` mode."""
    import numpy as np
    from scipy.signal import savgol_filter

    from mcret.motion.mapping import savitzky_golay

    rng = np.random.default_rng(0)
    y = np.cumsum(rng.normal(size=(200, 3)), axis=0)
    for n, order in ((31, 3), (7, 3), (5, 2), (121, 3)):
        for d in range(3):
            ours = savitzky_golay(y, n, order, d, 0.01)
            ref = savgol_filter(y, n, order, deriv=d, delta=0.01, axis=0, mode="interp")
            assert np.allclose(ours, ref, rtol=1e-10, atol=1e-9 * np.abs(ref).max())
