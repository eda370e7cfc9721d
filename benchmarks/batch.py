"""Throughput of the kinematic batch: every recording of the repository, repeated, on 1 and on 2 workers.

Reports motion frames per wall second (the frames of the human recordings retargeted), per worker, and the
speed-up from 1 to 2 workers. Every item runs the whole pipeline: the motion read and mapped, Init, tracking
at the motion's own frame rate, the run folder, the metrics and the robot-motion file.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import yaml

from mcret.batch.runner import BatchOptions, run_batch

ROOT = Path(__file__).resolve().parents[1]
TEMPLATE = ROOT / "scenarios" / "batch" / "standing.yaml"
RECORDINGS = ROOT / "scenarios" / "batch" / "recordings.yaml"


def _repeated_manifest(folder: Path, repeat: int) -> Path:
    """The recordings manifest with each entry ``repeat`` times (names made unique, paths absolute)."""
    entries = yaml.safe_load(RECORDINGS.read_text())["items"]
    items = []
    for r in range(repeat):
        for entry in entries:
            motion = (RECORDINGS.parent / entry["motion"]).resolve()
            items.append({"motion": str(motion), "name": f"{entry.get('name', motion.stem)}_{r + 1}",
                          "overrides": entry.get("overrides", {})})
    path = folder / "manifest.yaml"
    path.write_text(yaml.safe_dump({"items": items}))
    return path


def run(workers: list[int], repeat: int = 2) -> dict[str, object]:
    """One kinematic batch per worker count; returns their throughput and the speed-up over the first."""
    out: dict[str, object] = {"repeat": repeat, "runs": {}}
    with tempfile.TemporaryDirectory(prefix="mcret-bench-batch-") as tmp:
        manifest = _repeated_manifest(Path(tmp), repeat)
        for n in workers:
            report = run_batch(TEMPLATE, [str(manifest)], BatchOptions(out=Path(tmp) / f"w{n}", backend="kinematic",
                                                                      workers=n, progress=False))
            frames = sum(r.motion_frames for r in report.results)
            out["runs"][n] = {  # type: ignore[index]
                "items": len(report.results), "failed": len(report.failed), "motion_frames": frames,
                "wall_s": report.wall_seconds, "frames_per_s": frames / report.wall_seconds,
                "frames_per_s_per_worker": frames / report.wall_seconds / n}
    runs = out["runs"]
    assert isinstance(runs, dict)
    if len(runs) > 1:
        base = runs[workers[0]]["frames_per_s"]
        out["speedup"] = {n: r["frames_per_s"] / base for n, r in runs.items()}
    return out
