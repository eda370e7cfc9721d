"""One batch item: a motion file through a scenario template, run in its own folder.

The same function, :func:`run_item`, runs every item, whether the batch is on the local process pool or on a
Ray cluster; it never raises for a bad item: the item's result says what went wrong.
"""

from __future__ import annotations

import copy
import hashlib
import json
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from mcret.app.runlog import write_json
from mcret.errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_RUN_FAILED, InputError

ITEM_FILE = "item.json"


@dataclass
class ItemSpec:
    """What to run: the resolved scenario (as a mapping) of one motion, and where.

    Attributes:
        name: the item's name in the index (the motion file's stem, made unique).
        motion: the motion file.
        scenario: the resolved scenario (template with this motion and its overrides).
        folder: the item's folder (run folder, robot motion, item.json).
        fps: frame rate of the robot-motion file [Hz] (None: the motion's own).
        problem: a reason the item cannot run (a bad override), found while resolving it.
        dt_from_motion: control at the motion's own frame period (a kinematic batch: no oversampling).
    """

    name: str
    motion: str
    scenario: dict[str, Any]
    folder: str
    fps: float | None = None
    problem: str | None = None
    dt_from_motion: bool = False

    @property
    def scenario_text(self) -> str:
        return yaml.safe_dump(self.scenario, sort_keys=False)

    def content_hash(self) -> str:
        """sha256 of the motion file's bytes and of the resolved scenario (what decides the result)."""
        h = hashlib.sha256()
        try:
            h.update(Path(self.motion).read_bytes())
        except OSError as exc:
            h.update(f"unreadable: {exc}".encode())
        h.update(b"\0")
        h.update(self.scenario_text.encode())
        h.update(f"\0fps={self.fps} dt_from_motion={self.dt_from_motion}".encode())
        return h.hexdigest()


@dataclass
class ItemResult:
    """What an item ended with (also written to its folder as item.json)."""

    name: str
    motion: str
    hash: str
    result: str  # success, failed, bad_input, error (interrupted: not done)
    exit_code: int
    reason: str | None
    folder: str
    motion_seconds: float = 0.0  # duration of the robot motion written [s]
    frames: int = 0  # frames of the robot-motion file
    motion_frames: int = 0  # frames of the human motion retargeted
    wall_seconds: float = 0.0
    metrics: dict[str, float | None] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def deep_merge(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` merged in (nested mappings merged key by key, everything else replaced)."""
    out = copy.deepcopy(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def previous_result(folder: Path, digest: str) -> ItemResult | None:
    """The item's earlier result if it ran to a verdict with the same content hash (for ``--resume``)."""
    path = folder / ITEM_FILE
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
        result = ItemResult(**data)
    except (ValueError, TypeError):
        return None
    return result if result.hash == digest and result.result in ("success", "failed", "bad_input") else None


def run_item(spec: ItemSpec) -> ItemResult:
    """Run one item to its verdict and write its folder; every failure is caught and reported in the result."""
    from mcret.app.runner import RunOptions, run_scenario
    from mcret.scenario.loader import load_scenario

    folder = Path(spec.folder)
    folder.mkdir(parents=True, exist_ok=True)
    digest = spec.content_hash()
    t0 = time.perf_counter()
    result = ItemResult(spec.name, spec.motion, digest, "error", EXIT_RUN_FAILED, None, str(folder))
    try:
        if spec.problem is not None:
            raise InputError(spec.problem)
        scenario_path = folder / "scenario.yaml"
        scenario_path.write_text(spec.scenario_text)
        loaded = load_scenario(scenario_path)
        if spec.dt_from_motion and loaded.motion is not None and loaded.motion.rate > 0:
            dt = round(1.0 / loaded.motion.rate, 9)  # (a control period only: nothing else depends on it)
            loaded.scenario = loaded.scenario.model_copy(update={"dt": dt})
            scenario_path.write_text(yaml.safe_dump(dict(spec.scenario, dt=dt), sort_keys=False))
        result.motion_frames = int(loaded.motion.times.size) if loaded.motion is not None else 0
        run = run_scenario(loaded, RunOptions(out=folder / "run", progress=False))
        summary = run.summary
        if summary.get("result") == "interrupted":  # Ctrl-C reached this run: the batch stops, this item is not done
            result.result, result.reason = "interrupted", summary.get("reason")
            write_json(folder / ITEM_FILE, result.to_json())
            raise KeyboardInterrupt
        result.result = "success" if run.exit_code == EXIT_OK else "failed"
        result.exit_code = run.exit_code
        result.reason = summary.get("reason")
        result.metrics = _metrics(summary)
        log_path = folder / "run" / "log.npz"
        if log_path.is_file():
            from mcret.batch.robot_motion import write_robot_motion

            fps = spec.fps or _motion_rate(loaded)
            info = write_robot_motion(log_path, folder / "robot_motion.npz", fps, loaded)
            result.frames, result.motion_seconds = info
    except InputError as exc:
        result.result, result.exit_code, result.reason = "bad_input", EXIT_BAD_INPUT, str(exc)
    except Exception as exc:  # an item's crash must not stop the batch: record it with its traceback
        result.result, result.exit_code = "error", EXIT_RUN_FAILED
        result.reason = f"{type(exc).__name__}: {exc}"
        (folder / "error.txt").write_text(traceback.format_exc())
    result.wall_seconds = time.perf_counter() - t0
    write_json(folder / ITEM_FILE, result.to_json())
    return result


def _motion_rate(loaded: Any) -> float:
    """The motion's own frame rate [Hz], or the control rate when it has none."""
    motion = loaded.motion
    if motion is not None and motion.rate > 0:
        return float(motion.rate)
    return 1.0 / float(loaded.scenario.dt)


def _metrics(summary: dict[str, Any]) -> dict[str, float | None]:
    """The figures the index keeps of a run: tracking, whole-body fidelity, balance, timing."""
    m = summary.get("metrics", {}) or {}
    out: dict[str, float | None] = {}
    for link, entry in (m.get("tracking") or {}).items():
        out[f"{link}_rms_mm"] = None if entry.get("rms_m") is None else 1000 * entry["rms_m"]
    for seg, entry in (m.get("segments") or {}).items():
        out[f"{seg}_rms_deg"] = entry.get("all_rms_deg")
    margin = (m.get("com_margin") or {}).get("min_m")
    out["com_margin_min_mm"] = None if margin is None else 1000 * margin
    tick = (m.get("timings") or {}).get("tick") or {}
    out["tick_median_ms"] = tick.get("median_ms")
    out["real_time_factor"] = m.get("real_time_factor")
    return out
