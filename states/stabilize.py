"""Stabilize: QP (16) — put link e_j on surface s_j before the contact is added; time pauses at t_j."""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel

from mcret.states.base import Failure, TrackingState
from mcret.states.context import Context
from mcret.tasks.link import ContactNormalTask, PositionTask


class Stabilize(TrackingState):
    """Position and orient the link of the next enter event on its surface.

    The link goes to x_surf, the projection of its human reference at t_j onto the surface along the
    surface normal, with the contact-normal task φ → 1; the other free links keep tracking. While the
    link is still far from parallel to the surface it aims ``approach`` metres above x_surf (down to 0.3
    ``approach`` as the normal angle closes from 20° to the completion angle), so no corner is driven into
    the surface before the link is turned; once turned and within half the completion distance of x_surf
    it descends, aiming ``press`` below the surface, and hovers again to re-centre if it slides out of
    the completion distance on the way down. The clock stops at t_j until the contact is positioned
    (distance and normal angle below the completion thresholds, the link touching the surface); then the
    output ``positioned`` lets the machine add the contact (E2 → E1).
    """

    name = "Stabilize"
    outputs = ("positioned", "cancelled", "fail")

    def __init__(self, params: BaseModel | None = None) -> None:
        super().__init__(params)
        self.link = ""
        self.surface = ""
        self.skip_reason: str | None = None
        self.target = np.zeros(3)
        self.waited = 0.0
        self.approach = 0.03
        self.descending = False
        self.pair_disabled = False
        self.normal = np.zeros(3)
        self.position_task: PositionTask | None = None
        self.normal_task: ContactNormalTask | None = None

    def start(self, ctx: Context) -> None:
        """Add the positioning and normal tasks of e_j, and the trackers of the other free links."""
        event = ctx.event
        assert event is not None and event.type == "enter"
        self.link, self.surface = event.link, event.surface
        self.skip_reason = None
        link = ctx.links[event.link]
        surface = ctx.surface(event.surface)
        reference, _, _ = ctx.reference(event.link, event.t)
        self.target = surface.project(reference)
        self.normal = surface.normal.copy()
        g, gn = ctx.gains.stabilize, ctx.gains.normal
        self.position_task = PositionTask(f"{event.link}/stabilize", link.frame_id, stiffness=g.stiffness,
                                          damping=g.damping, weight=g.weight)
        self.position_task.set_target(self.target)
        self.add_task(ctx, self.position_task)
        self.normal_task = ContactNormalTask(f"{event.link}/normal", link.frame_id, surface.normal,
                                             stiffness=gn.stiffness, weight=gn.weight)
        self.add_task(ctx, self.normal_task)
        self.descending = False  # the damper with the surface's body is switched off once aligned
        self.pair_disabled = False
        ctx.stabilizing = event.link
        self.waited = 0.0
        self.start_tracking(ctx, skip=(event.link,))

    def positioned(self, ctx: Context) -> tuple[bool, float, float]:
        """(positioned?, surface-centre distance to x_surf [m], normal angle [deg]).

        Positioned: close to x_surf, turned to face the surface, and touching it (the centre within
        ``touch`` of the surface plane) — a contact added in the air would lean on nothing. A centre pressed
        below the plane (possible without a simulator) counts as on it: the distance is the in-plane one
        plus the height above the surface.
        """
        assert self.position_task is not None and self.normal_task is not None
        here = ctx.state.frame_pose(self.position_task.frame_id).translation
        offset = here - self.target
        height = float(offset @ self.normal)  # above the surface (> 0) or pressed into it (< 0, no simulator)
        in_plane = offset - self.normal * height
        distance = float(np.hypot(np.linalg.norm(in_plane), max(height, 0.0)))
        phi = float(np.clip(self.normal_task.value(ctx.state)[0], -1.0, 1.0))
        angle = math.degrees(math.acos(phi))
        touching = height <= ctx.stabilize.completion.touch
        ok = distance <= ctx.stabilize.completion.distance and angle <= ctx.stabilize.completion.angle_deg and touching
        return ok, distance, angle

    def run(self, ctx: Context) -> str | Failure | None:
        """Stabilise; pause the clock at t_j; output ``positioned`` once positioned at t = t_j."""
        event = ctx.event
        assert event is not None
        if ctx.clock.t >= event.t - 1e-9:
            ctx.clock.t = event.t
            ctx.clock.paused = True
            self.waited += ctx.dt
        self.update_tracking(ctx)
        assert self.position_task is not None and self.normal_task is not None
        phi = float(np.clip(self.normal_task.value(ctx.state)[0], -1.0, 1.0))
        aligned = 2.0 * ctx.stabilize.completion.angle_deg
        angle_now = math.degrees(math.acos(phi))
        here = ctx.state.frame_pose(self.position_task.frame_id).translation
        offset = here - self.target
        in_plane = float(np.linalg.norm(offset - self.normal * (offset @ self.normal)))
        if self.descending and in_plane > ctx.stabilize.completion.distance:
            # slid off x_surf on the way down (a corner touched first and friction dragged it): hover above
            # x_surf again and re-centre; the damper pair stays off, the link may already be touching
            self.descending = False
        if not self.descending and angle_now <= aligned and in_plane <= 0.5 * ctx.stabilize.completion.distance:
            # turned and above x_surf, with half the tolerance left for sliding on the way down: go straight
            # down (once touching, friction would stop any sliding)
            self.descending = True
            if not self.pair_disabled:
                ctx.let_touch(event.link, event.surface)  # now the link is meant to touch it
                self.pair_disabled = True
        if self.descending:  # aim a little below the surface: the link reaches it at a small speed; once
            # on it, at the surface itself (without a simulator nothing stops a pressing link, and pressing one
            # end of the surface in tilts it)
            on_it = float(offset @ self.normal) <= 0.0
            press = 0.0 if on_it else ctx.stabilize.completion.press
            self.position_task.set_target(self.target - self.normal * press)
        else:
            lift = max(float(np.clip((angle_now - aligned) / (20.0 - aligned), 0.0, 1.0)), 0.3)
            self.position_task.set_target(self.target + self.normal * self.approach * lift)
        ok, distance, angle = self.positioned(ctx)
        self.skip_reason = None
        if event.ended:  # live: the person has already left the surface again
            self.skip_reason = f"the {event.link} contact ended before it was positioned"
            return "cancelled"
        if ok and ctx.clock.paused:
            return "positioned"
        if self.waited > ctx.stabilize.completion.timeout:
            message = (f"contact {event.link} on {event.surface} not positioned {ctx.stabilize.completion.timeout} s "
                       f"after t = {event.t} s (distance {distance * 1000:.1f} mm, angle {angle:.1f}°)")
            if ctx.live:  # the person moves on: skip this contact rather than stop
                self.skip_reason = message
                return "cancelled"
            return Failure(message)
        return None

    def report(self, ctx: Context) -> dict[str, object]:
        """The placement just made: its distance [m] and angle [deg] from x_surf, and how long the clock
        was paused for it [s]."""
        if self.skip_reason is not None:  # given up (live): why, and whether the person still touches
            event = ctx.event
            return {"skipped": True, "reason": self.skip_reason, "ended": bool(event is not None and event.ended)}
        _, distance, angle = self.positioned(ctx)
        return {"placement_error_m": distance, "placement_angle_deg": angle,
                "stabilize_pause_s": round(self.waited, 6)}

    def teardown(self, ctx: Context) -> None:
        """Remove the state's tasks; the clock runs again. A link that was let touch its surface and did not get
        into contact (a skipped or failed placement) gets its dampers with that surface back."""
        super().teardown(ctx)
        if self.pair_disabled and ctx.links[self.link].contact is None and self.surface:
            ctx.set_pair_enabled(self.link, self.surface, True)
        self.pair_disabled = False
        ctx.clock.paused = False
        ctx.stabilizing = None
