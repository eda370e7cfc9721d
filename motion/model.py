"""The common in-memory human motion: per-frame world positions and orientations of named segments."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mcret.errors import InputError, UnknownNameError


def _slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Spherical interpolation of (n, 4) unit quaternions w,x,y,z, shortest arc."""
    dot = np.einsum("ij,ij->i", q0, q1)
    q1 = np.where(dot[:, None] < 0, -q1, q1)
    dot = np.abs(dot)
    out = np.empty_like(q0)
    close = dot > 0.9995
    out[close] = q0[close] + s * (q1[close] - q0[close])
    theta = np.arccos(np.clip(dot[~close], -1.0, 1.0))
    sin = np.sin(theta)
    far = ~close
    out[far] = (np.sin((1 - s) * theta)[:, None] * q0[far] + np.sin(s * theta)[:, None] * q1[far]) / sin[:, None]
    return out / np.linalg.norm(out, axis=1, keepdims=True)


@dataclass
class Motion:
    """A recorded human motion.

    Attributes:
        segments: segment names, in column order.
        times: frame times (T,) [s], strictly increasing, starting at 0.
        positions: world segment positions (T, S, 3) [m], Z up.
        orientations: world segment orientations (T, S, 4), unit quaternions w, x, y, z.
        rate: nominal frame rate [Hz].
        source: the file it was read from.
        units: the file's length unit before conversion to metres.
        foot_contacts: per-frame Xsens foot-contact flags (T, 4), when the file has them.
        points: named points of each segment in the segment frame [m] (MVNX ``<points>``).
    """

    segments: list[str]
    times: np.ndarray
    positions: np.ndarray
    orientations: np.ndarray
    rate: float
    source: Path | None = None
    units: str = "m"
    foot_contacts: np.ndarray | None = None
    points: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    _index: dict[str, int] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        where = f"{self.source}: " if self.source else ""
        T = self.times.shape[0]
        if T == 0:
            raise InputError(f"{where}the motion has no frames")
        if self.positions.shape != (T, len(self.segments), 3) or self.orientations.shape != (T, len(self.segments), 4):
            raise InputError(f"{where}positions/orientations do not match {T} frames × {len(self.segments)} segments")
        for name, arr in (("position", self.positions), ("orientation", self.orientations)):
            bad = np.argwhere(~np.isfinite(arr))
            if bad.size:
                frame, seg = int(bad[0][0]), int(bad[0][1])
                raise InputError(f"{where}frame {frame}: segment {self.segments[seg]}: {name} is not a finite number")
        if np.any(np.diff(self.times) <= 0):
            frame = int(np.argmax(np.diff(self.times) <= 0)) + 1
            raise InputError(f"{where}frame {frame}: time does not increase")
        norms = np.linalg.norm(self.orientations, axis=2)
        if np.any(norms < 1e-9):
            frame, seg = (int(x) for x in np.argwhere(norms < 1e-9)[0])
            raise InputError(f"{where}frame {frame}: segment {self.segments[seg]}: zero quaternion")
        self.orientations = self.orientations / norms[..., None]
        self._index = {n: i for i, n in enumerate(self.segments)}

    @property
    def duration(self) -> float:
        """Time of the last frame [s]."""
        return float(self.times[-1])

    def index(self, segment: str) -> int:
        """Column of a segment (UnknownNameError with the closest names otherwise)."""
        try:
            return self._index[segment]
        except KeyError:
            raise UnknownNameError(f"segment of {self.source or 'the motion'}", segment, self.segments) from None

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(positions (S, 3), orientations (S, 4)) at time t: linear and slerp between frames, held outside."""
        times = self.times
        if t <= times[0]:
            return self.positions[0].copy(), self.orientations[0].copy()
        if t >= times[-1]:
            return self.positions[-1].copy(), self.orientations[-1].copy()
        i = int(np.searchsorted(times, t, side="right")) - 1
        s = float((t - times[i]) / (times[i + 1] - times[i]))
        p = (1 - s) * self.positions[i] + s * self.positions[i + 1]
        return p, _slerp(self.orientations[i], self.orientations[i + 1], s)

    def info(self) -> dict[str, object]:
        """Frames, rate, duration, segments, units, and whether the root (first segment) moves."""
        root = self.positions[:, 0]
        travel = float(np.max(np.linalg.norm(root - root[0], axis=1)))
        return {"file": str(self.source) if self.source else None, "frames": int(self.times.size),
                "rate_hz": self.rate, "duration_s": self.duration, "segments": list(self.segments),
                "units": self.units, "root_moves": travel > 0.01, "root_travel_m": travel,
                "foot_contacts": self.foot_contacts is not None}
