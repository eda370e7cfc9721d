"""Link waypoints joined by minimum-jerk segments: a motion source given directly in the robot's world."""

from __future__ import annotations

import numpy as np


class KeyframeTrack:
    """A 3D trajectory through waypoints, at rest at each waypoint (minimum-jerk between them).

    Args:
        times: strictly increasing waypoint times (k,) [s].
        positions: waypoint positions (k, 3) [m].
    """

    def __init__(self, times: np.ndarray | list[float], positions: np.ndarray | list[list[float]]) -> None:
        self.times = np.asarray(times, dtype=float)
        self.positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        if self.times.size != self.positions.shape[0] or self.times.size == 0:
            raise ValueError("one position per waypoint time is needed")
        if np.any(np.diff(self.times) <= 0):
            raise ValueError("waypoint times must increase strictly")

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position [m], velocity [m/s] and acceleration [m/s²] at time t (held outside the waypoints)."""
        times, pos = self.times, self.positions
        if t <= times[0]:
            return pos[0].copy(), np.zeros(3), np.zeros(3)
        if t >= times[-1]:
            return pos[-1].copy(), np.zeros(3), np.zeros(3)
        i = int(np.searchsorted(times, t, side="right")) - 1
        T = times[i + 1] - times[i]
        s = (t - times[i]) / T
        # minimum-jerk profile: 10s³ − 15s⁴ + 6s⁵ and its derivatives
        h = 10 * s**3 - 15 * s**4 + 6 * s**5
        dh = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
        ddh = (60 * s - 180 * s**2 + 120 * s**3) / T**2
        delta = pos[i + 1] - pos[i]
        return pos[i] + h * delta, dh * delta, ddh * delta


class KeyframeReferences:
    """Link references from keyframe tracks, by track name."""

    def __init__(self, tracks: dict[str, KeyframeTrack], end: float | None = None) -> None:
        self.tracks = tracks
        self.end = float(end) if end is not None else max(float(tr.times[-1]) for tr in tracks.values())

    @property
    def names(self) -> list[str]:
        """Track names."""
        return list(self.tracks)

    def sample(self, name: str, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) of a track at time t, world frame."""
        return self.tracks[name].sample(t)
