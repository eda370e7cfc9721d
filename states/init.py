"""Init: kinematic posture initialisation on the lifter (QP 12), put-down, dynamic settling."""

from __future__ import annotations

from collections import deque

import numpy as np
from pydantic import BaseModel

from mcret.robots.state import RobotState
from mcret.states.balance import enter_dynamic_mode
from mcret.states.base import LOWER, Request, State
from mcret.states.context import Context
from mcret.tasks.link import ContactNormalTask, PositionTask
from mcret.tasks.whole_body import PostureTask


class Init(State):
    """Initialise the robot posture while it hangs on the lifter, then put it on the ground.

    Phases: ``lifter`` (kinematic QP 12 with every link of interest relative to the base, contact
    orientation tasks for E1, low-weight half-sitting posture; until every link error is below the
    tolerance, or the posture has stopped converging: a reference out of reach is reported, not a
    failure), ``down`` (the runner puts the robot on the ground and the controller switches to dynamic
    mode with C ← E1), ``settle`` (standing for a short time before tracking starts, the free links held
    where the lifter phase left them). Each link's residual is in the run metrics (computed from the log).
    """

    name = "Init"
    outputs = ("initialized", "fail")

    def __init__(self, params: BaseModel | None = None) -> None:
        super().__init__(params)
        self.phase = "lifter"
        self.link_tasks: dict[str, PositionTask] = {}
        self.elapsed = 0.0
        self.settled = 0.0
        self._history: deque[np.ndarray] = deque()

    def start(self, ctx: Context) -> None:
        """Set up QP (12) on the fixed base."""
        self.phase = "lifter"
        self.elapsed = self.settled = 0.0
        self._history = deque(maxlen=max(2, round(ctx.init.stall_window / ctx.dt) + 1))
        ctx.on_lifter = True
        ctx.stack.set_mode("kinematic")
        ctx.stack.set_fixed_base(True)
        g = ctx.gains.init
        base = ctx.robot.base_frame_id
        self.link_tasks = {}
        half_sitting = RobotState(ctx.robot)  # where untracked links go (e.g. feet without a track)
        for name, link in ctx.links.items():
            task = PositionTask(f"{name}/init", link.frame_id, relative_to=base, stiffness=g.stiffness,
                                damping=g.damping, weight=g.weight)
            if link.track:
                p_world = ctx.reference(name, 0.0)[0]
            else:
                p_world = half_sitting.frame_pose(link.frame_id).translation.copy()
            nominal = ctx.nominal_base
            task.set_target(nominal.rotation.T @ (p_world - nominal.translation))
            self.link_tasks[name] = task
            self.add_task(ctx, task)
            if link.contact is not None:
                gn = ctx.gains.normal
                self.add_task(ctx, ContactNormalTask(f"{name}/init_normal", link.frame_id,
                                                     ctx.surface(link.contact).normal, stiffness=gn.stiffness,
                                                     weight=gn.weight))
        gp = ctx.gains.init_posture
        self.add_task(ctx, PostureTask("init/posture", ctx.robot.nv, ctx.robot.half_sitting(),
                                       stiffness=gp.stiffness, damping=gp.damping, weight=gp.weight))

    def errors(self, ctx: Context) -> dict[str, float]:
        """Position error [m] of every link task."""
        return {n: float(np.linalg.norm(t.compute_error(ctx.state))) for n, t in self.link_tasks.items()}

    def _lifter_done(self, ctx: Context) -> str:
        """Why the lifter phase is over (``tolerance``, ``stalled``, ``timeout``), or "" while it goes on."""
        errors = np.array(list(self.errors(ctx).values()))
        self._history.append(errors)
        still = float(np.max(np.abs(ctx.state.v))) < 0.05
        if still and (errors.size == 0 or errors.max() < ctx.init.tolerance):
            return "tolerance"
        full = len(self._history) == self._history.maxlen
        if still and full and np.all(self._history[0] - np.min(self._history, axis=0) < ctx.init.stall_progress):
            return "stalled"
        return "timeout" if self.elapsed > ctx.init.timeout else ""

    def run(self, ctx: Context) -> str | Request | None:
        """Advance the initialisation; ask to be put down when the posture has converged; output
        ``initialized`` when standing and settled."""
        self.elapsed += ctx.dt
        if self.phase == "lifter":
            if self._lifter_done(ctx):
                self.phase = "down"
                return LOWER  # the runner puts the robot down before the next tick
            return None
        if self.phase == "down":
            # the robot is on the ground: switch to the dynamic QP (13) with C ← E1, the free links held
            super().teardown(ctx)
            self.link_tasks = {}
            ctx.on_lifter = False
            enter_dynamic_mode(ctx)
            g = ctx.gains.init
            for name in ctx.E2:
                link = ctx.links[name]
                hold = PositionTask(f"{name}/settle", link.frame_id, stiffness=g.stiffness, damping=g.damping,
                                    weight=g.weight)
                hold.set_target(ctx.state.frame_pose(link.frame_id).translation.copy())
                self.add_task(ctx, hold)
            self.phase = "settle"
            return None
        self.settled += ctx.dt
        if self.settled >= ctx.init.settle:
            return "initialized"
        return None
