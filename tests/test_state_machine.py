"""State-transition tests: the compiled machine follows Algorithm 1 on contact-event lists.

No simulator and no QP solve: the machine is ticked on the real robot model and task stack, with a
Stabilize state that reports "positioned" a set number of ticks after the clock has paused at t_j.
"""

from __future__ import annotations

import itertools

import pytest
from scenario_factory import scenario_dict, write

from mcret.fsm.controller import build_controller
from mcret.fsm.loader import load_scenario
from mcret.robots import load_robot
from mcret.states.context import Context
from mcret.states.stabilize import Stabilize

PAUSE_TICKS = 7
DT = 0.005


class PositionedAfter(Stabilize):
    """Stabilize whose contact counts as positioned PAUSE_TICKS ticks after the clock paused."""

    def positioned(self, ctx: Context) -> tuple[bool, float, float]:
        return ctx.clock.paused and self.waited >= PAUSE_TICKS * ctx.dt - 1e-9, 0.0, 0.0


def run_machine(tmp_path, events, end=10.0):
    loaded = load_scenario(write(tmp_path, scenario_dict(events, end=end)))
    ctrl = build_controller(loaded, load_robot("jvrc1"), overrides={"Stabilize": PositionedAfter()})
    ctx, machine = ctrl.ctx, ctrl.machine
    trace = []  # (state after the tick, clock t, paused, E1) per tick
    sets_after_event = []
    entered_at: dict[int, float] = {}
    n_executed = 0
    for _ in range(int((end + 30) / DT)):
        before = machine.state
        machine.tick()
        ctx.lower_request = False  # the runner would put the robot down here
        if machine.state != before and machine.state == "Stabilize":
            entered_at[ctx.next_event] = ctx.clock.t
        trace.append((machine.state, ctx.clock.t, ctx.clock.paused))
        # a state leaves no task behind: every task is the balance layer's or the active state's own
        own = set(machine.current.added_tasks)
        assert all(name.startswith("balance/") or name in own for name in ctx.stack.tasks), ctx.stack.tasks
        if len(ctx.executed) > n_executed:
            n_executed = len(ctx.executed)
            sets_after_event.append((sorted(ctx.E1), sorted(ctx.E2)))
        if machine.finished:
            break
    return ctx, machine, trace, sets_after_event, entered_at


def expected_states(events):
    out = ["Init", "Track"]
    for ev in events:
        out += ["Stabilize", "Track"] if ev["type"] == "enter" else ["Release", "Track"]
    return [*out, "Done"]


def expected_sets(events):
    contact = {"right_foot", "left_foot"}
    out = []
    links = {"right_foot", "left_foot", "right_hand", "left_hand"}
    for ev in events:
        (contact.add if ev["type"] == "enter" else contact.discard)(ev["link"])
        out.append((sorted(contact), sorted(links - contact)))
    return out


def ev(link, t, kind):
    return {"link": link, "surface": "table_top", "t": t, "type": kind}


CASES = {
    "paper_six_events": [ev("right_hand", 3.5, "enter"), ev("right_hand", 5.0, "leave"),
                         ev("right_hand", 9.0, "enter"), ev("left_hand", 11.5, "enter"),
                         ev("left_hand", 13.0, "leave"), ev("right_hand", 15.0, "leave")],
    "single_add": [ev("right_hand", 2.0, "enter")],
    "add_remove_same_hand": [ev("left_hand", 2.0, "enter"), ev("left_hand", 4.0, "leave")],
    "two_hands_overlapping": [ev("right_hand", 2.0, "enter"), ev("left_hand", 3.0, "enter"),
                              ev("right_hand", 4.0, "leave"), ev("left_hand", 5.0, "leave")],
    "enter_soon_after_leave": [ev("right_hand", 2.0, "enter"), ev("right_hand", 3.0, "leave"),
                               ev("left_hand", 3.4, "enter")],
}


@pytest.mark.parametrize("case", list(CASES))
def test_machine_follows_algorithm_1(tmp_path, case):
    events = CASES[case]
    end = max(e["t"] for e in events) + 1.0
    ctx, machine, trace, sets_after_event, entered_at = run_machine(tmp_path, events, end)
    assert machine.history == expected_states(events)
    assert machine.state == "Done"
    assert [(e["link"], e["type"]) for e in ctx.executed] == [(e["link"], e["type"]) for e in events]
    assert sets_after_event == expected_sets(events)
    previous_event_t = 0.0
    for j, e in enumerate(events):
        if e["type"] == "enter":
            # Stabilize starts at t_j − t_ε, or within two ticks of the previous event when that is later
            assert e["t"] - 1.0 - 1e-9 <= entered_at[j] <= max(e["t"] - 1.0, previous_event_t) + 3 * DT
            # the clock stands exactly at t_j while the contact is positioned: PAUSE_TICKS ticks, the
            # last of which fires "positioned" (and is recorded in Track, with the clock running again)
            paused = [t for state, t, p in trace if p and state == "Stabilize"]
            assert paused.count(e["t"]) == PAUSE_TICKS - 1
        previous_event_t = e["t"]
    # the clock only ever stands still at the t_j of an enter event
    enter_times = {e["t"] for e in events if e["type"] == "enter"}
    assert {t for _, t, p in trace if p} <= enter_times
    # time never runs backwards and never passes t_j of an enter before its contact exists
    clock = [t for _, t, _ in trace]
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(clock))


def test_leave_happens_at_t_j(tmp_path):
    events = [ev("right_hand", 2.0, "enter"), ev("right_hand", 4.0, "leave")]
    _, _, trace, _, _ = run_machine(tmp_path, events, 5.0)
    first_release = next(t for state, t, _ in trace if state == "Release")
    assert 4.0 - 1e-9 <= first_release <= 4.0 + DT + 1e-9


def test_stabilize_timeout_fails_the_run(tmp_path):
    loaded = load_scenario(write(tmp_path, scenario_dict([ev("right_hand", 1.0, "enter")], end=3.0,
                                                         stabilize={"t_epsilon": 0.5, "handoff": 0.0,
                                                                    "completion": {"timeout": 0.2}})))
    ctrl = build_controller(loaded, load_robot("jvrc1"))  # the real criterion: the hand never moves here
    for _ in range(2000):
        ctrl.machine.tick()
        ctrl.ctx.lower_request = False
        if ctrl.machine.finished:
            break
    assert ctrl.machine.state == "Failed"
    assert "not positioned" in (ctrl.ctx.failure_reason or "")
    assert ctrl.machine.history == ["Init", "Track", "Stabilize", "Failed"]


def test_mermaid_lists_every_transition():
    from mcret.fsm.machine import TRANSITIONS, mermaid

    text = mermaid()
    for tr in TRANSITIONS:
        assert f"{tr.source} --> {tr.dest}: {tr.output}" in text
