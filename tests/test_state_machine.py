"""State-transition tests: the compiled machine follows Algorithm 1 on contact-event lists.

No simulator and no QP solve: the machine is ticked on the real robot model and task stack, with a
Stabilize state that reports "positioned" a set number of ticks after the clock has paused at t_j.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scenario_factory import scenario_dict, write

from mcret.app.controller import build_controller
from mcret.robots import load_robot
from mcret.scenario.loader import load_scenario
from mcret.states.context import Context
from mcret.states.stabilize import Stabilize
from mcret.tasks.contact import Contact
from mcret.tasks.support import signed_margin, support_polygon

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
            # Stabilize starts at t_j − t_ε, or within a few ticks of the previous event when that is later
            # (a release takes one tick to find the CoM balanced and one for the zero-length hand-off)
            assert e["t"] - 1.0 - 1e-9 <= entered_at[j] <= max(e["t"] - 1.0, previous_event_t) + 4 * DT
            # the clock stands exactly at t_j while the contact is positioned: PAUSE_TICKS ticks, the
            # last of which fires "positioned" (and is recorded in Track, with the clock running again)
            paused = [t for state, t, p in trace if p and state == "Stabilize"]
            assert paused.count(e["t"]) == PAUSE_TICKS - 1
        previous_event_t = e["t"]
    # the clock only ever stands still at the t_j of an event (the CoM is over the feet here, so a
    # release does not wait)
    assert {t for _, t, p in trace if p} <= {e["t"] for e in events}
    assert not [t for state, t, p in trace if p and state == "Release"]
    # time never runs backwards and never passes t_j of an enter before its contact exists
    clock = [t for _, t, _ in trace]
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(clock))


def test_leave_happens_at_t_j(tmp_path):
    events = [ev("right_hand", 2.0, "enter"), ev("right_hand", 4.0, "leave")]
    _, _, trace, _, _ = run_machine(tmp_path, events, 5.0)
    first_release = next(t for state, t, _ in trace if state == "Release")
    assert 4.0 - 1e-9 <= first_release <= 4.0 + DT + 1e-9


def test_release_waits_for_the_com_over_the_remaining_support(tmp_path):
    """With a margin the feet cannot give, Release keeps the contact, holds the clock at t_j and times out."""
    events = [ev("right_hand", 1.0, "enter"), ev("right_hand", 2.0, "leave")]
    loaded = load_scenario(write(tmp_path, scenario_dict(events, end=3.0,
                                                         release={"com_margin": 0.5, "timeout": 0.3})))
    ctrl = build_controller(loaded, load_robot("jvrc1"), overrides={"Stabilize": PositionedAfter()})
    ctx, machine = ctrl.ctx, ctrl.machine
    waiting = []
    for _ in range(3000):
        machine.tick()
        if machine.state == "Release":
            com = ctx.stack.tasks["balance/com"]
            # the CoM aims at the centre of the feet alone while the hand still holds the table
            assert np.allclose(com.target[:2], ctx.support_center(exclude="right_hand"))  # type: ignore[attr-defined]
            assert "right_hand" in ctx.E1 and "right_hand" in ctx.stack.contacts
            waiting.append((ctx.clock.t, ctx.clock.paused))
        if machine.finished:
            break
    assert machine.state == "Failed"
    assert machine.history == ["Init", "Track", "Stabilize", "Track", "Release", "Failed"]
    assert "CoM is not over the remaining support" in (machine.failure_reason or "")
    # the tick that fired the leave event ran the clock on; from then on it stands at t_j
    assert 2.0 <= waiting[0][0] <= 2.0 + DT + 1e-9
    assert all(t == waiting[0][0] and paused for t, paused in waiting[1:])
    assert 0.3 / DT <= len(waiting) <= 0.3 / DT + 2
    assert [e["type"] for e in ctx.executed] == ["enter"]  # the leave never happened


def test_release_removes_the_contact_once_balanced(tmp_path):
    """With the CoM over the feet, the contact leaves E1 at t_j and its event records the CoM margin."""
    events = [ev("right_hand", 1.0, "enter"), ev("right_hand", 2.0, "leave")]
    ctx, machine, _, _, _ = run_machine(tmp_path, events, 3.0)
    assert machine.state == "Done"
    leave = ctx.executed[-1]
    assert leave["type"] == "leave" and leave["release_pause_s"] == 0.0
    margin = float(leave["com_margin_m"])  # type: ignore[arg-type]
    # independent check: the half-sitting CoM against the feet polygon, computed here from the soles
    robot = load_robot("jvrc1")
    state = ctx.state
    corners = np.vstack([Contact("f", robot.surface(n)).world_corners(state) for n in ("RightSole", "LeftSole")])
    assert margin == pytest.approx(signed_margin(state.com[:2], support_polygon(corners)), abs=1e-9)
    assert margin >= 0.03


def test_stabilize_timeout_fails_the_run(tmp_path):
    loaded = load_scenario(write(tmp_path, scenario_dict([ev("right_hand", 1.0, "enter")], end=3.0,
                                                         stabilize={"t_epsilon": 0.5, "handoff": 0.0,
                                                                    "completion": {"timeout": 0.2}})))
    ctrl = build_controller(loaded, load_robot("jvrc1"))  # the real criterion: the hand never moves here
    for _ in range(2000):
        ctrl.machine.tick()
        if ctrl.machine.finished:
            break
    assert ctrl.machine.state == "Failed"
    assert "not positioned" in (ctrl.machine.failure_reason or "")
    assert ctrl.machine.history == ["Init", "Track", "Stabilize", "Failed"]


def test_live_skips_a_contact_it_cannot_make_instead_of_failing(tmp_path):
    """Live (time cannot wait): a Stabilize that times out, or whose contact the person has already ended,
    goes back to Track with the event recorded as skipped; offline the same timeout fails the run."""
    events = [ev("right_hand", 1.0, "enter"), ev("left_hand", 2.0, "enter")]
    loaded = load_scenario(write(tmp_path, scenario_dict(events, end=4.0, stabilize={
        "t_epsilon": 0.5, "handoff": 0.0, "completion": {"timeout": 0.2}})))
    ctrl = build_controller(loaded, load_robot("jvrc1"))  # the real criterion: the hands never move here
    ctx, machine = ctrl.ctx, ctrl.machine
    ctx.live = True
    cancelled = False
    for _ in range(3000):
        machine.tick()
        left = machine.state == "Stabilize" and ctx.event is not None and ctx.event.link == "left_hand"
        if left and not cancelled:
            ctx.event.ended = True  # what the live session does when the person leaves the surface again
            cancelled = True
        if machine.finished:
            break
    assert machine.state == "Done"
    assert machine.history == ["Init", "Track", "Stabilize", "Track", "Stabilize", "Track", "Done"]
    first, second = ctx.executed
    assert first["skipped"] and "not positioned 0.2 s after" in first["reason"]
    assert second["skipped"] and second["reason"] == "the left_hand contact ended before it was positioned"
    assert ctx.E1 == ["right_foot", "left_foot"]
    assert "left_hand" not in ctx.hovering and "right_hand" in ctx.hovering  # the person still touched there


def test_mermaid_lists_every_transition():
    from mcret.fsm.machine import TRANSITIONS, mermaid

    text = mermaid()
    for tr in TRANSITIONS:
        assert f"{tr.source} --> {tr.dest or tr.source}: {tr.output}" in text


def test_the_next_contact_link_turns_to_its_surface_from_t_j_minus_t_eps_minus_prealign(tmp_path):
    events = [ev("right_hand", 3.0, "enter"), ev("right_hand", 4.0, "leave"), ev("left_hand", 6.5, "enter")]
    loaded = load_scenario(write(tmp_path, scenario_dict(events, end=7.5)))
    ctrl = build_controller(loaded, load_robot("jvrc1"), overrides={"Stabilize": PositionedAfter()})
    ctx, machine = ctrl.ctx, ctrl.machine
    prealign = loaded.scenario.stabilize.prealign
    seen: dict[str, list[tuple[float, str]]] = {"right_hand": [], "left_hand": []}
    for _ in range(int(40 / DT)):
        machine.tick()
        for link, times in seen.items():
            if f"{link}/prealign" in ctx.stack.tasks:
                times.append((ctx.clock.t, machine.state))
        if machine.finished:
            break
    assert machine.state == "Done"
    for link, t_j in (("right_hand", 3.0), ("left_hand", 6.5)):
        times = [t for t, _ in seen[link]]
        assert {state for _, state in seen[link]} == {"Track"}
        assert times[0] == pytest.approx(t_j - 1.0 - prealign, abs=2 * DT + 1e-9)  # recorded after the clock moved
        assert times[-1] < t_j - 1.0


def test_every_declared_gain_reaches_its_task(tmp_path):
    """Stiffness, damping and weight of the posture, Init posture and base-orientation gains are the tasks'."""
    gains = {"posture": {"stiffness": 2.0, "damping": 7.0, "weight": 3.0},
             "init_posture": {"stiffness": 4.0, "damping": 1.5, "weight": 2.0},
             "base_orientation": {"stiffness": 9.0, "damping": 0.5, "weight": 50.0}}
    loaded = load_scenario(write(tmp_path, scenario_dict([], end=1.0, gains=gains)))
    ctrl = build_controller(loaded, load_robot("jvrc1"))
    ctx, machine = ctrl.ctx, ctrl.machine
    seen: dict[str, object] = {}
    for _ in range(int(30 / DT)):
        machine.tick()
        for name in ("init/posture", "balance/posture", "balance/base_orientation"):
            if name in ctx.stack.tasks:
                seen.setdefault(name, ctx.stack.tasks[name])
        if len(seen) == 3 or machine.finished:
            break
    expected = {"init/posture": gains["init_posture"], "balance/posture": gains["posture"],
                "balance/base_orientation": gains["base_orientation"]}
    assert set(seen) == set(expected)
    for name, g in expected.items():
        task = seen[name]
        assert task.stiffness == pytest.approx(g["stiffness"]), name
        assert task.damping == pytest.approx(g["damping"]), name
        assert task.weight == pytest.approx(g["weight"]), name
