"""The control loop: one direction of data flow per tick.

    read → update → FSM tick (targets, contact sets) → QP solve → write → checks → log

A run folder holds ``summary.json`` (written at the start with ``result: running``, rewritten at the
end with the result and the reason), ``log.npz`` (the per-tick log) and ``scenario.yaml`` (the resolved
scenario). The log and summary are written even when the run fails or is interrupted.
"""

from __future__ import annotations

import math
import signal
import sys
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from mcret.app.controller import Controller, build_controller, initial_configuration
from mcret.app.live_session import LiveSession
from mcret.app.metrics import compute_metrics, init_metrics, support_margins
from mcret.app.progress import Progress
from mcret.app.runlog import RunLog, write_json
from mcret.backends.base import Backend, BackendState, Command
from mcret.backends.registry import make_backend
from mcret.benchmarks.timing import timing_stats
from mcret.errors import EXIT_OK, EXIT_RUN_FAILED, RunFailed
from mcret.motion.segments import segment_error_deg
from mcret.robots.model import RobotModel
from mcret.robots.spatial import tilt_deg
from mcret.robots.state import RobotState, integrate
from mcret.scenario.loader import LoadedScenario
from mcret.states.base import LOWER
from mcret.states.segments import BlendedSegments
from mcret.tasks.solver import QPError
from mcret.tasks.support import signed_margin

MAX_HELD_TICKS = 20  # consecutive ticks the last command may be reused when no QP converges
POST_VERDICT_TIME = 0.5  # [s] of control time the simulator is still watched after a run's verdict ...
POST_VERDICT_WALL = 0.3  # ... but never more than this much wall time [s]


@dataclass(frozen=True)
class Condition:
    """A failure condition seen in a tick: its kind (``fall``, ``unwanted collision``, ...), the key it is
    counted under once (the kind, with the link for unwanted collisions) and the message."""

    condition: str
    key: str
    message: str


@dataclass
class RunOptions:
    """Command-line overrides of a run."""

    backend: str | None = None
    gui: bool = False
    out: Path | None = None
    realtime: bool = False
    duration: float | None = None
    progress: bool = True


@dataclass
class RunResult:
    """What a run ended with."""

    exit_code: int
    folder: Path
    summary: dict[str, Any] = field(default_factory=dict)


def _backend(loaded: LoadedScenario, options: RunOptions) -> Backend:
    spec = loaded.scenario.backend
    name = options.backend or (spec.name if spec.type == "plugin" else spec.type)
    if spec.type == "pybullet" and name == "pybullet":
        opts: dict[str, Any] = spec.model_dump(exclude={"type"})
        opts["gui"] = opts["gui"] or options.gui
    elif spec.type == "mcudp" and name == "mcudp":
        opts = spec.model_dump(exclude={"type"})
    elif spec.type == "plugin" and name == spec.name:
        opts = dict(spec.options)
    elif name == "pybullet":
        opts = {"gui": options.gui}
    else:
        opts = {}
    return make_backend(name, **opts)


def _run_folder(loaded: LoadedScenario, options: RunOptions) -> Path:
    if options.out is not None:
        folder = options.out
    else:
        stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
        folder = Path(loaded.scenario.output.dir) / f"{loaded.name}-{stamp}"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def grounded_configuration(ctrl: Controller, q: np.ndarray) -> np.ndarray:
    """q shifted down so that the lowest corner of the E1 surfaces touches its environment surface."""
    ctx = ctrl.ctx
    ctx.state.update(q, np.zeros(ctrl.robot.nv))
    gaps = []
    for name in ctx.E1:
        link = ctx.links[name]
        surface = ctx.surface(link.contact or "")
        gaps.append(min(surface.height_of(c) for c in link.surface.world_corners(ctx.state.frame_pose(link.frame_id))))
    out = q.copy()
    out[2] -= min(gaps) - 0.0005  # half a millimetre above, so the first contact is a gentle one
    return out


class Runner:
    """Runs a scenario against a backend and writes its run folder."""

    def __init__(self, loaded: LoadedScenario, robot: RobotModel, options: RunOptions) -> None:
        self.loaded = loaded
        self.options = options
        self.controller = build_controller(loaded, robot)
        self.ctx = self.controller.ctx
        self.machine = self.controller.machine
        self.robot = robot
        self.backend = _backend(loaded, options)
        self.folder = _run_folder(loaded, options)
        self.log = RunLog(list(self.ctx.links), self.machine.spec.names, [seg.name for seg in self.ctx.segments])
        self.failure = loaded.scenario.failure
        self.timing: dict[str, list[float]] = {"update": [], "build": [], "solve": [], "backend": [], "tick": [],
                                               "sim_step": [], "log": []}
        self.q_cmd = self.ctx.state.q.copy()
        self.v_cmd = np.zeros(robot.nv)
        self.min_self_distance = math.inf
        self.ticks_without_base_estimate = 0  # measurements without a floating-base estimate
        self.self_distance = math.nan  # this tick's smallest self-collision distance [m]
        self.unwanted: list[dict[str, Any]] = []
        self.max_tilt_deg = 0.0
        pairs = self.ctx.collisions.pairs if self.ctx.collisions is not None else []
        self.self_pairs = [k for k, p in enumerate(pairs) if p.body2 in robot.collision_body_names]
        self.last_solution: Any = None
        self.failed_in_a_row = 0
        self.held_ticks = 0
        self.min_base_height = math.inf
        self.live = LiveSession.of(loaded, self.ctx, self.machine, options.progress)
        self.ctx.live = self.live is not None
        if self.live is not None:
            self.options.realtime = True  # a person moves in real time
        self.late_ticks = 0  # --realtime: ticks that ended more than one period behind the wall clock
        self.max_lag = 0.0
        self.conditions: dict[str, dict[str, Any]] = {}  # every failure condition seen, by kind
        self.verdict_to_exit: float | None = None  # wall time from the verdict to the end of the loop [s]

    # -------------------------------------------------------------------------------- summary
    def _summary(self, result: str, reason: str | None, wall: float) -> dict[str, Any]:
        ctx = self.ctx
        sim_time = ctx.control_time
        expected = [{"link": e.link, "surface": e.surface, "t": e.t, "type": e.type} for e in ctx.events]
        return {
            "scenario": self.loaded.name, "file": str(self.loaded.path), "robot": self.robot.name,
            "backend": self.backend.name, "result": result, "reason": reason,
            "final_state": self.machine.state, "states_visited": self.machine.history,
            "events_expected": len(expected), "events_executed": ctx.executed,
            "all_events_executed": len(ctx.executed) == len(expected) and all(
                x["link"] == e["link"] and x["type"] == e["type"]
                for x, e in zip(ctx.executed, expected, strict=False)),
            "fall": any(c["condition"] == "fall" for c in self.conditions.values()) or bool(
                reason is not None and reason.startswith("fall")),
            "conditions": list(self.conditions.values()),
            "verdict_to_exit_wall_s": self.verdict_to_exit,
            "unwanted_contacts": self.unwanted[:20], "unwanted_contact_count": len(self.unwanted),
            "min_self_collision_distance_m": None if math.isinf(self.min_self_distance) else self.min_self_distance,
            "base_estimate": ("measured" if not self.ticks_without_base_estimate else
                              f"the controller's own: the backend reported none in {self.ticks_without_base_estimate}"
                              " ticks (falls and tilt are checked on the controller's base)"),
            "min_base_height_m": None if math.isinf(self.min_base_height) else self.min_base_height,
            "max_base_tilt_deg": self.max_tilt_deg,
            "qp_relaxed_ticks": ctx.stack.relaxed_ticks,
            "qp_softened_ticks": ctx.stack.softened_ticks,
            "qp_held_ticks": self.held_ticks,
            "qp_inexact_ticks": getattr(ctx.stack.solver, "inexact", 0),
            "qp_solves": {"active_set_shortcut": ctx.stack.solver.shortcut_solves,
                          "solver": ctx.stack.solver.solver_solves},
            "ticks": len(self.log), "control_time_s": sim_time, "tracking_time_s": ctx.clock.t,
            "wall_time_s": wall, "real_time_factor": sim_time / wall if wall > 0 else None,
            "timings": {k: timing_stats(v) for k, v in self.timing.items()},
            "backend_stats": self.backend.stats() if hasattr(self.backend, "stats") else {},
            "realtime": {"paced": True, "late_ticks": self.late_ticks, "max_lag_ms": self.max_lag * 1e3}
            if self.options.realtime else {"paced": False},
            "stream": self.live.summary() if self.live is not None else None,
        }

    def _metrics(self, wall: float) -> dict[str, Any]:
        """Tracking, slip, CoM-margin, collision and timing metrics of the log (see :mod:`mcret.app.metrics`)."""
        if len(self.log) == 0:
            return {}
        log = self.log.arrays()
        surfaces = [self.ctx.links[n].surface.name for n in self.log.link_names]
        margins = support_margins(self.robot, surfaces, log["q"], log["in_contact"], log["com"])
        out = compute_metrics(log, self.log.link_names, self.loaded.scenario.dt, margins, wall,
                              self.log.segment_names)
        out["init"] = init_metrics(log, self.log.link_names,
                                   [n for n, lk in self.ctx.links.items() if lk.track is not None],
                                   self.ctx.nominal_base.translation)
        return out

    # ----------------------------------------------------------------------------------- checks
    def _check(self, measured: BackendState) -> list[Condition]:
        """Every failure condition that holds this tick (falls, self-collision, unwanted contacts)."""
        ctx = self.ctx
        problems: list[Condition] = []
        base = pin.XYZQUATToSE3(measured.q[:7])
        tilt = tilt_deg(base.rotation)
        self.max_tilt_deg = max(self.max_tilt_deg, tilt)
        if not ctx.on_lifter:
            self.min_base_height = min(self.min_base_height, float(base.translation[2]))
            if base.translation[2] < self.failure.base_height_min:
                problems.append(Condition("fall", "fall", f"fall: base at {base.translation[2]:.3f} m, below "
                                          f"{self.failure.base_height_min} m"))
            if tilt > self.failure.tilt_max_deg:
                problems.append(Condition("fall", "fall", f"fall: base tilted {tilt:.1f}°, more than "
                                          f"{self.failure.tilt_max_deg}°"))
            if not getattr(self.backend, "physics", True):  # no simulator to fall in: check static balance
                margin = signed_margin(ctx.state.com, ctx.support_hull())
                if margin < 0:
                    problems.append(Condition("fall", "fall", f"fall: the CoM ground projection is "
                                              f"{-margin * 1000:.0f} mm outside the support (static balance: the "
                                              f"{self.backend.name} backend has no physics)"))
        if ctx.collisions is not None and self.self_pairs:
            d = ctx.collisions.distances()
            k = int(np.argmin(d[self.self_pairs]))
            self.self_distance = float(d[self.self_pairs][k])
            self.min_self_distance = min(self.min_self_distance, self.self_distance)
            if self.self_distance < 0:
                pair = ctx.collisions.pairs[self.self_pairs[k]]
                problems.append(Condition("self-collision", "self-collision",
                                          f"self-collision: {pair.body1} and {pair.body2} penetrate by "
                                          f"{-self.self_distance * 1000:.1f} mm at t = {ctx.control_time:.3f} s"))
        allowed = self._allowed_links()
        for c in measured.contacts:
            if c.link not in allowed.get(c.body, set()):
                self.unwanted.append({"time": round(ctx.control_time, 4), "link": c.link, "body": c.body,
                                      "force_N": c.normal_force})
                if self.failure.unwanted_contact:
                    problems.append(Condition("unwanted collision", f"unwanted collision {c.link}",
                                              f"unwanted collision: {c.link} touches {c.body} at t = "
                                              f"{ctx.control_time:.3f} s"))
        return problems

    def _record_conditions(self, problems: list[Condition]) -> None:
        """Keep the first occurrence of every kind of failure condition (a state's verdict that repeats a
        condition already recorded, such as the fall that aborted the machine, is not recorded twice)."""
        seen = {c["message"] for c in self.conditions.values()}
        for c in problems:
            if c.key not in self.conditions and c.message not in seen:
                self.conditions[c.key] = {"condition": c.condition, "message": c.message,
                                          "control_time_s": round(self.ctx.control_time, 4)}

    def _allowed_links(self) -> dict[str, set[str]]:
        """Environment body → robot links allowed to touch it now (contacts, stabilising, just released)."""
        ctx = self.ctx
        allowed: dict[str, set[str]] = {}
        groups = self.controller_groups
        for name, link in ctx.links.items():
            bodies = []
            if link.contact is not None:
                bodies.append(ctx.surface(link.contact).body)
            if ctx.stabilizing == name and ctx.event is not None:
                bodies.append(ctx.surface(ctx.event.surface).body)
            if name in ctx.released_at and ctx.control_time - ctx.released_at[name] < 1.0:
                bodies += [s.body for s in ctx.scene.surfaces.values()]
            for body in bodies:
                allowed.setdefault(body, set()).update(groups[name])
        return allowed

    @property
    def controller_groups(self) -> dict[str, set[str]]:
        """Robot links that belong to each link of interest (its link and the locked links under it)."""
        if not hasattr(self, "_groups"):
            full = self.robot.full_model
            locked = set(self.robot.locked_joints)
            groups = {}
            for name in self.ctx.links:
                loi = self.robot.module.links_of_interest[self.loaded.scenario.links[name].robot_link or name]
                frame = loi.frame
                jid = full.frames[full.getFrameId(frame)].parentJoint
                members = {frame, *loi.contact_links,  # and the links fixed to its own (G1: the wrist-yaw link)
                           *(f.name for f in full.frames if f.parentJoint == jid and f.type == pin.FrameType.BODY)}
                for child in range(1, full.njoints):
                    if full.names[child] in locked and jid in full.supports[child]:
                        members.add(full.frames[full.getFrameId(full.names[child])].name)
                        for f in full.frames:
                            if f.parentJoint == child:
                                members.add(f.name)
                groups[name] = members
            self._groups = groups
        return self._groups

    # ------------------------------------------------------------------------------------- loop
    def run(self) -> RunResult:
        """Run to Done, Failed, the duration limit or Ctrl-C; always write the run folder."""
        s = self.loaded.scenario
        folder = self.folder
        (folder / "scenario.yaml").write_text(yaml.safe_dump(s.model_dump(mode="json"), sort_keys=False))
        write_json(folder / "summary.json", {"scenario": self.loaded.name, "result": "running"})
        result, reason = "failed", None
        wall0 = time.perf_counter()
        try:
            self.backend.connect(self.robot, self.ctx.scene, initial_configuration(self.robot, s), s.dt)
            result, reason = self._loop()
        except KeyboardInterrupt:
            result, reason = "interrupted", "interrupted (Ctrl-C or SIGTERM)"
        except RunFailed as exc:  # e.g. a hardware backend's watchdog or safety layer
            result, reason = "failed", str(exc)
            if not self.machine.finished:
                self.machine.abort(reason)
        finally:
            wall = time.perf_counter() - wall0
            try:
                self.backend.close()
            finally:
                if self.live is not None:
                    self.live.close()
                if self.live is None:
                    self._add_segment_errors()
                self.log.save(folder / "log.npz")
                summary = self._summary(result, reason, wall)
                write_json(folder / "summary.json", summary)  # first without the metrics: nothing is lost
                summary["metrics"] = self._metrics(wall)
                write_json(folder / "summary.json", summary)
        return RunResult(EXIT_OK if result == "success" else EXIT_RUN_FAILED, folder, summary)

    def _loop(self) -> tuple[str, str | None]:
        if self.live is not None:  # the receiver thread must not wait 5 ms for the interpreter lock behind the QP
            sys.setswitchinterval(0.0005)
        ctx, machine, backend, robot = self.ctx, self.machine, self.backend, self.robot
        dt = self.loaded.scenario.dt
        limit = self.options.duration or self.loaded.scenario.duration
        state_index = {n: i for i, n in enumerate(self.machine.spec.names)}
        motion = self.loaded.motion
        total = limit if limit is not None else (motion.duration if motion is not None else None)
        progress = Progress(total, "s", self.loaded.name, enabled=self.options.progress)
        try:
            return self._ticks(ctx, machine, backend, robot, dt, limit, progress, state_index)
        finally:
            progress.close()

    def _ticks(self, ctx: Any, machine: Any, backend: Any, robot: Any, dt: float, limit: float | None,
               progress: Progress, state_index: dict[str, int]) -> tuple[str, str | None]:
        verdict_wall: float | None = None  # wall clock when the run's verdict (Failed) was reached
        verdict_time = 0.0  # control time of the verdict [s]
        last_print = 0.0
        machine.start()
        signal.signal(signal.SIGTERM, _terminate)
        wall0 = time.perf_counter()  # pacing and progress count from the first tick
        while True:
            t0 = time.perf_counter()
            measured = backend.read() if not ctx.on_lifter else None
            if measured is not None and not measured.base_measured:  # no estimate: the controller's own base
                measured.q[:7], measured.v[:6] = self.q_cmd[:7], self.v_cmd[:6]
                self.ticks_without_base_estimate += 1
            closed = measured is not None and getattr(backend, "closed_loop", True)
            q, v = (measured.q, measured.v) if closed and measured is not None else (self.q_cmd, self.v_cmd)
            ctx.state.update(q, v)
            t1 = time.perf_counter()
            if self.live is not None:
                self.live.before_tick()
            clock_was_running = ctx.clock.running
            request = machine.tick()
            if not clock_was_running and ctx.clock.running and self.live is not None:  # tracking starts
                self.live.announce()
            if request is LOWER:  # the robot is to be put on the ground
                q_down = grounded_configuration(self.controller, ctx.state.q)
                backend.lower(q_down)
                self.q_cmd, self.v_cmd = q_down, np.zeros(robot.nv)
                continue
            if verdict_wall is not None:  # after the verdict: no QP, the last command is replayed
                sol = self.last_solution
            else:
                try:
                    sol = ctx.stack.solve(ctx.state)
                    self.failed_in_a_row = 0
                except QPError as exc:
                    # even the softened QP did not converge: keep the last command for a few ticks
                    self.failed_in_a_row += 1
                    self.held_ticks += 1
                    if self.last_solution is None or self.failed_in_a_row > MAX_HELD_TICKS:
                        machine.abort(f"infeasible QP in {machine.state}: {exc}")
                        self._record_conditions([Condition("infeasible QP", "infeasible QP",
                                                           f"infeasible QP: {exc}")])
                        self.verdict_to_exit = 0.0
                        return "failed", machine.failure_reason
                    sol = self.last_solution
            self.last_solution = sol
            q_next, v_next = integrate(robot.model, ctx.state.q, ctx.state.v, sol.qdd, dt)
            t2 = time.perf_counter()
            if ctx.on_lifter:
                backend.hold(q_next, v_next)
            else:
                backend.write(Command(sol.qdd, sol.tau, q_next, v_next))
            self.q_cmd, self.v_cmd = q_next, v_next
            if self.live is not None:
                self.live.command_sent()
            t3 = time.perf_counter()
            if measured is not None:
                problems = self._check(measured)
                self._record_conditions(problems)
                if problems and not machine.failed:
                    machine.abort(problems[0].message)
            self.timing["update"].append(t1 - t0)
            self.timing["build"].append(sol.build_time)
            self.timing["solve"].append(sol.solve_time)
            self.timing["backend"].append(t3 - t2)
            self.timing["sim_step"].append(0.0 if ctx.on_lifter else float(getattr(backend, "step_time", np.nan)))
            self.timing["tick"].append(time.perf_counter() - t0)
            t4 = time.perf_counter()
            self._log(sol, measured, state_index[machine.state])
            self.timing["log"].append(time.perf_counter() - t4)
            if machine.finished and not machine.failed:
                return "success", None
            if machine.failed:
                # the verdict is reached: watch the simulator a little longer (so that a fall after an
                # unwanted contact is reported too), replaying the last command, then stop
                now = time.perf_counter()
                if verdict_wall is None:
                    verdict_wall, verdict_time = now, ctx.control_time
                    if machine.failure_reason is not None:  # a state's own verdict (e.g. a Stabilize timeout)
                        self._record_conditions([Condition(machine.failure_reason, machine.failure_reason,
                                                           machine.failure_reason)])
                if (now - verdict_wall >= POST_VERDICT_WALL or ctx.control_time - verdict_time >= POST_VERDICT_TIME
                        or measured is None or machine.failure_reason is None):
                    self.verdict_to_exit = time.perf_counter() - verdict_wall
                    return "failed", machine.failure_reason
            if limit is not None and ctx.clock.running and ctx.clock.t >= limit:
                return "success", f"duration limit of {limit} s reached"
            if self.options.realtime:
                ahead = ctx.control_time - (time.perf_counter() - wall0)
                if ahead > 0:
                    time.sleep(ahead)
                else:  # behind the wall clock: count it when it is more than one period
                    self.max_lag = max(self.max_lag, -ahead)
                    self.late_ticks += int(-ahead > dt)
            if self.options.progress and time.perf_counter() - last_print > 0.25:
                last_print = time.perf_counter()
                wall = last_print - wall0
                progress.update(ctx.clock.t, f"{machine.state}, RTF {ctx.control_time / wall:.2f}x")

    def _log(self, sol: Any, measured: BackendState | None, state_index: int) -> None:
        ctx = self.ctx
        names = self.log.link_names
        forces = np.array([float(sol.wrenches[n][2]) if n in sol.wrenches else 0.0 for n in names])
        positions = np.array([ctx.state.frame_position(ctx.links[n].frame_id) for n in names])
        refs = np.array([ctx.reference(n, ctx.clock.t)[0] if ctx.links[n].track else positions[i]
                         for i, n in enumerate(names)])
        sim_forces = np.zeros(len(names))
        if measured is not None:
            groups = self.controller_groups
            for c in measured.contacts:
                for i, n in enumerate(names):
                    if c.link in groups[n]:
                        sim_forces[i] += c.normal_force
        self.log.append(
            time=ctx.control_time, t=ctx.clock.t, state=state_index, paused=int(ctx.clock.paused),
            q=ctx.state.q.copy(), v=ctx.state.v.copy(), qdd=sol.qdd,
            tau=sol.tau if sol.tau is not None else np.zeros(self.robot.na),
            com=ctx.state.com.copy(), link_pos=positions, link_ref=refs,
            in_contact=np.array([ctx.links[n].contact is not None for n in names]),
            qp_normal_force=forces, sim_normal_force=sim_forces,
            build_time=sol.build_time, solve_time=sol.solve_time, iterations=sol.iterations,
            relaxed=int(sol.relaxed), update_time=self.timing["update"][-1], backend_time=self.timing["backend"][-1],
            tick_time=self.timing["tick"][-1], sim_step_time=self.timing["sim_step"][-1],
            log_time=self.timing["log"][-1] if self.timing["log"] else 0.0, on_lifter=int(ctx.on_lifter),
            self_distance=self.self_distance,
            tracking=np.array([n in getattr(self.machine.current, "trackers", {}) for n in names]),
            **(self._segment_columns() if self.live is not None else {"segment_active": self._segments_active()}),
            **(self.live.log_columns() if self.live is not None else {}),
        )


    def _segments_active(self) -> np.ndarray:
        """Whether each whole-body segment's task is in the stack."""
        tasks = self.ctx.stack.tasks
        return np.array([f"whole_body/{seg.name}" in tasks for seg in self.ctx.segments], dtype=bool)

    def _add_segment_errors(self) -> None:
        """The ``segment_error_deg`` column of a recorded motion, computed after the run from the logged q and
        reference time of every tick (the same figures as :meth:`_segment_columns` per tick, off the control
        loop). NaN on the lifter and where the computation fails."""
        ctx, cols = self.ctx, self.log.columns
        n, segments = len(self.log), ctx.segments
        errors = np.full((n, len(segments)), np.nan)
        source = ctx.segment_references
        human = source.inner if isinstance(source, BlendedSegments) else source
        if human is not None and segments and n:
            try:
                errors = self._segment_errors_of_log(human, segments, cols, n)
            except Exception as exc:  # the log is still written; the segment figures are then missing
                print(f"mcret: whole-body segment errors not computed: {exc}", file=sys.stderr)
                errors[:] = np.nan
        cols["segment_error_deg"] = list(errors)

    def _segment_errors_of_log(self, human: Any, segments: list[Any], cols: dict[str, list[Any]],
                               n: int) -> np.ndarray:
        """(n, segments) angle [deg] of each logged tick's robot segments from the person's: the robot's
        frames gathered tick by tick, the angles computed per segment over all ticks at once."""
        from mcret.motion.segments import SegmentReferences, sample_values, segment_errors_deg

        errors = np.full((n, len(segments)), np.nan)
        lifted = np.asarray(cols["on_lifter"], dtype=bool)
        rows = np.flatnonzero(~lifted)
        state = RobotState(self.robot)
        zero = np.zeros(self.robot.nv)
        kin = state.kinematics
        if not rows.size:
            return errors
        if kin is None or not isinstance(human, SegmentReferences):  # one tick, one segment at a time
            for i in rows.tolist():
                state.update(np.asarray(cols["q"][i]), zero)
                for j, seg in enumerate(segments):
                    ref = human.sample(seg.name, float(cols["t"][i]))[0]
                    errors[i, j] = segment_error_deg(seg.kind, seg.value(state), ref)
            return errors
        fids = sorted({f for seg in segments for f in seg.frames})
        col = {f: c for c, f in enumerate(fids)}
        pos = np.empty((rows.size, len(fids), 3))
        rot = np.empty((rows.size, len(fids), 9))
        for r, i in enumerate(rows.tolist()):
            kin.update(np.asarray(cols["q"][i], dtype=float), zero)
            pos[r] = kin.frame_pos[fids]
            rot[r] = kin.frame_rot[fids]
        times = np.asarray(cols["t"], dtype=float)[rows]
        for j, seg in enumerate(segments):
            if seg.kind == "frame":
                values = rot[:, col[seg.frames[0]]].reshape(-1, 3, 3) @ seg.rest.T
            else:
                d = pos[:, col[seg.frames[1]]] - pos[:, col[seg.frames[0]]]
                values = d / np.linalg.norm(d, axis=1, keepdims=True)
            errors[rows, j] = segment_errors_deg(seg.kind, values, sample_values(human, seg.name, times))
        return errors

    def _segment_columns(self) -> dict[str, np.ndarray]:
        """Whole-body tracking: each segment's angle [deg] from the person's (unblended) reference, and whether
        its task is in the stack (columns of zero width without whole-body tracking)."""
        ctx = self.ctx
        source = ctx.segment_references
        human = source.inner if isinstance(source, BlendedSegments) else source
        errors = np.full(len(ctx.segments), np.nan)
        if human is not None and not ctx.on_lifter:
            for i, seg in enumerate(ctx.segments):
                errors[i] = segment_error_deg(seg.kind, seg.value(ctx.state), human.sample(seg.name, ctx.clock.t)[0])
        active = np.array([f"whole_body/{seg.name}" in ctx.stack.tasks for seg in ctx.segments], dtype=bool)
        return {"segment_error_deg": errors, "segment_active": active}


def _terminate(signum: int, frame: object) -> None:
    """SIGTERM ends a run like Ctrl-C: the log and summary are still written."""
    raise KeyboardInterrupt


def run_scenario(loaded: LoadedScenario, options: RunOptions) -> RunResult:
    """Run a loaded scenario (a fresh robot model, so per-scenario torque limits stay local)."""
    robot = RobotModel(loaded.robot_module, source_dir=loaded.path.parent)
    return Runner(loaded, robot, options).run()
