"""The retargeting state machine (Algorithm 1), compiled into a ``transitions`` Machine.

The transition table reads like mc_rtc's ``[from, output, to]``; actions on transitions carry
Algorithm 1's set updates (E1 ← E1 ∪ {e_j} after Stabilize, E1 ← E1 \\ {e_j} at a leave event, once the
CoM is over the remaining support). A transition without a destination is internal: the state stays
active (no teardown, no restart) and only the action runs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from transitions import Machine

from mcret.fsm.whole_body import BlendedSegments
from mcret.motion.blend import BlendedReferences
from mcret.states.balance import add_contact, release_contact
from mcret.states.base import State
from mcret.states.context import Context
from mcret.states.init import Init
from mcret.states.release import Release
from mcret.states.stabilize import Stabilize
from mcret.states.terminal import Done, Failed
from mcret.states.track import Track

STATES = ("Init", "Track", "Stabilize", "Release", "Done", "Failed")
ACTIVE = ("Init", "Track", "Stabilize", "Release")


@dataclass(frozen=True)
class Transition:
    """``source --output--> dest``, with an optional action name run on the way."""

    source: str
    output: str
    dest: str | None  # None: internal transition (the state stays active)
    action: str | None = None


TRANSITIONS: tuple[Transition, ...] = (
    Transition("Init", "initialized", "Track", "start_clock"),
    Transition("Track", "approach", "Stabilize"),
    Transition("Track", "leave", "Release"),
    Transition("Release", "balanced", None, "remove_contact"),
    Transition("Track", "end", "Done"),
    Transition("Stabilize", "positioned", "Track", "add_contact"),
    Transition("Stabilize", "cancelled", "Track", "skip_event"),  # live only: a contact the robot cannot make
    Transition("Release", "released", "Track"),
    *(Transition(s, "fail", "Failed") for s in ACTIVE),
)


class RetargetingMachine:
    """The compiled machine. Drive it with :meth:`tick` once per control period.

    Attributes:
        ctx: the shared context.
        states: the state objects by name.
        history: visited states, in order (the initial one included).
    """

    state: str  # set by transitions

    def __init__(self, ctx: Context, overrides: dict[str, State] | None = None) -> None:
        self.ctx = ctx
        self.states: dict[str, State] = {s.name: s for s in (Init(), Track(), Stabilize(), Release(), Done(),
                                                               Failed())}
        for name, state in (overrides or {}).items():
            if name not in self.states:
                raise ValueError(f"no state {name!r} to override; states: {', '.join(self.states)}")
            self.states[name] = state
        self.history: list[str] = []
        actions: dict[str, Callable[[], None]] = {
            "start_clock": self._start_clock, "add_contact": self._add_contact,
            "remove_contact": self._remove_contact, "skip_event": self._skip_event,
        }
        states = [{"name": n, "on_enter": [self._entering(n)], "on_exit": [self._leaving(n)]} for n in STATES]
        transitions = [{"trigger": tr.output, "source": tr.source, "dest": tr.dest,
                        **({"before": [actions[tr.action]]} if tr.action else {})} for tr in TRANSITIONS]
        self.machine = Machine(model=self, states=states, transitions=transitions, initial="Init",
                               auto_transitions=False, queued=True, send_event=False)
        self._started = False

    # --------------------------------------------------------------------------------- lifecycle
    def _entering(self, name: str) -> Callable[[], None]:
        def enter() -> None:
            self.history.append(name)
            self.states[name].start(self.ctx)
        return enter

    def _leaving(self, name: str) -> Callable[[], None]:
        def leave() -> None:
            self.states[name].teardown(self.ctx)
        return leave

    def start(self) -> None:
        """Start the initial state (transitions does not call its on_enter)."""
        if not self._started:
            self._started = True
            self._entering("Init")()

    @property
    def current(self) -> State:
        """The active state object."""
        return self.states[self.state]

    @property
    def finished(self) -> bool:
        """True in Done or Failed."""
        return self.state in ("Done", "Failed")

    def tick(self) -> None:
        """Run the active state once; fire the output it returns; advance the tracking clock."""
        self.start()
        if self.finished:  # time still passes (a failed run is watched a little longer), no state runs
            self.ctx.control_time += self.ctx.dt
            return
        output = self.current.run(self.ctx)
        if output is not None:
            self.fire(output)
        self.ctx.clock.advance(self.ctx.dt)
        self.ctx.control_time += self.ctx.dt

    def abort(self, reason: str) -> None:
        """Go to Failed from any active state, recording why."""
        if self.ctx.failure_reason is None:
            self.ctx.failure_reason = reason
        if self.state in ACTIVE:
            self.fire("fail")

    def fire(self, output: str) -> None:
        """Fire a transition by its output name (a state output not valid here is a programming error)."""
        if not self.machine.get_triggers(self.state).count(output):
            raise RuntimeError(f"state {self.state} has no transition on output {output!r}")
        self.machine.events[output].trigger(self)

    # ------------------------------------------------------------------------------------ actions
    def _record(self, kind: str) -> None:
        ev = self.ctx.event
        assert ev is not None
        self.ctx.executed.append({"link": ev.link, "surface": ev.surface, "t": ev.t, "type": kind,
                                  "control_time": round(self.ctx.control_time, 6)})
        self.ctx.next_event += 1

    def _start_clock(self) -> None:
        """Tracking time starts at 0; every tracked link's reference blends from where the link is."""
        ctx = self.ctx
        ctx.clock.t = 0.0
        ctx.clock.running = True
        start = {lk.track: ctx.state.frame_pose(lk.frame_id).translation.copy()
                 for lk in ctx.links.values() if lk.track is not None}
        ctx.references = BlendedReferences(ctx.references, start, ctx.init.blend)
        if ctx.segment_references is not None:
            ctx.segment_references = BlendedSegments(ctx.segment_references,
                                                     {seg.name: seg.value(ctx.state) for seg in ctx.segments},
                                                     ctx.init.blend)

    def _add_contact(self) -> None:
        ev = self.ctx.event
        assert ev is not None
        stabilize = self.states["Stabilize"]
        assert isinstance(stabilize, Stabilize)
        _, distance, angle = stabilize.positioned(self.ctx)
        add_contact(self.ctx, ev.link, ev.surface)
        self._record("enter")
        self.ctx.executed[-1].update({"placement_error_m": distance, "placement_angle_deg": angle,
                                      "stabilize_pause_s": round(stabilize.waited, 6)})

    def _skip_event(self) -> None:
        ev = self.ctx.event
        assert ev is not None
        self._record("enter")
        self.ctx.executed[-1].update({"skipped": True, "reason": self.ctx.skip_reason})
        self.ctx.skip_reason = None
        # the link may be touching the surface: treat it as just released (it lifts off facing the surface,
        # its damper pair comes back once clear)
        self.ctx.released_at[ev.link] = self.ctx.control_time
        self.ctx.lifting[ev.link] = ev.surface
        if not self.ctx.cancel_event:  # timed out while the person still touches: hover until they leave
            self.ctx.hovering[ev.link] = ev.surface

    def _remove_contact(self) -> None:
        ev = self.ctx.event
        assert ev is not None
        release = self.states["Release"]
        assert isinstance(release, Release)
        release_contact(self.ctx, ev.link)
        self._record("leave")
        self.ctx.executed[-1].update({"com_margin_m": release.margin, "release_pause_s": round(release.waited, 6)})


def mermaid() -> str:
    """The machine as a Mermaid state diagram."""
    lines = ["stateDiagram-v2", "    [*] --> Init"]
    for tr in TRANSITIONS:
        label = tr.output + (f" / {tr.action}" if tr.action else "")
        lines.append(f"    {tr.source} --> {tr.dest or tr.source}: {label}")
    lines += ["    Done --> [*]", "    Failed --> [*]"]
    return "\n".join(lines)
