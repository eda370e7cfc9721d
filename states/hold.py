"""Hold: keep every free link where it is for a while, balancing on the contacts E1."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from mcret.states.base import State
from mcret.states.context import Context
from mcret.tasks.link import PositionTask


class HoldParams(BaseModel):
    """Parameters of a ``Hold`` state."""

    model_config = ConfigDict(extra="forbid")

    duration: float = Field(1.0, gt=0, description="how long to hold [s]")
    stiffness: float = Field(10.0, gt=0, description="K of the hold tasks [1/s²]")
    weight: float = Field(100.0, gt=0, description="weight of the hold tasks")


class Hold(State):
    """Keep the current targets: every free link (E2) holds the world position it had when the state started,
    the contacts and the balance layer stay; after ``duration`` seconds of control time the output is
    ``done``. The tracking clock does not move unless it was already running."""

    name = "Hold"
    outputs = ("done", "fail")
    Params = HoldParams

    def __init__(self, params: BaseModel | None = None) -> None:
        super().__init__(params)
        self.elapsed = 0.0

    def start(self, ctx: Context) -> None:
        """A position task at each free link's current place."""
        assert isinstance(self.params, HoldParams)
        self.elapsed = 0.0
        for name in ctx.E2:
            link = ctx.links[name]
            task = PositionTask(f"{name}/hold", link.frame_id, stiffness=self.params.stiffness,
                                weight=self.params.weight)
            task.set_target(ctx.state.frame_pose(link.frame_id).translation.copy())
            self.add_task(ctx, task)

    def run(self, ctx: Context) -> str | None:
        """``done`` once ``duration`` has passed."""
        assert isinstance(self.params, HoldParams)
        self.elapsed += ctx.dt
        return "done" if self.elapsed >= self.params.duration - 1e-9 else None
