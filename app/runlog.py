"""The per-tick run log (kept in memory, written as compressed npz) and the run folder."""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class RunLog:
    """Columns of the per-tick log; every figure a run reports is computed from these.

    Attributes:
        link_names: links of interest, in column order for the per-link arrays.
        state_names: FSM state names, indexed by the ``state`` column.
        segment_names: whole-body segments, in column order for the per-segment arrays.
    """

    link_names: list[str]
    state_names: list[str]
    segment_names: list[str] = field(default_factory=list)
    columns: dict[str, list[np.ndarray | float | int]] = field(default_factory=dict)

    def append(self, **values: np.ndarray | float | int) -> None:
        """Add one tick (every call must give the same columns)."""
        for key, value in values.items():
            self.columns.setdefault(key, []).append(value)

    def __len__(self) -> int:
        return len(self.columns.get("time", []))

    def arrays(self) -> dict[str, np.ndarray]:
        """The log as arrays, one row per tick."""
        return {k: np.asarray(v) for k, v in self.columns.items()}

    def save(self, path: Path) -> None:
        """Write the log as ``.npz`` with the name lists alongside."""
        arrays: dict[str, np.ndarray] = {"link_names": np.array(self.link_names),
                                         "state_names": np.array(self.state_names),
                                         "segment_names": np.array(self.segment_names, dtype=str), **self.arrays()}
        write_npz(path, arrays)


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write arrays as an ``.npz`` (``np.load`` reads it) deflated at level 1 (numpy's ``savez_compressed``
    takes about 5× longer here), atomically."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        for key, value in arrays.items():
            with zf.open(f"{key}.npy", "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(value), allow_pickle=False)
    tmp.replace(path)


def write_json(path: Path, data: dict[str, object]) -> None:
    """Write JSON atomically (a reader never sees half a file)."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=_jsonable) + "\n", encoding="utf-8")
    tmp.replace(path)


def _jsonable(value: object) -> object:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
