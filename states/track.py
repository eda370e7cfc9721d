"""Track: QP (13), the free links follow the human; watches the next contact event (Algorithm 1)."""

from __future__ import annotations

from pydantic import BaseModel

from mcret.states.balance import update_com_target
from mcret.states.base import TrackingState
from mcret.states.context import ContactEvent, Context
from mcret.tasks.link import ContactNormalTask


class Track(TrackingState):
    """Track the human with E2 links; CoM → h[E1].

    Outputs: ``approach`` when t ≥ t_j − t_ε before an enter event, ``leave`` when t ≥ t_j of a leave
    event, ``end`` when the motion is over and no event is left.

    From t_j − t_ε − ``prealign`` on, the link of the next enter event also turns its contact surface
    towards the environment surface (the contact-normal task, with the normal gains), so that Stabilize
    starts from a link that already faces its surface instead of one the posture and collision terms have
    left turned any way.
    """

    name = "Track"
    outputs = ("approach", "leave", "end", "fail")

    def __init__(self, params: BaseModel | None = None) -> None:
        super().__init__(params)
        self.prealigning: ContactNormalTask | None = None

    def start(self, ctx: Context) -> None:
        """Add the trackers of every free link."""
        self.prealigning = None
        self.start_tracking(ctx)
        update_com_target(ctx)

    def run(self, ctx: Context) -> str | None:
        """Update the references and decide the next step of Algorithm 1."""
        event = ctx.event
        t = ctx.clock.t
        if event is not None:
            if event.type == "leave" and t >= event.t - 1e-9:
                return "leave"
            if event.type == "enter" and t >= event.t - ctx.stabilize.t_epsilon - 1e-9:
                return "approach"
            self._prealign(ctx, event, t)
        elif t >= ctx.references.end - 1e-9:
            return "end"
        self.update_tracking(ctx)
        return None

    def _prealign(self, ctx: Context, event: ContactEvent, t: float) -> None:
        """Add the contact-normal task of the next enter event's link once its pre-alignment window opens."""
        if (self.prealigning is not None or event.type != "enter" or event.link not in self.trackers
                or ctx.stabilize.prealign <= 0
                or t < event.t - ctx.stabilize.t_epsilon - ctx.stabilize.prealign - 1e-9):
            return
        gn = ctx.gains.normal
        self.prealigning = ContactNormalTask(f"{event.link}/prealign", ctx.links[event.link].frame_id,
                                             ctx.surface(event.surface).normal, stiffness=gn.stiffness,
                                             weight=gn.weight)
        self.add_task(ctx, self.prealigning)
