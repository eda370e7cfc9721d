"""Wave: swing one joint around where it is for a number of cycles, the rest of the robot balancing."""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from mcret.states.base import State
from mcret.states.context import Context
from mcret.tasks.whole_body import PostureTask


class WaveParams(BaseModel):
    """Parameters of a ``Wave`` state."""

    model_config = ConfigDict(extra="forbid")

    joint: str = Field(description="the joint that waves")
    amplitude: float = Field(0.3, gt=0, description="swing amplitude [rad]")
    period: float = Field(1.0, gt=0, description="one back-and-forth [s]")
    cycles: int = Field(2, ge=1, description="how many")


class Wave(State):
    """Swing ``joint`` sinusoidally around its current angle for ``cycles`` periods (a posture task on the
    joint, above the balance layer's); output ``done`` when finished."""

    name = "Wave"
    outputs = ("done", "fail")
    Params = WaveParams

    def __init__(self, params: BaseModel | None = None) -> None:
        super().__init__(params)
        self.elapsed = 0.0
        self.center = 0.0
        self.task: PostureTask | None = None

    @classmethod
    def check(cls, params: BaseModel | None, joint_names: list[str]) -> list[tuple[tuple[str | int, ...], str]]:
        """The joint must be one of the robot's."""
        if isinstance(params, WaveParams) and params.joint not in joint_names:
            return [(("joint",), f"the robot has no joint {params.joint!r}")]
        return []

    def start(self, ctx: Context) -> None:
        """A posture task on the joint only (the other joints weigh nothing in it)."""
        assert isinstance(self.params, WaveParams)
        self.elapsed = 0.0
        self.index = ctx.robot.joint_index(self.params.joint)
        self.center = float(ctx.state.q[7 + self.index])
        weights = np.zeros(ctx.robot.nv - 6)
        weights[self.index] = 1.0
        self.task = PostureTask(f"{self.name}/wave", ctx.robot.nv, ctx.state.q, stiffness=100.0, weight=100.0,
                                dim_weights=weights)
        self.add_task(ctx, self.task)

    def run(self, ctx: Context) -> str | None:
        """Move the joint's target along the wave; ``done`` after the last cycle."""
        assert isinstance(self.params, WaveParams) and self.task is not None
        self.elapsed += ctx.dt
        p = self.params
        w = 2.0 * math.pi / p.period
        target = self.task.target.copy()
        target[self.index] = self.center + p.amplitude * math.sin(w * self.elapsed)
        self.task.set_target(np.concatenate([np.zeros(7), target]))
        return "done" if self.elapsed >= p.cycles * p.period else None
