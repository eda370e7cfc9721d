"""Open a motion file by its extension, with the reader options a scenario or the CLI gives."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from mcret.errors import InputError
from mcret.motion.bvh import read_bvh
from mcret.motion.model import Motion
from mcret.motion.mvnx import read_mvnx


def read_motion(path: str | Path, **bvh_options: Any) -> Motion:
    """Read ``.mvnx`` or ``.bvh`` (BVH options: ``units``, ``up``, ``skip_first``)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".mvnx":
        if bvh_options:
            raise InputError(f"{p}: options {sorted(bvh_options)} apply to BVH files only")
        return read_mvnx(p)
    if suffix == ".bvh":
        return read_bvh(p, **bvh_options)
    raise InputError(f"{p}: unknown motion format {suffix!r}; expected .mvnx or .bvh")


def export_csv(motion: Motion, out: str | Path) -> Path:
    """Write time [s] and every segment's world position [m, Z up] as CSV; return the path."""
    path = Path(out)
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(["time", *(f"{s}_{a}" for s in motion.segments for a in "xyz")])
        for t, frame in zip(motion.times, motion.positions, strict=True):
            writer.writerow([f"{t:.6f}", *(f"{v:.6f}" for v in frame.reshape(-1))])
    return path
