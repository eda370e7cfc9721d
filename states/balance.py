"""The balance layer shared by every dynamic state: contacts C = E1, CoM → h[E1], posture, torso.

These tasks belong to the machine, not to a state: they are set up once when the robot is put on the
ground and follow every change of E1 (Algorithm 1's "update QP (13)").
"""

from __future__ import annotations

from mcret.states.context import Context
from mcret.tasks.contact import Contact
from mcret.tasks.link import OrientationTask
from mcret.tasks.whole_body import CoMTask, PostureTask

PREFIX = "balance/"


def enter_dynamic_mode(ctx: Context) -> None:
    """Switch to the dynamic QP with C ← E1 and add the balance tasks."""
    stack = ctx.stack
    stack.set_fixed_base(False)
    stack.set_mode("dynamic")
    for name in ctx.E1:
        link = ctx.links[name]
        stack.add_contact(Contact(name, link.surface, mu=ctx.mu))
        if link.contact is not None:
            ctx.set_pair_enabled(name, link.contact, False)
    g = ctx.gains
    # the paper's CoM task is its ground projection; the height, kept at the standing height, has a
    # lower relative weight (0 to leave it free)
    com = CoMTask(PREFIX + "com", axes="xyz", stiffness=g.com.stiffness, damping=g.com.damping, weight=g.com.weight,
                  dim_weights=[1.0, 1.0, g.com_height])
    com.target = ctx.state.com.copy()
    stack.add_task(com)
    stack.add_task(PostureTask(PREFIX + "posture", ctx.robot.nv, ctx.robot.half_sitting(),
                               stiffness=g.posture.stiffness, damping=g.posture.damping,
                               weight=g.posture.weight))
    if g.base_orientation is not None:
        base = OrientationTask(PREFIX + "base_orientation", ctx.robot.base_frame_id,
                               stiffness=g.base_orientation.stiffness, damping=g.base_orientation.damping,
                               weight=g.base_orientation.weight)
        base.set_target(ctx.nominal_base.rotation)
        stack.add_task(base)
    update_com_target(ctx)


def update_com_target(ctx: Context, exclude: str | None = None) -> None:
    """CoM ground projection → centre of the support hull of E1 (less ``exclude``); the height target stays."""
    com = ctx.stack.tasks.get(PREFIX + "com")
    if isinstance(com, CoMTask):
        com.set_target(ctx.support_center(exclude))


def add_contact(ctx: Context, link: str, surface: str) -> None:
    """E2 → E1: the link is now in contact with the surface (its damper pair with that body stays off)."""
    ctx.links[link].contact = surface
    ctx.set_pair_enabled(link, surface, False)  # in contact: no damper between its bodies and the support
    ctx.stack.add_contact(Contact(link, ctx.links[link].surface, mu=ctx.mu), engage=ctx.stabilize.handoff)
    update_com_target(ctx)


def release_contact(ctx: Context, link: str) -> None:
    """E1 → E2: remove the contact, its forces ramping to zero over the hand-off time."""
    surface = ctx.links[link].contact
    ctx.links[link].contact = None
    ctx.stack.remove_contact(link, handoff=ctx.stabilize.handoff)
    ctx.released_at[link] = ctx.control_time
    if surface is not None:
        ctx.releasing[link] = surface  # its damper pair comes back once the contact has left the QP
    update_com_target(ctx)


def finish_release(ctx: Context, link: str) -> None:
    """After the hand-off: the link lifts off, facing the surface; its damper pair with the surface's
    body comes back once it is clear (see ``TrackingState.update_tracking``)."""
    surface = ctx.releasing.pop(link, None)
    if surface is not None:
        ctx.lifting[link] = surface
