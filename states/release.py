"""Release: at t_j of a leave event the contact is removed (E1 → E2) with a force hand-off."""

from __future__ import annotations

from mcret.states.balance import finish_release
from mcret.states.base import TrackingState
from mcret.states.context import Context


class Release(TrackingState):
    """Wait for the released contact's forces to reach zero (the other free links keep tracking).

    The E1 → E2 change itself is the transition's action (Algorithm 1); this state only lasts the
    hand-off. Output ``released`` when the contact has left the QP.
    """

    name = "Release"

    def __init__(self) -> None:
        super().__init__()
        self.link = ""

    def start(self, ctx: Context) -> None:
        """Track the other free links."""
        self.link = str(ctx.executed[-1]["link"]) if ctx.executed else ""
        self.start_tracking(ctx, skip=(self.link,))

    def run(self, ctx: Context) -> str | None:
        """Output ``released`` once the hand-off is over."""
        self.update_tracking(ctx)
        if self.link not in ctx.stack.contacts:
            finish_release(ctx, self.link)
            return "released"
        return None
