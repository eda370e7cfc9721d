"""Collision avoidance without hand-listed pairs: every robot body against every environment box, the far
pairs skipped by a bounding-sphere bound that never exceeds the exact distance."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scenario_factory import scenario_dict, write

from mcret.app.controller import build_controller
from mcret.robots.model import RobotModel
from mcret.robots.module import CollisionPairSpec
from mcret.scenario.loader import load_scenario
from mcret.tasks.collision import CollisionAvoidance, box


def _avoidance(robot: RobotModel) -> CollisionAvoidance:
    boxes = [box("table", (0.5, 1.0, 0.04), (0.53, 0.0, 0.70), (0.0, 0.0, 0.0)),
             box("wall", (0.05, 2.0, 2.0), (0.0, 0.55, 1.0), (0.0, 0.0, 0.3))]
    pairs = [CollisionPairSpec(body1=b, body2=e) for e in ("table", "wall") for b in robot.collision_body_names]
    pairs += list(robot.module.self_collisions)
    return CollisionAvoidance(robot, pairs, boxes)


def test_bounds_never_exceed_distances_and_near_pairs_are_exact(robot: RobotModel, rng: np.random.Generator,
                                                                random_state) -> None:  # type: ignore[no-untyped-def]
    fast, exact = _avoidance(robot), _avoidance(robot)
    fast.broad_phase = True  # (on by itself with the compiled kinematics; in numpy only from 128 pairs)
    exact.broad_phase = False
    skipped = exact_near = 0
    for _ in range(25):
        state = random_state(robot, rng, speed=0.0)
        fast.update(state)
        exact.update(state)
        d, ref = fast.distances(), exact.distances()
        bounds = fast.lower_bounds(state)
        apart = bounds > 0  # (a sphere bound says nothing of a penetration depth; such pairs are evaluated)
        assert np.all(bounds[apart] <= ref[apart] + 1e-9)
        near = ref < fast.d_i - 1e-6
        exact_near += int(near.sum())
        assert np.allclose(d[near], ref[near], atol=1e-6)  # GJK/EPA converge to coal's 1e-6 m tolerance
        # the others stay outside their influence distance (no rows), and their figure is a lower bound
        assert np.all(d[~near] >= fast.d_i[~near] - 1e-6)
        assert np.all(d[~near] <= ref[~near] + 1e-6)
        skipped += fast.broad_phase_skipped
        fast.broad_phase_skipped = 0
    assert skipped > 0 and exact_near > 0  # both sides of the broad phase were exercised


def test_a_scenario_without_collisions_gets_every_body_against_every_box(tmp_path: Path) -> None:
    data = scenario_dict([], end=1.0)
    data.pop("collisions", None)
    loaded = load_scenario(write(tmp_path, data))
    assert loaded.scenario.collisions == "auto"
    robot = RobotModel(loaded.robot_module)
    ctrl = build_controller(loaded, robot)
    assert ctrl.ctx.collisions is not None
    env_pairs = {(p.body1, p.body2) for p in ctrl.ctx.collisions.pairs if p.body2 == "table"}
    assert env_pairs == {(b, "table") for b in robot.collision_body_names}
    dampers = robot.module.environment_collisions
    assert all(p.d_i == dampers.of(p.body1).d_i for p in ctrl.ctx.collisions.pairs if p.body2 == "table")
    # an explicit list still overrides
    data["collisions"] = [{"body1": "R_WRIST_Y_S", "body2": "table"}]
    loaded = load_scenario(write(tmp_path, data, "explicit.yaml"))
    ctrl = build_controller(loaded, RobotModel(loaded.robot_module))
    assert ctrl.ctx.collisions is not None
    assert [p.body1 for p in ctrl.ctx.collisions.pairs if p.body2 == "table"] == ["R_WRIST_Y_S"]


def test_damper_rows_compiled_equal_the_numpy_rows(robot: RobotModel, rng: np.random.Generator,
                                                    random_state) -> None:  # type: ignore[no-untyped-def]
    """Constraint (8)'s rows from the compiled point rows equal those from the numpy projections (Pinocchio's
    joint Jacobians and motions), on random states where pairs are within their influence distance."""
    from mcret.robots.state import RobotState

    fast, ref = _avoidance(robot), _avoidance(robot)
    rows_seen = 0
    for _ in range(25):
        state = random_state(robot, rng, speed=1.0)
        slow = RobotState(robot, compiled=False)
        slow.update(state.q, state.v)
        fast.update(state)
        ref.update(slow)
        J, lower = fast.rows(state, 0.005)
        J_ref, lower_ref = ref.rows(slow, 0.005)
        assert np.allclose(J, J_ref, atol=1e-9)
        assert np.allclose(lower, lower_ref, rtol=1e-9, atol=1e-6)
        rows_seen += int(np.isfinite(lower).sum())
    assert rows_seen > 0


def test_broad_phase_distances_along_a_trajectory(robot: RobotModel, rng: np.random.Generator) -> None:
    """Along a smooth motion, pairs leave and re-enter the exact evaluation (GJK's warm start is then stale):
    below d_i the broad phase's distances stay those of a pair evaluated at every tick."""
    from mcret.robots.state import RobotState

    fast, exact = _avoidance(robot), _avoidance(robot)
    exact.broad_phase = False
    state = RobotState(robot)
    q0 = robot.half_sitting()
    amplitude = 0.6 * rng.uniform(-1.0, 1.0, size=robot.nv - 6)
    phase = rng.uniform(0.0, 2 * np.pi, size=robot.nv - 6)
    compared = 0
    for k in range(300):
        q = q0.copy()
        q[7:] = np.clip(q0[7:] + amplitude * np.sin(2 * np.pi * k / 150 + phase), robot.q_min[7:], robot.q_max[7:])
        state.update(q, np.zeros(robot.nv))
        fast.update(state)
        exact.update(state)
        d, ref = fast.distances(), exact.distances()
        near = ref < fast.d_i - 1e-6
        compared += int(near.sum())
        assert np.allclose(d[near], ref[near], atol=1e-5)
        assert np.all(d[~near] >= fast.d_i[~near] - 1e-6)
        for pair in np.flatnonzero(near).tolist():  # the damper rows' witness points and normal
            a, b = fast.reading(pair), exact.reading(pair)
            assert np.allclose(a.normal, b.normal, atol=1e-3), (k, fast.pairs[pair])
            assert np.allclose(a.point1, b.point1, atol=1e-3) and np.allclose(a.point2, b.point2, atol=1e-3)
    assert compared > 0
