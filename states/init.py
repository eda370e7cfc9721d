"""Init: kinematic posture initialisation on the lifter (QP 12), put-down, dynamic settling."""

from __future__ import annotations

import numpy as np

from mcret.robots.state import RobotState
from mcret.states.balance import enter_dynamic_mode
from mcret.states.base import State
from mcret.states.context import Context
from mcret.tasks.link import ContactNormalTask, PositionTask
from mcret.tasks.whole_body import PostureTask


class Init(State):
    """Initialise the robot posture while it hangs on the lifter, then put it on the ground.

    Phases: ``lifter`` (kinematic QP 12 with every link of interest relative to the base, contact
    orientation tasks for E1, low-weight half-sitting posture; until every link error is below the
    tolerance), ``down`` (the runner puts the robot on the ground and the controller switches to dynamic
    mode with C ← E1), ``settle`` (standing for a short time before tracking starts).
    """

    name = "Init"

    def __init__(self) -> None:
        super().__init__()
        self.phase = "lifter"
        self.link_tasks: dict[str, PositionTask] = {}
        self.elapsed = 0.0
        self.settled = 0.0

    def start(self, ctx: Context) -> None:
        """Set up QP (12) on the fixed base."""
        self.phase = "lifter"
        self.elapsed = self.settled = 0.0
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
                                       stiffness=gp.stiffness, weight=gp.weight))

    def errors(self, ctx: Context) -> dict[str, float]:
        """Position error [m] of every link task."""
        return {n: float(np.linalg.norm(t.compute_error(ctx.state))) for n, t in self.link_tasks.items()}

    def run(self, ctx: Context) -> str | None:
        """Advance the initialisation; output ``initialized`` when standing and settled."""
        self.elapsed += ctx.dt
        if self.phase == "lifter":
            if self.elapsed > ctx.init.timeout:
                worst = max(self.errors(ctx).items(), key=lambda kv: kv[1])
                ctx.failure_reason = (f"initialisation did not converge in {ctx.init.timeout} s "
                                      f"({worst[0]} still {worst[1] * 1000:.1f} mm off)")
                return "fail"
            slow = float(np.max(np.abs(ctx.state.v))) < 0.05
            if slow and max(self.errors(ctx).values()) < ctx.init.tolerance:
                self.phase = "down"
                ctx.lower_request = True  # the runner puts the robot down before the next tick
            return None
        if self.phase == "down":
            # the robot is on the ground: switch to the dynamic QP (13) with C ← E1
            super().teardown(ctx)
            self.link_tasks = {}
            ctx.on_lifter = False
            enter_dynamic_mode(ctx)
            self.phase = "settle"
            return None
        self.settled += ctx.dt
        if self.settled >= ctx.init.settle:
            return "initialized"
        return None
