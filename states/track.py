"""Track: QP (13), the free links follow the human; watches the next contact event (Algorithm 1)."""

from __future__ import annotations

from mcret.states.balance import update_com_target
from mcret.states.base import TrackingState
from mcret.states.context import Context


class Track(TrackingState):
    """Track the human with E2 links; CoM → h[E1].

    Outputs: ``approach`` when t ≥ t_j − t_ε before an enter event, ``leave`` when t ≥ t_j of a leave
    event, ``end`` when the motion is over and no event is left.
    """

    name = "Track"

    def start(self, ctx: Context) -> None:
        """Add the trackers of every free link."""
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
        elif t >= ctx.references.end - 1e-9:
            return "end"
        self.update_tracking(ctx)
        return None
