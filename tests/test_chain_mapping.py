"""Per-chain mapping of real skeletons: the same human posture gives the same robot targets whatever the
skeleton's naming convention, limb lengths or heading; arms hang from the robot's shoulders; arm targets
stay out of the robot's body; the blend into the reference is smooth and exact."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mcret.motion.blend import BlendedReferences
from mcret.motion.conventions import find_role, limb_of
from mcret.motion.mapping import HumanReferences, SegmentPoint, hip_heading
from mcret.motion.model import Motion
from mcret.robots.model import RobotModel
from mcret.robots.state import RobotState
from mcret.scenario.chains import body_scale, keep_out_box, limb_chains

# Segment names of the same joints in two conventions (MVN: after the body part, CMU cgspeed: its own,
# with ``RightShoulder`` the clavicle).
MVN = {"pelvis": "Pelvis", "rhip": "RightUpperLeg", "lhip": "LeftUpperLeg", "rknee": "RightLowerLeg",
       "lknee": "LeftLowerLeg", "rankle": "RightFoot", "lankle": "LeftFoot", "rsh": "RightUpperArm",
       "relb": "RightForeArm", "rwr": "RightHand", "lsh": "LeftUpperArm", "lelb": "LeftForeArm", "lwr": "LeftHand"}
CMU = {"pelvis": "Hips", "rhip": "RightUpLeg", "lhip": "LeftUpLeg", "rknee": "RightLeg", "lknee": "LeftLeg",
       "rankle": "RightFoot", "lankle": "LeftFoot", "rsh": "RightArm", "relb": "RightForeArm", "rwr": "RightHand",
       "lsh": "LeftArm", "lelb": "LeftForeArm", "lwr": "LeftHand", "rclav": "RightShoulder",
       "lclav": "LeftShoulder"}


def _person(names: dict[str, str], arm: float, leg: float, yaw: float, right_dir: np.ndarray,
            left_dir: np.ndarray, frames: int = 30) -> Motion:
    """A standing person (pelvis height ≈ leg length) facing ``yaw``, arms pointing along the given
    directions (person frame: x forward, y left), upper arm 45 % of ``arm``, forearm 40 %, hand 15 %."""
    c, s = np.cos(yaw), np.sin(yaw)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    local = {"pelvis": [0.0, 0.0, leg], "rhip": [0.0, -0.09, leg], "lhip": [0.0, 0.09, leg],
             "rknee": [0.02, -0.09, leg / 2], "lknee": [0.02, 0.09, leg / 2], "rankle": [0.0, -0.09, 0.0],
             "lankle": [0.0, 0.09, 0.0], "rsh": [0.0, -0.18, leg + 0.5], "lsh": [0.0, 0.18, leg + 0.5],
             "rclav": [0.0, -0.04, leg + 0.48], "lclav": [0.0, 0.04, leg + 0.48]}
    for side, d in (("r", right_dir), ("l", left_dir)):
        d = np.asarray(d, dtype=float) / np.linalg.norm(d)
        sh = np.array(local[f"{side}sh"])
        local[f"{side}elb"] = list(sh + 0.45 * arm * d)
        local[f"{side}wr"] = list(sh + 0.85 * arm * d)
    keys = [k for k in names if k in local]
    world = np.array([Rz @ np.array(local[k]) + np.array([0.3, -0.2, 0.0]) for k in keys])
    positions = np.broadcast_to(world, (frames, len(keys), 3)).copy()
    orientations = np.zeros((frames, len(keys), 4))
    orientations[..., 0] = np.cos(yaw / 2)
    orientations[..., 3] = np.sin(yaw / 2)
    return Motion([names[k] for k in keys], np.arange(frames) / 30.0, positions, orientations, 30.0)


def _targets(robot: RobotModel, motion: Motion, names: dict[str, str], arm: float,
             keep_out: bool = False) -> dict[str, np.ndarray]:
    """Mapped hand targets at t = 0.5 s (hand point: 15 % of the arm beyond the wrist, along the forearm); with
    ``keep_out``, pushed out of the robot's body box as the scenario loader does."""
    k = {n: motion.index(names[n]) for n in ("relb", "rwr", "lelb", "lwr")}
    points = {}
    for side, hand in (("r", "right_hand"), ("l", "left_hand")):
        fore = motion.positions[0, k[f"{side}wr"]] - motion.positions[0, k[f"{side}elb"]]
        direction = fore / np.linalg.norm(fore)
        q = motion.orientations[0, k[f"{side}wr"]]
        yaw = 2 * np.arctan2(q[3], q[0])
        c, s = np.cos(yaw), np.sin(yaw)
        offset = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ (0.15 * arm * direction)
        points[hand] = SegmentPoint(names[f"{side}wr"], offset)
    targets = {n: robot.surface(robot.module.links_of_interest[n].surface).frame_id for n in points}
    chains = limb_chains(motion, points, targets, robot, body_scale(motion, robot, None))
    yaw = hip_heading(motion, names["rhip"], names["lhip"])
    base = RobotState(robot).q[:3].copy()
    box = keep_out_box(robot) if keep_out else None
    refs = HumanReferences(motion, points, base, 1.0, names["pelvis"], chains=chains, heading_yaw=yaw,
                           keep_out=(box, {"right_hand": "right", "left_hand": "left"}) if box is not None else None)
    return {n: refs.sample(n, 0.5)[0] for n in points}


@pytest.mark.parametrize("names", [MVN, CMU], ids=["mvn", "cmu"])
@pytest.mark.parametrize("arm, leg, yaw", [(0.62, 0.92, 0.0), (0.75, 1.05, 1.2), (0.55, 0.80, -2.5)])
def test_a_posture_maps_to_the_same_robot_targets_for_any_skeleton(robot: RobotModel, names: dict[str, str],
                                                                  arm: float, leg: float, yaw: float) -> None:
    """Right arm straight forward, left arm 45° forward-up: each hand target is the robot's shoulder plus its
    own arm length (shoulder → elbow → wrist → hand surface at half-sitting) along the person's arm
    direction, within 1 mm, whatever the convention, the person's size and heading."""
    right, left = np.array([1.0, 0.0, 0.0]), np.array([1.0, 0.0, 1.0]) / np.sqrt(2)
    got = _targets(robot, _person(names, arm, leg, yaw, right, left), names, arm)
    state = RobotState(robot)
    for hand, side, d in (("right_hand", "right", right), ("left_hand", "left", left)):
        joints = [state.frame_pose(robot.frame_id(robot.module.skeleton[f"{side}_{j}"])).translation
                  for j in ("shoulder", "elbow", "wrist")]
        joints.append(state.frame_pose(robot.surface(robot.module.links_of_interest[hand].surface).frame_id)
                      .translation)
        length = sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(joints))
        assert got[hand] == pytest.approx(joints[0] + length * d, abs=1e-3)


def test_a_hanging_arm_maps_to_a_hanging_arm_outside_the_robot_body(robot: RobotModel) -> None:
    """A short person's arms hanging straight down (hands beside their thighs) give hand targets outside the
    box around the robot's pelvis, legs and torso, and below the shoulder by most of the arm's length (on
    JVRC-1 the chain alone puts them there; G1's narrow shoulders hang its hands over its thighs, and the
    keep-out box of the scenario loader moves them beside them)."""
    down = np.array([0.0, 0.0, -1.0])
    got = _targets(robot, _person(CMU, 0.5, 0.8, 0.3, down, down), CMU, 0.5, keep_out=True)
    box = keep_out_box(robot)
    assert box is not None
    assert got["right_hand"][1] <= box.lower[1] + 1e-9 or got["right_hand"][0] >= box.upper[0] - 1e-9
    assert got["left_hand"][1] >= box.upper[1] - 1e-9 or got["left_hand"][0] >= box.upper[0] - 1e-9
    shoulder = RobotState(robot).frame_pose(robot.frame_id(robot.module.skeleton["right_shoulder"])).translation
    assert shoulder[2] - got["right_hand"][2] > 0.5


def test_keep_out_pushes_an_arm_target_inside_the_body_to_its_nearest_exit(robot: RobotModel) -> None:
    box = keep_out_box(robot)
    assert box is not None
    rng = np.random.default_rng(3)
    inside = box.lower + (box.upper - box.lower) * rng.uniform(0.05, 0.95, (50, 3))
    for side, wall in (("right", box.lower[1]), ("left", box.upper[1])):
        pushed = box.push(inside, side)
        to_side = np.abs(inside[:, 1] - wall)
        to_front = box.upper[0] - inside[:, 0]
        to_back = inside[:, 0] - box.lower[0]
        moved = np.linalg.norm(pushed - inside, axis=1)
        assert moved == pytest.approx(np.minimum(np.minimum(to_side, to_front), to_back))  # its nearest exit
        assert np.all((pushed[:, 1] == wall) | (pushed[:, 0] == box.upper[0]) | (pushed[:, 0] == box.lower[0]))
    outside = np.array([[0.6, -0.3, 1.0]])
    assert np.array_equal(box.push(outside, "right"), outside)


def test_roles_resolve_the_shoulder_name_clash() -> None:
    """CMU's RightShoulder is a clavicle (RightArm is the shoulder joint); in Xsens BVH it is the shoulder."""
    assert find_role(list(CMU.values()), "right_shoulder") == "RightArm"
    assert find_role(["Hips", "RightShoulder", "RightElbow", "RightWrist"], "right_shoulder") == "RightShoulder"
    assert find_role(list(CMU.values()), "pelvis") == "Hips"
    assert limb_of("RightHand") == ("arm", "right") and limb_of("LeftToeBase") == ("leg", "left")
    assert limb_of("Head") is None and limb_of("Hips") is None


class _Line:
    """A reference accelerating along x from (0.3, −0.2, 0.8) at 0.2 m/s, 0.5 m/s², turning in z."""

    end = 5.0

    def sample(self, name: str, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (np.array([0.3 + 0.2 * t + 0.25 * t**2, -0.2, 0.8 + 0.05 * np.sin(3 * t)]),
                np.array([0.2 + 0.5 * t, 0.0, 0.15 * np.cos(3 * t)]), np.array([0.5, 0.0, -0.45 * np.sin(3 * t)]))


def test_blend_starts_where_the_link_is_at_rest_and_its_derivatives_are_exact() -> None:
    """A recording that starts mid-movement still starts the robot's reference at the link, at rest."""
    start = np.array([0.25, -0.3, 0.7])
    refs = BlendedReferences(_Line(), {"h": start}, duration=0.8)
    p0, v0, a0 = refs.sample("h", 0.0)
    assert p0 == pytest.approx(start) and v0 == pytest.approx(np.zeros(3), abs=1e-12)
    assert a0 == pytest.approx(np.zeros(3), abs=1e-12)
    h = 1e-5
    for t in np.linspace(0.01, 0.79, 9):
        _p, v, a = refs.sample("h", t)
        assert (refs.sample("h", t + h)[0] - refs.sample("h", t - h)[0]) / (2 * h) == pytest.approx(v, abs=1e-6)
        assert (refs.sample("h", t + h)[1] - refs.sample("h", t - h)[1]) / (2 * h) == pytest.approx(a, abs=1e-4)
    for t in np.linspace(0.0, 0.8, 17):  # on the segment from where the link was to the person's reference
        x, r = refs.sample("h", t)[0], _Line().sample("h", t)[0]
        s = float((x - start) @ (r - start) / ((r - start) @ (r - start)))
        assert -1e-12 <= s <= 1.0 + 1e-12 and x == pytest.approx(start + s * (r - start), abs=1e-12)
    for t in (0.8, 1.5):
        assert refs.sample("h", t)[0] == pytest.approx(_Line().sample("h", t)[0])
    assert refs.offset("h") == pytest.approx(np.linalg.norm(start - np.array([0.3, -0.2, 0.8])))
