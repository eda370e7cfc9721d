"""The state lifecycle (as in mc_rtc): ``start`` once, ``run`` every tick, ``teardown`` once.

A state leaves no task behind: everything it adds through :meth:`State.add_task` is removed by
:meth:`State.teardown`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
from pydantic import BaseModel

from mcret.scenario.schema import Gain
from mcret.states.context import Context
from mcret.tasks.base import Task
from mcret.tasks.link import ContactNormalTask, PositionTask

LIFT_OFF = 0.03  # [m] a released link keeps facing its surface until it is this far from it


@dataclass(frozen=True)
class Request:
    """What a state asks of the runner instead of an output (the machine hands it over, no transition fires):
    ``lower`` puts the robot, hanging on the lifter, down on the ground before the next tick."""

    kind: Literal["lower"]


LOWER = Request("lower")


@dataclass(frozen=True)
class Failure:
    """The ``fail`` output with the state's verdict: why the run stops (the machine records it)."""

    reason: str
    output: str = "fail"


class State:
    """Base class of the machine's states (a *state type*; a scenario's ``states:`` block names instances).

    Class attributes:
        outputs: every output :meth:`run` may return (the transition table is checked against them).
        Params: the pydantic model of the type's parameters in a scenario's ``states:`` entry (None: none).
        terminal: a state the machine ends in (no transition leaves it).
        failure: a terminal state that means the run failed.
    """

    name = "State"
    outputs: ClassVar[tuple[str, ...]] = ()
    Params: ClassVar[type[BaseModel] | None] = None
    terminal: ClassVar[bool] = False
    failure: ClassVar[bool] = False

    def __init__(self, params: BaseModel | None = None) -> None:
        """Args: params: the state's parameters (a :attr:`Params` instance); None gives the type's defaults."""
        self._added: list[str] = []
        self.params = params if params is not None or self.Params is None else self.Params()

    @classmethod
    def check(cls, params: BaseModel | None, joint_names: list[str]) -> list[tuple[tuple[str | int, ...], str]]:
        """Problems of a state's parameters that need the robot (its joint names): (field path, message)."""
        return []

    def report(self, ctx: Context) -> dict[str, object]:
        """Figures of the step that just completed, for the executed-event record (a transition's action
        reads them from the state it leaves)."""
        return {}

    def start(self, ctx: Context) -> None:
        """Configure the stack when the state becomes active."""

    def run(self, ctx: Context) -> str | Failure | Request | None:
        """One control tick; return the output that triggers a transition (``fail`` as a :class:`Failure`
        with its reason), a :class:`Request` to the runner, or None."""
        return None

    def teardown(self, ctx: Context) -> None:
        """Remove every task this state added."""
        for name in self._added:
            if name in ctx.stack.tasks:
                ctx.stack.remove_task(name)
        self._added.clear()

    # ----------------------------------------------------------------------------------- helpers
    def add_task(self, ctx: Context, task: Task) -> Task:
        """Add a task to the shared stack and remember to remove it on teardown."""
        ctx.stack.add_task(task)
        self._added.append(task.name)
        return task

    @property
    def added_tasks(self) -> list[str]:
        """Names of the tasks this state has added and not yet removed."""
        return list(self._added)


SEGMENT_RAMP = 1.0  # [s] an arm's whole-body tasks take this long to come back to full weight after a release


class TrackingState(State):
    """A state that tracks the human reference with the free (E2) links (eq. 9, tracking gains)."""

    def __init__(self, params: BaseModel | None = None) -> None:
        super().__init__(params)
        self.trackers: dict[str, PositionTask] = {}
        self.lift_normals: dict[str, ContactNormalTask] = {}
        self.segment_tasks: dict[str, Task] = {}

    def start_tracking(self, ctx: Context, skip: tuple[str, ...] = ()) -> None:
        """Add a world-position tracking task for every free, tracked link not in ``skip``."""
        g: Gain = ctx.gains.track
        self.trackers = {}
        for name in ctx.E2:
            link = ctx.links[name]
            if link.track is None or name in skip or name in ctx.stack.contacts:
                continue
            task = PositionTask(f"{name}/track", link.frame_id, stiffness=g.stiffness, damping=g.damping,
                                weight=g.weight, max_error=g.max_error)
            self.trackers[name] = task
            self.add_task(ctx, task)
        self.lift_normals = {}
        for name, surface in ctx.lifting.items():
            if name in self.trackers:
                gn = ctx.gains.normal
                self.lift_normals[name] = ContactNormalTask(f"{name}/lift_normal", ctx.links[name].frame_id,
                                                            ctx.surface(surface).normal, stiffness=gn.stiffness,
                                                            weight=gn.weight)
                self.add_task(ctx, self.lift_normals[name])
        self.segment_tasks = {}
        busy = set(skip) | set(ctx.E1)  # a hand put on a surface or in contact leaves its arm to the contact
        for seg in ctx.segments:
            if not busy.intersection(seg.arm_of):
                self.segment_tasks[seg.name] = self.add_task(ctx, seg.make_task())
        self.update_tracking(ctx)

    def update_tracking(self, ctx: Context) -> None:
        """Set every tracker's reference (position, velocity, acceleration) at the clock's time; the segment
        tasks' too (an arm's weight ramps in over ``SEGMENT_RAMP`` after its hand was released)."""
        t = ctx.clock.t
        if self.segment_tasks and ctx.segment_references is not None:
            for seg in ctx.segments:
                task = self.segment_tasks.get(seg.name)
                if task is None:
                    continue
                value, rate = ctx.segment_references.sample(seg.name, t)
                seg.set_target(task, value, np.zeros(3) if ctx.clock.paused else rate)
                released = max((ctx.released_at.get(link, -np.inf) for link in seg.arm_of), default=-np.inf)
                task.weight = seg.gain.weight * float(np.clip((ctx.control_time - released) / SEGMENT_RAMP, 0, 1))
        for name, task in self.trackers.items():
            p, v, a = ctx.reference(name, t)
            if ctx.clock.paused:  # time stands still: hold the reference, no feed-forward
                v, a = np.zeros(3), np.zeros(3)
            if name in ctx.hovering:  # live, contact skipped: stay above the surface the person touches
                surface = ctx.surface(ctx.hovering[name])
                height = surface.height_of(p)
                if surface.contains(p, margin=-0.05) and height < LIFT_OFF:
                    p = p + surface.normal * (LIFT_OFF - height)
                    v, a = v - surface.normal * (v @ surface.normal), np.zeros(3)
            task.set_target(p, v, a)
        for name in list(self.lift_normals):  # lifted off far enough: the link may turn freely again
            here = ctx.state.frame_pose(ctx.links[name].frame_id).translation
            height = ctx.surface(ctx.lifting[name]).height_of(here)
            if height > LIFT_OFF:
                ctx.stack.remove_task(self.lift_normals.pop(name).name)
                self._added.remove(f"{name}/lift_normal")
                ctx.set_pair_enabled(name, ctx.lifting.pop(name), True)

    def teardown(self, ctx: Context) -> None:
        """Remove the trackers (and anything else added)."""
        super().teardown(ctx)
        self.trackers = {}
        self.segment_tasks = {}
        self.lift_normals = {}
