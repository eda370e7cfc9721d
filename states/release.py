"""Release: a leave event at t_j. The CoM first moves over the support that remains, then the contact is
removed (E1 → E2) with a force hand-off.

Removing a hand that carries part of the weight while the CoM is still above the old, larger support
polygon would leave the robot leaning on nothing: the CoM target moves to h[E1 \\ {e_j}] and the clock
stands at t_j until the CoM ground projection is ``com_margin`` inside that polygon and slower than
``com_speed`` (the mirror image of Stabilize before a contact is added). Only then does the output
``balanced`` let the machine remove the contact.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel

from mcret.states.balance import finish_release, update_com_target
from mcret.states.base import Failure, TrackingState
from mcret.states.context import Context
from mcret.tasks.support import signed_margin


class Release(TrackingState):
    """Shift the CoM over the remaining support (clock paused), then wait for the force hand-off.

    Outputs ``balanced`` once the CoM is over the remaining support (the machine then removes the
    contact), ``released`` when the contact has left the QP, ``fail`` on timeout.
    """

    name = "Release"
    outputs = ("balanced", "released", "fail")

    def __init__(self, params: BaseModel | None = None) -> None:
        super().__init__(params)
        self.link = ""
        self.handing_off = False
        self.waited = 0.0
        self.margin = 0.0

    def start(self, ctx: Context) -> None:
        """Aim the CoM at the support that will remain; track the other free links."""
        event = ctx.event
        assert event is not None and event.type == "leave"
        self.link = event.link
        self.handing_off = False
        self.waited = 0.0
        update_com_target(ctx, exclude=self.link)
        self.start_tracking(ctx, skip=(self.link,))

    def balance(self, ctx: Context) -> tuple[bool, float, float]:
        """(over the remaining support?, CoM margin inside it [m], CoM ground speed [m/s])."""
        margin = signed_margin(ctx.state.com[:2], ctx.support_hull(exclude=self.link))
        speed = float(np.linalg.norm(ctx.state.com_velocity[:2]))
        return margin >= ctx.release.com_margin and speed <= ctx.release.com_speed, margin, speed

    def report(self, ctx: Context) -> dict[str, object]:
        """The release just made: the CoM margin [m] inside the remaining support and the pause [s]."""
        return {"com_margin_m": self.margin, "release_pause_s": round(self.waited, 6)}

    def run(self, ctx: Context) -> str | Failure | None:
        """Balance first (clock at t_j), then wait until the hand-off is over."""
        self.update_tracking(ctx)
        if self.handing_off:
            if self.link not in ctx.stack.contacts:
                finish_release(ctx, self.link)
                return "released"
            return None
        event = ctx.event
        assert event is not None
        ctx.clock.paused = True  # at t_j (within the tick that fired the leave event)
        ok, self.margin, speed = self.balance(ctx)
        if ok:
            self.handing_off = True
            ctx.clock.paused = False
            return "balanced"
        self.waited += ctx.dt
        if self.waited > ctx.release.timeout:
            return Failure(f"cannot release {self.link}: the CoM is not over the remaining support "
                           f"{ctx.release.timeout} s after t = {event.t} s (margin {self.margin * 1000:.0f} mm, "
                           f"needed {ctx.release.com_margin * 1000:.0f} mm; speed {speed:.3f} m/s)")
        return None

    def teardown(self, ctx: Context) -> None:
        """Remove the trackers; the clock runs again."""
        super().teardown(ctx)
        ctx.clock.paused = False
