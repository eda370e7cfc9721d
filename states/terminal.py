"""Terminal states: Done (end of motion) and Failed (the controller holds the last safe posture)."""

from __future__ import annotations

from mcret.states.base import State
from mcret.states.context import Context
from mcret.tasks.link import PositionTask


class Done(State):
    """The motion is over."""

    name = "Done"
    terminal = True


class Failed(State):
    """Something went wrong: drop the tracking, hold the current link positions and posture."""

    name = "Failed"
    terminal = True
    failure = True

    def start(self, ctx: Context) -> None:
        """Freeze every free link where it is (the balance tasks stay)."""
        for name in ctx.E2:
            link = ctx.links[name]
            task = PositionTask(f"{name}/hold", link.frame_id, stiffness=10.0, weight=100.0)
            task.set_target(ctx.state.frame_pose(link.frame_id).translation.copy())
            self.add_task(ctx, task)
