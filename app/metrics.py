"""Run metrics, computed from the per-tick log only (so they can be recomputed from any run folder).

- tracking: per tracked link, RMS and max distance to its reference over the ticks it was tracking it
  (free, with a tracking task, the clock running);
- contacts: per link, the largest slip of its contact surface while in contact (on the ground), from
  where it was when the contact began;
- balance: the signed margin of the CoM ground projection inside the support polygon of the active
  contacts (> 0 inside), its minimum and the ticks outside;
- initialisation: per tracked link, its residual when the robot was put down (position relative to the
  base against its first reference relative to the nominal base) and, over the first second of tracking,
  its largest distance from its (blended) reference;
- collisions: the smallest self-collision distance;
- solver: per-tick update/build/solve/backend/tick times (median, p99, max [ms]), QP fallbacks; the
  real-time factor.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mcret.benchmarks.timing import timing_stats
from mcret.robots.model import RobotModel
from mcret.robots.state import RobotState
from mcret.tasks.support import contact_support_polygon, signed_margin


def support_margins(robot: RobotModel, surfaces: list[str], q: np.ndarray, in_contact: np.ndarray,
                    com: np.ndarray) -> np.ndarray:
    """(T,) signed margin [m] of the CoM ground projection in the hull of the contact surfaces' corners.

    Args:
        robot: the robot model.
        surfaces: robot surface of each link (column order of ``in_contact``).
        q: (T, nq) configurations.
        in_contact: (T, L) contact flags.
        com: (T, 3) CoM positions.
    """
    state = RobotState(robot)
    zero = np.zeros(robot.nv)
    out = np.full(q.shape[0], np.nan)
    for k in range(q.shape[0]):
        active = [surfaces[i] for i in np.flatnonzero(in_contact[k])]
        if not active:
            continue
        state.update(q[k], zero)
        placed = [(robot.surface(name), state.frame_pose(robot.surface(name).frame_id)) for name in active]
        try:
            out[k] = signed_margin(com[k], contact_support_polygon(placed))
        except ValueError:  # degenerate polygon
            continue
    return out


def _error_stats(pos: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> dict[str, float]:
    """RMS and max distance [m] between (T, 3) positions and references over the masked ticks (empty if none)."""
    if not mask.any():
        return {}
    err = np.linalg.norm(pos[mask] - ref[mask], axis=1)
    return {"rms_m": float(np.sqrt(np.mean(err**2))), "max_m": float(err.max()), "ticks": int(mask.sum())}


def init_metrics(log: dict[str, np.ndarray], link_names: list[str], tracked: list[str], nominal_base: np.ndarray,
                 window: float = 1.0) -> dict[str, dict[str, float]]:
    """Init residuals and the start of tracking (see the module docstring).

    Args:
        log: the log arrays (``q``, ``t``, ``link_pos``, ``link_ref``, ``on_lifter``, ``tracking``).
        link_names: links of interest in column order.
        tracked: the links that follow a reference.
        nominal_base: the base position [m] the first references are relative to.
        window: tracking time [s] after the start of tracking over which the deviation is taken.
    """
    pos, ref = log["link_pos"], log["link_ref"]
    lifter = np.flatnonzero(log["on_lifter"] == 1)
    tracking = log["tracking"].astype(bool)
    running = np.flatnonzero(log["t"] > 0)
    residual: dict[str, float] = {}
    deviation: dict[str, float] = {}
    if lifter.size:
        k = lifter[-1]
        base = log["q"][k, :3]
        for i, name in enumerate(link_names):
            if name in tracked:
                residual[name] = float(np.linalg.norm((pos[k, i] - base) - (ref[k, i] - nominal_base)))
    if running.size:
        first = running[0] - 1  # the tick the clock started on
        window_mask = (np.arange(log["t"].size) >= first) & (log["t"] <= window + 1e-9)
        for i, name in enumerate(link_names):
            mask = window_mask & tracking[:, i]
            if mask.any():
                deviation[name] = float(np.linalg.norm(pos[mask, i] - ref[mask, i], axis=1).max())
    return {"residual_m": residual, "start_deviation_max_m": deviation}


def compute_metrics(log: dict[str, np.ndarray], link_names: list[str], dt: float,
                    margins: np.ndarray | None = None, wall_time: float | None = None,
                    segment_names: list[str] | None = None) -> dict[str, object]:
    """Metrics of a run log (see the module docstring).

    Args:
        log: the log arrays (``time``, ``t``, ``link_pos``, ``link_ref``, ``in_contact``, ``tracking``,
            ``on_lifter``, ``self_distance``, ``relaxed`` and the timing columns).
        link_names: links of interest in column order.
        dt: control period [s].
        margins: per-tick CoM support margins [m] (from :func:`support_margins`), if computed.
        wall_time: wall-clock duration of the run [s], for the real-time factor.
        segment_names: whole-body segments in column order of ``segment_error_deg``.
    """
    T = log["time"].shape[0]
    on_ground = log["on_lifter"] == 0 if "on_lifter" in log else np.ones(T, dtype=bool)
    running = log["t"] > 0
    pos, ref = log["link_pos"], log["link_ref"]
    contact = log["in_contact"].astype(bool)
    tracking = log["tracking"].astype(bool) if "tracking" in log else ~contact
    out: dict[str, object] = {}
    track: dict[str, dict[str, float]] = {}
    slip: dict[str, float] = {}
    for i, name in enumerate(link_names):
        stats = _error_stats(pos[:, i], ref[:, i], tracking[:, i] & running & on_ground)
        if stats:
            track[name] = stats
        worst = 0.0
        held = contact[:, i] & on_ground
        start = None
        for k in range(T):
            if held[k] and start is None:
                start = pos[k, i].copy()
            elif not held[k]:
                start = None
            if start is not None:
                worst = max(worst, float(np.linalg.norm(pos[k, i] - start)))
        if held.any():
            slip[name] = worst
    out["tracking"] = track
    late: dict[str, dict[str, float]] = {}
    for i, name in enumerate(link_names):
        stats = _error_stats(pos[:, i], ref[:, i], tracking[:, i] & (log["t"] > 1.0) & on_ground)
        if stats:
            late[name] = stats
    out["tracking_after_first_second"] = late
    segments = segment_fidelity(log, segment_names or [])
    if segments:
        out["segments"] = segments
    out["slip_m"] = slip
    if margins is not None:
        m = margins[on_ground & np.isfinite(margins)]
        out["com_margin"] = {"min_m": float(m.min()) if m.size else None, "ticks_outside": int((m <= 0).sum()),
                             "ticks": int(m.size)}
    if "self_distance" in log:
        d = log["self_distance"][np.isfinite(log["self_distance"])]
        out["min_self_collision_distance_m"] = float(d.min()) if d.size else None
    timing: dict[str, dict[str, float]] = {}
    for key in ("update_time", "build_time", "solve_time", "backend_time", "tick_time"):
        if key in log:
            timing[key.removesuffix("_time")] = timing_stats(log[key])
    out["timings"] = timing
    if "sim_step_time" in log and "on_lifter" in log:
        out["controller_overhead"] = controller_overhead(log)
    out["qp_relaxed_ticks"] = int(np.sum(log["relaxed"])) if "relaxed" in log else 0
    control = T * dt
    out["control_time_s"] = control
    if wall_time:
        out["real_time_factor"] = control / wall_time
    return out


def controller_overhead(log: dict[str, np.ndarray]) -> dict[str, float] | None:
    """What the controller costs beside the simulator, over the ticks the simulator stepped (off the lifter):
    the tick (read, update, state machine, QP, write, checks) plus its logging, less the physics steps.

    Returns:
        medians [ms] of the simulator step and of the overhead, the overhead's p99, and their ratio; None if
        the simulator never stepped (the kinematic backend, a run that ended on the lifter).
    """
    stepping = (log["on_lifter"] == 0) & (log["sim_step_time"] > 0)
    if not stepping.any():
        return None
    step = log["sim_step_time"][stepping]
    overhead = log["tick_time"][stepping] + log.get("log_time", np.zeros_like(log["tick_time"]))[stepping] - step
    step_ms, over_ms = float(np.median(step)) * 1e3, float(np.median(overhead)) * 1e3
    return {"sim_step_median_ms": step_ms, "overhead_median_ms": over_ms,
            "overhead_p99_ms": float(np.percentile(overhead, 99)) * 1e3, "ratio": over_ms / step_ms,
            "ticks": int(stepping.sum())}


def segment_fidelity(log: dict[str, np.ndarray], segment_names: list[str]) -> dict[str, dict[str, float]]:
    """Per-segment angle from the person's segment [deg], RMS and max, over the tracking ticks after the first
    second (``all``) and over those where the segment's task was in the stack (``tracked``: an arm's hand was
    neither being put on a surface nor in contact)."""
    if not segment_names or "segment_error_deg" not in log or log["segment_error_deg"].size == 0:
        return {}
    errors, active = log["segment_error_deg"], log["segment_active"].astype(bool)
    after = (log["t"] > 1.0) & np.isfinite(errors).all(axis=1)
    out: dict[str, dict[str, float]] = {}
    for i, name in enumerate(segment_names):
        entry: dict[str, float] = {}
        for key, mask in (("all", after), ("tracked", after & active[:, i])):
            e = errors[mask, i]
            if e.size:
                entry[f"{key}_rms_deg"] = float(np.sqrt(np.mean(e**2)))
                entry[f"{key}_max_deg"] = float(e.max())
        if entry:
            out[name] = entry
    return out


def metrics_table(metrics: dict[str, object], fmt: Callable[[float], str] = lambda x: f"{x * 1000:.1f}") -> str:
    """A short plain-text table of the headline metrics (lengths in mm)."""
    lines = []
    track = metrics.get("tracking", {})
    assert isinstance(track, dict)
    for name, m in track.items():
        lines.append(f"  tracking {name:<14s} RMS {fmt(m['rms_m'])} mm, max {fmt(m['max_m'])} mm")
    init = metrics.get("init", {})
    assert isinstance(init, dict)
    for name, value in init.get("residual_m", {}).items():
        deviation = init.get("start_deviation_max_m", {}).get(name)
        lines.append(f"  init     {name:<14s} residual {fmt(value)} mm"
                     + (f", first second of tracking max {fmt(deviation)} mm" if deviation is not None else ""))
    segments = metrics.get("segments", {})
    assert isinstance(segments, dict)
    for name, m in segments.items():
        tracked = (f"; while tracked RMS {m['tracked_rms_deg']:.1f}°, max {m['tracked_max_deg']:.1f}°"
                   if "tracked_rms_deg" in m and name.endswith(("arm", "forearm")) else "")
        lines.append(f"  segment  {name:<15s} RMS {m['all_rms_deg']:.1f}°, max {m['all_max_deg']:.1f}°{tracked}")
    slip = metrics.get("slip_m", {})
    assert isinstance(slip, dict)
    for name, value in slip.items():
        lines.append(f"  slip     {name:<14s} {fmt(value)} mm")
    margin = metrics.get("com_margin")
    if isinstance(margin, dict) and margin.get("min_m") is not None:
        lines.append(f"  CoM margin min {fmt(margin['min_m'])} mm, ticks outside the support {margin['ticks_outside']}")
    return "\n".join(lines)
