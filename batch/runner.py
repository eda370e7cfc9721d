"""``mcret batch``: many motions through one scenario template, on a local process pool or a Ray cluster.

Every item runs :func:`mcret.batch.items.run_item` in a worker; the batch folder holds one folder per item
(its run folder, ``robot_motion.npz``, ``item.json``), ``index.csv`` (and ``index.parquet`` when pyarrow is
installed) and ``batch.json`` (counts and throughput). Items already done with the same content hash are
skipped with ``resume``; an interrupted batch keeps every finished item and writes its index.
"""

from __future__ import annotations

import csv
import json
import os
import re
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from mcret.batch.items import ItemResult, ItemSpec, deep_merge, previous_result, run_item
from mcret.errors import InputError

MOTION_SUFFIXES = {".bvh", ".mvnx"}
INDEX_COLUMNS = ["name", "motion", "result", "exit_code", "reason", "motion_frames", "frames", "motion_seconds",
                 "wall_seconds", "hash", "folder"]


@dataclass
class BatchOptions:
    """How to run a batch.

    Attributes:
        out: the batch folder.
        backend: ``kinematic`` or ``pybullet`` (None: the template's).
        workers: processes (or Ray tasks in flight).
        ray: None (local pool), ``auto`` (start or join a local Ray cluster) or a cluster address.
        resume: skip the items done before with the same content hash.
        fps: frame rate of the robot-motion files (None: each motion's own).
        progress: print progress on stderr.
    """

    out: Path
    backend: str | None = None
    workers: int = 1
    ray: str | None = None
    resume: bool = False
    fps: float | None = None
    progress: bool = True


@dataclass
class BatchReport:
    """What a batch did."""

    results: list[ItemResult] = field(default_factory=list)
    resumed: list[ItemResult] = field(default_factory=list)  # the results taken from an earlier batch
    skipped: int = 0
    interrupted: bool = False
    wall_seconds: float = 0.0
    workers: int = 1

    @property
    def failed(self) -> list[ItemResult]:
        return [r for r in self.results if r.result != "success"]


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_") or "item"


def _absolute_paths(scenario: dict[str, Any], base: Path) -> dict[str, Any]:
    """The template's file references made absolute (the resolved scenario is written elsewhere)."""
    robot = scenario.get("robot")
    if isinstance(robot, str) and robot.endswith((".yaml", ".yml")) and not Path(robot).is_absolute():
        scenario["robot"] = str((base / robot).resolve())
    return scenario


def read_template(path: Path) -> dict[str, Any]:
    """The scenario template as a mapping.

    Raises:
        InputError: the file is missing, not YAML, or not a ``type: file`` motion scenario.
    """
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"{path}: cannot read the template: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: invalid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}:1:1: a scenario template must be a mapping")
    motion = data.get("motion")
    if not isinstance(motion, dict) or motion.get("type", "file") != "file":
        raise InputError(f"{path}: motion: a batch template needs a `motion: {{type: file, ...}}` block "
                         "(each item replaces its file)")
    return _absolute_paths(data, path.parent)


def _manifest_items(path: Path) -> Iterator[tuple[Path, str | None, dict[str, Any] | None, str | None]]:
    """(motion, name, overrides, problem) of each entry of a manifest file."""
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise InputError(f"{path}: cannot read the manifest: {exc}") from None
    entries = data.get("items") if isinstance(data, dict) else None
    if not isinstance(entries, list):
        raise InputError(f"{path}:1:1: a manifest is a mapping with `items:`, a list of "
                         "{motion: FILE, name: NAME, overrides: {...}}")
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict) or not isinstance(entry.get("motion"), str):
            yield path, f"{path.stem}_{i}", None, f"{path}: items[{i}]: expected a mapping with `motion: FILE`"
            continue
        extra = set(entry) - {"motion", "name", "overrides"}
        overrides = entry.get("overrides", {})
        problem = None
        if extra:
            problem = f"{path}: items[{i}]: unknown key(s) {', '.join(sorted(extra))}; expected motion, name, overrides"
        elif not isinstance(overrides, dict):
            problem = f"{path}: items[{i}].overrides: expected a mapping of scenario fields"
        yield (path.parent / entry["motion"]).resolve(), entry.get("name"), overrides or {}, problem


def build_items(template_path: Path, motions: list[str], options: BatchOptions) -> list[ItemSpec]:
    """The items of a batch: each motion file (or each entry of a manifest) through the template."""
    template = read_template(template_path)
    if options.backend is not None:
        template["backend"] = {"type": options.backend} if options.backend == "kinematic" else deep_merge(
            template.get("backend", {}) if template.get("backend", {}).get("type") == "pybullet" else {},
            {"type": options.backend})
    entries: list[tuple[Path, str | None, dict[str, Any] | None, str | None]] = []
    for arg in motions:
        path = Path(arg)
        if path.suffix.lower() in (".yaml", ".yml"):
            entries.extend(_manifest_items(path))
        else:
            entries.append((path.resolve(), None, {}, None))
    if not entries:
        raise InputError("mcret batch: no motion files given")
    specs: list[ItemSpec] = []
    names: set[str] = set()
    for motion, name, overrides, problem in entries:
        base = _slug(name or motion.stem)
        unique, n = base, 2
        while unique in names:
            unique, n = f"{base}_{n}", n + 1
        names.add(unique)
        scenario = deep_merge(template, overrides or {})
        scenario.setdefault("motion", {})
        if isinstance(scenario["motion"], dict):
            scenario["motion"]["file"] = str(motion)
        scenario["name"] = unique
        if problem is None and motion.suffix.lower() not in MOTION_SUFFIXES and motion.exists():
            problem = f"{motion}: not a motion file (expected .bvh or .mvnx)"
        kinematic = isinstance(scenario.get("backend"), dict) and scenario["backend"].get("type") == "kinematic"
        specs.append(ItemSpec(unique, str(motion), scenario, str(options.out / "items" / unique), options.fps,
                              problem, dt_from_motion=kinematic))
    return specs


def _size(path: str) -> int:
    try:
        return os.path.getsize(path)
    except OSError:
        return 0


def _execute_local(todo: list[ItemSpec], workers: int) -> Iterator[ItemResult]:
    """Run items on a process pool (in this process when one worker), yielding results as they finish."""
    if workers <= 1:
        for spec in todo:
            yield run_item(spec)
        return
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # fork where there is one: the workers start with this process's modules imported (a spawned worker
    # spends ~1 s importing them); the longest motions first, so that the last items do not run alone
    method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    if method == "fork":
        import mcret.app.runner
        import mcret.scenario.loader  # noqa: F401
    order = sorted(todo, key=lambda spec: -_size(spec.motion))
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context(method)) as pool:
        pending = {pool.submit(run_item, spec) for spec in order}
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    yield future.result()
        except KeyboardInterrupt:
            for future in pending:
                future.cancel()
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def _execute_ray(todo: list[ItemSpec], address: str, workers: int) -> Iterator[ItemResult]:
    """Run items as Ray tasks (one CPU each), yielding results as they finish."""
    try:
        import ray
    except ImportError:
        raise InputError('mcret batch --ray: Ray is not installed; pip install "mcret[ray]"') from None
    if address == "auto":  # join a running local cluster, else start one with `workers` CPUs
        try:
            ray.init(address="auto", log_to_driver=False, include_dashboard=False)
        except ConnectionError:
            ray.init(num_cpus=workers, log_to_driver=False, include_dashboard=False)
    else:
        ray.init(address=address, log_to_driver=False)
    task = ray.remote(num_cpus=1)(run_item)
    try:
        refs = [task.remote(spec) for spec in todo]
        while refs:
            done, refs = ray.wait(refs, num_returns=1)
            yield ray.get(done[0])
    except KeyboardInterrupt:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise
    finally:
        ray.shutdown()


class _Progress:
    """Items done and failed, ETA and motion seconds per wall second on stderr: one updated line on a
    terminal, a plain line every 5 s (and at the end) elsewhere."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled = total, enabled
        self.tty = sys.stderr.isatty()
        self.done = self.failed = 0
        self.motion_seconds = 0.0
        self.t0 = self.last = time.perf_counter()

    def update(self, result: ItemResult) -> None:
        self.done += 1
        self.failed += result.result != "success"
        self.motion_seconds += result.motion_seconds
        now = time.perf_counter()
        if self.enabled and (self.tty or now - self.last >= 5.0 or self.done == self.total):
            self.last = now
            wall = now - self.t0
            eta = wall / self.done * (self.total - self.done)
            width = 24
            bar = "#" * round(width * self.done / max(1, self.total))
            line = (f"[{bar:<{width}}] {self.done}/{self.total} items, {self.failed} failed, "
                    f"ETA {int(eta) // 60:d}:{int(eta) % 60:02d}, {self.motion_seconds / max(wall, 1e-9):.1f} "
                    f"motion s/s")
            print(("\r" + line) if self.tty else line, end="" if self.tty else "\n", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.enabled and self.tty and self.done:
            print(file=sys.stderr)


def run_batch(template: Path, motions: list[str], options: BatchOptions) -> BatchReport:
    """Run every item (see the module docstring); raises InputError only for the batch's own bad input."""
    specs = build_items(template, motions, options)
    options.out.mkdir(parents=True, exist_ok=True)
    report = BatchReport(workers=max(1, options.workers))
    todo: list[ItemSpec] = []
    for spec in specs:
        earlier = previous_result(Path(spec.folder), spec.content_hash()) if options.resume else None
        if earlier is not None:
            report.results.append(earlier)
            report.resumed.append(earlier)
            report.skipped += 1
        else:
            todo.append(spec)
    progress = _Progress(len(todo), options.progress)
    t0 = time.perf_counter()
    try:
        stream = (_execute_ray(todo, options.ray, report.workers) if options.ray
                  else _execute_local(todo, report.workers))
        for result in stream:
            report.results.append(result)
            progress.update(result)
    except KeyboardInterrupt:
        report.interrupted = True
    finally:
        progress.close()
        report.wall_seconds = time.perf_counter() - t0
        order = {s.name: i for i, s in enumerate(specs)}
        report.results.sort(key=lambda r: order.get(r.name, len(order)))
        write_index(options.out, report)
    return report


def write_index(out: Path, report: BatchReport) -> None:
    """``index.csv`` (and ``index.parquet`` with pyarrow) of every item, and ``batch.json``."""
    metric_keys = sorted({k for r in report.results for k in r.metrics})
    rows = []
    for r in report.results:
        row: dict[str, Any] = {k: getattr(r, k) for k in INDEX_COLUMNS}
        row.update({k: r.metrics.get(k) for k in metric_keys})
        rows.append(row)
    tmp = out / "index.csv.tmp"
    with tmp.open("w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=INDEX_COLUMNS + metric_keys)
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(out / "index.csv")
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        pass
    else:
        pq.write_table(pa.Table.from_pylist(rows), out / "index.parquet")
    resumed = {id(r) for r in report.resumed}
    ran = [r for r in report.results if r.wall_seconds > 0 and id(r) not in resumed]
    frames = sum(r.motion_frames for r in ran)
    summary = {
        "items": len(report.results), "succeeded": sum(r.result == "success" for r in report.results),
        "failed": len(report.failed), "skipped_resumed": report.skipped, "interrupted": report.interrupted,
        "wall_seconds": report.wall_seconds, "workers": report.workers,
        "motion_frames": frames, "robot_frames": sum(r.frames for r in ran),
        "motion_seconds": sum(r.motion_seconds for r in ran),
        "frames_per_second": frames / report.wall_seconds if report.wall_seconds > 0 else None,
        "frames_per_second_per_worker": (frames / report.wall_seconds / report.workers
                                         if report.wall_seconds > 0 else None),
        "cpu_count": os.cpu_count(),
    }
    (out / "batch.json").write_text(json.dumps(summary, indent=2) + "\n")
