"""Posture: bring the joints to a posture (the robot module's half-sitting, or given joint values) with the
contacts held."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from mcret.states.base import Failure, State
from mcret.states.context import Context
from mcret.tasks.whole_body import PostureTask


class PostureParams(BaseModel):
    """Parameters of a ``Posture`` state."""

    model_config = ConfigDict(extra="forbid")

    posture: Literal["half_sitting"] | dict[str, float] = Field("half_sitting", description=(
        "half_sitting (the robot module's), or joint name → angle [rad] (the other joints: half-sitting)"))
    stiffness: float = Field(10.0, gt=0, description="K of the posture task [1/s²]")
    weight: float = Field(100.0, gt=0, description="weight of the posture task (the balance layer's is 1)")
    tolerance_deg: float = Field(2.0, gt=0, description="every joint this close to the posture: reached [deg]")
    timeout: float = Field(10.0, gt=0, description="fail if not reached after this long [s]")


class Posture(State):
    """Drive the actuated joints to a posture with a posture task above the balance layer's; the contacts E1
    and the CoM task stay. Outputs: ``reached`` when every joint is within ``tolerance_deg`` and still,
    ``fail`` after ``timeout``."""

    name = "Posture"
    outputs = ("reached", "fail")
    Params = PostureParams

    def __init__(self, params: BaseModel | None = None) -> None:
        super().__init__(params)
        self.elapsed = 0.0
        self.target = np.zeros(0)

    @classmethod
    def check(cls, params: BaseModel | None, joint_names: list[str]) -> list[tuple[tuple[str | int, ...], str]]:
        """Every joint of a given posture must be one of the robot's."""
        if not isinstance(params, PostureParams) or not isinstance(params.posture, dict):
            return []
        return [(("posture", joint), f"the robot has no joint {joint!r}") for joint in params.posture
                if joint not in joint_names]

    def target_joints(self, ctx: Context) -> np.ndarray:
        """The posture's actuated joint values [rad] (names checked against the robot)."""
        assert isinstance(self.params, PostureParams)
        q = ctx.robot.half_sitting()[7:].copy()
        if isinstance(self.params.posture, dict):
            for joint, value in self.params.posture.items():
                q[ctx.robot.joint_index(joint)] = value
        return q

    def start(self, ctx: Context) -> None:
        """The posture task."""
        assert isinstance(self.params, PostureParams)
        self.elapsed = 0.0
        self.target = self.target_joints(ctx)
        full = np.concatenate([np.zeros(7), self.target])
        self.add_task(ctx, PostureTask(f"{self.name}/posture", ctx.robot.nv, full, stiffness=self.params.stiffness,
                                       weight=self.params.weight))

    def run(self, ctx: Context) -> str | Failure | None:
        """``reached`` when every joint is within the tolerance and slower than 0.05 rad/s."""
        assert isinstance(self.params, PostureParams)
        self.elapsed += ctx.dt
        error = np.abs(ctx.state.q[7:] - self.target).max()
        if error <= math.radians(self.params.tolerance_deg) and np.abs(ctx.state.v[6:]).max() < 0.05:
            return "reached"
        if self.elapsed > self.params.timeout:
            return Failure(f"{self.name}: posture not reached {self.params.timeout} s after it started "
                           f"(largest joint error {math.degrees(error):.1f}°)")
        return None
