"""Run metrics on a synthetic log whose right answers are known by construction."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mcret.app.metrics import compute_metrics, metrics_table, support_margins
from mcret.robots import RobotModel, RobotState
from mcret.tasks.support import contact_support_polygon, weight_bearing

DT = 0.005


def synthetic_log() -> dict[str, np.ndarray]:
    T = 200
    t = np.arange(T) * DT
    pos = np.zeros((T, 2, 3))
    ref = np.zeros((T, 2, 3))
    tracking = np.zeros((T, 2), dtype=bool)
    in_contact = np.zeros((T, 2), dtype=bool)
    # link "hand": tracks over ticks 50..149, 2 cm off for the first 50 of them, exact for the others
    tracking[50:150, 0] = True
    pos[50:100, 0, 0] = 0.02
    pos[150:, 0, 2] = 5.0  # huge error while not tracking: must not count
    # link "foot": in contact all along; slides 1 mm per tick over ticks 100..109 (10 mm), and moves 50 cm
    # while on the lifter (ticks < 20), which is not slip
    in_contact[:, 1] = True
    pos[:20, 1, 0] = np.linspace(0.5, 0.0, 20)
    pos[100:110, 1, 1] = np.arange(1, 11) * 0.001
    pos[110:, 1, 1] = 0.010
    return {"time": t, "t": np.where(t >= 0.1, t - 0.1, 0.0), "link_pos": pos, "link_ref": ref,
            "in_contact": in_contact, "tracking": tracking, "on_lifter": (np.arange(T) < 20).astype(int),
            "self_distance": np.r_[np.full(10, np.nan), np.linspace(0.2, 0.05, 190)],
            "relaxed": (np.arange(T) == 77).astype(int),
            "solve_time": np.r_[np.full(100, 0.001), np.full(100, 0.003)], "tick_time": np.full(T, 0.002)}


def test_metrics_of_a_synthetic_log() -> None:
    margins = np.r_[np.full(20, -1.0), np.linspace(0.05, 0.01, 180)]  # the lifter ticks do not count
    margins[120] = -0.002
    m = compute_metrics(synthetic_log(), ["hand", "foot"], DT, margins, wall_time=0.5)
    hand = m["tracking"]["hand"]  # type: ignore[index]
    assert hand["ticks"] == 100
    assert hand["rms_m"] == pytest.approx(np.sqrt(0.5 * 0.02**2))
    assert hand["max_m"] == pytest.approx(0.02)
    assert "foot" not in m["tracking"]  # type: ignore[operator]
    assert m["slip_m"] == {"foot": pytest.approx(0.010)}
    assert m["com_margin"] == {"min_m": pytest.approx(-0.002), "ticks_outside": 1, "ticks": 180}
    assert m["min_self_collision_distance_m"] == pytest.approx(0.05)
    assert m["qp_relaxed_ticks"] == 1
    assert m["timings"]["solve"]["median_ms"] == pytest.approx(2.0)  # type: ignore[index]
    assert m["timings"]["solve"]["max_ms"] == pytest.approx(3.0)  # type: ignore[index]
    assert m["real_time_factor"] == pytest.approx(200 * DT / 0.5)
    table = metrics_table(m)
    assert "hand" in table and "RMS 14.1 mm" in table and "slip     foot" in table


def test_support_margin_against_the_feet_rectangle(robot: RobotModel) -> None:
    """With straight legs (every leg joint at 0) the soles are axis-aligned rectangles: the margin of a point
    inside their hull is its distance to the nearest side of the bounding rectangle."""
    q0 = robot.half_sitting()
    for name in ("RightSole", "LeftSole"):
        for joint in robot.model.supports[robot.model.frames[robot.surface(name).frame_id].parentJoint][2:]:
            q0[robot.model.joints[joint].idx_q] = 0.0
    state = RobotState(robot)
    state.update(q0, np.zeros(robot.nv))
    for name in ("RightSole", "LeftSole"):
        assert np.allclose(state.frame_pose(robot.surface(name).frame_id).rotation[2], [0, 0, -1], atol=1e-6)
    corners = []
    for name in ("RightSole", "LeftSole"):
        s = robot.surface(name)
        pose = state.frame_pose(s.frame_id)
        corners.append((pose.rotation @ s.corners.T).T + pose.translation)
    c = np.vstack(corners)
    lo, hi = c[:, :2].min(axis=0), c[:, :2].max(axis=0)
    q = np.tile(q0, (3, 1))
    points = np.array([[0.05, 0.0, 0.8], [0.02, 0.1, 0.8], [lo[0] - 0.03, 0.0, 0.8]])
    margins = support_margins(robot, ["RightSole", "LeftSole"], q, np.ones((3, 2), dtype=bool), points)
    for p, m in zip(points[:2], margins[:2], strict=True):
        assert m == pytest.approx(min(p[0] - lo[0], hi[0] - p[0], p[1] - lo[1], hi[1] - p[1]), abs=1e-9)
    assert margins[2] == pytest.approx(-0.03, abs=1e-9)
    none = support_margins(robot, ["RightSole", "LeftSole"], q[:1], np.zeros((1, 2), dtype=bool), points[:1])
    assert np.isnan(none[0])


def _facing(normal: np.ndarray, position: np.ndarray) -> pin.SE3:
    """A surface pose whose outward normal (z axis) is ``normal``."""
    z = normal / np.linalg.norm(normal)
    x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross(z, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    return pin.SE3(np.column_stack([x, np.cross(z, x), z]), position)


def test_only_weight_bearing_contacts_bound_the_support(robot: RobotModel) -> None:
    """A hand flat on a wall (its surface facing sideways) leaves the feet's polygon as it is; a hand on a
    table (facing down) extends it; the limit is a surface tilted 45° from facing down."""
    state = RobotState(robot)
    feet = [(robot.surface(n), state.frame_pose(robot.surface(n).frame_id)) for n in ("RightSole", "LeftSole")]
    hand = robot.surface("LeftHand")
    alone = contact_support_polygon(feet)
    on_wall = contact_support_polygon([*feet, (hand, _facing(np.array([0.0, 1.0, 0.0]), np.array([0.2, 0.6, 1.1])))])
    np.testing.assert_allclose(np.sort(on_wall, axis=0), np.sort(alone, axis=0))
    on_table = contact_support_polygon([*feet, (hand, _facing(np.array([0.0, 0.0, -1.0]),
                                                             np.array([0.45, 0.2, 0.8])))])
    assert on_table[:, 0].max() == pytest.approx(0.45 + max(hand.size) / 2, abs=max(hand.size) / 2)
    assert on_table[:, 0].max() > alone[:, 0].max() + 0.2
    for tilt, bears in ((40.0, True), (50.0, False)):
        a = np.radians(tilt)
        n = np.array([0.0, np.sin(a), -np.cos(a)])
        assert weight_bearing(_facing(n, np.zeros(3))) is bears
