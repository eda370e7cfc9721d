"""State types alone and in a scenario's machine: Hold, Posture and Failed on a minimal standing robot (their
outputs, timeouts, and that they leave no task behind), and a Hold inserted between Init and Track."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scenario_factory import scenario_dict, write

from mcret.app.controller import build_controller
from mcret.fsm.machine import compile_scenario
from mcret.robots import load_robot
from mcret.scenario.loader import load_scenario
from mcret.states.base import Failure
from mcret.states.context import Context
from mcret.states.hold import Hold, HoldParams
from mcret.states.posture import Posture, PostureParams
from mcret.states.registry import available_state_types, state_type
from mcret.states.terminal import Failed

DT = 0.005


def _standing(tmp_path, **extra) -> tuple[Context, object]:
    """A controller ticked through Init until the robot stands on its feet (the balance layer set)."""
    loaded = load_scenario(write(tmp_path, scenario_dict([], end=5.0, **extra)))
    ctrl = build_controller(loaded, load_robot("jvrc1"))
    ctx, machine = ctrl.ctx, ctrl.machine
    for _ in range(int(20 / DT)):
        machine.tick()
        if machine.state != "Init":
            break
    assert not ctx.on_lifter or machine.state != "Init"
    return ctx, machine


def _integrate(ctx: Context) -> None:
    """One kinematic step of the shared stack's solution (what the kinematic backend does)."""
    from mcret.robots.state import integrate

    sol = ctx.stack.solve(ctx.state)
    q, v = integrate(ctx.robot.model, ctx.state.q, ctx.state.v, sol.qdd, DT)
    ctx.state.update(q, v)


def _run_alone(ctx: Context, state, seconds: float) -> tuple[str | None, float]:
    before = set(ctx.stack.tasks)
    state.start(ctx)
    added = set(ctx.stack.tasks) - before
    out, t = None, 0.0
    while t < seconds and out is None:
        out = state.run(ctx)
        _integrate(ctx)
        t += DT
    state.teardown(ctx)
    assert set(ctx.stack.tasks) == before, "the state left tasks behind"
    assert added, "the state added no task"
    return out, t


def test_builtin_and_plugin_types_are_listed() -> None:
    types = available_state_types()
    for name in ("Init", "Track", "Stabilize", "Release", "Done", "Failed", "Hold", "Posture"):
        assert state_type(name).__name__ == name and name in types


def test_hold_outputs_done_after_its_duration_and_keeps_the_hands(tmp_path) -> None:
    ctx, machine = _standing(tmp_path)
    machine.current.teardown(ctx)  # the machine's own state out of the way: the Hold alone on the stack
    hands = {n: ctx.state.frame_pose(ctx.links[n].frame_id).translation.copy() for n in ("right_hand", "left_hand")}
    hold = Hold(HoldParams(duration=0.4))
    out, t = _run_alone(ctx, hold, 2.0)
    assert out == "done" and t == pytest.approx(0.4, abs=DT + 1e-9)
    for n, p in hands.items():
        assert np.linalg.norm(ctx.state.frame_pose(ctx.links[n].frame_id).translation - p) < 0.005


def test_posture_reaches_a_given_posture_or_fails_at_its_timeout(tmp_path) -> None:
    ctx, machine = _standing(tmp_path)
    machine.current.teardown(ctx)
    elbow = ctx.robot.joint_index("R_ELBOW_P")
    posture = Posture(PostureParams(posture={"R_ELBOW_P": -1.2}, tolerance_deg=2.0, timeout=6.0))
    out, _ = _run_alone(ctx, posture, 8.0)
    assert out == "reached"
    assert abs(ctx.state.q[7 + elbow] + 1.2) <= math.radians(2.0)
    beyond = ctx.robot.model.lowerPositionLimit[7 + elbow] - 0.3  # below the joint's limit: never reached
    stuck = Posture(PostureParams(posture={"R_ELBOW_P": float(beyond)}, timeout=0.5))
    out, t = _run_alone(ctx, stuck, 2.0)
    assert isinstance(out, Failure) and out.output == "fail" and t == pytest.approx(0.5, abs=2 * DT)
    assert "not reached" in out.reason


def test_failed_holds_the_free_links_and_is_terminal(tmp_path) -> None:
    ctx, machine = _standing(tmp_path)
    machine.current.teardown(ctx)
    failed = Failed()
    assert failed.terminal and failed.failure and failed.outputs == ()
    before = set(ctx.stack.tasks)
    failed.start(ctx)
    assert {f"{n}/hold" for n in ctx.E2} <= set(ctx.stack.tasks) - before
    assert failed.run(ctx) is None
    failed.teardown(ctx)
    assert set(ctx.stack.tasks) == before


def test_a_hold_between_init_and_track_runs_in_the_machine(tmp_path) -> None:
    states = {"Rest": {"base": "Hold", "duration": 0.5}}
    rows = [["Init", "initialized", "Rest"], ["Rest", "done", "Track", "start_clock"]]
    loaded = load_scenario(write(tmp_path, scenario_dict([], end=1.0, states=states, transitions=rows)))
    assert compile_scenario(loaded, load_robot("jvrc1").joint_names).types["Rest"] == "Hold"
    ctrl = build_controller(loaded, load_robot("jvrc1"))
    ctx, machine = ctrl.ctx, ctrl.machine
    rest_ticks = 0
    for _ in range(int(40 / DT)):
        machine.tick()
        rest_ticks += machine.state == "Rest"
        if machine.state == "Rest":
            assert not ctx.clock.running  # the clock starts on the way out of Rest (start_clock)
        if machine.finished:
            break
    assert machine.history == ["Init", "Rest", "Track", "Done"]
    assert rest_ticks * DT == pytest.approx(0.5, abs=2 * DT)


def _ev(link: str, t: float, kind: str) -> dict:
    return {"link": link, "surface": "table_top", "t": t, "type": kind}


def _controller(tmp_path, events: list[dict], end: float = 6.0, **extra):
    loaded = load_scenario(write(tmp_path, scenario_dict(events, end=end, **extra)))
    return build_controller(loaded, load_robot("jvrc1"))


def _run_to_output(ctx: Context, state, seconds: float, clock: bool = False) -> tuple[object, float]:
    """Run a started state alone until it returns something; the clock advances if ``clock``."""
    t = 0.0
    while t < seconds:
        out = state.run(ctx)
        _integrate(ctx)
        if clock:
            ctx.clock.advance(DT)
        ctx.control_time += DT
        t += DT
        if out is not None:
            return out, t
    return None, t


def test_init_alone_asks_to_be_lowered_then_outputs_initialized(tmp_path) -> None:
    from mcret.states.base import LOWER
    from mcret.states.init import Init

    ctx = _controller(tmp_path, []).ctx
    init = Init()
    init.start(ctx)
    out, _ = _run_to_output(ctx, init, 20.0)
    assert out is LOWER and ctx.on_lifter
    out, _ = _run_to_output(ctx, init, 10.0)
    assert out == "initialized" and not ctx.on_lifter
    init.teardown(ctx)
    assert all(name.startswith("balance/") for name in ctx.stack.tasks)  # only the balance layer stays


def test_track_alone_outputs_approach_at_t_minus_t_epsilon_and_end_at_the_motion_end(tmp_path) -> None:
    from mcret.states.track import Track

    ctx = _standing_ctx(tmp_path, [_ev("right_hand", 2.0, "enter"), _ev("right_hand", 3.0, "leave")])
    track = Track()
    track.start(ctx)
    out, _ = _run_to_output(ctx, track, 5.0, clock=True)
    assert out == "approach" and ctx.clock.t == pytest.approx(2.0 - ctx.stabilize.t_epsilon, abs=DT + 1e-9)
    track.teardown(ctx)
    ctx.next_event = len(ctx.events)  # no event left: the end of the motion ends Track
    track.start(ctx)
    out, _ = _run_to_output(ctx, track, 10.0, clock=True)
    assert out == "end" and ctx.clock.t >= ctx.references.end - 1e-9
    track.teardown(ctx)
    assert all(name.startswith("balance/") for name in ctx.stack.tasks)


def test_stabilize_alone_times_out_or_gives_up_a_live_contact(tmp_path) -> None:
    from mcret.states.stabilize import Stabilize

    ctx = _standing_ctx(tmp_path, [_ev("right_hand", 0.5, "enter"), _ev("right_hand", 3.0, "leave")],
                                 stabilize={"t_epsilon": 0.5, "handoff": 0.0, "completion": {"timeout": 0.3}})
    stabilize = Stabilize()
    stabilize.start(ctx)  # the reference stays at rest: the hand is never on the table
    out, _ = _run_to_output(ctx, stabilize, 5.0, clock=True)
    assert isinstance(out, Failure) and out.output == "fail"
    assert "not positioned 0.3 s after t = 0.5 s" in out.reason
    assert ctx.clock.paused and ctx.clock.t == pytest.approx(0.5)
    stabilize.teardown(ctx)
    assert not ctx.clock.paused and ctx.stabilizing is None
    assert all(name.startswith("balance/") for name in ctx.stack.tasks)
    ctx.live = True
    stabilize.start(ctx)
    ctx.event.ended = True  # the person has left the surface again
    out, _ = _run_to_output(ctx, stabilize, 1.0, clock=True)
    assert out == "cancelled" and stabilize.report(ctx)["reason"] == "the right_hand contact ended before it " \
                                                                     "was positioned"
    stabilize.teardown(ctx)


def test_release_alone_waits_for_the_com_then_hands_off(tmp_path) -> None:
    from mcret.states.balance import add_contact
    from mcret.states.release import Release

    ctx = _standing_ctx(tmp_path, [_ev("right_hand", 0.5, "enter"), _ev("right_hand", 1.0, "leave")],
                                 stabilize={"t_epsilon": 0.5, "handoff": 0.1})
    add_contact(ctx, "right_hand", "table_top")  # as if placed: the leave event is next
    ctx.next_event = 1
    release = Release()
    release.start(ctx)
    out, _ = _run_to_output(ctx, release, 3.0)
    assert out == "balanced" and release.report(ctx)["com_margin_m"] >= ctx.release.com_margin
    from mcret.states.balance import release_contact

    release_contact(ctx, "right_hand")  # the machine's remove_contact action
    out, t = _run_to_output(ctx, release, 3.0)
    assert out == "released" and t == pytest.approx(0.1, abs=3 * DT)  # the hand-off ticks, then the removal
    assert "right_hand" not in ctx.stack.contacts and ctx.links["right_hand"].contact is None
    release.teardown(ctx)
    assert all(name.startswith("balance/") for name in ctx.stack.tasks)


def _standing_ctx(tmp_path, events: list[dict], **extra) -> Context:
    """A robot standing after Init (the machine stopped there), the clock started at 0."""
    ctrl = _controller(tmp_path, events, **extra)
    ctx, machine = ctrl.ctx, ctrl.machine
    for _ in range(int(20 / DT)):
        machine.tick()
        if machine.state != "Init":
            break
    machine.current.teardown(ctx)
    ctx.clock.t, ctx.clock.running = 0.0, True
    return ctx


def test_done_is_terminal_and_adds_nothing(tmp_path) -> None:
    from mcret.states.terminal import Done

    ctx = _standing_ctx(tmp_path, [])
    done = Done()
    assert done.terminal and not done.failure and done.outputs == ()
    before = set(ctx.stack.tasks)
    done.start(ctx)
    assert done.run(ctx) is None and set(ctx.stack.tasks) == before
    done.teardown(ctx)


def test_the_docs_diagram_is_the_default_machine() -> None:
    """docs/states.md shows the diagram `mcret graph` draws for a scenario without states:/transitions:."""
    from pathlib import Path

    from mcret.fsm.machine import mermaid

    text = (Path(__file__).parents[1] / "docs" / "states.md").read_text()
    block = text.split("```mermaid\n", 1)[1].split("```", 1)[0]
    assert block.strip() == mermaid().strip()
