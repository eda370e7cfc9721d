"""What the states share: the robot, the task stack, the scene, the links of interest, the clock."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from mcret.motion.references import References, SegmentSource
from mcret.robots.model import RobotModel, Surface
from mcret.scenario.schema import Gains, InitSpec, ReleaseSpec, StabilizeSpec

if TYPE_CHECKING:
    from mcret.states.segments import RobotSegment
from mcret.environment.scene import Scene, SceneSurface
from mcret.robots.state import RobotState
from mcret.tasks.collision import CollisionAvoidance
from mcret.tasks.stack import TaskStack
from mcret.tasks.support import contact_support_polygon, polygon_centroid


@dataclass
class LinkRuntime:
    """A link of interest during a run.

    Attributes:
        name: scenario name of the link.
        surface: the robot contact surface used by the link.
        frame_id: Pinocchio id of that surface frame.
        bodies: the robot collision bodies of the link and its contact links (while the link is put on a
            surface, the damper pairs of the link's own body with the surface's body are off and those of its
            contact links let them touch it but not go into it; in contact, all of them are off).
        track: reference track name (None: not tracked).
        contact: environment surface the link is on (E1), or None (E2).
        touch_bodies: the contact links among ``bodies``.
    """

    name: str
    surface: Surface
    frame_id: int
    bodies: list[str]
    track: str | None
    contact: str | None = None
    touch_bodies: tuple[str, ...] = ()


@dataclass
class ContactEvent:
    """η = (link, surface, t, type).

    Attributes:
        ended: live: the person's contact is over already (set by the live session on an enter event the
            robot has not made yet; Stabilize then gives it up).
    """

    link: str
    surface: str
    t: float
    type: str
    ended: bool = False


@dataclass
class Clock:
    """The tracking clock (owned by the machine): it pauses while a contact is being positioned."""

    t: float = 0.0
    running: bool = False
    paused: bool = False

    def advance(self, dt: float) -> None:
        """Move on by dt [s] unless stopped or paused."""
        if self.running and not self.paused:
            self.t += dt


@dataclass
class Context:
    """Everything a state may read or configure during a tick."""

    robot: RobotModel
    state: RobotState
    stack: TaskStack
    scene: Scene
    references: References
    links: dict[str, LinkRuntime]
    events: list[ContactEvent]
    gains: Gains
    stabilize: StabilizeSpec
    init: InitSpec
    mu: float
    dt: float
    collisions: CollisionAvoidance | None = None
    release: ReleaseSpec = field(default_factory=ReleaseSpec)
    clock: Clock = field(default_factory=Clock)
    next_event: int = 0
    control_time: float = 0.0
    nominal_base: pin.SE3 = field(default_factory=pin.SE3.Identity)
    on_lifter: bool = True
    live: bool = False  # the motion streams in: time cannot wait, an event the robot cannot make is skipped
    hovering: dict[str, str] = field(default_factory=dict)  # live: link → surface of a skipped contact
    executed: list[dict[str, object]] = field(default_factory=list)
    released_at: dict[str, float] = field(default_factory=dict)
    releasing: dict[str, str] = field(default_factory=dict)
    lifting: dict[str, str] = field(default_factory=dict)
    stabilizing: str | None = None
    segments: list[RobotSegment] = field(default_factory=list)  # whole-body tracking: the robot segments
    segment_references: SegmentSource | None = None  # ... and the person's (blended from the start of tracking)

    @property
    def E1(self) -> list[str]:
        """Links in contact."""
        return [n for n, lk in self.links.items() if lk.contact is not None]

    @property
    def E2(self) -> list[str]:
        """Links not in contact."""
        return [n for n, lk in self.links.items() if lk.contact is None]

    @property
    def event(self) -> ContactEvent | None:
        """The next contact event, if any."""
        return self.events[self.next_event] if self.next_event < len(self.events) else None

    def surface(self, name: str) -> SceneSurface:
        """An environment surface."""
        return self.scene.surfaces[name]

    def reference(self, link: str, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The reference of a link at tracking time t (world)."""
        track = self.links[link].track
        if track is None:
            p = self.state.frame_pose(self.links[link].frame_id).translation.copy()
            return p, np.zeros(3), np.zeros(3)
        return self.references.sample(track, t)

    def support_hull(self, exclude: str | None = None) -> np.ndarray:
        """Counter-clockwise vertices (k, 2) of the hull of the ground projections of the weight-bearing active
        contacts' corners (releasing contacts and ``exclude`` left out; see
        :func:`~mcret.tasks.support.contact_support_polygon`)."""
        return contact_support_polygon((c.surface, self.state.frame_pose(c.frame_id))
                                       for c in self.stack.contacts.values()
                                       if not c.releasing and c.name != exclude)

    def support_center(self, exclude: str | None = None) -> np.ndarray:
        """h[E1]: centre (2,) of :meth:`support_hull` [m]."""
        return polygon_centroid(self.support_hull(exclude))

    def set_pair_enabled(self, link: str, surface: str, enabled: bool) -> None:
        """Enable or disable the dampers between a link's bodies (its own and its contact links') and the body
        holding a surface, at their configured distances."""
        if self.collisions is None:
            return
        other = self.surface(surface).body
        for body in self.links[link].bodies:
            self.collisions.set_enabled(body, other, enabled)
            self.collisions.set_touching(body, other, False)

    def let_touch(self, link: str, surface: str) -> None:
        """A link being put on a surface: its own body's damper with the surface's body is off, its contact
        links' dampers let them touch that body but not go into it (until :meth:`set_pair_enabled`)."""
        if self.collisions is None:
            return
        runtime, other = self.links[link], self.surface(surface).body
        for body in runtime.bodies:
            touch = body in runtime.touch_bodies
            self.collisions.set_enabled(body, other, touch)
            self.collisions.set_touching(body, other, touch)
