"""The retargeting state machine (Algorithm 1), compiled into a ``transitions`` Machine.

The transition table reads like mc_rtc's ``[from, output, to]``; actions on transitions carry
Algorithm 1's set updates (E1 ← E1 ∪ {e_j} after Stabilize, E1 ← E1 \\ {e_j} at a leave event, once the
CoM is over the remaining support). A transition without a destination is internal: the state stays
active (no teardown, no restart) and only the action runs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError
from transitions import Machine

from mcret.errors import InputError, UnknownNameError
from mcret.motion.blend import BlendedReferences
from mcret.scenario.loader import LoadedScenario, Problems
from mcret.states.balance import add_contact, release_contact
from mcret.states.base import Failure, Request, State
from mcret.states.context import Context
from mcret.states.registry import available_state_types, state_type
from mcret.states.segments import BlendedSegments

STATES = ("Init", "Track", "Stabilize", "Release", "Done", "Failed")  # Algorithm 1's, each of its own type
ACTIVE = ("Init", "Track", "Stabilize", "Release")
INITIAL = STATES[0]  # where every machine starts
ACTIONS = ("start_clock", "add_contact", "remove_contact", "skip_event")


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


@dataclass(frozen=True)
class MachineSpec:
    """A compiled machine: each state's type and parameters, and the transition table.

    Attributes:
        types: state name → state type name (:mod:`mcret.states.registry`), the initial state ``Init`` first.
        params: state name → its validated parameters (None: the type's defaults).
        transitions: the table.
    """

    types: dict[str, str]
    params: dict[str, BaseModel | None]
    transitions: tuple[Transition, ...]

    @property
    def names(self) -> list[str]:
        """State names, in declaration order (the run log's state index)."""
        return list(self.types)


DEFAULT_SPEC = MachineSpec({n: n for n in STATES}, {n: None for n in STATES}, TRANSITIONS)


@dataclass(frozen=True)
class SpecProblem:
    """Something wrong in a scenario's ``states:``/``transitions:`` blocks: where, what, and the names that
    were valid there."""

    loc: tuple[str | int, ...]
    message: str
    near: str | None = None
    among: tuple[str, ...] = ()


def compile_spec(states: dict[str, tuple[str, dict[str, Any]]], rows: list[list[str]],
                 joint_names: list[str] | None = None) -> tuple[MachineSpec, list[SpecProblem]]:
    """Compile a scenario's states and transition rows over Algorithm 1's machine.

    Args:
        states: state name → (type name, parameters) of the scenario's ``states:`` block.
        rows: the ``transitions:`` rows, ``[from, output, to]`` or ``[from, output, to, action]``.
        joint_names: the robot's joints, for the parameters that name them.

    Returns:
        the machine and every problem found (unknown names, outputs a type does not have, unreachable states,
        states with no way out); the machine is only usable when there are none.
    """
    problems: list[SpecProblem] = []
    types = {n: n for n in STATES}
    params: dict[str, BaseModel | None] = {n: None for n in STATES}
    classes: dict[str, type[State] | None] = {}
    installed = list(available_state_types())
    for name, (base, values) in states.items():
        try:
            cls = state_type(base)
        except UnknownNameError:
            problems.append(SpecProblem(("states", name, "base"), f"unknown state type {base!r}; installed "
                                        f"state types: {', '.join(installed)}", base, tuple(installed)))
            cls = None
        except InputError as exc:  # an installed plugin that does not load, or is not a State
            problems.append(SpecProblem(("states", name, "base"), str(exc)))
            cls = None
        if cls is None:
            classes[name] = None
            types[name] = base
            continue
        classes[name] = cls
        types[name] = base
        if cls.Params is None:
            if values:
                problems.append(SpecProblem(("states", name, next(iter(values))),
                                            f"state type {base} takes no parameters"))
            params[name] = None
            continue
        try:
            params[name] = cls.Params.model_validate(values)
            for field_path, message in cls.check(params[name], joint_names or []):
                problems.append(SpecProblem(("states", name, *field_path), f"{base}: {message}",
                                            str(field_path[-1]), tuple(joint_names or ())))
        except ValidationError as exc:
            for err in exc.errors():
                field = tuple(err["loc"])
                known = tuple(cls.Params.model_fields)
                near = str(field[0]) if field and err["type"] == "extra_forbidden" else None
                problems.append(SpecProblem(("states", name, *field), f"{base}: {err['msg']}", near,
                                            known if near else ()))
    for name in types:
        if name not in classes:
            classes[name] = _default_class(types[name])
    table = {(tr.source, tr.output): tr for tr in TRANSITIONS}
    for i, row in enumerate(rows):
        if len(row) not in (3, 4):
            problems.append(SpecProblem(("transitions", i), f"a transition is [from, output, to] or [from, output, "
                                        f"to, action], not {len(row)} names"))
            continue
        source, output, dest = row[:3]
        action = row[3] if len(row) == 4 else None
        ok = True
        for k, state in ((0, source), (2, dest)):
            if state not in types:
                problems.append(SpecProblem(("transitions", i, k), f"unknown state {state!r}", state,
                                            tuple(types)))
                ok = False
        cls = classes.get(source)
        if ok and cls is not None and output not in cls.outputs:
            problems.append(SpecProblem(("transitions", i, 1), f"state {source} ({types[source]}) has no output "
                                        f"{output!r}", output, cls.outputs))
            ok = False
        if action is not None and action not in ACTIONS:
            problems.append(SpecProblem(("transitions", i, 3), f"unknown action {action!r}", action, ACTIONS))
            ok = False
        if ok:
            table[(source, output)] = Transition(source, output, dest, action)
    for name, cls in classes.items():  # every non-terminal state of a new type can fail
        if name not in STATES and cls is not None and "fail" in cls.outputs and (name, "fail") not in table:
            table[(name, "fail")] = Transition(name, "fail", "Failed")
    transitions = tuple(table.values())
    if not problems:
        problems += _graph_problems(types, classes, transitions, set(states))
    return MachineSpec(types, params, transitions), problems


def compile_scenario(loaded: LoadedScenario, joint_names: list[str]) -> MachineSpec:
    """A loaded scenario's machine (Algorithm 1's plus its ``states:``/``transitions:``).

    Raises:
        InputError: every problem of those blocks at once, each as ``file:line:col: path: message``.
    """
    s = loaded.scenario
    spec, found = compile_spec({n: (e.base, dict(e.model_extra or {})) for n, e in s.states.items()}, s.transitions,
                               joint_names)
    problems = Problems(loaded.document)
    for p in found:
        problems.add(p.loc, p.message, key=p.near is not None and p.loc[-1] == p.near,
                     near=[p.near] if p.near else None, among=list(p.among) if p.among else None)
    if problems.messages:
        raise InputError("\n".join(problems.messages))
    return spec


def _default_class(name: str) -> type[State] | None:
    try:
        return state_type(name)
    except InputError:
        return None


def _graph_problems(types: dict[str, str], classes: dict[str, type[State] | None],
                    transitions: tuple[Transition, ...], declared: set[str]) -> list[SpecProblem]:
    """States not reachable from Init, and non-terminal states with no transition out of them."""
    out: list[SpecProblem] = []
    reach, todo = {INITIAL}, [INITIAL]
    while todo:
        here = todo.pop()
        for tr in transitions:
            if tr.source == here and tr.dest is not None and tr.dest not in reach:
                reach.add(tr.dest)
                todo.append(tr.dest)
    for name in types:
        cls = classes.get(name)
        loc: tuple[str | int, ...] = ("states", name) if name in declared else ("transitions",)
        if name not in reach and name not in ("Done", "Failed") and (name in declared or name in ACTIVE):
            out.append(SpecProblem(loc, f"state {name} cannot be reached from {INITIAL}"))
        leaves = [tr for tr in transitions if tr.source == name and tr.dest not in (None, name) and tr.output != "fail"]
        if cls is not None and not cls.terminal and not leaves and name in reach:
            out.append(SpecProblem(loc, f"state {name} has no way out but failing: no transition on "
                                   f"{', '.join(o for o in cls.outputs if o != 'fail') or 'any output'}"))
    return out


class RetargetingMachine:
    """The compiled machine. Drive it with :meth:`tick` once per control period.

    Attributes:
        ctx: the shared context.
        states: the state objects by name.
        history: visited states, in order (the initial one included).
    """

    state: str  # set by transitions

    def __init__(self, ctx: Context, overrides: dict[str, State] | None = None,
                 spec: MachineSpec = DEFAULT_SPEC) -> None:
        self.ctx = ctx
        self.spec = spec
        self.states: dict[str, State] = {}
        for name, type_name in spec.types.items():
            state = state_type(type_name)(spec.params.get(name))
            state.name = name
            self.states[name] = state
        for name, state in (overrides or {}).items():
            if name not in self.states:
                raise ValueError(f"no state {name!r} to override; states: {', '.join(self.states)}")
            self.states[name] = state
        self.history: list[str] = []
        self.failure_reason: str | None = None  # the first verdict: a state's Failure or an abort
        actions: dict[str, Callable[[], None]] = {
            "start_clock": self._start_clock, "add_contact": self._add_contact,
            "remove_contact": self._remove_contact, "skip_event": self._skip_event,
        }
        states = [{"name": n, "on_enter": [self._entering(n)], "on_exit": [self._leaving(n)]} for n in spec.names]
        transitions = [{"trigger": tr.output, "source": tr.source, "dest": tr.dest,
                        **({"before": [actions[tr.action]]} if tr.action else {})} for tr in spec.transitions]
        self.machine = Machine(model=self, states=states, transitions=transitions, initial=INITIAL,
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
            self._entering(INITIAL)()

    @property
    def current(self) -> State:
        """The active state object."""
        return self.states[self.state]

    @property
    def finished(self) -> bool:
        """True in a terminal state (Done or Failed)."""
        return self.current.terminal

    @property
    def failed(self) -> bool:
        """True in a terminal state that means the run failed (Failed)."""
        return self.current.terminal and self.current.failure

    def tick(self) -> Request | None:
        """Run the active state once; fire the output it returns, or hand its request to the caller; advance
        the tracking clock."""
        self.start()
        if self.finished:  # time still passes (a failed run is watched a little longer), no state runs
            self.ctx.control_time += self.ctx.dt
            return None
        output = self.current.run(self.ctx)
        request = output if isinstance(output, Request) else None
        if isinstance(output, Failure):
            self.abort(output.reason)
        elif isinstance(output, str):
            self.fire(output)
        self.ctx.clock.advance(self.ctx.dt)
        self.ctx.control_time += self.ctx.dt
        return request

    def abort(self, reason: str) -> None:
        """Go to Failed from any active state, recording why."""
        if self.failure_reason is None:
            self.failure_reason = reason
        if not self.finished and "fail" in self.machine.get_triggers(self.state):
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
        report = self.current.report(self.ctx)  # the state being left (its placement)
        add_contact(self.ctx, ev.link, ev.surface)
        self._record("enter")
        self.ctx.executed[-1].update(report)

    def _skip_event(self) -> None:
        ev = self.ctx.event
        assert ev is not None
        report = self.current.report(self.ctx)  # why the state gave the contact up
        ended = bool(report.pop("ended", ev.ended))
        self._record("enter")
        self.ctx.executed[-1].update(report)
        # the link may be touching the surface: treat it as just released (it lifts off facing the surface,
        # its damper pair comes back once clear)
        self.ctx.released_at[ev.link] = self.ctx.control_time
        self.ctx.lifting[ev.link] = ev.surface
        if not ended:  # timed out while the person still touches: hover until they leave
            self.ctx.hovering[ev.link] = ev.surface

    def _remove_contact(self) -> None:
        ev = self.ctx.event
        assert ev is not None
        report = self.current.report(self.ctx)
        release_contact(self.ctx, ev.link)
        self._record("leave")
        self.ctx.executed[-1].update(report)


def mermaid(spec: MachineSpec = DEFAULT_SPEC) -> str:
    """A compiled machine as a Mermaid state diagram (a state of another type than its name shows it)."""
    lines = ["stateDiagram-v2", f"    [*] --> {INITIAL}"]
    for name, type_name in spec.types.items():
        if type_name != name:
            lines.append(f"    {name}: {name} ({type_name})")
    for tr in spec.transitions:
        label = tr.output + (f" / {tr.action}" if tr.action else "")
        lines.append(f"    {tr.source} --> {tr.dest or tr.source}: {label}")
    for name, type_name in spec.types.items():
        cls = _default_class(type_name)
        if cls is not None and cls.terminal:
            lines.append(f"    {name} --> [*]")
    return "\n".join(lines)
