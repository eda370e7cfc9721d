"""Whole-body segment references: a person in a known posture (torso bent 30° forward, head in line, arms held
forward and horizontal) gives that posture as the robot's segment targets, within 2°, for an MVN-style and a
CMU-style skeleton, facing any heading."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mcret.motion.mapping import SmoothingSpec, hip_heading
from mcret.motion.model import Motion
from mcret.motion.segments import SegmentReferences, segment_error_deg
from mcret.robots.model import RobotModel
from mcret.robots.state import RobotState
from mcret.scenario.schema import WholeBody
from mcret.states.segments import BlendedSegments, robot_segments
from mcret.tasks import DirectionTask, OrientationTask

# the same joints named the MVN way (segments after the body part) and the CMU cgspeed way (RightShoulder is
# the clavicle, RightArm starts at the shoulder joint)
MVN = {"pelvis": "Pelvis", "rhip": "RightUpperLeg", "lhip": "LeftUpperLeg", "chest": "T8", "neck": "Neck",
       "head": "Head", "rsh": "RightUpperArm", "relb": "RightForeArm", "rwr": "RightHand", "lsh": "LeftUpperArm",
       "lelb": "LeftForeArm", "lwr": "LeftHand"}
CMU = {"pelvis": "Hips", "rhip": "RightUpLeg", "lhip": "LeftUpLeg", "chest": "Spine1", "neck": "Neck",
       "head": "Head", "rclav": "RightShoulder", "lclav": "LeftShoulder", "rsh": "RightArm", "relb": "RightForeArm",
       "rwr": "RightHand", "lsh": "LeftArm", "lelb": "LeftForeArm", "lwr": "LeftHand"}
BEND = np.radians(30.0)


def _rot_y(a: float) -> np.ndarray:
    return pin.exp3(np.array([0.0, a, 0.0]))


def _bent_person(names: dict[str, str], yaw: float, frames: int = 40) -> Motion:
    """Torso bent ``BEND`` forward about the hips, head in line with it, both arms forward and horizontal;
    the person faces ``yaw`` (z up, metres)."""
    bend = _rot_y(BEND)
    hip = np.array([0.0, 0.0, 0.95])
    on_torso = {"chest": [0.0, 0.0, 0.30], "neck": [0.0, 0.0, 0.52], "head": [0.0, 0.0, 0.64],
                "rsh": [0.0, -0.19, 0.48], "lsh": [0.0, 0.19, 0.48], "rclav": [0.0, -0.03, 0.46],
                "lclav": [0.0, 0.03, 0.46]}
    local = {"pelvis": hip, "rhip": hip + np.array([0.0, -0.09, 0.0]), "lhip": hip + np.array([0.0, 0.09, 0.0])}
    local.update({k: hip + bend @ np.array(v) for k, v in on_torso.items()})
    for side in ("r", "l"):
        local[f"{side}elb"] = local[f"{side}sh"] + np.array([0.28, 0.0, 0.0])
        local[f"{side}wr"] = local[f"{side}sh"] + np.array([0.53, 0.0, 0.0])
    Rz = pin.exp3(np.array([0.0, 0.0, yaw]))
    keys = [k for k in names if k in local]
    world = np.array([Rz @ local[k] + np.array([1.2, -0.4, 0.0]) for k in keys])
    positions = np.broadcast_to(world, (frames, len(keys), 3)).copy()
    orientations = np.zeros((frames, len(keys), 4))
    orientations[..., 3] = 1.0
    return Motion([names[k] for k in keys], np.arange(frames) / 30.0, positions, orientations, 30.0)


@pytest.mark.parametrize("names", [MVN, CMU], ids=["mvn", "cmu"])
@pytest.mark.parametrize("yaw", [0.0, 2.3])
def test_a_known_posture_gives_the_robot_targets_of_that_posture(robot: RobotModel, names: dict[str, str],
                                                                  yaw: float) -> None:
    motion = _bent_person(names, yaw)
    heading = hip_heading(motion, names["rhip"], names["lhip"])
    assert heading[0] == pytest.approx(yaw)
    refs = SegmentReferences(motion, heading, SmoothingSpec())
    assert sorted(refs.names) == sorted(["torso", "head", "right_upper_arm", "right_forearm", "left_upper_arm",
                                         "left_forearm"])
    expected = {"torso": _rot_y(BEND), "head": _rot_y(BEND)}
    forward = np.array([1.0, 0.0, 0.0])
    for name in refs.names:
        value, rate = refs.sample(name, 0.5)
        reference = expected.get(name, forward)
        assert segment_error_deg("frame" if name in expected else "direction", value, reference) < 2.0, name
        assert np.linalg.norm(rate) < 1e-6  # a still posture
    # the robot links' targets: the torso link bent 30° forward, the arm tasks pointing forward
    link_frames = {"right_hand": robot.surface("RightHand").frame_id, "left_hand": robot.surface("LeftHand").frame_id}
    for seg in robot_segments(robot, WholeBody(), refs.names, link_frames):
        task = seg.make_task()
        seg.set_target(task, *refs.sample(seg.name, 0.5))
        if isinstance(task, OrientationTask):
            assert np.degrees(np.linalg.norm(pin.log3(task.target @ (_rot_y(BEND) @ seg.rest).T))) < 2.0
        else:
            assert isinstance(task, DirectionTask)
            assert np.degrees(np.arccos(np.clip(task.target @ forward, -1, 1))) < 2.0
            assert seg.arm_of == (("right_hand",) if seg.name.startswith("right") else ("left_hand",))


def test_robot_segments_at_the_zero_posture_are_upright_with_hanging_arms(robot: RobotModel) -> None:
    """The robot's own segment values at the zero posture: identity frames (the convention the targets are
    mapped to), directions the unit vector between the segment's two joints, upper arms hanging (JVRC-1's
    forearms hang too; G1's point forward, its elbow's zero being a right angle); a blend starts there at rest
    and ends on the reference."""
    state = RobotState(robot)
    q = robot.half_sitting()
    q[3:7] = [0.0, 0.0, 0.0, 1.0]
    q[7:] = 0.0
    state.update(q, np.zeros(robot.nv))
    segments = robot_segments(robot, WholeBody(), ["torso", "head", "right_upper_arm", "left_forearm"],
                              {"right_hand": robot.surface("RightHand").frame_id})
    for seg in segments:
        value = seg.value(state)
        if seg.kind == "frame":
            np.testing.assert_allclose(value, np.eye(3), atol=1e-9)
        else:
            a, b = (state.frame_pose(f).translation for f in seg.frames)
            np.testing.assert_allclose(value, (b - a) / np.linalg.norm(b - a), atol=1e-12)
            if seg.name.endswith("upper_arm"):  # hanging (G1: its shoulder pitch joint leans the line 15° in)
                assert value[2] < np.cos(np.radians(16.0 if robot.name == "g1" else 8.0)) * -1
    motion = _bent_person(MVN, 0.0)
    refs = SegmentReferences(motion, hip_heading(motion, "RightUpperLeg", "LeftUpperLeg"), SmoothingSpec())
    blended = BlendedSegments(refs, {s.name: s.value(state) for s in segments}, 1.0)
    for seg in segments:
        start, rate = blended.sample(seg.name, 0.0)
        assert segment_error_deg(seg.kind, start, seg.value(state)) < 1e-6 and np.linalg.norm(rate) < 1e-9
        assert segment_error_deg(seg.kind, blended.sample(seg.name, 1.0)[0], refs.sample(seg.name, 1.0)[0]) < 1e-6
        halfway = segment_error_deg(seg.kind, blended.sample(seg.name, 0.5)[0], refs.sample(seg.name, 0.5)[0])
        total = segment_error_deg(seg.kind, seg.value(state), refs.sample(seg.name, 0.5)[0])
        assert halfway == pytest.approx(total / 2, abs=0.5)  # s(1/2) = 1/2 of the way, on the geodesic


def test_a_segment_task_carries_every_declared_gain(robot: RobotModel) -> None:
    """Stiffness, damping, weight and max_error of a whole-body group reach its tasks."""
    from mcret.scenario.schema import Gain

    gain = Gain(stiffness=12.0, damping=3.0, weight=7.0, max_error=0.2)
    spec = WholeBody(torso=gain, upper_arms=gain)
    for seg in robot_segments(robot, spec, ["torso", "right_upper_arm"], {}):
        task = seg.make_task()
        assert (task.stiffness[0], task.damping[0], task.weight, task.max_error) == (12.0, 3.0, 7.0, 0.2), seg.name


def test_vectorised_segment_sampling_and_errors_equal_the_per_tick_ones() -> None:
    """The post-run path (all ticks at once) samples and compares segments as the per-tick path does, between
    frames, on frames and outside the recording."""
    from pathlib import Path

    from mcret.motion.files import read_motion
    from mcret.motion.segments import sample_values, segment_errors_deg

    motion = read_motion(Path(__file__).parents[1] / "scenarios" / "motions" / "hands_free.mvnx")
    refs = SegmentReferences(motion, hip_heading(motion, "RightUpperLeg", "LeftUpperLeg"), SmoothingSpec())
    rng = np.random.default_rng(3)
    times = np.concatenate([rng.uniform(-0.5, motion.duration + 0.5, 40), motion.times[:5]])
    for name in refs.names:
        many = sample_values(refs, name, times)
        one = np.array([refs.sample(name, float(t))[0] for t in times])
        np.testing.assert_allclose(many, one, atol=1e-9)
        kind = refs.tracks[name].kind
        shifted = np.roll(one, 1, axis=0)
        np.testing.assert_allclose(segment_errors_deg(kind, shifted, one),
                                   [segment_error_deg(kind, a, b) for a, b in zip(shifted, one, strict=True)],
                                   atol=1e-5)
