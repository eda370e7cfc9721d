"""Per-tick timing of the whole-body QP (update + build + solve) on a robot (JVRC-1 by default), three standard
problems.

- ``kinematic``: QP (12), hands + feet position tasks, foot contact-orientation tasks, posture, the
  robot module's self-collision pairs, hands moving on circles.
- ``dynamic_2_contacts``: QP (13), both feet in contact, CoM, posture, hands tracking circles, the
  self-collision pairs.
- ``dynamic_4_contacts``: QP (13), feet + both hands (their contact edge) on a table, CoM, posture,
  the self-collision pairs.

The state is integrated from the QP's own q̈ (no simulator), so each problem is a realistic sequence of
warm-started solves.
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from mcret.app.progress import Progress
from mcret.benchmarks.timing import timing_stats
from mcret.robots import RobotModel, RobotState, load_robot
from mcret.robots.model import Surface
from mcret.robots.module import CollisionPairSpec
from mcret.robots.state import integrate
from mcret.tasks import (
    CollisionAvoidance,
    CoMTask,
    Contact,
    ContactNormalTask,
    PositionTask,
    PostureTask,
    TaskStack,
)
from mcret.tasks.solver import ProxsuiteSolver
from mcret.tasks.support import polygon_centroid, support_polygon

DT = 0.005
HANDS = {"right_hand": "RightHand", "left_hand": "LeftHand"}
FEET = {"right_foot": "RightSole", "left_foot": "LeftSole"}


@dataclass
class Timings:
    """Per-tick durations [s]: the whole tick (the state update, the stack's build and solve with everything
    it does around them, the integration of q̈ — what the peers' per-tick figures hold too) and its parts."""

    tick: list[float] = field(default_factory=list)
    update: list[float] = field(default_factory=list)
    build: list[float] = field(default_factory=list)
    solve: list[float] = field(default_factory=list)
    shortcut_solves: int = 0  # timed ticks solved on the previous active set / by the solver
    solver_solves: int = 0

    def summary(self) -> dict[str, object]:
        """Median / p99 / max in milliseconds of the whole tick and of each part."""
        total = np.array(self.tick)

        def stats(a: np.ndarray) -> dict[str, float]:
            return {k: round(v, 4) for k, v in timing_stats(a).items()}

        out: dict[str, object] = {"ticks": int(total.size), **stats(total)}
        out["parts"] = {k: stats(np.array(getattr(self, k))) for k in ("update", "build", "solve")}
        out["solves"] = {"active_set_shortcut": self.shortcut_solves, "solver": self.solver_solves}
        return out


def _run(robot: RobotModel, stack: TaskStack, state: RobotState, ticks: int, warmup: int,
         set_targets: Callable[[float], None], hot_start: bool) -> Timings:
    """Time ``ticks`` control ticks (after ``warmup``), integrating the QP's q̈; targets set per tick.

    ``hot_start=False`` makes proxsuite solve every tick (no active-set shortcut).
    """
    if isinstance(stack.solver, ProxsuiteSolver):
        stack.solver.hot_start = hot_start
    timings = Timings()
    q, v = state.q.copy(), state.v.copy()
    solver = stack.solver
    for k in range(warmup + ticks):
        if k == warmup:
            shortcut0, solver0 = solver.shortcut_solves, solver.solver_solves
        set_targets(k * DT)
        t0 = time.perf_counter()
        state.update(q, v)
        t1 = time.perf_counter()
        sol = stack.solve(state)
        q, v = integrate(robot.model, q, v, sol.qdd, DT)
        t2 = time.perf_counter()
        if k >= warmup:
            timings.tick.append(t2 - t0)
            timings.update.append(t1 - t0)
            timings.build.append(sol.build_time)
            timings.solve.append(sol.solve_time)
    timings.shortcut_solves = solver.shortcut_solves - shortcut0
    timings.solver_solves = solver.solver_solves - solver0
    return timings


def _circles(moving: dict[str, PositionTask]) -> Callable[[float], None]:
    """Move each task's target on a 5 cm circle (0.5 Hz) around where it started."""
    centres = {name: task.target.copy() for name, task in moving.items()}

    def set_targets(t: float) -> None:
        phase = 2 * np.pi * 0.5 * t
        offset = 0.05 * np.array([np.cos(phase) - 1.0, np.sin(phase), 0.5 * np.sin(2 * phase)])
        for name, task in moving.items():
            task.set_target(centres[name] + offset)

    return set_targets


def _link_tasks(robot: RobotModel, stack: TaskStack, state: RobotState, links: dict[str, str],
                stiffness: float, weight: float) -> dict[str, PositionTask]:
    out = {}
    for name, surface in links.items():
        task = PositionTask(name, robot.surface(surface).frame_id, stiffness=stiffness, weight=weight)
        task.set_target(task.value(state))
        out[name] = task
        stack.add_task(task)
    return out


def kinematic(robot: RobotModel, ticks: int, warmup: int, hot_start: bool = True) -> Timings:
    """QP (12) with hands + feet + posture and the self-collision damper."""
    state = RobotState(robot)
    stack = TaskStack(robot, dt=DT, mode="kinematic")
    stack.set_collisions(CollisionAvoidance(robot, robot.module.self_collisions))
    hands = _link_tasks(robot, stack, state, HANDS, 5.0, 100.0)
    _link_tasks(robot, stack, state, FEET, 5.0, 100.0)
    for surface in FEET.values():
        stack.add_task(ContactNormalTask(f"{surface}_normal", robot.surface(surface).frame_id, [0, 0, 1],
                                         stiffness=5.0, weight=100.0))
    stack.add_task(PostureTask("posture", robot.nv, robot.half_sitting(), stiffness=5.0, weight=1.0))
    return _run(robot, stack, state, ticks, warmup, _circles(hands), hot_start)


Formulation = Literal["reduced", "full", "nullspace"]


def _dynamic_stack(robot: RobotModel, state: RobotState, contacts: list[str],
                   formulation: Formulation = "reduced") -> TaskStack:
    stack = TaskStack(robot, dt=DT, mode="dynamic", formulation=formulation)
    stack.set_collisions(CollisionAvoidance(robot, robot.module.self_collisions))
    for surface in contacts:
        stack.add_contact(Contact(surface, robot.surface(surface)))
    corners = np.vstack([c.world_corners(state) for c in stack.contacts.values()])
    com = CoMTask("com", stiffness=10.0, weight=1000.0)
    com.set_target(polygon_centroid(support_polygon(corners)))
    stack.add_task(com)
    stack.add_task(PostureTask("posture", robot.nv, robot.half_sitting(), stiffness=1.0, weight=1.0))
    return stack


def dynamic_2_contacts(robot: RobotModel, ticks: int, warmup: int,
                       formulation: Formulation = "reduced", hot_start: bool = True) -> Timings:
    """QP (13) on both feet, hands tracking circles."""
    state = RobotState(robot)
    stack = _dynamic_stack(robot, state, list(FEET.values()), formulation)
    hands = _link_tasks(robot, stack, state, HANDS, 40.0, 1000.0)
    return _run(robot, stack, state, ticks, warmup, _circles(hands), hot_start)


TABLE = (0.36, 0.30, 0.87)  # where the hands are put [fractions of the reference posture's base height]: ahead,
#                             to each side, up (JVRC-1: 0.30 m, +-0.25 m, 0.72 m; G1: 0.27 m, +-0.23 m, 0.66 m)


def hands_on_table_state(robot: RobotModel) -> RobotState:
    """Half-sitting with both hand contact surfaces put flat on a table top by the kinematic QP (fixed base);
    the table's place scales with the robot's size (:data:`TABLE`)."""
    height = robot.module.half_sitting.base.xyz[2]
    ahead, side, table_height = (f * height for f in TABLE)
    state = RobotState(robot)
    stack = TaskStack(robot, dt=DT, mode="kinematic")
    stack.set_fixed_base(True)
    for surface, y in (("RightHand", -side), ("LeftHand", side)):
        fid = robot.surface(surface).frame_id
        pos = PositionTask(surface, fid, stiffness=20.0, weight=100.0)
        pos.set_target(np.array([ahead, y, table_height]))
        stack.add_task(pos)
        stack.add_task(ContactNormalTask(f"{surface}_normal", fid, [0, 0, 1], stiffness=20.0, weight=100.0))
    stack.add_task(PostureTask("posture", robot.nv, robot.half_sitting(), stiffness=5.0, weight=1.0))
    q, v = state.q.copy(), state.v.copy()
    for _ in range(int(3.0 / DT)):
        state.update(q, v)
        q, v = integrate(robot.model, q, v, stack.solve(state).qdd, DT)
    state.update(q, 0.0 * v)
    return state


def dynamic_4_contacts(robot: RobotModel, ticks: int, warmup: int,
                       formulation: Formulation = "reduced", hot_start: bool = True) -> Timings:
    """QP (13) on both feet and both hands on a table."""
    state = hands_on_table_state(robot)
    stack = _dynamic_stack(robot, state, [*FEET.values(), *HANDS.values()], formulation)
    com = stack.tasks["com"]
    assert isinstance(com, CoMTask)
    centre = com.target.copy()

    def sway(t: float) -> None:
        com.set_target(centre + 0.02 * np.array([np.sin(2 * np.pi * 0.5 * t), 0.0]))

    return _run(robot, stack, state, ticks, warmup, sway, hot_start)


def _knee_surfaces(robot: RobotModel) -> list[Surface]:
    """Two more contact surfaces for the 6-contact problem: 6 × 6 cm squares on the knee links' frames."""
    out = []
    half = 0.03
    corners = np.array([[half, half, 0.0], [half, -half, 0.0], [-half, -half, 0.0], [-half, half, 0.0]])
    for body in robot.collision_body_names:
        if "KNEE" in body.upper():
            frame = body.removesuffix("_S") if robot.model.existFrame(body.removesuffix("_S")) else body
            out.append(Surface(f"{frame}_contact", frame, robot.model.getFrameId(frame), (0.06, 0.06), corners))
    return out[:2]


def far_pairs(robot: RobotModel, count: int) -> list[CollisionPairSpec]:
    """The module's self-collision pairs, then more robot body pairs, farthest apart at the reference posture
    first (not on the same or adjacent joints), up to ``count`` pairs in all: the broad phase's workload."""
    pairs = list(robot.module.self_collisions)[:count]
    taken = {frozenset((p.body1, p.body2)) for p in pairs}
    state = RobotState(robot)
    geoms = {g.name: g for g in robot.collision_model.geometryObjects}
    data = state.placement_data()
    centre = {n: (data.oMi[g.parentJoint] * g.placement).translation for n, g in geoms.items()}
    parents = robot.model.parents
    candidates = []
    names = sorted(geoms)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            ja, jb = geoms[a].parentJoint, geoms[b].parentJoint
            if frozenset((a, b)) in taken or ja == jb or parents[ja] == jb or parents[jb] == ja:
                continue
            candidates.append((float(np.linalg.norm(centre[a] - centre[b])), a, b))
    candidates.sort(reverse=True)
    template = robot.module.self_collisions[0]
    for _, a, b in candidates[:max(0, count - len(pairs))]:
        pairs.append(template.model_copy(update={"body1": a, "body2": b}))
    return pairs


def scaling(robot: RobotModel, ticks: int, warmup: int) -> dict[str, object]:
    """How the dynamic tick grows with the number of contacts (2, 4, 6; the module's pairs) and of collision
    pairs (0, 10, 40, 100 on the 4-contact stance; most of the added pairs far apart)."""
    out: dict[str, object] = {"contacts": {}, "pairs": {}}
    table = hands_on_table_state(robot)
    knees = _knee_surfaces(robot)
    sets = {2: list(FEET.values()), 4: [*FEET.values(), *HANDS.values()]}
    for n, surfaces in sets.items():
        stack = _dynamic_stack(robot, table, surfaces)
        out["contacts"][n] = _run(robot, stack, table, ticks, warmup, lambda t: None, True).summary()  # type: ignore[index]
    if len(knees) == 2:
        stack = _dynamic_stack(robot, table, sets[4])
        for surface in knees:
            stack.add_contact(Contact(surface.name, surface))
        out["contacts"][6] = _run(robot, stack, table, ticks, warmup, lambda t: None, True).summary()  # type: ignore[index]
    for count in (0, 10, 40, 100):
        stack = _dynamic_stack(robot, table, sets[4])
        stack.set_collisions(CollisionAvoidance(robot, far_pairs(robot, count)) if count else None)
        summary = _run(robot, stack, table, ticks, warmup, lambda t: None, True).summary()
        if count:
            assert stack.collisions is not None
            summary["broad_phase_skipped_per_tick"] = stack.collisions.broad_phase_skipped / (ticks + warmup)
        out["pairs"][count] = summary  # type: ignore[index]
    return out


PROBLEMS: dict[str, Callable[..., Timings]] = {"kinematic": kinematic, "dynamic_2_contacts": dynamic_2_contacts,
            "dynamic_4_contacts": dynamic_4_contacts}


def run(ticks: int = 2000, warmup: int = 100, robot_name: str = "jvrc1",
        only: list[str] | None = None, with_scaling: bool = False, variants: bool = True,
        show_progress: bool = False) -> dict[str, object]:
    """Run the benchmark problems and return their timing summaries (milliseconds).

    Each problem runs as the controller runs by default (``reduced`` formulation, active-set shortcut);
    ``<name>/proxsuite_only`` entries give the same problem with proxsuite solving every tick, and
    ``<name>/nullspace`` entries the dynamic problems with the contact constraints eliminated (both left out
    with ``variants=False``).
    """
    robot = load_robot(robot_name)
    results: dict[str, object] = {
        "robot": robot.name, "nv": robot.nv, "dt": DT, "python": platform.python_version(),
        "machine": platform.machine(), "self_collision_pairs": len(robot.module.self_collisions),
    }
    jobs: list[tuple[str, Callable[[], Timings]]] = []
    for name, fn in PROBLEMS.items():
        if only and name not in only:
            continue
        jobs.append((name, lambda fn=fn: fn(robot, ticks, warmup)))  # type: ignore[misc]
        if not variants:
            continue
        jobs.append((f"{name}/proxsuite_only", lambda fn=fn: fn(robot, ticks, warmup, hot_start=False)))  # type: ignore[misc]
        if name.startswith("dynamic"):
            jobs.append((f"{name}/nullspace", lambda fn=fn: fn(robot, ticks, warmup, "nullspace")))  # type: ignore[misc]
    progress = Progress(len(jobs) + (1 if with_scaling else 0), "problems", "mcret bench", enabled=show_progress)
    for k, (name, job) in enumerate(jobs):
        progress.update(k, name)
        results[name] = job().summary()
    if with_scaling:
        progress.update(len(jobs), "scaling")
        results["scaling"] = scaling(robot, ticks, warmup)
    progress.update(len(jobs) + (1 if with_scaling else 0), "done")
    progress.close()
    return results
